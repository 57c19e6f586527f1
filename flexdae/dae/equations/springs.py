"""Translational spring-dampers between two points, or a point and the ground."""

from __future__ import annotations

import numpy as np

from flexdae.dae.equations.fields import S_C, S_G, S_K, S_L0, S_PA, S_PB, ivec, rvec, sizes, zvec
from flexdae.dae.equations.kinematics import point_djv_row, point_jacobian_row, point_support
from flexdae.fem.loops import put


def spring_geometry(I, Z, r, rv, i):
    """d = r_a - r_b (or the ground point), its rate, and the length, of spring i."""
    pa, pb = ivec(I, S_PA)[i], ivec(I, S_PB)[i]
    d = r[pa] - zvec(I, Z, S_G)[i]
    dv = rv[pa]
    if pb >= 0:
        d = r[pa] - r[pb]
        dv = rv[pa] - rv[pb]
    return d, dv, np.abs(d)


def spring_forces(I, R, Z, r, rv):
    """Point forces of the spring-dampers (npt,) complex and their tensions (ns,).

    Tension F = k (l - l0) + c l' pulls the two ends together: -F e on end a and
    +F e on end b, e = (r_a - r_b) / l."""
    ns = sizes(I)[5]
    pa, pb = ivec(I, S_PA), ivec(I, S_PB)
    k, cd, l0 = rvec(I, R, S_K), rvec(I, R, S_C), rvec(I, R, S_L0)
    W = np.zeros(r.size, dtype=np.complex128)
    tension = np.zeros(ns)
    for i in range(ns):
        d, dv, l = spring_geometry(I, Z, r, rv, i)
        if l == 0:
            continue
        e = d / l
        F = k[i] * (l - l0[i]) + cd[i] * (np.conj(e) * dv).real
        tension[i] = F
        W[pa[i]] -= F * e
        if pb[i] >= 0:
            W[pb[i]] += F * e
    return W, tension


def add_spring_jacobians(Hx, Hv, I, R, Z, nq, v, e, sp, ev, r, rv):
    """d(J_p^T W_s)/dq beyond the fixed-W Hessian (added by the caller) into the sink Hx,
    d(J_p^T W_s)/dv into Hv (``flexdae.fem.loops.put``), for the spring forces W_s
    (chain rule through l, l' and e), over the coordinates its ends move."""
    pa, pb = ivec(I, S_PA), ivec(I, S_PB)
    k, cd, l0 = rvec(I, R, S_K), rvec(I, R, S_C), rvec(I, R, S_L0)
    for i in range(sizes(I)[5]):
        d, dv, l = spring_geometry(I, Z, r, rv, i)
        if l == 0:
            continue
        Jd = point_jacobian_row(I, Z, nq, e, sp, pa[i])
        Dd = point_djv_row(I, Z, nq, v, e, sp, ev, pa[i])
        sup = point_support(I, Z, pa[i])
        if pb[i] >= 0:
            Jd = Jd - point_jacobian_row(I, Z, nq, e, sp, pb[i])
            Dd = Dd - point_djv_row(I, Z, nq, v, e, sp, ev, pb[i])
            sup = np.unique(np.concatenate((sup, point_support(I, Z, pb[i]))))
        u = d / l
        F = k[i] * (l - l0[i]) + cd[i] * (np.conj(u) * dv).real
        dl = (np.conj(u) * Jd).real  # dl/dq = dl'/dv, (nq,)
        du = (Jd - u * dl) / l  # de/dq, complex (nq,)
        dld = (np.conj(du) * dv).real + (np.conj(u) * Dd).real  # dl'/dq
        # g = J_a^T W_a + J_b^T W_b = -J_d^T (F e): beyond the Hessian, -J_d^T d(F e)
        for c in sup:
            dq = u * (k[i] * dl[c] + cd[i] * dld[c]) + F * du[c]
            dvc = u * (cd[i] * dl[c])
            for row in sup:
                put(Hx, row, c, -(np.conj(Jd[row]) * dq).real)
                put(Hv, row, c, -(np.conj(Jd[row]) * dvc).real)


def spring_potential(I, R, Z, r):
    """1/2 k (l - l0)^2 of every spring, summed [J]."""
    ks, l0 = rvec(I, R, S_K), rvec(I, R, S_L0)
    U = 0.0
    for i in range(sizes(I)[5]):
        d, dv, l = spring_geometry(I, Z, r, r, i)
        U += 0.5 * ks[i] * (l - l0[i]) ** 2
    return U


def spring_damping_power(I, R, Z, r, rv):
    """Power of the springs' dampers, -c l'^2 summed [W]."""
    cd = rvec(I, R, S_C)
    p = 0.0
    for i in range(sizes(I)[5]):
        d, dv, l = spring_geometry(I, Z, r, rv, i)
        if l > 0:
            ld = (np.conj(d / l) * dv).real
            p -= cd[i] * ld * ld
    return p
