"""The whole model's residual and Jacobian as a few vectorized products.

``dae.System`` states the equations body by body and joint by joint: clear,
and the reference this module is tested against (to 1e-12), but each call
walks Python lists of bodies, constraints and points and costs ~0.6 ms on the
paper's slider-crank. ``Kernel`` evaluates the same residual and Jacobian
with no Python loop over bodies, nodes, joints or points: everything is
gathered once into model-wide arrays, in a permuted coordinate vector

    z = [R (2 nb: x_1, y_1, x_2, ...), theta (nb), q_f (all elastic, body by body)]

so each term of the floating-frame equations (``bodies`` module docstring) is
one product over all bodies at once.

Planar vectors are complex numbers here: a 2-vector (x, y) is x + iy, so
A(theta) x is e^{i theta} x, B(theta) x = dA/dtheta x is i e^{i theta} x,
A^T x is e^{-i theta} x, and a . b = Re(conj(a) b). A (2, m) body matrix such
as C (or a point's E) is the complex row C_x + i C_y. The R block of z,
interleaved x, y, is viewed as complex without copying.

Constraints are linear maps of primitives (``constraints`` module): all
joint points of all bodies are stacked, p = [r_1 ... r_np, coordinates], and

    Phi = L p - c - f(t),    Phi_q = L J_p(z),

with L constant. Point forces are points too: Q += J_p^T F, so the
generalized forces of the multipliers and of the point loads are one
product, ``_generalized``. Other applied forces (gravity, spring-dampers)
keep their per-force methods (``forces`` module).
"""

from __future__ import annotations

import numpy as np

from flexdae.mbs.forces import _PointForce


def _block_diag(blocks, sizes_r, sizes_c, dtype=float):
    out = np.zeros((sum(sizes_r), sum(sizes_c)), dtype=dtype)
    r = c = 0
    for B, nr, nc in zip(blocks, sizes_r, sizes_c):
        out[r : r + nr, c : c + nc] = B
        r, c = r + nr, c + nc
    return out


def _cx(x2: np.ndarray) -> np.ndarray:
    """Rows of 2-vectors (k, 2) -> complex (k,)."""
    return x2[:, 0] + 1j * x2[:, 1]


