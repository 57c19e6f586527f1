"""Floating frame of reference: every body's mass matrix, quadratic velocity and
elastic forces, and their derivatives.

Shabana 2005, eqs. 5.96-5.130 (the paper's eq. 12), per body with invariants
m, c0, J0, C, c_sq, b0, G, M_ff (``flexdae.modes.invariants.Invariants``),
sbar = c0 + C q_f:

    M_RR = m I        M_Rt = B sbar           M_Rf = A C
    M_tt = J0 + 2 c_sq.q_f + q_f.M_ff q_f     M_tf = b0 + G q_f      M_ff
    Q_R = A sbar w^2 - 2 w B C v_f
    Q_t = -2 w (c_sq + M_ff q_f).v_f
    Q_f = w^2 (c_sq + M_ff q_f) - 2 w G v_f - K q_f - D v_f - f_nl(q_f)

f_nl, the nonlinear elastic force beyond K q_f of the body's beam theory, is
added by ``flexdae.dae.equations.beams``. A rigid body is the case m = 0.
"""

from __future__ import annotations

import numpy as np

from flexdae.dae.equations.fields import (
    B_C0,
    B_FOFF,
    B_J0,
    B_M,
    B_MASS,
    B_QS,
    F_B0,
    F_C,
    F_CSQ,
    F_QS,
    M_D,
    M_G,
    M_K,
    M_MFF,
    body_pattern,
    body_values,
    ivec,
    rvec,
    sizes,
    zvec,
)
from flexdae.fem.loops import csr_matvec, put


def body_mass_terms(I, R, Z, q, b):
    """The entries of body b's block of M(q): M_Rt = B sbar (complex: x, y rows), M_tt,
    M_Rf = A C (m,) complex and M_tf = b0 + G q_f (m,); M_RR = m I and M_ff are constant."""
    s, m, f0 = ivec(I, B_QS)[b], ivec(I, B_M)[b], ivec(I, B_FOFF)[b]
    ptr, cols = body_pattern(I, b)
    Call, csq_all, b0_all = zvec(I, Z, F_C), rvec(I, R, F_CSQ), rvec(I, R, F_B0)
    th = q[s + 2]
    eb = np.cos(th) + 1j * np.sin(th)
    qf = q[s + 3 : s + 3 + m]
    sbar = zvec(I, Z, B_C0)[b]
    Mtt = rvec(I, R, B_J0)[b]
    Mq = csr_matvec(ptr, cols, body_values(I, R, M_MFF, b), qf)
    Gq = csr_matvec(ptr, cols, body_values(I, R, M_G, b), qf)
    AC = np.empty(m, dtype=np.complex128)
    btf = np.empty(m)
    for j in range(m):
        sbar += Call[f0 + j] * qf[j]
        Mtt += (2 * csq_all[f0 + j] + Mq[j]) * qf[j]
        AC[j] = eb * Call[f0 + j]
        btf[j] = b0_all[f0 + j] + Gq[j]
    return 1j * eb * sbar, Mtt, AC, btf


def add_body_mass(S, I, R, Z, q, w):
    """M(q) diag(w) into the sink S (``flexdae.fem.loops.put``), block diagonal by
    body (``body_mass_terms``; its M_ff block on the body's pattern); w (nq,) weighs
    the columns: ones for M itself, ``inertial_columns`` for the columns the
    dynamics keeps (an entry of weight zero is still written: the pattern does not
    depend on it)."""
    qs, ms = ivec(I, B_QS), ivec(I, B_M)
    mass = rvec(I, R, B_MASS)
    for b in range(qs.size):
        s, m = qs[b], ms[b]
        Bs, Mtt, AC, btf = body_mass_terms(I, R, Z, q, b)
        ptr, cols = body_pattern(I, b)
        Mff = body_values(I, R, M_MFF, b)
        for j in range(m):
            wj = w[s + 3 + j]
            put(S, s, s + 3 + j, AC[j].real * wj)
            put(S, s + 3 + j, s, AC[j].real * w[s])
            put(S, s + 1, s + 3 + j, AC[j].imag * wj)
            put(S, s + 3 + j, s + 1, AC[j].imag * w[s + 1])
            put(S, s + 2, s + 3 + j, btf[j] * wj)
            put(S, s + 3 + j, s + 2, btf[j] * w[s + 2])
            for k in range(ptr[j], ptr[j + 1]):
                put(S, s + 3 + j, s + 3 + cols[k], Mff[k] * w[s + 3 + cols[k]])
        put(S, s, s, mass[b] * w[s])
        put(S, s + 1, s + 1, mass[b] * w[s + 1])
        put(S, s, s + 2, Bs.real * w[s + 2])
        put(S, s + 2, s, Bs.real * w[s])
        put(S, s + 1, s + 2, Bs.imag * w[s + 2])
        put(S, s + 2, s + 1, Bs.imag * w[s + 1])
        put(S, s + 2, s + 2, Mtt * w[s + 2])


