"""The linear algebra of mode sets: K and M on the free DOFs, factorised once.

Dense or sparse: a beam always takes the dense path (NumPy/LAPACK, K^-1 on
the free DOFs formed once). Another structure whose stiffness matrix is a
scipy.sparse matrix and which has more than ``SPARSE_MIN_DOFS`` DOFs takes
the sparse path: K on the free DOFs sliced sparse and factorised once
(SuperLU, ``scipy.sparse.linalg.splu``) for the static modes, normal modes by
shift-invert Lanczos (``eigsh``, sigma = 0) on that factorisation, M applied
as a sparse product; any other structure takes the dense path. Also here: the
projections Psi^T A Psi and the test that a basis's columns are independent.
"""

from __future__ import annotations

import logging
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flexdae.errors import ModeSetError
from flexdae.fem.beam import Beam
from flexdae.modes.structure import _EXAMPLE_REFERENCE, _namer, _what

log = logging.getLogger(__name__)

__all__ = ["SPARSE_MIN_DOFS", "SPARSE_NODAL"]

# A structure other than a beam with a sparse stiffness matrix and more DOFs
# than this takes the sparse path (module docstring); smaller ones are dense.
SPARSE_MIN_DOFS = 500
# a "Nodal" set on a mesh with more free DOFs keeps its matrices sparse (``_finish_sparse``:
# K, M, Psi and the invariants G, M_ff as scipy csr_arrays; 6 lowest and the highest
# frequencies only), linear in the mesh; at most this many it is dense as before (all
# frequencies by a dense eigh: 7 s at 2319 coordinates, O(m^3))
SPARSE_NODAL = 2000


# Condition number (1-norm) above which K on the free DOFs counts as singular.
_COND_MAX = 1e14


def _sparse_path(structure, K) -> bool:
    """True if ``structure`` takes the sparse path (module docstring)."""
    return not isinstance(structure, Beam) and sp.issparse(K) and structure.ndof > SPARSE_MIN_DOFS


def _factorise(K, fail):
    """SuperLU factors of the sparse symmetric K, shape (n, n).

    Raises ``fail(cond)`` if K is singular: SuperLU finds an exactly zero
    pivot, a diagonal entry is not positive, or the estimated 1-norm condition
    number of the Jacobi-scaled S K S, S = diag(K)^-1/2 (Hager-Higham,
    ``onenormest``, a few solves), is above 1e14 or not finite. The scaling
    makes the test blind to the DOFs' units and sizes: an interpolation point's
    DOF, whose column of T sums its nodes' (weights up to 2 n_y + 1), made the
    unscaled estimate of a well supported 94k-DOF strip 3.0e14, which the
    scaled test accepts ("2N": 851.7 and 3401 rad/s; tests/test_modes_structure.py).
    """
    try:
        lu = spla.splu(sp.csc_array(K), permc_spec="MMD_AT_PLUS_A")
    except RuntimeError:  # "Factor is exactly singular"
        raise fail(np.inf) from None
    n = K.shape[0]
    d = np.asarray(K.diagonal(), dtype=float)
    if not np.all(d > 0):
        raise fail(np.inf)
    s = 1.0 / np.sqrt(d)
    Ks = sp.csc_array(sp.diags(s) @ K @ sp.diags(s))
    if n <= 4:  # onenormest needs more columns than its block size; tiny: be exact
        cond = np.linalg.cond(Ks.toarray(), 1)
    else:

        def solve(v, trans="N"):  # (S K S)^-1 v = S^-1 K^-1 S^-1 v
            w = v / (s[:, None] if v.ndim == 2 else s)
            x = lu.solve(w, trans=trans)
            return x / (s[:, None] if x.ndim == 2 else s)

        inv = spla.LinearOperator(
            (n, n),
            matvec=solve,
            rmatvec=lambda v: solve(v, "T"),
            matmat=solve,
            rmatmat=lambda X: solve(X, "T"),
            dtype=float,
        )
        with np.errstate(all="ignore"):
            cond = spla.onenormest(inv) * spla.norm(Ks, 1)
    if not np.isfinite(cond) or cond > _COND_MAX:
        raise fail(cond)
    return lu


