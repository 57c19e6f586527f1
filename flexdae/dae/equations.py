"""The equations of motion, written once: every term of the residual, of its
Jacobian and of the post-processed quantities.

This module is the single source of flexdae's dynamics, written as plain
loops over states, bodies, coordinates and points (the ``@njit``-optional
pattern): ``flexdae.dae.compiled`` executes this same file a second time into
a module whose functions numba compiles (the ``"numba"`` backend, a few
microseconds per residual); without numba the loops run as they are (the
``"python"`` backend: the same numbers, ~100 times slower). Nothing else in
flexdae evaluates the equations; ``tests/oracle.py`` keeps an independent
body-by-body version as a test oracle.

Data. The model's constants arrive packed in three flat arrays ``I`` (int),
``R`` (float) and ``Z`` (complex) made by ``flexdae.dae.arrays``; field k of
the table at the head of ``I`` is read with ``ivec``, ``rvec``, ``zvec`` (the
field numbers are the constants below). One state is q, v, a (nq,)
(coordinates, velocities, accelerations in the order of ``StateLayout``: per
body x, y, theta, then its elastic coordinates); the entry points
``residual``, ``outputs`` and ``powers`` take batches (T, ...) and loop over
them (the IDA residual is a batch of one), ``jacobian`` one state.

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

f_nl is the nonlinear elastic force beyond K q_f of the body's beam theory
(``nl_*``: von Karman ``vk_element`` or geometrically exact ``cr_element``).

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

Elastic coordinates without inertia (the lumped-mass nodal rotations kept as
coordinates) have a zero row of M: their dynamic row is the static
f_j(q) = 0, and their kinematic row is its rate (K_t v)_j = 0 instead of
q_j' - v_j (``massless_rows``), so that q_j and v_j are index-1 algebraic.
"""

from __future__ import annotations

import numpy as np

# -- field numbers of the packed arrays (flexdae.dae.arrays packs them) ---------------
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
M_G = 11  # reals (sum m^2): G of each body, row-major
M_MFF = 12  # reals (sum m^2): M_ff
M_K = 13  # reals (sum m^2): K
M_D = 14  # reals (sum m^2): D
P_B = 15  # ints (npt): body of each point
P_S0 = 16  # complex (npt) [m]
P_EOFF = 17  # ints (npt): offset of the point's E row in P_E
P_E = 18  # complex (sum of the points' bodies' m)
L_D = 19  # reals (nc x nprim): L; columns 2k, 2k+1: x, y of point k; 2 npt + j: coordinate j
C_C = 20  # reals (nc): the constants c
CRD = 21  # ints (ncrd): q index of each coordinate primitive
S_PA = 22  # ints (nspring): point a of each spring
S_PB = 23  # ints (nspring): point b, or -1 for the ground
S_G = 24  # complex (nspring): ground point [m]
S_K = 25  # reals (nspring) [N/m]
S_C = 26  # reals (nspring) [N s/m]
S_L0 = 27  # reals (nspring) [m]
T_A = 28  # ints (ntorsion): q index of theta_a
T_B = 29  # ints (ntorsion): q index of theta_b, or -1 for the ground
T_K = 30  # reals (ntorsion) [N m/rad]
T_C = 31  # reals (ntorsion) [N m s/rad]
T_A0 = 32  # reals (ntorsion) [rad]
V_BODY = 33  # ints (nvk): body of each nonlinear beam energy (von Karman or exact)
V_NE = 34  # ints (nvk): elements
V_POINTWISE = 35  # ints (nvk): 1 membrane strain point by point, 0 its element mean
V_POFF = 36  # ints (nvk): offset of Psi (ndof x m, row-major) in V_PSI
V_EALE = 37  # reals (nvk): EA times the element length [N m]
V_BU = 38  # reals (nvk * ng * 6): u' per unit element DOF at the Gauss points [1/m]
V_BV = 39  # reals (nvk * ng * 6): v' per unit element DOF [-, 1/m]
V_GW = 40  # reals (ng): Gauss weights on [0, 1]
V_PSI = 41  # reals: the bodies' bases
V_KIND = 42  # ints (nvk): VON_KARMAN or EXACT
V_LE = 43  # reals (nvk): element length [m]
V_KE = 44  # reals (nvk * 36): the linear element stiffness (u1 v1 r1 u2 v2 r2)
F_MASSLESS = 45  # ints (m_tot): 1 for an elastic coordinate without inertia (``massless_rows``)
B_BW = 46  # ints (nb): half-bandwidth of the body's G, M_ff, K, D (m - 1: dense; ``band``)
V_SEL = 47  # ints (sum of the energies' ndof): row map of each basis (``basis_selection``)
N_FIELDS = 48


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


def point_E(I, Z, k):
    """E_k as a complex row over its body's elastic coordinates, (m,)."""
    m = ivec(I, B_M)[ivec(I, P_B)[k]]
    o = ivec(I, P_EOFF)[k]
    return zvec(I, Z, P_E)[o : o + m]


def band(i, m, bw):
    """The columns j of row i that a matrix of half-bandwidth bw can hold: range(lo, hi).

    A body's G, M_ff, K and D (field B_BW) are banded for nodal coordinates (the
    element couplings: bw = 5 for u, v, r per node) and dense for modes (bw = m - 1,
    the same loops): their products cost O(m bw), so a nodal body's residual grows
    linearly with its mesh."""
    lo = i - bw
    hi = i + bw + 1
    return max(lo, 0), min(hi, m)


def band_matvec(A, x, bw, transpose=False):
    """A x (or A^T x) for a square A (m, m) of half-bandwidth bw."""
    m = x.size
    out = np.zeros(m)
    for i in range(m):
        lo, hi = band(i, m, bw)
        acc = 0.0
        for j in range(lo, hi):
            acc += (A[j, i] if transpose else A[i, j]) * x[j]
        out[i] = acc
    return out


def matvec(A, x):
    """A x for a small dense A (n, m) and x (m,), as a loop (compiled, it beats a BLAS
    call on the matrices of a model's bodies and constraints)."""
    m = x.size
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(m):
            acc += A[i, j] * x[j]
        out[i] = acc
    return out


