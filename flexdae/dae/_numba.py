"""The residual and its Jacobian compiled with numba (optional extra ``flexdae[fast]``).

The same equations as ``kernel.Kernel.make_residual`` and
``Kernel.make_jacobian`` (and ``dae.System``'s), written as loops over
bodies, elastic coordinates and joint points in the original q order (body
b's coordinates start at ``qs[b]``: x, y, theta, then its m elastic
coordinates), which numba compiles to machine code: a residual call costs a
few microseconds instead of a hundred or more of numpy dispatch on the
paper's model, a Jacobian call 55-70x less than ``Kernel.make_jacobian``'s
~60 numpy calls (~10 us; 15-25x at 32 elements, where the m^2 loops of the
elastic blocks and zeroing JJ dominate; ratios timed in one process on a
loaded 2-core machine). IDA calls the residual 30-50x more often than the
Jacobian (the slider-crank at rtol 1e-6, per 0.1 s: 1249 and 45 calls with
1N1C; ~32 000 and 630-770 with the Nodal rod of 4 elements, stiff).

Both compiled functions read the model's constants from the same three flat
arrays (``pack``; ``_unpack`` gives the views). What stays in Python around
the compiled calls: the prescribed motions f(t) (residual only: they do not
depend on y) and point loads F(t) (user callables), geometric stiffening
(``stiffening``: its force, and its tangent in the Jacobian) and applied
forces other than point loads (``forces``: ``generalized``, ``jacobian``).
The tests check both against the reference to 1e-12.
"""

from __future__ import annotations

import weakref
from typing import NamedTuple

import numpy as np

try:
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised where numba is absent
    numba = None
    AVAILABLE = False


class Flat(NamedTuple):
    """The model's constant arrays in the layout the compiled residual reads."""

    nq: int
    nc: int
    qs: np.ndarray  # (nb,) first coordinate of each body in q
    ms: np.ndarray  # (nb,) elastic coordinates per body
    foff: np.ndarray  # (nb + 1,) offsets into the model-wide elastic arrays
    mass: np.ndarray
    J0: np.ndarray
    c0: np.ndarray  # (nb,) complex
    Cc: np.ndarray  # (m_tot,) complex: C of the coordinate's own body
    c_sq: np.ndarray
    b0: np.ndarray
    G: np.ndarray  # (m_tot, m_tot), block diagonal
    Mff: np.ndarray
    K: np.ndarray
    D: np.ndarray
    pb: np.ndarray  # (npt,) body of each point
    s0: np.ndarray  # (npt,) complex
    Ec: np.ndarray  # (npt, m_tot) complex
    Lr: np.ndarray  # L in coordinate form: rows, columns, values
    Lc: np.ndarray
    Lv: np.ndarray
    c: np.ndarray  # (nc,)
    crd: np.ndarray  # (ncrd,) q index of each coordinate primitive
    npt: int


def flatten(kernel) -> Flat:
    """The ``Flat`` arrays of a ``kernel.Kernel``."""
    sl = kernel.system.sl
    Lr, Lc = np.nonzero(kernel.L)
    return Flat(
        nq=kernel.nq,
        nc=kernel.nc,
        qs=np.array([s.start for s in sl], dtype=np.int64),
        ms=np.diff(kernel.foff).astype(np.int64),
        foff=kernel.foff.astype(np.int64),
        mass=kernel.mass,
        J0=kernel.J0,
        c0=kernel.c0.astype(complex),
        Cc=kernel.Cc[kernel.bf, np.arange(kernel.mtot)].astype(complex),
        c_sq=kernel.c_sq.astype(float),
        b0=kernel.b0.astype(float),
        G=np.ascontiguousarray(kernel.G),
        Mff=np.ascontiguousarray(kernel.Mff),
        K=np.ascontiguousarray(kernel.K),
        D=np.ascontiguousarray(kernel.D),
        pb=kernel.pb.astype(np.int64),
        s0=kernel.s0.astype(complex),
        Ec=np.ascontiguousarray(kernel.Ec),
        Lr=Lr.astype(np.int64),
        Lc=Lc.astype(np.int64),
        Lv=kernel.L[Lr, Lc].copy(),
        c=kernel.c.astype(float),
        crd=kernel.perm[kernel.crd].astype(np.int64),
        npt=kernel.npt,
    )


