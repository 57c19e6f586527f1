"""Applied torques (``fd.Torque``): constant, of time, of the state, and between bodies.

Rotors pinned at their centres spin up under each kind of torque; their
angles and rates are held to the closed forms of J w' = M(t, w), and the work
of the torques to the kinetic energy they give (``energy_balance``).
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd
from flexdae.dae.system import System
from flexdae.post.energy import energy_balance

J1, J2 = 0.02, 0.05  # kg m^2
M0 = 0.3  # N m
T_END = 1.0


def _rotors(*torques, second=False) -> fd.Model:
    """Disc 'a' (and 'b') pinned at its centre to the ground, at rest."""
    parts = [
        fd.RigidBody("a", 1.0, J1, position=(0.0, 0.0)),
        fd.Revolute("pa", ("a", "cm"), ground=(0.0, 0.0)),
    ]
    if second:
        parts += [
            fd.RigidBody("b", 2.0, J2, position=(1.0, 0.0)),
            fd.Revolute("pb", ("b", "cm"), ground=(1.0, 0.0)),
        ]
    return fd.Model("rotors").add(*parts, *torques)


def _run(model):
    return fd.simulate(model, T_END, dt_out=1e-3, rtol=1e-10)


def test_constant_torque():
    """theta = M t^2 / (2 J), w = M t / J; the work M theta equals the kinetic energy."""
    model = _rotors(fd.Torque("motor", "a", M0))
    r = _run(model)
    c, t = r.coordinates("a"), r.t
    np.testing.assert_allclose(c["theta"], M0 * t**2 / (2 * J1), rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(r.velocities("a")["theta"], M0 * t / J1, rtol=1e-7, atol=1e-9)
    eb = energy_balance(r, model)
    assert eb["max_error"] < 1e-7
    assert eb["work_applied"][-1] == pytest.approx(M0 * c["theta"][-1], rel=1e-6)


def test_torque_of_time():
    """M = M0 sin(W t): w = M0 (1 - cos W t) / (J W)."""
    W = 7.0
    r = _run(_rotors(fd.Torque("motor", "a", lambda t: M0 * np.sin(W * t))))
    expected = M0 * (1 - np.cos(W * r.t)) / (J1 * W)
    np.testing.assert_allclose(r.velocities("a")["theta"], expected, rtol=1e-6, atol=1e-8)


def test_torque_of_the_state():
    """A motor's torque-speed line M = M0 (1 - w / w0): w = w0 (1 - exp(-M0 t / (J w0)))."""
    w0 = 20.0
    model = _rotors(fd.Torque("motor", "a", lambda t, angle, rate: M0 * (1 - rate / w0)))
    r = _run(model)
    expected = w0 * (1 - np.exp(-M0 * r.t / (J1 * w0)))
    np.testing.assert_allclose(r.velocities("a")["theta"], expected, rtol=1e-6, atol=1e-8)
    assert energy_balance(r, model)["max_error"] < 1e-7


def test_torque_between_two_bodies():
    """+M on a, -M on b: J1 w1 + J2 w2 stays 0 (angular momentum), w1 = M t / J1."""
    r = _run(_rotors(fd.Torque("actuator", "a", M0, reaction="b"), second=True))
    w1, w2 = r.velocities("a")["theta"], r.velocities("b")["theta"]
    np.testing.assert_allclose(w1, M0 * r.t / J1, rtol=1e-7, atol=1e-9)
    assert np.abs(J1 * w1 + J2 * w2).max() < 1e-9 * J1 * w1.max()


def test_state_torque_jacobian_matches_central_differences():
    """The residual's Jacobian with a state-dependent torque between two bodies equals
    central differences of the residual (both formulations)."""
    model = _rotors(
        fd.Torque("t", "a", lambda t, angle, rate: np.sin(angle) + 0.3 * rate**2, reaction="b"),
        second=True,
    )
    system = System(model)
    rng = np.random.default_rng(3)
    for form in ("index3", "ggl"):
        N = system.layout.size(form)
        y, yp = rng.normal(size=N), rng.normal(size=N)
        res = system.residual_function(form)
        jac = system.jacobian_function(form)
        JJ = np.empty((N, N))
        jac(0.2, y, yp, None, 3.0, JJ)
        num = np.empty((N, N))
        for k in range(N):
            h = 1e-6
            rp, rm = np.empty(N), np.empty(N)
            d = np.zeros(N)
            d[k] = h
            res(0.2, y + d, yp + 3.0 * d, rp)
            res(0.2, y - d, yp - 3.0 * d, rm)
            num[:, k] = (rp - rm) / (2 * h)
        np.testing.assert_allclose(JJ, num, atol=1e-6 * np.abs(num).max())


def test_bad_torques_are_refused_before_integrating():
    with pytest.raises(fd.InputError, match="torque 'm'.*2 positional"):
        fd.Torque("m", "a", lambda t, w: 1.0)
    with pytest.raises(fd.InputError, match="torque 'm'.*torque\\(t = 0\\) must be finite"):
        fd.Torque("m", "a", lambda t: np.inf)
    with pytest.raises(fd.ModelError, match="torque 'm': no body 'c'"):
        System(_rotors(fd.Torque("m", "a", 1.0, reaction="c")))