# -- kinematics of one state ----------------------------------------------------------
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
    """H += d(J_p^T W)/dq for fixed point forces W (npt,): theta-theta -A s . W,
    theta-elastic and elastic-theta B E . W (symmetric)."""
    pb, qs, ms = ivec(I, P_B), ivec(I, B_QS), ivec(I, B_M)
    for k in range(pb.size):
        b = pb[k]
        s, m = qs[b], ms[b]
        H[s + 2, s + 2] -= (np.conj(sp[k]) * W[k]).real
        if m:
            E = point_E(I, Z, k)
            g = -1j * np.conj(e[b]) * W[k]  # B^T W
            for j in range(m):
                x = (g * np.conj(E[j])).real
                H[s + 2, s + 3 + j] += x
                H[s + 3 + j, s + 2] += x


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


# -- constraints: Phi = L p - c - f(t) --------------------------------------------------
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


# -- bodies -------------------------------------------------------------------------
def body_mass_terms(I, R, Z, q, b):
    """The entries of body b's block of M(q): M_Rt = B sbar (complex: x, y rows), M_tt,
    M_Rf = A C (m,) complex and M_tf = b0 + G q_f (m,); M_RR = m I and M_ff are constant."""
    s, m, f0 = ivec(I, B_QS)[b], ivec(I, B_M)[b], ivec(I, B_FOFF)[b]
    bw = ivec(I, B_BW)[b]
    Call, csq_all, b0_all = zvec(I, Z, F_C), rvec(I, R, F_CSQ), rvec(I, R, F_B0)
    th = q[s + 2]
    eb = np.cos(th) + 1j * np.sin(th)
    qf = q[s + 3 : s + 3 + m]
    sbar = zvec(I, Z, B_C0)[b]
    Mtt = rvec(I, R, B_J0)[b]
    Mq = band_matvec(body_matrix(I, R, M_MFF, b), qf, bw)
    Gq = band_matvec(body_matrix(I, R, M_G, b), qf, bw)
    AC = np.empty(m, dtype=np.complex128)
    btf = np.empty(m)
    for j in range(m):
        sbar += Call[f0 + j] * qf[j]
        Mtt += (2 * csq_all[f0 + j] + Mq[j]) * qf[j]
        AC[j] = eb * Call[f0 + j]
        btf[j] = b0_all[f0 + j] + Gq[j]
    return 1j * eb * sbar, Mtt, AC, btf


def body_mass(I, R, Z, q):
    """M(q), (nq, nq), block diagonal by body (``body_mass_terms``)."""
    nq = sizes(I)[0]
    qs, ms, bws = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_BW)
    mass = rvec(I, R, B_MASS)
    M = np.zeros((nq, nq))
    for b in range(qs.size):
        s, m = qs[b], ms[b]
        Bs, Mtt, AC, btf = body_mass_terms(I, R, Z, q, b)
        Mff = body_matrix(I, R, M_MFF, b)
        for j in range(m):
            M[s, s + 3 + j] = M[s + 3 + j, s] = AC[j].real
            M[s + 1, s + 3 + j] = M[s + 3 + j, s + 1] = AC[j].imag
            M[s + 2, s + 3 + j] = M[s + 3 + j, s + 2] = btf[j]
            lo, hi = band(j, m, bws[b])
            for i in range(lo, hi):
                M[s + 3 + i, s + 3 + j] = Mff[i, j]
        M[s, s] = M[s + 1, s + 1] = mass[b]
        M[s, s + 2] = M[s + 2, s] = Bs.real
        M[s + 1, s + 2] = M[s + 2, s + 1] = Bs.imag
        M[s + 2, s + 2] = Mtt
    return M


def mass_times(I, R, Z, q, a):
    """M(q) a, (nq,), without forming M (``body_mass_terms``; O(m bw) per body)."""
    qs, ms, bws = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_BW)
    mass = rvec(I, R, B_MASS)
    out = np.zeros(sizes(I)[0])
    for b in range(qs.size):
        s, m = qs[b], ms[b]
        Bs, Mtt, AC, btf = body_mass_terms(I, R, Z, q, b)
        af = a[s + 3 : s + 3 + m]
        Ma = band_matvec(body_matrix(I, R, M_MFF, b), af, bws[b])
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
    """Q_v + Q_e of every body: quadratic velocity, elastic and damping forces, (nq,)."""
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
        bw = ivec(I, B_BW)[b]
        Mq = band_matvec(body_matrix(I, R, M_MFF, b), qf, bw)
        Gv = band_matvec(body_matrix(I, R, M_G, b), vf, bw)
        Kq = band_matvec(body_matrix(I, R, M_K, b), qf, bw)
        Dv = band_matvec(body_matrix(I, R, M_D, b), vf, bw)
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
    for i in range(sizes(I)[7]):
        b = ivec(I, V_BODY)[i]
        s, m = qs[b], ms[b]
        energy, fnl = nl_force(I, R, i, q[s + 3 : s + 3 + m])
        for j in range(m):
            F[s + 3 + j] -= fnl[j]
    return F


