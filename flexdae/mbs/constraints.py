"""Joints and drivers as holonomic constraints Phi(q, t) = 0.

Every constraint here is a constant linear map of *kinematic primitives*
(global point positions r_P(x) and body coordinates) minus a prescribed
motion:

    Phi = sum_k L_k p_k(x_k) - c - f(t)

so its Jacobian, second derivatives and acceleration right-hand side follow
from the primitives once, for every joint type (``flexdae.dae.equations``):

    Phi_q = sum L_k J_k,   Phi_t = -f'(t),
    gamma = f''(t) - sum L_k quad_k(x, v)     (Haug 1989, eq. 6.3.24)

Reaction: the generalized force of a joint on body i is -Phi_{q_i}^T lambda;
for a point term it is the force -L_k^T lambda acting at that point.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from flexdae.errors import (
    InputError,
    MeshError,
    ModelError,
    check_finite,
    check_number,
    check_positive,
    check_vector,
)
from flexdae.mbs.bodies import CoordinateKinematics, PointKinematics


# ---------------------------------------------------------------------------
# Prescribed motions
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Motion:
    """A prescribed function of time with its first two derivatives.

    Use the constructors: ``Motion.constant_speed(omega, start)``,
    ``Motion.ramp(...)``, ``Motion.spin_up(...)``, ``Motion.function(f, df, ddf)``.
    """

    f: Callable[[float], float]
    df: Callable[[float], float]
    ddf: Callable[[float], float]
    description: str = "user function"

    @classmethod
    def constant(cls, value: float) -> Motion:
        value = float(check_finite("Motion.constant", "value", value))
        return cls(lambda t: value, lambda t: 0.0, lambda t: 0.0, f"constant {value:g}")

    @classmethod
    def constant_speed(cls, speed: float, start: float = 0.0) -> Motion:
        """f = start + speed t (speed in rad/s or m/s)."""
        w = float(check_finite("Motion.constant_speed", "speed", speed))
        s = float(check_finite("Motion.constant_speed", "start", start))
        return cls(lambda t: s + w * t, lambda t: w, lambda t: 0.0, f"{s:g} + {w:g} t")

    @classmethod
    def spin_up(cls, final_speed: float, duration: float, start: float = 0.0) -> Motion:
        """Kane et al. (1987) smooth spin-up of speed to ``final_speed`` over ``duration``.

        omega(t) = (Os/Ts)(t - Ts/(2 pi) sin(2 pi t / Ts)) for t < Ts, Os after.
        """
        Os = check_number("Motion.spin_up", "final_speed", final_speed)
        Ts = check_positive("Motion.spin_up", "duration", duration)
        start = check_number("Motion.spin_up", "start", start)
        k = 2 * np.pi / Ts

        def f(t):  # scalars or arrays of times
            t = np.asarray(t, dtype=float)
            up = start + Os / Ts * (t**2 / 2 + (np.cos(k * t) - 1) / k**2)
            return np.where(t < Ts, up, start + Os / Ts * (Ts**2 / 2) + Os * (t - Ts))[()]

        def df(t):
            t = np.asarray(t, dtype=float)
            return np.where(t < Ts, Os / Ts * (t - np.sin(k * t) / k), Os)[()]

        def ddf(t):
            t = np.asarray(t, dtype=float)
            return np.where(t < Ts, Os / Ts * (1 - np.cos(k * t)), 0.0)[()]

        return cls(f, df, ddf, f"spin-up to {Os:g} in {Ts:g}")

    @classmethod
    def ramp(cls, final_speed: float, duration: float, start: float = 0.0) -> Motion:
        """Speed rising linearly from 0 to ``final_speed`` over ``duration``, then constant."""
        Os = check_number("Motion.ramp", "final_speed", final_speed)
        Ts = check_positive("Motion.ramp", "duration", duration)
        start = check_number("Motion.ramp", "start", start)

        def f(t):  # scalars or arrays of times
            t = np.asarray(t, dtype=float)
            return (start + np.where(t < Ts, 0.5 * Os * t**2 / Ts, Os * (t - Ts / 2)))[()]

        def df(t):
            t = np.asarray(t, dtype=float)
            return np.where(t < Ts, Os * t / Ts, Os)[()]

        def ddf(t):
            t = np.asarray(t, dtype=float)
            return np.where(t < Ts, Os / Ts, 0.0)[()]

        return cls(
            f,
            df,
            ddf,
            f"ramp to {Os:g} in {Ts:g}",
        )

    @classmethod
    def function(cls, f, df, ddf) -> Motion:
        for name, g in (("f", f), ("df", df), ("ddf", ddf)):
            if not callable(g):
                raise InputError(f"Motion.function: {name} must be callable, got {g!r}")
        return cls(f, df, ddf)


# ---------------------------------------------------------------------------
# User-facing constraint descriptions
# ---------------------------------------------------------------------------
def _attach(spec, joint: str, which: str):
    if not (isinstance(spec, tuple) and len(spec) == 2 and isinstance(spec[0], str)):
        raise InputError(f"joint {joint!r}: {which} must be (body_name, point), got {spec!r}")
    return spec


class Constraint:
    """Base of all constraints. Subclasses define ``terms`` via ``resolve``."""

    name: str
    kind: str = "constraint"

    def resolve(self, bodies: dict) -> ResolvedConstraint:
        raise NotImplementedError


@dataclass
class Term:
    body: int
    kin: object
    L: np.ndarray  # (nrows, kin.dim)


@dataclass
class ResolvedConstraint:
    """A constraint bound to body indices, ready for the DAE."""

    name: str
    kind: str
    nrows: int
    terms: list
    c: np.ndarray
    motion: Motion | None
    row_names: tuple
    reaction: str  # "force", "force+moment", "moment", "generalized"


class Revolute(Constraint):
    """Revolute (pin) joint: point a of one body coincides with point b.

    Parameters
    ----------
    name : str
    a : (body_name, point)
    b : (body_name, point), optional
        The second body; omit it and give ``ground`` for a pin to the ground.
    ground : (x, y), optional
        Global position of the ground pin [m].

    Lambda is a 2-vector; the force ON body a BY body b (or the ground) is
    -lambda in the global frame, the force on b is +lambda.
    """

    kind = "revolute"

    def __init__(self, name: str, a, b=None, *, ground=None):
        self.name = name
        self.a = _attach(a, name, "a")
        if (b is None) == (ground is None):
            raise InputError(
                f"joint {name!r}: give exactly one of b=(body, point) or ground=(x, y)"
            )
        self.b = _attach(b, name, "b") if b is not None else None
        self.ground = None if ground is None else check_vector(f"joint {name!r}", "ground", ground)

    def resolve(self, bodies):
        ia, pa = _body_point(bodies, self.a, self.name)
        terms = [Term(ia, pa, np.eye(2))]
        c = np.zeros(2)
        if self.b is not None:
            ib, pb = _body_point(bodies, self.b, self.name)
            if ib == ia:
                raise ModelError(f"joint {self.name!r} connects body {self.a[0]!r} to itself")
            terms.append(Term(ib, pb, -np.eye(2)))
        else:
            c = self.ground.copy()
        return ResolvedConstraint(self.name, self.kind, 2, terms, c, None, ("x", "y"), "force")


class Prismatic(Constraint):
    """A body point slides on a fixed line of the ground.

    Parameters
    ----------
    name : str
    a : (body_name, point)
    origin : (x, y)
        A point of the line [m].
    direction : (dx, dy)
        Direction of the line (normalised here).
    lock_rotation : bool
        Also hold the body's angle at its initial value (a slider block).
    """

    kind = "prismatic"

    def __init__(self, name, a, *, origin=(0.0, 0.0), direction=(1.0, 0.0), lock_rotation=True):
        self.name = name
        self.a = _attach(a, name, "a")
        self.origin = check_vector(f"joint {name!r}", "origin", origin)
        d = check_vector(f"joint {name!r}", "direction", direction)
        nd = np.linalg.norm(d)
        if nd == 0:
            raise InputError(f"joint {name!r}: direction must be non-zero, got {direction!r}")
        self.direction = d / nd
        if not isinstance(lock_rotation, bool | np.bool_):
            raise InputError(
                f"joint {name!r}: lock_rotation must be True or False, got {lock_rotation!r}"
            )
        self.lock_rotation = bool(lock_rotation)

    def resolve(self, bodies):
        ia, pa = _body_point(bodies, self.a, self.name)
        normal = np.array([-self.direction[1], self.direction[0]])
        terms = [Term(ia, pa, normal[None, :])]
        c = [normal @ self.origin]
        names = ["normal"]
        if self.lock_rotation:
            body = bodies[self.a[0]][1]
            terms.append(Term(ia, CoordinateKinematics(2, body.n_coords), np.array([[0.0], [1.0]])))
            terms[0] = Term(ia, pa, np.vstack([normal, [0.0, 0.0]]))
            c.append(body.angle)
            names.append("angle")
        kind = "force+moment" if self.lock_rotation else "force"
        return ResolvedConstraint(
            self.name, self.kind, len(c), terms, np.array(c), None, tuple(names), kind
        )


class Weld(Constraint):
    """Rigid connection of point a to point b (or to the ground at its initial pose).

    Holds the points together and the relative angle at its initial value.
    """

    kind = "weld"

    def __init__(self, name, a, b=None):
        self.name = name
        self.a = _attach(a, name, "a")
        self.b = _attach(b, name, "b") if b is not None else None

    def resolve(self, bodies):
        ia, pa = _body_point(bodies, self.a, self.name)
        A_body = bodies[self.a[0]][1]
        La = np.zeros((3, 2))
        La[:2] = np.eye(2)
        terms = [
            Term(ia, pa, La),
            Term(ia, CoordinateKinematics(2, A_body.n_coords), np.array([[0.0], [0.0], [1.0]])),
        ]
        if self.b is not None:
            ib, pb = _body_point(bodies, self.b, self.name)
            B_body = bodies[self.b[0]][1]
            terms.append(Term(ib, pb, -La))
            terms.append(
                Term(ib, CoordinateKinematics(2, B_body.n_coords), np.array([[0.0], [0.0], [-1.0]]))
            )
            c = np.array([0.0, 0.0, A_body.angle - B_body.angle])
        else:
            x0 = np.concatenate([A_body.position, [A_body.angle], np.zeros(A_body.n_elastic)])
            c = np.concatenate([pa.value(x0), [A_body.angle]])
        return ResolvedConstraint(
            self.name, self.kind, 3, terms, c, None, ("x", "y", "angle"), "force+moment"
        )


class Driver(Constraint):
    """Prescribed motion of a body coordinate or of a relative angle.

    Parameters
    ----------
    name : str
    body : str
    motion : Motion
    coordinate : {"theta", "x", "y"}
        Which frame coordinate is driven (default the angle).
    relative_to : str, optional
        Drive theta_body - theta_other instead (coordinate must be "theta").

    Lambda is scalar; the driver applies the generalized force -lambda (a
    torque about +Z for an angle driver, a force for x/y).
    """

    kind = "driver"
    _COORD = {"x": 0, "y": 1, "theta": 2, "angle": 2}

    def __init__(self, name, body, motion: Motion, *, coordinate="theta", relative_to=None):
        self.name = name
        if not isinstance(motion, Motion):
            raise InputError(f"driver {name!r}: motion must be a Motion, got {motion!r}")
        if coordinate not in self._COORD:
            raise InputError(
                f"driver {name!r}: coordinate must be one of {sorted(self._COORD)}, "
                f"got {coordinate!r}"
            )
        if relative_to is not None and self._COORD[coordinate] != 2:
            raise InputError(f"driver {name!r}: relative_to needs coordinate='theta'")
        self.body, self.motion, self.coordinate, self.relative_to = (
            body,
            motion,
            coordinate,
            relative_to,
        )

    def resolve(self, bodies):
        k = self._COORD[self.coordinate]
        i, b = _body(bodies, self.body, self.name)
        terms = [Term(i, CoordinateKinematics(k, b.n_coords), np.ones((1, 1)))]
        if self.relative_to is not None:
            j, bj = _body(bodies, self.relative_to, self.name)
            terms.append(Term(j, CoordinateKinematics(2, bj.n_coords), -np.ones((1, 1))))
        kind = "moment" if k == 2 else "force"
        return ResolvedConstraint(
            self.name, self.kind, 1, terms, np.zeros(1), self.motion, (self.coordinate,), kind
        )


def _body(bodies, name, joint):
    if name not in bodies:
        raise ModelError(
            f"joint {joint!r} refers to body {name!r}, which is not in the model "
            f"(bodies: {sorted(bodies)})"
        )
    return bodies[name]


def _body_point(bodies, spec, joint):
    i, body = _body(bodies, spec[0], joint)
    try:
        op = body.point(spec[1])
    except (ModelError, MeshError) as e:  # name the joint, keep the error type
        raise type(e)(f"joint {joint!r}: {e}") from None
    return i, PointKinematics(op)


def reaction_in_frame(force_global: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Express global 2-vectors (..., 2) in a body frame of angle theta (...)."""
    c, s = np.cos(theta), np.sin(theta)
    fx, fy = force_global[..., 0], force_global[..., 1]
    return np.stack([c * fx + s * fy, -s * fx + c * fy], axis=-1)


__all__ = [
    "Motion",
    "Constraint",
    "Revolute",
    "Prismatic",
    "Weld",
    "Driver",
    "ResolvedConstraint",
    "reaction_in_frame",
]
