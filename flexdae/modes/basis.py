"""The ModeSet: a reduced basis Psi of a structure and what the body layer needs of it
(reduced K and M, frequencies, inertia invariants).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from flexdae.errors import ModeSetError
from flexdae.fem.beam import Beam, condensation_basis
from flexdae.modes.invariants import Invariants
from flexdae.modes.linalg import _check_independent, _project

__all__ = ["ModeSet"]


@dataclass(frozen=True)
class ModeSet:
    """A reduced basis of a beam or structure and everything the body layer needs.

    Attributes
    ----------
    name : str
        The set string it was built from, e.g. ``"1N1C"``.
    structure : Beam or structure (``flexdae.modes.structure``)
        What the set was built on; ``beam`` is the same object for a Beam.
    fixed : tuple[int, ...]
        DOFs held by the reference conditions.
    Psi : ndarray, shape (ndof, m)
        Structure DOFs per unit modal coordinate (rows of held DOFs zero).
    labels : tuple[str, ...]
        One per column, e.g. ``("N1", "RC(2y)")`` or ``("N1", "RC(A.y)")``.
    K, M : ndarray, shape (m, m)
        Reduced stiffness Psi^T K Psi and mass Psi^T M Psi.
    frequencies : ndarray, shape (m,)
        Natural frequencies of the reduced model [rad/s], ascending.
    invariants : Invariants
    condensed : bool
        True for the lumped-mass ``"Nodal"`` set whose massless rotations follow
        the translations through the linear static condensation.
    """

    name: str
    structure: object
    fixed: tuple
    Psi: np.ndarray
    labels: tuple
    K: np.ndarray
    M: np.ndarray
    frequencies: np.ndarray
    invariants: Invariants
    condensed: bool = False

    @property
    def beam(self) -> Beam:
        """The Beam the set was built on; raises ModeSetError for another structure."""
        if isinstance(self.structure, Beam):
            return self.structure
        raise ModeSetError(
            f"mode set {self.name!r} is a mesh body, it has no beam (it was built on a "
            f"{type(self.structure).__name__}); use .structure, and .point_matrix(where) "
            "for its points"
        )

    @property
    def size(self) -> int:
        return self.Psi.shape[1]

    @property
    def massless(self) -> np.ndarray:
        """Which coordinates carry no inertia (a zero row of M: the lumped-mass
        rotations of ``mode_set(beam, "Nodal", rotations="coordinates")``), (m,) bool."""
        if sp.issparse(self.M):
            return abs(sp.csr_array(self.M)).max(axis=1).toarray().ravel() == 0
        return np.abs(self.M).max(axis=1, initial=0.0) == 0

    def node_matrix(self, node: int) -> np.ndarray:
        """E_j, shape (2, m): node ``node``'s body-frame displacement per q_f (beams)."""
        return self.beam.node_selection(node) @ self.Psi

    def point_matrix(self, where) -> tuple[np.ndarray, np.ndarray]:
        """A body point: its reference position and displacement per modal coordinate.

        Parameters
        ----------
        where
            A node number 1..n of a beam; for another structure whatever its
            ``point_rows`` takes (e.g. an interpolation point ``"A"``).

        Returns
        -------
        s0 : ndarray, shape (2,)
            Undeformed position in the body frame [m].
        E : ndarray, shape (2, m)
            Body-frame displacement per unit q_f, E = S Psi.
        """
        if isinstance(self.structure, Beam):
            S = self.structure.node_selection(where)
            s0 = np.array([self.structure.x[where - 1], 0.0])
        else:
            s0, S = self.structure.point_rows(where)
        E = S @ self.Psi
        return np.asarray(s0, dtype=float), E.toarray() if sp.issparse(E) else np.asarray(E)

    def nodal_displacements(self, qf: np.ndarray) -> np.ndarray:
        """Full DOF vector(s) u = Psi q_f; qf shape (..., m) -> (..., ndof)."""
        return np.asarray(qf) @ self.Psi.T

    @property
    def is_beam(self) -> bool:
        return isinstance(self.structure, Beam)

    @functools.cached_property
    def translations(self) -> np.ndarray:
        """Node translations per unit q_f in the body frame, shape (2 n_nodes, m) [m]:
        rows x, y of node 1, then node 2, ... (a beam's x, y rows of Psi; a mesh
        body's mesh nodes, T Psi, with the nodes its couplings eliminated; a scipy
        csr_array for a sparse "Nodal" set, ``SPARSE_NODAL``)."""
        if self.is_beam:
            return np.ascontiguousarray(self.Psi[np.arange(self.Psi.shape[0]) % 3 != 2])
        if sp.issparse(self.Psi):
            return sp.csr_array(self.structure.T @ self.Psi)
        return np.asarray(self.structure.T @ self.Psi)

    @property
    def rotations(self) -> np.ndarray:
        """Nodal rotations per unit q_f, shape (n_nodes, m) for a beam, (0, m) for a
        plane continuum (its nodes have no rotation DOF)."""
        if self.is_beam:
            return self.Psi[2::3]
        return np.zeros((0, self.Psi.shape[1]))

    @property
    def length(self) -> float:
        """The body's size [m]: a beam's length, a mesh's bounding-box diagonal."""
        if self.is_beam:
            return float(self.structure.length)
        return float(self.structure.length_scale)

    @property
    def reference_positions(self) -> np.ndarray:
        """Undeformed node positions in the body frame, shape (n_nodes, 2) [m]."""
        if self.is_beam:
            x = self.structure.x
            return np.column_stack([x, np.zeros_like(x)])
        return np.asarray(self.structure.node_positions(), dtype=float)