def body_jacobians(I, R, Z, q, v, a):
    """d(M a - Q_v - Q_e)/dq and d(-Q_v - Q_e)/dv of every body, each (nq, nq)."""
    nq = sizes(I)[0]
    qs, ms, foff = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_FOFF)
    c0 = zvec(I, Z, B_C0)
    Call, csq_all = zvec(I, Z, F_C), rvec(I, R, F_CSQ)
    Jx = np.zeros((nq, nq))
    Jv = np.zeros((nq, nq))
    for b in range(qs.size):
        s, m, f0 = qs[b], ms[b], foff[b]
        th, w = q[s + 2], v[s + 2]
        eb = np.cos(th) + 1j * np.sin(th)
        aR = a[s] + 1j * a[s + 1]
        al = a[s + 2]
        qf, vf, af = q[s + 3 : s + 3 + m], v[s + 3 : s + 3 + m], a[s + 3 : s + 3 + m]
        Mff, G = body_matrix(I, R, M_MFF, b), body_matrix(I, R, M_G, b)
        K, D = body_matrix(I, R, M_K, b), body_matrix(I, R, M_D, b)
        bw = ivec(I, B_BW)[b]
        Mq, Mv = band_matvec(Mff, qf, bw), band_matvec(Mff, vf, bw)
        Gv = band_matvec(G, vf, bw)
        GTa = band_matvec(G, af, bw, True)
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
            Jx[s, s + 3 + j] = X.real
            Jx[s + 1, s + 3 + j] = X.imag
            X = 2j * w * eC
            Jv[s, s + 3 + j] = X.real
            Jv[s + 1, s + 3 + j] = X.imag
            hC = (np.conj(Cj) * h).real
            Jx[s + 2, s + 3 + j] = hC + 2 * csq * al + GTa[j] + 2 * w * Mv[j]
            Jx[s + 3 + j, s + 2] = hC
            Jv[s + 2, s + 3 + j] = 2 * w * csq
            Jv[s + 3 + j, s + 2] = -2 * w * csq + 2 * Gv[j]
            lo, hi = band(j, m, bw)
            for i in range(lo, hi):
                Jx[s + 3 + j, s + 3 + i] = al * G[j, i] - w * w * Mff[j, i] + K[j, i]
                Jv[s + 3 + j, s + 3 + i] = 2 * w * G[j, i] + D[j, i]
        As = eb * sbar
        Bs = 1j * As
        X = -As * al + 1j * eb * Caf - Bs * w * w - 2 * w * eb * Cvf
        Jx[s, s + 2] = X.real
        Jx[s + 1, s + 2] = X.imag
        X = -2 * w * As + 2j * eb * Cvf
        Jv[s, s + 2] = X.real
        Jv[s + 1, s + 2] = X.imag
        Jx[s + 2, s + 2] = -(np.conj(As) * aR).real
        Jv[s + 2, s + 2] = 2 * csv
    for i in range(sizes(I)[7]):
        b = ivec(I, V_BODY)[i]
        s, m = qs[b], ms[b]
        Kt = nl_tangent(I, R, i, q[s + 3 : s + 3 + m])
        for j in range(m):
            for k in range(m):
                Jx[s + 3 + j, s + 3 + k] += Kt[j, k]
    return Jx, Jv


def strain_energy(I, R, q):
    """Elastic energy of every body, 1/2 q_f.K q_f + the nonlinear part [J]."""
    qs, ms = ivec(I, B_QS), ivec(I, B_M)
    U = 0.0
    for b in range(qs.size):
        s, m = qs[b], ms[b]
        qf = q[s + 3 : s + 3 + m]
        Kq = band_matvec(body_matrix(I, R, M_K, b), qf, ivec(I, B_BW)[b])
        for j in range(m):
            U += 0.5 * Kq[j] * qf[j]
    for i in range(sizes(I)[7]):
        b = ivec(I, V_BODY)[i]
        energy, f = nl_force(I, R, i, q[qs[b] + 3 : qs[b] + 3 + ms[b]])
        U += energy
    return U


# -- von Karman energy of one element ------------------------------------------------
def vk_element(de, pointwise, eale, bu, bv, gw):
    """Von Karman energy beyond the linear one of one element and its gradient.

    E_e = EA Le sum_g W_g (u' h + h^2 / 2) with h = v'^2 / 2 at each Gauss point
    (``pointwise``) or h its element mean sum_g W_g v'_g^2 / 2 (default: reduced
    integration of the membrane strain, no membrane locking; ``modes.stiffening``).

    Parameters
    ----------
    de : (6,) element DOFs u, v, r of both nodes

    Returns
    -------
    energy [J], f (6,) d energy / d de [N, N m]
    """
    ng = gw.size
    f = np.zeros(6)
    a = matvec(bu, de)  # u' at the Gauss points (constant in the element)
    c = matvec(bv, de)  # v'
    if pointwise:
        energy = 0.0
        for g in range(ng):
            wg = eale * gw[g]
            h = 0.5 * c[g] * c[g]
            energy += wg * (a[g] * h + 0.5 * h * h)
            for j in range(6):
                f[j] += wg * (h * bu[g, j] + (a[g] + h) * c[g] * bv[g, j])
        return energy, f
    hb = 0.0
    ab = 0.0
    for g in range(ng):
        hb += gw[g] * 0.5 * c[g] * c[g]
        ab += gw[g] * a[g]
    for j in range(6):
        abd = 0.0
        mj = 0.0
        for g in range(ng):
            abd += gw[g] * bu[g, j]
            mj += gw[g] * c[g] * bv[g, j]
        f[j] = eale * (hb * abd + (ab + hb) * mj)
    return eale * (ab * hb + 0.5 * hb * hb), f


def vk_element_tangent(de, pointwise, eale, bu, bv, gw):
    """d f / d de of ``vk_element``, (6, 6), symmetric."""
    ng = gw.size
    k = np.zeros((6, 6))
    a = matvec(bu, de)
    c = matvec(bv, de)
    if pointwise:
        for g in range(ng):
            wg = eale * gw[g]
            h = 0.5 * c[g] * c[g]
            for i in range(6):
                for j in range(6):
                    k[i, j] += wg * (
                        c[g] * (bu[g, i] * bv[g, j] + bv[g, i] * bu[g, j])
                        + (a[g] + 3 * h) * bv[g, i] * bv[g, j]
                    )
        return k
    hb = 0.0
    ab = 0.0
    abd = np.zeros(6)
    mv = np.zeros(6)
    for g in range(ng):
        hb += gw[g] * 0.5 * c[g] * c[g]
        ab += gw[g] * a[g]
        for j in range(6):
            abd[j] += gw[g] * bu[g, j]
            mv[j] += gw[g] * c[g] * bv[g, j]
    for i in range(6):
        for j in range(6):
            bvv = 0.0
            for g in range(ng):
                bvv += gw[g] * bv[g, i] * bv[g, j]
            k[i, j] = eale * (abd[i] * mv[j] + mv[i] * abd[j] + mv[i] * mv[j] + (ab + hb) * bvv)
    return k


