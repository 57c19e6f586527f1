"""Rigid slider-crank at constant crank speed vs closed-form kinematics and Newton-Euler.

The paper's data (Shin & Yoo; cases/slider_crank.py) with a truly rigid
connecting rod (RigidBody, inertia m l^2 / 12 about its centre), gravity on
all three bodies, the crank turning at 2400 rpm from the crank angle 0.

Expected values are computed here, independently of flexdae's code paths:

- kinematics (e.g. Norton, Design of Machinery, sec. 7.6): crank angle
  theta = w t, slider x = r cos(theta) + S, S = sqrt(l^2 - r^2 sin^2 theta),
  rod angle phi with l sin(phi) = -r sin(theta), and their first and second
  derivatives written out below;
- reactions: the planar Newton-Euler equations of the three bodies (9
  equations) solved as a linear system for the 9 unknowns (ground pin force,
  crank-rod and rod-slider pin forces, slider normal force and locking
  moment, driver torque) at each output time from those accelerations.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd

R_CRANK, L_ROD = 1.524e-1, 3.048e-1  # m
M_CRANK, J_CRANK = 3.781e-2, 7.328e-5  # kg, kg m^2 (about the crank's centre)
M_ROD = 7.562e-2  # kg
J_ROD = M_ROD * L_ROD**2 / 12  # kg m^2, slender rod about its centre
M_SLIDER, J_SLIDER = 3.781e-2, 1e-6  # kg, kg m^2 (the slider does not turn)
OMEGA = 2400 * 2 * np.pi / 60  # rad/s
G = np.array([0.0, -9.81])  # m/s^2
REV = 2 * np.pi / OMEGA  # one revolution [s]


def rigid_slider_crank() -> fd.Model:
    r, l = R_CRANK, L_ROD
    return fd.Model("rigid_slider_crank").add(
        fd.RigidBody(
            "crank",
            M_CRANK,
            J_CRANK,
            points={"O": (-r / 2, 0), "A": (r / 2, 0)},
            position=(r / 2, 0),
        ),
        fd.RigidBody(
            "rod", M_ROD, J_ROD, points={"A": (-l / 2, 0), "B": (l / 2, 0)}, position=(r + l / 2, 0)
        ),
        fd.RigidBody("slider", M_SLIDER, J_SLIDER, position=(r + l, 0)),
        fd.Revolute("O", ("crank", "O"), ground=(0.0, 0.0)),
        fd.Revolute("A", ("crank", "A"), ("rod", "A")),
        fd.Revolute("B", ("rod", "B"), ("slider", "cm")),
        fd.Prismatic("slide", ("slider", "cm")),
        fd.Driver("drive", "crank", fd.Motion.constant_speed(OMEGA)),
        fd.Gravity(tuple(G)),
    )


def kinematics(t):
    """Closed-form slider x, x', x'' and rod angle phi, phi', phi'' at times t."""
    r, l, w = R_CRANK, L_ROD, OMEGA
    th = w * t
    s, c = np.sin(th), np.cos(th)
    S = np.sqrt(l**2 - r**2 * s**2)
    dS = -(r**2) * s * c / S  # dS/dtheta
    ddS = -(r**2) * (c**2 - s**2) / S - r**4 * s**2 * c**2 / S**3
    x = r * c + S
    xd = w * (-r * s + dS)
    xdd = w**2 * (-r * c + ddS)
    phi = np.arcsin(-r * s / l)
    phid = -r * w * c / (l * np.cos(phi))
    phidd = (r * w**2 * s + l * np.sin(phi) * phid**2) / (l * np.cos(phi))
    return x, xd, xdd, phi, phid, phidd


def newton_euler(t):
    """Reactions from the free bodies of crank, rod and slider at time t.

    Unknowns z = [F_O (2), F_A (2), F_B (2), N, M_s, tau]:
    F_O ground on crank at O, F_A crank on rod at A (-F_A on the crank), F_B
    rod on slider at B (-F_B on the rod), N ground on slider along y, M_s the
    locking couple on the slider, tau the driver torque on the crank.
    """
    r, w = R_CRANK, OMEGA
    th = w * t
    x, _, xdd, _, _, phidd = kinematics(t)
    A = r * np.array([np.cos(th), np.sin(th)])
    B = np.array([x, 0.0])
    C = A / 2  # crank centre
    Gr = (A + B) / 2  # rod centre
    aA = -r * w**2 * np.array([np.cos(th), np.sin(th)])  # constant crank speed
    aB = np.array([xdd, 0.0])
    aC, aG = aA / 2, (aA + aB) / 2
    K = np.zeros((9, 9))
    rhs = np.zeros(9)
    # crank: m a_C = F_O - F_A + m g ; J * 0 = (O-C) x F_O + (A-C) x (-F_A) + tau
    K[0:2, 0:2] = np.eye(2)
    K[0:2, 2:4] = -np.eye(2)
    rhs[0:2] = M_CRANK * (aC - G)
    dO, dA = -C, A - C
    K[2, 0:2] = [-dO[1], dO[0]]  # d x F = -d_y F_x + d_x F_y
    K[2, 2:4] = [dA[1], -dA[0]]
    K[2, 8] = 1.0
    rhs[2] = 0.0
    # rod: m a_G = F_A - F_B + m g ; J phi'' = (A-G) x F_A + (B-G) x (-F_B)
    K[3:5, 2:4] = np.eye(2)
    K[3:5, 4:6] = -np.eye(2)
    rhs[3:5] = M_ROD * (aG - G)
    eA, eB = A - Gr, B - Gr
    K[5, 2:4] = [-eA[1], eA[0]]
    K[5, 4:6] = [eB[1], -eB[0]]
    rhs[5] = J_ROD * phidd
    # slider: m a_B = F_B + (0, N) + m g ; J * 0 = M_s (F_B acts at its centre)
    K[6:8, 4:6] = np.eye(2)
    K[7, 6] = 1.0
    rhs[6:8] = M_SLIDER * (aB - G)
    K[8, 7] = 1.0
    return np.linalg.solve(K, rhs)


@pytest.fixture(scope="module")
def run():
    model = rigid_slider_crank()
    return {
        f: fd.simulate(model, REV, formulation=f, rtol=1e-8, dt_out=REV / 100)
        for f in ("ggl", "index3")
    }


def test_closed_form_derivatives():
    """The hand-derived x', x'', phi', phi'' against central differences (h = 1e-7 s)."""
    t = np.linspace(0, REV, 37)
    h = 1e-7
    x, xd, xdd, phi, phid, phidd = kinematics(t)
    xp, xdp, _, phip, phidp, _ = kinematics(t + h)
    xm, xdm, _, phim, phidm, _ = kinematics(t - h)
    np.testing.assert_allclose(xd, (xp - xm) / (2 * h), atol=1e-7 * np.abs(xd).max())
    np.testing.assert_allclose(xdd, (xdp - xdm) / (2 * h), atol=1e-6 * np.abs(xdd).max())
    np.testing.assert_allclose(phid, (phip - phim) / (2 * h), atol=1e-7 * np.abs(phid).max())
    np.testing.assert_allclose(phidd, (phidp - phidm) / (2 * h), atol=1e-6 * np.abs(phidd).max())


# (formulation, position tol / l, velocity and acceleration tol / amplitude, reactions tol)
# measured at rtol 1e-8: GGL 1.1e-8, 3.3e-8 / 1.2e-8, 1-3e-8; index 3 3.0e-8,
# 7.4e-5 / 1.3e-5, 1.3e-5 (index 3 error-controls only the positions, so its
# velocities, and the multipliers computed from them, are a few orders worse).
TOLERANCES = {"ggl": (1e-7, 1e-6, 1e-6), "index3": (2e-7, 3e-4, 1e-4)}


@pytest.mark.parametrize("formulation", ["ggl", "index3"])
def test_slider_kinematics(run, formulation):
    """Slider x, x', x'' (and rod angle) vs closed form over one revolution (TOLERANCES)."""
    tol_x, tol_v, _ = TOLERANCES[formulation]
    res = run[formulation]
    x, xd, xdd, phi, _, _ = kinematics(res.t)
    sl = res.bodies["slider"].slice
    np.testing.assert_allclose(res.q[:, sl][:, 0], x, rtol=0, atol=tol_x * L_ROD)
    np.testing.assert_allclose(res.v[:, sl][:, 0], xd, rtol=0, atol=tol_v * np.abs(xd).max())
    np.testing.assert_allclose(res.a[:, sl][:, 0], xdd, rtol=0, atol=tol_v * np.abs(xdd).max())
    np.testing.assert_allclose(res.coordinates("rod")["theta"], phi, rtol=0, atol=tol_x)
    # stroke 2 r: from r + l at theta = 0 to l - r at theta = pi
    assert x.max() - x.min() == pytest.approx(2 * R_CRANK, rel=1e-3)


