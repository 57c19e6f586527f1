"""Mesh files: ``read_mesh`` and ``write_mesh`` of a ``PlaneMesh``, through meshio.

meshio (the ``mesh`` extra) is imported when first needed.
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import numpy as np

from flexdae.errors import InputError, MeshError
from flexdae.fem.plane.mesh import NODESET_PREFIX, PlaneMesh, _metres_per_unit

_ANSI = re.compile(r"\x1b\[[0-9;]*m")  # colour codes in what meshio prints


def read_mesh(path, *, unit="m") -> PlaneMesh:
    """Read a plane mesh from a file meshio reads (gmsh .msh, .vtu, .xdmf, ...).

    See ``PlaneMesh.from_meshio`` for the node sets and the checks, and for
    ``unit``, the length unit the file is drawn in (``"mm"``: coordinates in
    millimetres; default metres). ``PlaneElastic`` reports a plate whose size
    is implausible for its thickness (a mesh in mm read as metres).

    Raises
    ------
    MeshError
        The file does not exist or meshio cannot read it, or the mesh is bad.
    """
    try:
        import meshio
    except ImportError:  # pragma: no cover - the extra is installed in CI
        raise InputError("reading meshes needs meshio: pip install 'flexdae[mesh]'") from None
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"mesh file {str(path)!r} does not exist")
    _metres_per_unit(f"read_mesh {str(path)!r}", unit)
    size = path.stat().st_size
    with path.open("rb") as f:
        blank = size <= 4096 and not f.read(4096).strip()
    if blank:  # meshio's gmsh reader: "need at least one array to concatenate"
        raise MeshError(
            f"mesh file {str(path)!r} is empty ({size} bytes, no text); write the mesh again"
        )
    said = io.StringIO()
    try:
        # meshio prints a reader's ReadError and calls sys.exit(1) when no reader
        # succeeds (meshio._helpers._read_file): keep what it said for the message
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            mesh = meshio.read(path)
    except SystemExit:
        text = " ".join(_ANSI.sub("", said.getvalue()).split()) or "no reason given"
        raise MeshError(f"mesh file {str(path)!r}: meshio cannot read it: {text}") from None
    except Exception as e:  # meshio raises ReadError, KeyError, ValueError... by format
        raise MeshError(f"mesh file {str(path)!r}: meshio cannot read it: {e}") from e
    return PlaneMesh.from_meshio(mesh, name=str(path), unit=unit)


def write_mesh(mesh, path) -> Path:
    """Write a ``PlaneMesh`` with meshio, node sets included (the inverse of ``read_mesh``).

    Parameters
    ----------
    mesh : flexdae.fem.plane.PlaneMesh
    path : str or Path
        The extension picks the format. A gmsh ``.msh`` file (format 2.2) carries
        each node set as a physical group of vertex cells; other formats (VTU, VTK,
        XDMF) as a point-data mask ``nodeset:NAME`` (1 = member).

    Returns
    -------
    Path
        The file written.
    """
    import meshio

    path = Path(path)
    points = np.column_stack([mesh.points, np.zeros(mesh.n_nodes)])
    if path.suffix.lower() == ".msh":
        blocks = [meshio.CellBlock(mesh.cell_type, mesh.cells)]
        physical = [np.zeros(mesh.n_cells, dtype=int)]  # 0: no physical group
        geometrical = [np.ones(mesh.n_cells, dtype=int)]
        field_data = {}
        for tag, (name, nodes) in enumerate(mesh.node_sets.items(), start=1):
            blocks.append(meshio.CellBlock("vertex", nodes[:, None]))
            physical.append(np.full(nodes.size, tag))
            geometrical.append(np.full(nodes.size, tag))
            field_data[name] = np.array([tag, 0])
        out = meshio.Mesh(
            points,
            blocks,
            cell_data={"gmsh:physical": physical, "gmsh:geometrical": geometrical},
            field_data=field_data,
        )
        kwargs = {"file_format": "gmsh22", "binary": False}
    else:
        masks = {}
        for name, nodes in mesh.node_sets.items():
            mask = np.zeros(mesh.n_nodes, dtype=np.uint8)
            mask[nodes] = 1
            masks[NODESET_PREFIX + name] = mask
        out = meshio.Mesh(points, [meshio.CellBlock(mesh.cell_type, mesh.cells)], point_data=masks)
        kwargs = {}
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        meshio.write(path, out, **kwargs)
    except (KeyError, ValueError, meshio.WriteError) as e:
        raise InputError(
            f"mesh file {str(path)!r}: meshio cannot write this format ({e}); use .vtu or .msh"
        ) from e
    return path