def _elastic(y, yp, nq, s, m):  # pragma: no cover - compiled
    """Views q_f, v_f, a_f of a body's elastic coordinates (first at q index s + 3).

    The loops index such views (and rows of the matrices) with k in range(m)
    rather than y[s + 3 + k]: numba's negative-index wraparound test is then
    provably dead and LLVM vectorizes the inner products (3x faster on a body
    of 63 elastic coordinates).
    """
    return y[s + 3 : s + 3 + m], y[nq + s + 3 : nq + s + 3 + m], yp[nq + s + 3 : nq + s + 3 + m]


def _frame_rotations(y, qs):  # pragma: no cover - compiled
    """e^{i theta} of every body frame, (nb,) complex."""
    e = np.empty(qs.size, dtype=np.complex128)
    for b in range(qs.size):
        th = y[qs[b] + 2]
        e[b] = np.cos(th) + 1j * np.sin(th)
    return e


def _point_vectors(y, nq, e, qs, ms, foff, pb, s0, Ec):  # pragma: no cover - compiled
    """A s_k (rotated body-frame position) and E_k v_f (body-frame elastic velocity)
    of every point, each (npt,) complex."""
    npt = pb.size
    sp = np.empty(npt, dtype=np.complex128)
    ev = np.empty(npt, dtype=np.complex128)
    for k in range(npt):
        b = pb[k]
        s, m, f0 = qs[b], ms[b], foff[b]
        acc = s0[k]
        accv = 0j
        for j in range(m):
            acc += Ec[k, f0 + j] * y[s + 3 + j]
            accv += Ec[k, f0 + j] * y[nq + s + 3 + j]
        sp[k] = e[b] * acc
        ev[k] = accv
    return sp, ev


def _constraint_weights(y, nq, nc, Lr, Lc, Lv, nprim, ggl):  # pragma: no cover - compiled
    """L^T lam and (GGL) L^T mu: the weights of the primitives, each (nprim,)."""
    wl = np.zeros(nprim)
    wm = np.zeros(nprim)
    for i in range(Lr.size):
        wl[Lc[i]] += Lv[i] * y[2 * nq + Lr[i]]
        if ggl:
            wm[Lc[i]] += Lv[i] * y[2 * nq + nc + Lr[i]]
    return wl, wm