class _Problem:
    """K and M of the structure restricted to its free DOFs (reference conditions held).

    Dense path (a beam, or a structure with dense or small matrices): K, M are
    ndarrays and K^-1 is formed once. Sparse path (``_sparse_path``): K, M are
    CSC matrices and K is factorised once (``_factorise``); constraint modes
    factorise K_ii once per boundary set.
    """

    def __init__(self, structure, fixed):
        self.structure = structure
        self.name = _namer(structure)
        self.what = _what(structure)
        self.fixed = tuple(fixed)
        self.free = np.setdiff1d(np.arange(structure.ndof), self.fixed)
        Kfull, Mfull = structure.stiffness(), structure.mass_matrix()
        if not isinstance(structure, Beam):
            for label, A in (("stiffness()", Kfull), ("mass_matrix()", Mfull)):
                if A.shape != (structure.ndof, structure.ndof):
                    raise ModeSetError(
                        f"{self.what}: {label} has shape {A.shape}, need "
                        f"({structure.ndof}, {structure.ndof}) (ndof)"
                    )
        self.sparse = _sparse_path(structure, Kfull)
        if self.sparse:
            Kr, Mr = sp.csr_array(Kfull)[self.free], sp.csr_array(Mfull)[self.free]
            self.K = sp.csc_array(sp.csc_array(Kr)[:, self.free])
            self.M = sp.csc_array(sp.csc_array(Mr)[:, self.free])
        else:
            if not isinstance(structure, Beam):
                Kfull, Mfull = (
                    A.toarray() if sp.issparse(A) else np.asarray(A, dtype=float)
                    for A in (Kfull, Mfull)
                )
            self.K = Kfull[np.ix_(self.free, self.free)]
            self.M = Mfull[np.ix_(self.free, self.free)]
        self._where = {d: i for i, d in enumerate(self.free)}
        self._Kinv = None
        self._lu = None
        self._interior_lu = {}

    def expand(self, psi_free: np.ndarray) -> np.ndarray:
        out = np.zeros((self.structure.ndof,) + psi_free.shape[1:])
        out[self.free] = psi_free
        return out

    def local(self, dof: int, kind: str) -> int:
        if dof not in self._where:
            raise ModeSetError(
                f"{kind} mode at DOF {self.name(dof)}: that DOF is held by the "
                f"reference conditions ({', '.join(self.name(d) for d in self.fixed)})"
            )
        return self._where[dof]

    def _singular(self, cond) -> ModeSetError:
        held = ", ".join(self.name(d) for d in self.fixed)
        if isinstance(self.structure, Beam):
            fix = "hold at least node 1 x, y and one more DOF"
        else:
            fix = (
                f"hold DOFs that fix it, e.g. {_EXAMPLE_REFERENCE}, and check the "
                "structure has no mechanism (a DOF or part without stiffness)"
            )
        return ModeSetError(
            "static modes need a stiffness matrix that is not singular, but "
            f"the reference conditions ({held or 'none'}) "
            f"leave the {self.what} free to move as a rigid body (cond(K) = "
            f"{cond:.2e}); {fix}"
        )

    def flexibility(self) -> np.ndarray:
        """K^-1 on the free DOFs (dense path); raises if the conditions leave rigid motion."""
        if self._Kinv is None:
            cond = np.linalg.cond(self.K)
            if not np.isfinite(cond) or cond > _COND_MAX:
                raise self._singular(cond)
            self._Kinv = np.linalg.inv(self.K)
        return self._Kinv

    def factor(self):
        """SuperLU factors of K on the free DOFs (sparse path), computed once."""
        if self._lu is None:
            t0 = time.perf_counter()
            self._lu = _factorise(self.K, self._singular)
            log.debug(
                "%s: K on %d free DOFs factorised (splu, %d non-zeros in L + U) in %.3f s",
                self.what,
                self.free.size,
                self._lu.L.nnz + self._lu.U.nnz,
                time.perf_counter() - t0,
            )
        return self._lu

    def interior_factor(self, bset, dof):
        """SuperLU factors of K_ii, the free DOFs without the boundary set ``bset`` (local)."""
        key = tuple(sorted(bset))
        if key not in self._interior_lu:
            interior = np.setdiff1d(np.arange(self.free.size), key)

            def fail(cond):
                return ModeSetError(
                    f"constraint mode at {self.name(dof)}: with the boundary DOFs held the "
                    "interior can still move freely (singular K_ii, cond "
                    f"{cond:.2e}); the reference conditions must restrain rigid motion"
                )

            if not interior.size:
                self._interior_lu[key] = (interior, None)
            else:
                Kii = sp.csc_array(sp.csr_array(self.K)[interior])[:, interior]
                self._interior_lu[key] = (interior, _factorise(Kii, fail))
        return self._interior_lu[key]