@pytest.mark.parametrize("formulation", ["ggl", "index3"])
def test_reactions_vs_newton_euler(run, formulation):
    """All joint reactions and the driver torque, relative to their amplitude (TOLERANCES)."""
    tol = TOLERANCES[formulation][2]
    res = run[formulation]
    z = np.array([newton_euler(t) for t in res.t])
    F_O, F_A, F_B, N, M_s, tau = z[:, 0:2], z[:, 2:4], z[:, 4:6], z[:, 6], z[:, 7], z[:, 8]
    checks = {
        "O on crank": (res.reaction("O", on="crank"), F_O),
        "A on crank": (res.reaction("A", on="crank"), -F_A),
        "A on rod": (res.reaction("A", on="rod"), F_A),
        "B on rod": (res.reaction("B", on="rod"), -F_B),
        "B on slider": (res.reaction("B", on="slider"), F_B),
        "slide on slider": (res.reaction("slide", on="slider"), np.column_stack([0 * N, N])),
        "slide moment": (res.reaction_moment("slide", on="slider"), M_s),
        "driver torque": (res.reaction_moment("drive", on="crank"), tau),
    }
    for name, (got, want) in checks.items():
        amp = np.abs(want).max()
        amp = amp if amp > 0 else 1.0
        err = np.abs(got - want).max() / amp
        print(f"{formulation} {name}: amplitude {amp:.4g}, max error / amplitude {err:.2e}")
        assert err < tol, f"{name}: error {err:.2e} of the amplitude {amp:.4g}"
    # at theta = 0 the rod pushes the slider with its inertia m_s x''(0) = -m_s r w^2 (1 + r/l)
    assert res.t[0] == 0.0
    expected = -M_SLIDER * R_CRANK * OMEGA**2 * (1 + R_CRANK / L_ROD)
    assert res.reaction("B", on="slider")[0, 0] == pytest.approx(expected, rel=1e-6)