def _residual(y, yp, out, ggl, f_t, df_t, Wf, ints, reals, cplx):  # pragma: no cover - compiled
    (
        nq,
        nc,
        npt,
        qs,
        ms,
        foff,
        pb,
        Lr,
        Lc,
        crd,
        mass,
        J0,
        c_sq,
        b0,
        G,
        Mff,
        K,
        D,
        Lv,
        c,
        c0,
        Cc,
        s0,
        Ec,
    ) = _unpack(ints, reals, cplx)
    nb = qs.size
    for i in range(nq):  # q' - v (+ Phi_q^T mu below, GGL)
        out[i] = yp[i] - y[nq + i]
    e = _frame_rotations(y, qs)
    # body terms: M a - Q_v - Q_e into the v equations
    for b in range(nb):
        s, m, f0 = qs[b], ms[b], foff[b]
        w = y[nq + s + 2]
        aR = yp[nq + s] + 1j * yp[nq + s + 1]
        al = yp[nq + s + 2]
        Cq = 0j
        Cav = 0j  # C (a_f + 2 i w v_f)
        Mtt = J0[b]
        th_sum = 0.0
        eb = e[b]
        qf, vf, af = _elastic(y, yp, nq, s, m)
        for j in range(m):
            gj = f0 + j
            qj, vj, aj = qf[j], vf[j], af[j]
            Cq += Cc[gj] * qj
            Cav += Cc[gj] * (aj + 2j * w * vj)
            Mr, Gr, Kr, Dr = (
                Mff[gj, f0 : f0 + m],
                G[gj, f0 : f0 + m],
                K[gj, f0 : f0 + m],
                D[gj, f0 : f0 + m],
            )
            Mq = 0.0
            Gq = 0.0
            Ma = 0.0
            Gv = 0.0
            Kq = 0.0
            Dv = 0.0
            for k in range(m):
                Mq += Mr[k] * qf[k]
                Ma += Mr[k] * af[k]
                Gq += Gr[k] * qf[k]
                Gv += Gr[k] * vf[k]
                Kq += Kr[k] * qf[k]
                Dv += Dr[k] * vf[k]
            csq = c_sq[gj] + Mq
            btf = b0[gj] + Gq
            Mtt += (2 * c_sq[gj] + Mq) * qj
            th_sum += btf * aj + 2 * w * csq * vj
            CaR = np.conj(Cc[gj]) * np.conj(eb) * aR
            out[nq + s + 3 + j] = CaR.real + btf * al + Ma - w * w * csq + 2 * w * Gv + Kq + Dv
        As = eb * (c0[b] + Cq)
        Bs = 1j * As
        FR = mass[b] * aR + Bs * al + eb * Cav - As * w * w
        out[nq + s] = FR.real
        out[nq + s + 1] = FR.imag
        out[nq + s + 2] = (np.conj(Bs) * aR).real + Mtt * al + th_sum
    # joint points and point loads
    sp, ev = _point_vectors(y, nq, e, qs, ms, foff, pb, s0, Ec)
    ncrd = crd.size
    nprim = 2 * npt + ncrd
    wl, wm = _constraint_weights(y, nq, nc, Lr, Lc, Lv, nprim, ggl)
    for k in range(npt):
        b = pb[k]
        s, m, f0 = qs[b], ms[b], foff[b]
        W = Wf[k] + wl[2 * k] + 1j * wl[2 * k + 1]
        _add_generalized(out, nq + s, m, f0, k, W, e[b], sp[k], Ec)
        if ggl:
            Wm = wm[2 * k] + 1j * wm[2 * k + 1]
            _add_generalized(out, s, m, f0, k, Wm, e[b], sp[k], Ec)
    for idx in range(ncrd):
        out[nq + crd[idx]] += wl[2 * npt + idx]
        if ggl:
            out[crd[idx]] += wm[2 * npt + idx]
    # constraints
    p = np.empty(nprim)
    pv = np.empty(nprim)
    for k in range(npt):
        b = pb[k]
        s, m, f0 = qs[b], ms[b], foff[b]
        r = y[s] + 1j * y[s + 1] + sp[k]
        p[2 * k], p[2 * k + 1] = r.real, r.imag
        if ggl:
            rv = y[nq + s] + 1j * y[nq + s + 1] + 1j * sp[k] * y[nq + s + 2] + e[b] * ev[k]
            pv[2 * k], pv[2 * k + 1] = rv.real, rv.imag
    for idx in range(ncrd):
        p[2 * npt + idx] = y[crd[idx]]
        pv[2 * npt + idx] = y[nq + crd[idx]]
    for i in range(nc):
        out[2 * nq + i] = -c[i] - f_t[i]
        if ggl:
            out[2 * nq + nc + i] = -df_t[i]
    for i in range(Lr.size):
        out[2 * nq + Lr[i]] += Lv[i] * p[Lc[i]]
        if ggl:
            out[2 * nq + nc + Lr[i]] += Lv[i] * pv[Lc[i]]


def _add_generalized(out, o, m, f0, k, W, eb, Asp, Ec):  # pragma: no cover - compiled
    """out[o: o + 3 + m] += J_k^T w for a point of a body whose coordinates start at o."""
    out[o] += W.real
    out[o + 1] += W.imag
    out[o + 2] += (np.conj(1j * Asp) * W).real
    g = np.conj(eb) * W
    for j in range(m):
        out[o + 3 + j] += (np.conj(Ec[k, f0 + j]) * g).real


