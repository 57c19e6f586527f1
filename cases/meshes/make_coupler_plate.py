"""Generate the meshes of the four-bar's coupler plate (cases/four_bar_plate.py) with gmsh.

gmsh is not a flexdae dependency; run this with any Python that has gmsh
(``pip install gmsh``, headless)::

    python3 -m venv /tmp/gv && /tmp/gv/bin/pip install gmsh
    /tmp/gv/bin/python cases/meshes/make_coupler_plate.py

The plate (body frame, metres): a triangle of pin centres A = (0, 0),
B = (B_X, 0) and the coupler point P = (P_X, P_Y), rounded by CORNER_RADIUS
about each of them (the convex hull of three discs), with the two pin holes
(radius PIN_RADIUS) at A and B and three lightening holes (HOLES). A lies at
the origin and B on the x axis so that the reference conditions A.x, A.y, B.y
make the body frame's x axis the line AB (flexdae.modes.sets).

Quadratic triangles (meshio ``triangle6``), written as gmsh 4.1 ASCII with
physical groups: curves ``A`` and ``B`` (the pin-hole boundaries: their nodes
are the node sets the case couples the pins to), point ``P`` (embedded in the
surface, so it is a mesh node) and surface ``plate``. One file per entry of
MESHES: ``coupler_plate_coarse.msh`` (small enough for the "Nodal" set) and
``coupler_plate_fine.msh`` (the mesh-convergence check).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import gmsh

B_X = 0.35  # m, |AB|
P_X, P_Y = 0.2, 0.15  # m, the coupler point
CORNER_RADIUS = 0.025  # m, rounding of the corners about A, B, P
PIN_RADIUS = 0.008  # m
HOLES = ((0.194, 0.0646, 0.052), (0.085, 0.02, 0.018), (0.29, 0.018, 0.018))  # x, y, r [m]
# name -> (element size on the boundary [m], element size in the interior [m])
MESHES = {"nodal": (0.04, 0.05), "coarse": (0.019, 0.028), "fine": (0.006, 0.009)}

HERE = Path(__file__).resolve().parent


def _hull_polygon(centres, r):
    """Vertices of the polygon whose union with the discs of radius r about the
    (counter-clockwise) centres is their convex hull: each edge offset outwards."""
    pts = []
    n = len(centres)
    for i in range(n):
        (x0, y0), (x1, y1) = centres[i], centres[(i + 1) % n]
        L = math.hypot(x1 - x0, y1 - y0)
        nx, ny = (y1 - y0) / L, -(x1 - x0) / L  # outward normal of a CCW polygon
        pts += [(x0 + r * nx, y0 + r * ny), (x1 + r * nx, y1 + r * ny)]
    return pts


def build(name: str, h_edge: float, h_inner: float) -> Path:
    gmsh.initialize(["-noenv"])
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add(f"coupler_plate_{name}")
    occ = gmsh.model.occ
    centres = [(0.0, 0.0), (B_X, 0.0), (P_X, P_Y)]
    poly = _hull_polygon(centres, CORNER_RADIUS)
    tags = [occ.addPoint(x, y, 0.0) for x, y in poly]
    lines = [occ.addLine(tags[i], tags[(i + 1) % len(tags)]) for i in range(len(tags))]
    hexagon = occ.addPlaneSurface([occ.addCurveLoop(lines)])
    discs = [occ.addDisk(x, y, 0.0, CORNER_RADIUS, CORNER_RADIUS) for x, y in centres]
    plate, _ = occ.fuse([(2, hexagon)], [(2, d) for d in discs])
    holes = [occ.addDisk(x, y, 0.0, PIN_RADIUS, PIN_RADIUS) for x, y in centres[:2]]
    holes += [occ.addDisk(x, y, 0.0, r, r) for x, y, r in HOLES]
    plate, _ = occ.cut(plate, [(2, h) for h in holes])
    occ.synchronize()
    (surf,) = [t for d, t in plate if d == 2]
    p_tag = occ.addPoint(P_X, P_Y, 0.0)
    occ.synchronize()
    gmsh.model.mesh.embed(0, [p_tag], 2, surf)

    def circle_at(x, y, r):
        """The boundary curve of the plate that is the circle of radius r about (x, y)."""
        found = []
        for _, c in gmsh.model.getBoundary([(2, surf)], oriented=False):
            lo = gmsh.model.getBoundingBox(1, abs(c))
            if all(abs(a - b) < 1e-6 * B_X for a, b in zip(lo, (x - r, y - r, 0, x + r, y + r, 0))):
                found.append(abs(c))
        if len(found) != 1:
            raise RuntimeError(f"expected one boundary circle at ({x}, {y}), found {found}")
        return found[0]

    gmsh.model.addPhysicalGroup(1, [circle_at(0.0, 0.0, PIN_RADIUS)], name="A")
    gmsh.model.addPhysicalGroup(1, [circle_at(B_X, 0.0, PIN_RADIUS)], name="B")
    gmsh.model.addPhysicalGroup(0, [p_tag], name="P")
    gmsh.model.addPhysicalGroup(2, [surf], name="plate")

    bnd = [abs(c) for _, c in gmsh.model.getBoundary([(2, surf)], oriented=False)]
    field = gmsh.model.mesh.field
    dist = field.add("Distance")
    field.setNumbers(dist, "CurvesList", bnd)
    thr = field.add("Threshold")
    field.setNumber(thr, "InField", dist)
    field.setNumber(thr, "SizeMin", h_edge)
    field.setNumber(thr, "SizeMax", h_inner)
    field.setNumber(thr, "DistMin", 0.5 * h_edge)
    field.setNumber(thr, "DistMax", 3 * h_edge)
    field.setAsBackgroundMesh(thr)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay
    gmsh.option.setNumber("Mesh.ElementOrder", 2)
    gmsh.option.setNumber("Mesh.HighOrderOptimize", 1)
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.option.setNumber("Mesh.Binary", 0)
    gmsh.model.mesh.generate(2)
    out = HERE / f"coupler_plate_{name}.msh"
    gmsh.write(str(out))
    n_nodes = len(gmsh.model.mesh.getNodes(2, surf, includeBoundary=True)[0])
    gmsh.finalize()
    print(f"{out.name}: {n_nodes} nodes, {out.stat().st_size / 1024:.0f} kB")
    return out


if __name__ == "__main__":
    for key in sys.argv[1:] or MESHES:
        build(key, *MESHES[key])
