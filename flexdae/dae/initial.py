"""Consistent initial values for the index-3 and GGL DAEs.

IDACalcIC handles index-1 systems only, so flexdae makes the state
consistent itself (Haug 1989, sec. 6.6):

1. positions: Newton projection onto Phi(q, t0) = 0, moving only the frame
   coordinates (R, theta) by minimum-norm steps, so driven coordinates follow
   their drivers and the elastic coordinates keep their given values;
2. velocities: the minimum-norm correction onto Phi_q v = -Phi_t;
3. accelerations and multipliers from the index-1 system; mu = 0.

``elastic="quasi-static"`` instead starts the elastic coordinates on the
quasi-static motion: in equilibrium with the initial inertia forces and
loads, with the velocities of that equilibrium as it moves, so an undamped
body whose elastic frequencies lie well above the motion does not ring.

Quasi-static modes (``FlexibleBody``, ``quasi_static_above``) always start on
their static equation, with the inertia loads of the others' accelerations
(``_static_modes``), whatever ``elastic`` says: the model has no other state
for them.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from flexdae.errors import ConstraintError, InitialConditionError, InputError, ModelError

ELASTIC_STARTS = ("undeformed", "quasi-static")


def check_rank(system, q, t0):
    """Raise ConstraintError naming redundant constraint rows if Phi_q is rank deficient."""
    P = system.phi_q(q)
    names = system.layout.row_names
    if P.shape[0] == 0:
        return
    scale = np.abs(P).max(axis=1, keepdims=True)
    scale[scale == 0] = 1.0
    Pn = P / scale
    kept = []
    for i in range(Pn.shape[0]):
        cand = kept + [i]
        s = np.linalg.svd(Pn[cand], compute_uv=False)
        if s[-1] < 1e-9 * s[0]:
            if np.abs(P[i]).max() == 0:
                raise ConstraintError(
                    f"constraint row {names[i]} does not depend on any coordinate at t = {t0:g}"
                )
            # find which kept rows it depends on
            coef = np.linalg.lstsq(Pn[kept].T, Pn[i], rcond=None)[0]
            partners = [names[kept[k]] for k in np.flatnonzero(np.abs(coef) > 1e-8)]
            raise ConstraintError(
                f"redundant constraints at t = {t0:g}: row {names[i]} is a combination of "
                f"{', '.join(partners)} (Phi_q is rank deficient). Either the model has a "
                "redundant joint (remove one of these joints or free a direction, e.g. a "
                "prismatic joint without rotation lock) or this configuration is singular "
                "(a dead-centre or toggle position, e.g. a crank as long as the rod at "
                "90 degrees): start from another configuration"
            )
        kept.append(i)


def _reference_columns(system):
    """Indices in q of the frame coordinates (x, y, theta of every body)."""
    return system.layout.frame_indices


def project_positions(system, q, t0, *, cols=None, tol=1e-12, max_iter=50):
    q = q.copy()
    cols = _reference_columns(system) if cols is None else cols
    scale = max(1.0, float(np.abs(q[cols]).max(initial=0.0)))
    for _ in range(max_iter):
        st = system.terms(t0, q)
        r = st.phi
        if np.abs(r).max(initial=0.0) <= tol * scale:
            return q
        dq = np.linalg.lstsq(st.phi_q[:, cols], -r, rcond=None)[0]
        q[cols] += dq
        if not np.all(np.isfinite(q)):
            break
    r = system.phi(q, t0)
    worst = int(np.argmax(np.abs(r)))
    raise InitialConditionError(
        f"cannot make the initial positions consistent at t = {t0:g}: after {max_iter} "
        f"Newton steps constraint {system.layout.row_names[worst]} is still violated by "
        f"{r[worst]:.3e}. Check the bodies' initial positions and angles against the joints"
    )


def project_velocities(system, q, v, t0, *, cols=None):
    cols = _reference_columns(system) if cols is None else cols
    v = v.copy()
    P = system.phi_q(q)
    r = P @ v + system.phi_t(t0)
    v[cols] += np.linalg.lstsq(P[:, cols], -r, rcond=None)[0]
    return v


def consistent_state(system, t0, q0, v0, *, elastic="undeformed", tol=1e-12, max_iter=100):
    """Consistent (q, v, a, lam) at t0.

    Raises
    ------
    ConstraintError
        Redundant or conflicting constraints (rank-deficient Phi_q).
    InitialConditionError
        The Newton projection or the quasi-static iteration does not converge.
    """
    if elastic not in ELASTIC_STARTS:
        raise InputError(f"simulate: initial must be one of {ELASTIC_STARTS}, got {elastic!r}")
    q = project_positions(system, np.asarray(q0, float), t0, tol=tol)
    check_rank(system, q, t0)
    v = project_velocities(system, q, np.asarray(v0, float), t0)
    if elastic == "quasi-static":
        q, v = _quasi_static(system, t0, q, v, tol=tol, max_iter=max_iter)
    if system.massless.size:
        q, v = _massless_consistent(system, t0, q, v, tol=tol, max_iter=max_iter)
    if system.quasi_static.size:
        q = _static_modes(system, t0, q, v, tol=tol, max_iter=max_iter)
    a, lam = system.index1(t0, q, v)
    return q, v, a, lam


def _static_modes(system, t0, q, v, *, tol, max_iter):
    """The quasi-static modes j on their static equation at t0,
    M_jk a_k + (Phi_q^T lam)_j - Q_j(q, v) = 0 with (a_k, lam) of the index-1 system
    of the other coordinates k: Newton in q_j with the elastic tangent, a and lam
    renewed at each step, the tangent that of the start (ModelError if a constraint acts
    on one of them)."""
    j = system.quasi_static
    P = system.phi_q(q)
    touched = np.flatnonzero(np.abs(P[:, j]).max(axis=1) > 0)
    if touched.size:
        rows = [system.layout.row_names[i] for i in touched]
        hit = j[np.abs(P[np.ix_(touched, j)]).max(axis=0) > 0]
        cols = [system.layout.coord_names[c] for c in hit]
        raise ModelError(
            f"constraint rows {', '.join(rows[:4])} act on quasi-static modes "
            f"({', '.join(cols[:4])}): joints and drivers must act on dynamic coordinates "
            "only; use a Craig-Bampton set with the joints' DOFs as its interface "
            "(flexdae.craig_bampton), or a higher quasi_static_above"
        )
    q = q.copy()
    # the tangent of the start (Newton's with a fixed tangent: the inertia loads and
    # the nonlinear elastic forces change little over these steps, and the tangent of
    # an exact beam is evaluated in plain Python here)
    Kt = system.elastic_tangent(q)[np.ix_(j, j)]
    for _ in range(max_iter):
        a, lam = system.index1(t0, q, v)
        st = system.terms(t0, q, v)
        g = st.mass[j] @ a + st.phi_q[:, j].T @ lam - st.applied[j]
        dq = -np.linalg.solve(Kt, g)
        q[j] += dq
        if np.abs(dq).max() <= tol * float(np.abs(q[j]).max()):
            return q
    raise InitialConditionError(
        f"the quasi-static modes did not reach their static equation in {max_iter} Newton "
        f"steps at t = {t0:g} (last change {np.abs(dq).max():.3e})"
    )


def _massless_consistent(system, t0, q, v, *, tol, max_iter):
    """The coordinates without inertia (``equations.massless_rows``) on their static
    equations f_r(q) = 0 (Newton in q_r with the elastic tangent, the other
    coordinates held) and their velocities on (K_t v)_r = 0."""
    r = system.massless
    P = system.phi_q(q)
    if np.abs(P[:, r]).max(initial=0.0) > 0:
        names = [system.layout.coord_names[i] for i in r if np.abs(P[:, i]).max() > 0]
        raise ModelError(
            f"constraints act on coordinates without inertia ({', '.join(names[:4])}): "
            "joints and drivers may use the nodes' translations, not the massless "
            "rotations of a lumped-mass body; use mass='consistent'"
        )
    q = q.copy()
    for _ in range(max_iter):
        F = system.applied(t0, q, np.zeros_like(q))[r]
        Kt = system.elastic_tangent(q)[np.ix_(r, r)]
        dq = np.linalg.solve(Kt, F)  # F = -(K q + f_nl)_r, d F / d q_r = -K_t
        q[r] += dq
        if np.abs(dq).max() <= tol * max(1.0, float(np.abs(q[r]).max())):
            break
    else:
        raise InitialConditionError(
            f"the rotations without inertia did not reach their static equilibrium in "
            f"{max_iter} Newton steps at t = {t0:g} (last change {np.abs(dq).max():.3e} rad)"
        )
    v = v.copy()
    _, _, Jv = system.massless_rows(q, v)
    v[r] = 0.0
    v[r] = np.linalg.solve(Jv[np.ix_(r, r)], -(Jv[r] @ v))
    return q, v


def _quasi_static(system, t0, q, v, *, tol, max_iter):
    """Elastic coordinates and velocities on the quasi-static motion at t0.

    q_f(t) solves K q_f = Q_f - M_fr a_r - Pf^T lam with q_f'' = 0 at each
    instant (``_quasi_static_at``); the elastic velocities are its time
    derivative, by central differences over +-dt around t0 (the frame
    coordinates advanced along their consistent motion). The velocities enter
    the equilibrium through the Coriolis terms, so both are iterated to a
    fixed point. A body whose elastic frequencies lie far above the motion's
    then starts without ringing (measured: an undamped 1N1C rod at 340x the
    crank speed follows the rigid reactions to 1e-3 instead of ringing at
    1.7 %). Where they do not (the paper's rod bends at 3.4x the crank speed)
    no start is quasi-static in bending, and the rod rings either way.
    """
    ref = _reference_columns(system)
    el = np.setdiff1d(np.arange(system.nq), ref)
    if el.size == 0:
        return q, v
    v = v.copy()
    v[el] = 0.0
    args = (system, ref, el, tol, max_iter)
    w = max(1.0, float(np.abs(v[system.layout.theta_indices]).max(initial=0.0)))
    dt = 1e-4 / w  # 1e-4 rad of the fastest frame rotation
    change = np.inf
    for _ in range(20):
        q, v = _quasi_static_at(t0, q, v, *args)
        a, _ = system.index1(t0, q, v)
        qf = []
        for h in (-dt, dt):
            qh = q + h * v + 0.5 * h**2 * a
            qh = project_positions(system, qh, t0 + h, tol=tol)
            vh = project_velocities(system, qh, v + h * a, t0 + h, cols=ref)
            qf.append(_quasi_static_at(t0 + h, qh, vh, *args)[0][el])
        vf = (qf[1] - qf[0]) / (2 * dt)
        change = np.abs(vf - v[el]).max()
        v[el] = vf
        v = project_velocities(system, q, v, t0, cols=ref)
        if change <= 1e-8 * max(1e-12, np.abs(vf).max()):
            return _quasi_static_at(t0, q, v, *args)
    raise InitialConditionError(
        "quasi-static initial velocities did not converge in 20 iterations (last change "
        f"{change:.3e}); the elastic body may be too flexible for a quasi-static start "
        "at this speed. Use initial='undeformed'"
    )


def _too_large(system, q, qf_new, el) -> bool:
    """Whether some flexible body's largest nodal translation exceeds its length."""
    q = q.copy()
    q[el] = qf_new
    for b in system.model.bodies:
        if b.n_elastic:
            qf = q[system.layout.elastic_coordinates(b.name)]
            if np.abs(b.modes.translations @ qf).max() > b.modes.length:
                return True
    return False


def _quasi_static_at(t0, q, v, system, ref, el, tol, max_iter):
    """Fixed-point iteration on [[M_rr, 0, Pr^T], [M_fr, K, Pf^T], [Pr, 0, 0]]
    [a_r; q_f; lam] = [Q_r; Q_f + K q_f; gamma], with a_f = 0 and the given v."""
    q = q.copy()
    nr, ne, nc = ref.size, el.size, system.nc
    change = np.inf
    for _ in range(max_iter):
        M, P, Q, g, _ = system.terms(t0, q, v)
        if sp.issparse(M):  # (System.sparse) this start is dense: so is its elastic tangent
            M = M.toarray()
        # K, and with geometric stiffening its tangent (a Newton step in q_f)
        Kt = system.elastic_tangent(q)
        A = np.zeros((nr + ne + nc, nr + ne + nc))
        A[:nr, :nr] = M[np.ix_(ref, ref)]
        A[:nr, nr + ne :] = P[:, ref].T
        A[nr : nr + ne, :nr] = M[np.ix_(el, ref)]
        A[nr : nr + ne, nr : nr + ne] = Kt[np.ix_(el, el)]
        A[nr : nr + ne, nr + ne :] = P[:, el].T
        A[nr + ne :, :nr] = P[:, ref]
        rhs = np.concatenate([Q[ref], Q[el] + Kt[np.ix_(el, el)] @ q[el], g])
        sol = np.linalg.solve(A, rhs)
        qf_new = sol[nr : nr + ne]
        change = np.abs(qf_new - q[el]).max()
        if not np.all(np.isfinite(qf_new)) or _too_large(system, q, qf_new, el):
            raise InitialConditionError(
                "quasi-static initial state: the iteration diverged (elastic deflection "
                "beyond a body length); the inertia loads may exceed what the elastic "
                "body can carry at this speed (buckling?). Use initial='undeformed'"
            )
        q[el] = qf_new
        q = project_positions(system, q, t0, tol=tol)
        v = project_velocities(system, q, v, t0, cols=ref)
        if change <= 1e-10 * max(1e-12, np.abs(qf_new).max()):
            return q, v
    raise InitialConditionError(
        f"quasi-static initial state did not converge in {max_iter} iterations "
        f"(last change of the elastic coordinates {change:.3e}); the inertia loads may "
        "exceed what the linear elastic model can carry. Use initial='undeformed'"
    )
