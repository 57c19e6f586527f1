"""Foreshortening shapes ``F`` of a beam's mode set: the axial field of a pair of
its bending shapes, u_ij = -1/2 int_0^x psi_i' psi_j' dx (``flexdae.modes.stiffening``).
"""

from __future__ import annotations

import logging

import numpy as np

from flexdae.errors import ModeSetError
from flexdae.fem.beam import dof_name
from flexdae.modes.linalg import _DEPENDENCE_TOL, _new_part, _Problem

log = logging.getLogger(__name__)


def _foreshortening_shapes(p: _Problem, Psi, labels, count, spec):
    """Axial shapes u_ij(x) = -1/2 int_0^x psi_i' psi_j' dx of pairs of the set's shapes.

    The axial displacement that lets the bending shapes psi_i, psi_j bend
    without membrane strain (u' + v'^2/2 = 0 for v = a psi_i: u = a^2 u_ii),
    as a Ritz vector at the nodes' axial DOFs (``stiffening`` module
    docstring, membrane locking). Pairs in the order (1,1), (1,2), (2,2),
    (1,3), ... of the shapes listed before; the first ``count`` of them whose
    shape is independent of the shapes before it (the set's other shapes and
    the F shapes already taken), judged by the same test and tolerance as
    ``_check_independent``. A dependent pair adds nothing to the span but
    would make the basis singular (e.g. with sine modes and an axial shape
    u ~ x such as RC(17x), F(N1,N3) is a combination of F(N1,N1), F(N2,N2)
    and that shape; a pair with a shape that does not bend gives a zero
    shape), so it is skipped and named in an INFO log record; raises if fewer
    than ``count`` pairs are independent. The
    slopes come from each element's cubic Hermite interpolant, integrated
    exactly (3-point Gauss: the integrand is of degree 4 per element).
    """
    beam = p.structure
    n_shapes = Psi.shape[1]
    pairs = [(i, j) for j in range(n_shapes) for i in range(j + 1)]
    if count > len(pairs):
        raise ModeSetError(
            f"mode set {spec!r}: {count}F asks for more foreshortening shapes than the "
            f"{len(pairs)} pairs of its {n_shapes} other shapes"
        )
    Le = beam.element_length
    g, w = np.polynomial.legendre.leggauss(3)
    xi, w = 0.5 * (g + 1.0), 0.5 * w * Le
    # v' at the Gauss points per unit element DOF (v1, r1, v2, r2)
    bv = np.stack(
        [
            (-6 * xi + 6 * xi**2) / Le,
            1 - 4 * xi + 3 * xi**2,
            (6 * xi - 6 * xi**2) / Le,
            -2 * xi + 3 * xi**2,
        ],
        axis=1,
    )
    dofs = beam.element_dofs()[:, [1, 2, 4, 5]]  # (elements, 4)
    slopes = np.einsum("gk,ekm->egm", bv, Psi[dofs])  # (elements, gauss, shapes)
    M = beam.mass_matrix()
    cols, out_labels, skipped = [], [], []
    for i, j in pairs:
        if len(cols) == count:
            break
        du = -0.5 * np.einsum("g,eg->e", w, slopes[:, :, i] * slopes[:, :, j])
        u = np.concatenate([[0.0], np.cumsum(du)])  # at the nodes, u(0) = 0
        col = np.zeros(beam.ndof)
        col[0::3] = u
        held = [d for d in p.fixed if d % 3 == 0 and abs(col[d]) > 0]
        if held and max(abs(col[d]) for d in held) > 1e-12 * np.abs(u).max():
            raise ModeSetError(
                f"mode set {spec!r}: the foreshortening of {labels[i]}, {labels[j]} moves "
                f"the held axial DOF {dof_name(held[-1])}; F shapes need the far end "
                "free axially (simply supported or cantilever reference)"
            )
        col[list(p.fixed)] = 0.0
        label = f"F({labels[i]},{labels[j]})"
        Q = np.hstack([Psi, *cols, col[:, None]])
        G = Q.T @ M @ Q
        if not G[-1, -1] > 0:  # a zero shape (a pair with a non-bending shape)
            skipped.append(label)
            continue
        d = np.sqrt(np.diag(G))
        if _new_part(G / np.outer(d, d), Q.shape[1] - 1) < _DEPENDENCE_TOL:
            skipped.append(label)
            continue
        cols.append(col[:, None])
        out_labels.append(label)
    if len(cols) < count:
        raise ModeSetError(
            f"mode set {spec!r}: {count}F asks for {count} foreshortening shapes, but only "
            f"{len(cols)} of the {len(pairs)} pairs of its {n_shapes} other shapes are "
            f"independent (dependent: {', '.join(skipped)}); ask for at most {len(cols)}F "
            "or add bending shapes"
        )
    if skipped:
        log.info(
            "mode set %r: skipped the foreshortening pair(s) %s, each a combination of the "
            "shapes before it; the set's F shapes are %s",
            spec,
            ", ".join(skipped),
            ", ".join(out_labels),
        )
    return np.hstack(cols), out_labels
