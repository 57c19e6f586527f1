"""Rigid bodies whose frame is not at the centre of mass (``RigidBody(center_of_mass=)``).

A bar pinned at its frame origin swings as a physical pendulum; its angle is
held to scipy's solve_ivp of theta'' = -m g l cos(theta) / (J + m l^2), which
shares no code with flexdae, and to the same bar modelled with its frame at the
centre of mass.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flexdae as fd

M, L = 2.0, 0.6  # kg, m: a uniform bar
J_CM = M * L**2 / 12  # kg m^2 about its centre
G = 9.81
T_END = 1.5  # s, more than one swing


def _pendulum(frame_at: str) -> fd.Model:
    """The bar pinned at one end to the ground at the origin, horizontal at rest."""
    if frame_at == "pivot":
        bar = fd.RigidBody("bar", M, J_CM, center_of_mass=(L / 2, 0.0))
        pin = ("bar", "origin")
    else:
        bar = fd.RigidBody("bar", M, J_CM, points={"end": (-L / 2, 0.0)}, position=(L / 2, 0))
        pin = ("bar", "end")
    return fd.Model(f"pendulum_{frame_at}").add(
        bar, fd.Revolute("pin", pin, ground=(0.0, 0.0)), fd.Gravity((0.0, -G))
    )


def _closed_form(t):
    """theta(t) of the physical pendulum by solve_ivp (rtol 1e-12)."""
    k = M * G * (L / 2) / (J_CM + M * (L / 2) ** 2)
    sol = solve_ivp(
        lambda t, y: [y[1], -k * np.cos(y[0])],
        (0, T_END),
        [0.0, 0.0],
        t_eval=t,
        rtol=1e-12,
        atol=1e-14,
    )
    return sol.y[0]


@pytest.fixture(scope="module")
def runs():
    return {
        f: fd.simulate(_pendulum(f), T_END, dt_out=1e-3, rtol=1e-9) for f in ("pivot", "centre")
    }


def test_pendulum_with_its_frame_at_the_pivot(runs):
    """The angle matches the closed form to 1e-6 rad (rtol 1e-9; the swing is ~1.6 rad)."""
    r = runs["pivot"]
    theta = r.coordinates("bar")["theta"]
    assert np.abs(theta - _closed_form(r.t)).max() < 1e-6
    # the frame origin stays on the pin
    xy = np.column_stack([r.coordinates("bar")["x"], r.coordinates("bar")["y"]])
    assert np.abs(xy).max() < 1e-8


def test_the_two_frames_give_the_same_motion(runs):
    """The centre of mass moves alike whichever frame the body is given in, and the
    pin reactions agree (the reaction is the same physical force)."""
    a, b = runs["pivot"], runs["centre"]
    th = a.coordinates("bar")["theta"]
    cm_a = 0.5 * L * np.column_stack([np.cos(th), np.sin(th)])
    cm_b = np.column_stack([b.coordinates("bar")["x"], b.coordinates("bar")["y"]])
    assert np.abs(cm_a - cm_b).max() < 1e-6 * L
    ra, rb = a.reaction("pin", on="bar"), b.reaction("pin", on="bar")
    assert np.abs(ra - rb).max() < 1e-5 * M * G


def test_reserved_point_names_are_refused():
    with pytest.raises(fd.InputError, match="points\\['cm'\\] is reserved"):
        fd.RigidBody("b", 1.0, 1.0, points={"cm": (0.1, 0.0)})
