"""The residual DAE of a model, F(t, y, y') = 0, ready for a solver.

``System`` is prepared once from a Model: it resolves the constraints and
forces, packs the model's constants (``flexdae.dae.arrays``) and hands out,
for both formulations (Haug 1989 ch. 6; Gear, Gupta & Leimkuhler 1985),

    index 3:  y = [q, v, lam]       q' - v = 0
                                    M(q) v' + Phi_q^T lam - Q(q, v, t) = 0
                                    Phi(q, t) = 0
    GGL:      y = [q, v, lam, mu]   q' - v + Phi_q^T mu = 0
                                    M(q) v' + Phi_q^T lam - Q = 0
                                    Phi(q, t) = 0
                                    Phi_q v + Phi_t = 0,

(elastic coordinates without inertia, the lumped-mass rotations kept as
coordinates, take velocity-level rows instead of q' = v: ``equations.
massless_rows``; quasi-static elastic coordinates keep their row of M but not
their column: M(q) v' is M(q) (mask v'), ``equations.inertial_columns``), the
residual and its analytic Jacobian dF/dy + cj dF/dy' as IDA callbacks,
the index-1 system [[M, Phi_q^T], [Phi_q, 0]] [v'; lam] = [Q; gamma] for
consistent initial values, and the batched post-processing of many output
times (``outputs_many``). Every one of them evaluates the equations of
``flexdae.dae.equations``: compiled by numba for the parts this model has
(``backend="numba"``, the default when numba is installed;
``flexdae.dae.compiled``) or as plain Python loops (``backend="python"``: the
same numbers, ~100 times slower per call; for a machine without numba).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flexdae.dae import equations
from flexdae.dae.arrays import assemble, evaluate, massless, quasi_static
from flexdae.errors import InputError, SolverError
from flexdae.fem.loops import dense_sink, triplet_sink
from flexdae.mbs.model import Model, StateLayout

FORMULATIONS = ("index3", "ggl")
# "auto": numba when it imports, else plain Python; both run the same source (dae/equations/)
BACKENDS = ("auto", "numba", "python")
# above this many coordinates M(q) is kept sparse in the post-processing and the initial
# values (``System.sparse``): the index-1 systems are solved by SuperLU (scipy), not LAPACK
SPARSE_COORDINATES = 400
# the mass matrices of this many output times at most per call of the sparse
# post-processing (their triplets: 24 bytes a nonzero)
_SPARSE_OUTPUT_NONZEROS = 1_000_000


class StateTerms(NamedTuple):
    """The terms of the equations at one state (``System.terms``)."""

    mass: np.ndarray  # M, (nq, nq); a scipy.sparse csc_array where ``System.sparse``
    phi_q: np.ndarray  # Phi_q, (nc, nq)
    applied: np.ndarray  # Q(q, v, t), (nq,)
    gamma: np.ndarray  # (nc,)
    phi: np.ndarray  # Phi(q, t), (nc,)


class System:
    """Numerical form of a model. Pure functions of (t, y, y'); no solver state.

    Attributes
    ----------
    model : Model
    layout : StateLayout
    constraints : list of ResolvedConstraint
        In the model's order; ``cl`` their multiplier slices.
    forces : list
        The resolved applied forces.
    sl : list of slice
        Each body's coordinates in q.
    nq, nc : int
    arrays : flexdae.dae.arrays.Assembled
    backend_used : dict
        Formulation -> the backend its residual was built with.
    sparse : bool
        Whether M(q) is kept sparse (scipy) in ``terms``, ``index1`` and the
        post-processing: more than ``SPARSE_COORDINATES`` coordinates, unless given.
    """

    def __init__(self, model: Model, sparse: bool | None = None):
        self.model = model
        self.layout: StateLayout = model.layout()
        index = {b.name: (i, b) for i, b in enumerate(model.bodies)}
        self.constraints = [c.resolve(index) for c in model.constraints]
        self.cl = [self.layout.joint(c.name) for c in model.constraints]
        self.forces = [f.resolve(index) for f in model.forces]
        self.sl = [self.layout.body(b.name) for b in model.bodies]
        self.nq, self.nc = self.layout.nq, self.layout.nc
        self.arrays = assemble(model, self.layout, self.constraints, self.forces)
        self.backend_used: dict = {}
        # coordinates without inertia (equations.massless_rows) and the others
        ml = [s.start + 3 + np.flatnonzero(massless(b)) for s, b in zip(self.sl, model.bodies)]
        self.massless = np.concatenate([np.zeros(0, int)] + ml).astype(int)
        # quasi-static coordinates (FlexibleBody quasi_static_above): no column of M
        qs = [s.start + 3 + np.flatnonzero(quasi_static(b)) for s, b in zip(self.sl, model.bodies)]
        self.quasi_static = np.concatenate([np.zeros(0, int)] + qs).astype(int)
        # the coordinates whose accelerations the index-1 system solves for
        self.inertial = np.setdiff1d(
            np.arange(self.nq), np.union1d(self.massless, self.quasi_static)
        )
        self.sparse = self.nq > SPARSE_COORDINATES if sparse is None else bool(sparse)
        self._patterns: dict = {}  # formulation -> SparsePattern
        self._mass_nonzeros = None  # triplets of M(q) at one time (``_batch``)

    # -- backends -------------------------------------------------------------------
    @staticmethod
    def resolve_backend(backend: str) -> str:
        """The implementation that ``backend`` means here: "numba" or "python"."""
        if backend not in BACKENDS:
            raise InputError(f"backend must be one of {BACKENDS}, got {backend!r}")
        if backend == "python":
            return "python"
        from flexdae.dae import compiled

        if compiled.AVAILABLE:
            return "numba"
        if backend == "numba":
            raise InputError("backend 'numba' needs numba: pip install 'flexdae[fast]'")
        return "python"

    def equations(self, backend: str = "auto"):
        """The module whose functions evaluate this system's equations: compiled for the
        parts of this model (``flexdae.dae.compiled``: loaded from the cache, or compiled
        on first use) or plain."""
        if System.resolve_backend(backend) == "numba":
            from flexdae.dae import compiled

            return compiled.prepare(self.arrays, self.nq, self.layout.size("ggl"))
        return equations

    # -- IDA callbacks ------------------------------------------------------------------
    def _callback_setup(self, formulation: str, backend: str):
        """What both callbacks need: the equations module, the packed arrays, GGL?, the
        per-call inputs and the DAE size."""
        used = self.resolve_backend(backend)
        A = self.arrays
        N = self.layout.size(formulation)
        return used, self.equations(used), A.I, A.R, A.Z, formulation == "ggl", A.inputs_at(), N

    def kinematic_scale(self) -> float:
        """A factor for the kinematic rows q' - v (+ Phi_q^T mu) of the sparse solver's
        DAE: 1/100 of the largest stiffness entry of the bodies [N/m] (1 without one).

        Scaling rows changes no Newton iterate (J' = S J, F' = S F: the same
        correction), but it decides SuperLU_MT's pivots: with partial pivoting a q
        column's pivot is its largest entry, a stiffness entry of a dynamic row (10^9
        and more for a steel mesh) rather than the kinematic row's cj, and those row
        exchanges between the q and v halves fill the factors (measured: the 64 x 4
        quad9 strip, N = 4674, ran SuperLU_MT out of its preallocated memory, which
        ends the process; scaled, it runs). The factor is 1/100 of the largest entry
        (cj s >= K for any step below 10 ms): with the entry itself the 96 x 6 strip's
        Newton iterations failed 57 times in its first 273 steps (50 us: 174 Jacobians,
        47.8 s), with 1/10 or 1/100 of it never (94 steps, 8 Jacobians, 4.9-6.1 s); the
        64 x 4 strip's cost per step was within this machine's noise for 1, 1/10, 1/100
        (5.5, 6.3, 7.1 ms, separate runs)."""
        K = [abs(sp_abs(b.K)).max() for b in self.model.bodies if b.n_elastic]
        return float(max([1.0, *K]) * 1e-2) if K else 1.0

    def residual_function(self, formulation: str, backend: str = "auto", kinematic_scale=1.0):
        """``res(t, y, yp, out)`` for IDA.

        y and yp are copied into buffers owned here, so whatever arrays IDA or a
        caller passes (read-only views, slices) the compiled equations see one
        argument type: numba compiles a single specialisation. With numba the
        set-up loads (or compiles) the equations before any clock starts.
        ``kinematic_scale``: a factor on the kinematic rows (``kinematic_scale``)."""
        used, eq, I, R, Z, ggl, inputs, N = self._callback_setup(formulation, backend)
        scale = float(kinematic_scale)
        self.backend_used[formulation] = used
        Y, YP, OUT = np.empty((1, N)), np.empty((1, N)), np.empty((1, N))

        torques, nq = self.arrays.torques, self.nq

        def residual(t, y, yp, out):
            f, df, Fg, Fb = inputs(t)
            Y[0] = y
            YP[0] = yp
            eq.residual(I, R, Z, Y, YP, f, df, Fg, Fb, ggl, OUT)
            out[:] = OUT[0]
            for ia, ib, fn, state in torques:  # M a - Q = 0: -M on theta_a, +M on theta_b
                M = _torque(fn, state, t, y, ia, ib, nq)
                out[nq + ia] -= M
                if ib >= 0:
                    out[nq + ib] += M
            if scale != 1.0:
                out[:nq] *= scale

        return residual

    def jacobian_function(self, formulation: str, backend: str = "auto"):
        """Dense ``jac(t, y, yp, res, cj, JJ)``: dF/dy + cj dF/dy' into JJ (buffers as
        for ``residual_function``)."""
        used, eq, I, R, Z, ggl, inputs, N = self._callback_setup(formulation, backend)
        y1, yp1, J1 = np.empty(N), np.empty(N), np.empty((N, N))
        sink = dense_sink(J1)
        nq = self.nq

        def jacobian(t, y, yp, res, cj, JJ):
            _, _, Fg, Fb = inputs(t)
            y1[:] = y
            yp1[:] = yp
            J1.fill(0.0)
            eq.jacobian(I, R, Z, y1, yp1, float(cj), Fg[0], Fb[0], ggl, sink)
            JJ[:, :] = J1
            for (i, j), x in _torque_entries(self.arrays.torques, t, y, nq):
                JJ[i, j] += x

        return jacobian

    def sparse_pattern(self, formulation: str, backend: str = "auto") -> SparsePattern:
        """The sparsity of dF/dy + cj dF/dy' (``SparsePattern``), computed once per
        formulation from the order in which ``equations.jacobian`` writes its entries
        (at one random state: the same entries at every state), without an N x N array."""
        if formulation in self._patterns:
            return self._patterns[formulation]
        used, eq, I, R, Z, ggl, inputs, N = self._callback_setup(formulation, backend)
        rng = np.random.default_rng(12345)
        y, yp = rng.normal(size=N), rng.normal(size=N)
        _, _, Fg, Fb = inputs(0.0)
        Fb = Fb[0].copy()
        for k, _fn, body_frame in self.arrays.loads:  # every body-frame load on: its entries
            if body_frame:
                Fb[k] = 1.0 + 1.0j
        counter = triplet_sink(0)
        eq.jacobian(I, R, Z, y, yp, 1.0, Fg[0], Fb, ggl, counter)
        n = int(counter[4][0])
        sink = triplet_sink(n)
        eq.jacobian(I, R, Z, y, yp, 1.0, Fg[0], Fb, ggl, sink)
        rows, cols = sink[1], sink[2]
        # the applied torques' entries (Python callables: added after the compiled part)
        extra = [ij for ij, _ in _torque_entries(self.arrays.torques, 0.0, y, self.nq, True)]
        diag = np.arange(N)
        allr = np.concatenate([rows, diag, np.array([i for i, _ in extra], dtype=np.int64)])
        allc = np.concatenate([cols, diag, np.array([j for _, j in extra], dtype=np.int64)])
        keys, slot = np.unique(allc * N + allr, return_inverse=True)
        indices = (keys % N).astype(np.int32)
        indptr = np.zeros(N + 1, dtype=np.int64)
        np.add.at(indptr, keys // N + 1, 1)
        indptr = np.cumsum(indptr).astype(np.int32)
        pattern = SparsePattern(
            N=N,
            indptr=indptr,
            indices=indices,
            slot=slot[:n].astype(np.int64),
            extra=dict(zip(extra, slot[n + N :].tolist())),
            triplets=n,
        )
        self._patterns[formulation] = pattern
        return pattern

    def sparse_jacobian_function(
        self, formulation: str, backend: str = "auto", kinematic_scale=1.0
    ):
        """``jac(t, y, yp, res, cj, data)``: dF/dy + cj dF/dy' as the CSC data (nnz,) of
        ``sparse_pattern`` (what IDA's sparse linear solver takes), assembled from the
        triplets of ``equations.jacobian`` straight onto the pattern (no N x N array);
        ``kinematic_scale`` as for ``residual_function``."""
        used, eq, I, R, Z, ggl, inputs, N = self._callback_setup(formulation, backend)
        pattern = self.sparse_pattern(formulation, used)
        row_scale = np.where(pattern.indices < self.nq, float(kinematic_scale), 1.0)
        y1, yp1 = np.empty(N), np.empty(N)
        sink = triplet_sink(pattern.triplets)
        indptr = pattern.indptr.astype(np.int64)
        indices = pattern.indices.astype(np.int64)
        data = np.empty(indices.size)
        nq, torques, extra = self.nq, self.arrays.torques, pattern.extra

        def jacobian(t, y, yp, res, cj, JJ):
            _, _, Fg, Fb = inputs(t)
            y1[:] = y
            yp1[:] = yp
            sink[4][0] = 0
            eq.jacobian(I, R, Z, y1, yp1, float(cj), Fg[0], Fb[0], ggl, sink)
            missed = eq.scatter(
                pattern.slot, sink[1], sink[2], sink[3], sink[4][0], indptr, indices, data
            )
            if missed:
                raise SolverError(
                    f"sparse Jacobian: {missed} entries outside the pattern computed for "
                    f"this model ({formulation}); use linsolver='dense'"
                )
            for ij, x in _torque_entries(torques, t, y, nq):
                data[extra[ij]] += x
            np.multiply(data, row_scale, out=JJ)

        return jacobian

    def make_residual(self, formulation: str):
        """The plain-Python residual (``residual_function(..., backend="python")``)."""
        return self.residual_function(formulation, "python")

    def make_jacobian(self, formulation: str):
        """The plain-Python Jacobian (``jacobian_function(..., backend="python")``)."""
        return self.jacobian_function(formulation, "python")

    # -- single states (initial values) ---------------------------------------------------
    def _batch(self, t, Q, V, backend="auto"):
        """The equations' post-processed quantities at the times t and states Q, V (T, nq):
        M (T, nq, nq), or where ``sparse`` a list of T scipy csc_arrays, Phi_q, Q, gamma,
        Phi, Phi_q v + Phi_t, strain, potential, tensions, kinetic (``equations.outputs``)."""
        eq = self.equations(backend)
        A = self.arrays
        t = np.atleast_1d(np.asarray(t, float))
        T, nq = Q.shape[0], self.nq
        f, df, ddf, Fg, Fb = A.inputs(t)
        if self.sparse:
            n = self._mass_triplets(eq)
            SM = triplet_sink(T * n)
        else:
            Mbuf = np.zeros((T, nq, nq))
            SM = dense_sink(Mbuf.reshape(T * nq, nq))
        kin, *out = eq.outputs(A.I, A.R, A.Z, Q, V, f, df, ddf, Fg, Fb, A.F_const, SM)
        if self.sparse:
            import scipy.sparse as sp

            rows, cols, vals = SM[1], SM[2], SM[3]
            M = [
                sp.csc_array(
                    (
                        vals[k * n : (k + 1) * n],
                        (rows[k * n : (k + 1) * n] - k * nq, cols[k * n : (k + 1) * n]),
                    ),
                    shape=(nq, nq),
                )
                for k in range(T)
            ]
        else:
            M = Mbuf
        if A.torques:
            out[1] = out[1] + self.torque_forces(t, Q, V)[0]
        return (M, *out, kin)

    def _mass_triplets(self, eq) -> int:
        """How many triplets ``equations.outputs`` writes for M(q) at one time."""
        if self._mass_nonzeros is None:
            A = self.arrays
            Q = np.zeros((1, self.nq))
            f, df, ddf, Fg, Fb = A.inputs(np.zeros(1))
            counter = triplet_sink(0)
            eq.outputs(A.I, A.R, A.Z, Q, Q.copy(), f, df, ddf, Fg, Fb, A.F_const, counter)
            self._mass_nonzeros = int(counter[4][0])
        return self._mass_nonzeros

    def torque_forces(self, t, Q, V) -> tuple[np.ndarray, np.ndarray]:
        """The generalized forces (T, nq) of the applied torques at the times t (T,) and
        states Q, V (T, nq), and their power (T,) [W]: M (w_a - w_b) summed."""
        t = np.atleast_1d(np.asarray(t, float))
        G = np.zeros((t.size, self.nq))
        power = np.zeros(t.size)
        for ia, ib, fn, state in self.arrays.torques:
            rate = V[:, ia] - (V[:, ib] if ib >= 0 else 0.0)
            if state:
                angle = Q[:, ia] - (Q[:, ib] if ib >= 0 else 0.0)
                M = np.array([float(fn(tk, a, w)) for tk, a, w in zip(t, angle, rate)])
            else:
                M = evaluate(fn, t, ())
            G[:, ia] += M
            if ib >= 0:
                G[:, ib] -= M
            power += M * rate
        return G, power

    def terms(self, t, q, v=None) -> StateTerms:
        """M, Phi_q, Q, gamma and Phi at one state (v = 0 if not given), from one
        evaluation of the equations (for the consistent initial values)."""
        q = _owned(np.asarray(q, float)[None, :])
        v = np.zeros_like(q) if v is None else _owned(np.asarray(v, float)[None, :])
        M, P, Fq, gamma, phi, *_ = self._batch(t, q, v)
        return StateTerms(M[0], P[0], Fq[0], gamma[0], phi[0])

    def mass(self, q) -> np.ndarray:
        """M(q), shape (nq, nq)."""
        return self.terms(0.0, q).mass

    def applied(self, t, q, v) -> np.ndarray:
        """Q(q, v, t): quadratic velocity, elastic and applied forces, shape (nq,)."""
        return self.terms(t, q, v).applied

    def phi(self, q, t) -> np.ndarray:
        return self.terms(t, q).phi

    def phi_q(self, q) -> np.ndarray:
        return self.terms(0.0, q).phi_q

    def phi_t_many(self, t) -> np.ndarray:
        """Phi_t = -f'(t) at the times t (T,), shape (T, nc)."""
        return -self.arrays.inputs(np.asarray(t, float))[1]

    def phi_t(self, t) -> np.ndarray:
        """Phi_t = -f'(t), shape (nc,)."""
        return self.phi_t_many(np.atleast_1d(float(t)))[0]

    def gamma(self, q, v, t) -> np.ndarray:
        return self.terms(t, q, v).gamma

    def elastic_tangent(self, q) -> np.ndarray:
        """d(elastic force)/dq (the stiffness K and the nonlinear elastic tangent), (nq, nq),
        for the quasi-static start (``initial``)."""
        A = self.arrays
        q = np.ascontiguousarray(q, dtype=float)
        zero = np.zeros_like(q)
        Jx = np.zeros((self.nq, self.nq))
        equations.body_jacobians(
            dense_sink(Jx), dense_sink(np.zeros((self.nq, self.nq))), A.I, A.R, A.Z, q, zero, zero
        )
        equations.add_nl_tangents(dense_sink(Jx), A.I, A.R, q)
        Kt = np.zeros((self.nq, self.nq))
        for name in self.layout.bodies:
            f = self.layout.elastic_coordinates(name)
            Kt[f, f] = Jx[f, f]
        return Kt

    def index1(self, t, q, v):
        """Accelerations and multipliers from [[M, Phi_q^T], [Phi_q, 0]] [a; lam] = [Q; gamma].

        Returns
        -------
        a : ndarray, shape (nq,)
        lam : ndarray, shape (nc,)
        """
        st = self.terms(t, q, v)
        k = self.inertial
        if self.sparse:
            sol = _KKT(st.mass, st.phi_q, k).solve(st.applied[k], st.gamma)[None]
        else:
            sol = _index1_solve(
                st.mass[None][:, k][:, :, k],
                st.phi_q[None][:, :, k],
                st.applied[None][:, k],
                st.gamma[None],
            )
        a = np.zeros(self.nq)
        a[k] = sol[0, : k.size]
        if self.massless.size:
            a = self._massless_accelerations(q, v, a)
        return a, sol[0, k.size :]

    def massless_rows(self, q, v):
        """The velocity-level rows of the coordinates without inertia,
        (K_t v)_r (nq,: zero elsewhere), and their derivatives d/dq, d/dv (nq, nq)
        (``equations.massless_rows``; plain Python: for single states)."""
        A = self.arrays
        out = np.zeros(self.nq)
        Jq, Jv = np.zeros((self.nq, self.nq)), np.zeros((self.nq, self.nq))
        q, v = np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(v, dtype=float)
        equations.massless_rows(A.I, A.R, q, v, out, True, dense_sink(Jq), dense_sink(Jv))
        return out, Jq, Jv

    def _massless_accelerations(self, q, v, a):
        """a_r of the coordinates without inertia from the time derivative of their
        rows: K_t a + (d(K_t v)/dq) v = 0 in the rows r, solved for a_r."""
        r = self.massless
        _, Jq, Jv = self.massless_rows(q, v)
        a = a.copy()
        a[r] = 0.0
        a[r] = np.linalg.solve(Jv[np.ix_(r, r)], -(Jv[r] @ a + Jq[r] @ v))
        return a

    # -- many output times at once (post-processing) --------------------------------------
    def outputs_many(self, t, Q, V, project_velocities: bool = False, backend: str = "auto"):
        """Index-1 accelerations and multipliers, drift and energies at many times.

        With ``project_velocities`` the velocities are first projected onto
        Phi_q v + Phi_t = 0 in the mass metric, [[M, Phi_q^T], [Phi_q, 0]]
        [dv; mu] = [0; -(Phi_q v + Phi_t)], v + dv (the smallest kinetic-energy
        change that satisfies the velocity constraints; for index-3 results,
        whose velocities IDA neither error-tests nor converges: solve.ida).

        Returns
        -------
        dict with ``v`` (T, nq, projected or as given), ``a`` (T, nq), ``lam``
        (T, nc), ``drift_position``, ``drift_velocity`` (of the velocities as
        given), ``kinetic``, ``strain``, ``potential`` (T,) [J].
        """
        Q, V = _owned(Q), _owned(V)
        if self.sparse:
            return self._outputs_sparse(t, Q, V, project_velocities, backend)
        M, P, Fq, gamma, phi, pv, strain, pot, _, kin = self._batch(t, Q, V, backend)
        n = self.nq
        drift_velocity = np.abs(pv).max(axis=1, initial=0.0)
        if project_velocities:
            self._check_projection()
            dv = _index1_solve(M, P, np.zeros_like(Q), -pv)[:, :n]
            V = V + dv
            M, P, Fq, gamma, phi, pv, strain, pot, _, kin = self._batch(t, Q, V, backend)
        k = self.inertial
        sol = _index1_solve(M[:, k][:, :, k], P[:, :, k], Fq[:, k], gamma)
        a = np.zeros((Q.shape[0], n))
        a[:, k] = sol[:, : k.size]
        self._massless_rates(t, V, a)
        return _outputs_dict(V, a, sol[:, k.size :], phi, drift_velocity, kin, strain, pot)

    def _check_projection(self):
        if self.massless.size:
            raise InputError(
                "velocity projection (index-3 results) with coordinates without "
                "inertia is not supported; use formulation='ggl'"
            )

    def _massless_rates(self, t, V, a):
        still = np.union1d(self.massless, self.quasi_static)
        if still.size and V.shape[0] > 1:
            # no inertia of their own, no index-1 equation: the rate of the output velocities
            a[:, still] = np.gradient(V[:, still], np.asarray(t, float), axis=0)

    def _outputs_sparse(self, t, Q, V, project_velocities, backend):
        """``outputs_many`` with the sparse M of each time (``sparse``): the index-1
        systems [[M, Phi_q^T], [Phi_q, 0]] factorised by SuperLU once per time (the
        projection and the accelerations share it), the kinetic energy 1/2 v.M v from
        the bodies' products; in chunks that bound the mass matrices' triplets."""
        t = np.atleast_1d(np.asarray(t, float))
        T, n, k = Q.shape[0], self.nq, self.inertial
        chunk = max(
            1, _SPARSE_OUTPUT_NONZEROS // max(1, self._mass_triplets(self.equations(backend)))
        )
        V = V.copy()
        a = np.zeros((T, n))
        lam = np.empty((T, self.nc))
        phi_all, pv_all = np.empty((T, self.nc)), np.empty((T, self.nc))
        kin_all, strain_all, pot_all = np.empty(T), np.empty(T), np.empty(T)
        if project_velocities:
            self._check_projection()
        for c0 in range(0, T, chunk):
            c = slice(c0, min(T, c0 + chunk))
            Qc, Vc = Q[c], V[c]
            M, P, Fq, gamma, phi, pv, strain, pot, _, kin = self._batch(t[c], Qc, Vc, backend)
            pv_all[c] = pv
            kkt = [_KKT(M[i], P[i], k) for i in range(len(M))]
            if project_velocities:  # k: every coordinate (no massless ones)
                for i, K in enumerate(kkt):
                    Vc[i] += K.solve(np.zeros(n), -pv[i])[:n]
                V[c] = Vc
                M, P, Fq, gamma, phi, _, strain, pot, _, kin = self._batch(t[c], Qc, Vc, backend)
            for i, K in enumerate(kkt):
                sol = K.solve(Fq[i, k], gamma[i])
                a[c0 + i, k] = sol[: k.size]
                lam[c0 + i] = sol[k.size :]
            phi_all[c], kin_all[c], strain_all[c], pot_all[c] = phi, kin, strain, pot
        self._massless_rates(t, V, a)
        drift_velocity = np.abs(pv_all).max(axis=1, initial=0.0)
        return _outputs_dict(V, a, lam, phi_all, drift_velocity, kin_all, strain_all, pot_all)

    def powers_many(self, t, Q, V, backend: str = "auto") -> tuple[np.ndarray, np.ndarray]:
        """Power of the applied forces without a potential and of the elastic damping,
        each (T,) [W], at many times (``flexdae.post.energy``)."""
        eq = self.equations(backend)
        A = self.arrays
        Q, V = _owned(Q), _owned(V)
        _, _, _, Fg, Fb = A.inputs(np.asarray(t, float))
        Fvar = Fg - A.F_const[None, :]
        p_applied, p_damping = eq.powers(A.I, A.R, A.Z, Q, V, Fvar, Fb)
        if A.torques:
            p_applied = p_applied + self.torque_forces(t, Q, V)[1]
        return p_applied, p_damping

    def energy(self, q, v) -> dict:
        """Kinetic, strain and potential (of conservative applied forces) energy [J]."""
        Q, V = np.asarray(q, float)[None], np.asarray(v, float)[None]
        o = self.outputs_many(np.zeros(1), Q, V, backend="python")
        return {k: float(o[k][0]) for k in ("kinetic", "strain", "potential")}


class SparsePattern(NamedTuple):
    """The CSC sparsity of a DAE Jacobian (``System.sparse_pattern``).

    ``indptr`` (N + 1,), ``indices`` (nnz,) int32 as IDA's sparse matrix takes them;
    ``slot`` (triplets,): where each triplet of ``equations.jacobian`` adds, in its
    order; ``extra``: the data position of each applied torque's entry (row, col)."""

    N: int
    indptr: np.ndarray
    indices: np.ndarray
    slot: np.ndarray
    extra: dict
    triplets: int

    @property
    def nnz(self) -> int:
        return int(self.indices.size)

    def matrix(self, data=None):
        """The pattern (ones), or ``data`` on it, as a scipy csc_matrix (N, N)."""
        import scipy.sparse as sp

        values = np.ones(self.nnz) if data is None else data
        return sp.csc_matrix((values, self.indices, self.indptr), shape=(self.N, self.N))


class _KKT:
    """[[M_kk, Phi_q,k^T], [Phi_q,k, 0]] of one state, factorised once by SuperLU (scipy),
    for a sparse M (nq, nq) and Phi_q (nc, nq), k the coordinates kept (the inertial)."""

    def __init__(self, M, P, k):
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla

        Mk = sp.csc_array(M)[k][:, k]
        Pk = sp.csr_array(np.asarray(P)[:, k])
        A = sp.block_array([[Mk, Pk.T], [Pk, None]], format="csc")
        # symmetric: minimum degree on A^T + A (0.04 s on the 64 x 4 strip's, COLAMD 0.24)
        self.lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A")

    def solve(self, F, g) -> np.ndarray:
        return self.lu.solve(np.concatenate([F, g]))


def _outputs_dict(V, a, lam, phi, drift_velocity, kinetic, strain, pot) -> dict:
    return {
        "v": V,
        "a": a,
        "lam": lam,
        "drift_position": np.abs(phi).max(axis=1, initial=0.0),
        "drift_velocity": drift_velocity,
        "kinetic": kinetic,
        "strain": strain,
        "potential": pot,
    }


def _torque_entries(torques, t, y, nq, pattern=False):
    """The Jacobian entries ((row, col), value) of the state-dependent applied torques:
    dM/d(angle), dM/d(rate) by central differences (``pattern``: the entries with
    value 0, without calling the torques)."""
    out = []
    for ia, ib, fn, state in torques:
        if not state:
            continue
        dM_da, dM_dr = (0.0, 0.0) if pattern else _torque_slopes(fn, t, y, ia, ib, nq)
        for row, sign in ((ia, -1.0), (ib, 1.0)):
            if row < 0:
                continue
            out.append(((nq + row, ia), sign * dM_da))
            out.append(((nq + row, nq + ia), sign * dM_dr))
            if ib >= 0:
                out.append(((nq + row, ib), -sign * dM_da))
                out.append(((nq + row, nq + ib), -sign * dM_dr))
    return out


def _torque(fn, state: bool, t: float, y, ia: int, ib: int, nq: int) -> float:
    """M of one applied torque at time t and state y (q then v): M(t), or M(t, angle,
    rate) of the relative angle theta_a - theta_b and its rate (b = -1: the ground)."""
    if not state:
        return float(fn(t))
    angle = y[ia] - (y[ib] if ib >= 0 else 0.0)
    rate = y[nq + ia] - (y[nq + ib] if ib >= 0 else 0.0)
    return float(fn(t, angle, rate))


def _torque_slopes(fn, t: float, y, ia: int, ib: int, nq: int) -> tuple[float, float]:
    """dM/d(angle), dM/d(rate) of a state-dependent torque by central differences
    (steps 1e-7 of the value's size, at least 1e-7: rad, rad/s)."""
    angle = y[ia] - (y[ib] if ib >= 0 else 0.0)
    rate = y[nq + ia] - (y[nq + ib] if ib >= 0 else 0.0)
    ha = 1e-7 * max(1.0, abs(angle))
    hr = 1e-7 * max(1.0, abs(rate))
    dM_da = (float(fn(t, angle + ha, rate)) - float(fn(t, angle - ha, rate))) / (2 * ha)
    dM_dr = (float(fn(t, angle, rate + hr)) - float(fn(t, angle, rate - hr))) / (2 * hr)
    return dM_da, dM_dr


def sp_abs(A):
    """|A| of a dense or scipy sparse matrix (for its largest entry)."""
    import scipy.sparse as sp

    return abs(sp.csr_array(A)).data if sp.issparse(A) else np.abs(np.asarray(A))


def _owned(X) -> np.ndarray:
    """X as a writable, C-contiguous float array (a copy only where needed).

    numba compiles one specialisation per argument type, and read-only or
    strided arrays are other types: Results' arrays are read-only, so passing
    them through would compile the equations a second time (about a minute
    per entry point, measured in a fresh clone's test run)."""
    return np.require(X, dtype=np.float64, requirements=("C", "W"))


def _index1_solve(M, P, F, g) -> np.ndarray:
    """Solve [[M, P^T], [P, 0]] [x; y] = [F; g] at every time, (T, nq + nc)."""
    T, n = F.shape
    nc = g.shape[1]
    A = np.zeros((T, n + nc, n + nc))
    A[:, :n, :n] = M
    A[:, :n, n:] = P.transpose(0, 2, 1)
    A[:, n:, :n] = P
    rhs = np.concatenate([F, g], axis=1)
    return np.linalg.solve(A, rhs[..., None])[..., 0]
