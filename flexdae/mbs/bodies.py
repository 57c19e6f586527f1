"""Planar bodies in floating-frame-of-reference (FFRF) coordinates.

Every body, rigid or flexible, has the coordinates ``x = [R_x, R_y, theta,
q_f...]``: the position and angle of its frame and m elastic coordinates (m = 0
for a rigid body). The mass matrix and quadratic velocity vector come from the
body's ``Invariants`` (see ``modes.Invariants``) with a handful of small
products per call (Shabana 2005, eqs. 5.96-5.130; the paper's eq. 12):

    M_RR = m I           M_Rt = B (c0 + C q)          M_Rf = A C
    M_tt = J0 + 2 c_sq.q + q.M_ff q                    M_tf^T = b0 + G q
    M_ff = M_ff

    Q_R = A (c0 + C q) w^2 - 2 w B C q'
    Q_t = -2 w (c_sq + M_ff q) . q'
    Q_f = w^2 (c_sq + M_ff q) - 2 w G q' - K q - D q'

A rigid body is the special case m = 0 with its frame at the centre of mass.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexdae.errors import (
    InputError,
    MeshError,
    ModelError,
    check_choice,
    check_finite,
    check_name,
    check_number,
    check_positive,
    check_vector,
)
from flexdae.modes.sets import Invariants, ModeSet


def rot(theta: float) -> np.ndarray:
    """A(theta) = [[cos, -sin], [sin, cos]]."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def drot(theta: float) -> np.ndarray:
    """B(theta) = dA/dtheta = A Itilde."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[-s, -c], [c, -s]])


def rot_many(theta: np.ndarray) -> np.ndarray:
    """A(theta) for an array of angles, shape (T, 2, 2)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def drot_many(theta: np.ndarray) -> np.ndarray:
    """B(theta) = dA/dtheta for an array of angles, shape (T, 2, 2)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([np.stack([-s, -c], -1), np.stack([c, -s], -1)], -2)


@dataclass(frozen=True)
class PointOp:
    """A material point of a body: s = s0 + E q_f in the body frame.

    Attributes
    ----------
    s0 : ndarray, shape (2,)  [m]
    E : ndarray, shape (2, m)
    """

    s0: np.ndarray
    E: np.ndarray


class Body:
    """Common interface of rigid and flexible bodies (use the subclasses).

    Attributes
    ----------
    name : str
    inv : Invariants
    K, D : ndarray, shape (m, m)
        Reduced stiffness and damping.
    position, angle : initial frame pose [m], [rad]
    velocity, angular_velocity : initial frame velocity [m/s], [rad/s]
    """

    name: str
    inv: Invariants
    K: np.ndarray
    D: np.ndarray
    stiffening = None  # nonlinear elastic force beyond K q_f (FlexibleBody option)

    @property
    def n_elastic(self) -> int:
        return self.K.shape[0]

    @property
    def n_coords(self) -> int:
        return 3 + self.n_elastic

    def point(self, where) -> PointOp:
        raise NotImplementedError

    def _init_pose(self, position, angle, velocity, angular_velocity):
        part = f"body {self.name!r}"
        self.position = check_vector(part, "position", position)
        self.angle = check_number(part, "angle", angle)
        self.velocity = check_vector(part, "velocity", velocity)
        self.angular_velocity = check_number(part, "angular_velocity", angular_velocity)

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, m={self.n_elastic})"


class RigidBody(Body):
    """Planar rigid body with its frame at the centre of mass.

    Parameters
    ----------
    name : str
    mass : float [kg]
    inertia : float
        Moment of inertia about the centre of mass [kg m^2].
    points : dict[str, (x, y)]
        Named points in the body frame [m] (e.g. joint locations).
    position, angle, velocity, angular_velocity
        Initial pose and velocity of the frame (projected onto the constraints).
    """

    def __init__(
        self,
        name: str,
        mass: float,
        inertia: float,
        *,
        points: dict | None = None,
        position=(0.0, 0.0),
        angle: float = 0.0,
        velocity=(0.0, 0.0),
        angular_velocity: float = 0.0,
    ):
        self.name = check_name("RigidBody", name)
        m = check_positive(f"RigidBody {name!r}", "mass", mass)
        J = check_positive(f"RigidBody {name!r}", "inertia", inertia)
        self.inv = Invariants.rigid(m, J)
        self.K = np.zeros((0, 0))
        self.D = np.zeros((0, 0))
        if points is not None and not isinstance(points, dict):
            raise InputError(
                f"RigidBody {name!r}: points must be a dict name -> (x, y), got {points!r}"
            )
        self.points = {
            str(k): check_vector(f"RigidBody {name!r}", f"points[{k!r}]", v)
            for k, v in (points or {}).items()
        }
        self._init_pose(position, angle, velocity, angular_velocity)

    def point(self, where) -> PointOp:
        """A named point, ``"cm"`` (the frame origin) or explicit (x, y) [m]."""
        if isinstance(where, str):
            if where in ("cm", "origin"):
                s0 = np.zeros(2)
            elif where in self.points:
                s0 = self.points[where]
            else:
                raise ModelError(
                    f"body {self.name!r} has no point {where!r}; it has "
                    f"{sorted(self.points) + ['cm']}"
                )
        else:
            s0 = check_finite(f"body {self.name!r}", "point", where).reshape(2)
        return PointOp(s0, np.zeros((2, 0)))


@dataclass(frozen=True)
class Damping:
    """Elastic damping of a flexible body.

    ``Damping.stiffness(beta)``: D = beta K (beta [s]).
    ``Damping.modal(zeta)``: ratio zeta of critical in every mode of the
    reduced model, D = M V diag(2 zeta w) V^T M with V the M-normalised
    eigenvectors of (K, M).
    """

    kind: str
    value: float = field(default=0.0)

    def __post_init__(self):
        check_choice("Damping", "kind", self.kind, ("stiffness", "modal"))

    @classmethod
    def stiffness(cls, beta: float) -> Damping:
        return cls("stiffness", check_positive("Damping.stiffness", "beta", beta))

    @classmethod
    def modal(cls, zeta: float) -> Damping:
        return cls("modal", check_positive("Damping.modal", "zeta", zeta))

    def matrix(self, K: np.ndarray, M: np.ndarray) -> np.ndarray:
        if self.kind == "stiffness":
            return self.value * K
        import scipy.linalg as sla

        lam, V = sla.eigh(K, M)
        w = np.sqrt(np.clip(lam, 0, None))
        MV = M @ V
        return MV @ np.diag(2 * self.value * w) @ MV.T


class FlexibleBody(Body):
    """An elastic beam in floating-frame coordinates (nodal or modal).

    Parameters
    ----------
    name : str
    modes : ModeSet
        The reduced basis (``mode_set(beam, "1N1C")``, ``"Nodal"``, ...). Its
        reference conditions define the body frame: for the simply supported
        set the frame's x axis runs from node 1 to node n.
    damping : Damping or None
        Default none, as the paper.
    geometric_stiffening : bool
        Add the second-order (von Karman) axial strain u' + v'^2/2 to the
        elastic energy, projected on the body's basis (``stiffening.VonKarman``),
        so that axial force and bending stiffness couple. Default False: the
        linear elastic energy of the paper.
    position, angle, velocity, angular_velocity
        Initial frame pose and velocity.
    """

    def __init__(
        self,
        name: str,
        modes: ModeSet,
        *,
        damping: Damping | None = None,
        geometric_stiffening: bool = False,
        position=(0.0, 0.0),
        angle: float = 0.0,
        velocity=(0.0, 0.0),
        angular_velocity: float = 0.0,
    ):
        self.name = check_name("FlexibleBody", name)
        if not isinstance(modes, ModeSet):
            raise InputError(f"FlexibleBody {name!r}: modes must be a ModeSet, got {modes!r}")
        if damping is not None and not isinstance(damping, Damping):
            raise InputError(
                f"FlexibleBody {name!r}: damping must be Damping.modal(zeta) or "
                f"Damping.stiffness(beta), got {damping!r}"
            )
        self.modes = modes
        self.inv = modes.invariants
        self.K = modes.K
        self.damping = damping
        self.D = damping.matrix(modes.K, modes.M) if damping else np.zeros_like(modes.K)
        if not isinstance(geometric_stiffening, (bool, np.bool_)):
            raise InputError(
                f"FlexibleBody {name!r}: geometric_stiffening must be True or False, "
                f"got {geometric_stiffening!r}"
            )
        self.stiffening = None
        if geometric_stiffening:
            from flexdae.modes.stiffening import VonKarman

            self.stiffening = VonKarman(modes)
        self._init_pose(position, angle, velocity, angular_velocity)

    @property
    def beam(self):
        return self.modes.beam

    def point(self, where) -> PointOp:
        """Node ``where`` (1..n, or ``"node3"``) as a body point."""
        node = where
        if isinstance(where, str) and where.startswith("node"):
            node = where[4:]
        try:
            node = int(node)
        except (TypeError, ValueError):
            raise ModelError(
                f"flexible body {self.name!r}: point {where!r} must be a node number "
                f"1..{self.beam.n_nodes} or 'node<k>'"
            ) from None
        if not 1 <= node <= self.beam.n_nodes:
            raise MeshError(
                f"flexible body {self.name!r}: node {node} does not exist "
                f"(nodes 1..{self.beam.n_nodes})"
            )
        return PointOp(np.array([self.beam.x[node - 1], 0.0]), self.modes.node_matrix(node))


# ---------------------------------------------------------------------------
# Per-body dynamics: residual part and its derivatives
# ---------------------------------------------------------------------------
class BodyDynamics:
    """Precomputed, allocation-light evaluation of one body's equations.

    ``inertia_minus_q(x, v, a)`` returns M(x) a - Q_v(x, v) - Q_e(x, v),
    ``jacobians(x, v, a)`` its derivatives with respect to x and v, and
    ``mass(x)`` the mass matrix. Shapes are (n,) and (n, n), n = 3 + m.
    """

    def __init__(self, body: Body):
        inv = body.inv
        self.m = inv.mass
        self.c0, self.J0, self.C = inv.c0, inv.J0, inv.C
        self.c_sq, self.b0, self.G, self.Mff = inv.c_sq, inv.b0, inv.G, inv.M_ff
        self.K, self.D = body.K, body.D
        self.stiff = body.stiffening
        self.n = 3 + self.K.shape[0]
        self.f = slice(3, self.n)

    def mass(self, x) -> np.ndarray:
        th, qf = x[2], x[3:]
        A, B = rot(th), drot(th)
        sbar = self.c0 + self.C @ qf
        M = np.empty((self.n, self.n))
        M[:2, :2] = self.m * np.eye(2)
        M[:2, 2] = B @ sbar
        M[2, :2] = M[:2, 2]
        M[2, 2] = self.J0 + 2 * self.c_sq @ qf + qf @ self.Mff @ qf
        AC = A @ self.C
        M[:2, 3:] = AC
        M[3:, :2] = AC.T
        btf = self.b0 + self.G @ qf
        M[2, 3:] = btf
        M[3:, 2] = btf
        M[3:, 3:] = self.Mff
        return M

    def forces(self, x, v) -> np.ndarray:
        """Q_v + Q_e: quadratic velocity and elastic/damping forces, shape (n,)."""
        th, qf = x[2], x[3:]
        w, vf = v[2], v[3:]
        A, B = rot(th), drot(th)
        sbar = self.c0 + self.C @ qf
        Cvf = self.C @ vf
        csq = self.c_sq + self.Mff @ qf
        Q = np.empty(self.n)
        Q[:2] = A @ sbar * w**2 - 2 * w * (B @ Cvf)
        Q[2] = -2 * w * (csq @ vf)
        Q[3:] = w**2 * csq - 2 * w * (self.G @ vf) - self.K @ qf - self.D @ vf
        if self.stiff is not None:
            Q[3:] -= self.stiff.force(qf)
        return Q

    def jacobians(self, x, v, a):
        """d(M a - Q)/dx and d(M a - Q)/dv (without the cj M term), shape (n, n)."""
        th, qf = x[2], x[3:]
        w, vf = v[2], v[3:]
        aR, al, af = a[:2], a[2], a[3:]
        A, B = rot(th), drot(th)
        sbar = self.c0 + self.C @ qf
        AC, BC = A @ self.C, B @ self.C
        csq = self.c_sq + self.Mff @ qf
        Jx = np.zeros((self.n, self.n))
        Jv = np.zeros((self.n, self.n))
        # d(M a)/dx
        Jx[:2, 2] = -A @ sbar * al + BC @ af
        Jx[:2, 3:] = BC * al
        Jx[2, 2] = -(A @ sbar) @ aR
        Jx[2, 3:] = aR @ BC + 2 * csq * al + self.G.T @ af
        Jx[3:, 2] = BC.T @ aR
        Jx[3:, 3:] = self.G * al
        # -dQ/dx
        Cvf = self.C @ vf
        Jx[:2, 2] -= B @ sbar * w**2 + 2 * w * (A @ Cvf)
        Jx[:2, 3:] -= AC * w**2
        Jx[2, 3:] -= -2 * w * (self.Mff @ vf)
        Jx[3:, 3:] -= w**2 * self.Mff - self.K
        if self.stiff is not None:
            Jx[3:, 3:] += self.stiff.tangent(qf)
        # -dQ/dv
        Jv[:2, 2] = -(2 * w * (A @ sbar) - 2 * (B @ Cvf))
        Jv[:2, 3:] = 2 * w * BC
        Jv[2, 2] = 2 * (csq @ vf)
        Jv[2, 3:] = 2 * w * csq
        Jv[3:, 2] = -(2 * w * csq - 2 * (self.G @ vf))
        Jv[3:, 3:] = 2 * w * self.G + self.D
        return Jx, Jv

    # -- many states at once (post-processing at output times) ----------------
    def mass_many(self, X) -> np.ndarray:
        """mass() for states X, shape (T, n) -> (T, n, n)."""
        T = X.shape[0]
        qf = X[:, 3:]
        A, B = rot_many(X[:, 2]), drot_many(X[:, 2])
        sbar = self.c0 + qf @ self.C.T
        M = np.empty((T, self.n, self.n))
        M[:, :2, :2] = self.m * np.eye(2)
        Bs = np.einsum("tab,tb->ta", B, sbar)
        M[:, :2, 2] = Bs
        M[:, 2, :2] = Bs
        M[:, 2, 2] = self.J0 + 2 * qf @ self.c_sq + np.einsum("ti,ij,tj->t", qf, self.Mff, qf)
        AC = A @ self.C
        M[:, :2, 3:] = AC
        M[:, 3:, :2] = AC.transpose(0, 2, 1)
        btf = self.b0 + qf @ self.G.T
        M[:, 2, 3:] = btf
        M[:, 3:, 2] = btf
        M[:, 3:, 3:] = self.Mff
        return M

    def forces_many(self, X, V) -> np.ndarray:
        """forces() for states (X, V), shape (T, n) -> (T, n)."""
        qf, w, vf = X[:, 3:], V[:, 2], V[:, 3:]
        A, B = rot_many(X[:, 2]), drot_many(X[:, 2])
        sbar = self.c0 + qf @ self.C.T
        Cvf = vf @ self.C.T
        csq = self.c_sq + qf @ self.Mff
        Q = np.empty_like(X)
        Q[:, :2] = np.einsum("tab,tb->ta", A, sbar) * (w**2)[:, None] - 2 * w[:, None] * np.einsum(
            "tab,tb->ta", B, Cvf
        )
        Q[:, 2] = -2 * w * np.einsum("ti,ti->t", csq, vf)
        Q[:, 3:] = (
            (w**2)[:, None] * csq - 2 * w[:, None] * (vf @ self.G.T) - qf @ self.K.T - vf @ self.D.T
        )
        if self.stiff is not None:
            Q[:, 3:] -= self.stiff.force_many(qf)
        return Q

    def kinetic_energy(self, x, v) -> float:
        return 0.5 * v @ self.mass(x) @ v

    def strain_energy(self, x) -> float:
        qf = x[3:]
        extra = self.stiff.energy(qf) if self.stiff is not None else 0.0
        return 0.5 * qf @ self.K @ qf + extra

    def strain_energy_many(self, X) -> np.ndarray:
        qf = X[:, 3:]
        U = 0.5 * np.einsum("ti,ij,tj->t", qf, self.K, qf)
        if self.stiff is not None:
            U = U + self.stiff.energy_many(qf)
        return U


# ---------------------------------------------------------------------------
# Kinematic primitives used by constraints and forces
# ---------------------------------------------------------------------------
class PointKinematics:
    """Global position r = R + A (s0 + E q_f) of a body point and its derivatives.

    All methods take the body's coordinates x (and velocities v); derivative
    shapes are (2, n) or (n, n) with n = 3 + m.
    """

    dim = 2

    def __init__(self, op: PointOp):
        self.s0, self.E = op.s0, op.E
        self.n = 3 + op.E.shape[1]

    def _s(self, x):
        return self.s0 + self.E @ x[3:]

    def value(self, x):
        return x[:2] + rot(x[2]) @ self._s(x)

    def jac(self, x):
        J = np.empty((2, self.n))
        J[:, :2] = np.eye(2)
        J[:, 2] = drot(x[2]) @ self._s(x)
        J[:, 3:] = rot(x[2]) @ self.E
        return J

    def velocity(self, x, v):
        return self.jac(x) @ v

    def hess(self, x, wvec):
        """d/dx (J^T w) for a constant 2-vector w, shape (n, n), symmetric."""
        H = np.zeros((self.n, self.n))
        A, B = rot(x[2]), drot(x[2])
        H[2, 2] = -(A @ self._s(x)) @ wvec
        BEw = self.E.T @ (B.T @ wvec)
        H[2, 3:] = BEw
        H[3:, 2] = BEw
        return H

    def djv(self, x, v):
        """d/dx (J v), shape (2, n)."""
        A, B = rot(x[2]), drot(x[2])
        out = np.zeros((2, self.n))
        out[:, 2] = -A @ self._s(x) * v[2] + B @ (self.E @ v[3:])
        out[:, 3:] = v[2] * (B @ self.E)
        return out

    def value_many(self, X):
        s = self.s0 + X[:, 3:] @ self.E.T
        return X[:, :2] + np.einsum("tab,tb->ta", rot_many(X[:, 2]), s)

    def jac_many(self, X):
        T = X.shape[0]
        s = self.s0 + X[:, 3:] @ self.E.T
        J = np.empty((T, 2, self.n))
        J[:, :, :2] = np.eye(2)
        J[:, :, 2] = np.einsum("tab,tb->ta", drot_many(X[:, 2]), s)
        J[:, :, 3:] = rot_many(X[:, 2]) @ self.E
        return J

    def quad_many(self, X, V):
        s = self.s0 + X[:, 3:] @ self.E.T
        w = V[:, 2:3]
        As = np.einsum("tab,tb->ta", rot_many(X[:, 2]), s)
        BEv = np.einsum("tab,tb->ta", drot_many(X[:, 2]), V[:, 3:] @ self.E.T)
        return -As * w**2 + 2 * w * BEv

    def quad(self, x, v):
        """The velocity-dependent part of the acceleration: r'' = J x'' + quad."""
        A, B = rot(x[2]), drot(x[2])
        return -A @ self._s(x) * v[2] ** 2 + 2 * v[2] * (B @ (self.E @ v[3:]))


class CoordinateKinematics:
    """One body coordinate (0: R_x, 1: R_y, 2: theta, 3+: elastic)."""

    dim = 1

    def __init__(self, index: int, n: int):
        self.k, self.n = index, n

    def value(self, x):
        return x[self.k : self.k + 1]

    def jac(self, x):
        J = np.zeros((1, self.n))
        J[0, self.k] = 1.0
        return J

    def hess(self, x, wvec):
        return np.zeros((self.n, self.n))

    def djv(self, x, v):
        return np.zeros((1, self.n))

    def quad(self, x, v):
        return np.zeros(1)

    def value_many(self, X):
        return X[:, self.k : self.k + 1]

    def jac_many(self, X):
        J = np.zeros((X.shape[0], 1, self.n))
        J[:, 0, self.k] = 1.0
        return J

    def quad_many(self, X, V):
        return np.zeros((X.shape[0], 1))
