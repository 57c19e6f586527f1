"""Deformation mode sets of a beam (Craig 1981, ch. 17-19).

Second stage of the pipeline: from a Beam and its reference (boundary)
conditions, build the reduced basis Psi that maps the body's elastic
coordinates q_f to the full nodal DOF vector, ``u = Psi q_f``, and the
floating-frame inertia invariants that make the mass matrix and quadratic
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
- ``F`` foreshortening shape of a pair of the set's other shapes: the axial
  field u_ij = -1/2 int_0^x psi_i' psi_j' dx, which lets a body with
  geometric stiffening bend without spurious membrane strain (``stiffening``);
  pairs (1,1), (1,2), (2,2), ... in the order of the other shapes; a pair
  whose shape is a combination of the shapes before it is skipped (logged at
  INFO) and the next pair taken, e.g. F(N1,N3) in ``"3N1C(17x)5F"``.

A set string combines them: ``"1N1C"``, ``"2N"``, ``"1A"``, ``"3N1A1C"``,
``"Nodal"``, ``"1N1C(5x)1F"``. As in the paper, ``A`` and ``C`` in a set that also has normal
modes mean the residual kinds; ``RA``/``RC`` may be written explicitly. The
DOF of the i-th static mode is the i-th entry of ``attach_dofs`` /
``constraint_dofs``, or is written in parentheses: ``"1N1A(3y)"``.
"""

from __future__ import annotations

import difflib
import logging
import re
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from flexdae.errors import ModeSetError
from flexdae.fem.beam import Beam, condensation_basis, dof_name

log = logging.getLogger(__name__)

ITILDE = np.array([[0.0, -1.0], [1.0, 0.0]])

SIMPLY_SUPPORTED = "simply-supported"
CANTILEVER = "cantilever"


def reference_dofs(beam: Beam, conditions) -> tuple[int, ...]:
    """Indices of the DOFs held by the body's reference conditions.

    Parameters
    ----------
    conditions : str or sequence of DOF names
        ``"simply-supported"`` (node 1 x, y and node n y held: the body x axis
        runs from node 1 to node n, as in the paper), ``"cantilever"`` (node 1
        x, y, r held: the body frame is tangent at node 1), or an explicit list
        such as ``["1x", "1y", "5y"]``.
    """
    n = beam.n_nodes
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
    dofs = tuple(sorted({beam.dof(c) for c in conditions}))
    if len(dofs) != len(list(conditions)):
        raise ModeSetError(f"reference conditions {list(conditions)} repeat a DOF")
    return dofs


