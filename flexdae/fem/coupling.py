"""Interpolation elements (RBE3, RBE2) on a plane mesh, and the coupled structure.

A plane mesh has no rotational DOFs and no single point where a joint acts. A
*coupling* gives a set of mesh nodes a reference point with translations x, y
and a rotation r:

- RBE3 (interpolation, no stiffness): the point moves as the weighted
  least-squares rigid fit of its nodes. With the point at the nodes' weighted
  centroid c (the default) that is::

      u_p     = sum_i w_i u_i                                   (sum_i w_i = 1)
      theta_p = sum_i w_i (d_i x u_i) / sum_i w_i |d_i|^2,       d_i = X_i - X_p

  with the 2D cross product d x u = d_x u_y - d_y u_x. For a point elsewhere
  the fit is the same, evaluated at the point: ``u_p = u_c + theta Itilde
  (X_p - c)``, theta as above with d_i = X_i - c (the formula above with d_i
  measured from an off-centre point would make theta change under a pure
  translation). This is the semantics of Nastran's RBE3 in the plane.
- RBE2 (rigid): the nodes follow the point, ``u_i = u_p + theta_p Itilde d_i``,
  ``Itilde = [[0, -1], [1, 0]]``, d_i = X_i - X_p.

The rotation is defined only when sum_i w_i |X_i - c|^2 > 0 (two distinct node
positions); otherwise the point has x and y only.

``CoupledModel`` turns the point DOFs into generalised coordinates by a change
of variables, ``u_mesh = T z``. RBE3: each point DOF replaces one *master* mesh
DOF of its set, chosen by a pivoted QR of the coupling's rows (so the three
masters are distinct and the 3 x 3 block is well conditioned); then
``G T = [I 0]`` exactly and T is square and invertible, and the generalised
force of a point load is the RBE3 load distribution ``f = G^T [F; M]``. RBE2:
all the set's mesh DOFs are eliminated.

``CoupledModel`` is the *structure* the mode-set stage builds modes on: see its
docstring for the protocol.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import KW_ONLY, dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp

from flexdae.errors import (
    InputError,
    MeshError,
    ModeSetError,
    check_choice,
    check_finite,
    check_name,
    check_number,
    check_vector,
)
from flexdae.fem.plane import PlaneElastic

__all__ = ["CoupledModel", "Coupling"]

_NODE_DOF_RE = re.compile(r"^\s*(\d+)\s*([xy])\s*$", re.IGNORECASE)
_NODE_RE = re.compile(r"^\s*node\s*(\d+)\s*$", re.IGNORECASE)
_LOOKS_LIKE_NODE = re.compile(r"^\s*(node)?\s*\d+\s*[a-z]*\s*$", re.IGNORECASE)
_COMPONENTS = ("x", "y", "r")
_ROTATION_TOL = 1e-9  # sqrt(sum w |X - c|^2) below this times the mesh size: no rotation
_COND_LIMIT = 1e10  # condition of an RBE3's master block (rows scaled to one unit)


def _itilde(d: np.ndarray) -> np.ndarray:
    """Itilde d = (-d_y, d_x) for each row of d, shape (n, 2)."""
    return np.column_stack([-d[:, 1], d[:, 0]])


@dataclass(frozen=True, eq=False)
class Coupling:
    """An interpolation element: a reference point tied to a set of mesh nodes.

    Parameters
    ----------
    name : str
        Names the point's DOFs ``f"{name}.x"``, ``.y``, ``.r``. Must not look
        like a node DOF (``"17x"``, ``"node17"``) and has no ``"."``.
    nodes : str, int or array of int
        A node-set name of the mesh, or 0-based node indices (one index, such
        as ``PlaneMesh.nearest_node``'s, couples one node: x and y, no
        rotation). Selectors: ``PlaneMesh.nodes_on_circle`` (a pin hole's
        edge), ``nodes_on_segment``, ``nodes_in_box``, ``boundary_nodes``.
    kind : {"rbe3", "rbe2"}
        Interpolation (no stiffness) or rigid (see the module docstring).
    point : array_like, shape (2,), optional
        Reference point [m]; default the weighted centroid of the nodes.
    weights : array_like, optional
        Positive node weights, one per node (in the order of the sorted node
        indices), normalised to sum 1; default uniform. RBE3: the fit's
        weights; RBE2: the centroid's and ``coupling_forces``' weights.
    """

    name: str
    nodes: str | np.ndarray
    _: KW_ONLY
    kind: str = "rbe3"
    point: np.ndarray | None = None
    weights: np.ndarray | None = None

    def __post_init__(self):
        check_name("Coupling", self.name)
        if "." in self.name or _LOOKS_LIKE_NODE.match(self.name) or self.name != self.name.strip():
            raise InputError(
                f"Coupling {self.name!r}: a coupling name must not look like a node DOF "
                "('17x', 'node17'), contain '.' or surrounding spaces; use e.g. 'A' or 'hub'"
            )
        part = f"Coupling {self.name!r}"
        check_choice(part, "kind", self.kind, ("rbe3", "rbe2"))
        if not isinstance(self.nodes, str):
            arr = np.asarray(self.nodes)
            if arr.ndim == 0 and not isinstance(self.nodes, bool | np.bool_):
                arr = arr.reshape(1)  # one node, e.g. PlaneMesh.nearest_node's index
            if arr.dtype.kind not in "iu" or arr.ndim != 1 or arr.size == 0:
                raise InputError(
                    f"{part}: nodes must be a node-set name, a 0-based node index or a "
                    f"non-empty 1D array of them, got {self.nodes!r}"
                )
            if np.unique(arr).size != arr.size or arr.min() < 0:
                raise InputError(f"{part}: nodes must be distinct indices >= 0, got {arr.tolist()}")
            arr = np.sort(arr.astype(np.int64))
            arr.flags.writeable = False
            object.__setattr__(self, "nodes", arr)
        if self.point is not None:
            object.__setattr__(self, "point", check_vector(part, "point", self.point))
        if self.weights is not None:
            w = check_finite(part, "weights", self.weights)
            if w.ndim != 1 or w.size == 0 or np.any(w <= 0.0):
                raise InputError(f"{part}: weights must be positive numbers, got {self.weights!r}")
            w = w / w.sum()
            w.flags.writeable = False
            object.__setattr__(self, "weights", w)


@dataclass(frozen=True)
class _Link:
    """A coupling resolved on a mesh (internal)."""

    name: str
    kind: str
    nodes: np.ndarray  # (n,) 0-based, sorted
    weights: np.ndarray  # (n,), sum 1
    point: np.ndarray  # (2,)
    has_rotation: bool
    set_dofs: np.ndarray  # (2n,) interleaved mesh DOFs of the nodes
    G: np.ndarray  # (k, 2n): point DOFs from the set's DOFs (the weighted rigid fit)
    columns: np.ndarray  # (k,) generalised coordinates of the point DOFs
    eliminated: np.ndarray  # mesh DOFs the point DOFs replace


def _fit_rows(X: np.ndarray, w: np.ndarray, point: np.ndarray, has_rotation: bool) -> np.ndarray:
    """Rows (k, 2n) of the weighted least-squares rigid fit evaluated at ``point``.

    u_c = sum w_i u_i, theta = sum w_i (r_i x u_i) / sum w_i |r_i|^2 with
    r_i = X_i - c, and u_p = u_c + theta Itilde (X_p - c).
    """
    n = X.shape[0]
    G = np.zeros((3 if has_rotation else 2, 2 * n))
    G[0, 0::2] = w
    G[1, 1::2] = w
    if has_rotation:
        c = w @ X
        r = X - c
        J = float(w @ np.sum(r**2, axis=1))
        G[2, 0::2] = -w * r[:, 1] / J
        G[2, 1::2] = w * r[:, 0] / J
        e = point - c
        G[0] += -e[1] * G[2]
        G[1] += e[0] * G[2]
    return G


@dataclass(frozen=True, eq=False, repr=False)
class CoupledModel:
    """A plane FE model whose couplings' reference points are coordinates.

    Parameters
    ----------
    fe : PlaneElastic
    couplings : sequence of Coupling
        Unique names, disjoint node sets.

    Notes
    -----
    Generalised coordinates ``z``, shape (ndof,): first, for each coupling in
    order, its point DOFs ``"A.x", "A.y", "A.r"`` (no ``.r`` when the rotation
    is undefined); then the mesh DOFs not eliminated, in mesh order, named
    like beam DOFs with 1-based node numbers: ``"17x"``, ``"17y"`` (node index
    16). The mesh displacements are exactly ``u = T z``.

    The protocol the mode-set stage uses: ``ndof``, ``mass`` ("consistent" or
    "lumped"), ``dof(name)``, ``dof_name(i)``, ``stiffness()``,
    ``mass_matrix()``, ``rigid_modes()``, ``mesh_mass()``, ``mesh_positions()``,
    ``T``, ``point_rows(where)``, ``node_positions()``, ``n_nodes``,
    ``length_scale``. With them the floating-frame inertia invariants are exact
    for the isoparametric cells: with x0 = mesh_positions() and M = mesh_mass(),
    m = (translation)^T M (translation), J0 = x0^T M x0, and the modal terms
    through Psi_mesh = T Psi.
    """

    fe: PlaneElastic
    couplings: Sequence[Coupling] = ()
    _links: tuple = field(init=False, repr=False)
    _T: sp.csr_array = field(init=False, repr=False)
    _names: tuple = field(init=False, repr=False)
    _index: dict = field(init=False, repr=False)
    _owner: dict = field(init=False, repr=False)

    def __post_init__(self):
        if not isinstance(self.fe, PlaneElastic):
            raise InputError(f"CoupledModel: fe must be a PlaneElastic, got {self.fe!r}")
        couplings = tuple(self.couplings)
        for c in couplings:
            if not isinstance(c, Coupling):
                raise InputError(f"{self._where}: couplings must be Coupling objects, got {c!r}")
        names = [c.name for c in couplings]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"{self._where}: coupling name(s) {dup} used more than once")
        object.__setattr__(self, "couplings", couplings)
        links = self._resolve(couplings)
        object.__setattr__(self, "_links", links)
        self._build_layout()

    def __repr__(self) -> str:
        links = ", ".join(f"{k.name} ({k.kind}, {k.nodes.size} nodes)" for k in self._links)
        return f"CoupledModel({self.fe.mesh.name!r}: couplings {links or 'none'}; {self.ndof} DOFs)"

    @property
    def _where(self) -> str:
        return f"CoupledModel on mesh {self.fe.mesh.name!r}"

    # -- construction --------------------------------------------------------
    def _resolve(self, couplings) -> tuple[_Link, ...]:
        mesh = self.fe.mesh
        X_all = mesh.points
        owner: dict[int, str] = {}
        links = []
        col = 0
        for c in couplings:
            part = f"{self._where}: coupling {c.name!r}"
            try:
                nodes = mesh.node_set(c.nodes) if isinstance(c.nodes, str) else c.nodes
            except MeshError as e:
                raise MeshError(f"{part}: {e}") from None
            if nodes.max() >= mesh.n_nodes:
                raise MeshError(
                    f"{part}: node index {int(nodes.max())} does not exist "
                    f"(nodes 0..{mesh.n_nodes - 1})"
                )
            for k in nodes:
                if int(k) in owner:
                    raise InputError(
                        f"{part}: node index {int(k)} (node {int(k) + 1}) is also in coupling "
                        f"{owner[int(k)]!r}; coupling node sets must be disjoint"
                    )
            owner.update({int(k): c.name for k in nodes})
            if c.weights is None:
                w = np.full(nodes.size, 1.0 / nodes.size)
            elif c.weights.size != nodes.size:
                raise InputError(
                    f"{part}: {c.weights.size} weights for {nodes.size} nodes; give one per node"
                )
            else:
                w = c.weights
            X = X_all[nodes]
            cen = w @ X
            point = cen if c.point is None else c.point
            J = float(w @ np.sum((X - cen) ** 2, axis=1))
            has_r = np.sqrt(J) > _ROTATION_TOL * mesh.size_scale
            set_dofs = (2 * nodes[:, None] + np.arange(2)).ravel()
            G = _fit_rows(X, w, point, has_r)
            k = G.shape[0]
            if c.kind == "rbe2":
                eliminated = set_dofs
            else:
                scaled = G.copy()
                if has_r:
                    scaled[2] *= np.sqrt(J)  # theta row in the units of the translations
                _, piv = sl.qr(scaled, mode="r", pivoting=True)
                masters = np.sort(piv[:k])
                cond = np.linalg.cond(scaled[:, masters])
                if not cond < _COND_LIMIT:  # pragma: no cover - the fit rows are independent
                    raise ModeSetError(
                        f"{part}: no well-conditioned master DOFs (condition {cond:.3g})"
                    )
                eliminated = set_dofs[masters]
            links.append(
                _Link(
                    c.name,
                    c.kind,
                    nodes,
                    w,
                    np.asarray(point, dtype=float),
                    bool(has_r),
                    set_dofs,
                    G,
                    np.arange(col, col + k),
                    eliminated,
                )
            )
            col += k
        return tuple(links)

    def _build_layout(self) -> None:
        n_mesh = self.fe.ndof
        n_point = sum(link.columns.size for link in self._links)
        owner = {}
        for link in self._links:
            owner.update({int(d): link.name for d in link.eliminated})
        retained = np.setdiff1d(np.arange(n_mesh), np.fromiter(owner, dtype=np.int64))
        col_of = np.full(n_mesh, -1, dtype=np.int64)
        col_of[retained] = n_point + np.arange(retained.size)
        rows, cols, vals = [retained], [col_of[retained]], [np.ones(retained.size)]
        for link in self._links:
            if link.kind == "rbe3":
                is_master = np.isin(link.set_dofs, link.eliminated)
                Gm = link.G[:, is_master]
                Gr = link.G[:, ~is_master]
                Ginv = np.linalg.inv(Gm)
                masters = link.set_dofs[is_master]
                rest = link.set_dofs[~is_master]
                A = -Ginv @ Gr
                rows += [np.repeat(masters, link.columns.size), np.repeat(masters, rest.size)]
                cols += [np.tile(link.columns, masters.size), np.tile(col_of[rest], masters.size)]
                vals += [Ginv.ravel(), A.ravel()]
            else:
                d = self.fe.mesh.points[link.nodes] - link.point
                B = np.zeros((link.set_dofs.size, link.columns.size))
                B[0::2, 0] = 1.0
                B[1::2, 1] = 1.0
                if link.has_rotation:
                    B[:, 2] = _itilde(d).ravel()
                rows.append(np.repeat(link.set_dofs, link.columns.size))
                cols.append(np.tile(link.columns, link.set_dofs.size))
                vals.append(B.ravel())
        nz = n_point + retained.size
        T = sp.coo_array(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(n_mesh, nz),
        ).tocsr()
        T.eliminate_zeros()
        names = [
            f"{link.name}.{_COMPONENTS[k]}"
            for link in self._links
            for k in range(link.columns.size)
        ]
        names += [f"{j // 2 + 1}{'xy'[j % 2]}" for j in retained]
        object.__setattr__(self, "_T", T)
        object.__setattr__(self, "_names", tuple(names))
        object.__setattr__(self, "_index", {nm: i for i, nm in enumerate(names)})
        object.__setattr__(self, "_owner", owner)

    # -- the structure protocol ----------------------------------------------
    @property
    def ndof(self) -> int:
        """Number of generalised coordinates nz."""
        return len(self._names)

    @property
    def mass(self) -> str:
        """The mass model of the FE stage, "consistent" or "lumped"."""
        return self.fe.mass

    @property
    def n_nodes(self) -> int:
        return self.fe.mesh.n_nodes

    @property
    def length_scale(self) -> float:
        """Diagonal of the mesh's bounding box [m]."""
        return self.fe.mesh.size_scale

    @property
    def T(self) -> sp.csr_array:
        """u_mesh = T z, shape (2 n_nodes, ndof)."""
        return self._T.copy()

    @property
    def point_dof_names(self) -> tuple[str, ...]:
        """The couplings' DOF names, in z order (the first entries of z)."""
        n_point = sum(link.columns.size for link in self._links)
        return self._names[:n_point]

    def dof(self, name) -> int:
        """Index in z of ``"A.x"``/``"A.y"``/``"A.r"`` or a mesh DOF ``"17x"``/``"17y"``.

        Mesh nodes are numbered 1..n_nodes (``"17x"`` is node index 16). An int
        in 0..ndof-1 is returned as it is.

        Raises
        ------
        ModeSetError
            Unknown name (the message lists the point DOFs and the node range),
            a point without rotation asked for ``.r``, or a mesh DOF that a
            coupling eliminated (named).
        """
        if isinstance(name, int | np.integer) and not isinstance(name, bool | np.bool_):
            if 0 <= int(name) < self.ndof:
                return int(name)
            raise ModeSetError(
                f"{self._where}: DOF index {name} does not exist (0..{self.ndof - 1})"
            )
        if isinstance(name, str):
            key = name.strip()
            if key in self._index:
                return self._index[key]
            m = _NODE_DOF_RE.match(key)
            if m:
                node, comp = int(m.group(1)), m.group(2).lower()
                if 1 <= node <= self.n_nodes:
                    j = 2 * (node - 1) + "xy".index(comp)
                    if j in self._owner:
                        link = self._link(self._owner[j])
                        how = (
                            "moves rigidly with"
                            if link.kind == "rbe2"
                            else "is a master DOF replaced by the point DOFs of"
                        )
                        use = ", ".join(self._names[i] for i in link.columns)
                        raise ModeSetError(
                            f"{self._where}: DOF {name!r} {how} coupling {link.name!r}; "
                            f"use its point DOFs ({use})"
                        )
                    return self._index[f"{node}{comp}"]  # pragma: no cover - always indexed
            base, _, comp = key.rpartition(".")
            for link in self._links:
                if base == link.name and comp == "r" and not link.has_rotation:
                    raise ModeSetError(
                        f"{self._where}: coupling {link.name!r} has no rotation DOF: its nodes "
                        "are all at one position; couple at least two distinct nodes"
                    )
        points = ", ".join(self.point_dof_names) or "none"
        raise ModeSetError(
            f"{self._where}: unknown DOF {name!r}; point DOFs: {points}; mesh DOFs '1x'.."
            f"'{self.n_nodes}y' (nodes 1..{self.n_nodes}, except those couplings eliminate)"
        )

    def dof_name(self, i: int) -> str:
        """Name of generalised coordinate ``i`` (the inverse of ``dof``)."""
        if isinstance(i, int | np.integer) and not isinstance(i, bool) and 0 <= i < self.ndof:
            return self._names[int(i)]
        raise ModeSetError(f"{self._where}: DOF index {i!r} does not exist (0..{self.ndof - 1})")

    @cached_property
    def _K(self) -> sp.csr_array:
        T = self._T
        K = T.T @ self.fe.stiffness() @ T
        return sp.csr_array(0.5 * (K + K.T))

    @cached_property
    def _M(self) -> sp.csr_array:
        T = self._T
        M = T.T @ self.fe.mass_matrix() @ T
        return sp.csr_array(0.5 * (M + M.T))

    def stiffness(self) -> sp.csr_array:
        """T^T K T, shape (ndof, ndof), symmetrised [N/m, N, N m]."""
        return self._K.copy()

    def mass_matrix(self) -> sp.csr_array:
        """T^T M T, shape (ndof, ndof), symmetrised [kg, kg m, kg m^2]."""
        return self._M.copy()

    def mesh_mass(self) -> sp.csr_array:
        """The mesh-level mass matrix M, shape (2 n_nodes, 2 n_nodes) [kg]."""
        return self.fe.mass_matrix()

    def mesh_positions(self) -> np.ndarray:
        """Interleaved undeformed node coordinates, shape (2 n_nodes,) [m]."""
        return self.fe.positions()

    def node_positions(self) -> np.ndarray:
        """Node coordinates, shape (n_nodes, 2) [m]."""
        return self.fe.mesh.points.copy()

    def rigid_modes(self) -> np.ndarray:
        """z of the rigid motions, shape (ndof, 3) [m, m, m/rad].

        Columns: unit x translation, unit y translation, and a rotation by
        1 rad (linearised) about the mesh origin (0, 0): a point DOF set gets
        (-y_p, x_p, 1), a mesh DOF set (-y, x). T @ rigid_modes() is the mesh's
        rigid motion exactly and the stiffness annihilates it.
        """
        R = np.zeros((self.ndof, 3))
        for link in self._links:
            cx, cy = link.columns[:2]
            R[cx, 0] = 1.0
            R[cy, 1] = 1.0
            R[cx, 2] = -link.point[1]
            R[cy, 2] = link.point[0]
            if link.has_rotation:
                R[link.columns[2], 2] = 1.0
        n_point = len(self.point_dof_names)
        pts = self.fe.mesh.points
        for i, nm in enumerate(self._names[n_point:], start=n_point):
            node, comp = int(nm[:-1]) - 1, nm[-1]
            R[i, 0] = comp == "x"
            R[i, 1] = comp == "y"
            R[i, 2] = -pts[node, 1] if comp == "x" else pts[node, 0]
        return R

    def point_rows(self, where) -> tuple[np.ndarray, np.ndarray]:
        """Position and displacement rows of a coupling point or a mesh node.

        Parameters
        ----------
        where : str or int
            A coupling name ``"A"``, a 1-based node number ``17`` or ``"node17"``.

        Returns
        -------
        s0 : ndarray, shape (2,)
            Undeformed position [m].
        S : ndarray, shape (2, ndof)
            Its displacement is ``S @ z``: the rows selecting A.x, A.y, or rows
            2k, 2k+1 of T for node index k.
        """
        if isinstance(where, str) and not _NODE_RE.match(where):
            link = self._link(where)
            S = np.zeros((2, self.ndof))
            S[0, link.columns[0]] = 1.0
            S[1, link.columns[1]] = 1.0
            return link.point.copy(), S
        if isinstance(where, str):
            node = int(_NODE_RE.match(where).group(1))
        elif isinstance(where, int | np.integer) and not isinstance(where, bool):
            node = int(where)
        else:
            node = -1
        if isinstance(where, np.ndarray | list | tuple):
            raise ModeSetError(
                f"{self._where}: point {where!r} is a node set (0-based indices into the "
                "mesh's points, e.g. from nearest_node), not a point: name a node by its "
                "number 1..n (mesh.node_number(point)) or tie the set to a Coupling"
            )
        if not 1 <= node <= self.n_nodes:
            raise ModeSetError(
                f"{self._where}: point {where!r} is neither a coupling "
                f"({', '.join(repr(c.name) for c in self.couplings) or 'none'}) nor a node "
                f"1..{self.n_nodes} (as 17 or 'node17')"
            )
        k = node - 1
        return self.fe.mesh.points[k].copy(), self._T[[2 * k, 2 * k + 1]].toarray()

    # -- loads ---------------------------------------------------------------
    def coupling_forces(self, name: str, force, moment: float = 0.0) -> np.ndarray:
        """Nodal forces that a point load on coupling ``name`` stands for.

        ``f = G^T [F; M]`` with G the coupling's weighted rigid-fit rows: each
        node gets ``w_i (F + M_c Itilde r_i / sum_j w_j |r_j|^2)``, r_i = X_i - c,
        M_c = M + (X_p - c) x F. Then sum_i f_i = F and sum_i d_i x f_i = M
        about the point, and ``T^T f`` is the generalised load (F, M) on the
        point DOFs and zero elsewhere, exactly. For RBE3 this is its load
        distribution; for RBE2 (rigid) any statically equivalent set does the
        same through T and this is the weighted one.

        Parameters
        ----------
        name : str
            Coupling name.
        force : array_like, shape (2,)
            F [N].
        moment : float
            M about the point [N m] (needs a rotation DOF when non-zero).

        Returns
        -------
        ndarray, shape (2 n_nodes,)
            Interleaved nodal forces [N].
        """
        link = self._link(name)
        F = check_vector(f"{self._where}: coupling {name!r}", "force", force)
        M = check_number(f"{self._where}: coupling {name!r}", "moment", moment)
        load = np.array([F[0], F[1], M])
        if not link.has_rotation:
            if M != 0.0:
                raise ModeSetError(
                    f"{self._where}: coupling {name!r} has no rotation DOF (its nodes are at "
                    f"one position), so it cannot carry moment={M!r}"
                )
            load = load[:2]
        f = np.zeros(self.fe.ndof)
        f[link.set_dofs] = link.G.T @ load
        return f

    def _link(self, name) -> _Link:
        for link in self._links:
            if link.name == name:
                return link
        names = ", ".join(repr(c.name) for c in self.couplings) or "none"
        raise ModeSetError(f"{self._where}: no coupling {name!r} (couplings: {names})")

    def coupling_point(self, name: str) -> np.ndarray:
        """Reference point of coupling ``name`` [m], shape (2,)."""
        return self._link(name).point.copy()

    def coupling_nodes(self, name: str) -> np.ndarray:
        """0-based node indices of coupling ``name``."""
        return self._link(name).nodes.copy()

    def has_rotation(self, name: str) -> bool:
        """Whether coupling ``name`` has an r DOF."""
        return self._link(name).has_rotation