# -- nonlinear elastic energies of beam bodies on their bases ----------------------------
# The energy of a beam body beyond 1/2 q_f.K q_f (field V_KIND): von Karman's
# moderate-rotation strain, or the geometrically exact (co-rotational) one.
VON_KARMAN = 0
EXACT = 1


def nl_data(I, R, i):
    """Basis Psi (ndof, m) and its row map sel (ndof,) (``basis_selection``), element
    count and the element data ``ed`` of nonlinear energy i: (kind, pointwise flag,
    EA Le, bu and bv (ng, 6), Gauss weights (ng,), element length Le, linear element
    stiffness ke (6, 6))."""
    b = ivec(I, V_BODY)[i]
    m = ivec(I, B_M)[b]
    nes = ivec(I, V_NE)
    ne = nes[i]
    so = 0
    for k in range(i):
        so += 3 * nes[k] + 3
    sel = ivec(I, V_SEL)[so : so + 3 * ne + 3]
    gw = rvec(I, R, V_GW)
    ng = gw.size
    o = ivec(I, V_POFF)[i]
    Psi = rvec(I, R, V_PSI)[o : o + (3 * ne + 3) * m].reshape((3 * ne + 3, m))
    bu = rvec(I, R, V_BU)[i * ng * 6 : (i + 1) * ng * 6].reshape((ng, 6))
    bv = rvec(I, R, V_BV)[i * ng * 6 : (i + 1) * ng * 6].reshape((ng, 6))
    ke = rvec(I, R, V_KE)[36 * i : 36 * i + 36].reshape((6, 6))
    kind, pointwise = ivec(I, V_KIND)[i], ivec(I, V_POINTWISE)[i]
    ed = (kind, pointwise, rvec(I, R, V_EALE)[i], bu, bv, gw, rvec(I, R, V_LE)[i], ke)
    return Psi, sel, ne, ed


# A basis is applied through its row map: for nodal coordinates each row of Psi is a
# unit row or zero, and d = Psi q_f, f = Psi^T f_d, Psi^T K_d Psi become gathers and
# scatters (O(ndof) instead of O(ndof m)); a modal basis (sel = -2 throughout) is
# applied as the dense matrix it is.
DENSE_BASIS = -2


def basis_selection(Psi):
    """Row map of a basis Psi (ndof, m): sel[k] = j if row k is the unit row e_j, -1
    if it is zero (a held DOF); all DENSE_BASIS if some row is neither."""
    ndof, m = Psi.shape
    sel = np.full(ndof, -1, dtype=np.int64)
    for k in range(ndof):
        for j in range(m):
            x = Psi[k, j]
            if x == 0.0:
                continue
            if x != 1.0 or sel[k] != -1:
                return np.full(ndof, DENSE_BASIS, dtype=np.int64)
            sel[k] = j
    return sel


def expand(Psi, sel, qf):
    """d = Psi q_f, (ndof,)."""
    if sel.size > 0 and sel[0] == DENSE_BASIS:
        return Psi @ np.ascontiguousarray(qf)
    d = np.zeros(sel.size)
    for k in range(sel.size):
        if sel[k] >= 0:
            d[k] = qf[sel[k]]
    return d


def project(Psi, sel, fd):
    """Psi^T f_d, (m,)."""
    if sel.size > 0 and sel[0] == DENSE_BASIS:
        return Psi.T @ fd
    f = np.zeros(Psi.shape[1])
    for k in range(sel.size):
        if sel[k] >= 0:
            f[sel[k]] += fd[k]
    return f


def add_projected(out, Psi, sel, el, ke):
    """out (m, m) += Psi_e^T ke Psi_e, Psi_e (6, m) the rows of element el's DOFs."""
    r0 = 3 * el
    if sel.size > 0 and sel[0] == DENSE_BASIS:
        m = Psi.shape[1]
        KP = np.zeros((6, m))
        for r in range(6):
            for c in range(6):
                for j in range(m):
                    KP[r, j] += ke[r, c] * Psi[r0 + c, j]
        for r in range(6):
            for i in range(m):
                x = Psi[r0 + r, i]
                if x != 0.0:
                    for j in range(m):
                        out[i, j] += x * KP[r, j]
        return
    for r in range(6):
        i = sel[r0 + r]
        if i < 0:
            continue
        for c in range(6):
            j = sel[r0 + c]
            if j >= 0:
                out[i, j] += ke[r, c]


def cr_local(de, le):
    """Chord and local deformations of a co-rotational element.

    de (6,): u, v, r of both nodes in the body frame, the element lying from
    (x1, 0) to (x1 + le, 0) undeformed. Returns the chord length l, its
    direction cos, sin (c, s), the elongation ul = l - le (as (l^2 - le^2) /
    (l + le), free of cancellation at small strain) and the sections' rotations
    relative to the chord t1, t2 (wrapped to (-pi, pi]: a node may turn any
    number of times, its element's bending stays below half a turn)."""
    du = de[3] - de[0]
    dy = de[4] - de[1]
    dx = le + du
    ln = np.sqrt(dx * dx + dy * dy)
    c = dx / ln
    s = dy / ln
    ul = ((2 * le + du) * du + dy * dy) / (ln + le)
    t1 = np.arctan2(np.sin(de[2]) * c - np.cos(de[2]) * s, np.cos(de[2]) * c + np.sin(de[2]) * s)
    t2 = np.arctan2(np.sin(de[5]) * c - np.cos(de[5]) * s, np.cos(de[5]) * c + np.sin(de[5]) * s)
    return ln, c, s, ul, t1, t2