def _finish(
    name, structure, fixed, Psi, labels, *, condensed=False, check=True, selection=False
) -> ModeSet:
    """The ModeSet of basis Psi: reduced matrices, frequencies, invariants. ``check``:
    test the columns for independence (not for the unit columns of a "Nodal" set,
    whose massless rotations have no M-norm).

    A beam's invariants are the sums over its mass points (``Invariants.from_points``),
    another structure's follow from its mesh mass matrix (``Invariants.from_mass_matrix``
    with Psi_mesh = T Psi). ``selection``: Psi is a "Nodal" set's unit columns, so
    the products with a structure's sparse matrices stay sparse until the m x m
    results. The reduced frequencies come from a dense eigh of the m x m reduced
    model, also for a "Nodal" set on a mesh (m = its free DOFs: O(m^3)).
    """
    M = structure.mass_matrix()
    K = structure.stiffness()
    if check:
        _check_independent(name, Psi, M, labels)
    P = sp.csr_array(Psi) if selection and not isinstance(structure, Beam) else Psi
    if sp.issparse(Psi):  # a large "Nodal" set on a mesh: everything stays sparse
        return _finish_sparse(name, structure, fixed, P, labels, M, K)
    Mr, Kr = _project(M, P), _project(K, P)
    Mr, Kr = 0.5 * (Mr + Mr.T), 0.5 * (Kr + Kr.T)
    T = condensation_basis(Kr, Mr)  # the identity unless coordinates without mass
    if T.shape[1] == T.shape[0]:  # no massless coordinate: T = I, skip two m^3 products
        lam = sla.eigh(Kr, Mr, eigvals_only=True)
    else:
        lam = sla.eigh(T.T @ Kr @ T, T.T @ Mr @ T, eigvals_only=True)
    freqs = np.sqrt(np.clip(lam, 0.0, None))
    if isinstance(structure, Beam):
        mp = structure.mass_points()
        E = np.einsum("kai,ij->kaj", mp.S, Psi)
        inv = Invariants.from_points(mp.weight, mp.s0, E)
    else:
        inv = Invariants.from_mass_matrix(
            structure.mesh_mass(), structure.mesh_positions(), structure.T @ P
        )
    return ModeSet(name, structure, tuple(fixed), Psi, tuple(labels), Kr, Mr, freqs, inv, condensed)


def _finish_sparse(name, structure, fixed, P, labels, M, K) -> ModeSet:
    """The ModeSet of a "Nodal" set's sparse unit columns P (``SPARSE_NODAL``): K, M,
    Psi and the invariants G, M_ff stay scipy csr_arrays (O(m) memory, none densified);
    ``frequencies`` holds the 6 lowest and the highest natural frequency (shift-invert
    and plain Lanczos, ``scipy.sparse.linalg.eigsh``), not all m (a dense eigh: O(m^3))."""
    import scipy.sparse.linalg as spla

    Mr = sp.csr_array(P.T @ (sp.csr_array(M) @ P))
    Kr = sp.csr_array(P.T @ (sp.csr_array(K) @ P))
    Mr, Kr = sp.csr_array(0.5 * (Mr + Mr.T)), sp.csr_array(0.5 * (Kr + Kr.T))
    if np.any(Mr.diagonal() <= 0):
        raise ModeSetError(
            f"mode set {name!r}: a coordinate without mass on a mesh "
            f"({type(structure).__name__}); the sparse 'Nodal' set needs a positive mass "
            "on every free DOF"
        )
    try:
        low = spla.eigsh(Kr.tocsc(), k=min(6, Kr.shape[0] - 2), M=Mr.tocsc(), sigma=0.0)[0]
        high = spla.eigsh(Kr.tocsc(), k=1, M=Mr.tocsc(), which="LA")[0]
    except (RuntimeError, spla.ArpackError) as e:
        raise ModeSetError(
            f"mode set {name!r}: its natural frequencies did not converge: {e}"
        ) from e
    lam = np.sort(np.concatenate([low, high]))
    freqs = np.sqrt(np.clip(lam, 0.0, None))
    inv = Invariants.from_mass_matrix(
        structure.mesh_mass(), structure.mesh_positions(), structure.T @ P, sparse=True
    )
    return ModeSet(name, structure, tuple(fixed), P, tuple(labels), Kr, Mr, freqs, inv)
