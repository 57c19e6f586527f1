"""The equations of motion, written once: every term of the residual, of its
Jacobian and of the post-processed quantities, for a batch of T states.

This module is the single source of flexdae's dynamics. Its functions are
plain numpy on arrays and run as they are (the ``"numpy"`` backend);
``flexdae.dae.compiled`` executes this same file a second time into a module
whose functions numba compiles (the ``"numba"`` backend). Nothing else in
flexdae evaluates the equations; ``tests/oracle.py`` keeps an independent
body-by-body version as a test oracle.

Data. The model's constants arrive packed in three flat arrays ``I`` (int),
``R`` (float) and ``Z`` (complex) made by ``flexdae.dae.arrays``; field k of
the table at the head of ``I`` is read with ``ivec``, ``rvec``, ``zvec`` (the
field numbers are the constants below). States are batched: ``Q``, ``V``,
``A`` have shape (T, nq) (coordinates, velocities, accelerations in the order
of ``StateLayout``: per body x, y, theta, then its elastic coordinates).

Planar vectors are complex numbers: (x, y) = x + iy, so A(theta) s = e s
with e = exp(i theta), B(theta) s = dA/dtheta s = i e s, and a . b =
Re(conj(a) b).

Floating frame of reference (Shabana 2005, eqs. 5.96-5.130; the paper's
eq. 12), per body with invariants m, c0, J0, C, c_sq, b0, G, M_ff (see
``flexdae.modes.sets.Invariants``), sbar = c0 + C q_f:

    M_RR = m I        M_Rt = B sbar           M_Rf = A C
    M_tt = J0 + 2 c_sq.q_f + q_f.M_ff q_f     M_tf = b0 + G q_f      M_ff
    Q_R = A sbar w^2 - 2 w B C v_f
    Q_t = -2 w (c_sq + M_ff q_f).v_f
    Q_f = w^2 (c_sq + M_ff q_f) - 2 w G v_f - K q_f - D v_f - f_nl(q_f)

f_nl is the nonlinear elastic force beyond K q_f (von Karman: ``vk_*``).

Joints, drivers and applied loads act through *primitives*: material points
r_k = R_b + A_b (s0_k + E_k q_f) (joint points, load points, mass centres
for gravity, spring ends) and single coordinates. A constraint is
Phi = L p - c - f(t) with p the stacked primitives (x, y of each point, then
the coordinates) and L constant (Haug 1989, ch. 6); so Phi_q = L J_p,
gamma = f'' - L quad_p, and the generalized force of any set of point
weights W (complex, one per point) is J_p^T W. Multipliers, point loads,
gravity and springs are all point weights.

The DAE (``residual``; Gear, Gupta & Leimkuhler 1985 for GGL):

    q' - v (+ Phi_q^T mu)          = 0
    M(q) v' + Phi_q^T lam - Q      = 0
    Phi(q, t)                      = 0
    (GGL) Phi_q v + Phi_t          = 0
"""

from __future__ import annotations

import numpy as np

# -- field numbers of the packed arrays (flexdae.dae.arrays.FIELDS, same order) ----
HEAD = 0  # ints: nq, nc, nb, npt, ncrd, nspring, ntorsion, nvk
B_QS = 1  # ints (nb): first coordinate of each body in q
B_M = 2  # ints (nb): elastic coordinates per body
B_FOFF = 3  # ints (nb): offset of the body's per-coordinate vectors (C, c_sq, b0)
B_MOFF = 4  # ints (nb): offset of the body's m x m matrices
B_MASS = 5  # reals (nb) [kg]
B_J0 = 6  # reals (nb) [kg m^2]
B_C0 = 7  # complex (nb) [kg m]
F_C = 8  # complex (m_tot) [kg m]
F_CSQ = 9  # reals (m_tot)
F_B0 = 10  # reals (m_tot)
M_G = 11  # reals (sum m^2), row-major per body
M_MFF = 12
M_K = 13
M_D = 14
P_B = 15  # ints (npt): body of each point
P_S0 = 16  # complex (npt) [m]
P_EOFF = 17  # ints (npt): offset of the point's E row in P_E
P_E = 18  # complex (sum of the points' bodies' m)
L_R = 19  # ints (nnz): rows of L
L_C = 20  # ints (nnz): primitive columns of L (2k, 2k+1: x, y of point k; 2 npt + j: coordinate j)
L_V = 21  # reals (nnz)
C_C = 22  # reals (nc): the constants c
CRD = 23  # ints (ncrd): q index of each coordinate primitive
S_PA = 24  # ints (nspring): point a of each spring
S_PB = 25  # ints (nspring): point b, or -1 for the ground
S_G = 26  # complex (nspring): ground point [m]
S_K = 27  # reals (nspring) [N/m]
S_C = 28  # reals (nspring) [N s/m]
S_L0 = 29  # reals (nspring) [m]
T_A = 30  # ints (ntorsion): q index of theta_a
T_B = 31  # ints (ntorsion): q index of theta_b, or -1 for the ground
T_K = 32  # reals (ntorsion) [N m/rad]
T_C = 33  # reals (ntorsion) [N m s/rad]
T_A0 = 34  # reals (ntorsion) [rad]
V_BODY = 35  # ints (nvk): body of each von Karman energy
V_NE = 36  # ints (nvk): elements
V_POINTWISE = 37  # ints (nvk): 1 membrane strain point by point, 0 its element mean
V_POFF = 38  # ints (nvk): offset of Psi (ndof x m, row-major) in V_PSI
V_EALE = 39  # reals (nvk): EA times the element length [N m]
V_BU = 40  # reals (nvk * ng * 6): u' per unit element DOF at the Gauss points [1/m]
V_BV = 41  # reals (nvk * ng * 6): v' per unit element DOF [-, 1/m]
V_GW = 42  # reals (ng): Gauss weights on [0, 1]
V_PSI = 43  # reals: the bodies' bases
N_FIELDS = 44


# -- packed-array access ------------------------------------------------------------
def ivec(I, k):
    """Field k of the int array (its table: I[1 + 2k] offset, I[2 + 2k] size)."""
    o = I[1 + 2 * k]
    return I[o : o + I[2 + 2 * k]]


