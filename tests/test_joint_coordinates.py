"""Joint coordinates (``flexdae.post.joints.joint_coordinates``) of a rigid
slider-crank, against its closed-form kinematics.

Crank r from the ground pin O at constant speed w, rod l, slider on the X
axis: phi = w t, the rod's angle beta = -asin(r sin(phi) / l), the slider
x = r cos(phi) + sqrt(l^2 - r^2 sin(phi)^2) (e.g. Wilson & Sadler,
*Kinematics and Dynamics of Machinery*, sec. 4.3).
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd
from flexdae.post.joints import joint_coordinates

R, L = 0.15, 0.40  # m
W = 2 * np.pi * 5  # rad/s


def _model() -> fd.Model:
    return fd.Model("slider_crank").add(
        fd.RigidBody(
            "crank", 0.5, 1e-3, points={"O": (-R / 2, 0), "A": (R / 2, 0)}, position=(R / 2, 0)
        ),
        fd.RigidBody(
            "rod", 1.0, 1e-2, points={"A": (-L / 2, 0), "B": (L / 2, 0)}, position=(R + L / 2, 0)
        ),
        fd.RigidBody("slider", 0.8, 1e-4, position=(R + L, 0)),
        fd.Revolute("O", ("crank", "O"), ground=(0.0, 0.0)),
        fd.Revolute("A", ("crank", "A"), ("rod", "A")),
        fd.Revolute("B", ("rod", "B"), ("slider", "cm")),
        fd.Prismatic("slide", ("slider", "cm"), origin=(0.05, 0.0)),
        fd.Driver("drive", "crank", fd.Motion.constant_speed(W)),
        fd.Gravity((0, -9.81)),
    )


@pytest.fixture(scope="module")
def run():
    model = _model()
    return model, fd.simulate(model, 0.2, dt_out=1e-3, rtol=1e-9)


def test_revolute_and_prismatic_coordinates(run):
    model, r = run
    phi = W * r.t
    beta = -np.arcsin(R * np.sin(phi) / L)
    beta_rate = -R * W * np.cos(phi) / (L * np.cos(beta))
    x = R * np.cos(phi) + np.sqrt(L**2 - (R * np.sin(phi)) ** 2)
    x_rate = -R * W * np.sin(phi) + (-(R**2) * W * np.sin(phi) * np.cos(phi)) / np.sqrt(
        L**2 - (R * np.sin(phi)) ** 2
    )
    O = joint_coordinates(r, model, "O")  # the crank against the ground
    np.testing.assert_allclose(O["angle"], phi, atol=1e-7)
    np.testing.assert_allclose(O["rate"], W, rtol=1e-7)
    A = joint_coordinates(r, model, "A")  # the crank relative to the rod
    np.testing.assert_allclose(A["angle"], phi - beta, atol=1e-7)
    np.testing.assert_allclose(A["rate"], W - beta_rate, atol=1e-5 * W)
    s = joint_coordinates(r, model, "slide")  # measured from the line's origin x = 0.05
    np.testing.assert_allclose(s["slide"], x - 0.05, atol=1e-8)
    np.testing.assert_allclose(s["rate"], x_rate, atol=1e-6 * R * W)


def test_joints_without_coordinates_are_named(run):
    model, r = run
    with pytest.raises(fd.ModelError, match="no joint 'Q'"):
        joint_coordinates(r, model, "Q")
    with pytest.raises(fd.ModelError, match="'drive' is a driver joint"):
        joint_coordinates(r, model, "drive")
