"""``flexdae mesh``: generate plane meshes for flexible bodies and write them with meshio.

``flexdae.cli.main.build_parser`` calls ``add_mesh_command(subparsers)``.
Nothing here imports meshio or scikit-fem until a command runs.

Examples::

    flexdae mesh strip --length 1 --height 0.1 --nx 40 --ny 4 --order 2 rod.vtu
    flexdae mesh strip --length 1 --height 0.1 --nx 40 --ny 4 --cell triangle rod.msh

The node sets (``left``, ``right``, ``mid``) travel with the file:
``flexdae.fem.plane.read_mesh`` reads them back. A gmsh ``.msh`` file (format
2.2) carries each as a physical group of vertex cells; other formats (VTU,
VTK, XDMF) as a point-data mask ``nodeset:NAME`` (1 = member).
"""

from __future__ import annotations

from pathlib import Path

from flexdae.errors import InputError

__all__ = ["add_mesh_command", "cmd_mesh_strip", "write_mesh"]


def write_mesh(mesh, path) -> Path:
    """Write a ``PlaneMesh`` with meshio, node sets included (see the module docstring).

    Parameters
    ----------
    mesh : flexdae.fem.plane.PlaneMesh
    path : str or Path
        The extension picks the format (``.msh`` is written as gmsh 2.2).

    Returns
    -------
    Path
        The file written.
    """
    import meshio
    import numpy as np

    from flexdae.fem.plane import NODESET_PREFIX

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


def cmd_mesh_strip(args) -> None:
    from flexdae.fem.strip import strip_mesh

    mesh = strip_mesh(args.length, args.height, args.nx, args.ny, cell=args.cell, order=args.order)
    path = write_mesh(mesh, args.out)
    sets = ", ".join(f"{k} ({v.size} nodes)" for k, v in mesh.node_sets.items())
    print(
        f"wrote {path}: {mesh.n_nodes} nodes, {mesh.n_cells} {mesh.cell_type} cells; "
        f"node sets {sets}"
    )


def add_mesh_command(sub) -> None:
    p = sub.add_parser("mesh", help="generate a plane mesh for a flexible body")
    kinds = p.add_subparsers(dest="mesh_kind", required=True)
    s = kinds.add_parser(
        "strip",
        help="structured mesh of the strip x in [0, L], y in [-H/2, H/2]",
        description=(
            "A rectangle meshed with NX x NY quadrilaterals (or twice as many "
            "triangles), linear or quadratic, with node sets left, right and mid "
            "(mid only when x = L/2 is a node line)."
        ),
    )
    s.add_argument("--length", type=float, required=True, help="L [m]")
    s.add_argument("--height", type=float, required=True, help="H [m]")
    s.add_argument("--nx", type=int, required=True, help="cells along x")
    s.add_argument("--ny", type=int, required=True, help="cells across y")
    s.add_argument("--cell", choices=("quad", "triangle"), default="quad")
    s.add_argument("--order", type=int, choices=(1, 2), default=1, help="1 linear, 2 quadratic")
    s.add_argument("out", help="output file: .vtu, .msh (gmsh 2.2), .vtk, .xdmf")
    s.set_defaults(func=cmd_mesh_strip)
