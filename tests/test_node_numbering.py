"""One node numbering: a node named by one number is numbered 1..n everywhere.

Joints and forces ``(body, k)``, DOF names ``"ky"``, ``Results.deformation(body,
node=k)`` / ``node_positions(body, node=k)`` and ``PlaneMesh.node_number`` take
or give node numbers; arrays over nodes (``deformation(body)``'s node axis,
mesh node sets) are in node order, node k at position k - 1.

Expected values: the simply supported Euler-Bernoulli beam under a central
load P deflects P L^3 / (48 E I) at mid-span (cubic elements are exact at the
nodes for nodal loads); the pinned nodes stay where their joints hold them.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd

L, E, P, D = 1.0, 2.0e11, 100.0, 0.02  # m, Pa, N, m (a round steel rod)


@pytest.fixture(scope="module")
def pinned_beam():
    """A 4-element beam pinned at node 1 and on a roller at node 5, loaded at node 3
    (mid-span), started
    quasi-static: at t = 0 its deflection is the static one."""
    sec = fd.Section.circle(D)
    beam = fd.Beam(L, 4, sec, fd.Material(E, 7850.0))
    model = fd.Model("pinned_beam").add(
        fd.FlexibleBody("rod", fd.mode_set(beam, "Nodal")),
        fd.RigidBody("roller", 0.01, 1e-6, position=(L, 0.0)),
        fd.Revolute("left", ("rod", 1), ground=(0.0, 0.0)),
        fd.Revolute("right", ("rod", 5), ("roller", "cm")),
        fd.Prismatic("slide", ("roller", "cm"), direction=(1.0, 0.0)),
        fd.PointForce("load", ("rod", 3), (0.0, -P)),
    )
    res = fd.simulate(model, 1e-4, dt_out=1e-4, initial="quasi-static")
    assert res.success, res.message
    return res, sec


def test_the_node_numbered_3_is_the_loaded_mid_span_node(pinned_beam):
    res, sec = pinned_beam
    static = -P * L**3 / (48 * E * sec.second_moment)
    mid = res.deformation("rod", node=3)
    assert mid.shape == (res.t.size, 2)
    assert mid[0, 1] == pytest.approx(static, rel=1e-9)
    np.testing.assert_array_equal(mid, res.deformation("rod")[:, 2])  # node k at k - 1


def test_joints_and_results_name_the_same_nodes(pinned_beam):
    res, _ = pinned_beam
    np.testing.assert_allclose(res.node_positions("rod", node=1)[0], (0.0, 0.0), atol=1e-12)
    assert res.node_positions("rod", node=5)[0, 1] == pytest.approx(0.0, abs=1e-12)
    assert res.node_positions("rod", node=5)[0, 0] == pytest.approx(L, abs=1e-6)


@pytest.mark.parametrize("node", [0, 6, -1, 2.0, "3", True])
def test_a_node_outside_1_to_n_is_refused_by_number(pinned_beam, node):
    res, _ = pinned_beam
    with pytest.raises(fd.ModelError, match=r"body 'rod': node .* nodes are numbered 1\.\.5"):
        res.deformation("rod", node=node)


def test_a_joint_at_node_0_is_refused():
    beam = fd.Beam(L, 4, fd.Section.circle(D), fd.Material(E, 7850.0))
    body = fd.FlexibleBody("rod", fd.mode_set(beam, "1N"))
    with pytest.raises(fd.FlexdaeError, match=r"node 0 does not exist \(nodes 1\.\.5\)"):
        body.point(0)


def test_mesh_nodes_by_number_and_as_node_sets():
    """nearest_node is a node set of one (0-based, what Coupling takes); node_number
    the same node's number (what joints and DOF names take); a node set given as a
    point is refused with the way out."""
    mesh = fd.strip_mesh(L, 0.1, 8, 2)
    p = (L / 2, 0.05)
    near = mesh.nearest_node(p)
    number = mesh.node_number(p)
    assert near.shape == (1,) and number == int(near[0]) + 1
    np.testing.assert_allclose(mesh.points[near[0]], p, atol=1e-12)
    fe = fd.PlaneElastic(mesh, fd.Material(E, 7850.0, poissons_ratio=0.3), 0.01)
    rod = fd.CoupledModel(
        fe,
        [fd.Coupling("A", "left"), fd.Coupling("B", "right"), fd.Coupling("P", near)],
    )
    s0, _ = rod.point_rows(number)
    np.testing.assert_allclose(s0, p, atol=1e-12)
    with pytest.raises(fd.FlexdaeError, match=r"is a node set .*mesh\.node_number"):
        rod.point_rows(near)