def rvec(I, R, k):
    o = I[1 + 2 * k]
    return R[o : o + I[2 + 2 * k]]


def zvec(I, Z, k):
    o = I[1 + 2 * k]
    return Z[o : o + I[2 + 2 * k]]


def sizes(I):
    """nq, nc, nb, npt, ncrd, nspring, ntorsion, nvk."""
    h = ivec(I, HEAD)
    return h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7]


def body_matrix(I, R, field, b):
    """Body b's m x m matrix of ``field`` (M_G, M_MFF, M_K, M_D)."""
    m = ivec(I, B_M)[b]
    o = ivec(I, B_MOFF)[b]
    return rvec(I, R, field)[o : o + m * m].reshape((m, m))


def _cols(X, s, m):
    """X[:, s:s + m] as a C-contiguous array (numba's dot wants contiguous operands)."""
    return np.ascontiguousarray(X[:, s : s + m])


# -- kinematics -----------------------------------------------------------------------
def frames(I, Q):
    """e = exp(i theta) of every body frame, (T, nb) complex."""
    qs = ivec(I, B_QS)
    e = np.empty((Q.shape[0], qs.size), dtype=np.complex128)
    for b in range(qs.size):
        e[:, b] = np.exp(1j * Q[:, qs[b] + 2])
    return e


def point_E(I, Z, k):
    """E_k as a complex row over its body's elastic coordinates, (m,)."""
    b = ivec(I, P_B)[k]
    m = ivec(I, B_M)[b]
    o = ivec(I, P_EOFF)[k]
    return zvec(I, Z, P_E)[o : o + m]


def points(I, Z, Q, V, e):
    """Every point: r (global position), sp = A s (rotated body-frame position),
    ev = E v_f (body-frame elastic velocity); each (T, npt) complex."""
    pb, qs, ms = ivec(I, P_B), ivec(I, B_QS), ivec(I, B_M)
    s0 = zvec(I, Z, P_S0)
    T, npt = Q.shape[0], pb.size
    r = np.empty((T, npt), dtype=np.complex128)
    sp = np.empty((T, npt), dtype=np.complex128)
    ev = np.zeros((T, npt), dtype=np.complex128)
    for k in range(npt):
        b = pb[k]
        s, m = qs[b], ms[b]
        loc = np.full(T, s0[k], dtype=np.complex128)
        if m:
            E = point_E(I, Z, k)
            loc = loc + (Q[:, s + 3 : s + 3 + m] * E).sum(axis=1)
            ev[:, k] = (V[:, s + 3 : s + 3 + m] * E).sum(axis=1)
        sp[:, k] = e[:, b] * loc
        r[:, k] = Q[:, s] + 1j * Q[:, s + 1] + sp[:, k]
    return r, sp, ev


def point_jacobians(I, Z, nq, e, sp):
    """dr_k/dq as complex rows, (T, npt, nq): 1, i, i A s, A E in the body's columns."""
    pb, qs, ms = ivec(I, P_B), ivec(I, B_QS), ivec(I, B_M)
    T, npt = sp.shape
    J = np.zeros((T, npt, nq), dtype=np.complex128)
    for k in range(npt):
        b = pb[k]
        s, m = qs[b], ms[b]
        J[:, k, s] = 1.0
        J[:, k, s + 1] = 1j
        J[:, k, s + 2] = 1j * sp[:, k]
        if m:
            E = point_E(I, Z, k)
            for j in range(m):
                J[:, k, s + 3 + j] = e[:, b] * E[j]
    return J


def point_quad(I, V, e, sp, ev):
    """The velocity part of each point's acceleration, r'' = J_p q'' + quad:
    -w^2 A s + 2 w B E v_f, (T, npt) complex."""
    pb, qs = ivec(I, P_B), ivec(I, B_QS)
    out = np.empty(sp.shape, dtype=np.complex128)
    for k in range(pb.size):
        b = pb[k]
        w = V[:, qs[b] + 2]
        out[:, k] = -(w * w) * sp[:, k] + 2j * w * e[:, b] * ev[:, k]
    return out


def point_velocities(I, V, e, sp, ev):
    """r'_k = J_p v, (T, npt) complex."""
    pb, qs = ivec(I, P_B), ivec(I, B_QS)
    out = np.empty(sp.shape, dtype=np.complex128)
    for k in range(pb.size):
        b = pb[k]
        s = qs[b]
        out[:, k] = V[:, s] + 1j * V[:, s + 1] + 1j * V[:, s + 2] * sp[:, k] + e[:, b] * ev[:, k]
    return out


def point_djv(I, Z, nq, V, e, sp, ev):
    """d(J_k v)/dq, (T, npt, nq) complex: theta column -w A s + B E v_f, elastic i w A E."""
    pb, qs, ms = ivec(I, P_B), ivec(I, B_QS), ivec(I, B_M)
    T, npt = sp.shape
    D = np.zeros((T, npt, nq), dtype=np.complex128)
    for k in range(npt):
        b = pb[k]
        s, m = qs[b], ms[b]
        w = V[:, s + 2]
        D[:, k, s + 2] = -w * sp[:, k] + 1j * e[:, b] * ev[:, k]
        if m:
            E = point_E(I, Z, k)
            for j in range(m):
                D[:, k, s + 3 + j] = 1j * w * e[:, b] * E[j]
    return D


def generalized(Jp, W):
    """J_p^T W: the generalized force of point forces W (T, npt) complex, (T, nq)."""
    T, npt, nq = Jp.shape
    g = np.zeros((T, nq))
    for k in range(npt):
        g += (np.conj(Jp[:, k, :]) * W[:, k : k + 1]).real
    return g


def add_point_hessian(H, I, Z, e, sp, W):
    """H += d(J_p^T W)/dq for fixed point forces W (T, npt): theta-theta -A s . W,
    theta-elastic and elastic-theta B E . W (symmetric)."""
    pb, qs, ms = ivec(I, P_B), ivec(I, B_QS), ivec(I, B_M)
    for k in range(pb.size):
        b = pb[k]
        s, m = qs[b], ms[b]
        Wk = W[:, k]
        H[:, s + 2, s + 2] -= (np.conj(sp[:, k]) * Wk).real
        if m:
            E = point_E(I, Z, k)
            g = -1j * np.conj(e[:, b]) * Wk  # B^T W
            for j in range(m):
                x = (g * np.conj(E[j])).real
                H[:, s + 2, s + 3 + j] += x
                H[:, s + 3 + j, s + 2] += x


