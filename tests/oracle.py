"""An independent, body-by-body evaluation of flexdae's equations: the test oracle.

flexdae evaluates its equations once, batched over bodies, points and output
times (``flexdae/dae/equations/``). This module is the straightforward
version that flexdae used before, kept only for the tests: each body's mass
matrix and forces from its invariants (Shabana 2005, eqs. 5.96-5.130), each
joint's Phi, Phi_q, gamma from its kinematic primitives (Haug 1989, ch. 6),
each force's generalized force and Jacobian (a spring-damper's by central
differences), and the von Karman energy through the projected slope
matrices Du = B_u Psi, Dv = B_v Psi instead of element by element. It reads
only the model's resolved *data* (invariants, points s0 and E, the L
matrices, motions, force parameters); none of its arithmetic is shared with
the library. test_equations.py holds the library to it at random states.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from flexdae.mbs.forces import _ConstantPointForce, _Gravity, _PointForce, _SpringDamper, _Torsional
from flexdae.modes.stiffening import GAUSS_W, GAUSS_XI, slope_matrices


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


# -- von Karman energy through the projected slope matrices (the former flexdae.stiffening)
SPARSE_MIN_SIZE = 10**9  # always dense here
AXIAL_TOL = 1e-10


def _assemble_points(beam, b: np.ndarray) -> sp.csr_matrix:
    """The element operator b (g, 6) at every element: shape (elements * g, ndof).

    Row e * g + j is Gauss point j of element e, acting on that
    element's DOFs (``Beam.element_dofs``).
    """
    g = b.shape[0]
    cols = np.repeat(beam.element_dofs(), g, axis=0)  # (elements * g, 6)
    rows = np.repeat(np.arange(cols.shape[0]), 6)
    vals = np.tile(b, (beam.elements, 1)).ravel()
    return sp.csr_matrix((vals, (rows, cols.ravel())), shape=(cols.shape[0], beam.ndof))


def _weighted_gram(AT, c: np.ndarray, B) -> np.ndarray:
    """A^T diag(c) B as a dense array, for AT = A^T and B dense or CSR."""
    if sp.issparse(B):
        out = AT @ B.multiply(c[:, None]).tocsr()
    else:
        out = AT @ (c[:, None] * B)
    return out.toarray() if sp.issparse(out) else np.asarray(out)


class OracleVonKarman:
    """The von Karman energy on a basis through Du = B_u Psi, Dv = B_v Psi (dense)."""

    def __init__(self, modes, membrane: str = "element"):
        self.membrane = membrane
        beam = modes.beam
        Le = beam.element_length
        bu, bv = slope_matrices(GAUSS_XI, Le)  # (5, 6)
        self.Du = np.asarray(_assemble_points(beam, bu) @ modes.Psi)
        self.Dv = np.asarray(_assemble_points(beam, bv) @ modes.Psi)
        self._DuT, self._DvT = self.Du.T, self.Dv.T
        self._Dv_gram = self._Dv_gramT = self.Dv
        self._Dv_gramT = self.Dv.T
        self.EA = beam.material.youngs_modulus * beam.section.area
        self.weight = np.tile(GAUSS_W * Le, beam.elements)
        self._wEA = self.weight * self.EA
        self._ne, self._ng = beam.elements, GAUSS_XI.size
        self._LeEA = Le * self.EA

    # -- one state -----------------------------------------------------------
    def slopes(self, qf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """u' and v' [-] at the Gauss points, each shape (n_elements * 5,)."""
        return self.Du @ qf, self.Dv @ qf

    def _half_b2(self, b: np.ndarray) -> np.ndarray:
        """v'^2/2 at the Gauss points, or its element mean repeated on them (..., n)."""
        h = 0.5 * b * b
        if self.membrane == "pointwise":
            return h
        ne, ng = self._ne, self._ng
        mean = h.reshape(h.shape[:-1] + (ne, ng)) @ GAUSS_W
        return np.repeat(mean, ng, axis=-1)

    def axial_force(self, qf: np.ndarray) -> np.ndarray:
        """N = EA (u' + v'^2/2) [N] at the Gauss points, shape (n_elements * 5,)
        (with ``membrane="element"`` the element's mean, repeated on its points)."""
        a, b = self.slopes(qf)
        return self.EA * (a + self._half_b2(b))

    def energy(self, qf: np.ndarray) -> float:
        """Strain energy beyond 0.5 qf.K.qf [J]: sum w EA (u' h + h^2/2), h = v'^2/2
        (pointwise, or its element mean)."""
        a, b = self.slopes(qf)
        h = self._half_b2(b)
        return float(self._wEA @ (h * (a + 0.5 * h)))

    def force(self, qf: np.ndarray) -> np.ndarray:
        """Internal elastic force beyond K qf, d energy / d qf, shape (m,) [N, N m]."""
        a, b = self.slopes(qf)
        h = self._half_b2(b)
        return self._DuT @ (self._wEA * h) + self._DvT @ (self._wEA * b * (a + h))

    def tangent(self, qf: np.ndarray) -> np.ndarray:
        """d force / d qf, shape (m, m), symmetric (dense)."""
        a, b = self.slopes(qf)
        h = self._half_b2(b)
        wb = self._wEA * b
        C = _weighted_gram(self._DuT, wb, self._Dv_gram)
        if self.membrane == "pointwise":
            Kt = _weighted_gram(self._Dv_gramT, self._wEA * (a + 3.0 * h), self._Dv_gram)
        else:
            Kt = _weighted_gram(self._Dv_gramT, self._wEA * (a + h), self._Dv_gram)
            dm = self._element_mean_rows(b)  # d(mean v'^2/2)/dq per element (ne, m)
            Kt += self._LeEA * (dm.T @ dm)
        Kt += C
        Kt += C.T
        return Kt

    def _element_mean_rows(self, b: np.ndarray) -> np.ndarray:
        """Rows sum_g W_g b_g Dv_g of every element: d(mean v'^2/2)/dq, dense (ne, m)."""
        ne, ng = self._ne, self._ng
        wts = np.tile(GAUSS_W, ne) * b
        D = self._Dv_gram
        if sp.issparse(D):
            rows = np.repeat(np.arange(ne), ng)
            S = sp.csr_matrix((wts, (rows, np.arange(ne * ng))), shape=(ne, ne * ng))
            return np.asarray((S @ D).todense())
        return (wts[:, None] * D).reshape(ne, ng, -1).sum(axis=1)

    # -- many states (post-processing at output times) -----------------------
    def _slopes_many(self, QF: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        QT = np.asarray(QF).T
        return np.asarray(self.Du @ QT).T, np.asarray(self.Dv @ QT).T

    def energy_many(self, QF: np.ndarray) -> np.ndarray:
        """energy() for states QF, shape (T, m) -> (T,) [J]."""
        a, b = self._slopes_many(QF)
        h = self._half_b2(b)
        return (h * (a + 0.5 * h)) @ self._wEA

    def force_many(self, QF: np.ndarray) -> np.ndarray:
        """force() for states QF, shape (T, m) -> (T, m)."""
        a, b = self._slopes_many(QF)
        h = self._half_b2(b)
        s_u = self._wEA * h
        s_v = self._wEA * b * (a + h)
        return np.asarray(self._DuT @ s_u.T).T + np.asarray(self._DvT @ s_v.T).T


class BodyDynamics:
    """Precomputed, allocation-light evaluation of one body's equations.

    ``inertia_minus_q(x, v, a)`` returns M(x) a - Q_v(x, v) - Q_e(x, v),
    ``jacobians(x, v, a)`` its derivatives with respect to x and v, and
    ``mass(x)`` the mass matrix. Shapes are (n,) and (n, n), n = 3 + m.
    """

    def __init__(self, body):
        inv = body.inv
        self.m = inv.mass
        self.c0, self.J0, self.C = inv.c0, inv.J0, inv.C
        self.c_sq, self.b0, self.G, self.Mff = inv.c_sq, inv.b0, inv.G, inv.M_ff
        self.K, self.D = body.K, body.D
        self.stiff = (
            None
            if body.stiffening is None
            else OracleVonKarman(body.modes, body.stiffening.membrane)
        )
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


class PointKinematics:
    """Global position r = R + A (s0 + E q_f) of a body point and its derivatives.

    All methods take the body's coordinates x (and velocities v); derivative
    shapes are (2, n) or (n, n) with n = 3 + m.
    """

    dim = 2

    def __init__(self, op):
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


# -- forces: the former methods of flexdae.mbs.forces' resolved forces --------------
def _point(kin):
    """The oracle's kinematics of a resolved primitive (its data: s0, E or k, n)."""
    if kin.dim == 2:
        return PointKinematics(kin)
    return CoordinateKinematics(kin.k, kin.n)


class OGravity:
    def __init__(self, f):
        self.name, self.g, self.items, self.bodies = f.name, f.g, f.items, f.bodies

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


class OPointForce:
    def __init__(self, f):
        self.name, self.i, self.fn, self.body_frame = f.name, f.i, f.fn, f.body_frame
        self.kin = PointKinematics(f.kin)
        self.bodies = [f.i]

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


class OConstantPointForce(OPointForce):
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


class OSpringDamper:
    def __init__(self, f):
        self.name, self.k, self.c, self.ground, self.l0 = f.name, f.k, f.c, f.ground, f.l0
        self.ends = [(i, PointKinematics(kin)) for i, kin in f.ends]
        self.bodies = [i for i, _ in self.ends]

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


class OTorsional:
    def __init__(self, f):
        self.name, self.k, self.c, self.a0, self.idx = f.name, f.k, f.c, f.a0, f.idx
        self.bodies = [i for i, _ in self.idx]
        self.sign = [1.0, -1.0][: len(self.idx)]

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


def oracle_force(f):
    """The oracle's version of a resolved force of flexdae.mbs.forces."""
    if isinstance(f, _Gravity):
        return OGravity(f)
    if isinstance(f, _ConstantPointForce):
        return OConstantPointForce(f)
    if isinstance(f, _PointForce):
        return OPointForce(f)
    if isinstance(f, _SpringDamper):
        return OSpringDamper(f)
    if isinstance(f, _Torsional):
        return OTorsional(f)
    raise TypeError(f"no oracle for {f!r}")


# -- constraints: the former methods of flexdae.mbs.constraints.ResolvedConstraint ---
class OTerm:
    def __init__(self, tm):
        self.body, self.L, self.kin = tm.body, tm.L, _point(tm.kin)


class OConstraint:
    def __init__(self, rc):
        self.name, self.nrows, self.c, self.motion = rc.name, rc.nrows, rc.c, rc.motion
        self.terms = [OTerm(tm) for tm in rc.terms]

    def phi(self, xs, t):
        out = -self.c.copy()
        for tm in self.terms:
            out += tm.L @ tm.kin.value(xs[tm.body])
        if self.motion is not None:
            out -= self.motion.f(t)
        return out

    def _motion_many(self, fn, t):
        return np.fromiter((fn(tk) for tk in t), float, t.size)[:, None]

    def phi_many(self, Xs, t):
        """phi() at many times: Xs per-body (T, n_i), t (T,) -> (T, nrows)."""
        out = np.tile(-self.c, (t.size, 1))
        for tm in self.terms:
            out += tm.kin.value_many(Xs[tm.body]) @ tm.L.T
        if self.motion is not None:
            out -= self._motion_many(self.motion.f, t)
        return out

    def phi_t_many(self, t):
        if self.motion is None:
            return np.zeros((t.size, self.nrows))
        return -np.repeat(self._motion_many(self.motion.df, t), self.nrows, axis=1)

    def gamma_many(self, Xs, Vs, t):
        if self.motion is None:
            out = np.zeros((t.size, self.nrows))
        else:
            out = np.repeat(self._motion_many(self.motion.ddf, t), self.nrows, axis=1)
        for tm in self.terms:
            out -= tm.kin.quad_many(Xs[tm.body], Vs[tm.body]) @ tm.L.T
        return out

    def phi_t(self, t):
        return -np.full(self.nrows, self.motion.df(t)) if self.motion else np.zeros(self.nrows)

    def gamma(self, xs, vs, t):
        out = np.full(self.nrows, self.motion.ddf(t)) if self.motion else np.zeros(self.nrows)
        for tm in self.terms:
            out -= tm.L @ tm.kin.quad(xs[tm.body], vs[tm.body])
        return out


# -- the DAE body by body (the former flexdae.dae.System) ----------------------------
class ReferenceSystem:
    """Numerical form of a model. Pure functions of (t, y, y'); no solver state."""

    def __init__(self, model):
        self.model = model
        self.layout = model.layout()
        index = {b.name: (i, b) for i, b in enumerate(model.bodies)}
        self.dyn = [BodyDynamics(b) for b in model.bodies]
        self.sl = [self.layout.bodies[b.name] for b in model.bodies]
        self.constraints = [OConstraint(c.resolve(index)) for c in model.constraints]
        self.cl = [self.layout.joints[c.name] for c in model.constraints]
        self.forces = [oracle_force(f.resolve(index)) for f in model.forces]
        self.nq, self.nc = self.layout.nq, self.layout.nc

    # -- helpers --------------------------------------------------------------
    def split(self, q):
        return [q[s] for s in self.sl]

    def mass(self, q) -> np.ndarray:
        M = np.zeros((self.nq, self.nq))
        for d, s in zip(self.dyn, self.sl):
            M[s, s] = d.mass(q[s])
        return M

    def applied(self, t, q, v) -> np.ndarray:
        """Q(q, v, t): quadratic velocity, elastic and applied forces, shape (nq,)."""
        Q = np.empty(self.nq)
        for d, s in zip(self.dyn, self.sl):
            Q[s] = d.forces(q[s], v[s])
        if self.forces:
            xs, vs = self.split(q), self.split(v)
            for f in self.forces:
                for i, Qi in f.generalized(t, xs, vs).items():
                    Q[self.sl[i]] += Qi
        return Q

    def phi(self, q, t) -> np.ndarray:
        xs = self.split(q)
        out = np.empty(self.nc)
        for c, s in zip(self.constraints, self.cl):
            out[s] = c.phi(xs, t)
        return out

    def phi_q(self, q) -> np.ndarray:
        xs = self.split(q)
        P = np.zeros((self.nc, self.nq))
        for c, s in zip(self.constraints, self.cl):
            for tm in c.terms:
                P[s, self.sl[tm.body]] += tm.L @ tm.kin.jac(xs[tm.body])
        return P

    def phi_t(self, t) -> np.ndarray:
        out = np.empty(self.nc)
        for c, s in zip(self.constraints, self.cl):
            out[s] = c.phi_t(t)
        return out

    def gamma(self, q, v, t) -> np.ndarray:
        xs, vs = self.split(q), self.split(v)
        out = np.empty(self.nc)
        for c, s in zip(self.constraints, self.cl):
            out[s] = c.gamma(xs, vs, t)
        return out

    def phi_q_hess(self, q, w) -> np.ndarray:
        """d/dq (Phi_q^T w) for a fixed multiplier-like vector w, shape (nq, nq)."""
        xs = self.split(q)
        H = np.zeros((self.nq, self.nq))
        for c, s in zip(self.constraints, self.cl):
            ws = w[s]
            for tm in c.terms:
                b = self.sl[tm.body]
                H[b, b] += tm.kin.hess(xs[tm.body], tm.L.T @ ws)
        return H

    def phi_q_v_q(self, q, v) -> np.ndarray:
        """d/dq (Phi_q v), shape (nc, nq)."""
        xs, vs = self.split(q), self.split(v)
        P = np.zeros((self.nc, self.nq))
        for c, s in zip(self.constraints, self.cl):
            for tm in c.terms:
                P[s, self.sl[tm.body]] += tm.L @ tm.kin.djv(xs[tm.body], vs[tm.body])
        return P

    # -- index-1 system ---------------------------------------------------------
    def index1(self, t, q, v):
        """Accelerations and multipliers from [[M, Phi_q^T], [Phi_q, 0]] [a; lam] = [Q; gamma].

        Returns
        -------
        a : ndarray, shape (nq,)
        lam : ndarray, shape (nc,)
        """
        M = self.mass(q)
        P = self.phi_q(q)
        n = self.nq
        A = np.zeros((n + self.nc, n + self.nc))
        A[:n, :n] = M
        A[:n, n:] = P.T
        A[n:, :n] = P
        rhs = np.concatenate([self.applied(t, q, v), self.gamma(q, v, t)])
        sol = np.linalg.solve(A, rhs)
        return sol[:n], sol[n:]

    # -- residual ---------------------------------------------------------------
    def make_residual(self, formulation: str):
        """The residual callback ``res(t, y, yp, out)`` for IDA."""
        L = self.layout
        sq, sv, sl, sm = L.q(), L.v(), L.lam(), L.mu()
        ggl = formulation == "ggl"

        def residual(t, y, yp, out):
            q, v, lam = y[sq], y[sv], y[sl]
            P = self.phi_q(q)
            out[sq] = yp[sq] - v
            a = yp[sv]
            Ma = np.empty(self.nq)
            for d, s in zip(self.dyn, self.sl):
                Ma[s] = d.mass(q[s]) @ a[s]
            out[sv] = Ma + P.T @ lam - self.applied(t, q, v)
            out[sl] = self.phi(q, t)
            if ggl:
                out[sq] += P.T @ y[sm]
                out[sm] = P @ v + self.phi_t(t)

        return residual

    def make_jacobian(self, formulation: str):
        """Dense analytic Jacobian ``jac(t, y, yp, res, cj, JJ)``: dF/dy + cj dF/dy'."""
        L = self.layout
        sq, sv, sl, sm = L.q(), L.v(), L.lam(), L.mu()
        ggl = formulation == "ggl"
        nq = self.nq
        eye = np.eye(nq)

        def jacobian(t, y, yp, res, cj, JJ):
            q, v, lam = y[sq], y[sv], y[sl]
            a = yp[sv]
            J = np.zeros(JJ.shape)
            P = self.phi_q(q)
            J[sq, sq] = cj * eye
            J[sq, sv] = -eye
            Jqq = self.phi_q_hess(q, lam)
            Jvv = np.zeros((nq, nq))
            for d, s in zip(self.dyn, self.sl):
                jx, jv = d.jacobians(q[s], v[s], a[s])
                Jqq[s, s] += jx
                Jvv[s, s] += jv + cj * d.mass(q[s])
            if self.forces:
                xs, vs = self.split(q), self.split(v)
                for f in self.forces:
                    for (i, j), (dx, dv) in f.jacobian(t, xs, vs).items():
                        if dx is not None:
                            Jqq[self.sl[i], self.sl[j]] -= dx
                        if dv is not None:
                            Jvv[self.sl[i], self.sl[j]] -= dv
            J[sv, sq] = Jqq
            J[sv, sv] = Jvv
            J[sv, sl] = P.T
            J[sl, sq] = P
            if ggl:
                mu = y[sm]
                J[sq, sq] += self.phi_q_hess(q, mu)
                J[sq, sm] = P.T
                J[sm, sq] = self.phi_q_v_q(q, v)
                J[sm, sv] = P
            JJ[:, :] = J

        return jacobian

    # -- many output times at once (post-processing) ------------------------------
    def split_many(self, Q):
        return [Q[:, s] for s in self.sl]

    def mass_many(self, Q) -> np.ndarray:
        M = np.zeros((Q.shape[0], self.nq, self.nq))
        for d, s in zip(self.dyn, self.sl):
            M[:, s, s] = d.mass_many(Q[:, s])
        return M

    def applied_many(self, t, Q, V) -> np.ndarray:
        F = np.empty_like(Q)
        for d, s in zip(self.dyn, self.sl):
            F[:, s] = d.forces_many(Q[:, s], V[:, s])
        for f in self.forces:  # few and cheap: one call per output time
            for k in range(t.size):
                xs, vs = self.split(Q[k]), self.split(V[k])
                for i, Qi in f.generalized(t[k], xs, vs).items():
                    F[k, self.sl[i]] += Qi
        return F

    def phi_q_many(self, Q) -> np.ndarray:
        Xs = self.split_many(Q)
        P = np.zeros((Q.shape[0], self.nc, self.nq))
        for c, s in zip(self.constraints, self.cl):
            for tm in c.terms:
                P[:, s, self.sl[tm.body]] += tm.L @ tm.kin.jac_many(Xs[tm.body])
        return P

    def phi_many(self, Q, t) -> np.ndarray:
        Xs = self.split_many(Q)
        out = np.empty((t.size, self.nc))
        for c, s in zip(self.constraints, self.cl):
            out[:, s] = c.phi_many(Xs, t)
        return out

    def phi_t_many(self, t) -> np.ndarray:
        out = np.empty((t.size, self.nc))
        for c, s in zip(self.constraints, self.cl):
            out[:, s] = c.phi_t_many(t)
        return out

    def gamma_many(self, Q, V, t) -> np.ndarray:
        Xs, Vs = self.split_many(Q), self.split_many(V)
        out = np.empty((t.size, self.nc))
        for c, s in zip(self.constraints, self.cl):
            out[:, s] = c.gamma_many(Xs, Vs, t)
        return out

    def outputs_many(self, t, Q, V, project_velocities: bool = False) -> dict:
        """Index-1 accelerations and multipliers, drift and energies at many times.

        The same equations as ``index1``, ``phi``, ``energy`` evaluated for all
        output times in a few batched products. With ``project_velocities``
        the velocities are first projected onto Phi_q v + Phi_t = 0 in the
        mass metric, [[M, Phi_q^T], [Phi_q, 0]] [dv; mu] = [0; -(Phi_q v +
        Phi_t)], v + dv (the smallest kinetic-energy change that satisfies the
        velocity constraints; for index-3 results, whose velocities IDA neither
        error-tests nor converges: solve.py), with the same matrix.

        Returns
        -------
        dict with ``v`` (T, nq, projected or as given), ``a`` (T, nq), ``lam``
        (T, nc), ``drift_position``, ``drift_velocity`` (of the velocities as
        given), ``kinetic``, ``strain``, ``potential`` (T,).
        """
        T, n = t.size, self.nq
        M = self.mass_many(Q)
        P = self.phi_q_many(Q)
        A = np.zeros((T, n + self.nc, n + self.nc))
        A[:, :n, :n] = M
        A[:, :n, n:] = P.transpose(0, 2, 1)
        A[:, n:, :n] = P
        PV = np.einsum("tij,tj->ti", P, V) + self.phi_t_many(t)
        drift_velocity = np.abs(PV).max(axis=1, initial=0.0)
        if project_velocities:
            rhs = np.concatenate([np.zeros((T, n)), -PV], axis=1)
            V = V + np.linalg.solve(A, rhs[..., None])[..., 0][:, :n]
        rhs = np.concatenate([self.applied_many(t, Q, V), self.gamma_many(Q, V, t)], axis=1)
        sol = np.linalg.solve(A, rhs[..., None])[..., 0]
        strain = np.zeros(T)
        for d, s in zip(self.dyn, self.sl):
            strain += d.strain_energy_many(Q[:, s])
        pot = np.zeros(T)
        for f in self.forces:
            if hasattr(f, "potential"):
                pot += [f.potential(self.split(Q[k])) for k in range(T)]
        return {
            "v": V,
            "a": sol[:, :n],
            "lam": sol[:, n:],
            "drift_position": np.abs(self.phi_many(Q, t)).max(axis=1, initial=0.0),
            "drift_velocity": drift_velocity,
            "kinetic": 0.5 * np.einsum("ti,tij,tj->t", V, M, V),
            "strain": strain,
            "potential": pot,
        }

    # -- energies -----------------------------------------------------------------
    def energy(self, q, v) -> dict:
        """Kinetic, strain and potential (of conservative applied forces) energy [J]."""
        xs, vs = self.split(q), self.split(v)
        kin = sum(d.kinetic_energy(x, w) for d, x, w in zip(self.dyn, xs, vs))
        strain = sum(d.strain_energy(x) for d, x in zip(self.dyn, xs))
        pot = sum(f.potential(xs) for f in self.forces if hasattr(f, "potential"))
        return {"kinetic": kin, "strain": strain, "potential": pot}