def _jacobian(y, yp, cj, JJ, ggl, Wf, Wth, ints, reals, cplx):  # pragma: no cover - compiled
    """dF/dy + cj dF/dy' into the dense JJ, q order; ``Kernel.make_jacobian``'s blocks.

    Wf are the point loads' weights -F (as in ``_residual``), Wth their
    derivatives by the body angle (-i A F_b for body-frame loads, else 0).
    Geometric stiffening and the other applied forces are added by the caller.
    """
    (
        nq,
        nc,
        npt,
        qs,
        ms,
        foff,
        pb,
        Lr,
        Lc,
        crd,
        mass,
        J0,
        c_sq,
        b0,
        G,
        Mff,
        K,
        D,
        Lv,
        c,
        c0,
        Cc,
        s0,
        Ec,
    ) = _unpack(ints, reals, cplx)
    nb = qs.size
    JJ[:, :] = 0.0
    for i in range(nq):  # J[q, q] = cj I, J[q, v] = -I
        JJ[i, i] = cj
        JJ[i, nq + i] = -1.0
    e = _frame_rotations(y, qs)
    # body terms: d(M a - Q_v - Q_e)/dq (q columns) and d/dv + cj M (v columns),
    # block diagonal: body b's rows nq + s + k and columns s + k, nq + s + k
    for b in range(nb):
        s, m, f0 = qs[b], ms[b], foff[b]
        rx, ry, rt = nq + s, nq + s + 1, nq + s + 2  # rows: x, y, theta equations
        vx, vy, vt = nq + s, nq + s + 1, nq + s + 2  # v columns
        w = y[nq + s + 2]
        aR = yp[nq + s] + 1j * yp[nq + s + 1]
        al = yp[nq + s + 2]
        eb = e[b]
        h = -1j * np.conj(eb) * aR  # B^T a_R
        Cq = 0j
        Caf = 0j
        Cvf = 0j
        Mtt = J0[b]
        csv = 0.0  # sum_j csq_j v_j
        qf, vf, af = _elastic(y, yp, nq, s, m)
        GTa = np.zeros(m)  # G^T a_f
        for k in range(m):
            Gr, ak = G[f0 + k, f0 : f0 + m], af[k]
            for j in range(m):
                GTa[j] += Gr[j] * ak
        for j in range(m):
            gj = f0 + j
            qj, vj, aj = qf[j], vf[j], af[j]
            Mr, Gr, Kr, Dr = (
                Mff[gj, f0 : f0 + m],
                G[gj, f0 : f0 + m],
                K[gj, f0 : f0 + m],
                D[gj, f0 : f0 + m],
            )
            Mq = 0.0
            Mv = 0.0
            Gq = 0.0
            Gv = 0.0
            for k in range(m):
                Mq += Mr[k] * qf[k]
                Mv += Mr[k] * vf[k]
                Gq += Gr[k] * qf[k]
                Gv += Gr[k] * vf[k]
            csq = c_sq[gj] + Mq
            btf = b0[gj] + Gq
            Cq += Cc[gj] * qj
            Caf += Cc[gj] * aj
            Cvf += Cc[gj] * vj
            Mtt += (2 * c_sq[gj] + Mq) * qj
            csv += csq * vj
            eC = eb * Cc[gj]  # A C_j
            rj, qc, vc = nq + s + 3 + j, s + 3 + j, nq + s + 3 + j
            X = (1j * al - w * w) * eC  # R rows, q_f columns
            JJ[rx, qc] = X.real
            JJ[ry, qc] = X.imag
            X = (2j * w + cj) * eC  # R rows, v_f columns (with cj M_Rf)
            JJ[rx, vc] = X.real
            JJ[ry, vc] = X.imag
            JJ[rj, vx] = cj * eC.real  # cj M_fR
            JJ[rj, vy] = cj * eC.imag
            hC = (np.conj(Cc[gj]) * h).real
            JJ[rt, qc] = hC + 2 * csq * al + GTa[j] + 2 * w * Mv
            JJ[rj, s + 2] = hC
            JJ[rt, vc] = 2 * w * csq + cj * btf
            JJ[rj, vt] = -2 * w * csq + 2 * Gv + cj * btf
            Jq, Jv = JJ[rj, s + 3 : s + 3 + m], JJ[rj, nq + s + 3 : nq + s + 3 + m]
            for k in range(m):
                Jq[k] = al * Gr[k] - w * w * Mr[k] + Kr[k]
                Jv[k] = 2 * w * Gr[k] + Dr[k] + cj * Mr[k]
        As = eb * (c0[b] + Cq)
        Bs = 1j * As
        JJ[rx, vx] = cj * mass[b]
        JJ[ry, vy] = cj * mass[b]
        X = -As * al + 1j * eb * Caf - Bs * w * w - 2 * w * eb * Cvf
        JJ[rx, s + 2] = X.real
        JJ[ry, s + 2] = X.imag
        X = -2 * w * As + 2j * eb * Cvf + cj * Bs
        JJ[rx, vt] = X.real
        JJ[ry, vt] = X.imag
        JJ[rt, vx] = cj * Bs.real
        JJ[rt, vy] = cj * Bs.imag
        JJ[rt, s + 2] = -(np.conj(As) * aR).real
        JJ[rt, vt] = 2 * csv + cj * Mtt
    # joint points and point loads: A s_k and E_k v_f per point
    sp, ev = _point_vectors(y, nq, e, qs, ms, foff, pb, s0, Ec)
    ncrd = crd.size
    nprim = 2 * npt + ncrd
    wl, wm = _constraint_weights(y, nq, nc, Lr, Lc, Lv, nprim, ggl)
    # d(J_p^T w)/dq for the weights of lam and the loads (v rows), of mu (q rows)
    for k in range(npt):
        b = pb[k]
        s, m, f0 = qs[b], ms[b], foff[b]
        W = Wf[k] + wl[2 * k] + 1j * wl[2 * k + 1]
        _add_hessian(JJ, nq + s, s, m, f0, k, W, e[b], sp[k], Ec)
        if ggl:
            Wm = wm[2 * k] + 1j * wm[2 * k + 1]
            _add_hessian(JJ, s, s, m, f0, k, Wm, e[b], sp[k], Ec)
        if Wth[k] != 0:  # body-frame load: J_k^T d(-A F_b)/dtheta in the theta column
            _add_generalized(JJ[:, s + 2], nq + s, m, f0, k, Wth[k], e[b], sp[k], Ec)
    # Phi_q = L J_p into the lam rows (q columns); GGL: d(Phi_q v)/dq into the mu rows
    for i in range(Lr.size):
        r, col, lv = 2 * nq + Lr[i], Lc[i], Lv[i]
        if col >= 2 * npt:
            JJ[r, crd[col - 2 * npt]] += lv
            continue
        k = col // 2
        b = pb[k]
        s, m, f0 = qs[b], ms[b], foff[b]
        imag = col % 2 == 1
        wk = y[nq + s + 2]
        Bsp = 1j * sp[k]
        dv = -sp[k] * wk + 1j * e[b] * ev[k]  # d(J_k v)/dtheta
        JJ[r, s + 1 if imag else s] += lv
        JJ[r, s + 2] += lv * (Bsp.imag if imag else Bsp.real)
        if ggl:
            JJ[r + nc, s + 2] += lv * (dv.imag if imag else dv.real)
        for j in range(m):
            X = e[b] * Ec[k, f0 + j]
            JJ[r, s + 3 + j] += lv * (X.imag if imag else X.real)
            if ggl:
                X = 1j * wk * X
                JJ[r + nc, s + 3 + j] += lv * (X.imag if imag else X.real)
    # J[v, lam] = Phi_q^T; GGL: J[q, mu] = Phi_q^T, J[mu, v] = Phi_q
    for i in range(nc):
        for j in range(nq):
            P = JJ[2 * nq + i, j]
            JJ[nq + j, 2 * nq + i] = P
            if ggl:
                JJ[j, 2 * nq + nc + i] = P
                JJ[2 * nq + nc + i, nq + j] = P


