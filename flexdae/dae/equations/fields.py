"""The packed arrays' fields and how the equations read them.

A model's constants arrive in three flat arrays ``I`` (int), ``R`` (float)
and ``Z`` (complex) packed by ``flexdae.dae.arrays``: field k of the table at
the head of ``I`` (I[1 + 2k] its offset, I[2 + 2k] its size) is read with
``ivec``, ``rvec``, ``zvec``. The field numbers are the names below, numbered
in the order they are listed (the one place that orders them).
"""

from __future__ import annotations

N_FIELDS = 50
(
    HEAD,  # ints: nq, nc, nb, npt, ncrd, nspring, ntorsion, nvk
    B_QS,  # ints (nb): first coordinate of each body in q
    B_M,  # ints (nb): elastic coordinates per body
    B_FOFF,  # ints (nb): offset of the body's per-coordinate vectors (C, c_sq, b0)
    B_MOFF,  # ints (nb): offset of the body's nonzeros in M_COL, M_G, M_MFF, M_K, M_D
    B_MASS,  # reals (nb) [kg]
    B_J0,  # reals (nb) [kg m^2]
    B_C0,  # complex (nb) [kg m]
    F_C,  # complex (m_tot) [kg m]
    F_CSQ,  # reals (m_tot)
    F_B0,  # reals (m_tot)
    M_G,  # reals (sum nnz): G of each body on its pattern (``body_pattern``)
    M_MFF,  # reals (sum nnz): M_ff
    M_K,  # reals (sum nnz): K
    M_D,  # reals (sum nnz): D
    P_B,  # ints (npt): body of each point
    P_S0,  # complex (npt) [m]
    P_EOFF,  # ints (npt): offset of the point's E row in P_E
    P_E,  # complex (sum of the points' bodies' m)
    L_D,  # reals (nc x nprim): L; columns 2k, 2k+1: x, y of point k; 2 npt + j: coordinate j
    C_C,  # reals (nc): the constants c
    CRD,  # ints (ncrd): q index of each coordinate primitive
    S_PA,  # ints (nspring): point a of each spring
    S_PB,  # ints (nspring): point b, or -1 for the ground
    S_G,  # complex (nspring): ground point [m]
    S_K,  # reals (nspring) [N/m]
    S_C,  # reals (nspring) [N s/m]
    S_L0,  # reals (nspring) [m]
    T_A,  # ints (ntorsion): q index of theta_a
    T_B,  # ints (ntorsion): q index of theta_b, or -1 for the ground
    T_K,  # reals (ntorsion) [N m/rad]
    T_C,  # reals (ntorsion) [N m s/rad]
    T_A0,  # reals (ntorsion) [rad]
    V_BODY,  # ints (nvk): body of each nonlinear beam energy (von Karman or exact)
    V_NE,  # ints (nvk): elements
    V_POINTWISE,  # ints (nvk): 1 membrane strain point by point, 0 its element mean
    V_POFF,  # ints (nvk): offset of Psi (ndof x m, row-major) in V_PSI
    V_EALE,  # reals (nvk): EA times the element length [N m]
    V_BU,  # reals (nvk * ng * 6): u' per unit element DOF at the Gauss points [1/m]
    V_BV,  # reals (nvk * ng * 6): v' per unit element DOF [-, 1/m]
    V_GW,  # reals (ng): Gauss weights on [0, 1]
    V_PSI,  # reals: the bodies' bases
    V_KIND,  # ints (nvk): VON_KARMAN or EXACT
    V_LE,  # reals (nvk): element length [m]
    V_KE,  # reals (nvk * 36): the linear element stiffness (u1 v1 r1 u2 v2 r2)
    F_MASSLESS,  # ints (m_tot): 1 for an elastic coordinate without inertia (``massless_rows``)
    M_PTR,  # ints (sum (m + 1)): each body's CSR row pointer (body b's at B_FOFF[b] + b)
    V_SEL,  # ints (sum of the energies' ndof): row map of each basis (``basis_selection``)
    M_COL,  # ints (sum nnz): the column of each nonzero of the bodies' patterns
    F_QS,  # ints (m_tot): 1 for a quasi-static elastic coordinate (``inertia.inertial_columns``)
) = range(N_FIELDS)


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


def body_pattern(I, b):
    """Body b's sparsity pattern of G, M_ff, K, D (and of its nonlinear elastic
    tangent), compressed rows: the row pointer (m + 1,) and the columns (nnz,), sorted
    within each row. A modal body's pattern is full (m x m), a nodal body's holds its
    element couplings: its products cost O(nnz), linear in the mesh."""
    m = ivec(I, B_M)[b]
    f0 = ivec(I, B_FOFF)[b]
    ptr = ivec(I, M_PTR)[f0 + b : f0 + b + m + 1]
    o = ivec(I, B_MOFF)[b]
    return ptr, ivec(I, M_COL)[o : o + ptr[m]]


def body_values(I, R, field, b):
    """Body b's values of ``field`` (M_G, M_MFF, M_K, M_D) on its pattern, (nnz,)."""
    m = ivec(I, B_M)[b]
    f0 = ivec(I, B_FOFF)[b]
    nnz = ivec(I, M_PTR)[f0 + b + m]
    o = ivec(I, B_MOFF)[b]
    return rvec(I, R, field)[o : o + nnz]


def point_E(I, Z, k):
    """E_k as a complex row over its body's elastic coordinates, (m,)."""
    m = ivec(I, B_M)[ivec(I, P_B)[k]]
    o = ivec(I, P_EOFF)[k]
    return zvec(I, Z, P_E)[o : o + m]
