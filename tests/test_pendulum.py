"""Rigid compound pendulum: closed-form period, energy conservation, rod tension.

The bob is a RigidBody of mass m and centroidal inertia J = 0.1 m L^2 with a
point "pin" at (0, L) in its frame, pinned to the ground at the origin under
gravity g. With the body angle theta (0: hanging straight down) its equation
of motion is

    I_O theta'' = -m g L sin(theta),    I_O = J + m L^2,

whose period is (e.g. Goldstein, Classical Mechanics, sec. 3.6, for the
simple pendulum; the compound pendulum has L_eff = I_O / (m L))

    T = 4 sqrt(I_O / (m g L)) K(k),  k = sin(theta0 / 2)   (complete elliptic integral)
      = T0 (1 + theta0^2/16 + 11 theta0^4/3072 + ...),  T0 = 2 pi sqrt(I_O / (m g L)).

scipy.special.ellipk takes the parameter m = k^2.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import ellipk

import flexdae as fd
from flexdae.mbs.bodies import rot

M, L, G = 2.0, 0.8, 9.81  # kg, m, m/s^2
J = 0.1 * M * L**2  # kg m^2 about the centre of mass
I_O = J + M * L**2  # about the pin
T0 = 2 * np.pi * np.sqrt(I_O / (M * G * L))  # small-amplitude period [s]


def pendulum(theta0: float) -> fd.Model:
    """The bob at angle theta0, at rest, its pin at the origin."""
    position = -rot(theta0) @ np.array([0.0, L])
    return fd.Model("pendulum").add(
        fd.RigidBody("bob", M, J, points={"pin": (0.0, L)}, position=position, angle=theta0),
        fd.Revolute("O", ("bob", "pin"), ground=(0.0, 0.0)),
        fd.Gravity((0.0, -G)),
    )


def exact_period(theta0: float) -> float:
    return 4 * np.sqrt(I_O / (M * G * L)) * ellipk(np.sin(theta0 / 2) ** 2)


def zero_crossings(t, th, w) -> np.ndarray:
    """Times where theta changes sign, from the cubic Hermite interpolant of (theta, theta')."""
    out = []
    for k in np.flatnonzero(np.sign(th[:-1]) * np.sign(th[1:]) < 0):
        h = t[k + 1] - t[k]
        s = th[k] / (th[k] - th[k + 1])
        for _ in range(30):  # Newton on the Hermite cubic in s in [0, 1]
            p = (
                (2 * s**3 - 3 * s**2 + 1) * th[k]
                + (s**3 - 2 * s**2 + s) * h * w[k]
                + (-2 * s**3 + 3 * s**2) * th[k + 1]
                + (s**3 - s**2) * h * w[k + 1]
            )
            dp = (
                (6 * s**2 - 6 * s) * th[k]
                + (3 * s**2 - 4 * s + 1) * h * w[k]
                + (-6 * s**2 + 6 * s) * th[k + 1]
                + (3 * s**2 - 2 * s) * h * w[k + 1]
            )
            s -= p / dp
        out.append(t[k] + s * h)
    return np.array(out)


def measured_period(res: fd.Results) -> float:
    """Twice the mean interval between successive zero crossings of theta."""
    c = res.coordinates("bob")
    w = res.v[:, res.bodies["bob"].slice][:, 2]
    tc = zero_crossings(res.t, c["theta"], w)
    assert tc.size >= 4, f"only {tc.size} zero crossings"
    return 2 * float(np.mean(np.diff(tc)))


@pytest.mark.parametrize("formulation", ["ggl", "index3"])
def test_small_amplitude_period(formulation):
    """theta0 = 0.01 rad: T0 (1 + theta0^2/16 + 11 theta0^4/3072) to 1e-5.

    Measured at rtol 1e-8: GGL -9e-7, index 3 +1.4e-6.
    """
    theta0 = 0.01
    expected = T0 * (1 + theta0**2 / 16 + 11 * theta0**4 / 3072)
    assert expected == pytest.approx(exact_period(theta0), rel=1e-12)  # the series is converged
    res = fd.simulate(
        pendulum(theta0), 2.3 * T0, formulation=formulation, rtol=1e-8, dt_out=T0 / 40
    )
    T = measured_period(res)
    print(f"{formulation}: small-amplitude T = {T:.9f} s, expected {expected:.9f} s")
    assert T == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("formulation, tol", [("ggl", 1e-5), ("index3", 2e-4)])
def test_large_amplitude_period(formulation, tol):
    """theta0 = 2 rad: T = 4 sqrt(I_O/(m g L)) K(sin 1) (30 % longer than T0).

    Measured at rtol 1e-8: GGL 2e-7, index 3 5e-5 (index 3 error-controls only
    the positions, solve.py).
    """
    theta0 = 2.0
    expected = exact_period(theta0)
    assert expected / T0 == pytest.approx(1.32890, abs=1e-5)  # 2 K(sin 1) / pi, tabulated
    res = fd.simulate(
        pendulum(theta0), 2.3 * expected, formulation=formulation, rtol=1e-8, dt_out=expected / 40
    )
    T = measured_period(res)
    print(f"{formulation}: 2-rad T = {T:.9f} s, elliptic integral {expected:.9f} s")
    assert T == pytest.approx(expected, rel=tol)


def test_energy_drift_100_periods():
    """Total energy over 100 small periods at rtol 1e-8.

    GGL: |E - E0| < 1e-6 m g L (measured 1.6e-7 m g L). Relative to the
    oscillation energy m g L (1 - cos theta0) = 5e-5 m g L that is 3.2e-3:
    BDF's numerical damping over 6000 steps; asserted below 1e-2.
    Index 3 is printed and only loosely bounded, 1e-5 m g L (measured 4.0e-7
    m g L = 8.0e-3 of the oscillation energy, with a velocity-constraint drift
    15 times that of GGL).
    """
    theta0 = 0.01
    e_scale = M * G * L
    e_osc = e_scale * (1 - np.cos(theta0))
    out = {}
    for formulation in ("ggl", "index3"):
        res = fd.simulate(
            pendulum(theta0), 100 * T0, formulation=formulation, rtol=1e-8, dt_out=T0 / 4
        )
        E = res.total_energy
        # the initial energy is the potential -m g L cos(theta0) about the pin
        assert E[0] == pytest.approx(-e_scale * np.cos(theta0), rel=1e-12)
        drift = float(np.abs(E - E[0]).max())
        out[formulation] = drift
        print(
            f"{formulation}: energy drift over 100 periods {drift / e_scale:.2e} m g L "
            f"= {drift / e_osc:.2e} of the oscillation energy; max |Phi| "
            f"{res.drift['position'].max():.1e} m, "
            f"max |Phi_q v| {res.drift['velocity'].max():.1e} m/s"
        )
    assert out["ggl"] < 1e-6 * e_scale
    assert out["ggl"] < 1e-2 * e_osc
    assert out["index3"] < 1e-5 * e_scale


def test_rod_tension_and_shear():
    """Pin force on the bob in its frame vs Newton-Euler of the compound pendulum.

    With the body frame's y axis along the rod (from the centre of mass to the
    pin) and its x axis normal to it, the centre of mass moves on a circle of
    radius L, so the pin force F (plus gravity) gives

        F_y = m (g cos(theta) + L theta'^2)                 (tension)
        F_x = m L theta'' + m g sin(theta) = m g sin(theta) J / I_O

    using theta'' = -(m g L / I_O) sin(theta): the pin carries the part of the
    weight's normal component that the centroidal inertia J resists. With the
    energy integral theta'^2 = 2 m g L (cos theta - cos theta0) / I_O the
    expected values depend only on theta, not on the integrated velocity.
    Tolerance 1e-6 of m g (the multipliers are algebraic in (q, v); measured ~1e-9).
    """
    theta0 = 1.0
    T = exact_period(theta0)
    res = fd.simulate(pendulum(theta0), 1.05 * T, formulation="ggl", rtol=1e-8, dt_out=T / 50)
    th = res.coordinates("bob")["theta"]
    w2 = 2 * M * G * L * (np.cos(th) - np.cos(theta0)) / I_O
    tension = M * (G * np.cos(th) + L * w2)
    shear = M * G * np.sin(th) * J / I_O
    f_body = res.reaction("O", on="bob", frame="body")
    scale = M * G
    np.testing.assert_allclose(f_body[:, 1], tension, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(f_body[:, 0], shear, rtol=0, atol=1e-6 * scale)
    # the swing really covers the range: from m g cos(theta0) at the ends to the
    # bottom value (sampled every T/50, so only to 1 %)
    assert tension.min() == pytest.approx(M * G * np.cos(theta0), rel=1e-6)
    assert tension.max() == pytest.approx(
        M * G * (1 + 2 * M * L**2 * (1 - np.cos(theta0)) / I_O), rel=1e-2
    )
    # the global force is the body-frame one rotated by theta
    f_glob = res.reaction("O", on="bob")
    c, s = np.cos(th), np.sin(th)
    np.testing.assert_allclose(f_glob[:, 0], c * f_body[:, 0] - s * f_body[:, 1], atol=1e-12)
    np.testing.assert_allclose(f_glob[:, 1], s * f_body[:, 0] + c * f_body[:, 1], atol=1e-12)


def test_spring_pendulum_energy_and_initial_acceleration():
    """A bar pinned at one end, held by a translational and a torsional spring.

    Bar: m = 1 kg, J = 0.05 kg m^2, pin at (0, 0), tip at (1, 0) at t0, at rest.
    Spring from the tip to the ground point (1, 1), k = 40 N/m, free length
    0.5 m; torsional spring to the ground, k = 3 N m, angle0 = 0.2 rad;
    gravity. Closed form at t0: spring tension 40 (1 - 0.5) = 20 N straight up
    at the tip (moment 20 N m about the pin), torsion +0.6 N m, weight
    -m g 0.5 = -4.905 N m, so theta'' = 15.695 / (J + m 0.5^2) = 52.32 rad/s^2;
    potential 0.5 k 0.5^2 + 0.5 3 0.2^2 = 5.06 J. Conservative, so total
    energy is constant: GGL at rtol 1e-8 over 3 s to 1e-5 of the largest
    kinetic energy (measured 1.1e-6; the spring forces have the potentials
    flexdae reports).
    """
    model = fd.Model("spring_pendulum").add(
        fd.RigidBody(
            "bar", 1.0, 0.05, points={"pin": (-0.5, 0.0), "tip": (0.5, 0.0)}, position=(0.5, 0.0)
        ),
        fd.Revolute("O", ("bar", "pin"), ground=(0.0, 0.0)),
        fd.SpringDamper(
            "spring", ("bar", "tip"), ground=(1.0, 1.0), stiffness=40.0, free_length=0.5
        ),
        fd.TorsionalSpringDamper("torsion", "bar", stiffness=3.0, angle0=0.2),
        fd.Gravity((0.0, -9.81)),
    )
    res = fd.simulate(model, 3.0, rtol=1e-8, dt_out=0.01)
    i_pin = 0.05 + 1.0 * 0.5**2
    assert res.a[0, 2] == pytest.approx((20.0 + 0.6 - 9.81 * 0.5) / i_pin, rel=1e-10)
    assert res.energy["potential"][0] == pytest.approx(5.06, rel=1e-12)
    E = res.total_energy
    ke = res.energy["kinetic"].max()
    assert ke > 2.0  # it swings: up to ~1 rad
    drift = np.abs(E - E[0]).max() / ke
    print(f"spring pendulum: energy drift {drift:.1e} of the largest kinetic energy")
    assert drift < 1e-5