def cr_element(de, le, ke, tangent):
    """Geometrically exact energy beyond the linear one of one element, its gradient and
    its Hessian.

    Co-rotational Euler-Bernoulli element (Crisfield, *Non-linear Finite Element
    Analysis of Solids and Structures*, vol. 1, 1991, sec. 7.2-7.4; Battini &
    Pacoste 2002): the element's rigid motion is removed exactly by its chord,
    and a shallow-arch element acts on what is left: with the section rotations
    t1, t2 relative to the chord and the local cubic deflection they define, the
    membrane strain is the element mean

        eps = ul / le + (2 t1^2 - t1 t2 + 2 t2^2) / 30      (= ul/le + mean w'^2/2)
        U = EA le eps^2 / 2 + EI/le (2 t1^2 + 2 t1 t2 + 2 t2^2),

    valid for displacements and rotations of any size with small strains; the
    t^2 term carries the axial force's stiffening of bending inside the element
    (without it, the plain linear local element, the slider-crank's rod on 8
    elements was 2.0 % off a converged solution instead of 0.x %; measured
    2026-12-16) and is the element mean, which does not lock. With the local
    forces N = EA eps, M1 = dU/dt1, M2 = dU/dt2, r = dl/dde = (-c, -s, 0, c, s, 0)
    and z = (s, -c, 0, -s, c, 0) (l dbeta/dde), b_k = e_{3k} - z / l (dt_k/dde):

        f = N r + M1 b1 + M2 b2
        K = B^T k_l B + N z z^T / l + (M1 + M2) (r z^T + z r^T) / l^2

    k_l the local Hessian in (ul, t1, t2). ke is the linear element's stiffness
    (EA/le = ke[0, 0], 4 EI/le = ke[2, 2], 2 EI/le = ke[2, 5]); returned are U -
    de.ke.de/2, f - ke de and K - ke (the linear part is the body's K). Returns
    energy, f (6,), K (6, 6) (with ``tangent``; else K is empty (0, 0): the residual
    needs no Hessian, and skipping it halves the element's cost)."""
    ka, kb, kc = ke[0, 0], ke[2, 2], ke[2, 5]
    ln, c, s, ul, t1, t2 = cr_local(de, le)
    ea_le = ka * le * le  # EA le
    g1 = (4 * t1 - t2) / 30  # d eps / d t1
    g2 = (4 * t2 - t1) / 30
    eps = ul / le + (2 * t1 * t1 - t1 * t2 + 2 * t2 * t2) / 30
    N = ka * le * eps  # EA eps
    M1 = kb * t1 + kc * t2 + N * le * g1
    M2 = kc * t1 + kb * t2 + N * le * g2
    r = np.array([-c, -s, 0.0, c, s, 0.0])
    z = np.array([s, -c, 0.0, -s, c, 0.0])
    B = np.empty((3, 6))
    for j in range(6):
        B[0, j] = r[j]
        B[1, j] = -z[j] / ln
        B[2, j] = -z[j] / ln
    B[1, 2] += 1.0
    B[2, 5] += 1.0
    kde = matvec(ke, de)
    energy = 0.5 * ea_le * eps * eps + 0.5 * kb * (t1 * t1 + t2 * t2) + kc * t1 * t2
    for j in range(6):
        energy -= 0.5 * de[j] * kde[j]
    f = N * B[0] + M1 * B[1] + M2 * B[2] - kde
    if not tangent:
        return energy, f, np.empty((0, 0))
    # local Hessian in (ul, t1, t2)
    kl = np.empty((3, 3))
    kl[0, 0] = ka
    kl[0, 1] = kl[1, 0] = ka * le * g1
    kl[0, 2] = kl[2, 0] = ka * le * g2
    kl[1, 1] = kb + ea_le * g1 * g1 + N * le * 4 / 30
    kl[2, 2] = kb + ea_le * g2 * g2 + N * le * 4 / 30
    kl[1, 2] = kl[2, 1] = kc + ea_le * g1 * g2 - N * le / 30
    KB = kl @ B
    K = np.empty((6, 6))
    g = (M1 + M2) / (ln * ln)
    for i in range(6):
        for j in range(6):
            acc = 0.0
            for a in range(3):
                acc += B[a, i] * KB[a, j]
            K[i, j] = acc + N * z[i] * z[j] / ln + g * (r[i] * z[j] + z[i] * r[j]) - ke[i, j]
    return energy, f, K


def nl_element(de, ed):
    """Energy beyond the linear one and its gradient (6,) of one element (``ed`` from
    ``nl_data``): von Karman (``vk_element``) or exact (``cr_element``)."""
    kind, pointwise, eale, bu, bv, gw, le, ke = ed
    if kind == EXACT:
        energy, f, K = cr_element(de, le, ke, False)
        return energy, f
    return vk_element(de, pointwise, eale, bu, bv, gw)


def nl_element_tangent(de, ed):
    """d f / d de of ``nl_element``, (6, 6), symmetric."""
    kind, pointwise, eale, bu, bv, gw, le, ke = ed
    if kind == EXACT:
        return cr_element(de, le, ke, True)[2]
    return vk_element_tangent(de, pointwise, eale, bu, bv, gw)


def nl_projected(Psi, sel, ne, ed, qf):
    """Energy and force (m,) of a nonlinear beam energy on the basis Psi (ndof, m), row
    map sel, at the elastic coordinates qf (m,): evaluated element by element on the
    full mesh at d = Psi q_f and projected, f = Psi^T f_d (a Ritz projection)."""
    d = expand(Psi, sel, qf)
    fd = np.zeros(3 * ne + 3)
    energy = 0.0
    for el in range(ne):
        ee, fe = nl_element(d[3 * el : 3 * el + 6].copy(), ed)
        energy += ee
        for j in range(6):
            fd[3 * el + j] += fe[j]
    return energy, project(Psi, sel, fd)


def nl_projected_tangent(Psi, sel, ne, ed, qf):
    """d force / d q_f of ``nl_projected``, (m, m): Psi^T K_d Psi, element by element."""
    d = expand(Psi, sel, qf)
    Kt = np.zeros((Psi.shape[1], Psi.shape[1]))
    for el in range(ne):
        add_projected(Kt, Psi, sel, el, nl_element_tangent(d[3 * el : 3 * el + 6].copy(), ed))
    return Kt


RATE_STEP = 1e-5  # central-difference step of ``nl_projected_rate``, relative to Le


