"""A crank-rocker four-bar of rigid links with a spring-damper, driven at constant speed.

Ground pivots O2 at the origin and O4 at (d, 0); crank O2-A (length a), coupler
A-B (b), rocker B-O4 (c), each a uniform bar with its frame at its middle. A
spring-damper pulls the coupler's middle towards a ground point above the
mechanism; gravity acts in -Y. The crank is driven at constant speed from the
pose with the crank along +X (B above the ground line). a + b <= c + d with the
crank shortest (Grashof): the crank turns fully, the rocker swings.

A closed-loop rigid mechanism, the smallest scene flexdae builds: no elastic
body, so its first run compiles only the rigid-body and spring equations
(``flexdae.dae.compiled``).

Run: ``flexdae run cases/four_bar.py --out out/four_bar``.
"""

from __future__ import annotations

import math

import numpy as np

import flexdae as fd
from flexdae.scene import Parameter

LINKS = {  # length [m], mass [kg]
    "crank": (0.10, 0.5),
    "coupler": (0.30, 1.5),
    "rocker": (0.25, 1.2),
}
GROUND_LENGTH = 0.30  # m, O2 to O4
SPRING_ANCHOR = (0.15, 0.45)  # m, on the ground

PARAMETERS = {
    "rpm": Parameter(60.0, "rpm", "crank speed"),
    "stiffness": Parameter(200.0, "N/m", "spring stiffness"),
    "damping": Parameter(2.0, "N s/m", "spring damping"),
    "free_length": Parameter(0.15, "m", "spring free length"),
    "gravity": Parameter(9.81, "m/s^2", "gravity, acting in -Y"),
    "t_end": Parameter(2.0, "s", "end time (2 s = 2 revolutions at 60 rpm)"),
    "dt_out": Parameter(1e-3, "s", "output interval"),
    "formulation": Parameter("ggl", "-", "DAE form: ggl (stabilized index 2) or index3"),
    "rtol": Parameter(1e-6, "-", "relative tolerance"),
}

PROBES = ("rocker_angle", "crank_torque", "reaction_O4_x", "reaction_O4_y")


def pose(crank_angle: float = 0.0) -> dict:
    """Joint positions A, B [m] and link angles [rad] at a crank angle (B above O2-O4)."""
    a, b, c = (LINKS[k][0] for k in ("crank", "coupler", "rocker"))
    A = a * np.array([math.cos(crank_angle), math.sin(crank_angle)])
    O4 = np.array([GROUND_LENGTH, 0.0])
    e = O4 - A
    dist = float(np.hypot(*e))
    x = (b * b - c * c + dist * dist) / (2 * dist)  # along A -> O4
    y = math.sqrt(b * b - x * x)
    B = A + (x * e + y * np.array([-e[1], e[0]])) / dist
    return {
        "A": A,
        "B": B,
        "crank": crank_angle,
        "coupler": math.atan2(B[1] - A[1], B[0] - A[0]),
        "rocker": math.atan2(B[1] - O4[1], B[0] - O4[0]),
    }


def _bar(name: str, angle: float, start) -> fd.RigidBody:
    """A uniform bar from ``start`` at ``angle``, points "start" and "end"."""
    length, mass = LINKS[name]
    u = np.array([math.cos(angle), math.sin(angle)])
    return fd.RigidBody(
        name,
        mass,
        mass * length**2 / 12,
        points={"start": (-length / 2, 0.0), "end": (length / 2, 0.0)},
        position=np.asarray(start) + u * length / 2,
        angle=angle,
    )


def build(**params) -> fd.Model:
    p = fd.scene.resolve(PARAMETERS, params, "four_bar")
    x = pose(0.0)
    omega = p["rpm"] * 2 * math.pi / 60
    return fd.Model("four_bar").add(
        _bar("crank", x["crank"], (0.0, 0.0)),
        _bar("coupler", x["coupler"], x["A"]),
        _bar("rocker", x["rocker"], (GROUND_LENGTH, 0.0)),
        fd.Revolute("O2", ("crank", "start"), ground=(0.0, 0.0)),
        fd.Revolute("A", ("crank", "end"), ("coupler", "start")),
        fd.Revolute("B", ("coupler", "end"), ("rocker", "end")),
        fd.Revolute("O4", ("rocker", "start"), ground=(GROUND_LENGTH, 0.0)),
        fd.Driver("drive", "crank", fd.Motion.constant_speed(omega)),
        fd.SpringDamper(
            "spring",
            ("coupler", "cm"),
            ground=SPRING_ANCHOR,
            stiffness=p["stiffness"],
            damping=p["damping"],
            free_length=p["free_length"],
        ),
        fd.Gravity((0.0, -p["gravity"])),
    )


def probes(results: fd.Results) -> dict:
    """rocker_angle [rad], crank_torque (of the driver on the crank, +Z) [N m] and the
    force ON the rocker BY the ground at O4, global x and y [N]."""
    reac = results.reaction("O4", on="rocker")
    return {
        "rocker_angle": results.coordinates("rocker")["theta"],
        "crank_torque": results.reaction_moment("drive", on="crank"),
        "reaction_O4_x": reac[:, 0],
        "reaction_O4_y": reac[:, 1],
    }


def run(progress=None, **params) -> fd.Results:
    """Build and simulate with the solver parameters taken from ``params``."""
    p = fd.scene.resolve(PARAMETERS, params, "four_bar")
    return fd.simulate(build(**p), p["t_end"], progress=progress, **fd.scene.solver_options(p))


if __name__ == "__main__":
    r = run()
    print(r.summary())