# -- primitives and constraints ------------------------------------------------------
def primitives(I, Q, r):
    """p = [x_1, y_1, ..., x_npt, y_npt, coordinates], (T, 2 npt + ncrd)."""
    crd = ivec(I, CRD)
    T, npt = r.shape
    p = np.empty((T, 2 * npt + crd.size))
    for k in range(npt):
        p[:, 2 * k] = r[:, k].real
        p[:, 2 * k + 1] = r[:, k].imag
    for j in range(crd.size):
        p[:, 2 * npt + j] = Q[:, crd[j]]
    return p


def primitive_rates(I, V, rv):
    """p' from the point velocities rv (T, npt) and the coordinate rates."""
    return primitives(I, V, rv)


def primitive_jacobian(I, nq, Jp):
    """dp/dq, (T, 2 npt + ncrd, nq) real."""
    crd = ivec(I, CRD)
    T, npt = Jp.shape[0], Jp.shape[1]
    Jq = np.zeros((T, 2 * npt + crd.size, nq))
    for k in range(npt):
        Jq[:, 2 * k, :] = Jp[:, k, :].real
        Jq[:, 2 * k + 1, :] = Jp[:, k, :].imag
    for j in range(crd.size):
        Jq[:, 2 * npt + j, crd[j]] = 1.0
    return Jq


def L_times(I, R, nc, p):
    """L p, (T, nc), for primitives p (T, nprim)."""
    Lr, Lc, Lv = ivec(I, L_R), ivec(I, L_C), rvec(I, R, L_V)
    out = np.zeros((p.shape[0], nc))
    for i in range(Lr.size):
        out[:, Lr[i]] += Lv[i] * p[:, Lc[i]]
    return out


def L_times_matrix(I, R, nc, Jq):
    """L J, (T, nc, nq), for primitive Jacobians J (T, nprim, nq)."""
    Lr, Lc, Lv = ivec(I, L_R), ivec(I, L_C), rvec(I, R, L_V)
    out = np.zeros((Jq.shape[0], nc, Jq.shape[2]))
    for i in range(Lr.size):
        out[:, Lr[i], :] += Lv[i] * Jq[:, Lc[i], :]
    return out


def L_transpose_times(I, R, npt, ncrd, lam):
    """L^T lam split into point forces (T, npt) complex and coordinate forces (T, ncrd)."""
    Lr, Lc, Lv = ivec(I, L_R), ivec(I, L_C), rvec(I, R, L_V)
    T = lam.shape[0]
    w = np.zeros((T, 2 * npt + ncrd))
    for i in range(Lr.size):
        w[:, Lc[i]] += Lv[i] * lam[:, Lr[i]]
    W = np.empty((T, npt), dtype=np.complex128)
    for k in range(npt):
        W[:, k] = w[:, 2 * k] + 1j * w[:, 2 * k + 1]
    return W, w[:, 2 * npt :]


def add_coordinate_forces(g, I, wc):
    """g[:, crd_j] += wc[:, j]: the generalized force of coordinate weights."""
    crd = ivec(I, CRD)
    for j in range(crd.size):
        g[:, crd[j]] += wc[:, j]


# -- bodies -------------------------------------------------------------------------
def body_mass(I, R, Z, Q, e):
    """M(q), (T, nq, nq), block diagonal by body."""
    nq = sizes(I)[0]
    qs, ms, foff = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_FOFF)
    mass, J0, c0 = rvec(I, R, B_MASS), rvec(I, R, B_J0), zvec(I, Z, B_C0)
    Call, csq_all, b0_all = zvec(I, Z, F_C), rvec(I, R, F_CSQ), rvec(I, R, F_B0)
    T = Q.shape[0]
    M = np.zeros((T, nq, nq))
    for b in range(qs.size):
        s, m, f0 = qs[b], ms[b], foff[b]
        eb = e[:, b]
        M[:, s, s] = mass[b]
        M[:, s + 1, s + 1] = mass[b]
        sbar = np.full(T, c0[b], dtype=np.complex128)
        Mtt = np.full(T, J0[b])
        if m:
            C, c_sq, b0 = Call[f0 : f0 + m], csq_all[f0 : f0 + m], b0_all[f0 : f0 + m]
            qf = _cols(Q, s + 3, m)
            Mff = body_matrix(I, R, M_MFF, b)
            G = body_matrix(I, R, M_G, b)
            sbar = sbar + (qf * C).sum(axis=1)
            Mq = qf @ Mff
            Mtt = Mtt + ((2 * c_sq + Mq) * qf).sum(axis=1)
            btf = b0 + qf @ G.T
            for j in range(m):
                AC = eb * C[j]
                M[:, s, s + 3 + j] = AC.real
                M[:, s + 1, s + 3 + j] = AC.imag
                M[:, s + 3 + j, s] = AC.real
                M[:, s + 3 + j, s + 1] = AC.imag
                M[:, s + 2, s + 3 + j] = btf[:, j]
                M[:, s + 3 + j, s + 2] = btf[:, j]
                for i in range(m):
                    M[:, s + 3 + i, s + 3 + j] = Mff[i, j]
        Bs = 1j * eb * sbar
        M[:, s, s + 2] = Bs.real
        M[:, s + 1, s + 2] = Bs.imag
        M[:, s + 2, s] = Bs.real
        M[:, s + 2, s + 1] = Bs.imag
        M[:, s + 2, s + 2] = Mtt
    return M


