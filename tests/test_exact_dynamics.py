"""Geometrically exact beams in the DAE: conservation, equivalences, the cases.

- energy: a flexible pendulum (pinned, under gravity, released horizontal)
  has no non-conservative force, so T + U + V stays constant
  (``flexdae.post.energy``); its balance error shrinks with rtol;
- the lumped-mass rotations as coordinates (algebraic, ``equations.
  massless_rows``) give the same motion as their exact linear condensation
  for the linear beam (the condensation is exact there);
- at small deflections the three theories agree; the exact rod of the paper's
  slider-crank converges with the mesh.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd
from cases import slider_crank
from flexdae.post.energy import energy_balance


def pendulum(theory, mass, rotations, elements=6):
    """A 1 m steel-density rod (E = 1e9 Pa, d = 2 cm) pinned at node 1 under gravity:
    released horizontal, it bends by ~1 mm at the far end while it swings."""
    beam = fd.Beam(1.0, elements, fd.Section.circle(0.02), fd.Material(1e9, 7800.0), mass=mass)
    modes = fd.mode_set(beam, "Nodal", rotations=rotations)
    return fd.Model("pendulum").add(
        fd.FlexibleBody("beam", modes, beam_theory=theory),
        fd.Revolute("pin", ("beam", 1), ground=(0.0, 0.0)),
        fd.Gravity(),
    )


@pytest.mark.parametrize("mass", ["lumped", "consistent"])
def test_exact_pendulum_conserves_energy(mass):
    """|E - E(0)| / max(T + U) below 1e-7 at rtol 1e-6 and 1e-8 at rtol 1e-8 over 0.5 s
    (measured on 8 elements over 1 s: 2.2e-10 / 4.6e-11 lumped, 5.0e-8 / 2.7e-10
    consistent); the lumped rod's rotations are algebraic coordinates."""
    for rtol, tol in ((1e-6, 1e-7), (1e-8, 1e-8)):
        model = pendulum("exact", mass, "coordinates")
        res = fd.simulate(model, 0.5, rtol=rtol, dt_out=1e-3)
        eb = energy_balance(res, model)
        assert eb["max_error"] < tol, (rtol, eb["max_error"])
    assert res.coordinates("beam")["theta"][-1] < -1.0  # it swung down past 57 degrees


def test_rotations_as_coordinates_equal_their_linear_condensation():
    """Linear lumped beam: the rotations kept as algebraic coordinates reproduce the
    condensed model (same nodal translations to 1e-6 of the deflection, the difference
    being the two integrations' tolerance)."""
    out = {}
    for rotations in ("condensed", "coordinates"):
        res = fd.simulate(pendulum("linear", "lumped", rotations), 0.2, rtol=1e-8, dt_out=1e-3)
        out[rotations] = res.node_positions("beam")
    scale = np.abs(out["condensed"] - out["condensed"][0]).max()
    assert np.abs(out["coordinates"] - out["condensed"]).max() < 1e-6 * scale


def test_index3_with_algebraic_rotations_is_refused_before_integration():
    with pytest.raises(fd.InputError, match="formulation='index3'"):
        fd.simulate(pendulum("exact", "lumped", "coordinates"), 0.01, formulation="index3")


def test_slider_crank_theories_at_low_speed_and_exact_mesh_convergence():
    """300 rpm, 0.02 s (deflection 4e-4 of the rod's length), Nodal 8 consistent: von
    Karman and exact agree to 1e-4 of the peak (measured 1.7e-5: slopes of 1e-3), the
    linear rod differs by 1-6 % (measured 3.5 %; 0.97 % at 100 rpm: the axial force's
    stiffening of bending, which grows with the speed, is what it lacks). And the exact
    rod at 2400 rpm, 0.01 s: 4 and 8 elements within 0.5 % and 0.05 % of 16 (measured
    0.13 % and 0.021 %)."""
    low = {}
    for theory in ("linear", "von-karman", "exact"):
        res = slider_crank.run(
            rpm=300.0,
            t_end=0.02,
            dt_out=1e-4,
            coords="Nodal",
            elements=8,
            mass="consistent",
            beam_theory=theory,
        )
        low[theory] = slider_crank.probes(res)["mid_y_local"]
    peak = np.abs(low["exact"]).max()
    assert np.abs(low["von-karman"] - low["exact"]).max() < 1e-4 * peak
    assert 0.01 < np.abs(low["linear"] - low["exact"]).max() / peak < 0.06
    mesh = {}
    for n in (4, 8, 16):
        res = slider_crank.run(
            t_end=0.01,
            dt_out=1e-4,
            coords="Nodal",
            elements=n,
            mass="consistent",
            beam_theory="exact",
        )
        mesh[n] = slider_crank.probes(res)["mid_y_local"]
    ref = np.abs(mesh[16]).max()
    assert np.abs(mesh[4] - mesh[16]).max() < 5e-3 * ref
    assert np.abs(mesh[8] - mesh[16]).max() < 5e-4 * ref
