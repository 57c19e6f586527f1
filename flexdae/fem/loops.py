"""Small dense and banded matrix products written as loops.

They serve the equations of motion (``flexdae.dae.equations``) and the beam
elements (``flexdae.fem.beam_vk``, ``beam_exact``): numba compiles them with
the equations that call them (a loop over a 6 x 6 or a body's banded matrix
beats a BLAS call there), and they run as plain Python otherwise.
"""

from __future__ import annotations

import numpy as np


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