def inertial_columns(I):
    """1.0 for each coordinate whose acceleration enters M(q) a, 0.0 for the
    quasi-static elastic coordinates (field F_QS), (nq,).

    A quasi-static coordinate keeps its row of M (the inertia loads of the other
    coordinates' accelerations act on it) but not its column: its own
    acceleration is left out of every equation, so its velocity is algebraic
    and it follows its static equation with those loads (``FlexibleBody``,
    ``quasi_static_above``)."""
    qs, ms, foff = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_FOFF)
    flag = ivec(I, F_QS)
    out = np.ones(sizes(I)[0])
    for b in range(qs.size):
        for j in range(ms[b]):
            if flag[foff[b] + j]:
                out[qs[b] + 3 + j] = 0.0
    return out


def mass_times(I, R, Z, q, a):
    """M(q) a, (nq,), without forming M (``body_mass_terms``; O(m bw) per body)."""
    qs, ms = ivec(I, B_QS), ivec(I, B_M)
    mass = rvec(I, R, B_MASS)
    out = np.zeros(sizes(I)[0])
    for b in range(qs.size):
        s, m = qs[b], ms[b]
        Bs, Mtt, AC, btf = body_mass_terms(I, R, Z, q, b)
        af = a[s + 3 : s + 3 + m]
        ptr, cols = body_pattern(I, b)
        Ma = csr_matvec(ptr, cols, body_values(I, R, M_MFF, b), af)
        ax, ay, al = a[s], a[s + 1], a[s + 2]
        x = mass[b] * ax + Bs.real * al
        y = mass[b] * ay + Bs.imag * al
        th = Bs.real * ax + Bs.imag * ay + Mtt * al
        for j in range(m):
            x += AC[j].real * af[j]
            y += AC[j].imag * af[j]
            th += btf[j] * af[j]
            out[s + 3 + j] = AC[j].real * ax + AC[j].imag * ay + btf[j] * al + Ma[j]
        out[s] = x
        out[s + 1] = y
        out[s + 2] = th
    return out


def body_forces(I, R, Z, q, v):
    """Q_v + Q_e of every body: quadratic velocity, linear elastic and damping forces,
    (nq,) (the nonlinear elastic forces: ``beams.add_nl_forces``)."""
    nq = sizes(I)[0]
    qs, ms, foff = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_FOFF)
    c0 = zvec(I, Z, B_C0)
    Call, csq_all = zvec(I, Z, F_C), rvec(I, R, F_CSQ)
    F = np.zeros(nq)
    for b in range(qs.size):
        s, m, f0 = qs[b], ms[b], foff[b]
        th, w = q[s + 2], v[s + 2]
        eb = np.cos(th) + 1j * np.sin(th)
        qf, vf = q[s + 3 : s + 3 + m], v[s + 3 : s + 3 + m]
        ptr, cols = body_pattern(I, b)
        Mq = csr_matvec(ptr, cols, body_values(I, R, M_MFF, b), qf)
        Gv = csr_matvec(ptr, cols, body_values(I, R, M_G, b), vf)
        Kq = csr_matvec(ptr, cols, body_values(I, R, M_K, b), qf)
        Dv = csr_matvec(ptr, cols, body_values(I, R, M_D, b), vf)
        sbar = c0[b]
        Cv = 0j
        Qt = 0.0
        for j in range(m):
            sbar += Call[f0 + j] * qf[j]
            Cv += Call[f0 + j] * vf[j]
            csq = csq_all[f0 + j] + Mq[j]
            Qt -= 2 * w * csq * vf[j]
            F[s + 3 + j] = w * w * csq - 2 * w * Gv[j] - Kq[j] - Dv[j]
        QR = eb * sbar * w * w - 2j * w * eb * Cv
        F[s] = QR.real
        F[s + 1] = QR.imag
        F[s + 2] = Qt
    return F