def _add_hessian(JJ, r0, c0, m, f0, k, W, eb, Asp, Ec):  # pragma: no cover - compiled
    """JJ[r0:, c0:] += d(J_k^T w)/dx for a fixed point weight W of a body at (r0, c0)."""
    JJ[r0 + 2, c0 + 2] -= (np.conj(Asp) * W).real
    g = -1j * np.conj(eb) * W  # B^T w
    for j in range(m):
        X = (g * np.conj(Ec[k, f0 + j])).real
        JJ[r0 + 2, c0 + 3 + j] += X
        JJ[r0 + 3 + j, c0 + 2] += X


_HEADER = 8  # ints[:8] = nq, nc, nb, npt, m_tot, nnz(L), ncrd, 0


def pack(d: Flat):
    """``Flat`` as three flat arrays (int, float, complex): a cheap call signature.

    numba checks the type of every argument at each call; a NamedTuple of 24
    arrays costs ~20 us per call there, three arrays well under 1 us.
    """
    nb, mt, npt = d.qs.size, d.Cc.size, d.s0.size
    head = [d.nq, d.nc, nb, npt, mt, d.Lr.size, d.crd.size, 0]
    ints = np.concatenate([head, d.qs, d.ms, d.foff, d.pb, d.Lr, d.Lc, d.crd]).astype(np.int64)
    reals = np.concatenate(
        [
            d.mass,
            d.J0,
            d.c_sq,
            d.b0,
            d.G.ravel(),
            d.Mff.ravel(),
            d.K.ravel(),
            d.D.ravel(),
            d.Lv,
            d.c,
        ]
    ).astype(float)
    cplx = np.concatenate([d.c0, d.Cc, d.s0, d.Ec.ravel()]).astype(complex)
    return ints, reals, cplx