def nl_projected_rate(Psi, sel, ne, ed, qf, vf, derivative):
    """The rate K_t(q_f) v_f (m,) of the nonlinear force and (with ``derivative``, else
    zeros) its derivative d/dq_f (m, m), for the rows of coordinates without inertia
    (``massless_rows``).

    The derivative is the third derivative of the energy contracted with v_f;
    it is symmetric, so sum_j T_ijk w_j = d/de K_t(d + e w) at e = 0: per element
    one central difference of the element tangent along w_e = (Psi v_f)_e, with
    a step of ``RATE_STEP`` element lengths (translations / Le and rotations
    alike): relative error ~1e-10."""
    d = expand(Psi, sel, qf)
    w = expand(Psi, sel, vf)
    le = ed[6]
    m = Psi.shape[1]
    rate = np.zeros(3 * ne + 3)
    Dq = np.zeros((m, m) if derivative else (0, 0))
    De = np.empty((6, 6))
    for el in range(ne):
        de = d[3 * el : 3 * el + 6].copy()
        we = w[3 * el : 3 * el + 6].copy()
        ke = nl_element_tangent(de, ed)
        size = 0.0
        for j in range(6):
            rate[3 * el + j] += ke[j] @ we
            size = max(size, abs(we[j]) if j % 3 == 2 else abs(we[j]) / le)
        if size == 0.0 or not derivative:
            continue
        h = RATE_STEP / size
        kp = nl_element_tangent(de + h * we, ed)
        km = nl_element_tangent(de - h * we, ed)
        for r in range(6):
            for c in range(6):
                De[r, c] = (kp[r, c] - km[r, c]) / (2 * h)
        add_projected(Dq, Psi, sel, el, De)
    return project(Psi, sel, rate), Dq


def nl_force(I, R, i, qf):
    """Energy and force (m,) of the model's nonlinear energy i (``nl_projected``)."""
    Psi, sel, ne, ed = nl_data(I, R, i)
    return nl_projected(Psi, sel, ne, ed, qf)


def nl_tangent(I, R, i, qf):
    """d force / d q_f of the model's nonlinear energy i, (m, m)."""
    Psi, sel, ne, ed = nl_data(I, R, i)
    return nl_projected_tangent(Psi, sel, ne, ed, qf)


def massless_rows(I, R, q, v, out, jac):
    """The equations of the elastic coordinates without inertia (lumped-mass rotations
    kept as coordinates, field F_MASSLESS), at velocity level.

    Such a coordinate has a zero row and column of M, so its equation of motion is
    the static f_j(q) = 0 (the residual's dynamic row). Its kinematic row q_j' =
    v_j is replaced by the rate of that equation, (K_t(q) v)_j = 0: both q_j and
    v_j are then index-1 algebraic variables (q_j' appears nowhere), solved from
    nonsingular blocks of the tangent. ``out`` (nq,) receives the rows' values at
    those coordinates (the others untouched); with ``jac`` (a tuple of (nq, nq)
    arrays: d/dq, d/dv, e.g. views of the DAE Jacobian; empty for the residual)
    their derivatives, written in those rows over the body's columns."""
    qs, ms, foff = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_FOFF)
    ml = ivec(I, F_MASSLESS)
    nvk = sizes(I)[7]
    vb = ivec(I, V_BODY)
    Jq, Jv = jac
    for b in range(qs.size):
        s, m, f0 = qs[b], ms[b], foff[b]
        if m == 0:
            continue
        any_ml = False
        for j in range(m):
            if ml[f0 + j]:
                any_ml = True
        if not any_ml:
            continue
        qf, vf = q[s + 3 : s + 3 + m], v[s + 3 : s + 3 + m]
        K = body_matrix(I, R, M_K, b)
        rate = band_matvec(K, vf, ivec(I, B_BW)[b])
        derivative = Jq.shape[0] > 0  # the residual needs the rate only
        Kt = K.copy() if derivative else K
        Dq = np.zeros((m, m) if derivative else (0, 0))
        for i in range(nvk):
            if vb[i] == b:
                Psi, sel, ne, ed = nl_data(I, R, i)
                r_i, D_i = nl_projected_rate(Psi, sel, ne, ed, qf, vf, derivative)
                rate += r_i
                if derivative:
                    Kt += nl_projected_tangent(Psi, sel, ne, ed, qf)
                    Dq += D_i
        for j in range(m):
            if ml[f0 + j]:
                out[s + 3 + j] = rate[j]
                if derivative:
                    for k in range(m):
                        Jq[s + 3 + j, s + 3 + k] = Dq[j, k]
                        Jv[s + 3 + j, s + 3 + k] = Kt[j, k]


# -- applied forces -------------------------------------------------------------------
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
    """Hx += d(J_p^T W_s)/dq beyond the fixed-W Hessian (added by the caller), Hv +=
    d(J_p^T W_s)/dv, for the spring forces W_s (chain rule through l, l' and e)."""
    pa, pb = ivec(I, S_PA), ivec(I, S_PB)
    k, cd, l0 = rvec(I, R, S_K), rvec(I, R, S_C), rvec(I, R, S_L0)
    for i in range(sizes(I)[5]):
        d, dv, l = spring_geometry(I, Z, r, rv, i)
        if l == 0:
            continue
        Jd = point_jacobian_row(I, Z, nq, e, sp, pa[i])
        Dd = point_djv_row(I, Z, nq, v, e, sp, ev, pa[i])
        if pb[i] >= 0:
            Jd = Jd - point_jacobian_row(I, Z, nq, e, sp, pb[i])
            Dd = Dd - point_djv_row(I, Z, nq, v, e, sp, ev, pb[i])
        u = d / l
        F = k[i] * (l - l0[i]) + cd[i] * (np.conj(u) * dv).real
        dl = (np.conj(u) * Jd).real  # dl/dq = dl'/dv, (nq,)
        du = (Jd - u * dl) / l  # de/dq, complex (nq,)
        dld = (np.conj(du) * dv).real + (np.conj(u) * Dd).real  # dl'/dq
        # g = J_a^T W_a + J_b^T W_b = -J_d^T (F e): beyond the Hessian, -J_d^T d(F e)
        for c in range(nq):
            dq = u * (k[i] * dl[c] + cd[i] * dld[c]) + F * du[c]
            dvc = u * (cd[i] * dl[c])
            for row in range(nq):
                Hx[row, c] -= (np.conj(Jd[row]) * dq).real
                Hv[row, c] -= (np.conj(Jd[row]) * dvc).real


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
    """Hx += d(torsion forces)/dq, Hv += d/dv (constant)."""
    ia, ib = ivec(I, T_A), ivec(I, T_B)
    k, cd = rvec(I, R, T_K), rvec(I, R, T_C)
    for i in range(sizes(I)[6]):
        Hx[ia[i], ia[i]] -= k[i]
        Hv[ia[i], ia[i]] -= cd[i]
        if ib[i] >= 0:
            Hx[ib[i], ib[i]] -= k[i]
            Hv[ib[i], ib[i]] -= cd[i]
            Hx[ia[i], ib[i]] += k[i]
            Hx[ib[i], ia[i]] += k[i]
            Hv[ia[i], ib[i]] += cd[i]
            Hv[ib[i], ia[i]] += cd[i]


