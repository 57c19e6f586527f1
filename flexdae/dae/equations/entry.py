"""The entry points of the equations: the DAE residual, its Jacobian and the
post-processed quantities, assembled from the kernels of every part.

The DAE (``residual``; Gear, Gupta & Leimkuhler 1985 for GGL):

    q' - v (+ Phi_q^T mu)          = 0
    M(q) v' + Phi_q^T lam - Q      = 0
    Phi(q, t)                      = 0
    (GGL) Phi_q v + Phi_t          = 0

Joints, drivers and applied loads act through primitives (material points and
single coordinates, ``kinematics``): the generalized force of any set of point
weights W (complex, one per point) is J_p^T W. Multipliers, point loads,
gravity and springs are all point weights.

``residual``, ``outputs`` and ``powers`` take batches (T, ...) and loop over
them (the IDA residual is a batch of one), ``jacobian`` one state. These are
the functions ``flexdae.dae.system`` calls, and the ones numba compiles as
functions of their own (``flexdae.dae.compiled``).
"""

from __future__ import annotations

import numpy as np

from flexdae.dae.equations.beams import add_nl_forces, add_nl_tangents, nl_energy
from flexdae.dae.equations.constraints import (
    L_matrix,
    add_constraint_forces,
    constraint_djv_entries,
    constraint_entries,
    constraint_jacobian,
    primitives,
    split_weights,
)
from flexdae.dae.equations.fields import (
    B_FOFF,
    B_M,
    B_QS,
    C_C,
    F_MASSLESS,
    M_D,
    P_B,
    body_pattern,
    body_values,
    ivec,
    rvec,
    sizes,
)
from flexdae.dae.equations.inertia import (
    add_body_mass,
    body_forces,
    body_jacobians,
    inertial_columns,
    mass_times,
    strain_energy,
)
from flexdae.dae.equations.kinematics import (
    add_generalized,
    add_point_hessian,
    frames,
    point_jacobian_row,
    point_support,
    points,
)
from flexdae.dae.equations.massless import massless_rows
from flexdae.dae.equations.springs import (
    add_spring_jacobians,
    spring_damping_power,
    spring_forces,
    spring_potential,
)
from flexdae.dae.equations.torsion import (
    add_torsion_forces,
    add_torsion_jacobians,
    torsion_damping_power,
    torsion_potential,
)
from flexdae.fem.loops import csr_matvec, matvec, put, shifted, triplet_sink


def potential(I, R, Z, q, r, Fpot):
    """Potential energy of the conservative applied forces [J]: constant global point
    forces and gravity (-F . r_P, their forces ``Fpot`` (npt,) complex) and the springs
    (1/2 k (l - l0)^2, 1/2 k theta^2)."""
    U = 0.0
    for k in range(Fpot.size):
        U -= (np.conj(Fpot[k]) * r[k]).real
    return U + spring_potential(I, R, Z, r) + torsion_potential(I, R, q)


def point_forces(I, R, Z, e, r, rv, Fg, Fb):
    """All applied point forces: global (Fg), body frame rotated (Fb), springs, (npt,)."""
    pb = ivec(I, P_B)
    W, tension = spring_forces(I, R, Z, r, rv)
    for k in range(pb.size):
        W[k] += Fg[k] + e[pb[k]] * Fb[k]
    return W, tension


def applied(I, R, Z, q, v, e, sp, r, rv, Fg, Fb):
    """Q(q, v, t): body forces (linear and nonlinear elastic), point loads, gravity,
    springs, torsion springs, (nq,)."""
    F = body_forces(I, R, Z, q, v)
    add_nl_forces(F, I, R, q)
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
    no_jac = triplet_sink(0)  # the residual needs no derivatives of the massless rows
    inert = inertial_columns(I)
    for t in range(Y.shape[0]):
        q, v = Y[t, :nq], Y[t, nq : 2 * nq]
        lam = Y[t, 2 * nq : 2 * nq + nc]
        e = frames(I, q)
        r, sp, ev, rv = points(I, Z, q, v, e)
        Ma = mass_times(I, R, Z, q, YP[t, nq : 2 * nq] * inert)
        F = applied(I, R, Z, q, v, e, sp, r, rv, Fg[t], Fb[t])
        g = np.zeros(nq)
        add_constraint_forces(g, I, R, Z, e, sp, lam)
        phi = matvec(L, primitives(I, q, r))
        for i in range(nq):
            out[t, i] = YP[t, i] - v[i]
            out[t, nq + i] = Ma[i] + g[i] - F[i]
        massless_rows(I, R, q, v, out[t], False, no_jac, no_jac)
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


