"""``flexdae mesh``: generate plane meshes for flexible bodies and write them with meshio.

``flexdae.cli.main.build_parser`` calls ``add_mesh_command(subparsers)``.
Nothing here imports meshio or scikit-fem until a command runs.

Examples::

    flexdae mesh strip --length 1 --height 0.1 --nx 40 --ny 4 --order 2 rod.vtu
    flexdae mesh strip --length 1 --height 0.1 --nx 40 --ny 4 --cell triangle rod.msh

The node sets (``left``, ``right``, ``mid``) travel with the file
(``flexdae.fem.plane.write_mesh`` writes them, ``read_mesh`` reads them back).
"""

from __future__ import annotations

__all__ = ["add_mesh_command", "cmd_mesh_strip"]


def cmd_mesh_strip(args) -> None:
    from flexdae.fem.plane import write_mesh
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