def body_forces(I, R, Z, Q, V, e):
    """Q_v + Q_e of every body: quadratic velocity, elastic and damping forces, (T, nq)."""
    nq, nvk = sizes(I)[0], sizes(I)[7]
    qs, ms, foff = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_FOFF)
    c0 = zvec(I, Z, B_C0)
    Call, csq_all = zvec(I, Z, F_C), rvec(I, R, F_CSQ)
    T = Q.shape[0]
    F = np.zeros((T, nq))
    for b in range(qs.size):
        s, m, f0 = qs[b], ms[b], foff[b]
        eb = e[:, b]
        w = V[:, s + 2]
        sbar = np.full(T, c0[b], dtype=np.complex128)
        Cv = np.zeros(T, dtype=np.complex128)
        if m:
            C, c_sq = Call[f0 : f0 + m], csq_all[f0 : f0 + m]
            qf, vf = _cols(Q, s + 3, m), _cols(V, s + 3, m)
            sbar = sbar + (qf * C).sum(axis=1)
            Cv = (vf * C).sum(axis=1)
            csq = c_sq + qf @ body_matrix(I, R, M_MFF, b)
            Qf = (
                (w * w)[:, None] * csq
                - 2 * w[:, None] * (vf @ body_matrix(I, R, M_G, b).T)
                - qf @ body_matrix(I, R, M_K, b)
                - vf @ body_matrix(I, R, M_D, b)
            )
            F[:, s + 3 : s + 3 + m] = Qf
            F[:, s + 2] = -2 * w * (csq * vf).sum(axis=1)
        QR = eb * sbar * w * w - 2j * w * eb * Cv
        F[:, s] = QR.real
        F[:, s + 1] = QR.imag
    for i in range(nvk):
        b = ivec(I, V_BODY)[i]
        s, m = qs[b], ms[b]
        energy, f = vk_forces(I, R, i, _cols(Q, s + 3, m))
        F[:, s + 3 : s + 3 + m] -= f
    return F


def body_jacobians(I, R, Z, Q, V, A, e):
    """d(M a - Q_v - Q_e)/dq and d(-Q_v - Q_e)/dv of every body, each (T, nq, nq)."""
    nq, nvk = sizes(I)[0], sizes(I)[7]
    qs, ms, foff = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_FOFF)
    c0 = zvec(I, Z, B_C0)
    Call, csq_all = zvec(I, Z, F_C), rvec(I, R, F_CSQ)
    T = Q.shape[0]
    Jx = np.zeros((T, nq, nq))
    Jv = np.zeros((T, nq, nq))
    for b in range(qs.size):
        s, m, f0 = qs[b], ms[b], foff[b]
        eb = e[:, b]
        w = V[:, s + 2]
        aR = A[:, s] + 1j * A[:, s + 1]
        al = A[:, s + 2]
        sbar = np.full(T, c0[b], dtype=np.complex128)
        Caf = np.zeros(T, dtype=np.complex128)
        Cvf = np.zeros(T, dtype=np.complex128)
        csv = np.zeros(T)
        if m:
            C, c_sq = Call[f0 : f0 + m], csq_all[f0 : f0 + m]
            qf, vf, af = _cols(Q, s + 3, m), _cols(V, s + 3, m), _cols(A, s + 3, m)
            Mff, G = body_matrix(I, R, M_MFF, b), body_matrix(I, R, M_G, b)
            K, D = body_matrix(I, R, M_K, b), body_matrix(I, R, M_D, b)
            sbar = sbar + (qf * C).sum(axis=1)
            Caf = (af * C).sum(axis=1)
            Cvf = (vf * C).sum(axis=1)
            csq = c_sq + qf @ Mff
            csv = (csq * vf).sum(axis=1)
            h = -1j * np.conj(eb) * aR  # B^T a_R
            row_t = 2 * csq * al[:, None] + af @ G + 2 * w[:, None] * (vf @ Mff)
            GTv = vf @ G.T
            for j in range(m):
                eC = eb * C[j]  # A C_j
                X = (1j * al - w * w) * eC  # R rows, elastic columns (dq)
                Jx[:, s, s + 3 + j] = X.real
                Jx[:, s + 1, s + 3 + j] = X.imag
                X = 2j * w * eC  # (dv)
                Jv[:, s, s + 3 + j] = X.real
                Jv[:, s + 1, s + 3 + j] = X.imag
                hC = (np.conj(C[j]) * h).real
                Jx[:, s + 2, s + 3 + j] = hC + row_t[:, j]
                Jx[:, s + 3 + j, s + 2] = hC
                Jv[:, s + 2, s + 3 + j] = 2 * w * csq[:, j]
                Jv[:, s + 3 + j, s + 2] = -2 * w * csq[:, j] + 2 * GTv[:, j]
                for i in range(m):
                    Jx[:, s + 3 + j, s + 3 + i] = al * G[j, i] - w * w * Mff[j, i] + K[j, i]
                    Jv[:, s + 3 + j, s + 3 + i] = 2 * w * G[j, i] + D[j, i]
        As = eb * sbar
        Bs = 1j * As
        X = -As * al + 1j * eb * Caf - Bs * w * w - 2 * w * eb * Cvf
        Jx[:, s, s + 2] = X.real
        Jx[:, s + 1, s + 2] = X.imag
        X = -2 * w * As + 2j * eb * Cvf
        Jv[:, s, s + 2] = X.real
        Jv[:, s + 1, s + 2] = X.imag
        Jx[:, s + 2, s + 2] = -(np.conj(As) * aR).real
        Jv[:, s + 2, s + 2] = 2 * csv
    for i in range(nvk):
        b = ivec(I, V_BODY)[i]
        s, m = qs[b], ms[b]
        Kt = vk_tangent(I, R, i, _cols(Q, s + 3, m))
        Jx[:, s + 3 : s + 3 + m, s + 3 : s + 3 + m] += Kt
    return Jx, Jv


def strain_energy(I, R, Q):
    """Elastic energy of every body summed, 1/2 q_f.K q_f + the nonlinear part, (T,) [J]."""
    nvk = sizes(I)[7]
    qs, ms = ivec(I, B_QS), ivec(I, B_M)
    U = np.zeros(Q.shape[0])
    for b in range(qs.size):
        m = ms[b]
        if m:
            qf = _cols(Q, qs[b] + 3, m)
            U += 0.5 * ((qf @ body_matrix(I, R, M_K, b)) * qf).sum(axis=1)
    for i in range(nvk):
        b = ivec(I, V_BODY)[i]
        energy, f = vk_forces(I, R, i, _cols(Q, qs[b] + 3, ms[b]))
        U += energy
    return U