def jacobian(I, R, Z, y, yp, cj, Fg, Fb, ggl, S):
    """dF/dy + cj dF/dy' at one state y, yp (N,) into the sink S (``flexdae.fem.loops``:
    a dense (N, N) matrix, zeroed by the caller, or triplets); Fg, Fb (npt,).

    The entries are written in an order fixed by the model (its bodies' patterns, the
    points' supports), whatever the state, except that springs of zero length and
    zero body-frame loads leave theirs out: a sparse caller maps the triplets onto its
    pattern once (``flexdae.dae.system``)."""
    nq, nc, npt = sizes(I)[0], sizes(I)[1], sizes(I)[3]
    inert = inertial_columns(I)
    q, v, a = y[:nq], y[nq : 2 * nq], yp[nq : 2 * nq] * inert
    e = frames(I, q)
    r, sp, ev, rv = points(I, Z, q, v, e)
    # the dynamic rows: d(M a - Q_body)/dq, d(-Q_body)/dv, cj M; minus d(applied)/dq, /dv
    Sx, Sv = shifted(S, nq, 0, 1.0), shifted(S, nq, nq, 1.0)
    Hq, Hv = shifted(S, nq, 0, -1.0), shifted(S, nq, nq, -1.0)
    body_jacobians(Sx, Sv, I, R, Z, q, v, a)
    add_nl_tangents(Sx, I, R, q)
    add_body_mass(shifted(S, nq, nq, cj), I, R, Z, q, inert)
    # applied forces: d(J^T W)/dq at fixed W; body-frame forces' dW/dtheta; springs
    # (their chain rule); torsion springs
    W, tension = point_forces(I, R, Z, e, r, rv, Fg, Fb)
    add_point_hessian(Hq, I, Z, e, sp, W)
    pb, qs = ivec(I, P_B), ivec(I, B_QS)
    for k in range(npt):
        if Fb[k] != 0:
            J = point_jacobian_row(I, Z, nq, e, sp, k)
            dW = 1j * e[pb[k]] * Fb[k]  # d(A F_b)/dtheta
            col = qs[pb[k]] + 2
            for row in point_support(I, Z, k):
                put(Hq, row, col, (np.conj(J[row]) * dW).real)
    add_spring_jacobians(Hq, Hv, I, R, Z, nq, v, e, sp, ev, r, rv)
    add_torsion_jacobians(Hq, Hv, I, R)
    Wl, wl = split_weights(I, R, y[2 * nq : 2 * nq + nc])
    add_point_hessian(Sx, I, Z, e, sp, Wl)  # d(Phi_q^T lam)/dq
    rows, cols, vals = constraint_entries(I, R, Z, nq, e, sp)
    for n in range(rows.size):
        put(S, nq + cols[n], 2 * nq + rows[n], vals[n])  # Phi_q^T
        put(S, 2 * nq + rows[n], cols[n], vals[n])  # Phi_q
    # the kinematic rows q' - v; coordinates without inertia take their velocity-level
    # rows' derivatives instead (over the body's columns)
    qs, ms, foff, ml = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_FOFF), ivec(I, F_MASSLESS)
    for b in range(qs.size):
        for i in range(qs[b], qs[b] + 3 + ms[b]):
            if i < qs[b] + 3 or not ml[foff[b] + i - qs[b] - 3]:
                put(S, i, i, cj)
                put(S, i, nq + i, -1.0)
    massless_rows(I, R, q, v, np.zeros(nq), True, S, shifted(S, 0, nq, 1.0))
    if ggl:
        Wm, wm = split_weights(I, R, y[2 * nq + nc : 2 * nq + 2 * nc])
        add_point_hessian(S, I, Z, e, sp, Wm)
        for n in range(rows.size):
            put(S, cols[n], 2 * nq + nc + rows[n], vals[n])  # Phi_q^T in q' - v + Phi_q^T mu
            put(S, 2 * nq + nc + rows[n], nq + cols[n], vals[n])  # Phi_q v
        rows, cols, vals = constraint_djv_entries(I, R, Z, nq, v, e, sp, ev)
        for n in range(rows.size):
            put(S, 2 * nq + nc + rows[n], cols[n], vals[n])  # d(Phi_q v)/dq