class Kernel:
    """Vectorized residual and Jacobian of a ``dae.System`` (the same equations).

    Parameters
    ----------
    system : dae.System
    """

    def __init__(self, system):
        self.system = system
        dyn = system.dyn
        nb = len(dyn)
        self.nb, self.nq, self.nc = nb, system.nq, system.nc
        ms = [d.n - 3 for d in dyn]
        self.mtot = mt = sum(ms)
        perm = [s.start + k for s in system.sl for k in (0, 1)]
        perm += [s.start + 2 for s in system.sl]
        perm += [s.start + 3 + k for s, m in zip(system.sl, ms) for k in range(m)]
        self.perm = np.array(perm, dtype=int)  # z = q[perm]
        self.iperm = np.argsort(self.perm)  # q = z[iperm]
        self.bf = np.repeat(np.arange(nb), ms)  # body of each elastic coordinate
        self.foff = np.concatenate([[0], np.cumsum(ms)]).astype(int)
        self.it = 2 * nb + np.arange(nb)  # theta positions in z
        self.F = slice(3 * nb, self.nq)  # elastic positions in z
        # body invariants, model-wide
        self.mass = np.array([d.m for d in dyn], dtype=float)
        self.J0 = np.array([d.J0 for d in dyn], dtype=float)
        self.c0 = np.array([complex(*np.reshape(d.c0, 2)) for d in dyn])
        self.Cc = _block_diag([_cx(d.C.T)[None, :] for d in dyn], [1] * nb, ms, complex)
        self.CcH = self.Cc.conj().T.copy()
        self.c_sq = np.concatenate([d.c_sq for d in dyn]) if mt else np.zeros(0)
        self.b0 = np.concatenate([d.b0 for d in dyn]) if mt else np.zeros(0)
        self.G = _block_diag([d.G for d in dyn], ms, ms)
        self.Mff = _block_diag([d.Mff for d in dyn], ms, ms)
        self.K = _block_diag([d.K for d in dyn], ms, ms)
        self.D = _block_diag([d.D for d in dyn], ms, ms)
        self.has_D = bool(np.any(self.D))
        self.stiff = [
            (slice(self.foff[i], self.foff[i + 1]), d.stiff)
            for i, d in enumerate(dyn)
            if d.stiff is not None
        ]
        self._primitives(system)

    # -- set-up ------------------------------------------------------------------
    def _primitives(self, system):
        """Stack the joint points, joint coordinates and point forces of the model."""
        nb, mt = self.nb, self.mtot
        points, coords, rows = [], [], []
        for c, cs in zip(system.constraints, system.cl):
            for tm in c.terms:
                if tm.kin.dim == 2:
                    rows.append((cs.start, "p", len(points), tm.L))
                    points.append((tm.body, tm.kin.s0, tm.kin.E))
                else:
                    rows.append((cs.start, "c", len(coords), tm.L))
                    coords.append(self._zindex(tm.body, tm.kin.k))
        self.n_joint_points = len(points)
        self.point_forces, self.other_forces = [], []
        for f in system.forces:
            if isinstance(f, _PointForce):
                self.point_forces.append((len(points), f))
                points.append((f.i, f.kin.s0, f.kin.E))
            else:
                self.other_forces.append(f)
        npt, ncrd = len(points), len(coords)
        self.npt, self.ncrd = npt, ncrd
        self.pb = np.array([p[0] for p in points], dtype=int)
        self.s0 = np.array([complex(*np.reshape(p[1], 2)) for p in points], dtype=complex)
        self.Ec = np.zeros((npt, mt), dtype=complex)
        for k, (b, _, E) in enumerate(points):
            self.Ec[k, self.foff[b] : self.foff[b + 1]] = E[0] + 1j * E[1]
        self.EcH = self.Ec.conj().T.copy()
        self.Sel = np.zeros((nb, npt))  # per-body sums over points
        self.Sel[self.pb, np.arange(npt)] = 1.0
        nprim = 2 * npt + ncrd
        self.L = np.zeros((self.nc, nprim))
        for r0, kind, idx, Lb in rows:
            nr = Lb.shape[0]
            if kind == "p":
                self.L[r0 : r0 + nr, 2 * idx : 2 * idx + 2] += Lb
            else:
                self.L[r0 : r0 + nr, 2 * npt + idx] += Lb[:, 0]
        self.LT = self.L.T.copy()
        self.crd = np.array(coords, dtype=int)
        self.c = np.concatenate([c.c for c in system.constraints]) if self.nc else np.zeros(0)
        self.motions = [
            (cs, c.motion) for c, cs in zip(system.constraints, system.cl) if c.motion is not None
        ]
        Jc = np.zeros((nprim, self.nq))  # constant part of J_p: dr/dR = I, coordinates
        k = np.arange(npt)
        Jc[2 * k, 2 * self.pb] = 1.0
        Jc[2 * k + 1, 2 * self.pb + 1] = 1.0
        Jc[2 * npt + np.arange(ncrd), self.crd] = 1.0
        self.Jconst = Jc
        self.ith = 2 * nb + self.pb  # theta position (z) of each point's body

    def _zindex(self, body, k):
        if k < 2:
            return 2 * body + k
        if k == 2:
            return 2 * self.nb + body
        return 3 * self.nb + self.foff[body] + (k - 3)

    # -- shared pieces -------------------------------------------------------------
    def _state(self, t, q):
        """Everything the residual and Jacobian share at (t, q)."""
        nb = self.nb
        z = q[self.perm]
        th = z[2 * nb : 3 * nb]
        e = np.exp(1j * th)
        qf = z[3 * nb :]
        sp = self.s0 + self.Ec @ qf if self.mtot else self.s0
        ep = e[self.pb]
        Asp = ep * sp
        W = np.zeros(self.npt, dtype=complex)  # point-force part of the point weights
        bodyframe = []
        for k, f in self.point_forces:
            F = np.asarray(f.fn(t), float)
            Fc = complex(F[0], F[1])
            if f.body_frame:
                bodyframe.append((k, ep[k] * Fc))
                Fc = ep[k] * Fc
            W[k] = -Fc
        return z, e, qf, ep, Asp, W, bodyframe

    def _generalized(self, W, ep, Asp, wcoord=None):
        """sum_k J_k^T w_k for complex point weights W (npt,), in z order (nq,)."""
        nb = self.nb
        g = np.empty(self.nq)
        g[: 2 * nb] = (self.Sel @ W).view(float)
        g[2 * nb : 3 * nb] = self.Sel @ (np.conj(1j * Asp) * W).real
        if self.mtot:
            g[3 * nb :] = (self.EcH @ (np.conj(ep) * W)).real
        if wcoord is not None and self.ncrd:
            g += np.bincount(self.crd, wcoord, self.nq)
        return g

    def _weights(self, lam):
        """Point weights and coordinate weights of L^T lam."""
        wl = self.LT @ lam
        W = np.zeros(self.npt, dtype=complex)
        W[: self.n_joint_points] = wl[: 2 * self.n_joint_points].view(complex)
        return W, wl[2 * self.npt :]

    def _motion(self, t, which):
        out = np.zeros(self.nc)
        for cs, m in self.motions:
            out[cs] = getattr(m, which)(t)
        return out

    def body_terms(self, z, vz, az, e, qf):
        """M(z) a - Q_v - Q_e of all bodies, in z order (nq,)."""
        nb = self.nb
        w = vz[2 * nb : 3 * nb]
        aR, al = az[: 2 * nb].view(complex), az[2 * nb : 3 * nb]
        out = np.empty(self.nq)
        sb = self.c0 + self.Cc @ qf if self.mtot else self.c0
        As = e * sb
        Bs = 1j * As
        if not self.mtot:  # rigid bodies only
            out[: 2 * nb] = (self.mass * aR + Bs * al - As * w**2).view(float)
            out[2 * nb :] = (np.conj(Bs) * aR).real + self.J0 * al
            return out
        vf, af = vz[3 * nb :], az[3 * nb :]
        bf = self.bf
        wf = w[bf]
        Mq = self.Mff @ qf
        csq = self.c_sq + Mq
        btf = self.b0 + self.G @ qf
        Mtt = self.J0 + np.bincount(bf, (2 * self.c_sq + Mq) * qf, nb)
        out[: 2 * nb] = (
            self.mass * aR + Bs * al + e * (self.Cc @ (af + 2j * w[bf] * vf)) - As * w**2
        ).view(float)
        out[2 * nb : 3 * nb] = (
            (np.conj(Bs) * aR).real + Mtt * al + np.bincount(bf, btf * af + 2 * wf * csq * vf, nb)
        )
        Qf = (
            (self.CcH @ (np.conj(e) * aR)).real
            + btf * al[bf]
            + self.Mff @ af
            - wf**2 * csq
            + 2 * wf * (self.G @ vf)
            + self.K @ qf
        )
        if self.has_D:
            Qf += self.D @ vf
        for fs, st in self.stiff:
            Qf[fs] += st.force(qf[fs])
        out[3 * nb :] = Qf
        return out

    # -- residual ------------------------------------------------------------------
    def make_residual(self, formulation: str):
        """``res(t, y, yp, out)`` for IDA, equal to ``dae.System.make_residual``'s."""
        L = self.system.layout
        sq, sv, sl, sm = L.q(), L.v(), L.lam(), L.mu()
        ggl = formulation == "ggl"
        perm, iperm, nb, npt = self.perm, self.iperm, self.nb, self.npt
        system = self.system

        def residual(t, y, yp, out):
            q, v = y[sq], y[sv]
            z, e, qf, ep, Asp, W, _ = self._state(t, q)
            vz = v[perm]
            Wl, wc = self._weights(y[sl])
            F = self.body_terms(z, vz, yp[sv][perm], e, qf)
            F += self._generalized(W + Wl, ep, Asp, wc)
            out[sv] = F[iperm]
            if self.other_forces:
                xs, vs = system.split(q), system.split(v)
                ov = out[sv]
                for f in self.other_forces:
                    for i, Qi in f.generalized(t, xs, vs).items():
                        ov[system.sl[i]] -= Qi
            r = z[: 2 * nb].view(complex)[self.pb] + Asp
            p = np.concatenate([r.view(float)[: 2 * npt], z[self.crd]])
            out[sq] = yp[sq] - v
            out[sl] = self.L @ p - self.c - self._motion(t, "f")
            if ggl:
                Wm, wcm = self._weights(y[sm])
                out[sq] += self._generalized(Wm, ep, Asp, wcm)[iperm]
                w = vz[2 * nb : 3 * nb][self.pb]
                rv = vz[: 2 * nb].view(complex)[self.pb] + 1j * Asp * w
                if self.mtot:
                    rv += ep * (self.Ec @ vz[3 * nb :])
                pv = np.concatenate([rv.view(float), vz[self.crd]])
                out[sm] = self.L @ pv - self._motion(t, "df")

        return residual

    # -- Jacobian ------------------------------------------------------------------
    def _rows_per_body(self, vals):
        """Per-elastic-coordinate values placed in their body's row: (nb, m_tot)."""
        X = np.zeros((self.nb, self.mtot), dtype=vals.dtype)
        X[self.bf, np.arange(self.mtot)] = vals
        return X

    @staticmethod
    def _put_rows(J, cols, X):
        """Complex rows X (nb, k) into the real R rows (2b: real, 2b+1: imag) of J."""
        nb2 = 2 * X.shape[0]
        J[0:nb2:2, cols] = X.real
        J[1:nb2:2, cols] = X.imag

    def body_jacobians(self, z, vz, az, e, qf, cj):
        """d(body terms)/dz + d/dv + cj M, each (nq, nq) in z order: (Jx, Jv + cj M)."""
        nb, nq, it, F = self.nb, self.nq, self.it, self.F
        w = vz[2 * nb : 3 * nb]
        aR, al = az[: 2 * nb].view(complex), az[2 * nb : 3 * nb]
        Jx = np.zeros((nq, nq))
        Jv = np.zeros((nq, nq))
        M = np.zeros((nq, nq))
        iR = np.arange(2 * nb)
        M[iR, iR] = np.repeat(self.mass, 2)
        sb = self.c0 + self.Cc @ qf if self.mtot else self.c0
        As = e * sb
        Bs = 1j * As
        ib = np.arange(nb)
        M[2 * ib, it], M[2 * ib + 1, it] = Bs.real, Bs.imag
        M[it, 2 * ib], M[it, 2 * ib + 1] = Bs.real, Bs.imag
        Jx[it, it] = -(np.conj(As) * aR).real
        if not self.mtot:
            M[it, it] = self.J0
            RT = -As * al - Bs * w**2
            Jx[2 * ib, it], Jx[2 * ib + 1, it] = RT.real, RT.imag
            RT = -2 * w * As
            Jv[2 * ib, it], Jv[2 * ib + 1, it] = RT.real, RT.imag
            return Jx, Jv + cj * M
        vf, af = vz[3 * nb :], az[3 * nb :]
        bf = self.bf
        wf = w[bf]
        Mq = self.Mff @ qf
        csq = self.c_sq + Mq
        btf = self.b0 + self.G @ qf
        Caf, Cvf = self.Cc @ af, self.Cc @ vf
        eC = e[:, None] * self.Cc  # A C as complex rows (nb, m_tot)
        col_f = np.arange(3 * nb, nq)
        # mass matrix
        M[it, it] = self.J0 + np.bincount(bf, (2 * self.c_sq + Mq) * qf, nb)
        self._put_rows(M, F, eC)
        M[F, : 2 * nb] = M[: 2 * nb, F].T
        Btf = self._rows_per_body(btf)
        M[it, F] = Btf
        M[F, it] = Btf.T
        M[F, F] = self.Mff
        # d/dz
        RT = -As * al + 1j * e * Caf - Bs * w**2 - 2 * w * e * Cvf
        Jx[2 * ib, it], Jx[2 * ib + 1, it] = RT.real, RT.imag
        self._put_rows(Jx, F, (1j * al - w**2)[:, None] * eC)
        h = -1j * np.conj(e) * aR  # B^T a_R
        Jx[it, F] = (np.conj(self.Cc) * h[:, None]).real + self._rows_per_body(
            2 * csq * al[bf] + self.G.T @ af + 2 * wf * (self.Mff @ vf)
        )
        Jx[col_f, it[bf]] = (self.CcH @ h).real
        Jff = al[bf][:, None] * self.G - (wf**2)[:, None] * self.Mff + self.K
        for fs, st in self.stiff:
            Jff[fs, fs] += st.tangent(qf[fs])
        Jx[F, F] = Jff
        # d/dv
        RT = -2 * w * As + 2j * e * Cvf
        Jv[2 * ib, it], Jv[2 * ib + 1, it] = RT.real, RT.imag
        self._put_rows(Jv, F, (2j * w)[:, None] * eC)
        Jv[it, it] = 2 * np.bincount(bf, csq * vf, nb)
        Jv[it, F] = self._rows_per_body(2 * wf * csq)
        Jv[col_f, it[bf]] = -2 * wf * csq + 2 * (self.G @ vf)
        Jv[F, F] = 2 * wf[:, None] * self.G + self.D
        return Jx, Jv + cj * M

    def _hessian(self, W, ep, Asp):
        """d/dz (sum_k J_k^T w_k) for constant complex point weights W: (nq, nq), z order."""
        nq, it = self.nq, self.it
        H = np.zeros((nq, nq))
        H[it, it] = self.Sel @ -(np.conj(Asp) * W).real
        if self.mtot:
            g = -1j * np.conj(ep) * W  # B^T w per point
            rows = ((self.Sel * g) @ np.conj(self.Ec)).real
            H[it, self.F] = rows
            H[self.F, it] = rows.T
        return H

    def primitives_jacobian(self, ep, Asp):
        """J_p (nprim, nq) in z order."""
        npt = self.npt
        J = self.Jconst.copy()
        k = np.arange(npt)
        Bsp = 1j * Asp
        J[2 * k, self.ith] = Bsp.real
        J[2 * k + 1, self.ith] = Bsp.imag
        if self.mtot:
            X = ep[:, None] * self.Ec
            J[0 : 2 * npt : 2, self.F] = X.real
            J[1 : 2 * npt : 2, self.F] = X.imag
        return J

    def _djv(self, vz, ep, Asp, qf):
        """d(J_p v)/dz, shape (nprim, nq), z order."""
        nb, npt = self.nb, self.npt
        w = vz[2 * nb : 3 * nb][self.pb]
        D = np.zeros((2 * npt + self.ncrd, self.nq))
        col = -Asp * w
        if self.mtot:
            col += 1j * ep * (self.Ec @ vz[3 * nb :])
            X = (1j * ep * w)[:, None] * self.Ec
            D[0 : 2 * npt : 2, self.F] = X.real
            D[1 : 2 * npt : 2, self.F] = X.imag
        k = np.arange(npt)
        D[2 * k, self.ith] = col.real
        D[2 * k + 1, self.ith] = col.imag
        return D

    def make_jacobian(self, formulation: str):
        """Dense ``jac(t, y, yp, res, cj, JJ)``: dF/dy + cj dF/dy', as dae.System's."""
        L = self.system.layout
        sq, sv, sl, sm = L.q(), L.v(), L.lam(), L.mu()
        ggl = formulation == "ggl"
        perm, iperm, nq = self.perm, self.iperm, self.nq
        system = self.system
        ixq = np.ix_(iperm, iperm)
        N = L.size(formulation)
        template = np.zeros((N, N))
        template[sq, sv] = -np.eye(nq)
        diag_q = (np.arange(nq), np.arange(nq))

        def jacobian(t, y, yp, res, cj, JJ):
            q, v = y[sq], y[sv]
            z, e, qf, ep, Asp, W, bodyframe = self._state(t, q)
            vz = v[perm]
            Jx, Jvv = self.body_jacobians(z, vz, yp[sv][perm], e, qf, cj)
            Wl, _ = self._weights(y[sl])
            Jqq = Jx + self._hessian(W + Wl, ep, Asp)
            for k, F in bodyframe:  # body-frame load: d(A F_b)/dtheta = B F_b
                Wk = np.zeros(self.npt, dtype=complex)
                Wk[k] = -1j * F
                Jqq[:, self.ith[k]] += self._generalized(Wk, ep, Asp)
            P = (self.L @ self.primitives_jacobian(ep, Asp))[:, iperm]
            J = template.copy()
            J[sv, sq] = Jqq[ixq]
            J[sv, sv] = Jvv[ixq]
            if self.other_forces:
                xs, vs = system.split(q), system.split(v)
                Jq, Jv = J[sv, sq], J[sv, sv]
                for f in self.other_forces:
                    for (i, j), (dx, dv) in f.jacobian(t, xs, vs).items():
                        if dx is not None:
                            Jq[system.sl[i], system.sl[j]] -= dx
                        if dv is not None:
                            Jv[system.sl[i], system.sl[j]] -= dv
            J[sq, sq][diag_q] = cj
            J[sv, sl] = P.T
            J[sl, sq] = P
            if ggl:
                Wm, _ = self._weights(y[sm])
                J[sq, sq] += self._hessian(Wm, ep, Asp)[ixq]
                J[sq, sm] = P.T
                J[sm, sq] = (self.L @ self._djv(vz, ep, Asp, qf))[:, iperm]
                J[sm, sv] = P
            JJ[:, :] = J

        return jacobian