def check_restrained(beam: Beam, fixed) -> None:
    """Raise ModeSetError unless the held DOFs remove the beam's rigid motion.

    A floating frame already describes the body's rigid motion, so its
    deformation basis must not contain any: the three planar rigid-body
    motions (x, y translation, rotation about node 1: u_y = x theta, r = theta)
    restricted to the held DOFs must have rank 3. Otherwise the body's mass
    matrix is singular (a normal mode of zero frequency duplicates a frame
    coordinate) and static modes do not exist.
    """
    x = beam.x
    R = np.zeros((beam.ndof, 3))
    R[0::3, 0] = 1.0
    R[1::3, 1] = 1.0
    R[1::3, 2] = x / beam.length
    R[2::3, 2] = 1.0 / beam.length
    held = list(fixed)
    rank = np.linalg.matrix_rank(R[held], tol=1e-9) if held else 0
    if rank < 3:
        free = [
            name
            for name, col in (("x translation", 0), ("y translation", 1), ("rotation", 2))
            if not held or np.abs(R[held][:, col]).max() == 0
        ]
        what = ", ".join(free) if free else "a combination of translation and rotation"
        names = ", ".join(dof_name(d) for d in held) or "none"
        raise ModeSetError(
            f"reference conditions ({names}) leave the beam free to move as a rigid body "
            f"({what}); the body frame already carries that motion, so the mode set would "
            "be singular. Hold at least 3 DOFs that fix it, e.g. 'simply-supported' "
            f"(1x, 1y, {beam.n_nodes}y) or 'cantilever' (1x, 1y, 1r)"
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
    def rigid(cls, mass: float, inertia: float) -> Invariants:
        """A rigid body whose frame sits at its centre of mass."""
        z = np.zeros((0,))
        return cls(
            mass=float(mass),
            c0=np.zeros(2),
            J0=float(inertia),
            C=np.zeros((2, 0)),
            c_sq=z,
            b0=z,
            G=np.zeros((0, 0)),
            M_ff=np.zeros((0, 0)),
        )


@dataclass(frozen=True)
class ModeSet:
    """A reduced basis of a beam and everything the body layer needs.

    Attributes
    ----------
    name : str
        The set string it was built from, e.g. ``"1N1C"``.
    beam : Beam
    fixed : tuple[int, ...]
        DOFs held by the reference conditions.
    Psi : ndarray, shape (ndof, m)
        Nodal displacements per unit modal coordinate (rows of held DOFs zero).
    labels : tuple[str, ...]
        One per column, e.g. ``("N1", "RC(2y)")``.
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
    beam: Beam
    fixed: tuple
    Psi: np.ndarray
    labels: tuple
    K: np.ndarray
    M: np.ndarray
    frequencies: np.ndarray
    invariants: Invariants
    condensed: bool = False

    @property
    def size(self) -> int:
        return self.Psi.shape[1]

    @property
    def massless(self) -> np.ndarray:
        """Which coordinates carry no inertia (a zero row of M: the lumped-mass
        rotations of ``mode_set(beam, "Nodal", rotations="coordinates")``), (m,) bool."""
        return np.abs(self.M).max(axis=1, initial=0.0) == 0

    def node_matrix(self, node: int) -> np.ndarray:
        """E_j, shape (2, m): node ``node``'s body-frame displacement per q_f."""
        return self.beam.node_selection(node) @ self.Psi

    def nodal_displacements(self, qf: np.ndarray) -> np.ndarray:
        """Full nodal DOF vector(s) u = Psi q_f; qf shape (..., m) -> (..., ndof)."""
        return np.asarray(qf) @ self.Psi.T


# --------------------------------------------------------------------------
# The individual mode kinds
# --------------------------------------------------------------------------
class _Problem:
    """K and M of the beam restricted to its free DOFs (reference conditions held)."""

    def __init__(self, beam: Beam, fixed):
        self.beam = beam
        self.fixed = tuple(fixed)
        self.free = np.setdiff1d(np.arange(beam.ndof), self.fixed)
        Kfull, Mfull = beam.stiffness(), beam.mass_matrix()
        self.K = Kfull[np.ix_(self.free, self.free)]
        self.M = Mfull[np.ix_(self.free, self.free)]
        self._where = {d: i for i, d in enumerate(self.free)}
        self._Kinv = None

    def expand(self, psi_free: np.ndarray) -> np.ndarray:
        out = np.zeros((self.beam.ndof,) + psi_free.shape[1:])
        out[self.free] = psi_free
        return out

    def local(self, dof: int, kind: str) -> int:
        if dof not in self._where:
            raise ModeSetError(
                f"{kind} mode at DOF {dof_name(dof)}: that DOF is held by the "
                f"reference conditions ({', '.join(dof_name(d) for d in self.fixed)})"
            )
        return self._where[dof]

    def flexibility(self) -> np.ndarray:
        """K^-1 on the free DOFs; raises if the conditions leave rigid motion."""
        if self._Kinv is None:
            cond = np.linalg.cond(self.K)
            held = ", ".join(dof_name(d) for d in self.fixed)
            if not np.isfinite(cond) or cond > 1e14:
                raise ModeSetError(
                    "static modes need a stiffness matrix that is not singular, but "
                    f"the reference conditions ({held or 'none'}) "
                    "leave the beam free to move as a rigid body (cond(K) = "
                    f"{cond:.2e}); hold at least node 1 x, y and one more DOF"
                )
            self._Kinv = np.linalg.inv(self.K)
        return self._Kinv


def normal_modes(beam: Beam, fixed, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The n lowest mass-normalised normal modes and their frequencies.

    Lumped mass makes the rotations massless; the eigenproblem is solved on the
    exactly condensed model (see ``fe.condensation_basis``) and the modes
    expanded back, so Phi^T M Phi = I on the full DOFs.

    Returns
    -------
    Phi : ndarray, shape (ndof, n)
    omega : ndarray, shape (n,) [rad/s]
    """
    p = _Problem(beam, fixed)
    return _normal_modes(p, n)


def _normal_modes(p: _Problem, n: int):
    T = condensation_basis(p.K, p.M)
    Kc, Mc = T.T @ p.K @ T, T.T @ p.M @ T
    if n > Kc.shape[0]:
        raise ModeSetError(
            f"{n} normal modes asked for, but the beam has only {Kc.shape[0]} "
            "DOFs with mass under these reference conditions"
        )
    if n == 0:
        return np.zeros((p.beam.ndof, 0)), np.zeros(0)
    lam, V = sla.eigh(Kc, Mc, subset_by_index=[0, n - 1])
    if lam[0] < -1e-8 * max(1.0, abs(lam[-1])):
        raise ModeSetError(f"negative eigenvalue {lam[0]:.3e}: K is not positive")
    omega = np.sqrt(np.clip(lam, 0.0, None))
    Phi = T @ V
    # deterministic sign: largest translation entry positive
    for j in range(n):
        k = np.argmax(np.abs(Phi[:, j]))
        if Phi[k, j] < 0:
            Phi[:, j] *= -1
    return p.expand(Phi), omega


def attachment_mode(beam: Beam, fixed, dof) -> np.ndarray:
    """Static deflection under a unit force at ``dof`` (Craig eq. 17.3), shape (ndof,)."""
    p = _Problem(beam, fixed)
    return _attachment(p, beam.dof(dof))


def _attachment(p: _Problem, dof: int) -> np.ndarray:
    k = p.local(dof, "attachment")
    return p.expand(p.flexibility()[:, k])


def residual_attachment_mode(beam: Beam, fixed, dof, Phi, omega) -> np.ndarray:
    """K^-1 e_k - Phi W^-2 Phi^T e_k (Craig eq. 19.38), shape (ndof,)."""
    p = _Problem(beam, fixed)
    return _residual_attachment(p, beam.dof(dof), Phi, omega)


def _residual_attachment(p: _Problem, dof: int, Phi, omega) -> np.ndarray:
    psi = _attachment(p, dof)
    if Phi.shape[1]:
        psi = psi - Phi @ (Phi[dof, :] / omega**2)
    return psi


def constraint_mode(beam: Beam, fixed, dof, others=()) -> np.ndarray:
    """Unit displacement at ``dof``, the other boundary DOFs held, interior unloaded.

    The boundary is ``fixed`` plus ``others`` (the other constraint-mode DOFs of
    the set). Craig eq. 19.50: psi_i = -K_ii^-1 K_ib.
    """
    p = _Problem(beam, fixed)
    return _constraint(p, beam.dof(dof), [beam.dof(o) for o in others])


def _constraint(p: _Problem, dof: int, others) -> np.ndarray:
    b = p.local(dof, "constraint")
    bset = {b} | {p.local(o, "constraint") for o in others}
    interior = np.array([i for i in range(p.free.size) if i not in bset])
    psi = np.zeros(p.free.size)
    psi[b] = 1.0
    if interior.size:
        Kii = p.K[np.ix_(interior, interior)]
        if np.linalg.cond(Kii) > 1e14:
            raise ModeSetError(
                f"constraint mode at {dof_name(dof)}: with the boundary DOFs held the "
                "interior can still move freely (singular K_ii); the reference "
                "conditions must restrain rigid motion"
            )
        psi[interior] = -np.linalg.solve(Kii, p.K[interior, b])
    return p.expand(psi)


def _residual_constraint(p: _Problem, dof: int, others, Phi) -> np.ndarray:
    psi = _constraint(p, dof, others)
    if Phi.shape[1]:
        Mfull = np.zeros((p.beam.ndof, p.beam.ndof))
        Mfull[np.ix_(p.free, p.free)] = p.M
        psi = psi - Phi @ (Phi.T @ (Mfull @ psi))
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


def _pick(dofs, default, count, kind, spec):
    if dofs:
        return dofs
    if isinstance(default, str | int | np.integer):
        default = [default]
    elif isinstance(default, list | tuple):
        default = list(default)
    else:
        raise ModeSetError(
            f"mode set {spec!r}: the DOFs of the {kind} modes must be a list of DOF names "
            f"like ['2y'], got {default!r}"
        )
    if len(default) < count:
        raise ModeSetError(
            f"mode set {spec!r}: {count} {kind} modes need {count} DOFs, but only "
            f"{default} were given; write them as e.g. '{count}{kind[0]}(2y,5x)'"
        )
    return default[:count]


def mode_set(
    beam: Beam,
    spec: str,
    *,
    reference=SIMPLY_SUPPORTED,
    attach_dofs=("2y",),
    constraint_dofs=("2y",),
    rotations: str = "condensed",
) -> ModeSet:
    """Build a named mode set.

    Parameters
    ----------
    beam : Beam
    spec : str
        ``"Nodal"`` or counts and kinds, e.g. ``"1N1C"`` (see module docstring).
    reference : str or list of DOF names
        Reference conditions of the body frame (see ``reference_dofs``).
    attach_dofs, constraint_dofs : sequence of DOF names
        DOFs of the attachment / constraint modes, in order.
    rotations : {"condensed", "coordinates"}
        ``"Nodal"`` with lumped mass only: the massless nodal rotations are
        condensed out linearly (``fe.condensation_basis``, default: exact for the
        linear beam) or kept as coordinates without inertia (needed by the exact
        beam theory; the DAE treats them as algebraic, ``equations.massless_rows``).

    Raises
    ------
    ModeSetError
        Unparseable set, too many modes, a static mode on a held DOF, a free
        (singular) beam for static modes, or dependent/duplicate shapes.
    """
    if not isinstance(beam, Beam):
        raise ModeSetError(f"mode_set: beam must be a flexdae.Beam, got {beam!r}")
    tokens = parse_set(spec)
    fixed = reference_dofs(beam, reference)
    check_restrained(beam, fixed)
    p = _Problem(beam, fixed)
    if rotations not in ("condensed", "coordinates"):
        raise ModeSetError(
            f"mode_set: rotations must be 'condensed' or 'coordinates', got {rotations!r}"
        )
    if tokens[0][0] == "Nodal":
        condense = beam.mass == "lumped" and rotations == "condensed"
        if not condense:
            Psi = p.expand(np.eye(p.free.size))
            labels = [dof_name(d) for d in p.free]
            return _finish("Nodal", beam, fixed, Psi, labels, check=beam.mass == "consistent")
        T = condensation_basis(p.K, p.M)
        kept = np.flatnonzero(np.any(T != 0, axis=1) & np.isclose(np.abs(T).max(axis=1), 1.0))
        kept = [i for i in kept if np.count_nonzero(T[i]) == 1]
        labels = [dof_name(p.free[i]) for i in kept]
        Psi = p.expand(T)
        return _finish("Nodal", beam, fixed, Psi, labels, condensed=True)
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
        names = _pick(
            dofs,
            attach_dofs if base == "A" else constraint_dofs,
            count,
            "attachment" if base == "A" else "constraint",
            spec,
        )
        idx = [beam.dof(d) for d in names]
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
            labels.append(f"{'R' if residual else ''}{base}({dof_name(d)})")
    if "F" in counts:
        Fs, flabels = _foreshortening_shapes(p, np.hstack(cols), labels, counts["F"][0], spec)
        cols.append(Fs)
        labels += flabels
    Psi = np.hstack(cols)
    return _finish(spec, beam, fixed, Psi, labels)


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
    beam = p.beam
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


def craig_bampton(beam: Beam, interface, n_normal: int, *, reference=SIMPLY_SUPPORTED) -> ModeSet:
    """Craig-Bampton set: fixed-interface normal modes plus constraint modes.

    The normal modes are computed with the reference DOFs *and* the interface
    DOFs held; one constraint mode per interface DOF (Craig & Bampton 1968).
    """
    if not isinstance(beam, Beam):
        raise ModeSetError(f"craig_bampton: beam must be a flexdae.Beam, got {beam!r}")
    if isinstance(interface, str) or not isinstance(interface, list | tuple) or not interface:
        raise ModeSetError(
            f"craig_bampton: interface must be a non-empty list of DOF names like ['5x'], "
            f"got {interface!r}"
        )
    if (
        isinstance(n_normal, bool | np.bool_)
        or not isinstance(n_normal, int | np.integer)
        or n_normal < 0
    ):
        raise ModeSetError(f"craig_bampton: n_normal must be an integer >= 0, got {n_normal!r}")
    fixed = reference_dofs(beam, reference)
    check_restrained(beam, fixed)
    idx = [beam.dof(d) for d in interface]
    if len(set(idx)) != len(idx):
        raise ModeSetError(f"craig_bampton: interface {list(interface)} repeats a DOF")
    p_fixed = _Problem(beam, tuple(sorted(set(fixed) | set(idx))))
    Phi, _ = _normal_modes(p_fixed, n_normal)
    p = _Problem(beam, fixed)
    cols = [Phi] + [_constraint(p, d, [o for o in idx if o != d])[:, None] for d in idx]
    labels = [f"N{j + 1}" for j in range(n_normal)] + [f"C({dof_name(d)})" for d in idx]
    return _finish(f"CB{n_normal}N", beam, fixed, np.hstack(cols), labels)


def _finish(name, beam, fixed, Psi, labels, *, condensed=False, check=True) -> ModeSet:
    """The ModeSet of basis Psi: reduced matrices, frequencies, invariants. ``check``:
    test the columns for independence (not for the unit columns of a "Nodal" set,
    whose massless rotations have no M-norm)."""
    M = beam.mass_matrix()
    K = beam.stiffness()
    if check:
        _check_independent(name, Psi, M, labels)
    Mr, Kr = Psi.T @ M @ Psi, Psi.T @ K @ Psi
    Mr, Kr = 0.5 * (Mr + Mr.T), 0.5 * (Kr + Kr.T)
    T = condensation_basis(Kr, Mr)  # the identity unless coordinates without mass
    lam = sla.eigh(T.T @ Kr @ T, T.T @ Mr @ T, eigvals_only=True)
    freqs = np.sqrt(np.clip(lam, 0.0, None))
    mp = beam.mass_points()
    E = np.einsum("kai,ij->kaj", mp.S, Psi)
    inv = Invariants.from_points(mp.weight, mp.s0, E)
    return ModeSet(name, beam, tuple(fixed), Psi, tuple(labels), Kr, Mr, freqs, inv, condensed)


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
    """Raise if a column of Psi is (nearly) a combination of the earlier ones."""
    G = Psi.T @ M @ Psi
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