def scatter(slot, rows, cols, vals, count, indptr, indices, data):
    """The triplets (rows, cols, vals; ``count`` of them) of ``jacobian`` summed onto a
    CSC pattern (indptr (N + 1,), indices (nnz,) sorted in each column) into data (nnz,).

    When there are as many triplets as when the pattern was made, they came in the
    same order and ``slot`` (count,) says where each goes; otherwise (springs of
    zero length, zero body-frame loads: fewer) each is found by bisection in its
    column. Returns the number of triplets outside the pattern (none are added)."""
    for k in range(data.size):
        data[k] = 0.0
    if count == slot.size:
        for k in range(count):
            data[slot[k]] += vals[k]
        return 0
    missed = 0
    for k in range(min(count, rows.size)):
        c, r = cols[k], rows[k]
        lo, hi = indptr[c], indptr[c + 1]
        while lo < hi:
            mid = (lo + hi) // 2
            if indices[mid] < r:
                lo = mid + 1
            else:
                hi = mid
        if lo < indptr[c + 1] and indices[lo] == r:
            data[lo] += vals[k]
        else:
            missed += 1
    return missed + max(0, count - rows.size)


def outputs(I, R, Z, Q, V, f, df, ddf, Fg, Fb, Fpot, SM):
    """The quantities of the post-processing at states (Q, V) (T, nq).

    M(q) of each time goes into the sink SM (``flexdae.fem.loops``), time t's
    rows moved by t nq: a dense (T nq, nq) matrix, or triplets. Returns the
    kinetic energy 1/2 v.M v (T,), Phi_q (T, nc, nq), the applied force Q (T, nq),
    gamma = f'' - L quad_p (T, nc), Phi (T, nc), Phi_q v + Phi_t (T, nc), the
    strain and potential energies (T,) and the spring tensions (T, ns)."""
    nq, nc, npt, ns = sizes(I)[0], sizes(I)[1], sizes(I)[3], sizes(I)[5]
    T = Q.shape[0]
    cc = rvec(I, R, C_C)
    L = L_matrix(I, R)
    pb, qs = ivec(I, P_B), ivec(I, B_QS)
    kinetic = np.empty(T)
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
    ones = np.ones(nq)
    for t in range(T):
        q, v = Q[t], V[t]
        e = frames(I, q)
        r, sp, ev, rv = points(I, Z, q, v, e)
        add_body_mass(shifted(SM, t * nq, 0, 1.0), I, R, Z, q, ones)
        Mv = mass_times(I, R, Z, q, v)
        kinetic[t] = 0.0
        for i in range(nq):
            kinetic[t] += 0.5 * v[i] * Mv[i]
        P[t] = constraint_jacobian(I, R, Z, nq, e, sp)
        Fq[t] = applied(I, R, Z, q, v, e, sp, r, rv, Fg[t], Fb[t])
        for k in range(npt):  # r'' = J_p q'' + quad: -w^2 A s + 2 w B E v_f
            w = v[qs[pb[k]] + 2]
            quad[k] = -(w * w) * sp[k] + 2j * w * e[pb[k]] * ev[k]
        gamma[t] = ddf[t] - matvec(L, primitives(I, zero, quad))
        phi[t] = matvec(L, primitives(I, q, r)) - cc - f[t]
        pv[t] = matvec(L, primitives(I, v, rv)) - df[t]
        strain[t] = strain_energy(I, R, q) + nl_energy(I, R, q)
        pot[t] = potential(I, R, Z, q, r, Fpot)
        W, ten = spring_forces(I, R, Z, r, rv)
        tension[t] = ten
    return kinetic, P, Fq, gamma, phi, pv, strain, pot, tension


def powers(I, R, Z, Q, V, Fg, Fb):
    """Power of the applied forces without a potential (time-dependent and body-frame
    point forces Fg, Fb (T, npt), spring and torsion dampers) and of the bodies'
    elastic damping -v_f.D v_f, each (T,) [W]."""
    pb, qs, ms = ivec(I, P_B), ivec(I, B_QS), ivec(I, B_M)
    T = Q.shape[0]
    p_applied = np.zeros(T)
    p_damping = np.zeros(T)
    for t in range(T):
        q, v = Q[t], V[t]
        e = frames(I, q)
        r, sp, ev, rv = points(I, Z, q, v, e)
        for k in range(pb.size):
            p_applied[t] += (np.conj(Fg[t, k] + e[pb[k]] * Fb[t, k]) * rv[k]).real
        p_applied[t] += spring_damping_power(I, R, Z, r, rv) + torsion_damping_power(I, R, v)
        for b in range(qs.size):
            vf = v[qs[b] + 3 : qs[b] + 3 + ms[b]]
            ptr, cols = body_pattern(I, b)
            Dv = csr_matvec(ptr, cols, body_values(I, R, M_D, b), vf)
            for j in range(ms[b]):
                p_damping[t] -= Dv[j] * vf[j]
    return p_applied, p_damping
