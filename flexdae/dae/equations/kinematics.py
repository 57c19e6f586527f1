"""Kinematics of one state: body frames and material points, and how point forces
become generalized forces.

Planar vectors are complex numbers: (x, y) = x + iy, so A(theta) s = e s with
e = exp(i theta), B(theta) s = dA/dtheta s = i e s, and a . b = Re(conj(a) b).
A material point of body b is r_k = R_b + A_b (s0_k + E_k q_f) (joint points,
load points, mass centres for gravity, spring ends).
"""

from __future__ import annotations

import numpy as np

from flexdae.dae.equations.fields import B_M, B_QS, P_B, P_S0, ivec, point_E, zvec
from flexdae.fem.loops import put


def frames(I, q):
    """e = exp(i theta) of every body frame, (nb,) complex."""
    qs = ivec(I, B_QS)
    e = np.empty(qs.size, dtype=np.complex128)
    for b in range(qs.size):
        th = q[qs[b] + 2]
        e[b] = np.cos(th) + 1j * np.sin(th)
    return e


def points(I, Z, q, v, e):
    """Every point's r (global position), sp = A s (rotated body-frame position),
    ev = E v_f (body-frame elastic velocity) and rv = r' (global velocity), (npt,) complex."""
    pb, qs, ms = ivec(I, P_B), ivec(I, B_QS), ivec(I, B_M)
    s0 = zvec(I, Z, P_S0)
    npt = pb.size
    r = np.empty(npt, dtype=np.complex128)
    sp = np.empty(npt, dtype=np.complex128)
    ev = np.empty(npt, dtype=np.complex128)
    rv = np.empty(npt, dtype=np.complex128)
    for k in range(npt):
        b = pb[k]
        s, m = qs[b], ms[b]
        E = point_E(I, Z, k)
        loc = s0[k]
        vel = 0j
        for j in range(m):
            loc += E[j] * q[s + 3 + j]
            vel += E[j] * v[s + 3 + j]
        sp[k] = e[b] * loc
        ev[k] = vel
        r[k] = q[s] + 1j * q[s + 1] + sp[k]
        rv[k] = v[s] + 1j * v[s + 1] + 1j * v[s + 2] * sp[k] + e[b] * vel
    return r, sp, ev, rv


def add_generalized(g, I, Z, e, sp, W):
    """g += J_p^T W: the generalized force (nq,) of point forces W (npt,) complex
    (dr/dR = 1, i; dr/dtheta = i A s; dr/dq_f = A E)."""
    pb, qs, ms = ivec(I, P_B), ivec(I, B_QS), ivec(I, B_M)
    for k in range(pb.size):
        b = pb[k]
        s, m = qs[b], ms[b]
        Wk = W[k]
        g[s] += Wk.real
        g[s + 1] += Wk.imag
        g[s + 2] += (np.conj(1j * sp[k]) * Wk).real
        if m:
            E = point_E(I, Z, k)
            h = np.conj(e[b]) * Wk
            for j in range(m):
                g[s + 3 + j] += (np.conj(E[j]) * h).real


def add_point_hessian(H, I, Z, e, sp, W):
    """d(J_p^T W)/dq for fixed point forces W (npt,) into the sink H
    (``flexdae.fem.loops.put``): theta-theta -A s . W, theta-elastic and elastic-theta
    B E . W (symmetric; over the nonzeros of each point's E)."""
    pb, qs, ms = ivec(I, P_B), ivec(I, B_QS), ivec(I, B_M)
    for k in range(pb.size):
        b = pb[k]
        s, m = qs[b], ms[b]
        put(H, s + 2, s + 2, -(np.conj(sp[k]) * W[k]).real)
        if m:
            E = point_E(I, Z, k)
            g = -1j * np.conj(e[b]) * W[k]  # B^T W
            for j in range(m):
                if E[j] != 0:
                    x = (g * np.conj(E[j])).real
                    put(H, s + 2, s + 3 + j, x)
                    put(H, s + 3 + j, s + 2, x)


def point_support(I, Z, k):
    """The coordinates (q indices) that point k's position depends on: its body's
    x, y, theta and the elastic coordinates of the nonzeros of its E, (n,) ints."""
    b = ivec(I, P_B)[k]
    s, m = ivec(I, B_QS)[b], ivec(I, B_M)[b]
    E = point_E(I, Z, k)
    n = 3
    for j in range(m):
        if E[j] != 0:
            n += 1
    out = np.empty(n, dtype=np.int64)
    out[0], out[1], out[2] = s, s + 1, s + 2
    n = 3
    for j in range(m):
        if E[j] != 0:
            out[n] = s + 3 + j
            n += 1
    return out


def point_jacobian_row(I, Z, nq, e, sp, k):
    """dr_k/dq, (nq,) complex."""
    b = ivec(I, P_B)[k]
    s, m = ivec(I, B_QS)[b], ivec(I, B_M)[b]
    J = np.zeros(nq, dtype=np.complex128)
    J[s] = 1.0
    J[s + 1] = 1j
    J[s + 2] = 1j * sp[k]
    E = point_E(I, Z, k)
    for j in range(m):
        J[s + 3 + j] = e[b] * E[j]
    return J


def point_djv_row(I, Z, nq, v, e, sp, ev, k):
    """d(J_k v)/dq, (nq,) complex: theta -w A s + B E v_f, elastic i w A E."""
    b = ivec(I, P_B)[k]
    s, m = ivec(I, B_QS)[b], ivec(I, B_M)[b]
    w = v[s + 2]
    D = np.zeros(nq, dtype=np.complex128)
    D[s + 2] = -w * sp[k] + 1j * e[b] * ev[k]
    E = point_E(I, Z, k)
    for j in range(m):
        D[s + 3 + j] = 1j * w * e[b] * E[j]
    return D
