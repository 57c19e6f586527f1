"""The rows of the elastic coordinates without inertia.

Elastic coordinates without inertia (the lumped-mass nodal rotations kept as
coordinates, field F_MASSLESS) have a zero row of M: their dynamic row is the
static f_j(q) = 0, and their kinematic row is its rate (K_t v)_j = 0 instead of
q_j' - v_j (``massless_rows``), so that q_j and v_j are index-1 algebraic.
"""

from __future__ import annotations

import numpy as np

from flexdae.dae.equations.beams import nl_rate, nl_tangent
from flexdae.dae.equations.fields import (
    B_FOFF,
    B_M,
    B_QS,
    F_MASSLESS,
    M_K,
    V_BODY,
    body_pattern,
    body_values,
    ivec,
    sizes,
)
from flexdae.fem.loops import csr_matvec, put


def massless_rows(I, R, q, v, out, derivative, Sq, Sv):
    """The equations of the elastic coordinates without inertia (lumped-mass rotations
    kept as coordinates, field F_MASSLESS), at velocity level.

    Such a coordinate has a zero row and column of M, so its equation of motion is
    the static f_j(q) = 0 (the residual's dynamic row). Its kinematic row q_j' =
    v_j is replaced by the rate of that equation, (K_t(q) v)_j = 0: both q_j and
    v_j are then index-1 algebraic variables (q_j' appears nowhere), solved from
    nonsingular blocks of the tangent. ``out`` (nq,) receives the rows' values at
    those coordinates (the others untouched); with ``derivative`` their derivatives
    d/dq into the sink Sq and d/dv into Sv (``flexdae.fem.loops.put``; the caller
    writes no q' = v entries in those rows), over the body's pattern."""
    qs, ms, foff = ivec(I, B_QS), ivec(I, B_M), ivec(I, B_FOFF)
    ml = ivec(I, F_MASSLESS)
    nvk = sizes(I)[7]
    vb = ivec(I, V_BODY)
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
        ptr, cols = body_pattern(I, b)
        K = body_values(I, R, M_K, b)
        rate = csr_matvec(ptr, cols, K, vf)
        Kt = np.zeros((m, m) if derivative else (0, 0))
        Dq = np.zeros((m, m) if derivative else (0, 0))
        for i in range(nvk):
            if vb[i] == b:
                r_i, D_i = nl_rate(I, R, i, qf, vf, derivative)
                rate += r_i
                if derivative:
                    Kt += nl_tangent(I, R, i, qf)
                    Dq += D_i
        for j in range(m):
            if ml[f0 + j] and derivative:
                for k in range(ptr[j], ptr[j + 1]):
                    c = cols[k]
                    put(Sq, s + 3 + j, s + 3 + c, Dq[j, c])
                    put(Sv, s + 3 + j, s + 3 + c, K[k] + Kt[j, c])
            if ml[f0 + j]:
                out[s + 3 + j] = rate[j]
