"""Geometric stiffening of the slider-crank's rod: the fast subset of
cases/stiffening_study.py (paper's data, lumped mass, GGL, rtol 1e-6,
quasi-static start).

Measured on 2026-12-14 05:52 with ``flexdae.modes.stiffening``'s default
(element-mean) membrane strain: peak mid-span deflection over the first
quarter revolution at 2400 rpm, where the stiffened rod's peak lies (the
study, ``docs/stiffening/stiffening.md``, runs a whole revolution and finds
the same peaks to the digits quoted): stiffened Nodal 4/8/16 elements
9.4182/9.7841/9.8760 mm (32: 9.8989, the study); on 8 elements
1N1C(9x)1F 9.8301 mm, 1N1C(9x) 4.9529 mm, 2N + every axial constraint mode
9.8135 mm; 4 elements linear 13.8098 mm. 300 rpm, quarter revolution, 4
elements: linear 0.095615 mm, stiffened 0.095187 mm.
"""

import numpy as np
import pytest

from flexdae.cases import slider_crank as sc
from flexdae.cases import stiffening_study as st

QUARTER = 0.25  # revolutions


@pytest.fixture(scope="module")
def nodal():
    """Stiffened Nodal rod at 2400 rpm on 4, 8, 16 elements."""
    return {n: st.peak_run(2400.0, "Nodal", n, True, revolutions=QUARTER) for n in (4, 8, 16)}


def test_axial_force_is_a_third_of_the_euler_load(nodal):
    """At crank angle 0 the slider's acceleration is -r w^2 (1 + r/l) (exact
    kinematics), so the rod carries the tension m_s r w^2 (1 + r/l) = 546 N at
    its slider end, 0.32 of its Euler load pi^2 EI/L^2 = 1696 N; the rod's
    vibration adds a few percent (measured 557.5 N, +2 %)."""
    w = 2400.0 * 2 * np.pi / 60
    tension = sc.SLIDER_MASS * sc.CRANK_LENGTH * w**2 * (1 + sc.CRANK_LENGTH / sc.ROD_LENGTH)
    assert st.euler_load() == pytest.approx(1696.0, rel=1e-3)
    assert nodal[4]["axial_max"] == pytest.approx(tension, rel=0.05)
    assert 0.3 < nodal[4]["axial_max"] / st.euler_load() < 0.35


def test_stiffened_nodal_rod_converges_under_mesh_refinement(nodal):
    """Peaks on 4, 8, 16 elements rise towards a limit at the h^2 rate of the
    cubic element: the second change over the first is 0.25 for h^2,
    measured 0.251 (+0.366 then +0.092 mm), asserted < 0.4; the last change
    is 0.93 % of the peak, asserted < 2 %."""
    p = [nodal[n]["mid_peak"] for n in (4, 8, 16)]
    d1, d2 = p[1] - p[0], p[2] - p[1]
    assert d1 > 0 and d2 > 0
    assert d2 < 0.4 * d1
    assert d2 < 0.02 * p[2]


def test_modal_rod_with_foreshortening_shapes_matches_nodal(nodal):
    """8 elements: the first normal mode, the uniform stretch at the slider
    end (9x) and its foreshortening shape F(N1,N1) (3 coordinates) against
    Nodal (15): within 1 % (measured +0.47 %). Without the F shape
    (1N1C(9x)) the stretch cannot follow the bent rod's foreshortening
    -int v'^2/2: the membrane strain hardens bending, peak > 30 % low
    (measured 4.953 mm, -49 %)."""
    ref = nodal[8]["mid_peak"]
    with_f = st.peak_run(2400.0, "1N1C(9x)1F", 8, True, revolutions=QUARTER)
    without = st.peak_run(2400.0, "1N1C(9x)", 8, True, revolutions=QUARTER)
    assert with_f["size"] == 3
    assert with_f["mid_peak"] == pytest.approx(ref, rel=0.01)
    assert without["mid_peak"] < 0.7 * ref


def test_linear_and_stiffened_agree_at_low_speed_and_part_at_high_speed(nodal):
    """4 elements. At 300 rpm the axial force is 1 % of the Euler load and
    the models agree within 1 % (measured 0.45 %); at 2400 rpm (a third of
    it) the linear rod deflects much more: gap > 30 % and > 20 x the 300 rpm
    one (measured +46.6 %; the study's 16-element, one-revolution value is
    +109.2 %)."""
    gaps = {}
    for rpm in (300.0, 2400.0):
        lin = st.peak_run(rpm, "Nodal", 4, False, revolutions=QUARTER)["mid_peak"]
        if rpm == 2400.0:
            stf = nodal[4]["mid_peak"]
        else:
            stf = st.peak_run(rpm, "Nodal", 4, True, revolutions=QUARTER)["mid_peak"]
        gaps[rpm] = (lin - stf) / stf
    assert abs(gaps[300.0]) < 0.01
    assert gaps[2400.0] > max(0.3, 20 * abs(gaps[300.0]))
