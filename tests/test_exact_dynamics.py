"""Geometrically exact beams in the DAE: conservation, equivalences, the cases.

- energy: a flexible pendulum (pinned, under gravity, released horizontal)
  has no non-conservative force, so T + U + V stays constant
  (``flexdae.post.energy``); its balance error shrinks with rtol;
- the lumped-mass rotations as coordinates (algebraic, ``equations.
  massless_rows``) give the same motion as their exact linear condensation
  for the linear beam (the condensation is exact there);
- at small deflections the three theories agree; the exact rod of the paper's
  slider-crank converges with the mesh, the spin-up beam's at second order.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd
from flexdae.cases import slider_crank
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


def test_free_floating_exact_beam_keeps_momentum_and_energy():
    """A free exact beam (lumped mass, rotations as algebraic coordinates; no joint, no
    gravity) spinning at 20 rad/s, struck by a body-frame tip force for its first 5 ms:
    after the blow its linear and angular momentum (sum over the nodal masses, node
    velocities from the coordinates' velocities) stay constant to 1e-7 of their size,
    and over the whole run energy balances the blow's work to 1e-6 of max(T + U)
    (``flexdae.post.energy``). Measured at rtol 1e-9: momentum 1.2e-9 and 1.9e-9,
    angular momentum 1.6e-9, energy 2.6e-7; the blow bends the beam by ~2 cm."""
    beam = fd.Beam(1.0, 6, fd.Section.circle(0.02), fd.Material(1e9, 7800.0))
    modes = fd.mode_set(beam, "Nodal", rotations="coordinates")

    def blow(t):  # a smooth 5 ms pulse (a jump would be a quadrature error of the work)
        return (0.0, 500.0 * np.sin(np.pi * t / 5e-3) ** 2 if t < 5e-3 else 0.0)

    model = fd.Model("free").add(
        fd.FlexibleBody("beam", modes, beam_theory="exact", angular_velocity=20.0),
        fd.PointForce(
            "blow",
            ("beam", beam.n_nodes),
            blow,
            frame="body",
        ),
    )
    res = fd.simulate(model, 0.1, rtol=1e-9, t_out=np.linspace(0, 0.1, 1001))
    eb = energy_balance(res, model)
    assert eb["max_error"] < 1e-6, (eb["max_error"], eb["quadrature_error"])
    # momentum from the nodal masses and velocities: r = R + A s, r' = R' + w B s + A s'
    m_node = np.full(beam.n_nodes, beam.total_mass / beam.elements)
    m_node[[0, -1]] *= 0.5
    c = res.coordinates("beam")
    s = res.deformation("beam")
    s[..., 0] += beam.x[None, :]
    ds = (res.v[:, 3:] @ modes.Psi.T).reshape(len(res.t), -1, 3)[..., :2]
    th, w = c["theta"][:, None], res.v[:, 2][:, None]

    def rotate(x, y):  # A(theta) (x, y)
        return np.cos(th) * x - np.sin(th) * y, np.sin(th) * x + np.cos(th) * y

    rx, ry = rotate(s[..., 0], s[..., 1])
    dx, dy = rotate(ds[..., 0], ds[..., 1])
    vx = res.v[:, [0]] - w * ry + dx
    vy = res.v[:, [1]] + w * rx + dy
    px, py = (m_node * vx).sum(axis=1), (m_node * vy).sum(axis=1)
    X, Y = c["x"][:, None] + rx, c["y"][:, None] + ry
    H = (m_node * (X * vy - Y * vx)).sum(axis=1)
    after = res.t > 6e-3
    scale_p = np.hypot(px, py)[after].max()
    assert np.ptp(px[after]) < 1e-7 * scale_p and np.ptp(py[after]) < 1e-7 * scale_p
    assert np.ptp(H[after]) < 1e-7 * np.abs(H[after]).max()
    assert s[..., 1].std(axis=1).max() > 1e-4  # the blow did bend it


def test_exact_spin_up_converges_at_second_order_with_the_lumped_mesh():
    """Kane's beam spun up to Os = 10 rad/s (tip deflection 28 % of the length), exact
    lumped Nodal 5 / 10 / 20 / 40 elements: the differences of successive meshes in the
    tip history fall as h^2 (lumped mass: O(h^2); measured 2026-12-18 rates 2.01 and
    2.00, differences 2.4e-2, 5.9e-3, 1.5e-3 of the peak), asserted in [1.8, 2.2] (a
    Richardson estimate needs no reference solution). Their h^2 extrapolation of the
    peak, -2.7760 m (measured), is bracketed by the consistent mesh approaching from
    the other side (Nodal 10 / 20 consistent: -2.766 / -2.774 m, docs/theories). rtol
    1e-7 and max_order 2 (A-stable: order 5 is bound by the stiffest axial mode here,
    see solve.ida) keep the time error near 1e-5 of the peak."""
    from flexdae.cases import spin_up_beam

    tips = {}
    for n in (5, 10, 20, 40):
        res = spin_up_beam.run(
            spin_rate=10.0,
            beam_theory="exact",
            coords="Nodal",
            elements=n,
            mass="lumped",
            rtol=1e-7,
            max_order=2,
        )
        tips[n] = res.deformation("beam")[:, -1, 1]
    peak = np.abs(tips[40]).max()
    diff = [np.abs(tips[n] - tips[2 * n]).max() / peak for n in (5, 10, 20)]
    rates = np.log2(np.array(diff[:-1]) / np.array(diff[1:]))
    assert np.all((rates > 1.8) & (rates < 2.2)), (diff, rates)
    extrapolated = tips[40].min() + (tips[40].min() - tips[20].min()) / 3
    assert -2.79 < extrapolated < -2.766


@pytest.mark.parametrize(
    "mass, t_end, tol",
    [
        ("consistent", 5.0, 1e-7),
        pytest.param("consistent", 20.0, 2e-7, marks=pytest.mark.slow),
        pytest.param("lumped", 20.0, 2e-8, marks=pytest.mark.slow),
    ],
)
def test_exact_pendulum_energy_stays_balanced_over_a_long_run(mass, t_end, tol):
    """The exact pendulum swinging for 5 s (CI) and 20 s (slow; about 10 swings of
    ~1.3 s) at rtol 1e-6: |E - E(0)| / max(T + U) stays below tol at every output, the
    error does not grow with the run's length beyond the tolerance's reach
    (measured 2026-12-18 at 20 s: consistent 7.0e-8, lumped 6.3e-9, against 1.6e-8 and
    3.7e-10 at 1 s)."""
    model = pendulum("exact", mass, "coordinates")
    res = fd.simulate(model, t_end, rtol=1e-6, dt_out=1e-3)
    eb = energy_balance(res, model)
    assert eb["max_error"] < tol, eb["max_error"]
    theta = res.coordinates("beam")["theta"]
    assert theta.min() < -2.5 and theta[len(theta) // 2 :].max() > -0.7  # it keeps swinging