def _unpack(ints, reals, cplx):  # pragma: no cover - compiled
    """Views of ``pack``'s arrays, in Flat's order (less the sizes)."""
    nq, nc, nb, npt, mt, nnz, ncrd = ints[0], ints[1], ints[2], ints[3], ints[4], ints[5], ints[6]
    o = _HEADER
    qs = ints[o : o + nb]
    o += nb
    ms = ints[o : o + nb]
    o += nb
    foff = ints[o : o + nb + 1]
    o += nb + 1
    pb = ints[o : o + npt]
    o += npt
    Lr = ints[o : o + nnz]
    o += nnz
    Lc = ints[o : o + nnz]
    o += nnz
    crd = ints[o : o + ncrd]
    r = 0
    mass = reals[r : r + nb]
    r += nb
    J0 = reals[r : r + nb]
    r += nb
    c_sq = reals[r : r + mt]
    r += mt
    b0 = reals[r : r + mt]
    r += mt
    G = reals[r : r + mt * mt].reshape((mt, mt))
    r += mt * mt
    Mff = reals[r : r + mt * mt].reshape((mt, mt))
    r += mt * mt
    K = reals[r : r + mt * mt].reshape((mt, mt))
    r += mt * mt
    D = reals[r : r + mt * mt].reshape((mt, mt))
    r += mt * mt
    Lv = reals[r : r + nnz]
    r += nnz
    c = reals[r : r + nc]
    k = 0
    c0 = cplx[k : k + nb]
    k += nb
    Cc = cplx[k : k + mt]
    k += mt
    s0 = cplx[k : k + npt]
    k += npt
    Ec = cplx[k : k + npt * mt].reshape((npt, mt))
    return (
        nq,
        nc,
        npt,
        qs,
        ms,
        foff,
        pb,
        Lr,
        Lc,
        crd,
        mass,
        J0,
        c_sq,
        b0,
        G,
        Mff,
        K,
        D,
        Lv,
        c,
        c0,
        Cc,
        s0,
        Ec,
    )


if AVAILABLE:
    _unpack = numba.njit(cache=True)(_unpack)
    _frame_rotations = numba.njit(cache=True)(_frame_rotations)
    _point_vectors = numba.njit(cache=True)(_point_vectors)
    _constraint_weights = numba.njit(cache=True)(_constraint_weights)
    _elastic = numba.njit(cache=True)(_elastic)
    _add_generalized = numba.njit(cache=True)(_add_generalized)
    _residual = numba.njit(cache=True)(_residual)
    _add_hessian = numba.njit(cache=True)(_add_hessian)
    _jacobian = numba.njit(cache=True)(_jacobian)


def _as_ida_passes(n: int) -> np.ndarray:
    """Zeros (n,) typed as IDA's y and yp reach the callbacks: read-only.

    numba compiles (or loads from its cache) one specialization per argument
    type, and read-only is part of the type: a first call on such arrays at
    set-up keeps that cost out of the integration's clock (``simulate``'s own
    first residual call passes writable arrays).
    """
    y = np.zeros(n)
    y.flags.writeable = False
    return y


_PACKED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # kernel -> pack()


def _setup(kernel):
    """Packed arrays of a kernel (built once, shared by residual and Jacobian) and
    its point loads as (point index, force, q index of the body angle)."""
    if not AVAILABLE:
        raise ImportError("numba is not installed (pip install 'flexdae[fast]')")
    packed = _PACKED.get(kernel)
    if packed is None:
        packed = _PACKED[kernel] = pack(flatten(kernel))
    sl = kernel.system.sl
    point_forces = [(k, f, sl[f.i].start + 2) for k, f in kernel.point_forces]
    return (*packed, point_forces)