def potential(I, R, Z, q, r, Fpot):
    """Potential energy of the conservative applied forces [J]: constant global point
    forces and gravity (-F . r_P, their forces ``Fpot`` (npt,) complex) and the springs
    (1/2 k (l - l0)^2, 1/2 k theta^2)."""
    U = 0.0
    for k in range(Fpot.size):
        U -= (np.conj(Fpot[k]) * r[k]).real
    ks, l0 = rvec(I, R, S_K), rvec(I, R, S_L0)
    for i in range(sizes(I)[5]):
        d, dv, l = spring_geometry(I, Z, r, r, i)
        U += 0.5 * ks[i] * (l - l0[i]) ** 2
    ia, ib = ivec(I, T_A), ivec(I, T_B)
    kt, a0 = rvec(I, R, T_K), rvec(I, R, T_A0)
    for i in range(sizes(I)[6]):
        th = q[ia[i]] - a0[i]
        if ib[i] >= 0:
            th -= q[ib[i]]
        U += 0.5 * kt[i] * th * th
    return U


# -- one state: the assembled terms ---------------------------------------------------
def point_forces(I, R, Z, e, r, rv, Fg, Fb):
    """All applied point forces: global (Fg), body frame rotated (Fb), springs, (npt,)."""
    pb = ivec(I, P_B)
    W, tension = spring_forces(I, R, Z, r, rv)
    for k in range(pb.size):
        W[k] += Fg[k] + e[pb[k]] * Fb[k]
    return W, tension


def applied(I, R, Z, q, v, e, sp, r, rv, Fg, Fb):
    """Q(q, v, t): body forces, point loads, gravity, springs, torsion springs, (nq,)."""
    F = body_forces(I, R, Z, q, v)
    W, tension = point_forces(I, R, Z, e, r, rv, Fg, Fb)
    add_generalized(F, I, Z, e, sp, W)
    add_torsion_forces(F, I, R, q, v)
    return F


def residual(I, R, Z, Y, YP, f, df, Fg, Fb, ggl, out):
    """F(t, y, y') for states Y, YP (T, N) into out (T, N); f, df (T, nc) the
    prescribed motions f(t), f'(t) of the constraint rows; Fg, Fb (T, npt) the
    global and body-frame point forces."""
    nq, nc = sizes(I)[0], sizes(I)[1]
    cc = rvec(I, R, C_C)
    L = L_matrix(I, R)
    for t in range(Y.shape[0]):
        q, v = Y[t, :nq], Y[t, nq : 2 * nq]
        lam = Y[t, 2 * nq : 2 * nq + nc]
        e = frames(I, q)
        r, sp, ev, rv = points(I, Z, q, v, e)
        Ma = mass_times(I, R, Z, q, YP[t, nq : 2 * nq])
        F = applied(I, R, Z, q, v, e, sp, r, rv, Fg[t], Fb[t])
        g = np.zeros(nq)
        add_constraint_forces(g, I, R, Z, e, sp, lam)
        phi = matvec(L, primitives(I, q, r))
        for i in range(nq):
            out[t, i] = YP[t, i] - v[i]
            out[t, nq + i] = Ma[i] + g[i] - F[i]
        massless_rows(I, R, q, v, out[t], (np.zeros((0, 0)), np.zeros((0, 0))))
        for i in range(nc):
            out[t, 2 * nq + i] = phi[i] - cc[i] - f[t, i]
        if ggl:
            gm = np.zeros(nq)
            add_constraint_forces(gm, I, R, Z, e, sp, Y[t, 2 * nq + nc : 2 * nq + 2 * nc])
            pv = matvec(L, primitives(I, v, rv))
            for i in range(nq):
                out[t, i] += gm[i]
            for i in range(nc):
                out[t, 2 * nq + nc + i] = pv[i] - df[t, i]


