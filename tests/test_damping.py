"""Elastic damping options against the damped-oscillator step response.

A simply supported beam body (one normal mode, 1N) is welded to the ground at
its node 1 with its frame angle held, so the frame cannot move and the modal
coordinate obeys q'' + 2 zeta w q' + w^2 q = p (Craig 1981, eq. 4.13) with
p = phi_mid . F for a constant force F at mid-span (mass-normalised mode).
From rest, the step response is

    q(t) = (p / w^2) [1 - exp(-zeta w t) (cos(wd t) + zeta/sqrt(1-zeta^2) sin(wd t))],
    wd = w sqrt(1 - zeta^2).

Stiffness-proportional damping D = beta K gives zeta = beta w / 2 for that mode.
Tolerance 1e-5 of the static deflection at rtol 1e-9.
"""

import numpy as np
import pytest

import flexdae as fd


def beam():
    return fd.Beam(0.5, 4, fd.Section.circle(0.01), fd.Material(7e10, 2700.0))


def step_response(damping, zeta_expected):
    modes = fd.mode_set(beam(), "1N")
    w = modes.frequencies[0]
    body = fd.FlexibleBody("beam", modes, damping=damping)
    F = np.array([0.0, -50.0])
    model = fd.Model("damped").add(
        body,
        fd.Weld("clamp", ("beam", 1)),
        fd.PointForce("load", ("beam", 3), F),
    )
    T = 8 * 2 * np.pi / w
    res = fd.simulate(model, T, rtol=1e-9, dt_out=T / 400)
    p = modes.node_matrix(3)[:, 0] @ F
    z = zeta_expected
    wd = w * np.sqrt(1 - z**2)
    t = res.t
    exact = (p / w**2) * (
        1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / np.sqrt(1 - z**2) * np.sin(wd * t))
    )
    q = res.coordinates("beam")["qf"][:, 0]
    return q, exact, p / w**2


@pytest.mark.parametrize("zeta", [0.02, 0.1])
def test_modal_damping_step_response(zeta):
    q, exact, qs = step_response(fd.Damping.modal(zeta), zeta)
    assert np.abs(q - exact).max() < 1e-5 * abs(qs)


def test_stiffness_proportional_damping_step_response():
    w = fd.mode_set(beam(), "1N").frequencies[0]
    beta = 0.05 * 2 / w  # zeta = beta w / 2 = 0.05
    q, exact, qs = step_response(fd.Damping.stiffness(beta), 0.05)
    assert np.abs(q - exact).max() < 1e-5 * abs(qs)


def test_undamped_by_default():
    q, exact, qs = step_response(None, 0.0)
    assert np.abs(q - exact).max() < 1e-5 * abs(qs)