def body_jacobians(Sx, Sv, I, R, Z, q, v, a):
    """d(M a - Q_v - Q_e)/dq into the sink Sx and d(-Q_v - Q_e)/dv into Sv, every body
    (``flexdae.fem.loops.put``; rows and columns numbered in q), Q_e the linear elastic
    and damping forces (the nonlinear tangent: ``beams.add_nl_tangents``)."""
    qs, ms, foff = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_FOFF)
    c0 = zvec(I, Z, B_C0)
    Call, csq_all = zvec(I, Z, F_C), rvec(I, R, F_CSQ)
    for b in range(qs.size):
        s, m, f0 = qs[b], ms[b], foff[b]
        th, w = q[s + 2], v[s + 2]
        eb = np.cos(th) + 1j * np.sin(th)
        aR = a[s] + 1j * a[s + 1]
        al = a[s + 2]
        qf, vf, af = q[s + 3 : s + 3 + m], v[s + 3 : s + 3 + m], a[s + 3 : s + 3 + m]
        ptr, cols = body_pattern(I, b)
        Mff, G = body_values(I, R, M_MFF, b), body_values(I, R, M_G, b)
        K, D = body_values(I, R, M_K, b), body_values(I, R, M_D, b)
        Mq, Mv = csr_matvec(ptr, cols, Mff, qf), csr_matvec(ptr, cols, Mff, vf)
        Gv = csr_matvec(ptr, cols, G, vf)
        GTa = csr_matvec(ptr, cols, G, af, True)
        h = -1j * np.conj(eb) * aR  # B^T a_R
        sbar = c0[b]
        Caf = 0j
        Cvf = 0j
        csv = 0.0
        for j in range(m):
            Cj = Call[f0 + j]
            sbar += Cj * qf[j]
            Caf += Cj * af[j]
            Cvf += Cj * vf[j]
            csq = csq_all[f0 + j] + Mq[j]
            csv += csq * vf[j]
            eC = eb * Cj  # A C_j
            X = (1j * al - w * w) * eC  # R rows, q_f columns
            put(Sx, s, s + 3 + j, X.real)
            put(Sx, s + 1, s + 3 + j, X.imag)
            X = 2j * w * eC
            put(Sv, s, s + 3 + j, X.real)
            put(Sv, s + 1, s + 3 + j, X.imag)
            hC = (np.conj(Cj) * h).real
            put(Sx, s + 2, s + 3 + j, hC + 2 * csq * al + GTa[j] + 2 * w * Mv[j])
            put(Sx, s + 3 + j, s + 2, hC)
            put(Sv, s + 2, s + 3 + j, 2 * w * csq)
            put(Sv, s + 3 + j, s + 2, -2 * w * csq + 2 * Gv[j])
            for k in range(ptr[j], ptr[j + 1]):
                i = cols[k]
                put(Sx, s + 3 + j, s + 3 + i, al * G[k] - w * w * Mff[k] + K[k])
                put(Sv, s + 3 + j, s + 3 + i, 2 * w * G[k] + D[k])
        As = eb * sbar
        Bs = 1j * As
        X = -As * al + 1j * eb * Caf - Bs * w * w - 2 * w * eb * Cvf
        put(Sx, s, s + 2, X.real)
        put(Sx, s + 1, s + 2, X.imag)
        X = -2 * w * As + 2j * eb * Cvf
        put(Sv, s, s + 2, X.real)
        put(Sv, s + 1, s + 2, X.imag)
        put(Sx, s + 2, s + 2, -(np.conj(As) * aR).real)
        put(Sv, s + 2, s + 2, 2 * csv)


def strain_energy(I, R, q):
    """Linear elastic energy of every body, 1/2 q_f.K q_f [J] (the nonlinear part:
    ``beams.nl_energy``)."""
    qs, ms = ivec(I, B_QS), ivec(I, B_M)
    U = 0.0
    for b in range(qs.size):
        s, m = qs[b], ms[b]
        qf = q[s + 3 : s + 3 + m]
        ptr, cols = body_pattern(I, b)
        Kq = csr_matvec(ptr, cols, body_values(I, R, M_K, b), qf)
        for j in range(m):
            U += 0.5 * Kq[j] * qf[j]
    return U
