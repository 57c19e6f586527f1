"""Deformation mode sets of a beam or of any planar structure (Craig 1981, ch. 17-19).

Second stage of the pipeline: from a structure (a ``Beam``, or anything with
the structure protocol below, such as a continuum mesh) and its reference
(boundary) conditions, build the reduced basis Psi that maps the body's
elastic coordinates q_f to the structure's DOF vector, ``u = Psi q_f``, and
the floating-frame inertia invariants that make the mass matrix and quadratic
velocity vector a few small products (see ``Invariants``).

Mode kinds (all on the free DOFs, i.e. with the reference conditions held):

- ``N`` normal modes: K phi = w^2 M phi, mass-normalised;
- ``A`` attachment mode of DOF k: K^-1 e_k (unit force at k);
- ``RA`` residual attachment mode: K^-1 e_k - Phi W^-2 Phi^T e_k
  (Craig eq. 19.38), M- and K-orthogonal to the kept normal modes;
- ``C`` constraint mode of DOF b: unit displacement at b, the other boundary
  DOFs held, the interior unloaded (Craig eq. 19.50);
- ``RC`` residual constraint mode: the constraint mode M-orthogonalised
  against the kept normal modes;
- ``F`` foreshortening shape of a pair of the set's other shapes (beams
  only): the axial
  field u_ij = -1/2 int_0^x psi_i' psi_j' dx, which lets a body with
  geometric stiffening bend without spurious membrane strain (``stiffening``);
  pairs (1,1), (1,2), (2,2), ... in the order of the other shapes; a pair
  whose shape is a combination of the shapes before it is skipped (logged at
  INFO) and the next pair taken, e.g. F(N1,N3) in ``"3N1C(17x)5F"``.

A set string combines them: ``"1N1C"``, ``"2N"``, ``"1A"``, ``"3N1A1C"``,
``"Nodal"``, ``"1N1C(5x)1F"``. As in the paper, ``A`` and ``C`` in a set that also has normal
modes mean the residual kinds; ``RA``/``RC`` may be written explicitly. The
DOF of the i-th static mode is the i-th entry of ``attach_dofs`` /
``constraint_dofs``, or is written in parentheses: ``"1N1A(3y)"``,
``"1N1C(A.y)"``.

The structure protocol
----------------------
Besides a ``flexdae.fem.beam.Beam``, every function here takes any object
that provides

- ``ndof`` (int) and ``mass`` (``"consistent"`` or ``"lumped"``);
- ``dof(name) -> int`` (ModeSetError for an unknown name) and
  ``dof_name(i) -> str``, e.g. ``"A.y"`` or ``"17x"``;
- ``stiffness()``, ``mass_matrix()``: shape (ndof, ndof), ndarray or
  scipy.sparse;
- ``rigid_modes()``: shape (ndof, 3), the x translation, y translation and
  rotation by 1 rad about the origin in the structure's DOFs;
- ``mesh_mass()`` (2N, 2N), ``mesh_positions()`` (2N,) [m] and ``T``
  (2N, ndof): the mesh-level mass matrix and node coordinates, interleaved
  [u_0x, u_0y, u_1x, ...], and the map u_mesh = T z from the structure's
  DOFs (``Invariants.from_mass_matrix``);
- ``point_rows(where) -> (s0 (2,), S (2, ndof))``: a material point's
  reference position [m] and the rows giving its displacement
  (``ModeSet.point_matrix``).

Dense or sparse: a beam always takes the dense path (NumPy/LAPACK, K^-1 on
the free DOFs formed once). Another structure whose stiffness matrix is a
scipy.sparse matrix and which has more than ``SPARSE_MIN_DOFS`` DOFs takes
the sparse path: K on the free DOFs sliced sparse and factorised once
(SuperLU, ``scipy.sparse.linalg.splu``) for the static modes, normal modes by
shift-invert Lanczos (``eigsh``, sigma = 0) on that factorisation, M applied
as a sparse product; any other structure takes the dense path.
"""

from __future__ import annotations

import difflib
import functools
import logging
import re
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flexdae.errors import ModeSetError
from flexdae.fem.beam import Beam, condensation_basis, dof_name

log = logging.getLogger(__name__)

ITILDE = np.array([[0.0, -1.0], [1.0, 0.0]])

SIMPLY_SUPPORTED = "simply-supported"
CANTILEVER = "cantilever"

