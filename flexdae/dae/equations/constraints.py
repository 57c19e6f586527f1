"""Constraints as Phi = L p - c - f(t), p the stacked primitives (x, y of each point,
then single coordinates) and L constant (Haug 1989, ch. 6): Phi_q = L J_p,
gamma = f'' - L quad_p, and the multipliers' generalized force is J_p^T L^T lam.
"""

from __future__ import annotations

import numpy as np

from flexdae.dae.equations.fields import CRD, L_D, ivec, rvec, sizes
from flexdae.dae.equations.kinematics import (
    add_generalized,
    point_djv_row,
    point_jacobian_row,
    point_support,
)


def L_matrix(I, R):
    nc, npt, ncrd = sizes(I)[1], sizes(I)[3], sizes(I)[4]
    return rvec(I, R, L_D).reshape((nc, 2 * npt + ncrd))


def primitives(I, q, r):
    """p = [x_1, y_1, ..., x_npt, y_npt, coordinates] (q: coordinates or their rates)."""
    crd = ivec(I, CRD)
    npt = r.size
    p = np.empty(2 * npt + crd.size)
    for k in range(npt):
        p[2 * k] = r[k].real
        p[2 * k + 1] = r[k].imag
    for j in range(crd.size):
        p[2 * npt + j] = q[crd[j]]
    return p


def _entries(I, R, Z, nq, v, e, sp, ev, djv):
    """The entries (row, column, value) of Phi_q = L J_p (djv False) or of d(Phi_q v)/dq =
    L d(J_p v)/dq (djv True; the coordinates' rates do not depend on q) over the points'
    supports (``point_support``): (n,) ints, ints, floats; repeated entries add up."""
    nc, npt, ncrd = sizes(I)[1], sizes(I)[3], sizes(I)[4]
    L = L_matrix(I, R)
    crd = ivec(I, CRD)
    n = 0
    for k in range(npt):
        nk = point_support(I, Z, k).size
        for i in range(nc):
            if L[i, 2 * k] != 0 or L[i, 2 * k + 1] != 0:
                n += nk
    if not djv:
        for j in range(ncrd):
            for i in range(nc):
                if L[i, 2 * npt + j] != 0:
                    n += 1
    rows = np.empty(n, dtype=np.int64)
    cols = np.empty(n, dtype=np.int64)
    vals = np.empty(n)
    n = 0
    for k in range(npt):
        sup = point_support(I, Z, k)
        if djv:
            J = point_djv_row(I, Z, nq, v, e, sp, ev, k)
        else:
            J = point_jacobian_row(I, Z, nq, e, sp, k)
        for i in range(nc):
            lx, ly = L[i, 2 * k], L[i, 2 * k + 1]
            if lx != 0 or ly != 0:
                for c in sup:
                    rows[n], cols[n] = i, c
                    vals[n] = lx * J[c].real + ly * J[c].imag
                    n += 1
    if not djv:
        for j in range(ncrd):
            for i in range(nc):
                if L[i, 2 * npt + j] != 0:
                    rows[n], cols[n], vals[n] = i, crd[j], L[i, 2 * npt + j]
                    n += 1
    return rows, cols, vals


def constraint_entries(I, R, Z, nq, e, sp):
    """Phi_q = L J_p as entries (row, column, value), (n,) each (``_entries``)."""
    return _entries(I, R, Z, nq, np.zeros(0), e, sp, sp, False)


def constraint_djv_entries(I, R, Z, nq, v, e, sp, ev):
    """d(Phi_q v)/dq = L d(J_p v)/dq as entries (row, column, value) (``_entries``)."""
    return _entries(I, R, Z, nq, v, e, sp, ev, True)


def constraint_jacobian(I, R, Z, nq, e, sp):
    """Phi_q = L J_p, (nc, nq)."""
    rows, cols, vals = constraint_entries(I, R, Z, nq, e, sp)
    P = np.zeros((sizes(I)[1], nq))
    for n in range(rows.size):
        P[rows[n], cols[n]] += vals[n]
    return P


def split_weights(I, R, lam):
    """L^T lam as point forces (npt,) complex and coordinate forces (ncrd,)."""
    npt = sizes(I)[3]
    L = L_matrix(I, R)
    w = np.zeros(L.shape[1])
    for i in range(L.shape[0]):
        for c in range(L.shape[1]):
            w[c] += L[i, c] * lam[i]
    W = np.empty(npt, dtype=np.complex128)
    for k in range(npt):
        W[k] = w[2 * k] + 1j * w[2 * k + 1]
    return W, w[2 * npt :]


def add_constraint_forces(g, I, R, Z, e, sp, lam):
    """g += Phi_q^T lam."""
    W, wc = split_weights(I, R, lam)
    add_generalized(g, I, Z, e, sp, W)
    crd = ivec(I, CRD)
    for j in range(crd.size):
        g[crd[j]] += wc[j]
