"""The constrained equations of motion as a residual DAE F(t, y, y') = 0.

``System`` is prepared once from a Model and evaluates, for both
formulations (Haug 1989 ch. 6; Gear, Gupta & Leimkuhler 1985):

    index 3:  y = [q, v, lam]       q' - v = 0
                                    M(q) v' + Phi_q^T lam - Q(q, v, t) = 0
                                    Phi(q, t) = 0
    GGL:      y = [q, v, lam, mu]   q' - v + Phi_q^T mu = 0
                                    M(q) v' + Phi_q^T lam - Q = 0
                                    Phi(q, t) = 0
                                    Phi_q v + Phi_t = 0

and the analytic Jacobian dF/dy + cj dF/dy' that IDA needs, plus the index-1
system [[M, Phi_q^T], [Phi_q, 0]] [v'; lam] = [Q; gamma] used for consistent
initial values and for the reported multipliers.
"""

from __future__ import annotations

import numpy as np

from flexdae.errors import InputError
from flexdae.mbs.bodies import BodyDynamics
from flexdae.mbs.model import Model, StateLayout

FORMULATIONS = ("index3", "ggl")
# Implementations of the same residual and Jacobian (tests hold them equal to 1e-12):
#   "reference": this module's body-by-body methods (clear, slow: ~0.6 ms per call)
#   "numpy": kernel.Kernel, whole-model vectorized products
#   "numba": residual and Jacobian compiled by _numba (optional extra)
#   "auto": numba when it imports, else numpy
BACKENDS = ("auto", "numba", "numpy", "reference")


class System:
    """Numerical form of a model. Pure functions of (t, y, y'); no solver state."""

    def __init__(self, model: Model):
        self.model = model
        self.layout: StateLayout = model.layout()
        index = {b.name: (i, b) for i, b in enumerate(model.bodies)}
        self.dyn = [BodyDynamics(b) for b in model.bodies]
        self.sl = [self.layout.bodies[b.name] for b in model.bodies]
        self.constraints = [c.resolve(index) for c in model.constraints]
        self.cl = [self.layout.joints[c.name] for c in model.constraints]
        self.forces = [f.resolve(index) for f in model.forces]
        self.nq, self.nc = self.layout.nq, self.layout.nc
        self._kernel = None
        self.backend_used: dict = {}

    @property
    def kernel(self):
        """The vectorized form of these equations (``kernel.Kernel``), built on first use."""
        if self._kernel is None:
            from flexdae.dae.kernel import Kernel

            self._kernel = Kernel(self)
        return self._kernel

    def _resolve(self, backend: str) -> str:
        """The implementation that ``backend`` means here: numba, numpy or reference."""
        if backend not in BACKENDS:
            raise InputError(f"backend must be one of {BACKENDS}, got {backend!r}")
        if backend in ("auto", "numba"):
            from flexdae.dae import _numba
            if _numba.AVAILABLE:
                return "numba"
            if backend == "numba":
                raise InputError("backend 'numba' needs numba: pip install 'flexdae[fast]'")
            return "numpy"
        return backend

    def residual_function(self, formulation: str, backend: str = "auto"):
        """``res(t, y, yp, out)`` from the chosen implementation (see BACKENDS)."""
        used = self.backend_used[formulation] = self._resolve(backend)
        if used == "numba":
            from flexdae.dae import _numba
            return _numba.make_residual(self.kernel, formulation)
        if used == "numpy":
            return self.kernel.make_residual(formulation)
        return self.make_residual(formulation)

    def jacobian_function(self, formulation: str, backend: str = "auto"):
        """Dense ``jac(t, y, yp, res, cj, JJ)`` of the chosen implementation."""
        used = self._resolve(backend)
        if used == "numba":
            from flexdae.dae import _numba
            return _numba.make_jacobian(self.kernel, formulation)
        if used == "numpy":
            return self.kernel.make_jacobian(formulation)
        return self.make_jacobian(formulation)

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
