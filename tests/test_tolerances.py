"""Absolute tolerances per coordinate type, and the state layout they come from.

The bug fixed here: a consistent-mass "Nodal" rod keeps its nodal rotations
as coordinates (lumped mass condenses them out), their nodal vectors move no
node, and the old tolerance (divided by the largest nodal translation) was
inf for them: numpy warned of a division by zero and IDA left the rotations
out of its error test. They now get a slope tolerance, rtol * L * 1e-2 /
L_rod.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from flexdae.dae.initial import consistent_state
from flexdae.dae.system import System
from flexdae.solve import ida
from tests import models

RTOL = 1e-6


def system(**params) -> System:
    return System(models.model_of(params))


# -- the layout ---------------------------------------------------------------------
@pytest.mark.parametrize("params", [{"coords": "1N1C"}, {"coords": "Nodal", "mass": "consistent"}])
def test_layout_slices_and_masks_cover_q_once(params):
    s = system(**params)
    L = s.layout
    masks = np.vstack([L.translation_mask, L.angle_mask, L.elastic_mask]).astype(int)
    assert np.all(masks.sum(axis=0) == 1) and masks.shape == (3, L.nq)
    for name, sl in L.bodies.items():
        f, e = L.frame(name), L.elastic_coordinates(name)
        assert (f.start, f.stop, e.start, e.stop) == (sl.start, sl.start + 3, sl.start + 3, sl.stop)
        assert L.coord_names[L.theta(name)] == f"{name}.theta"
        assert [L.coord_names[i] for i in range(f.start, f.stop - 1)] == [f"{name}.x", f"{name}.y"]
        assert all(L.coord_names[i].startswith(f"{name}.q[") for i in range(e.start, e.stop))
    assert L.elastic_coordinates("crank") == slice(3, 3)  # rigid: empty
    np.testing.assert_array_equal(L.theta_indices, [L.theta(b) for b in L.bodies])
    np.testing.assert_array_equal(L.frame_indices, np.flatnonzero(~L.elastic_mask))
    with pytest.raises(ValueError, match="read-only"):
        L.angle_mask[0] = True


def test_layout_lookup_names_the_bodies():
    with pytest.raises(Exception, match="no body 'rodd'"):
        system().layout.frame("rodd")


# -- tolerances -----------------------------------------------------------------------
def atol_of(s: System) -> np.ndarray:
    q, v, _, _ = consistent_state(s, 0.0, *s.model.initial_coordinates())  # as simulate
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the old bug: RuntimeWarning divide by zero
        return ida.tolerances(s, q, v, RTOL, "ggl")


def test_consistent_nodal_rod_gets_finite_tolerances_for_every_variable():
    s = system(coords="Nodal", mass="consistent")
    atol = atol_of(s)
    aq = atol[: s.nq]
    assert np.all(np.isfinite(atol)) and np.all(atol > 0)
    names = s.layout.coord_names
    L = models.ROD_LENGTH  # the largest body: the length scale
    rot = [i for i, n in enumerate(names) if n.startswith("rod.q[") and n.endswith("r]")]
    trans = [i for i, n in enumerate(names) if n.startswith("rod.q[") and n[-2] in "xy"]
    # 4 elements, node 1 pinned (x, y held), node 5 on the slider (y held)
    assert len(rot) == 5 and len(trans) == 7
    # the Nodal basis is the identity on the free DOFs: unit nodal vectors
    np.testing.assert_allclose(aq[trans], RTOL * L * 1e-2, rtol=1e-12)  # [m]
    np.testing.assert_allclose(aq[rot], RTOL * L * 1e-2 / L, rtol=1e-12)  # a slope [rad]
    np.testing.assert_allclose(aq[s.layout.angle_mask], RTOL)
    np.testing.assert_allclose(aq[s.layout.translation_mask], RTOL * L)
    # GGL: the velocities error-tested with the same times the frequency scale,
    # the largest initial angular speed: the crank's 2400 rpm [rad/s]
    w = 2400 * 2 * np.pi / 60
    np.testing.assert_allclose(atol[s.nq : 2 * s.nq] / aq, w, rtol=1e-12)


@pytest.mark.parametrize("coords", ["1N1C", "Nodal", "2N"])
def test_modal_and_lumped_sets_keep_their_tolerances(coords):
    """Sets whose coordinates all move nodes: atol = rtol L 1e-2 / max nodal translation."""
    s = system(coords=coords)
    aq = atol_of(s)[: s.nq]
    Psi = s.model.body("rod").modes.Psi
    trans = np.abs(np.vstack([Psi[0::3], Psi[1::3]])).max(axis=0)
    f = s.layout.elastic_coordinates("rod")
    np.testing.assert_allclose(aq[f], RTOL * models.ROD_LENGTH * 1e-2 / trans, rtol=1e-14)


def test_consistent_nodal_rod_runs_and_agrees_with_the_lumped_rod():
    """Half a crank revolution (12.5 ms at 2400 rpm), Nodal coordinates.

    Lumped and consistent mass are two discretizations of one rod and meet
    as the mesh is refined; the lumped one (massless nodal rotations)
    converges more slowly. Measured peak mid-span deflection: 4 elements
    lumped 16.79 mm, consistent 17.68 mm (5.3 % apart); 8 elements lumped
    17.46 mm, consistent 17.68 mm. The 4-element rods must agree to within the
    lumped rod's own mesh error (4 -> 8 elements: 3.8 %) plus that much again,
    bound 8 %; and the consistent 4-element rod must be the closer to the
    refined lumped one, with its rotations error-tested (finite atol) it
    holds its constraints to rtol L as the lumped one does.
    """
    peaks = {}
    for mass, elements in (("lumped", 4), ("consistent", 4), ("lumped", 8)):
        res = models.run_slider_crank(
            coords="Nodal", mass=mass, elements=elements, t_end=0.0125, dt_out=1e-4
        )
        assert res.success, res.message
        peaks[mass, elements] = np.abs(models.slider_crank_probes(res)["mid_y_local"]).max()
        assert res.drift["position"].max() < 1e-6 * models.ROD_LENGTH  # measured 1.2e-9 m
    lumped, consistent, refined = peaks["lumped", 4], peaks["consistent", 4], peaks["lumped", 8]
    assert lumped > 1e-2  # the rod does bend (16.8 mm)
    assert consistent == pytest.approx(lumped, rel=0.08)
    assert abs(consistent - refined) < abs(lumped - refined)


# -- elastic_atol="deflection": each body's tolerance from its own deflection ----------
def test_expected_deflection_is_the_simply_supported_beam_under_a_uniform_load():
    """A consistent-mass Nodal rod's generalized inertia loads are the consistent load
    vector, and cubic Hermite elements are nodally exact for a uniform load: the
    mid-span deflection is 5 q L^4 / (384 E I), q = rho A a (Timoshenko & Gere, any
    strength-of-materials table), to round-off."""
    s = system(coords="Nodal", mass="consistent", elements=8)
    rod = s.model.body("rod")
    a = 1e3  # m/s^2
    E = 2e11
    I = np.pi * models.ROD_DIAMETER**4 / 64
    q = models.ROD_MASS / models.ROD_LENGTH * a
    expected = 5 * q * models.ROD_LENGTH**4 / (384 * E * I)
    assert ida.expected_deflection(rod, a) == pytest.approx(expected, rel=1e-9)


def test_deflection_tolerance_leaves_the_paper_rod_alone_and_tightens_a_stiff_one():
    """0.1 d_b of the paper's rod (3.2 mm under L w^2 = 1.9e4 m/s^2) is above 1e-2 L
    (3.05 mm), so its tolerances are unchanged; a rod 1e4 times stiffer deflects 1e4
    times less and gets 1e-2 L / (0.1 d_b) = 9.5e3 times tighter ones."""
    for E, ratio in ((2e11, 1.0), (2e15, 1e-2 * models.ROD_LENGTH / 3.2e-7)):
        s = system(coords="1N1C", youngs_modulus=E)
        q, v, _, _ = consistent_state(s, 0.0, *s.model.initial_coordinates())
        f = s.layout.elastic_coordinates("rod")
        length = ida.tolerances(s, q, v, RTOL, "ggl")[f]
        deflection = ida.tolerances(s, q, v, RTOL, "ggl", "deflection")[f]
        np.testing.assert_allclose(deflection / length, 1 / ratio, rtol=2e-2)


def _mid_span_error(youngs_modulus, rtol, elastic_atol, reference):
    """Largest mid-span deflection error over half a revolution, as a fraction of the
    reference run's peak (1N1C, undeformed start: started quasi-static with these
    tolerances a stiff rod still spends most of its steps at BDF order 1,
    flexdae.solve.ida module docstring, "Step controller")."""
    res = models.run_slider_crank(
        coords="1N1C",
        youngs_modulus=youngs_modulus,
        t_end=0.0125,
        dt_out=1e-4,
        rtol=rtol,
        elastic_atol=elastic_atol,
    )
    y = models.slider_crank_probes(res)["mid_y_local"]
    return np.abs(y - reference).max() / np.abs(reference).max()


def test_a_stiff_rod_gets_the_paper_rods_relative_accuracy_with_deflection_tolerances():
    """The issue's check: a rod at E x 1e4 has the same relative accuracy of its
    mid-span deflection history as the paper's rod at the same rtol, against runs at
    rtol 1e-9 (measured 2026-12-18: paper 1.0e-4 / 7.1e-6 at rtol 1e-4 / 1e-5; stiff
    1.1e-4 / 3.6e-5 with "deflection", 1.5e-2 / 1.0e-2 with "length"). Bound: both
    within 10 rtol of their peak with "deflection" (the paper's accuracy: error
    proportional to rtol), and more than 100 rtol off with "length" (the bug this
    option fixes)."""
    refs = {
        E: models.slider_crank_probes(
            models.run_slider_crank(
                coords="1N1C",
                youngs_modulus=E,
                t_end=0.0125,
                dt_out=1e-4,
                rtol=1e-9,
                elastic_atol="deflection",
            )
        )["mid_y_local"]
        for E in (2e11, 2e15)
    }
    for rtol in (1e-4, 1e-5):
        paper = _mid_span_error(2e11, rtol, "deflection", refs[2e11])
        stiff = _mid_span_error(2e15, rtol, "deflection", refs[2e15])
        loose = _mid_span_error(2e15, rtol, "length", refs[2e15])
        print(f"rtol {rtol:.0e}: paper {paper:.2e}, stiff {stiff:.2e}, stiff 'length' {loose:.2e}")
        assert paper < 10 * rtol and stiff < 10 * rtol
        assert loose > 100 * rtol


def test_deflection_tolerance_stops_at_the_round_off_of_the_equations():
    """A rod 1e8 times stiffer than steel at rtol 1e-10 would get elastic atols of
    ~1e-19 m, far below what double precision resolves of terms ~ L (a plate 1e4
    times stiffer than steel failed IDA's error test at t = 0 at atol 1e-17 m): the
    atol of an elastic coordinate moving a node by 1 m per unit stays at
    DEFLECTION_FLOOR x L."""
    s = system(coords="1N1C", youngs_modulus=2e19)
    q, v, _, _ = consistent_state(s, 0.0, *s.model.initial_coordinates())
    f = s.layout.elastic_coordinates("rod")
    aq = ida.tolerances(s, q, v, 1e-10, "ggl", "deflection")[f]
    Psi = s.model.body("rod").modes.translations
    floor = ida.DEFLECTION_FLOOR * models.ROD_LENGTH
    np.testing.assert_allclose(aq * np.abs(Psi).max(axis=0), floor, rtol=1e-12)
