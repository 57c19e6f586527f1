"""Applied forces: gravity, point forces, spring-dampers.

A scene pays only for the forces it adds: gravity is not implied.

Each force resolves to an element with ``generalized(t, xs, vs)`` returning
``{body_index: Q_i}`` and ``jacobian(t, xs, vs)`` returning
``{(i, j): (dQ_i/dx_j, dQ_i/dv_j)}``; analytic for gravity, point forces and
torsional springs, central differences over the few coordinates involved for
the translational spring-damper.
"""

from __future__ import annotations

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
from flexdae.mbs.bodies import PointKinematics, drot, rot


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
    def __init__(self, name, g, items):
        self.name, self.g = name, g
        self.items = [(i, b.inv.mass, b.inv.c0, b.inv.C, b.n_coords) for i, b in items]
        self.bodies = [i for i, *_ in self.items]

    def generalized(self, t, xs, vs):
        out = {}
        for i, m, c0, C, n in self.items:
            x = xs[i]
            sbar = c0 + C @ x[3:]
            Q = np.empty(n)
            Q[:2] = m * self.g
            Q[2] = (drot(x[2]) @ sbar) @ self.g
            Q[3:] = C.T @ (rot(x[2]).T @ self.g)
            out[i] = Q
        return out

    def jacobian(self, t, xs, vs):
        out = {}
        for i, _m, c0, C, n in self.items:
            x = xs[i]
            A, B = rot(x[2]), drot(x[2])
            sbar = c0 + C @ x[3:]
            Jx = np.zeros((n, n))
            Jx[2, 2] = -(A @ sbar) @ self.g
            row = C.T @ (B.T @ self.g)
            Jx[2, 3:] = row
            Jx[3:, 2] = row
            out[(i, i)] = (Jx, None)
        return out

    def potential(self, xs):
        e = 0.0
        for i, m, c0, C, _n in self.items:
            x = xs[i]
            e -= self.g @ (m * x[:2] + rot(x[2]) @ (c0 + C @ x[3:]))
        return e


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
    def __init__(self, name, i, kin, fn, body_frame):
        self.name, self.i, self.kin, self.fn, self.body_frame = name, i, kin, fn, body_frame
        self.bodies = [i]

    def _f(self, t, x):
        f = self.fn(t)
        return rot(x[2]) @ f if self.body_frame else f

    def generalized(self, t, xs, vs):
        x = xs[self.i]
        return {self.i: self.kin.jac(x).T @ self._f(t, x)}

    def jacobian(self, t, xs, vs):
        x = xs[self.i]
        Jx = self.kin.hess(x, self._f(t, x))
        if self.body_frame:
            Jx[:, 2] += self.kin.jac(x).T @ (drot(x[2]) @ self.fn(t))
        return {(self.i, self.i): (Jx, None)}


class _ConstantPointForce(_PointForce):
    """A constant force in the global frame: conservative, V = -f . r_P(x)."""

    def potential(self, xs):
        return -float(self.fn(0.0) @ self.kin.value(xs[self.i]))


def _copy_coords(arr):
    """Copy per-body coordinates given as a list (System) or a dict (set-up)."""
    if isinstance(arr, dict):
        return {key: val.copy() for key, val in arr.items()}
    return [val.copy() for val in arr]


