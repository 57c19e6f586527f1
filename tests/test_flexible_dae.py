"""Flexible bodies in the DAE: rigid limit, axial ringing, modal = nodal, invariants.

Each test states its independent reference: a rigid-rod slider-crank (checked
against closed-form Newton-Euler in test_rigid_slider_crank.py), a lumped
axial spring-mass chain, the nodal model itself for a complete modal basis,
conservation laws of a free or conservative system, and the other DAE
formulation.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

import flexdae as fd
from flexdae.dae.system import System
from tests import models

OMEGA = 2400 * 2 * np.pi / 60  # crank speed [rad/s]
REV = 2 * np.pi / OMEGA  # 0.025 s
R, L, MR = models.CRANK_LENGTH, models.ROD_LENGTH, models.ROD_MASS


def rigid_slider_crank() -> fd.Model:
    """The case with a rigid rod of the same lumped mass distribution and load.

    Four equal lumped elements put m/8 at the ends and m/4 at the three inner
    nodes, so the rigid rod's inertia about its centre is
    2 (m/8)(l/2)^2 + 2 (m/4)(l/4)^2 = 3 m l^2 / 32; the load 3 m g acts at
    node 2, l/4 from the crank pin.
    """
    return fd.Model("rigid_slider_crank").add(
        fd.RigidBody(
            "crank",
            models.CRANK_MASS,
            models.CRANK_INERTIA,
            points={"O": (-R / 2, 0), "A": (R / 2, 0)},
            position=(R / 2, 0),
        ),
        fd.RigidBody(
            "rod",
            MR,
            3 / 32 * MR * L**2,
            points={"A": (-L / 2, 0), "B": (L / 2, 0), "node2": (-L / 4, 0)},
            position=(R + L / 2, 0),
        ),
        fd.RigidBody("slider", models.SLIDER_MASS, models.SLIDER_INERTIA, position=(R + L, 0)),
        fd.Revolute("O", ("crank", "O"), ground=(0.0, 0.0)),
        fd.Revolute("A", ("crank", "A"), ("rod", "A")),
        fd.Revolute("B", ("rod", "B"), ("slider", "cm")),
        fd.Prismatic("slide", ("slider", "cm")),
        fd.Driver("drive", "crank", fd.Motion.constant_speed(OMEGA)),
        fd.PointForce("load", ("rod", "node2"), (0.0, -3 * MR * models.GRAVITY)),
    )


def rod_reaction_B(res: fd.Results) -> np.ndarray:
    """Force ON the rod BY the slider in the rod frame, shape (T, 2) [N]."""
    return res.reaction("B", on="rod", frame="body")


def with_rod_damping(model: fd.Model, zeta: float) -> fd.Model:
    """The same model with modal damping ratio zeta in every mode of the rod."""
    rod = model.body("rod")
    damped = fd.FlexibleBody(
        "rod", rod.modes, damping=fd.Damping.modal(zeta), position=rod.position, angle=rod.angle
    )
    model.bodies[[b.name for b in model.bodies].index("rod")] = damped
    return model


# ---------------------------------------------------------------------------
# (a) the rigid limit
# ---------------------------------------------------------------------------
STIFF = 1e4  # E raised 10^4 times: first bending frequency 8.5e4 rad/s = 340 x crank speed


@pytest.fixture(scope="module")
def rigid_run():
    return fd.simulate(rigid_slider_crank(), REV, rtol=1e-9, dt_out=REV / 250)


def test_quasi_static_start_does_not_ring(rigid_run):
    """1N1C rod, E x 1e4, undamped, initial="quasi-static": the rigid reactions.

    The quasi-static start puts the elastic coordinates on the quasi-static
    motion (displacements and their time derivative); the rod's bending
    frequency is 340x the crank speed, so an undamped rod has almost nothing
    to ring with: within 0.5 % of the rigid rod's reaction amplitudes over a
    revolution (measured 2026-12-18: 2.8e-4 in x, 1.7e-3 in y), where the
    undeformed start rings at 0.3 % / 1.7 % (next test). Without the ringing
    IDA takes fewer steps (measured 6,072 against 13,773). How many fewer is
    not repeatable: BDF orders 3-5 are unstable on the undamped 13.5 and 56 kHz
    modes once h w > 0.5 (``flexdae.solve.ida``), and whether IDA's order
    selection strays there depends on its step sequence (measured at rtol
    0.7e-6 ... 1.5e-6: 1,194 to 7,214 steps, and 938 to 7,747 with IDA's own
    controller); at max_order=2 (A-stable) it is 831 steps.
    """
    stiff = models.slider_crank(coords="1N1C", youngs_modulus=2e11 * STIFF)
    runs = {
        init: fd.simulate(stiff, REV, rtol=1e-6, dt_out=REV / 250, initial=init)
        for init in ("quasi-static", "undeformed")
    }
    ref = rod_reaction_B(rigid_run)
    amp = np.abs(ref).max(axis=0)
    err = np.abs(rod_reaction_B(runs["quasi-static"]) - ref).max(axis=0) / amp
    assert np.all(err < 5e-3)
    assert runs["quasi-static"].stats["steps"] < runs["undeformed"].stats["steps"]


def test_stiff_modal_rod_reproduces_rigid_reactions(rigid_run):
    """1N1C rod, E x 1e4, undeformed start: rod-slider reactions = rigid rod's.

    An undamped rod started undeformed rings for ever with a force amplitude
    of the order of its quasi-static elastic forces, whatever E is (the
    ringing displacement scales as 1/E, the stiffness as E): measured 0.3 %
    (x) and 1.7 % (y) of the amplitudes over a revolution, undamped. So the rod
    gets modal damping zeta = 0.05 (decay time 1/(zeta w1) = 0.2 ms), which
    changes the quasi-static response by ~2 zeta w/w1 ~ 3e-4 of the elastic
    part only. Expected: within 0.5 % of the amplitudes over the whole
    revolution (measured 0.42-0.46 %, at t = 0.1 ms, the start-up transient) and
    within 0.05 % once the transient has decayed, t >= 5 ms (measured at
    rtol 1e-7: 4e-6 to 9e-6 in x, 3e-5 to 5e-5 in y for rtol 0.9..1.1e-7 and
    every backend). At rtol 1e-6 this stiff, damped rod is at the edge of
    IDA's Newton convergence: step counts 500 to 3800 and late errors 1e-4 to
    8e-4 for rtol 0.9..1.1e-6, depending on round-off; hence rtol 1e-7 here.
    """
    model = with_rod_damping(models.slider_crank(coords="1N1C", youngs_modulus=2e11 * STIFF), 0.05)
    res = fd.simulate(model, REV, rtol=1e-7, dt_out=REV / 250, initial="undeformed")
    ref = rod_reaction_B(rigid_run)
    got = rod_reaction_B(res)
    amp = np.abs(ref).max(axis=0)
    # the amplitudes: slider inertia m_s r w^2 (1 + r/l) = 546 N axially
    assert amp[0] == pytest.approx(models.SLIDER_MASS * R * OMEGA**2 * (1 + R / L), rel=1e-3)
    err = np.abs(got - ref) / amp
    late = res.t >= 0.005
    print(f"whole run {err.max(axis=0)}, t >= 5 ms {err[late].max(axis=0)} of the amplitudes")
    assert np.all(err.max(axis=0) < 5e-3)
    assert np.all(err[late].max(axis=0) < 5e-4)


def test_stiff_nodal_rod_quasi_static_start_is_rigid(rigid_run):
    """Nodal rod, E x 1e4, initial="quasi-static": the t0 reactions are the rigid rod's.

    At t0 the quasi-static elastic state carries the rigid-body loads (its
    q_f'' = 0), so the rod-slider force differs from the rigid one only by the
    deformed geometry, O(deflection / length) ~ 1e-8; asserted to 1e-6 of the
    amplitude. (Integrating this Nodal rod over a revolution is not a unit
    test: its axial modes at 5e6 rad/s make IDA take ~1e5 steps per ms.) The
    undeformed start, by contrast, carries no axial force at all at t0: the
    whole axial load is missing (see test_nodal_undeformed_start_rings_axially).
    """
    ref = rod_reaction_B(rigid_run)[0]
    amp = np.abs(rod_reaction_B(rigid_run)).max(axis=0)
    model = models.slider_crank(coords="Nodal", youngs_modulus=2e11 * STIFF)
    res = fd.simulate(model, 1e-7, rtol=1e-6, t_out=[0.0, 1e-7], initial="quasi-static")
    np.testing.assert_allclose(rod_reaction_B(res)[0], ref, rtol=0, atol=1e-6 * amp.max())
    und = fd.simulate(model, 1e-7, rtol=1e-6, t_out=[0.0, 1e-7], initial="undeformed")
    assert abs(rod_reaction_B(und)[0, 0]) < 1e-9 * amp[0]


# ---------------------------------------------------------------------------
# (b) Nodal from the undeformed start rings axially
# ---------------------------------------------------------------------------
def test_nodal_undeformed_start_rings_axially():
    """The paper's Nodal rod started undeformed vs started quasi-static.

    The undeformed start misses the quasi-static axial force at t0 (546 N,
    the slider's inertia), so the difference of the two runs' rod-frame x
    reactions at B is an undamped axial free vibration starting from
    -546 N. Reference: the lumped axial chain of the rod (nodes 2..5, masses
    m/4, m/4, m/4, m/8 + m_slider, springs EA/l_e, node 1 held by the crank
    pin, whose motion is prescribed), started from minus the quasi-static
    axial displacements of the nodes, with the slider force
    -m_s u5''(t) = -m_s sum_k w_k^2 phi_k5 a_k cos(w_k t). Its first mode
    (1.8e4 rad/s) carries 600 N, the others 93 N, so the ringing amplitude is
    24 % above the initial mismatch. Over 0.8 ms (2.3 periods of the first
    mode) expected: ringing amplitude and time history to 8 % (see the note at
    the assertions; the chain also ignores the rod's slow rotation).
    """
    T, n = 8e-4, 400
    runs = {
        init: fd.simulate(
            models.slider_crank(coords="Nodal"), T, rtol=1e-6, dt_out=T / n, initial=init
        )
        for init in ("quasi-static", "undeformed")
    }
    t = runs["undeformed"].t
    f_qs = rod_reaction_B(runs["quasi-static"])[:, 0]
    dev = rod_reaction_B(runs["undeformed"])[:, 0] - f_qs
    mismatch = f_qs[0]
    assert mismatch == pytest.approx(models.SLIDER_MASS * R * OMEGA**2 * (1 + R / L), rel=1e-3)
    assert dev[0] == pytest.approx(-mismatch, rel=1e-9)

    u0 = runs["quasi-static"].deformation("rod")[0, 1:, 0]  # axial, nodes 2..5 [m]
    sec = fd.Section.circle(models.ROD_DIAMETER)
    k = 2e11 * sec.area / (L / 4)
    Mc = np.diag([MR / 4, MR / 4, MR / 4, MR / 8 + models.SLIDER_MASS])
    Kc = k * (np.diag([2.0, 2.0, 2.0, 1.0]) - np.diag([1.0] * 3, 1) - np.diag([1.0] * 3, -1))
    w2, V = sla.eigh(Kc, Mc)  # mass-normalised modes
    # the quasi-static start moves on the quasi-static motion: its (small) axial
    # elastic velocities enter the difference as an initial velocity -u0'
    qs = runs["quasi-static"]
    rod = qs.bodies["rod"]
    u0dot = (qs.v[0, rod.slice][3:] @ rod.Psi.T)[0::3][1:]  # axial, nodes 2..5 [m/s]
    w = np.sqrt(w2)
    a = V.T @ Mc @ (-u0)
    b = V.T @ Mc @ (-u0dot) / w
    c = models.SLIDER_MASS * V[3] * w2 * a  # slider force per mode [N], cosine part
    s = models.SLIDER_MASS * V[3] * w2 * b  # sine part
    assert c.sum() == pytest.approx(-mismatch, rel=1e-6)  # the chain sees the same mismatch
    pred = (
        c[None, :] * np.cos(w[None, :] * t[:, None]) + s[None, :] * np.sin(w[None, :] * t[:, None])
    ).sum(axis=1)

    ringing = (dev.max() - dev.min()) / 2
    predicted = (pred.max() - pred.min()) / 2
    print(
        f"mismatch {mismatch:.1f} N, ringing {ringing:.1f} N, chain {predicted:.1f} N, "
        f"first axial mode {np.sqrt(w2[0]):.0f} rad/s, history error "
        f"{np.abs(dev - pred).max() / predicted:.2e}"
    )
    # The two runs also differ in bending: one starts on the quasi-static
    # bending motion, the other at rest, and the paper's rod bends at only 3.4x
    # the crank speed, so neither is quasi-static in bending; the Coriolis terms
    # couple that difference into the axial force, which the pure axial chain
    # misses. Measured 2026-12-14: ringing 676 N vs chain 640 N (5.7 %), history
    # 6.2 % of the amplitude (0.3 % and 1.3 % while the quasi-static start had
    # zero elastic velocities, i.e. no bending difference).
    assert ringing == pytest.approx(predicted, rel=0.08)
    assert ringing == pytest.approx(np.hypot(c, s).sum(), rel=0.10)
    assert np.abs(dev - pred).max() < 0.08 * predicted


# ---------------------------------------------------------------------------
# (c) all normal modes = nodal
# ---------------------------------------------------------------------------
def slider_crank_with(modes: fd.ModeSet) -> fd.Model:
    """The case's slider-crank with a rod of the given mode set (any mesh).

    The load 3 m g acts at node 2 (mid-span of a 2-element rod).
    """
    return fd.Model("slider_crank").add(
        fd.RigidBody(
            "crank",
            models.CRANK_MASS,
            models.CRANK_INERTIA,
            points={"O": (-R / 2, 0), "A": (R / 2, 0)},
            position=(R / 2, 0),
        ),
        fd.FlexibleBody("rod", modes, position=(R, 0)),
        fd.RigidBody("slider", models.SLIDER_MASS, models.SLIDER_INERTIA, position=(R + L, 0)),
        fd.Revolute("O", ("crank", "O"), ground=(0.0, 0.0)),
        fd.Revolute("A", ("crank", "A"), ("rod", 1)),
        fd.Revolute("B", ("rod", modes.beam.n_nodes), ("slider", "cm")),
        fd.Prismatic("slide", ("slider", "cm")),
        fd.Driver("drive", "crank", fd.Motion.constant_speed(OMEGA)),
        fd.PointForce("load", ("rod", 2), (0.0, -3 * MR * models.GRAVITY)),
    )


def test_complete_modal_basis_equals_nodal():
    """A 2-element rod: "Nodal" (lumped, rotations condensed) has 3 coordinates
    (2x, 2y, 3x), "3N" spans the same space, and the FFRF equations are
    invariant under a constant change of elastic coordinates. Expected: the
    same mid-span deflection history to 1e-6 of its amplitude at rtol 1e-8
    (measured 3.4e-7) and the same reactions to 2e-3 (measured 7e-4: the
    quasi-static start leaves this 2-element rod a small axial ringing, whose
    integration error K q_f amplifies; 8e-6 when that start had zero elastic
    velocities).
    """
    sec = fd.Section.circle(models.ROD_DIAMETER)
    beam = fd.Beam(L, 2, sec, fd.Material(2e11, MR / (L * sec.area)))
    T = 0.005
    runs, sets = {}, {}
    for coords in ("Nodal", "3N"):
        sets[coords] = fd.mode_set(beam, coords)
        res = fd.simulate(
            slider_crank_with(sets[coords]), T, rtol=1e-8, dt_out=T / 100, initial="quasi-static"
        )
        runs[coords] = {
            "mid_y": res.deformation("rod")[:, 1, 1],
            "reaction": rod_reaction_B(res),
            "torque": res.reaction_moment("drive", on="crank"),
        }
    assert sets["Nodal"].size == sets["3N"].size == 3
    assert sets["Nodal"].labels == ("2x", "2y", "3x")
    np.testing.assert_allclose(sets["3N"].frequencies, sets["Nodal"].frequencies, rtol=1e-10)
    a, b = runs["Nodal"], runs["3N"]
    amp = np.abs(a["mid_y"]).max()
    assert amp > 1e-3  # a real deflection, several mm
    err = np.abs(b["mid_y"] - a["mid_y"]).max() / amp
    print(f"mid-span deflection, 3N vs Nodal: {err:.1e} of the amplitude {amp:.3e} m")
    assert err < 1e-6
    for key in ("reaction", "torque"):
        scale = np.abs(a[key]).max()
        np.testing.assert_allclose(b[key], a[key], rtol=0, atol=2e-3 * scale)


# ---------------------------------------------------------------------------
# (d) a free flexible beam keeps momentum and energy
# ---------------------------------------------------------------------------
def test_free_beam_conserves_momentum_and_energy():
    """A free nodal beam thrown spinning: linear and angular momentum and energy.

    No joints, no loads. Momenta from the mass matrix, for lumped mass points
    r_k = R + A s_k:

        p = sum m_k r_k' = (M v)[0:2]
        H_O = sum m_k r_k x r_k' = R x p + (M v)[2]

    since (M v)[2] = dT/dtheta' = sum m_k (B s_k) . r_k' = sum m_k (A s_k) x r_k'
    (B s = Itilde A s and (Itilde a) . w = a x w). At t0 the beam is rigid and
    undeformed: p0 = m v_cm, H0 = m r_cm x v_cm + I_cm w with I_cm = 11/108 m L^2
    for three lumped elements, E0 = m |v_cm|^2 / 2 + I_cm w^2 / 2. The spin
    stretches it (centrifugal axial ringing, Coriolis bending). Expected at rtol
    1e-8: drifts below 1e-7 (measured p 8e-9, H 8e-9, E 1e-8).
    """
    length, w = 1.0, 10.0
    sec = fd.Section.circle(0.02)
    beam = fd.Beam(length, 3, sec, fd.Material(2e8, 7800.0))
    R0, th0, V0 = np.array([0.3, -0.2]), 0.4, np.array([1.0, 0.5])
    model = fd.Model("free_beam").add(
        fd.FlexibleBody(
            "beam",
            fd.mode_set(beam, "Nodal"),
            position=R0,
            angle=th0,
            velocity=V0,
            angular_velocity=w,
        )
    )
    T = 0.4
    res = fd.simulate(model, T, rtol=1e-8, dt_out=T / 200)
    system = System(model)
    Mv = np.array([system.mass(q) @ v for q, v in zip(res.q, res.v)])
    p = Mv[:, :2]
    Rt = res.q[:, :2]
    H = Rt[:, 0] * p[:, 1] - Rt[:, 1] * p[:, 0] + Mv[:, 2]
    E = res.total_energy

    m = beam.total_mass
    e = np.array([np.cos(th0), np.sin(th0)])
    r_cm = R0 + length / 2 * e
    v_cm = V0 + w * length / 2 * np.array([-e[1], e[0]])
    I_cm = 11 / 108 * m * length**2
    np.testing.assert_allclose(p[0], m * v_cm, rtol=1e-12)
    assert H[0] == pytest.approx(m * (r_cm[0] * v_cm[1] - r_cm[1] * v_cm[0]) + I_cm * w, rel=1e-12)
    assert E[0] == pytest.approx(0.5 * m * v_cm @ v_cm + 0.5 * I_cm * w**2, rel=1e-12)

    assert res.energy["strain"].max() > 1e-4 * E[0]  # it does deform (measured 4.6e-4)
    dp = np.abs(p - p[0]).max() / np.linalg.norm(p[0])
    dH = np.abs(H - H[0]).max() / abs(H[0])
    dE = np.abs(E - E[0]).max() / E[0]
    print(f"free beam drifts: p {dp:.1e}, H {dH:.1e}, E {dE:.1e}")
    assert dp < 1e-7 and dH < 1e-7 and dE < 1e-7


# ---------------------------------------------------------------------------
# (e) a flexible pendulum keeps its energy
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("coords", ["Nodal", "2N1A"])
def test_flexible_pendulum_conserves_energy(coords):
    """The paper's rod, softened to E = 2e8 Pa (first mode 27 rad/s, near the
    swing's 7 rad/s, so it bends visibly), pinned at node 1 and released
    horizontal under gravity; it swings through the bottom to the far side in
    0.5 s. Kinetic + strain + gravity potential is conserved by the equations
    (undamped, holonomic, scleronomic). Expected at rtol 1e-8: drift below
    1e-7 of m g L/2 (measured 4e-11 Nodal, 9e-10 2N1A), while the strain energy
    reaches ~1 % of m g L/2.
    """
    sec = fd.Section.circle(models.ROD_DIAMETER)
    beam = fd.Beam(L, 4, sec, fd.Material(2e8, MR / (L * sec.area)))
    model = fd.Model("flexible_pendulum").add(
        fd.FlexibleBody("rod", fd.mode_set(beam, coords)),
        fd.Revolute("O", ("rod", 1), ground=(0.0, 0.0)),
        fd.Gravity(),
    )
    res = fd.simulate(model, 0.5, rtol=1e-8, dt_out=0.5 / 200)
    scale = MR * 9.81 * L / 2
    E = res.total_energy
    assert E[0] == pytest.approx(0.0, abs=1e-15)  # horizontal at the pin's height, at rest
    assert res.coordinates("rod")["theta"].min() < -3.0  # it swung to the far side
    assert res.energy["strain"].max() > 5e-3 * scale
    drift = np.abs(E - E[0]).max() / scale
    print(f"{coords}: flexible pendulum energy drift {drift:.1e} m g L/2")
    assert drift < 1e-7


# ---------------------------------------------------------------------------
# (f) index 3 and GGL agree
# ---------------------------------------------------------------------------
def test_index3_and_ggl_agree_on_flexible_slider_crank():
    """The paper's case (1N1C, undeformed start), one revolution at rtol 1e-8.

    Measured differences, relative to the amplitudes: mid-span deflection
    1.8e-5, rod-frame reactions 1e-5 (x) and 2.4e-5 (y), crank torque 1.6e-5,
    slider x 1.5e-9. Against a GGL run at rtol 1e-10 the GGL errors are
    3e-8 / 2e-7 / 7e-7, so the difference is index 3's error (its velocities
    are neither error-tested nor in the Newton convergence test, solve.py).
    Asserted: 1e-4 of the amplitudes, 1e-7 for the slider position.
    """
    out = {
        f: models.slider_crank_probes(
            fd.simulate(
                models.slider_crank(coords="1N1C"), REV, rtol=1e-8, dt_out=REV / 100, formulation=f
            )
        )
        for f in ("ggl", "index3")
    }
    for key, tol in (
        ("mid_y_local", 1e-4),
        ("reaction_x_local", 1e-4),
        ("reaction_y_local", 1e-4),
        ("crank_torque", 1e-4),
        ("slider_x", 1e-7),
    ):
        a, b = out["ggl"][key], out["index3"][key]
        amp = np.abs(a).max()
        diff = np.abs(a - b).max() / amp
        print(f"{key}: amplitude {amp:.4g}, |ggl - index3| / amplitude {diff:.1e}")
        assert diff < tol, key
