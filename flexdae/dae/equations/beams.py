"""The nonlinear elastic energies of beam bodies in the equations of motion.

Each nonlinear energy (field V_BODY: its body) is a beam theory's element
energy on the body's basis (``flexdae.fem.beam_energy``), beyond the linear
1/2 q_f.K q_f of ``inertia``: ``add_nl_forces``, ``add_nl_tangents`` and
``nl_energy`` add it to the whole model, ``nl_force``, ``nl_tangent`` and
``nl_rate`` evaluate one energy.
"""

from __future__ import annotations

from flexdae.dae.equations.fields import (
    B_M,
    B_QS,
    V_BODY,
    V_BU,
    V_BV,
    V_EALE,
    V_GW,
    V_KE,
    V_KIND,
    V_LE,
    V_NE,
    V_POFF,
    V_POINTWISE,
    V_PSI,
    V_SEL,
    body_pattern,
    ivec,
    rvec,
    sizes,
)
from flexdae.fem.beam_energy import nl_projected, nl_projected_rate, nl_projected_tangent
from flexdae.fem.loops import put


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


def nl_force(I, R, i, qf):
    """Energy and force (m,) of the model's nonlinear energy i (``nl_projected``)."""
    Psi, sel, ne, ed = nl_data(I, R, i)
    return nl_projected(Psi, sel, ne, ed, qf)


def nl_tangent(I, R, i, qf):
    """d force / d q_f of the model's nonlinear energy i, (m, m)."""
    Psi, sel, ne, ed = nl_data(I, R, i)
    return nl_projected_tangent(Psi, sel, ne, ed, qf)


def nl_rate(I, R, i, qf, vf, derivative):
    """K_t(q_f) v_f (m,) of the model's nonlinear energy i and, with ``derivative``, its
    derivative d/dq_f (m, m) (``nl_projected_rate``)."""
    Psi, sel, ne, ed = nl_data(I, R, i)
    return nl_projected_rate(Psi, sel, ne, ed, qf, vf, derivative)


def add_nl_forces(F, I, R, q):
    """F (nq,) -= the nonlinear elastic force of every beam energy (Q_f's -f_nl)."""
    qs, ms = ivec(I, B_QS), ivec(I, B_M)
    for i in range(sizes(I)[7]):
        b = ivec(I, V_BODY)[i]
        s, m = qs[b], ms[b]
        energy, fnl = nl_force(I, R, i, q[s + 3 : s + 3 + m])
        for j in range(m):
            F[s + 3 + j] -= fnl[j]


def add_nl_tangents(Jx, I, R, q):
    """d f_nl / dq of every beam energy into the sink Jx (``flexdae.fem.loops.put``), over
    its body's pattern (``fields.body_pattern``: it holds the element couplings)."""
    qs, ms = ivec(I, B_QS), ivec(I, B_M)
    for i in range(sizes(I)[7]):
        b = ivec(I, V_BODY)[i]
        s, m = qs[b], ms[b]
        Kt = nl_tangent(I, R, i, q[s + 3 : s + 3 + m])
        ptr, cols = body_pattern(I, b)
        for j in range(m):
            for k in range(ptr[j], ptr[j + 1]):
                put(Jx, s + 3 + j, s + 3 + cols[k], Kt[j, cols[k]])


def nl_energy(I, R, q):
    """The nonlinear part of the elastic energy of every body [J]."""
    qs, ms = ivec(I, B_QS), ivec(I, B_M)
    U = 0.0
    for i in range(sizes(I)[7]):
        b = ivec(I, V_BODY)[i]
        energy, f = nl_force(I, R, i, q[qs[b] + 3 : qs[b] + 3 + ms[b]])
        U += energy
    return U
