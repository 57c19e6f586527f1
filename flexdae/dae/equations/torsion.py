"""Torsional spring-dampers between two body angles, or a body angle and the ground."""

from __future__ import annotations

from flexdae.dae.equations.fields import T_A, T_A0, T_B, T_C, T_K, ivec, rvec, sizes
from flexdae.fem.loops import put


def add_torsion_forces(g, I, R, q, v):
    """g += the generalized forces of the torsional spring-dampers: the moment
    -k (theta_a - theta_b - angle0) - c (w_a - w_b) on a, the opposite on b."""
    ia, ib = ivec(I, T_A), ivec(I, T_B)
    k, cd, a0 = rvec(I, R, T_K), rvec(I, R, T_C), rvec(I, R, T_A0)
    for i in range(sizes(I)[6]):
        th = q[ia[i]] - a0[i]
        w = v[ia[i]]
        if ib[i] >= 0:
            th -= q[ib[i]]
            w -= v[ib[i]]
        mom = -k[i] * th - cd[i] * w
        g[ia[i]] += mom
        if ib[i] >= 0:
            g[ib[i]] -= mom


def add_torsion_jacobians(Hx, Hv, I, R):
    """d(torsion forces)/dq into the sink Hx, d/dv into Hv (constant)."""
    ia, ib = ivec(I, T_A), ivec(I, T_B)
    k, cd = rvec(I, R, T_K), rvec(I, R, T_C)
    for i in range(sizes(I)[6]):
        put(Hx, ia[i], ia[i], -k[i])
        put(Hv, ia[i], ia[i], -cd[i])
        if ib[i] >= 0:
            put(Hx, ib[i], ib[i], -k[i])
            put(Hv, ib[i], ib[i], -cd[i])
            put(Hx, ia[i], ib[i], k[i])
            put(Hx, ib[i], ia[i], k[i])
            put(Hv, ia[i], ib[i], cd[i])
            put(Hv, ib[i], ia[i], cd[i])


def torsion_potential(I, R, q):
    """1/2 k theta^2 of every torsional spring, summed [J]."""
    ia, ib = ivec(I, T_A), ivec(I, T_B)
    kt, a0 = rvec(I, R, T_K), rvec(I, R, T_A0)
    U = 0.0
    for i in range(sizes(I)[6]):
        th = q[ia[i]] - a0[i]
        if ib[i] >= 0:
            th -= q[ib[i]]
        U += 0.5 * kt[i] * th * th
    return U


def torsion_damping_power(I, R, v):
    """Power of the torsional dampers, -c (w_a - w_b)^2 summed [W]."""
    ia, ib = ivec(I, T_A), ivec(I, T_B)
    ct = rvec(I, R, T_C)
    p = 0.0
    for i in range(ia.size):
        w = v[ia[i]]
        if ib[i] >= 0:
            w -= v[ib[i]]
        p -= ct[i] * w * w
    return p
