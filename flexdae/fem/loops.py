"""Small dense and sparse matrix products written as loops, and the matrix sinks.

They serve the equations of motion (``flexdae.dae.equations``) and the beam
elements (``flexdae.fem.beam_vk``, ``beam_exact``): numba compiles them with
the equations that call them (a loop over a 6 x 6 or a body's banded matrix
beats a BLAS call there), and they run as plain Python otherwise.
"""

from __future__ import annotations

import numpy as np


def csr_matvec(ptr, cols, vals, x, transpose=False):
    """A x (or A^T x) for a square A (m, m) in compressed rows: row pointer ptr (m + 1,),
    columns cols and values vals (nnz,). A body's G, M_ff, K and D are stored so
    (``flexdae.dae.equations.fields.body_pattern``): their products cost O(nnz), so a
    nodal body's equations grow linearly with its mesh."""
    m = x.size
    out = np.zeros(m)
    for i in range(m):
        if transpose:
            xi = x[i]
            for k in range(ptr[i], ptr[i + 1]):
                out[cols[k]] += vals[k] * xi
        else:
            acc = 0.0
            for k in range(ptr[i], ptr[i + 1]):
                acc += vals[k] * x[cols[k]]
            out[i] = acc
    return out


# -- matrix sinks --------------------------------------------------------------------------
# The Jacobian's terms are written through a sink, a tuple (D, rows, cols, vals, count, r0,
# c0, scale): with D of shape (n, n) an entry (i, j) adds scale x to D[r0 + i, c0 + j];
# with D empty (0, 0) it is appended as a triplet (r0 + i, c0 + j, scale x) to rows, cols,
# vals (count[0] the triplets written; past the arrays' size only counted). One source
# writes both the dense Jacobian and the sparse one, entry by entry.
def dense_sink(D):
    """A sink that adds into the dense matrix D."""
    e = np.zeros(0, dtype=np.int64)
    return (D, e, e.copy(), np.zeros(0), np.zeros(1, dtype=np.int64), 0, 0, 1.0)


def triplet_sink(capacity):
    """A sink that records up to ``capacity`` triplets (0: only counts them)."""
    return (
        np.zeros((0, 0)),
        np.zeros(capacity, dtype=np.int64),
        np.zeros(capacity, dtype=np.int64),
        np.zeros(capacity),
        np.zeros(1, dtype=np.int64),
        0,
        0,
        1.0,
    )


def shifted(S, r0, c0, scale):
    """The sink S with its entries moved by (r0, c0) and multiplied by scale."""
    return (S[0], S[1], S[2], S[3], S[4], S[5] + r0, S[6] + c0, S[7] * scale)


def put(S, i, j, x):
    """Entry (i, j) += x of the sink S."""
    D, rows, cols, vals, count, r0, c0, scale = S
    if D.shape[0] > 0:
        D[r0 + i, c0 + j] += scale * x
    else:
        k = count[0]
        if k < rows.size:
            rows[k] = r0 + i
            cols[k] = c0 + j
            vals[k] = scale * x
        count[0] = k + 1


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