# -- von Karman energy of a beam body on its basis -------------------------------------
def vk_data(I, R, i):
    """Basis Psi (ndof, m), element count, pointwise flag, EA Le, bu and bv (ng, 6), Gauss
    weights (ng,) of von Karman energy i."""
    b = ivec(I, V_BODY)[i]
    m = ivec(I, B_M)[b]
    ne = ivec(I, V_NE)[i]
    gw = rvec(I, R, V_GW)
    ng = gw.size
    ndof = 3 * ne + 3
    o = ivec(I, V_POFF)[i]
    Psi = rvec(I, R, V_PSI)[o : o + ndof * m].reshape((ndof, m))
    bu = rvec(I, R, V_BU)[i * ng * 6 : (i + 1) * ng * 6].reshape((ng, 6))
    bv = rvec(I, R, V_BV)[i * ng * 6 : (i + 1) * ng * 6].reshape((ng, 6))
    return Psi, ne, ivec(I, V_POINTWISE)[i], rvec(I, R, V_EALE)[i], bu, bv, gw


def element_dofs(d, ne):
    """The 6 DOFs (u, v, r of both nodes) of every element of a beam, (T, ne, 6)."""
    T = d.shape[0]
    de = np.empty((T, ne, 6))
    de[:, :, :3] = np.ascontiguousarray(d[:, : 3 * ne]).reshape((T, ne, 3))
    de[:, :, 3:] = np.ascontiguousarray(d[:, 3 : 3 * ne + 3]).reshape((T, ne, 3))
    return de


def vk_slopes(de, bu, bv):
    """u' and v' at the Gauss points of every element, each (T, ne, ng)."""
    T, ne = de.shape[0], de.shape[1]
    ng = bu.shape[0]
    a = np.zeros((T, ne, ng))
    c = np.zeros((T, ne, ng))
    for g in range(ng):
        for j in range(6):
            a[:, :, g] += bu[g, j] * de[:, :, j]
            c[:, :, g] += bv[g, j] * de[:, :, j]
    return a, c


def vk_element(de, pointwise, eale, bu, bv, gw):
    """Von Karman energy beyond the linear one and its gradient, per element.

    E_e = EA Le sum_g W_g (u' h + h^2 / 2) with h = v'^2 / 2 at each Gauss point
    (``pointwise``) or h its element mean sum_g W_g v'_g^2 / 2 (default: reduced
    integration of the membrane strain, no membrane locking; ``modes.stiffening``).

    Returns
    -------
    energy : (T, ne) [J]
    f : (T, ne, 6) d energy / d element DOFs [N, N m]
    """
    a, c = vk_slopes(de, bu, bv)
    T, ne, ng = a.shape
    h = 0.5 * c * c
    f = np.zeros((T, ne, 6))
    if pointwise:
        energy = np.zeros((T, ne))
        for g in range(ng):
            wg = eale * gw[g]
            energy += wg * (a[:, :, g] * h[:, :, g] + 0.5 * h[:, :, g] ** 2)
            for j in range(6):
                f[:, :, j] += wg * (
                    h[:, :, g] * bu[g, j] + (a[:, :, g] + h[:, :, g]) * c[:, :, g] * bv[g, j]
                )
        return energy, f
    hb = np.zeros((T, ne))
    ab = np.zeros((T, ne))
    for g in range(ng):
        hb += gw[g] * h[:, :, g]
        ab += gw[g] * a[:, :, g]
    energy = eale * (ab * hb + 0.5 * hb * hb)
    for j in range(6):
        abd = 0.0
        mj = np.zeros((T, ne))
        for g in range(ng):
            abd += gw[g] * bu[g, j]
            mj += gw[g] * c[:, :, g] * bv[g, j]
        f[:, :, j] = eale * (hb * abd + (ab + hb) * mj)
    return energy, f


def vk_element_tangent(de, pointwise, eale, bu, bv, gw):
    """d f / d element DOFs of ``vk_element``, (T, ne, 6, 6), symmetric."""
    a, c = vk_slopes(de, bu, bv)
    T, ne, ng = a.shape
    h = 0.5 * c * c
    k = np.zeros((T, ne, 6, 6))
    if pointwise:
        for g in range(ng):
            wg = eale * gw[g]
            for i in range(6):
                for j in range(6):
                    k[:, :, i, j] += wg * (
                        c[:, :, g] * (bu[g, i] * bv[g, j] + bv[g, i] * bu[g, j])
                        + (a[:, :, g] + 3 * h[:, :, g]) * bv[g, i] * bv[g, j]
                    )
        return k
    hb = np.zeros((T, ne))
    ab = np.zeros((T, ne))
    for g in range(ng):
        hb += gw[g] * h[:, :, g]
        ab += gw[g] * a[:, :, g]
    abd = np.zeros(6)
    mv = np.zeros((T, ne, 6))
    for j in range(6):
        for g in range(ng):
            abd[j] += gw[g] * bu[g, j]
            mv[:, :, j] += gw[g] * c[:, :, g] * bv[g, j]
    for i in range(6):
        for j in range(6):
            bvv = 0.0
            for g in range(ng):
                bvv += gw[g] * bv[g, i] * bv[g, j]
            k[:, :, i, j] = eale * (
                abd[i] * mv[:, :, j]
                + mv[:, :, i] * abd[j]
                + mv[:, :, i] * mv[:, :, j]
                + (ab + hb) * bvv
            )
    return k


def vk_forces(I, R, i, qf):
    """Energy (T,) and force (T, m) of von Karman energy i at elastic coordinates qf (T, m):
    evaluated on the full mesh at d = Psi q_f and projected, f = Psi^T f_d (Ritz)."""
    Psi, ne, pointwise, eale, bu, bv, gw = vk_data(I, R, i)
    d = qf @ Psi.T
    energy, fe = vk_element(element_dofs(d, ne), pointwise, eale, bu, bv, gw)
    T = qf.shape[0]
    fd = np.zeros((T, 3 * ne + 3))
    fd[:, : 3 * ne] += np.ascontiguousarray(fe[:, :, :3]).reshape((T, 3 * ne))
    fd[:, 3:] += np.ascontiguousarray(fe[:, :, 3:]).reshape((T, 3 * ne))
    return energy.sum(axis=1), fd @ Psi