# A structure other than a beam with a sparse stiffness matrix and more DOFs
# than this takes the sparse path (module docstring); smaller ones are dense.
SPARSE_MIN_DOFS = 500
# Condition number (1-norm) above which K on the free DOFs counts as singular.
_COND_MAX = 1e14
# a "Nodal" set on a mesh with more free DOFs keeps its matrices sparse (``_finish_sparse``:
# K, M, Psi and the invariants G, M_ff as scipy csr_arrays; 6 lowest and the highest
# frequencies only), linear in the mesh; at most this many it is dense as before (all
# frequencies by a dense eigh: 7 s at 2319 coordinates, O(m^3))
SPARSE_NODAL = 2000
# What mode_set needs of a structure that is not a Beam (module docstring).
PROTOCOL = (
    "ndof",
    "mass",
    "dof",
    "dof_name",
    "stiffness",
    "mass_matrix",
    "rigid_modes",
    "mesh_mass",
    "mesh_positions",
    "T",
    "point_rows",
)
_EXAMPLE_REFERENCE = "['A.x', 'A.y', 'B.y']"


def _check_structure(where: str, structure) -> None:
    """Raise ModeSetError unless ``structure`` is a Beam or has the whole protocol."""
    if isinstance(structure, Beam):
        return
    missing = [a for a in PROTOCOL if not hasattr(structure, a)]
    if missing:
        raise ModeSetError(
            f"{where}: structure must be a flexdae.Beam or an object providing "
            f"{', '.join(PROTOCOL)} (flexdae.modes.sets module docstring), got "
            f"{structure!r:.80} (missing {', '.join(missing)})"
        )


def _namer(structure):
    """The structure's DOF-name function: index -> name such as ``"2y"`` or ``"A.y"``."""
    if isinstance(structure, Beam):
        return dof_name
    return lambda i: str(structure.dof_name(int(i)))


def _what(structure) -> str:
    """What error messages call the structure."""
    return "beam" if isinstance(structure, Beam) else f"structure ({type(structure).__name__})"


def _dof_examples(structure) -> str:
    """A few of a structure's DOF names, for error messages."""
    name, n = _namer(structure), structure.ndof
    shown = [name(i) for i in range(min(n, 3))]
    return ", ".join(shown) + (f", ..., {name(n - 1)}" if n > 3 else "")


