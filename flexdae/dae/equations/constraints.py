"""Constraints as Phi = L p - c - f(t), p the stacked primitives (x, y of each point,
then single coordinates) and L constant (Haug 1989, ch. 6): Phi_q = L J_p,
gamma = f'' - L quad_p, and the multipliers' generalized force is J_p^T L^T lam.
"""

from __future__ import annotations

import numpy as np

from flexdae.dae.equations.fields import CRD, L_D, ivec, rvec, sizes
from flexdae.dae.equations.kinematics import add_generalized, point_djv_row, point_jacobian_row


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


def constraint_jacobian(I, R, Z, nq, e, sp):
    """Phi_q = L J_p, (nc, nq)."""
    nc, npt, ncrd = sizes(I)[1], sizes(I)[3], sizes(I)[4]
    L = L_matrix(I, R)
    crd = ivec(I, CRD)
    P = np.zeros((nc, nq))
    for k in range(npt):
        J = point_jacobian_row(I, Z, nq, e, sp, k)
        for i in range(nc):
            lx, ly = L[i, 2 * k], L[i, 2 * k + 1]
            if lx != 0 or ly != 0:
                for c in range(nq):
                    P[i, c] += lx * J[c].real + ly * J[c].imag
    for j in range(ncrd):
        for i in range(nc):
            P[i, crd[j]] += L[i, 2 * npt + j]
    return P


def constraint_djv(I, R, Z, nq, v, e, sp, ev):
    """d(Phi_q v)/dq = L d(J_p v)/dq, (nc, nq) (the coordinates' rates do not depend on q)."""
    nc, npt = sizes(I)[1], sizes(I)[3]
    L = L_matrix(I, R)
    P = np.zeros((nc, nq))
    for k in range(npt):
        D = point_djv_row(I, Z, nq, v, e, sp, ev, k)
        for i in range(nc):
            lx, ly = L[i, 2 * k], L[i, 2 * k + 1]
            if lx != 0 or ly != 0:
                for c in range(nq):
                    P[i, c] += lx * D[c].real + ly * D[c].imag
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
