"""The slider-crank's rod as a plane body from a mesh file (``--set rod_mesh=PATH``).

A variant of ``cases/slider_crank.py``, whose ``build`` calls ``mesh_rod``
when ``rod_mesh`` is set: the mesh is the rod's side view, x from 0 to L along
the axis and y across, centred on 0, with lines of nodes at x = 0, L/4, L/2
and L (``flexdae mesh strip`` with nx a multiple of 4 makes one).

Run: ``flexdae mesh strip --length 0.3048 --height 5.4994e-3 --nx 32 --ny 2
--order 2 rod.vtu`` then ``flexdae run cases/slider_crank.py --set
rod_mesh=rod.vtu --set mass=consistent``.
"""

from __future__ import annotations

import numpy as np

import flexdae as fd
from flexdae.cases.slider_crank import ROD_DIAMETER, ROD_LENGTH, ROD_MASS

__all__ = ["mesh_rod"]


def mesh_rod(p: dict):
    """The rod as a plane-stress body from ``rod_mesh``: RBE3 couplings ``A`` and ``B``
    on the end edges x = 0 and x = L (the pins), ``load`` on the nodes across x = L/4;
    the paper's simply supported frame (A.x, A.y, B.y held); density so that the rod
    keeps its mass, thickness (default) so that it keeps its cross-section area."""
    mesh = fd.read_mesh(p["rod_mesh"])
    X = mesh.points
    part = f"slider_crank: rod_mesh {p['rod_mesh']!r}"
    tol = 1e-9 * ROD_LENGTH
    if not (abs(X[:, 0].min()) < tol and abs(X[:, 0].max() - ROD_LENGTH) < tol):
        raise fd.MeshError(
            f"{part} spans x = {X[:, 0].min():g}..{X[:, 0].max():g} m; the rod's side view "
            f"must run from x = 0 to x = L = {ROD_LENGTH} m"
        )
    height = float(X[:, 1].max() - X[:, 1].min())
    thickness = p["rod_thickness"] or np.pi * ROD_DIAMETER**2 / 4 / height
    fd.errors.check_positive("slider_crank", "rod_thickness", thickness)
    across = {}
    for name, x in (
        ("A", 0.0),
        ("B", ROD_LENGTH),
        ("load", ROD_LENGTH / 4),
        ("mid", ROD_LENGTH / 2),
    ):
        nodes = np.flatnonzero(np.abs(X[:, 0] - x) <= tol)
        if nodes.size == 0:
            raise fd.MeshError(
                f"{part} has no nodes across x = {x:g} m, where the {name!r} section is "
                "(pins at x = 0 and L, load at L/4, probe at L/2): put a line of nodes there "
                "(a strip from flexdae mesh strip with nx a multiple of 4 has them)"
            )
        across[name] = nodes
    del across["mid"]  # the probe: the mean of the nodes there (probes), not a coupling
    couplings = [fd.Coupling(name, nodes) for name, nodes in across.items()]

    def plane(density):
        material = fd.Material(p["youngs_modulus"], density, poissons_ratio=p["rod_poisson"])
        return fd.PlaneElastic(mesh, material, thickness, mass=p["mass"])

    rho = ROD_MASS / (plane(1.0).area * thickness)  # the rod's mass
    dof = {"load": "load.y"}
    modes = fd.mode_set(
        fd.CoupledModel(plane(rho), couplings),
        p["coords"],
        reference=["A.x", "A.y", "B.y"],
        attach_dofs=[dof.get(p["attach_dof"], p["attach_dof"])],
        constraint_dofs=[dof.get(p["constraint_dof"], p["constraint_dof"])],
    )
    return modes, "A", "B", "load"
