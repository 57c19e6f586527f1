"""The plane mesh: ``PlaneMesh``, its cells, checks, node selectors and transforms.

Cell types (meshio names and node orders, which scikit-fem shares):

================  ======================  ================================
``"triangle"``    3-node linear triangle  scikit-fem MeshTri1, ElementTriP1
``"triangle6"``   6-node quadratic        MeshTri2, ElementTriP2
``"quad"``        4-node bilinear         MeshQuad1, ElementQuad1
``"quad9"``       9-node biquadratic      MeshQuad2, ElementQuad2
================  ======================  ================================

The 8-node serendipity quadrilateral (meshio ``"quad8"``) is not supported:
scikit-fem has the element (ElementQuadS2) but no 8-node mesh, so the geometry
could not be isoparametric. Quadratic cells are isoparametric: curved edges are
represented exactly as the mid-side nodes place them.

``PlaneMesh.from_meshio`` reads the cells and node sets of a ``meshio.Mesh``
object (it does not import meshio; files: ``flexdae.fem.plane.mesh_io``).
scikit-fem is imported when first needed.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from flexdae.errors import InputError, MeshError, check_choice, check_positive, check_vector

log = logging.getLogger(__name__)

#: meshio cell type -> nodes per cell
SUPPORTED_CELLS = {"triangle": 3, "triangle6": 6, "quad": 4, "quad9": 9}
_CORNERS = {"triangle": 3, "triangle6": 3, "quad": 4, "quad9": 4}
_ORDER = {"triangle": 1, "triangle6": 2, "quad": 1, "quad9": 2}
# quadrature degree: exact for the mass integrand N_i N_j det J of isoparametric
# cells with curved edges (tri6: 4 + 2; quad4: (2 + 1) per direction; quad9: (4 + 3)),
# so x0^T M x0 is the exact polar moment; scikit-fem's default 2 maxdeg is 4 for tri6
_INTORDER = {"triangle": 2, "triangle6": 6, "quad": 4, "quad9": 8}
# area of scikit-fem's reference cell: the unit triangle and the unit square [0, 1]^2
_REF_AREA = {"triangle": 0.5, "triangle6": 0.5, "quad": 1.0, "quad9": 1.0}
# a cell whose Jacobian determinant, times the reference area, is below this
# fraction of its diameter squared is degenerate (a sliver or a collapsed edge)
_DEGENERATE = 1e-8
_Z_TOL = 1e-10  # |z| allowed, relative to the in-plane size of the mesh
#: point-data masks ``NODESET_PREFIX + name`` (non-zero = member) are node sets
NODESET_PREFIX = "nodeset:"
_SHOW = 5  # offending cells or nodes quoted in a message
#: length units a mesh file may be drawn in: metres per file unit
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "in": 0.0254, "ft": 0.3048}


def _skfem():
    try:
        import skfem
    except ImportError:  # pragma: no cover - the extra is installed in CI
        raise InputError(
            "plane finite elements need scikit-fem: pip install 'flexdae[mesh]'"
        ) from None
    return skfem


def _quote(items, n: int = _SHOW) -> str:
    items = list(items)
    text = ", ".join(str(i) for i in items[:n])
    return text + (f" ... ({len(items)} in all)" if len(items) > n else "")


@dataclass(frozen=True, eq=False, repr=False)
class PlaneMesh:
    """A planar mesh of one cell type with named node sets (immutable, validated).

    Parameters
    ----------
    points : ndarray, shape (n_nodes, 2)
        Node coordinates [m].
    cell_type : {"triangle", "triangle6", "quad", "quad9"}
        meshio cell type (node order as meshio/VTK: corners counter-clockwise,
        then the mid-side nodes of edges 0-1, 1-2, ..., then the centre node).
    cells : ndarray of int, shape (n_cells, nodes_per_cell)
        0-based node indices of each cell.
    node_sets : dict[str, array of int]
        Named node sets, 0-based; stored sorted and unique.
    name : str
        What messages call the mesh (the file it was read from).

    Raises
    ------
    MeshError
        Bad shapes or indices, nodes that no cell uses, an empty node set,
        inverted or degenerate cells (Jacobian determinant <= 0, or tiny
        relative to the cell's size, at a quadrature point or a node; they are
        reported here: ``from_meshio`` renumbers clockwise cells before), or a
        mesh in more than one piece.
    """

    points: np.ndarray
    cell_type: str
    cells: np.ndarray
    node_sets: Mapping[str, np.ndarray] = field(default_factory=dict)
    name: str = "mesh"

    def __post_init__(self):
        where = f"PlaneMesh {self.name!r}"
        if self.cell_type not in SUPPORTED_CELLS:
            raise MeshError(
                f"{where}: cell type {self.cell_type!r} is not supported; "
                f"supported: {', '.join(SUPPORTED_CELLS)}"
            )
        try:
            pts = np.array(self.points, dtype=float)
        except (TypeError, ValueError):
            raise MeshError(f"{where}: points must be numeric, shape (n, 2)") from None
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] == 0:
            raise MeshError(f"{where}: points must have shape (n, 2), got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            bad = np.flatnonzero(~np.all(np.isfinite(pts), axis=1))
            raise MeshError(f"{where}: non-finite coordinates at node index {_quote(bad)}")
        npc = SUPPORTED_CELLS[self.cell_type]
        cells = np.asarray(self.cells)
        if cells.dtype.kind not in "iu" or cells.ndim != 2 or cells.shape[1] != npc:
            raise MeshError(
                f"{where}: cells must be integers of shape (n_cells, {npc}) for "
                f"{self.cell_type!r}, got {cells.dtype} {cells.shape}"
            )
        if cells.shape[0] == 0:
            raise MeshError(f"{where}: no cells")
        cells = cells.astype(np.int64)
        n = pts.shape[0]
        out = (cells < 0) | (cells >= n)
        if out.any():
            e = int(np.flatnonzero(out.any(axis=1))[0])
            raise MeshError(
                f"{where}: cell {e} refers to node index {cells[e][out[e]][0]}, "
                f"but the nodes are 0..{n - 1}"
            )
        s = np.sort(cells, axis=1)
        rep = np.flatnonzero((s[:, 1:] == s[:, :-1]).any(axis=1))
        if rep.size:
            raise MeshError(
                f"{where}: cell {rep[0]} uses a node twice ({cells[rep[0]].tolist()}); "
                f"{rep.size} such cell(s): remove the collapsed cells"
            )
        unused = np.setdiff1d(np.arange(n), cells)
        if unused.size:
            raise MeshError(
                f"{where}: node index {_quote(unused)} belong(s) to no cell; drop them "
                "(PlaneMesh.from_meshio does this for files)"
            )
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "cells", cells)
        object.__setattr__(self, "node_sets", self._checked_sets(where, n))
        pts.flags.writeable = False
        cells.flags.writeable = False
        self._check_jacobians(where)
        self._check_connected(where)

    def _checked_sets(self, where: str, n: int) -> dict[str, np.ndarray]:
        if not isinstance(self.node_sets, Mapping):
            raise MeshError(f"{where}: node_sets must be a dict name -> node indices")
        sets = {}
        for key, nodes in self.node_sets.items():
            if not isinstance(key, str) or not key.strip():
                raise MeshError(f"{where}: node set names must be non-empty strings, got {key!r}")
            arr = np.asarray(nodes)
            if arr.size == 0:
                raise MeshError(
                    f"{where}: node set {key!r} is empty; give it nodes or leave it out"
                )
            if arr.dtype.kind not in "iu":
                raise MeshError(f"{where}: node set {key!r} must hold node indices (integers)")
            arr = np.unique(arr.astype(np.int64).ravel())
            if arr[0] < 0 or arr[-1] >= n:
                bad = arr[(arr < 0) | (arr >= n)]
                raise MeshError(
                    f"{where}: node set {key!r} refers to node index {_quote(bad)}, "
                    f"but the nodes are 0..{n - 1}"
                )
            arr.flags.writeable = False
            sets[key] = arr
        return sets

    def _check_jacobians(self, where: str) -> None:
        """Jacobian determinant at the quadrature points and the nodes of every cell."""
        smesh, elem = self.to_skfem()
        from skfem.quadrature import get_quadrature

        X, _ = get_quadrature(smesh.refdom, _INTORDER[self.cell_type])
        X = np.hstack([X, np.asarray(smesh.elem().doflocs, dtype=float).T])
        J = smesh.mapping().DF(X)  # (2, 2, n_cells, n_points); detDF raises on an exact 0
        det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]  # signed
        corners = self.points[self.cells[:, : _CORNERS[self.cell_type]]]
        diam2 = np.max(
            np.sum((corners[:, :, None, :] - corners[:, None, :, :]) ** 2, axis=-1), axis=(1, 2)
        )
        rel = det.min(axis=1) * _REF_AREA[self.cell_type] / diam2
        inverted = np.flatnonzero(rel <= 0.0)
        degenerate = np.flatnonzero((rel > 0.0) & (rel < _DEGENERATE))
        if inverted.size:
            e = int(inverted[0])
            raise MeshError(
                f"{where}: cell {e} (nodes {self.cells[e].tolist()}) is inverted or folded: "
                f"its Jacobian determinant reaches {det[e].min():.3g} m^2 per unit reference "
                f"area ({inverted.size} such cell(s): {_quote(inverted)}). Order each cell's "
                "corners counter-clockwise (gmsh: 'Reverse Surface{...};' or "
                "gmsh.model.mesh.setReverse before meshing) "
                "and keep its mid-side nodes between their corners. read_mesh and "
                "PlaneMesh.from_meshio renumber clockwise cells themselves, so a cell they "
                "pass on inverted is folded"
            )
        if degenerate.size:
            e = int(degenerate[0])
            raise MeshError(
                f"{where}: cell {e} (nodes {self.cells[e].tolist()}) is degenerate: its smallest "
                f"Jacobian determinant is {rel[e]:.2e} times its diameter squared "
                f"(limit {_DEGENERATE:g}; {degenerate.size} such cell(s): {_quote(degenerate)}). "
                "Remesh without slivers or collapsed edges"
            )

    def _check_connected(self, where: str) -> None:
        n_cells, npc = self.cells.shape
        rows = np.repeat(np.arange(n_cells), npc)
        B = sp.csr_array(
            (np.ones(rows.size), (rows, self.cells.ravel())), shape=(n_cells, self.n_nodes)
        )
        n_parts, label = connected_components(B.T @ B, directed=False)
        if n_parts > 1:
            sizes = np.bincount(label)
            firsts = [int(np.flatnonzero(label == k)[0]) for k in range(min(n_parts, _SHOW))]
            raise MeshError(
                f"{where}: the mesh is in {n_parts} disconnected parts (nodes per part: "
                f"{_quote(sizes.tolist())}; first node index of each: {_quote(firsts)}). A "
                "flexible body must be one piece: remove stray cells, or merge duplicate "
                "nodes on shared edges (gmsh: Coherence Mesh)"
            )

    def __repr__(self) -> str:
        sets = ", ".join(f"{k} ({v.size})" for k, v in self.node_sets.items()) or "none"
        return (
            f"PlaneMesh({self.name!r}: {self.n_nodes} nodes, {self.n_cells} {self.cell_type} "
            f"cells, node sets {sets})"
        )

    # -- construction --------------------------------------------------------
    @classmethod
    def from_meshio(cls, mesh, name: str | None = None, *, unit="m") -> PlaneMesh:
        """The plane mesh of a ``meshio.Mesh``.

        The 2D cells must all be of one supported type; z coordinates, if
        any, must be zero. Node sets come from:

        - named cell sets (``mesh.cell_sets``, e.g. gmsh 4 physical groups):
          the nodes of those cells, whatever their dimension (vertex, line or
          2D cells);
        - gmsh physical groups (``cell_data["gmsh:physical"]`` with names in
          ``field_data``, gmsh 2.2 files): the nodes of the cells of that
          dimension carrying the group's tag;
        - point sets (``mesh.point_sets``);
        - point-data masks named ``"nodeset:NAME"`` (non-zero = member), which
          ``flexdae mesh`` writes to VTU files.

        Nodes that no 2D cell uses (gmsh geometry points) are dropped (logged
        at INFO) and the node sets renumbered. Cells numbered clockwise are
        renumbered counter-clockwise, mid-side and centre nodes with them
        (logged at INFO with their count); folded cells stay an error.

        Parameters
        ----------
        mesh : meshio.Mesh
        name : str, optional
            What messages call the mesh (default ``"meshio mesh"``).
        unit : str or float
            The length unit of the file's coordinates: ``"m"`` (default),
            ``"cm"``, ``"mm"``, ``"um"``, ``"in"``, ``"ft"``, or metres per file
            unit. The mesh is in metres after reading.

        Raises
        ------
        MeshError
            No 2D cells, an unsupported or more than one 2D cell type, 3D
            cells, non-zero z, or any check of ``PlaneMesh``.
        """
        name = "meshio mesh" if name is None else str(name)
        where = f"mesh {name!r}"
        metres = _metres_per_unit(where, unit)
        blocks = list(getattr(mesh, "cells", None) or [])
        dims = [int(getattr(b, "dim", -1)) for b in blocks]
        solid = sorted({b.type for b, d in zip(blocks, dims) if d == 3})
        if solid:
            raise MeshError(
                f"{where}: has 3D cells ({', '.join(solid)}); a plane mesh has 2D cells "
                f"only ({', '.join(SUPPORTED_CELLS)})"
            )
        planar = [b for b, d in zip(blocks, dims) if d == 2]
        if not planar:
            found = ", ".join(sorted({b.type for b in blocks})) or "no cells"
            raise MeshError(
                f"{where}: no 2D cells (found: {found}); mesh the surface "
                f"with one of {', '.join(SUPPORTED_CELLS)}"
            )
        types = sorted({b.type for b in planar})
        bad = [t for t in types if t not in SUPPORTED_CELLS]
        if bad:
            raise MeshError(
                f"{where}: cell type {', '.join(map(repr, bad))} is not supported; "
                f"supported: {', '.join(SUPPORTED_CELLS)} (one type per mesh; 'quad8' "
                "has no isoparametric scikit-fem mesh: use 'quad9')"
            )
        if len(types) > 1:
            counts = {t: sum(len(b.data) for b in planar if b.type == t) for t in types}
            raise MeshError(
                f"{where}: mixes 2D cell types "
                f"({', '.join(f'{c} {t!r}' for t, c in counts.items())}); use one type "
                "(gmsh: Mesh.RecombineAll = 1 for quadrilaterals only, or none for triangles)"
            )
        cell_type = types[0]
        cells = np.vstack([np.asarray(b.data, dtype=np.int64) for b in planar])
        pts = np.asarray(mesh.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            raise MeshError(f"{where}: points must have 2 or 3 coordinates, got {pts.shape}")
        if pts.shape[1] == 3:
            xy = pts[:, :2]
            scale = float(np.ptp(xy, axis=0).max()) if xy.size else 0.0
            z = np.abs(pts[:, 2])
            if z.max() > _Z_TOL * max(scale, np.finfo(float).tiny):
                k = int(np.argmax(z))
                raise MeshError(
                    f"{where}: is not planar: max |z| = {z.max():.3g} m at node index {k} "
                    f"(in-plane size {scale:.3g} m); a plane mesh lies in z = 0: project "
                    "it or mesh it in the x-y plane"
                )
            pts = xy
        sets = _meshio_node_sets(mesh, blocks)
        used = np.unique(cells)
        if used.size < pts.shape[0]:
            log.info(
                "%s: dropped %d node(s) that no 2D cell uses (e.g. gmsh geometry points)",
                where,
                pts.shape[0] - used.size,
            )
            new = np.full(pts.shape[0], -1, dtype=np.int64)
            new[used] = np.arange(used.size)
            pts, cells = pts[used], new[cells]
            remapped = {}
            for key, nodes in sets.items():
                kept = new[nodes]
                if np.any(kept < 0):
                    log.info(
                        "%s: node set %r loses %d node(s) that no 2D cell uses",
                        where,
                        key,
                        int(np.sum(kept < 0)),
                    )
                remapped[key] = kept[kept >= 0]
            sets = remapped
        pts = pts * metres
        cells, flipped = _counter_clockwise(cell_type, pts, cells)
        if flipped:
            log.info(
                "%s: reoriented %d of %d %s cells numbered clockwise (node order reversed, "
                "mid-side nodes with their edges)",
                where,
                flipped,
                cells.shape[0],
                cell_type,
            )
        return cls(pts, cell_type, cells, sets, name=name)

    def with_node_set(self, name: str, nodes) -> PlaneMesh:
        """A new mesh with node set ``name`` (0-based node indices) added or replaced."""
        sets = dict(self.node_sets)
        sets[name] = nodes
        return replace(self, node_sets=sets)

    # -- sizes ---------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_cells(self) -> int:
        return int(self.cells.shape[0])

    @property
    def nodes_per_cell(self) -> int:
        return SUPPORTED_CELLS[self.cell_type]

    @property
    def order(self) -> int:
        """Polynomial order of the cells (1 linear, 2 quadratic)."""
        return _ORDER[self.cell_type]

    @property
    def size_scale(self) -> float:
        """Diagonal of the bounding box [m]."""
        return float(np.linalg.norm(np.ptp(self.points, axis=0)))

    # -- node sets and selectors ---------------------------------------------
    def node_set(self, name: str) -> np.ndarray:
        """The 0-based node indices of node set ``name``.

        Raises
        ------
        MeshError
            If there is no such set (the message lists the available ones).
        """
        if isinstance(name, str) and name in self.node_sets:
            return self.node_sets[name]
        names = ", ".join(map(repr, self.node_sets)) or "none"
        raise MeshError(
            f"PlaneMesh {self.name!r}: no node set {name!r} (available: {names}); "
            "add one with with_node_set or select nodes with nodes_on_segment / nodes_in_box"
        )

    def nodes_on_segment(self, a, b, tol: float | None = None) -> np.ndarray:
        """0-based indices of the nodes within ``tol`` of the segment a-b.

        Parameters
        ----------
        a, b : array_like, shape (2,)
            End points [m].
        tol : float, optional
            Distance [m]; default 1e-9 times ``size_scale``.

        Raises
        ------
        MeshError
            If no node is that close (the message gives the nearest distance).
        """
        a = check_vector("nodes_on_segment", "a", a)
        b = check_vector("nodes_on_segment", "b", b)
        if tol is None:
            tol = 1e-9 * self.size_scale
        else:
            tol = check_positive("nodes_on_segment", "tol", tol)
        ab = b - a
        den = float(ab @ ab)
        s = np.zeros(self.n_nodes) if den == 0.0 else (self.points - a) @ ab / den
        foot = a + np.clip(s, 0.0, 1.0)[:, None] * ab
        dist = np.linalg.norm(self.points - foot, axis=1)
        nodes = np.flatnonzero(dist <= tol)
        if nodes.size == 0:
            raise MeshError(
                f"PlaneMesh {self.name!r}: no node within {tol:.3g} m of the segment "
                f"{a.tolist()}-{b.tolist()} (nearest: {dist.min():.3g} m away, node index "
                f"{int(np.argmin(dist))}); check the end points or raise tol"
            )
        return nodes

    def nodes_in_box(self, lo, hi) -> np.ndarray:
        """0-based indices of the nodes with lo <= (x, y) <= hi (bounds included) [m].

        Raises
        ------
        MeshError
            If the box holds no node.
        """
        lo = check_vector("nodes_in_box", "lo", lo)
        hi = check_vector("nodes_in_box", "hi", hi)
        eps = 1e-12 * self.size_scale
        inside = np.all((self.points >= lo - eps) & (self.points <= hi + eps), axis=1)
        nodes = np.flatnonzero(inside)
        if nodes.size == 0:
            raise MeshError(
                f"PlaneMesh {self.name!r}: no node in the box {lo.tolist()}..{hi.tolist()} "
                f"(the mesh spans {self.points.min(axis=0).tolist()}.."
                f"{self.points.max(axis=0).tolist()})"
            )
        return nodes

    def nearest_node(self, point) -> np.ndarray:
        """The node nearest to ``point`` (x, y) [m] as a node set of one.

        A 0-based index array, shape (1,), like the other selectors: a
        ``Coupling(name, mesh.nearest_node(p))``. Its node number (1..n, what
        joints and DOF names take) is ``node_number(point)``.
        """
        p = check_vector("nearest_node", "point", point)
        return np.array([np.argmin(np.linalg.norm(self.points - p, axis=1))], dtype=np.int64)

    def node_number(self, point) -> int:
        """The number, 1..n, of the node nearest to ``point`` (x, y) [m]: a joint or a
        force attaches there as ``(body, number)``, its DOFs are ``f"{number}x"``."""
        return int(self.nearest_node(point)[0]) + 1

    @cached_property
    def _boundary_edges(self) -> np.ndarray:
        """Nodes of the edges that only one cell has, shape (n_edges, 2 or 3): the two
        corners, then the mid-side node of a quadratic cell."""
        nc = _CORNERS[self.cell_type]
        k = np.arange(nc)
        corners = self.cells[:, np.stack([k, (k + 1) % nc], axis=1)]  # (cells, nc, 2)
        edges = corners.reshape(-1, 2)
        if self.order == 2:
            edges = np.column_stack([edges, self.cells[:, nc : 2 * nc].reshape(-1)])
        key = np.sort(edges[:, :2], axis=1)
        _, inverse, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        return edges[count[inverse.ravel()] == 1]

    def boundary_nodes(self) -> np.ndarray:
        """0-based indices of the nodes on the mesh's boundary, the outer edge and the
        edges of its holes (corners and mid-side nodes of the edges one cell has)."""
        return np.unique(self._boundary_edges)

    def nodes_on_circle(
        self, centre, radius: float, *, tol: float | None = None, angles=None, boundary: bool = True
    ) -> np.ndarray:
        """0-based indices of the nodes at ``radius`` from ``centre``: a pin hole's edge.

        Parameters
        ----------
        centre : array_like, shape (2,)
            Centre of the circle (x, y) [m].
        radius : float
            [m].
        tol : float, optional
            Allowed | |X - centre| - radius | [m]; default 1e-3 times the radius
            (a hole's nodes lie on the circle to the mesher's round-off; a chord's
            mid-side node of a straight-edged cell is inside by r (1 - cos(h / 2r))).
        angles : (float, float), optional
            An arc only: polar angles from ``angles[0]`` counter-clockwise to
            ``angles[1]`` [rad], ends included; default the whole circle.
        boundary : bool
            Only nodes on the boundary (default: a hole's edge); False for a circle
            of interior nodes.

        Raises
        ------
        MeshError
            If no node is that close (the message gives the nearest radius found).
        """
        part = f"PlaneMesh {self.name!r}: nodes_on_circle"
        c = check_vector(part, "centre", centre)
        r = check_positive(part, "radius", radius)
        tol = 1e-3 * r if tol is None else check_positive(part, "tol", tol)
        candidates = self.boundary_nodes() if boundary else np.arange(self.n_nodes)
        d = self.points[candidates] - c
        rho = np.linalg.norm(d, axis=1)
        keep = np.abs(rho - r) <= tol
        where = "boundary node" if boundary else "node"
        if angles is not None:
            a0, a1 = check_vector(part, "angles", angles)
            phi = np.mod(np.arctan2(d[:, 1], d[:, 0]) - a0, 2 * np.pi)
            span = np.mod(a1 - a0, 2 * np.pi) or 2 * np.pi
            eps = 1e-12 * (2 * np.pi)
            keep &= (phi <= span + eps) | (phi >= 2 * np.pi - eps)
            where += f" between {a0:.4g} and {a1:.4g} rad"
        nodes = candidates[keep]
        if nodes.size == 0:
            k = int(np.argmin(np.abs(rho - r)))
            raise MeshError(
                f"{part}: no {where} within {tol:.3g} m of the circle of radius {r:.6g} m "
                f"about {c.tolist()} (the nearest is node index {int(candidates[k])} at "
                f"radius {rho[k]:.6g} m); check the centre and radius, or raise tol"
            )
        return nodes

    # -- transformations -----------------------------------------------------
    def transformed(
        self, *, scale: float = 1.0, angle: float = 0.0, about=(0.0, 0.0), offset=(0.0, 0.0)
    ) -> PlaneMesh:
        """A new mesh X' = about + scale R(angle) (X - about) + offset, node sets kept.

        Parameters
        ----------
        scale : float
            Positive length factor, e.g. 1e-3 for a mesh drawn in mm.
        angle : float
            Rotation, counter-clockwise [rad].
        about : array_like, shape (2,)
            Fixed point of the scaling and the rotation [m].
        offset : array_like, shape (2,)
            Translation applied last [m].
        """
        part = f"PlaneMesh {self.name!r}: transformed"
        k = check_positive(part, "scale", scale)
        real = isinstance(angle, int | float | np.integer | np.floating)
        if isinstance(angle, bool) or not real or not np.isfinite(angle):
            raise InputError(f"{part}: angle must be a finite number [rad], got {angle!r}")
        a = float(angle)
        c = check_vector(part, "about", about)
        t = check_vector(part, "offset", offset)
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        pts = c + k * (self.points - c) @ R.T + t
        return replace(self, points=pts, node_sets=dict(self.node_sets))

    def scaled(self, factor: float, about=(0.0, 0.0)) -> PlaneMesh:
        """A new mesh scaled by ``factor`` about ``about`` (1e-3: a mesh in mm to m)."""
        return self.transformed(scale=factor, about=about)

    def rotated(self, angle: float, about=(0.0, 0.0)) -> PlaneMesh:
        """A new mesh rotated counter-clockwise by ``angle`` [rad] about ``about``."""
        return self.transformed(angle=angle, about=about)

    def aligned(self, a, b) -> PlaneMesh:
        """A new mesh moved and rotated so that point ``a`` is the origin and point ``b``
        lies on the +x axis: the mesh frame of reference conditions
        ``["A.x", "A.y", "B.y"]`` with pins at ``a`` and ``b`` [m]."""
        part = f"PlaneMesh {self.name!r}: aligned"
        a = check_vector(part, "a", a)
        b = check_vector(part, "b", b)
        d = b - a
        if not np.linalg.norm(d) > 0:
            raise MeshError(f"{part}: a and b are the same point {a.tolist()}")
        return self.transformed(angle=-float(np.arctan2(d[1], d[0])), about=a, offset=-a)

    # -- scikit-fem ----------------------------------------------------------
    def to_skfem(self):
        """The scikit-fem mesh and the matching vector element.

        Returns
        -------
        mesh : skfem.MeshTri1 | MeshTri2 | MeshQuad1 | MeshQuad2
            Cells in this mesh's local node order (triangles are not sorted).
            For quadratic meshes scikit-fem renumbers the nodes; the DOF map
            of ``PlaneElastic`` translates.
        element : skfem.ElementVector
            Of ElementTriP1, ElementTriP2, ElementQuad1 or ElementQuad2.
        """
        skfem = _skfem()
        kinds = {
            "triangle": (skfem.MeshTri1, skfem.ElementTriP1),
            "triangle6": (skfem.MeshTri2, skfem.ElementTriP2),
            "quad": (skfem.MeshQuad1, skfem.ElementQuad1),
            "quad9": (skfem.MeshQuad2, skfem.ElementQuad2),
        }
        mesh_cls, elem_cls = kinds[self.cell_type]
        kw = {"sort_t": False} if self.cell_type == "triangle" else {}
        smesh = mesh_cls(self.points.T.copy(), self.cells.T.copy(), **kw)
        return smesh, skfem.ElementVector(elem_cls())


#: local node order of each cell type's mirror image: corners reversed from corner 0,
#: each mid-side node with its edge (0-1 becomes 1-0, the last edge), a centre kept
_REVERSED = {
    "triangle": [0, 2, 1],
    "triangle6": [0, 2, 1, 5, 4, 3],
    "quad": [0, 3, 2, 1],
    "quad9": [0, 3, 2, 1, 7, 6, 5, 4, 8],
}


def _counter_clockwise(cell_type: str, points: np.ndarray, cells: np.ndarray):
    """Cells with the clockwise ones renumbered counter-clockwise, and how many were.

    A cell is clockwise when the signed (shoelace) area of its corner polygon
    is negative; its nodes are then permuted by ``_REVERSED``, which keeps the
    same cell and its mid-side and centre nodes on their edges. A folded cell
    (corner polygon self-intersecting, or a mid-side node beyond its edge's
    neighbours) is not a matter of numbering: PlaneMesh's Jacobian check still
    refuses it.
    """
    if cell_type not in _REVERSED:
        return cells, 0
    c = points[cells[:, : _CORNERS[cell_type]]]  # (n_cells, corners, 2)
    x, y = c[..., 0], c[..., 1]
    area2 = np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)
    clockwise = area2 < 0.0
    if not clockwise.any():
        return cells, 0
    cells = cells.copy()
    cells[clockwise] = cells[clockwise][:, _REVERSED[cell_type]]
    return cells, int(clockwise.sum())


def _meshio_node_sets(mesh, blocks) -> dict[str, np.ndarray]:
    """Node sets of a meshio mesh (see PlaneMesh.from_meshio), 0-based, before renumbering."""
    found: dict[str, list[np.ndarray]] = {}

    def add(key, nodes):
        found.setdefault(str(key), []).append(np.asarray(nodes, dtype=np.int64).ravel())

    for key, members in (getattr(mesh, "cell_sets", None) or {}).items():
        if str(key).startswith("gmsh:"):
            continue
        for block, idx in zip(blocks, members):
            if idx is not None and len(idx):
                add(key, np.asarray(block.data)[np.asarray(idx, dtype=np.int64)])
    cell_data = getattr(mesh, "cell_data", None) or {}
    field_data = getattr(mesh, "field_data", None) or {}
    if "gmsh:physical" in cell_data:
        for key, value in field_data.items():
            value = np.asarray(value).ravel()
            if value.size < 2:
                continue
            tag, dim = int(value[0]), int(value[1])
            for block, tags in zip(blocks, cell_data["gmsh:physical"]):
                if int(getattr(block, "dim", -1)) == dim:
                    sel = np.asarray(tags) == tag
                    if sel.any():
                        add(key, np.asarray(block.data)[sel])
    for key, nodes in (getattr(mesh, "point_sets", None) or {}).items():
        if len(nodes):
            add(key, nodes)
    for key, data in (getattr(mesh, "point_data", None) or {}).items():
        if str(key).startswith(NODESET_PREFIX):
            add(str(key)[len(NODESET_PREFIX) :], np.flatnonzero(np.asarray(data).ravel() != 0))
    return {k: np.unique(np.concatenate(v)) for k, v in found.items() if sum(map(len, v))}


def _metres_per_unit(where: str, unit) -> float:
    if isinstance(unit, str):
        if unit.strip() in LENGTH_UNITS:
            return LENGTH_UNITS[unit.strip()]
        check_choice(where, "unit", unit, tuple(LENGTH_UNITS))
    return check_positive(where, "unit (metres per file unit)", unit)