def _load_weights(point_forces, t, y, Wf, Wth=None):
    """The point loads' weights -F(t) (global), into Wf; with Wth, also their
    derivatives by the body angle, -B F_b, for loads given in the body frame."""
    for k, f, ith in point_forces:
        F = f.fn(t)
        Fc = complex(F[0], F[1])
        if f.body_frame:
            Fc *= complex(np.cos(y[ith]), np.sin(y[ith]))
            if Wth is not None:
                Wth[k] = -1j * Fc  # d(-A F_b)/dtheta = -B F_b
        Wf[k] = -Fc


def make_residual(kernel, formulation: str):
    """The compiled ``res(t, y, yp, out)``; same contract as ``Kernel.make_residual``."""
    ints, reals, cplx, point_forces = _setup(kernel)
    ggl = formulation == "ggl"
    system = kernel.system
    L = system.layout
    sq, sv = L.q(), L.v()
    nc, npt = kernel.nc, kernel.npt
    motions = kernel.motions
    stiff = [
        (slice(s.start + 3, s.stop), dyn.stiff)
        for s, dyn in zip(system.sl, system.dyn)
        if dyn.stiff is not None
    ]
    others = kernel.other_forces
    f_t = np.zeros(nc)
    df_t = np.zeros(nc)
    Wf = np.zeros(npt, dtype=complex)
    y0 = _as_ida_passes(L.size(formulation))
    _residual(y0, y0, np.empty(y0.size), ggl, f_t, df_t, Wf, ints, reals, cplx)

    def residual(t, y, yp, out):
        for cs, mo in motions:
            f_t[cs] = mo.f(t)
            if ggl:
                df_t[cs] = mo.df(t)
        _load_weights(point_forces, t, y, Wf)
        _residual(y, yp, out, ggl, f_t, df_t, Wf, ints, reals, cplx)
        if stiff or others:
            ov = out[sv]
            q = y[sq]
            for fs, st in stiff:
                ov[fs] += st.force(q[fs])
            if others:
                xs, vs = system.split(q), system.split(y[sv])
                for f in others:
                    for i, Qi in f.generalized(t, xs, vs).items():
                        ov[system.sl[i]] -= Qi

    return residual


def make_jacobian(kernel, formulation: str):
    """The compiled ``jac(t, y, yp, res, cj, JJ)``; same contract as ``Kernel.make_jacobian``.

    JJ (N, N) is filled in place: zeroed, then dF/dy + cj dF/dy'. In Python
    around the compiled call: the point loads F(t) (their weights, and for
    body-frame loads the derivative of A F_b by the angle), the tangent of
    geometric stiffening (``stiffening``, into the (q_f, q_f) block of the v
    equations) and the Jacobian blocks of the other applied forces
    (``forces``). Prescribed motions f(t) do not depend on y: they enter
    the residual only.
    """
    ints, reals, cplx, point_forces = _setup(kernel)
    ggl = formulation == "ggl"
    system = kernel.system
    L = system.layout
    sq, sv = L.q(), L.v()
    nq, npt = kernel.nq, kernel.npt
    stiff = [  # (v rows, q columns) of the body's elastic block, the stiffening
        (slice(nq + s.start + 3, nq + s.stop), slice(s.start + 3, s.stop), dyn.stiff)
        for s, dyn in zip(system.sl, system.dyn)
        if dyn.stiff is not None
    ]
    others = kernel.other_forces
    vsl = [slice(nq + s.start, nq + s.stop) for s in system.sl]  # v rows = v columns
    Wf = np.zeros(npt, dtype=complex)
    Wth = np.zeros(npt, dtype=complex)
    y0 = _as_ida_passes(L.size(formulation))
    _jacobian(y0, y0, 1.0, np.empty((y0.size, y0.size)), ggl, Wf, Wth, ints, reals, cplx)

    def jacobian(t, y, yp, res, cj, JJ):
        _load_weights(point_forces, t, y, Wf, Wth)
        _jacobian(y, yp, float(cj), JJ, ggl, Wf, Wth, ints, reals, cplx)
        for rs, cs, st in stiff:
            JJ[rs, cs] += st.tangent(y[cs])
        if others:
            xs, vs = system.split(y[sq]), system.split(y[sv])
            for f in others:
                for (i, j), (dx, dv) in f.jacobian(t, xs, vs).items():
                    if dx is not None:
                        JJ[vsl[i], system.sl[j]] -= dx
                    if dv is not None:
                        JJ[vsl[i], vsl[j]] -= dv

    return jacobian