def _fix_signs(Phi: np.ndarray) -> None:
    """Deterministic sign, in place: each column's largest entry positive."""
    for j in range(Phi.shape[1]):
        k = np.argmax(np.abs(Phi[:, j]))
        if Phi[k, j] < 0:
            Phi[:, j] *= -1


def _project(A, Psi) -> np.ndarray:
    """Psi^T A Psi, shape (m, m) ndarray, for a dense or sparse A (ndof, ndof) and Psi."""
    if sp.issparse(Psi):
        out = Psi.T @ (sp.csr_array(A) @ Psi)
        return out.toarray() if sp.issparse(out) else np.asarray(out)
    if sp.issparse(A):
        return Psi.T @ np.asarray(A @ Psi)
    return Psi.T @ A @ Psi


def _banded_order(p) -> np.ndarray:
    """The free DOFs of a structure's "Nodal" set in reverse Cuthill-McKee order of the
    graph of K and M: the body's matrices get a narrow band (a strip of 1287 DOFs:
    half-bandwidth 1285 in the structure's own order, 37 in this one), and its
    coordinates neighbours in the state (the DAE stores the matrices by their nonzeros,
    ``dae.arrays.body_pattern``, in any order). Beams keep their node order."""
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    graph = sp.csr_array(abs(sp.csr_array(p.K)) + abs(sp.csr_array(p.M)))
    return np.asarray(reverse_cuthill_mckee(graph, symmetric_mode=True), dtype=int)


# A shape whose M-orthogonal part (relative to the shapes before it) has a
# squared M-norm below this fraction of its own counts as dependent.
_DEPENDENCE_TOL = 1e-8


def _new_part(Gn, j) -> float:
    """Squared M-norm of the part of shape j M-orthogonal to shapes 0..j-1.

    ``Gn`` is the Gram matrix Psi^T M Psi scaled to unit diagonal, so the
    result is a fraction of shape j's own M-norm^2 (1: orthogonal, 0: in the
    span of the earlier shapes).
    """
    coef = np.linalg.lstsq(Gn[:j, :j], Gn[:j, j], rcond=None)[0]
    return float(1.0 - Gn[:j, j] @ coef)


def _check_independent(name, Psi, M, labels, tol=_DEPENDENCE_TOL):
    """Raise if a column of Psi is (nearly) a combination of the earlier ones (M dense or
    sparse)."""
    G = _project(M, Psi)
    d = np.sqrt(np.diag(G))
    for j, dj in enumerate(d):
        if dj <= 0 or not np.isfinite(dj):
            raise ModeSetError(f"mode set {name!r}: mode {labels[j]} has no mass (zero shape)")
    Gn = G / np.outer(d, d)
    for j in range(1, len(d)):
        rest = _new_part(Gn, j)
        if rest < tol:
            raise ModeSetError(
                f"mode set {name!r}: mode {labels[j]} is a combination of "
                f"{', '.join(labels[:j])} (residual M-norm^2 {rest:.1e}); the set "
                "would be singular. Drop it or pick another DOF"
            )