def vk_tangent(I, R, i, qf):
    """d force / d q_f of von Karman energy i, (T, m, m): Psi^T K_d Psi."""
    Psi, ne, pointwise, eale, bu, bv, gw = vk_data(I, R, i)
    d = qf @ Psi.T
    ke = vk_element_tangent(element_dofs(d, ne), pointwise, eale, bu, bv, gw)
    T, m = qf.shape
    ndof = 3 * ne + 3
    out = np.empty((T, m, m))
    for t in range(T):
        Kd = np.zeros((ndof, ndof))
        for el in range(ne):
            Kd[3 * el : 3 * el + 6, 3 * el : 3 * el + 6] += ke[t, el]
        out[t] = Psi.T @ (Kd @ Psi)
    return out


def _end(X, k, ground):
    """Column k of X (T, npt), or the constant ``ground`` where k < 0 (the ground)."""
    if k >= 0:
        return X[:, k].copy()
    return np.full(X.shape[0], ground, dtype=np.complex128)


def _end_rows(X, k):
    """X[:, k, :] (T, nq), or zeros where k < 0 (the ground does not move)."""
    if k >= 0:
        return X[:, k, :].copy()
    return np.zeros((X.shape[0], X.shape[2]), dtype=np.complex128)


# -- applied forces -------------------------------------------------------------------
def spring_forces(I, R, Z, r, rv):
    """Point forces of the spring-dampers (T, npt) complex and their tensions (T, ns).

    Tension F = k (l - l0) + c l' pulls the two ends together: -F e on end a and
    +F e on end b, e = (r_a - r_b) / l."""
    ns = sizes(I)[5]
    pa, pb = ivec(I, S_PA), ivec(I, S_PB)
    gp = zvec(I, Z, S_G)
    k, cd, l0 = rvec(I, R, S_K), rvec(I, R, S_C), rvec(I, R, S_L0)
    T, npt = r.shape
    W = np.zeros((T, npt), dtype=np.complex128)
    tension = np.zeros((T, ns))
    for i in range(ns):
        d = r[:, pa[i]] - _end(r, pb[i], gp[i])
        dv = rv[:, pa[i]] - _end(rv, pb[i], 0j)
        l = np.abs(d)
        e = d / np.where(l > 0, l, 1.0)
        F = k[i] * (l - l0[i]) + cd[i] * (np.conj(e) * dv).real
        F = np.where(l > 0, F, 0.0)
        tension[:, i] = F
        W[:, pa[i]] -= F * e
        if pb[i] >= 0:
            W[:, pb[i]] += F * e
    return W, tension


def add_spring_jacobians(Hx, Hv, I, R, Z, r, rv, Jp, Djv):
    """Hx += d(J_p^T W_s)/dq - (the fixed-W Hessian, added by the caller) and Hv +=
    d(J_p^T W_s)/dv for the spring forces W_s (chain rule through l, l' and e)."""
    ns = sizes(I)[5]
    pa, pb = ivec(I, S_PA), ivec(I, S_PB)
    gp = zvec(I, Z, S_G)
    k, cd, l0 = rvec(I, R, S_K), rvec(I, R, S_C), rvec(I, R, S_L0)
    T, npt, nq = Jp.shape
    for i in range(ns):
        a, b = pa[i], pb[i]
        d = r[:, a] - _end(r, b, gp[i])
        dv = rv[:, a] - _end(rv, b, 0j)
        Jd = Jp[:, a, :] - _end_rows(Jp, b)  # d(d)/dq (T, nq) complex
        Dd = Djv[:, a, :] - _end_rows(Djv, b)  # d(dv)/dq
        l = np.abs(d)
        ok = l > 0
        ls = np.where(ok, l, 1.0)
        e = d / ls
        ldot = (np.conj(e) * dv).real
        F = np.where(ok, k[i] * (l - l0[i]) + cd[i] * ldot, 0.0)
        dl = (np.conj(e)[:, None] * Jd).real  # (T, nq)
        de = (Jd - e[:, None] * dl) / ls[:, None]  # d e/dq, complex (T, nq)
        dldot_q = (np.conj(de) * dv[:, None]).real + (np.conj(e)[:, None] * Dd).real
        dldot_v = dl  # d l'/dv = e . J_d
        okf = ok.astype(np.float64)[:, None]
        dF_q = (k[i] * dl + cd[i] * dldot_q) * okf
        dF_v = (cd[i] * dldot_v) * okf
        # W_a = -F e, W_b = +F e: g = J_a^T W_a + J_b^T W_b = -(J_a - J_b)^T (F e)
        # d g / dq (beyond the fixed-W Hessian) = -J_d^T d(F e)/dq
        dFe_q = e[:, None] * dF_q + F[:, None] * de  # (T, nq) complex
        dFe_v = e[:, None] * dF_v
        for c in range(nq):
            Hx[:, :, c] -= (np.conj(Jd) * dFe_q[:, c : c + 1]).real
            Hv[:, :, c] -= (np.conj(Jd) * dFe_v[:, c : c + 1]).real


def torsion_forces(I, R, Q, V):
    """Generalized forces of the torsional spring-dampers, (T, nq)."""
    nq, nt = sizes(I)[0], sizes(I)[6]
    ia, ib = ivec(I, T_A), ivec(I, T_B)
    k, cd, a0 = rvec(I, R, T_K), rvec(I, R, T_C), rvec(I, R, T_A0)
    g = np.zeros((Q.shape[0], nq))
    for i in range(nt):
        th = Q[:, ia[i]] - a0[i]
        w = V[:, ia[i]]
        if ib[i] >= 0:
            th = th - Q[:, ib[i]]
            w = w - V[:, ib[i]]
        mom = -k[i] * th - cd[i] * w
        g[:, ia[i]] += mom
        if ib[i] >= 0:
            g[:, ib[i]] -= mom
    return g


def add_torsion_jacobians(Hx, Hv, I, R):
    """Hx += d(torsion forces)/dq, Hv += d/dv (constant)."""
    nt = sizes(I)[6]
    ia, ib = ivec(I, T_A), ivec(I, T_B)
    k, cd = rvec(I, R, T_K), rvec(I, R, T_C)
    for i in range(nt):
        idx = np.array([ia[i], ib[i]])
        sg = np.array([1.0, -1.0])
        for p in range(2):
            for s in range(2):
                if idx[p] >= 0 and idx[s] >= 0:
                    Hx[:, idx[p], idx[s]] -= k[i] * sg[p] * sg[s]
                    Hv[:, idx[p], idx[s]] -= cd[i] * sg[p] * sg[s]