def jacobian(I, R, Z, y, yp, cj, Fg, Fb, ggl, JJ):
    """dF/dy + cj dF/dy' at one state y, yp (N,) into JJ (N, N); Fg, Fb (npt,)."""
    nq, nc, npt = sizes(I)[0], sizes(I)[1], sizes(I)[3]
    q, v, a = y[:nq], y[nq : 2 * nq], yp[nq : 2 * nq]
    e = frames(I, q)
    r, sp, ev, rv = points(I, Z, q, v, e)
    Jx, Jv = body_jacobians(I, R, Z, q, v, a)  # d(M a - Q_body)/dq, d(-Q_body)/dv
    M = body_mass(I, R, Z, q)
    # applied forces: d(J^T W)/dq at fixed W; body-frame forces' dW/dtheta; springs
    # (their chain rule); torsion springs. Hq, Hv hold d(applied)/d.
    Hq = np.zeros((nq, nq))
    Hv = np.zeros((nq, nq))
    W, tension = point_forces(I, R, Z, e, r, rv, Fg, Fb)
    add_point_hessian(Hq, I, Z, e, sp, W)
    pb, qs = ivec(I, P_B), ivec(I, B_QS)
    for k in range(npt):
        if Fb[k] != 0:
            J = point_jacobian_row(I, Z, nq, e, sp, k)
            dW = 1j * e[pb[k]] * Fb[k]  # d(A F_b)/dtheta
            col = qs[pb[k]] + 2
            for row in range(nq):
                Hq[row, col] += (np.conj(J[row]) * dW).real
    add_spring_jacobians(Hq, Hv, I, R, Z, nq, v, e, sp, ev, r, rv)
    add_torsion_jacobians(Hq, Hv, I, R)
    Wl, wl = split_weights(I, R, y[2 * nq : 2 * nq + nc])
    add_point_hessian(Jx, I, Z, e, sp, Wl)  # d(Phi_q^T lam)/dq
    P = constraint_jacobian(I, R, Z, nq, e, sp)
    JJ[:, :] = 0.0
    for i in range(nq):
        JJ[i, i] = cj
        JJ[i, nq + i] = -1.0
        for j in range(nq):
            JJ[nq + i, j] = Jx[i, j] - Hq[i, j]
            JJ[nq + i, nq + j] = Jv[i, j] - Hv[i, j] + cj * M[i, j]
        for j in range(nc):
            JJ[nq + i, 2 * nq + j] = P[j, i]
            JJ[2 * nq + j, i] = P[j, i]
    # coordinates without inertia: their rows' derivatives replace those of q' = v (over
    # the body's columns; the rest of those kinematic rows is zero)
    massless_rows(I, R, q, v, np.zeros(nq), (JJ[:nq, :nq], JJ[:nq, nq : 2 * nq]))
    if ggl:
        Wm, wm = split_weights(I, R, y[2 * nq + nc : 2 * nq + 2 * nc])
        Hm = np.zeros((nq, nq))
        add_point_hessian(Hm, I, Z, e, sp, Wm)
        Dp = constraint_djv(I, R, Z, nq, v, e, sp, ev)
        for i in range(nq):
            for j in range(nq):
                JJ[i, j] += Hm[i, j]
            for j in range(nc):
                JJ[i, 2 * nq + nc + j] = P[j, i]
                JJ[2 * nq + nc + j, nq + i] = P[j, i]
                JJ[2 * nq + nc + j, i] = Dp[j, i]


def outputs(I, R, Z, Q, V, f, df, ddf, Fg, Fb, Fpot):
    """The quantities of the post-processing at states (Q, V) (T, nq).

    Returns M (T, nq, nq), Phi_q (T, nc, nq), the applied force Q (T, nq),
    gamma = f'' - L quad_p (T, nc), Phi (T, nc), Phi_q v + Phi_t (T, nc), the
    strain and potential energies (T,) and the spring tensions (T, ns)."""
    nq, nc, npt, ns = sizes(I)[0], sizes(I)[1], sizes(I)[3], sizes(I)[5]
    T = Q.shape[0]
    cc = rvec(I, R, C_C)
    L = L_matrix(I, R)
    pb, qs = ivec(I, P_B), ivec(I, B_QS)
    M = np.empty((T, nq, nq))
    P = np.empty((T, nc, nq))
    Fq = np.empty((T, nq))
    gamma = np.empty((T, nc))
    phi = np.empty((T, nc))
    pv = np.empty((T, nc))
    strain = np.empty(T)
    pot = np.empty(T)
    tension = np.empty((T, ns))
    quad = np.empty(npt, dtype=np.complex128)
    zero = np.zeros(nq)
    for t in range(T):
        q, v = Q[t], V[t]
        e = frames(I, q)
        r, sp, ev, rv = points(I, Z, q, v, e)
        M[t] = body_mass(I, R, Z, q)
        P[t] = constraint_jacobian(I, R, Z, nq, e, sp)
        Fq[t] = applied(I, R, Z, q, v, e, sp, r, rv, Fg[t], Fb[t])
        for k in range(npt):  # r'' = J_p q'' + quad: -w^2 A s + 2 w B E v_f
            w = v[qs[pb[k]] + 2]
            quad[k] = -(w * w) * sp[k] + 2j * w * e[pb[k]] * ev[k]
        gamma[t] = ddf[t] - matvec(L, primitives(I, zero, quad))
        phi[t] = matvec(L, primitives(I, q, r)) - cc - f[t]
        pv[t] = matvec(L, primitives(I, v, rv)) - df[t]
        strain[t] = strain_energy(I, R, q)
        pot[t] = potential(I, R, Z, q, r, Fpot)
        W, ten = spring_forces(I, R, Z, r, rv)
        tension[t] = ten
    return M, P, Fq, gamma, phi, pv, strain, pot, tension


def powers(I, R, Z, Q, V, Fg, Fb):
    """Power of the applied forces without a potential (time-dependent and body-frame
    point forces Fg, Fb (T, npt), spring and torsion dampers) and of the bodies'
    elastic damping -v_f.D v_f, each (T,) [W]."""
    ns = sizes(I)[5]
    pb, qs, ms = ivec(I, P_B), ivec(I, B_QS), ivec(I, B_M)
    cd = rvec(I, R, S_C)
    ia, ib = ivec(I, T_A), ivec(I, T_B)
    ct = rvec(I, R, T_C)
    T = Q.shape[0]
    p_applied = np.zeros(T)
    p_damping = np.zeros(T)
    for t in range(T):
        q, v = Q[t], V[t]
        e = frames(I, q)
        r, sp, ev, rv = points(I, Z, q, v, e)
        for k in range(pb.size):
            p_applied[t] += (np.conj(Fg[t, k] + e[pb[k]] * Fb[t, k]) * rv[k]).real
        for i in range(ns):
            d, dv, l = spring_geometry(I, Z, r, rv, i)
            if l > 0:
                ld = (np.conj(d / l) * dv).real
                p_applied[t] -= cd[i] * ld * ld
        for i in range(ia.size):
            w = v[ia[i]]
            if ib[i] >= 0:
                w -= v[ib[i]]
            p_applied[t] -= ct[i] * w * w
        for b in range(qs.size):
            vf = v[qs[b] + 3 : qs[b] + 3 + ms[b]]
            Dv = band_matvec(body_matrix(I, R, M_D, b), vf, ivec(I, B_BW)[b])
            for j in range(ms[b]):
                p_damping[t] -= Dv[j] * vf[j]
    return p_applied, p_damping
