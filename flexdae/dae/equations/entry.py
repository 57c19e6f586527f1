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
    constraint_djv,
    constraint_jacobian,
    primitives,
    split_weights,
)
from flexdae.dae.equations.fields import (
    B_BW,
    B_M,
    B_QS,
    C_C,
    M_D,
    P_B,
    body_matrix,
    ivec,
    rvec,
    sizes,
)
from flexdae.dae.equations.inertia import (
    body_forces,
    body_jacobians,
    body_mass,
    inertial_columns,
    mass_times,
    strain_energy,
)
from flexdae.dae.equations.kinematics import (
    add_generalized,
    add_point_hessian,
    frames,
    point_jacobian_row,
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
from flexdae.fem.loops import band_matvec, matvec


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
    # the residual needs no derivatives of the massless rows: empty arrays, sliced as the
    # Jacobian's views are (one compiled specialisation of massless_rows for both)
    no_jac = np.zeros((1, 1))[:0, :0]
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
        massless_rows(I, R, q, v, out[t], (no_jac, no_jac))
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
    inert = inertial_columns(I)
    q, v, a = y[:nq], y[nq : 2 * nq], yp[nq : 2 * nq] * inert
    e = frames(I, q)
    r, sp, ev, rv = points(I, Z, q, v, e)
    Jx, Jv = body_jacobians(I, R, Z, q, v, a)  # d(M a - Q_body)/dq, d(-Q_body)/dv
    add_nl_tangents(Jx, I, R, q)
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
            JJ[nq + i, nq + j] = Jv[i, j] - Hv[i, j] + cj * M[i, j] * inert[j]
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
        strain[t] = strain_energy(I, R, q) + nl_energy(I, R, q)
        pot[t] = potential(I, R, Z, q, r, Fpot)
        W, ten = spring_forces(I, R, Z, r, rv)
        tension[t] = ten
    return M, P, Fq, gamma, phi, pv, strain, pot, tension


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
            Dv = band_matvec(body_matrix(I, R, M_D, b), vf, ivec(I, B_BW)[b])
            for j in range(ms[b]):
                p_damping[t] -= Dv[j] * vf[j]
    return p_applied, p_damping