def potential(I, R, Z, Q, r, Fpot):
    """Potential energy of the conservative applied forces, (T,) [J]: constant global
    point forces and gravity (-F . r_P, their weights ``Fpot`` (npt,) complex), and
    the springs (1/2 k (l - l0)^2, 1/2 k theta^2)."""
    ns, nt = sizes(I)[5], sizes(I)[6]
    U = np.zeros(Q.shape[0])
    for k in range(Fpot.size):
        if Fpot[k] != 0:
            U -= (np.conj(Fpot[k]) * r[:, k]).real
    pa, pb = ivec(I, S_PA), ivec(I, S_PB)
    gp = zvec(I, Z, S_G)
    ks, l0 = rvec(I, R, S_K), rvec(I, R, S_L0)
    for i in range(ns):
        d = r[:, pa[i]] - _end(r, pb[i], gp[i])
        U += 0.5 * ks[i] * (np.abs(d) - l0[i]) ** 2
    ia, ib = ivec(I, T_A), ivec(I, T_B)
    kt, a0 = rvec(I, R, T_K), rvec(I, R, T_A0)
    for i in range(nt):
        th = Q[:, ia[i]] - a0[i]
        if ib[i] >= 0:
            th = th - Q[:, ib[i]]
        U += 0.5 * kt[i] * th * th
    return U


# -- the assembled equations -------------------------------------------------------------
def dynamics(I, R, Z, Q, V, Fg, Fb):
    """Everything the residual and the post-processing share at (q, v).

    Fg (T, npt) complex are the point forces given in the global frame (point
    loads, gravity at the mass centres), Fb (T, npt) those given in the body
    frame (rotated here). Returns e, r, sp, ev, Jp, the mass matrix M
    (T, nq, nq) and the generalized applied force Q (T, nq) (quadratic velocity,
    elastic, point loads, springs)."""
    nq = sizes(I)[0]
    pb = ivec(I, P_B)
    e = frames(I, Q)
    r, sp, ev = points(I, Z, Q, V, e)
    Jp = point_jacobians(I, Z, nq, e, sp)
    rv = point_velocities(I, V, e, sp, ev)
    W = Fg + e[:, pb] * Fb
    Ws, tension = spring_forces(I, R, Z, r, rv)
    Fq = body_forces(I, R, Z, Q, V, e) + generalized(Jp, W + Ws) + torsion_forces(I, R, Q, V)
    M = body_mass(I, R, Z, Q, e)
    return e, r, sp, ev, rv, Jp, M, Fq


def constraint_jacobian(I, R, nc, nq, Jp):
    """Phi_q = L J_p, (T, nc, nq)."""
    return L_times_matrix(I, R, nc, primitive_jacobian(I, nq, Jp))


def residual(I, R, Z, Y, YP, f, df, Fg, Fb, ggl, out):
    """F(t, y, y') for states Y, YP (T, N) into out (T, N); f, df (T, nc) the
    prescribed motions f(t), f'(t) of the constraint rows."""
    nq, nc, nb, npt, ncrd = sizes(I)[0], sizes(I)[1], sizes(I)[2], sizes(I)[3], sizes(I)[4]
    Q, V = _cols(Y, 0, nq), _cols(Y, nq, nq)  # contiguous: one compiled specialisation
    lam = _cols(Y, 2 * nq, nc)
    Aq = _cols(YP, nq, nq)
    e, r, sp, ev, rv, Jp, M, Fq = dynamics(I, R, Z, Q, V, Fg, Fb)
    T = Y.shape[0]
    Ma = np.zeros((T, nq))
    for t in range(T):
        Ma[t] = M[t] @ Aq[t]
    Wl, wl = L_transpose_times(I, R, npt, ncrd, lam)
    gl = generalized(Jp, Wl)
    add_coordinate_forces(gl, I, wl)
    out[:, :nq] = YP[:, :nq] - V
    out[:, nq : 2 * nq] = Ma + gl - Fq
    p = primitives(I, Q, r)
    out[:, 2 * nq : 2 * nq + nc] = L_times(I, R, nc, p) - rvec(I, R, C_C) - f
    if ggl:
        mu = _cols(Y, 2 * nq + nc, nc)
        Wm, wm = L_transpose_times(I, R, npt, ncrd, mu)
        gm = generalized(Jp, Wm)
        add_coordinate_forces(gm, I, wm)
        out[:, :nq] += gm
        pv = primitive_rates(I, V, rv)
        out[:, 2 * nq + nc :] = L_times(I, R, nc, pv) - df


