"""The residual compiled with numba (optional extra ``flexdae[fast]``).

The same equations as ``kernel.Kernel.make_residual`` (and ``dae.System``'s),
written as loops over bodies, elastic coordinates and joint points, which
numba compiles to machine code: a call costs a few microseconds instead of a
hundred or more of numpy dispatch on the paper's model. Only the residual is
compiled: IDA calls it ~30x more often than the Jacobian (profile of the
slider-crank at rtol 1e-6: 1249 residual and 45 Jacobian calls per 0.1 s),
which stays ``Kernel.make_jacobian``.

What stays in Python around the compiled call: the prescribed motions f(t)
and point loads F(t) (user callables), geometric stiffening (``stiffening``)
and applied forces other than point loads (``forces``). The tests check the
compiled residual against the numpy one to 1e-12.
"""

from __future__ import annotations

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
    e = np.empty(nb, dtype=np.complex128)
    for b in range(nb):
        th = y[qs[b] + 2]
        e[b] = np.cos(th) + 1j * np.sin(th)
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
        for j in range(m):
            gj = f0 + j
            qj, vj, aj = y[s + 3 + j], y[nq + s + 3 + j], yp[nq + s + 3 + j]
            Cq += Cc[gj] * qj
            Cav += Cc[gj] * (aj + 2j * w * vj)
            Mq = 0.0
            Gq = 0.0
            Ma = 0.0
            Gv = 0.0
            Kq = 0.0
            Dv = 0.0
            for k in range(m):
                gk = f0 + k
                qk, vk, ak = y[s + 3 + k], y[nq + s + 3 + k], yp[nq + s + 3 + k]
                Mq += Mff[gj, gk] * qk
                Ma += Mff[gj, gk] * ak
                Gq += G[gj, gk] * qk
                Gv += G[gj, gk] * vk
                Kq += K[gj, gk] * qk
                Dv += D[gj, gk] * vk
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
    sp = np.empty(npt, dtype=np.complex128)
    for k in range(npt):
        b = pb[k]
        s, m, f0 = qs[b], ms[b], foff[b]
        acc = s0[k]
        for j in range(m):
            acc += Ec[k, f0 + j] * y[s + 3 + j]
        sp[k] = e[b] * acc  # A s_k
    ncrd = crd.size
    nprim = 2 * npt + ncrd
    wl = np.zeros(nprim)
    wm = np.zeros(nprim)
    for i in range(Lr.size):
        wl[Lc[i]] += Lv[i] * y[2 * nq + Lr[i]]
        if ggl:
            wm[Lc[i]] += Lv[i] * y[2 * nq + nc + Lr[i]]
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
            rv = y[nq + s] + 1j * y[nq + s + 1] + 1j * sp[k] * y[nq + s + 2]
            ev = 0j
            for j in range(m):
                ev += Ec[k, f0 + j] * y[nq + s + 3 + j]
            rv += e[b] * ev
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
    _add_generalized = numba.njit(cache=True)(_add_generalized)
    _residual = numba.njit(cache=True)(_residual)


def make_residual(kernel, formulation: str):
    """The compiled ``res(t, y, yp, out)``; same contract as ``Kernel.make_residual``."""
    if not AVAILABLE:
        raise ImportError("numba is not installed (pip install 'flexdae[fast]')")
    d = flatten(kernel)
    ints, reals, cplx = pack(d)
    ggl = formulation == "ggl"
    system = kernel.system
    L = system.layout
    sq, sv = L.q(), L.v()
    nc, npt = kernel.nc, kernel.npt
    motions = kernel.motions
    point_forces = [(k, f, int(d.qs[f.i]) + 2) for k, f in kernel.point_forces]
    stiff = [
        (slice(s.start + 3, s.stop), dyn.stiff)
        for s, dyn in zip(system.sl, system.dyn)
        if dyn.stiff is not None
    ]
    others = kernel.other_forces
    f_t = np.zeros(nc)
    df_t = np.zeros(nc)
    Wf = np.zeros(npt, dtype=complex)

    def residual(t, y, yp, out):
        for cs, mo in motions:
            f_t[cs] = mo.f(t)
            if ggl:
                df_t[cs] = mo.df(t)
        for k, f, ith in point_forces:
            F = f.fn(t)
            Fc = complex(F[0], F[1])
            if f.body_frame:
                Fc *= complex(np.cos(y[ith]), np.sin(y[ith]))
            Wf[k] = -Fc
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
