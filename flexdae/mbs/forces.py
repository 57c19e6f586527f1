"""Applied forces: gravity, point forces, spring-dampers.

A scene pays only for the forces it adds: gravity is not implied.

Each force resolves to data (bodies, points, parameters); its generalized
force, Jacobian, potential and power are written once, with every other
term of the equations, in ``flexdae.dae.equations``; each resolved force names its
``kind``, the packer of ``flexdae.dae.arrays.PACKERS`` that lays it out.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from flexdae.errors import (
    InputError,
    MeshError,
    ModelError,
    check_choice,
    check_name,
    check_nonnegative,
    check_number,
    check_vector,
)
from flexdae.mbs.bodies import PointKinematics

log = logging.getLogger(__name__)


class Force:
    name: str

    def resolve(self, bodies: dict):
        raise NotImplementedError


def _vector_fn(name, what, value) -> Callable[[float], np.ndarray]:
    """A constant 2-vector or a function of time, checked at every call."""
    part = f"force {name!r}"
    if callable(value):

        def fn(t):
            out = value(t)
            try:
                return check_vector(part, f"{what}(t = {t:.6g})", out)
            except InputError as e:  # the solver reports it with the time
                raise InputError(f"{e} (the function must return (fx, fy))") from None

        return fn
    v = check_vector(part, what, value)
    return lambda t: v


def _at(name, spec, what="at"):
    if not (
        isinstance(spec, tuple)
        and len(spec) == 2
        and isinstance(spec[0], str)
        and not isinstance(spec[1], bool)
    ):
        raise InputError(f"force {name!r}: {what} must be (body_name, point), got {spec!r}")
    return spec


class Gravity(Force):
    """Uniform gravity on the listed bodies (default: all).

    Parameters
    ----------
    g : (gx, gy)
        Acceleration of gravity [m/s^2], default (0, -9.81).
    bodies : list of str, optional
    """

    def __init__(self, g=(0.0, -9.81), bodies=None, name="gravity"):
        self.name = check_name("Gravity", name)
        if np.ndim(g) == 0 and not isinstance(g, str):
            raise InputError(
                f"force {name!r}: g must be a vector (gx, gy) [m/s^2], got {g!r}; "
                f"e.g. (0, -{abs(check_number(f'force {name!r}', 'g', g)):g}) for gravity along -Y"
            )
        self.g = check_vector(f"force {name!r}", "g", g)
        if isinstance(bodies, str):
            bodies = [bodies]
        if bodies is not None and not (
            isinstance(bodies, list | tuple) and all(isinstance(b, str) for b in bodies)
        ):
            raise InputError(
                f"force {name!r}: bodies must be a list of body names or None (all), got {bodies!r}"
            )
        self.bodies = None if bodies is None else list(bodies)

    def resolve(self, bodies):
        names = list(bodies) if self.bodies is None else list(self.bodies)
        for n in names:
            if n not in bodies:
                raise ModelError(f"force {self.name!r}: no body {n!r} (bodies: {sorted(bodies)})")
        return _Gravity(self.name, self.g, [(bodies[n][0], bodies[n][1]) for n in names])


class _Gravity:
    """Resolved gravity: per body (index, mass, c0, C, n_coords); equations in
    flexdae.dae.equations (a point force m g at each body's mass centre)."""

    kind = "gravity"  # what flexdae.dae.arrays packs it as (its PACKERS)

    def __init__(self, name, g, items):
        self.name, self.g = name, g
        self.items = [(i, b.inv.mass, b.inv.c0, b.inv.C, b.n_coords) for i, b in items]
        self.bodies = [i for i, *_ in self.items]


class PointForce(Force):
    """A force at a body point or node.

    Parameters
    ----------
    name : str
    at : (body_name, point)
    force : (fx, fy) or callable t -> (fx, fy)
        [N]. In the global frame, or the body frame with ``frame="body"``.
        A constant global force is conservative: it has the potential
        V = -f . r_P (included in ``Results.energy["potential"]``); the others
        do work, which ``flexdae.energy.energy_balance`` integrates.
    frame : {"global", "body"}
    """

    def __init__(self, name, at, force, *, frame="global"):
        self.name = check_name("PointForce", name)
        self.at = _at(name, at)
        self.force = _vector_fn(name, "force", force)
        self.constant = not callable(force)
        self.frame = check_choice(f"force {name!r}", "frame", frame, ("global", "body"))

    def resolve(self, bodies):
        if self.at[0] not in bodies:
            raise ModelError(
                f"force {self.name!r}: no body {self.at[0]!r} (bodies: {sorted(bodies)})"
            )
        i, body = bodies[self.at[0]]
        try:
            op = body.point(self.at[1])
        except (ModelError, MeshError) as e:  # name the force, keep the error type
            raise type(e)(f"force {self.name!r}: {e}") from None
        cls = _ConstantPointForce if self.constant and self.frame == "global" else _PointForce
        return cls(self.name, i, PointKinematics(op), self.force, self.frame == "body")


class _PointForce:
    """Resolved point force: body index, point, F(t) and its frame."""

    kind = "point_force"

    def __init__(self, name, i, kin, fn, body_frame):
        self.name, self.i, self.kin, self.fn, self.body_frame = name, i, kin, fn, body_frame
        self.bodies = [i]


class _ConstantPointForce(_PointForce):
    """A constant force in the global frame: conservative, V = -f . r_P(x)."""

    kind = "constant_point_force"


class SpringDamper(Force):
    """Translational spring-damper between two points (or a point and the ground).

    Tension F = k (l - l0) + c l', pulling the points together when positive.

    Parameters
    ----------
    name : str
    a : (body_name, point)
    b : (body_name, point), or ``ground=(x, y)``
    stiffness : float [N/m]
    damping : float [N s/m]
    free_length : float [m]; default: the initial distance (logged, with its value).
    """

    def __init__(
        self, name, a, b=None, *, ground=None, stiffness=0.0, damping=0.0, free_length=None
    ):
        self.name = check_name("SpringDamper", name)
        part = f"force {name!r}"
        self.a = _at(name, a, "a")
        self.b = None if b is None else _at(name, b, "b")
        if (b is None) == (ground is None):
            raise InputError(f"{part}: give exactly one of b=(body, point) or ground=(x, y)")
        self.ground = None if ground is None else check_vector(part, "ground", ground)
        self.k = check_nonnegative(part, "stiffness", stiffness)
        self.c = check_nonnegative(part, "damping", damping)
        self.l0 = (
            None if free_length is None else check_nonnegative(part, "free_length", free_length)
        )

    def resolve(self, bodies):
        ends = []
        for spec in (self.a, self.b):
            if spec is None:
                continue
            if spec[0] not in bodies:
                raise ModelError(f"force {self.name!r}: no body {spec[0]!r}")
            i, body = bodies[spec[0]]
            try:
                op = body.point(spec[1])
            except (ModelError, MeshError) as e:  # name the force, keep the error type
                raise type(e)(f"force {self.name!r}: {e}") from None
            ends.append((i, PointKinematics(op), body))
        return _SpringDamper(self, ends)


class _SpringDamper:
    """Resolved spring-damper: its ends (body index, point), parameters and free length
    (the initial distance unless given)."""

    kind = "spring"

    def __init__(self, spec, ends):
        self.name = spec.name
        self.k, self.c, self.ground = spec.k, spec.c, spec.ground
        self.ends = [(i, kin) for i, kin, _ in ends]
        self.bodies = [i for i, _ in self.ends]
        if spec.l0 is not None:
            self.l0 = spec.l0
        else:
            r = [
                kin.value(np.concatenate([b.position, [b.angle], np.zeros(b.n_elastic)]))
                for _, kin, b in ends
            ]
            other = r[1] if len(r) == 2 else self.ground
            self.l0 = float(np.linalg.norm(r[0] - other))
            log.info(
                "force %r: no free_length given; it is the initial distance, %.6g m",
                self.name,
                self.l0,
            )


class TorsionalSpringDamper(Force):
    """Torsional spring-damper on theta_a - theta_b (b = ground if omitted).

    Moment on a: -k (theta_a - theta_b - angle0) - c (w_a - w_b); the opposite on b.
    """

    def __init__(
        self, name, a: str, b: str | None = None, *, stiffness=0.0, damping=0.0, angle0=0.0
    ):
        self.name = check_name("TorsionalSpringDamper", name)
        part = f"force {name!r}"
        for what, body in (("a", a), ("b", b)):
            if not (isinstance(body, str) or (what == "b" and body is None)):
                raise InputError(f"{part}: {what} must be a body name, got {body!r}")
        self.a, self.b = a, b
        self.k = check_nonnegative(part, "stiffness", stiffness)
        self.c = check_nonnegative(part, "damping", damping)
        self.angle0 = check_number(part, "angle0", angle0)

    def resolve(self, bodies):
        found = _named_bodies(f"force {self.name!r}", (self.a, self.b), bodies)
        idx = [(i, body.n_coords) for i, body in found]
        return _Torsional(self.name, self.k, self.c, self.angle0, idx)


class _Torsional:
    """Resolved torsional spring-damper on theta_a - theta_b: bodies (index, n_coords)."""

    kind = "torsion"

    def __init__(self, name, k, c, a0, idx):
        self.name, self.k, self.c, self.a0, self.idx = name, k, c, a0, idx
        self.bodies = [i for i, _ in idx]


class Torque(Force):
    """An applied moment about +Z on a body, or between two bodies.

    The moment acts on the frame's angle: +M on ``body`` and, with ``reaction``,
    -M on that body (a motor or actuator between two links; without it, the
    reaction is on the ground). It does work M (w_body - w_reaction); it has no
    potential (its work is in ``Results.energy``'s applied work).

    Parameters
    ----------
    name : str
    body : str
        The body the moment +M acts on.
    torque : float, callable t -> M, or callable (t, angle, rate) -> M
        [N m]. A constant, a function of time, or of time and the relative angle
        theta_body - theta_reaction [rad] and its rate [rad/s] (e.g. a motor's
        torque-speed line). Its value is checked at t = 0 before any integration.
    reaction : str, optional
        The body the opposite moment acts on (default: the ground).
    """

    def __init__(self, name, body: str, torque, *, reaction: str | None = None):
        self.name = check_name("Torque", name)
        part = f"torque {name!r}"
        for what, b in (("body", body), ("reaction", reaction)):
            if not (isinstance(b, str) or (what == "reaction" and b is None)):
                raise InputError(f"{part}: {what} must be a body name, got {b!r}")
        self.body, self.reaction = body, reaction
        if callable(torque):
            n = _positional_count(torque)
            if n not in (1, 3):
                raise InputError(
                    f"{part}: torque must be a number, a function of t, or a function of "
                    f"(t, angle, rate); got a callable of {n} positional parameters"
                )
            self.fn, self.state = torque, n == 3
            args = (0.0, 0.0, 0.0) if self.state else (0.0,)
            check_number(part, "torque(t = 0)", torque(*args))
        else:
            value = check_number(part, "torque", torque)
            self.fn, self.state = (lambda t, v=value: v), False
        self.constant = not callable(torque)

    def resolve(self, bodies):
        found = _named_bodies(f"torque {self.name!r}", (self.body, self.reaction), bodies)
        return _Torque(self.name, [i for i, _ in found], self.fn, self.state)


class _Torque:
    """Resolved torque: body indices (on, reaction or none), M(t) or M(t, angle, rate)."""

    kind = "torque"

    def __init__(self, name, idx, fn, state):
        self.name, self.idx, self.fn, self.state = name, idx, fn, state
        self.bodies = list(idx)


def _named_bodies(part: str, names, bodies) -> list:
    """(index, body) of each name that is not None; ModelError for one that is no body."""
    found = []
    for n in names:
        if n is None:
            continue
        if n not in bodies:
            raise ModelError(f"{part}: no body {n!r} (bodies: {sorted(bodies)})")
        found.append(bodies[n])
    return found


def _positional_count(fn) -> int:
    import inspect

    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):  # a builtin without a signature: a function of t
        return 1
    kinds = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    return sum(1 for p in sig.parameters.values() if p.kind in kinds and p.default is p.empty)