def jacobian(I, R, Z, y, yp, cj, Fg, Fb, ggl, JJ):
    """dF/dy + cj dF/dy' at one state y, yp (N,) into JJ (N, N); Fg, Fb (npt,)."""
    nq, nc, nb, npt, ncrd = sizes(I)[0], sizes(I)[1], sizes(I)[2], sizes(I)[3], sizes(I)[4]
    Y = y.reshape((1, y.size))
    YP = yp.reshape((1, yp.size))
    Q, V = _cols(Y, 0, nq), _cols(Y, nq, nq)
    lam = _cols(Y, 2 * nq, nc)
    A = _cols(YP, nq, nq)
    Fg1 = Fg.reshape((1, Fg.size))
    Fb1 = Fb.reshape((1, Fb.size))
    pb = ivec(I, P_B)
    e, r, sp, ev, rv, Jp, M, Fq = dynamics(I, R, Z, Q, V, Fg1, Fb1)
    Jx, Jv = body_jacobians(I, R, Z, Q, V, A, e)
    Djv = point_djv(I, Z, nq, V, e, sp, ev)
    # applied point forces: d(J^T W)/dq at fixed W, body-frame forces' dW/dtheta,
    # springs (their own chain rule), torsion springs. Jx and Jv hold d(-Q)/d.
    W = Fg1 + e[:, pb] * Fb1
    Ws, tension = spring_forces(I, R, Z, r, rv)
    Hq = np.zeros((1, nq, nq))
    Hv = np.zeros((1, nq, nq))
    add_point_hessian(Hq, I, Z, e, sp, W + Ws)
    qs = ivec(I, B_QS)
    for k in range(npt):
        if Fb1[0, k] != 0:
            dW = 1j * e[0, pb[k]] * Fb1[0, k]  # d(A F_b)/dtheta
            col = qs[pb[k]] + 2
            Hq[0, :, col] += (np.conj(Jp[0, k, :]) * dW).real
    add_spring_jacobians(Hq, Hv, I, R, Z, r, rv, Jp, Djv)
    add_torsion_jacobians(Hq, Hv, I, R)
    Wl, wl = L_transpose_times(I, R, npt, ncrd, lam)
    add_point_hessian(Jx, I, Z, e, sp, Wl)  # d(Phi_q^T lam)/dq
    P = constraint_jacobian(I, R, nc, nq, Jp)[0]
    JJ[:, :] = 0.0
    for i in range(nq):
        JJ[i, i] = cj
        JJ[i, nq + i] = -1.0
    JJ[nq : 2 * nq, :nq] = Jx[0] - Hq[0]
    JJ[nq : 2 * nq, nq : 2 * nq] = Jv[0] - Hv[0] + cj * M[0]
    JJ[nq : 2 * nq, 2 * nq : 2 * nq + nc] = P.T
    JJ[2 * nq : 2 * nq + nc, :nq] = P
    if ggl:
        mu = _cols(Y, 2 * nq + nc, nc)
        Wm, wm = L_transpose_times(I, R, npt, ncrd, mu)
        Hm = np.zeros((1, nq, nq))
        add_point_hessian(Hm, I, Z, e, sp, Wm)
        JJ[:nq, :nq] += Hm[0]
        JJ[:nq, 2 * nq + nc :] = P.T
        Dp = primitive_jacobian(I, nq, Djv)
        for j in range(ncrd):  # coordinate rates do not depend on q
            Dp[:, 2 * npt + j, :] = 0.0
        JJ[2 * nq + nc :, :nq] = L_times_matrix(I, R, nc, Dp)[0]
        JJ[2 * nq + nc :, nq : 2 * nq] = P


def outputs(I, R, Z, Q, V, f, df, ddf, Fg, Fb, Fpot):
    """The batched quantities of the post-processing at states (Q, V) (T, nq).

    Returns M (T, nq, nq), Phi_q (T, nc, nq), the applied force Q (T, nq),
    gamma = f'' - L quad_p (T, nc), Phi (T, nc), Phi_q v + Phi_t (T, nc), the
    strain and potential energies (T,) and the spring tensions (T, ns)."""
    nq, nc = sizes(I)[0], sizes(I)[1]
    e, r, sp, ev, rv, Jp, M, Fq = dynamics(I, R, Z, Q, V, Fg, Fb)
    P = constraint_jacobian(I, R, nc, nq, Jp)
    quad = point_quad(I, V, e, sp, ev)
    qp = primitives(I, np.zeros_like(Q), quad)  # coordinates have no quadratic part
    gamma = ddf - L_times(I, R, nc, qp)
    phi = L_times(I, R, nc, primitives(I, Q, r)) - rvec(I, R, C_C) - f
    pv = L_times(I, R, nc, primitive_rates(I, V, rv)) - df
    Ws, tension = spring_forces(I, R, Z, r, rv)
    return (
        M,
        P,
        Fq,
        gamma,
        phi,
        pv,
        strain_energy(I, R, Q),
        potential(I, R, Z, Q, r, Fpot),
        tension,
    )


def nonconservative_power(I, R, Z, Q, V, Fg, Fb):
    """Power of the applied forces that have no potential, (T,) [W]: time-dependent and
    body-frame point forces (Fg, Fb: only those), spring and torsion dampers."""
    nq, ns, nt = sizes(I)[0], sizes(I)[5], sizes(I)[6]
    pb = ivec(I, P_B)
    e = frames(I, Q)
    r, sp, ev = points(I, Z, Q, V, e)
    rv = point_velocities(I, V, e, sp, ev)
    W = Fg + e[:, pb] * Fb
    P = np.zeros(Q.shape[0])
    for k in range(pb.size):
        P += (np.conj(W[:, k]) * rv[:, k]).real
    pa, pbs = ivec(I, S_PA), ivec(I, S_PB)
    gp = zvec(I, Z, S_G)
    cd = rvec(I, R, S_C)
    for i in range(ns):
        d = r[:, pa[i]] - _end(r, pbs[i], gp[i])
        dv = rv[:, pa[i]] - _end(rv, pbs[i], 0j)
        l = np.abs(d)
        e_ = d / np.where(l > 0, l, 1.0)
        ldot = np.where(l > 0, (np.conj(e_) * dv).real, 0.0)
        P -= cd[i] * ldot * ldot
    ia, ib = ivec(I, T_A), ivec(I, T_B)
    ct = rvec(I, R, T_C)
    for i in range(nt):
        w = V[:, ia[i]]
        if ib[i] >= 0:
            w = w - V[:, ib[i]]
        P -= ct[i] * w * w
    return P


def damping_power(I, R, V):
    """Power of the bodies' elastic damping, -v_f.D v_f summed, (T,) [W] (<= 0)."""
    qs, ms = ivec(I, B_QS), ivec(I, B_M)
    P = np.zeros(V.shape[0])
    for b in range(qs.size):
        m = ms[b]
        if m:
            vf = _cols(V, qs[b] + 3, m)
            P -= ((vf @ body_matrix(I, R, M_D, b)) * vf).sum(axis=1)
    return P


# the functions compiled by flexdae.dae.compiled (all of the above but the constants)
FUNCTIONS = (
    "ivec rvec zvec sizes _end _end_rows body_matrix _cols frames point_E points point_jacobians point_quad "
    "point_velocities point_djv generalized add_point_hessian primitives primitive_rates "
    "primitive_jacobian L_times L_times_matrix L_transpose_times add_coordinate_forces "
    "body_mass body_forces body_jacobians strain_energy vk_data element_dofs vk_slopes "
    "vk_element vk_element_tangent vk_forces vk_tangent spring_forces add_spring_jacobians "
    "torsion_forces add_torsion_jacobians potential dynamics constraint_jacobian residual "
    "jacobian outputs nonconservative_power damping_power"
).split()