def _zero_coords(arr):
    if isinstance(arr, dict):
        return {key: np.zeros_like(val) for key, val in arr.items()}
    return [np.zeros_like(val) for val in arr]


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
    free_length : float [m]; default: the initial distance.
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
    def __init__(self, spec, ends):
        self.name = spec.name
        self.k, self.c, self.ground = spec.k, spec.c, spec.ground
        self.ends = [(i, kin) for i, kin, _ in ends]
        self.bodies = [i for i, _ in self.ends]
        x0 = {i: np.concatenate([b.position, [b.angle], np.zeros(b.n_elastic)]) for i, _, b in ends}
        v0 = {i: np.zeros(3 + b.n_elastic) for i, _, b in ends}
        self.l0 = spec.l0 if spec.l0 is not None else self._geom(x0, v0)[1]

    def _geom(self, xs, vs):
        (ia, ka) = self.ends[0]
        d = ka.value(xs[ia])
        dv = ka.velocity(xs[ia], vs[ia])
        if len(self.ends) == 2:
            ib, kb = self.ends[1]
            d = d - kb.value(xs[ib])
            dv = dv - kb.velocity(xs[ib], vs[ib])
        else:
            d = d - self.ground
        l = np.linalg.norm(d)
        return d, l, dv

    def generalized(self, t, xs, vs):
        d, l, dv = self._geom(xs, vs)
        if l == 0:
            return {i: np.zeros(kin.n) for i, kin in self.ends}
        e = d / l
        F = self.k * (l - self.l0) + self.c * (e @ dv)
        out = {}
        sign = -1.0
        for i, kin in self.ends:
            out[i] = out.get(i, 0) + sign * F * (kin.jac(xs[i]).T @ e)
            sign = 1.0
        return out

    def jacobian(self, t, xs, vs, h=1e-7):
        out = {}
        for j in self.bodies:
            n = xs[j].size
            for which, arr in ((0, xs), (1, vs)):
                cols = []
                for k in range(n):
                    sc = h * max(1.0, abs(arr[j][k]))
                    plus, minus = _copy_coords(arr), _copy_coords(arr)
                    plus[j][k] += sc
                    minus[j][k] -= sc
                    gp = (
                        self.generalized(t, plus, vs)
                        if which == 0
                        else self.generalized(t, xs, plus)
                    )
                    gm = (
                        self.generalized(t, minus, vs)
                        if which == 0
                        else self.generalized(t, xs, minus)
                    )
                    cols.append({i: (gp[i] - gm[i]) / (2 * sc) for i in gp})
                for i in self.bodies:
                    blk = np.column_stack([c[i] for c in cols])
                    Jx, Jv = out.get((i, j), (None, None))
                    if which == 0:
                        Jx = blk
                    else:
                        Jv = blk
                    out[(i, j)] = (Jx, Jv)
        return out

    def potential(self, xs):
        # the velocities do not enter the length; any same-shaped container works
        return 0.5 * self.k * (self._geom(xs, _zero_coords(xs))[1] - self.l0) ** 2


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
        idx = []
        for n in (self.a, self.b):
            if n is None:
                continue
            if n not in bodies:
                raise ModelError(f"force {self.name!r}: no body {n!r}")
            idx.append((bodies[n][0], bodies[n][1].n_coords))
        return _Torsional(self.name, self.k, self.c, self.angle0, idx)


class _Torsional:
    def __init__(self, name, k, c, a0, idx):
        self.name, self.k, self.c, self.a0, self.idx = name, k, c, a0, idx
        self.bodies = [i for i, _ in idx]
        self.sign = [1.0, -1.0][: len(idx)]

    def _rel(self, xs, vs):
        th = sum(s * xs[i][2] for s, (i, _) in zip(self.sign, self.idx))
        w = sum(s * vs[i][2] for s, (i, _) in zip(self.sign, self.idx))
        return th - self.a0, w

    def generalized(self, t, xs, vs):
        th, w = self._rel(xs, vs)
        M = -self.k * th - self.c * w
        out = {}
        for s, (i, n) in zip(self.sign, self.idx):
            Q = out.get(i, np.zeros(n))
            Q[2] += s * M
            out[i] = Q
        return out

    def jacobian(self, t, xs, vs):
        out = {}
        for si, (i, ni) in zip(self.sign, self.idx):
            for sj, (j, nj) in zip(self.sign, self.idx):
                Jx = np.zeros((ni, nj))
                Jv = np.zeros((ni, nj))
                Jx[2, 2] = -self.k * si * sj
                Jv[2, 2] = -self.c * si * sj
                out[(i, j)] = (Jx, Jv)
        return out

    def potential(self, xs):
        th, _ = self._rel(xs, xs)  # the velocity part of _rel is not used here
        return 0.5 * self.k * th**2