def reference_dofs(structure, conditions) -> tuple[int, ...]:
    """Indices of the DOFs held by the body's reference conditions.

    Parameters
    ----------
    structure : Beam or structure (module docstring)
    conditions : str or sequence of DOF names
        ``"simply-supported"`` (node 1 x, y and node n y held: the body x axis
        runs from node 1 to node n, as in the paper), ``"cantilever"`` (node 1
        x, y, r held: the body frame is tangent at node 1), or an explicit list
        such as ``["1x", "1y", "5y"]``. The two names are beam-only: a
        structure that is not a Beam needs the list, e.g.
        ``["A.x", "A.y", "B.y"]`` (named as ``structure.dof`` reads them).

    Returns
    -------
    tuple of int
        Sorted DOF indices.
    """
    if not isinstance(structure, Beam):
        if not isinstance(conditions, list | tuple):
            named = conditions in (SIMPLY_SUPPORTED, CANTILEVER)
            beam_only = " names beam nodes (node 1 and node n)" if named else ""
            raise ModeSetError(
                f"reference conditions {conditions!r}{beam_only}: a {_what(structure)} is "
                f"not a beam; give an explicit list of DOF names like {_EXAMPLE_REFERENCE} "
                f"(its DOFs are {_dof_examples(structure)})"
            )
        dofs = tuple(sorted({int(structure.dof(c)) for c in conditions}))
        if len(dofs) != len(list(conditions)):
            raise ModeSetError(f"reference conditions {list(conditions)} repeat a DOF")
        return dofs
    n = structure.n_nodes
    if isinstance(conditions, str):
        if conditions == SIMPLY_SUPPORTED:
            conditions = ["1x", "1y", f"{n}y"]
        elif conditions == CANTILEVER:
            conditions = ["1x", "1y", "1r"]
        else:
            close = difflib.get_close_matches(conditions, [SIMPLY_SUPPORTED, CANTILEVER], n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ModeSetError(
                f"reference conditions {conditions!r}{hint}: use 'simply-supported', "
                f"'cantilever' or a list of DOF names like ['1x', '1y', '{n}y']"
            )
    if not isinstance(conditions, list | tuple):
        raise ModeSetError(
            f"reference conditions {conditions!r}: use 'simply-supported', "
            f"'cantilever' or a list of DOF names like ['1x', '1y', '{n}y']"
        )
    dofs = tuple(sorted({structure.dof(c) for c in conditions}))
    if len(dofs) != len(list(conditions)):
        raise ModeSetError(f"reference conditions {list(conditions)} repeat a DOF")
    return dofs


def _rigid_modes(structure) -> np.ndarray:
    """The structure's rigid-body modes, shape (ndof, 3), checked."""
    R = structure.rigid_modes()
    R = R.toarray() if sp.issparse(R) else np.asarray(R, dtype=float)
    if R.shape != (structure.ndof, 3):
        raise ModeSetError(
            f"{_what(structure)}: rigid_modes() must have shape ({structure.ndof}, 3) "
            f"(x translation, y translation, rotation), got {R.shape}"
        )
    return R


def check_restrained(structure, fixed) -> None:
    """Raise ModeSetError unless the held DOFs remove the structure's rigid motion.

    A floating frame already describes the body's rigid motion, so its
    deformation basis must not contain any: the three planar rigid-body
    motions (x, y translation, rotation; for a beam about node 1: u_y = x
    theta, r = theta; for another structure its ``rigid_modes()``, each column
    scaled to a largest entry of 1) restricted to the held DOFs must have
    rank 3. Otherwise the body's mass matrix is singular (a normal mode of
    zero frequency duplicates a frame coordinate) and static modes do not
    exist.
    """
    if isinstance(structure, Beam):
        x = structure.x
        R = np.zeros((structure.ndof, 3))
        R[0::3, 0] = 1.0
        R[1::3, 1] = 1.0
        R[1::3, 2] = x / structure.length
        R[2::3, 2] = 1.0 / structure.length
        example = f"'simply-supported' (1x, 1y, {structure.n_nodes}y) or 'cantilever' (1x, 1y, 1r)"
    else:
        R = _rigid_modes(structure)
        scale = np.abs(R).max(axis=0)
        R = R / np.where(scale > 0, scale, 1.0)
        example = f"the x, y of one point and the y of another: {_EXAMPLE_REFERENCE}"
    held = list(fixed)
    rank = np.linalg.matrix_rank(R[held], tol=1e-9) if held else 0
    if rank < 3:
        free = [
            name
            for name, col in (("x translation", 0), ("y translation", 1), ("rotation", 2))
            if not held or np.abs(R[held][:, col]).max() == 0
        ]
        what = ", ".join(free) if free else "a combination of translation and rotation"
        name = _namer(structure)
        names = ", ".join(name(d) for d in held) or "none"
        raise ModeSetError(
            f"reference conditions ({names}) leave the {_what(structure)} free to move as a "
            f"rigid body ({what}); the body frame already carries that motion, so the mode "
            f"set would be singular. Hold at least 3 DOFs that fix it, e.g. {example}"
        )


@dataclass(frozen=True)
class Invariants:
    """Floating-frame inertia invariants of one body (sums over mass points k).

    With s_k = s0_k + E_k q_f (body frame) and Itilde = [[0,-1],[1,0]]:

    ========  ==========================  ===========
    mass      sum w_k                     [kg]
    c0        sum w_k s0_k                (2,)
    J0        sum w_k s0_k . s0_k         [kg m^2]
    C         sum w_k E_k                 (2, m)
    c_sq      sum w_k E_k^T s0_k          (m,)
    b0        sum w_k E_k^T Itilde s0_k   (m,)
    G         sum w_k E_k^T Itilde E_k    (m, m), skew
    M_ff      sum w_k E_k^T E_k           (m, m)
    ========  ==========================  ===========

    Shabana (Dynamics of Multibody Systems, 2005, sec. 5.5) calls these the
    inertia shape integrals; for lumped masses they are the node sums of the
    paper's eq. (12).
    """

    mass: float
    c0: np.ndarray
    J0: float
    C: np.ndarray
    c_sq: np.ndarray
    b0: np.ndarray
    G: np.ndarray
    M_ff: np.ndarray

    @classmethod
    def from_points(cls, weight, s0, E) -> Invariants:
        """Invariants of points ``weight`` (p,), ``s0`` (p, 2), ``E`` (p, 2, m)."""
        w = np.asarray(weight, float)
        Is0 = s0 @ ITILDE.T
        IE = np.einsum("ab,kbj->kaj", ITILDE, E)
        return cls(
            mass=float(w.sum()),
            c0=w @ s0,
            J0=float(w @ np.einsum("ka,ka->k", s0, s0)),
            C=np.einsum("k,kaj->aj", w, E),
            c_sq=np.einsum("k,kaj,ka->j", w, E, s0),
            b0=np.einsum("k,kaj,ka->j", w, E, Is0),
            G=np.einsum("k,kai,kaj->ij", w, E, IE),
            M_ff=np.einsum("k,kai,kaj->ij", w, E, E),
        )

    @classmethod
    def from_mass_matrix(cls, M, x0, Psi_mesh, sparse: bool = False) -> Invariants:
        """Invariants of a mesh from its mass matrix, node positions and mode shapes.

        With Tr the (2N, 2) translation columns [1, 0, 1, 0, ...] and
        [0, 1, 0, 1, ...] and Itilde_blk the block diagonal of Itilde per node::

            mass = Tr_x^T M Tr_x       c0 = Tr^T M x0       J0 = x0^T M x0
            C = Tr^T M Psi             c_sq = Psi^T M x0    b0 = Psi^T M Itilde_blk x0
            G = Psi^T M Itilde_blk Psi                      M_ff = Psi^T M Psi

        For isoparametric continuum elements this is exact: the consistent
        mass rho int N_a N_b I2 dA commutes with Itilde_blk, and the body's
        position field is interpolated by the same N_a, so the sums of
        ``from_points`` over the element quadrature points collapse into
        these products (Shabana 2005, sec. 5.5). For a lumped (diagonal) M
        they are the node sums of ``from_points`` exactly.

        Parameters
        ----------
        M : ndarray or scipy.sparse matrix, shape (2N, 2N)
            Symmetric mesh mass matrix [kg], DOFs interleaved [u_0x, u_0y, u_1x, ...].
        x0 : ndarray, shape (2N,)
            Node positions in the body frame, interleaved [x_0, y_0, x_1, ...] [m].
        Psi_mesh : ndarray or scipy.sparse matrix, shape (2N, m)
            Node displacements per unit modal coordinate (T Psi).
        sparse : bool
            Keep G and M_ff as scipy csr_arrays (a large "Nodal" set's), not dense.
        """
        x0 = np.asarray(x0, dtype=float)
        M = M if sp.issparse(M) else np.asarray(M, dtype=float)
        n2 = x0.shape[0] if x0.ndim == 1 else -1
        if n2 < 0 or n2 % 2:
            raise ModeSetError(
                "Invariants.from_mass_matrix: x0 must be a 1-D array of interleaved node "
                f"coordinates [x_0, y_0, x_1, ...] (even length), got shape {x0.shape}"
            )
        Psi = Psi_mesh if sp.issparse(Psi_mesh) else np.asarray(Psi_mesh, dtype=float)
        if Psi.ndim != 2 or Psi.shape[0] != n2 or M.shape != (n2, n2):
            raise ModeSetError(
                f"Invariants.from_mass_matrix: M {M.shape}, x0 ({n2},) and Psi_mesh "
                f"{Psi.shape} must be (2N, 2N), (2N,) and (2N, m)"
            )
        Tr = np.zeros((n2, 2))
        Tr[0::2, 0] = 1.0
        Tr[1::2, 1] = 1.0
        Iblk = sp.kron(sp.eye_array(n2 // 2), ITILDE, format="csr")  # Itilde per node

        def dense(A):
            return A.toarray() if sp.issparse(A) else np.asarray(A)

        MTr, MPsi = dense(M @ Tr), M @ Psi  # M symmetric: Tr^T M = (M Tr)^T
        return cls(
            mass=float(Tr[:, 0] @ MTr[:, 0]),
            c0=x0 @ MTr,
            J0=float(x0 @ dense(M @ x0)),
            C=dense((Psi.T @ MTr).T),
            c_sq=dense(MPsi.T @ x0),
            b0=dense(MPsi.T @ (Iblk @ x0)),
            G=(sp.csr_array if sparse else dense)(MPsi.T @ (Iblk @ Psi)),
            M_ff=(sp.csr_array if sparse else dense)(MPsi.T @ Psi),
        )

    @classmethod
    def rigid(cls, mass: float, inertia: float, center_of_mass=(0.0, 0.0)) -> Invariants:
        """A rigid body of ``inertia`` about its centre of mass [kg m^2], which sits at
        ``center_of_mass`` (x, y) [m] in the body frame: c0 = m c, J0 = J + m |c|^2
        (parallel axes, Shabana 2005 sec. 5.5)."""
        z = np.zeros((0,))
        c = np.asarray(center_of_mass, dtype=float).reshape(2)
        return cls(
            mass=float(mass),
            c0=float(mass) * c,
            J0=float(inertia) + float(mass) * float(c @ c),
            C=np.zeros((2, 0)),
            c_sq=z,
            b0=z,
            G=np.zeros((0, 0)),
            M_ff=np.zeros((0, 0)),
        )


@dataclass(frozen=True)
class ModeSet:
    """A reduced basis of a beam or structure and everything the body layer needs.

    Attributes
    ----------
    name : str
        The set string it was built from, e.g. ``"1N1C"``.
    structure : Beam or structure (module docstring)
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


# --------------------------------------------------------------------------
# The individual mode kinds
# --------------------------------------------------------------------------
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


def normal_modes(structure, fixed, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The n lowest mass-normalised normal modes and their frequencies.

    Lumped mass makes a beam's rotations massless; the eigenproblem is solved
    on the exactly condensed model (see ``fe.condensation_basis``) and the
    modes expanded back, so Phi^T M Phi = I on the full DOFs. On the sparse
    path (module docstring) shift-invert Lanczos (``eigsh``, sigma = 0) finds
    them on the factorised K; massless DOFs need no condensation there (their
    infinite eigenvalues map to 0).

    Parameters
    ----------
    structure : Beam or structure (module docstring)
    fixed : sequence of int
        Held DOFs (``reference_dofs``).
    n : int
        Number of modes.

    Returns
    -------
    Phi : ndarray, shape (ndof, n)
        Mass-normalised, ascending in frequency, largest entry of each positive.
    omega : ndarray, shape (n,) [rad/s]
    """
    p = _Problem(structure, fixed)
    return _normal_modes(p, n)


def _normal_modes(p: _Problem, n: int):
    if p.sparse:
        K, M = p.K, p.M
        n_mass = int(np.count_nonzero(np.asarray(abs(M).sum(axis=1)).ravel()))
        if n > n_mass:
            raise ModeSetError(
                f"{n} normal modes asked for, but the {p.what} has only {n_mass} "
                "DOFs with mass under these reference conditions"
            )
        if n == 0:
            return np.zeros((p.structure.ndof, 0)), np.zeros(0)
        if n < n_mass - 1:
            return _normal_modes_sparse(p, n)
        K, M = K.toarray(), M.toarray()  # (nearly) all modes: Lanczos cannot; dense eigh
    else:
        K, M = p.K, p.M
    T = condensation_basis(K, M)
    Kc, Mc = T.T @ K @ T, T.T @ M @ T
    if n > Kc.shape[0]:
        raise ModeSetError(
            f"{n} normal modes asked for, but the {p.what} has only {Kc.shape[0]} "
            "DOFs with mass under these reference conditions"
        )
    if n == 0:
        return np.zeros((p.structure.ndof, 0)), np.zeros(0)
    lam, V = sla.eigh(Kc, Mc, subset_by_index=[0, n - 1])
    if lam[0] < -1e-8 * max(1.0, abs(lam[-1])):
        raise ModeSetError(f"negative eigenvalue {lam[0]:.3e}: K is not positive")
    omega = np.sqrt(np.clip(lam, 0.0, None))
    Phi = T @ V
    _fix_signs(Phi)
    return p.expand(Phi), omega


def _fix_signs(Phi: np.ndarray) -> None:
    """Deterministic sign, in place: each column's largest entry positive."""
    for j in range(Phi.shape[1]):
        k = np.argmax(np.abs(Phi[:, j]))
        if Phi[k, j] < 0:
            Phi[:, j] *= -1


def _normal_modes_sparse(p: _Problem, n: int):
    """The n lowest modes by shift-invert Lanczos on the factorised K (sigma = 0).

    ARPACK's mode 3 with the M inner product (Ericsson & Ruhe 1980): the
    eigenvalues of K^-1 M of largest magnitude are 1 / w^2 of the lowest
    modes; converged to machine precision (tol 0), from a fixed start vector
    so that the result is reproducible. The vectors are M-normalised again
    and sorted ascending.
    """
    lu = p.factor()
    nf = p.free.size
    op = spla.LinearOperator((nf, nf), matvec=lu.solve, matmat=lu.solve, dtype=float)
    v0 = np.random.default_rng(0).standard_normal(nf)
    t0 = time.perf_counter()
    try:
        lam, V = spla.eigsh(p.K, k=n, M=p.M, sigma=0.0, which="LM", OPinv=op, v0=v0, tol=0.0)
    except spla.ArpackNoConvergence as e:
        raise ModeSetError(
            f"{n} normal modes of the {p.what} ({nf} free DOFs): the shift-invert Lanczos "
            f"iteration (eigsh) did not converge ({e}); ask for fewer modes"
        ) from None
    order = np.argsort(lam)
    lam, V = lam[order], V[:, order]
    log.debug(
        "%s: %d normal modes on %d free DOFs by eigsh (shift-invert) in %.3f s",
        p.what,
        n,
        nf,
        time.perf_counter() - t0,
    )
    if lam[0] < -1e-8 * max(1.0, abs(lam[-1])):
        raise ModeSetError(f"negative eigenvalue {lam[0]:.3e}: K is not positive")
    V = V / np.sqrt(np.einsum("ij,ij->j", V, p.M @ V))
    _fix_signs(V)
    return p.expand(V), np.sqrt(np.clip(lam, 0.0, None))


def attachment_mode(structure, fixed, dof) -> np.ndarray:
    """Static deflection under a unit force at ``dof`` (Craig eq. 17.3), shape (ndof,)."""
    p = _Problem(structure, fixed)
    return _attachment(p, structure.dof(dof))


def _attachment(p: _Problem, dof: int) -> np.ndarray:
    k = p.local(dof, "attachment")
    if p.sparse:
        e = np.zeros(p.free.size)
        e[k] = 1.0
        return p.expand(p.factor().solve(e))
    return p.expand(p.flexibility()[:, k])


def residual_attachment_mode(structure, fixed, dof, Phi, omega) -> np.ndarray:
    """K^-1 e_k - Phi W^-2 Phi^T e_k (Craig eq. 19.38), shape (ndof,)."""
    p = _Problem(structure, fixed)
    return _residual_attachment(p, structure.dof(dof), Phi, omega)


def _residual_attachment(p: _Problem, dof: int, Phi, omega) -> np.ndarray:
    psi = _attachment(p, dof)
    if Phi.shape[1]:
        psi = psi - Phi @ (Phi[dof, :] / omega**2)
    return psi


def constraint_mode(structure, fixed, dof, others=()) -> np.ndarray:
    """Unit displacement at ``dof``, the other boundary DOFs held, interior unloaded.

    The boundary is ``fixed`` plus ``others`` (the other constraint-mode DOFs of
    the set). Craig eq. 19.50: psi_i = -K_ii^-1 K_ib.
    """
    p = _Problem(structure, fixed)
    return _constraint(p, structure.dof(dof), [structure.dof(o) for o in others])


def _constraint(p: _Problem, dof: int, others) -> np.ndarray:
    b = p.local(dof, "constraint")
    bset = {b} | {p.local(o, "constraint") for o in others}
    psi = np.zeros(p.free.size)
    psi[b] = 1.0
    if p.sparse:
        interior, lu = p.interior_factor(bset, dof)
        if interior.size:
            Kib = sp.csr_array(p.K[:, [b]])[interior].toarray().ravel()
            psi[interior] = -lu.solve(Kib)
        return p.expand(psi)
    interior = np.array([i for i in range(p.free.size) if i not in bset])
    if interior.size:
        Kii = p.K[np.ix_(interior, interior)]
        if np.linalg.cond(Kii) > _COND_MAX:
            raise ModeSetError(
                f"constraint mode at {p.name(dof)}: with the boundary DOFs held the "
                "interior can still move freely (singular K_ii); the reference "
                "conditions must restrain rigid motion"
            )
        psi[interior] = -np.linalg.solve(Kii, p.K[interior, b])
    return p.expand(psi)


def _residual_constraint(p: _Problem, dof: int, others, Phi) -> np.ndarray:
    psi = _constraint(p, dof, others)
    if Phi.shape[1]:
        if p.sparse:
            Mpsi = np.zeros(p.structure.ndof)
            Mpsi[p.free] = p.M @ psi[p.free]
        else:
            Mfull = np.zeros((p.structure.ndof, p.structure.ndof))
            Mfull[np.ix_(p.free, p.free)] = p.M
            Mpsi = Mfull @ psi
        psi = psi - Phi @ (Phi.T @ Mpsi)
    return psi


# --------------------------------------------------------------------------
# Named sets
# --------------------------------------------------------------------------
_TOKEN = re.compile(r"(\d+)(RA|RC|N|A|C|F)(?:\(([^)]*)\))?", re.IGNORECASE)


def parse_set(spec: str) -> list[tuple[str, int, list[str]]]:
    """Parse a set string into (kind, count, dofs) tokens.

    >>> parse_set("1N1A(3y)")
    [('N', 1, []), ('A', 1, ['3y'])]
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ModeSetError(f"mode set {spec!r} must be a non-empty string like '1N1C'")
    s = spec.strip().replace(" ", "")
    if s.lower() == "nodal":
        return [("Nodal", 0, [])]
    pos, tokens = 0, []
    for m in _TOKEN.finditer(s):
        if m.start() != pos:
            break
        kind = m.group(2).upper()
        count = int(m.group(1))
        dofs = [d for d in (m.group(3) or "").split(",") if d]
        if count < 1:
            raise ModeSetError(f"mode set {spec!r}: count of {kind} must be >= 1")
        if dofs and kind == "F":
            raise ModeSetError(
                f"mode set {spec!r}: foreshortening shapes {count}F take no DOFs; they "
                "follow the set's other shapes"
            )
        if dofs and len(dofs) != count:
            raise ModeSetError(
                f"mode set {spec!r}: {count}{kind} lists {len(dofs)} DOFs, need {count}"
            )
        tokens.append((kind, count, dofs))
        pos = m.end()
    if pos != len(s) or not tokens:
        raise ModeSetError(
            f"mode set {spec!r} does not parse at {s[pos:]!r}: write counts and kinds, "
            "e.g. '1N1C', '2N', '1A', '3N1A(2y)', or 'Nodal' (N normal, A attachment, "
            "C constraint, RA/RC residual attachment/constraint, F foreshortening)"
        )
    kinds = [k for k, _, _ in tokens]
    if len(set(kinds)) != len(kinds):
        raise ModeSetError(f"mode set {spec!r} names a kind twice; combine the counts")
    return tokens


def _pick(dofs, default, count, kind, spec, beam=True):
    if dofs:
        return dofs
    one, two = ("2y", "2y,5x") if beam else ("A.y", "A.y,B.x")
    if isinstance(default, str | int | np.integer):
        default = [default]
    elif isinstance(default, list | tuple):
        default = list(default)
    else:
        raise ModeSetError(
            f"mode set {spec!r}: the DOFs of the {kind} modes must be a list of DOF names "
            f"like ['{one}'], got {default!r}"
        )
    if len(default) < count:
        raise ModeSetError(
            f"mode set {spec!r}: {count} {kind} modes need {count} DOFs, but only "
            f"{default} were given; write them as e.g. '{count}{kind[0]}({two})'"
        )
    return default[:count]


# The beam defaults of attach_dofs / constraint_dofs: a structure that is not a
# beam has no DOF "2y", so mode_set asks for the DOFs when these are left as they are.
_BEAM_ATTACH = ("2y",)
_BEAM_CONSTRAINT = ("2y",)


def mode_set(
    structure,
    spec: str,
    *,
    reference=SIMPLY_SUPPORTED,
    attach_dofs=_BEAM_ATTACH,
    constraint_dofs=_BEAM_CONSTRAINT,
    rotations: str = "condensed",
) -> ModeSet:
    """Build a named mode set.

    Parameters
    ----------
    structure : Beam or structure (module docstring)
        A beam, or e.g. a continuum mesh with interpolation points.
    spec : str
        ``"Nodal"`` or counts and kinds, e.g. ``"1N1C"`` (see module docstring).
        ``"Nodal"`` is the identity on the free DOFs: the body layer's matrices
        are dense m x m, so on a mesh of several thousand DOFs it is
        memory-bound (and its frequencies come from a dense m x m eigh).
    reference : str or list of DOF names
        Reference conditions of the body frame (see ``reference_dofs``); a
        structure that is not a beam needs the list, e.g. ``["A.x", "A.y", "B.y"]``.
    attach_dofs, constraint_dofs : sequence of DOF names
        DOFs of the attachment / constraint modes, in order (default ``("2y",)``
        on a beam; another structure needs them given, here or in the set string).
    rotations : {"condensed", "coordinates"}
        ``"Nodal"`` on a lumped-mass beam only: the massless nodal rotations are
        condensed out linearly (``fe.condensation_basis``, default: exact for the
        linear beam) or kept as coordinates without inertia (needed by the exact
        beam theory; the DAE treats them as algebraic, ``equations.massless_rows``).
        Ignored for other structures (a continuum's lumped mass has no massless DOF).

    Raises
    ------
    ModeSetError
        Unparseable set, too many modes, a static mode on a held DOF, a free
        (singular) structure for static modes, dependent/duplicate shapes, or
        F shapes or named reference conditions on a structure that is not a beam.
    """
    _check_structure("mode_set", structure)
    is_beam = isinstance(structure, Beam)
    tokens = parse_set(spec)
    if not is_beam and any(k == "F" for k, _, _ in tokens):
        raise ModeSetError(
            f"mode set {spec!r}: foreshortening shapes (F) are beam-only (the axial field "
            "-1/2 int psi_i' psi_j' dx along a beam's axis), and this is a mesh body "
            f"({type(structure).__name__}); drop the F token"
        )
    fixed = reference_dofs(structure, reference)
    check_restrained(structure, fixed)
    p = _Problem(structure, fixed)
    if rotations not in ("condensed", "coordinates"):
        raise ModeSetError(
            f"mode_set: rotations must be 'condensed' or 'coordinates', got {rotations!r}"
        )
    if tokens[0][0] == "Nodal":
        condense = is_beam and structure.mass == "lumped" and rotations == "condensed"
        if not condense:
            order = np.arange(p.free.size) if is_beam else _banded_order(p)
            if is_beam or p.free.size <= SPARSE_NODAL:
                Psi = p.expand(np.eye(p.free.size))[:, order]
            else:  # unit columns, kept sparse (``SPARSE_NODAL``)
                m = p.free.size
                Psi = sp.csr_array(
                    (np.ones(m), (p.free[order], np.arange(m))), shape=(structure.ndof, m)
                )
            labels = [p.name(d) for d in p.free[order]]
            # unit columns are independent; a beam's consistent set is checked as
            # it always was, a large mesh's is not (m lstsq of up to m x m)
            check = is_beam and structure.mass == "consistent"
            return _finish("Nodal", structure, fixed, Psi, labels, check=check, selection=True)
        T = condensation_basis(p.K, p.M)
        kept = np.flatnonzero(np.any(T != 0, axis=1) & np.isclose(np.abs(T).max(axis=1), 1.0))
        kept = [i for i in kept if np.count_nonzero(T[i]) == 1]
        labels = [dof_name(p.free[i]) for i in kept]
        Psi = p.expand(T)
        return _finish("Nodal", structure, fixed, Psi, labels, condensed=True)
    counts = {k: (c, d) for k, c, d in tokens}
    n_normal = counts.get("N", (0, []))[0]
    try:
        Phi, omega = _normal_modes(p, n_normal)
    except ModeSetError as e:
        raise ModeSetError(f"mode set {spec!r}: {e}") from None
    cols, labels = [Phi], [f"N{j + 1}" for j in range(n_normal)]
    for kind in ("A", "RA", "C", "RC"):
        if kind not in counts:
            continue
        count, dofs = counts[kind]
        residual = kind.startswith("R") or n_normal > 0
        base = kind[-1]
        what = "attachment" if base == "A" else "constraint"
        default = attach_dofs if base == "A" else constraint_dofs
        if not is_beam and not dofs and (default is _BEAM_ATTACH or default is _BEAM_CONSTRAINT):
            option = "attach_dofs" if base == "A" else "constraint_dofs"
            raise ModeSetError(
                f"mode set {spec!r}: name the DOFs of the {what} modes of a "
                f"{_what(structure)}, e.g. '{count}{kind}(A.y)' or {option}=['A.y'] (its "
                f"DOFs are {_dof_examples(structure)}); the default {default} is a beam's"
            )
        names = _pick(dofs, default, count, what, spec, beam=is_beam)
        idx = [structure.dof(d) for d in names]
        if len(set(idx)) != len(idx):
            raise ModeSetError(f"mode set {spec!r}: DOFs {names} repeat a DOF")
        for d in idx:
            others = [o for o in idx if o != d]
            if base == "A":
                psi = _residual_attachment(p, d, Phi, omega) if residual else _attachment(p, d)
            else:
                psi = (
                    _residual_constraint(p, d, others, Phi)
                    if residual
                    else _constraint(p, d, others)
                )
            cols.append(psi[:, None])
            labels.append(f"{'R' if residual else ''}{base}({p.name(d)})")
    if "F" in counts:
        Fs, flabels = _foreshortening_shapes(p, np.hstack(cols), labels, counts["F"][0], spec)
        cols.append(Fs)
        labels += flabels
    Psi = np.hstack(cols)
    return _finish(spec, structure, fixed, Psi, labels)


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


def craig_bampton(structure, interface, n_normal: int, *, reference=SIMPLY_SUPPORTED) -> ModeSet:
    """Craig-Bampton set: fixed-interface normal modes plus constraint modes.

    The normal modes are computed with the reference DOFs *and* the interface
    DOFs held; one constraint mode per interface DOF (Craig & Bampton 1968).

    Parameters
    ----------
    structure : Beam or structure (module docstring)
    interface : list of DOF names
        E.g. ``["5x", "5y"]`` on a beam, ``["A.x", "A.y", "B.x", "B.y"]`` on a mesh.
    n_normal : int
        Number of fixed-interface normal modes.
    reference : str or list of DOF names
        As in ``mode_set`` (a list for a structure that is not a beam).
    """
    _check_structure("craig_bampton", structure)
    example = "['5x']" if isinstance(structure, Beam) else "['A.x', 'A.y']"
    if isinstance(interface, str) or not isinstance(interface, list | tuple) or not interface:
        raise ModeSetError(
            f"craig_bampton: interface must be a non-empty list of DOF names like {example}, "
            f"got {interface!r}"
        )
    if (
        isinstance(n_normal, bool | np.bool_)
        or not isinstance(n_normal, int | np.integer)
        or n_normal < 0
    ):
        raise ModeSetError(f"craig_bampton: n_normal must be an integer >= 0, got {n_normal!r}")
    fixed = reference_dofs(structure, reference)
    check_restrained(structure, fixed)
    idx = [structure.dof(d) for d in interface]
    if len(set(idx)) != len(idx):
        raise ModeSetError(f"craig_bampton: interface {list(interface)} repeats a DOF")
    p_fixed = _Problem(structure, tuple(sorted(set(fixed) | set(idx))))
    Phi, _ = _normal_modes(p_fixed, n_normal)
    p = _Problem(structure, fixed)
    cols = [Phi] + [_constraint(p, d, [o for o in idx if o != d])[:, None] for d in idx]
    labels = [f"N{j + 1}" for j in range(n_normal)] + [f"C({p.name(d)})" for d in idx]
    return _finish(f"CB{n_normal}N", structure, fixed, np.hstack(cols), labels)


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
