"""A beam's nonlinear elastic energy on a basis: element by element on the mesh,
projected onto the body's coordinates.

The energy of a beam body beyond 1/2 q_f.K q_f is one of two element
energies (``kind``): von Karman's moderate-rotation strain
(``flexdae.fem.beam_vk``) or the geometrically exact co-rotational one
(``flexdae.fem.beam_exact``). It is evaluated on the full mesh at d = Psi q_f
and projected back, f = Psi^T f_d, K_t = Psi^T K_d Psi (a Ritz projection),
by ``flexdae.modes.stiffening`` (for mode sets and tests) and by the equations
of motion (``flexdae.dae.equations.beams``, compiled with them).

The element data ``ed`` is the tuple (kind, pointwise flag, EA Le, bu and bv
(ng, 6), Gauss weights (ng,), element length Le, linear element stiffness ke
(6, 6)) of ``BeamEnergy.element_data``.
"""

from __future__ import annotations

import numpy as np

from flexdae.fem.beam_exact import cr_element
from flexdae.fem.beam_vk import vk_element, vk_element_tangent

VON_KARMAN = 0
EXACT = 1

# A basis is applied through its row map: for nodal coordinates each row of Psi is a
# unit row or zero, and d = Psi q_f, f = Psi^T f_d, Psi^T K_d Psi become gathers and
# scatters (O(ndof) instead of O(ndof m)); a modal basis (sel = -2 throughout) is
# applied as the dense matrix it is.
DENSE_BASIS = -2
RATE_STEP = 1e-5  # central-difference step of ``nl_projected_rate``, relative to Le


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
