"""Interpolation elements (RBE3, RBE2) and the coupled structure (flexdae.fem.coupling).

Tiers: the change of variables u = T z reproduces each coupling's definition
exactly (closed form, round-off); rigid motions; the RBE3 load distribution;
the equilibrium of a cantilever strip held and loaded through couplings.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as sla

from flexdae.errors import InputError, MeshError, ModeSetError
from flexdae.fem.beam import Material
from flexdae.fem.coupling import CoupledModel, Coupling
from flexdae.fem.plane import PlaneElastic
from flexdae.fem.strip import strip_mesh

E, NU, RHO, THICK = 2.1e11, 0.3, 7850.0, 0.01
STEEL = Material(E, RHO, poissons_ratio=NU)
L, H = 1.0, 0.1


def cross(d, u):
    return d[..., 0] * u[..., 1] - d[..., 1] * u[..., 0]


def itilde(d):
    return np.column_stack([-d[:, 1], d[:, 0]])


@pytest.fixture(scope="module")
def fe():
    return PlaneElastic(strip_mesh(L, H, 20, 2, cell="quad", order=2), STEEL, THICK)


@pytest.fixture(scope="module")
def model(fe):
    """A: RBE3 on the left edge (default point and weights); B: RBE2 on the right edge
    about an offset point; C: RBE3 on the mid line, offset point, weights 1..5."""
    return CoupledModel(
        fe,
        [
            Coupling("A", "left"),
            Coupling("B", "right", kind="rbe2", point=[1.05, 0.02]),
            Coupling("C", "mid", point=[0.5, 0.03], weights=np.arange(1.0, 6.0)),
        ],
    )


def test_rbe3_point_dofs_are_the_weighted_fit_of_its_nodes(fe, model):
    """For random z, u = T z gives A's translation as the average of its nodes' and its
    rotation as the least-squares rotation sum w (d x u) / sum w |d|^2 (point at the
    centroid); for C (offset point, weights) the rigid fit evaluated at the point. Exact:
    1e-13 relative."""
    rng = np.random.default_rng(7)
    T = model.T
    X = fe.mesh.points
    for _ in range(3):
        z = rng.normal(size=model.ndof)
        u = (T @ z).reshape(-1, 2)
        A = fe.mesh.node_set("left")
        d = X[A] - X[A].mean(axis=0)
        np.testing.assert_allclose(model.coupling_point("A"), X[A].mean(axis=0), atol=1e-15)
        assert u[A].mean(axis=0) == pytest.approx(
            z[[model.dof("A.x"), model.dof("A.y")]], rel=1e-13
        )
        theta = np.sum(cross(d, u[A])) / np.sum(d**2)
        assert theta == pytest.approx(z[model.dof("A.r")], rel=1e-13)

        C = fe.mesh.node_set("mid")
        w = np.arange(1.0, 6.0) / 15.0
        c = w @ X[C]
        r = X[C] - c
        theta_c = np.sum(w * cross(r, u[C])) / np.sum(w * np.sum(r**2, axis=1))
        up = w @ u[C] + theta_c * itilde((np.array([0.5, 0.03]) - c)[None, :])[0]
        assert theta_c == pytest.approx(z[model.dof("C.r")], rel=1e-13)
        assert up == pytest.approx(z[[model.dof("C.x"), model.dof("C.y")]], rel=1e-13)


def test_rbe2_nodes_follow_the_point_rigidly(fe, model):
    """u_i = u_B + theta_B Itilde (X_i - X_B) for every node of B, for random z (1e-14)."""
    rng = np.random.default_rng(3)
    z = rng.normal(size=model.ndof)
    u = (model.T @ z).reshape(-1, 2)
    B = fe.mesh.node_set("right")
    uB = z[[model.dof("B.x"), model.dof("B.y")]]
    rigid = uB + z[model.dof("B.r")] * itilde(fe.mesh.points[B] - [1.05, 0.02])
    np.testing.assert_allclose(u[B], rigid, atol=1e-14 * np.abs(z).max())
    with pytest.raises(ModeSetError, match="'41x' moves rigidly with coupling 'B'; use its"):
        model.dof("41x")  # node 41 is the first of the right edge of the 41 x 5 node grid


def test_change_of_variables_sizes_and_names(fe, model):
    """RBE3 trades 3 mesh DOFs for 3 point DOFs (T square and invertible), RBE2 its whole
    set (2 x 5 nodes) for 3; names round-trip through dof / dof_name."""
    assert model.ndof == fe.ndof - 10 + 3
    only_rbe3 = CoupledModel(fe, [Coupling("A", "left"), Coupling("C", "mid")])
    T = only_rbe3.T
    assert T.shape == (fe.ndof, fe.ndof)
    s = np.linalg.svd(T.toarray(), compute_uv=False)
    assert s.min() > 1e-3 * s.max()  # well conditioned: the pivoted masters
    assert model.point_dof_names == ("A.x", "A.y", "A.r", "B.x", "B.y", "B.r", "C.x", "C.y", "C.r")
    for i in range(model.ndof):
        assert model.dof(model.dof_name(i)) == i
    assert model.dof_name(model.dof("2y")) == "2y" and model.dof("2Y") == model.dof("2y")
    assert model.mass == "consistent"
    assert model.n_nodes == fe.n_nodes and model.length_scale == pytest.approx(np.hypot(L, H))


def test_rigid_modes(fe, model):
    """K_z annihilates rigid_modes(), T maps them onto the mesh rigid motions (1, 0),
    (0, 1), (-y, x) exactly, and M_z gives them the strip's mass rho t L H."""
    R = model.rigid_modes()
    K = model.stiffness()
    assert np.max(np.abs(K @ R)) < 1e-12 * abs(K).max() * np.abs(R).max()
    x = fe.mesh.points
    n = fe.n_nodes
    mesh_rigid = np.column_stack(
        [np.tile([1.0, 0.0], n), np.tile([0.0, 1.0], n), itilde(x).ravel()]
    )
    np.testing.assert_allclose(model.T @ R, mesh_rigid, atol=1e-14)
    M = model.mass_matrix()
    mass = RHO * THICK * L * H
    assert R[:, 0] @ M @ R[:, 0] == pytest.approx(mass, rel=1e-12)
    assert R[:, 1] @ M @ R[:, 1] == pytest.approx(mass, rel=1e-12)
    assert abs(M - M.T).max() == 0.0


def test_unit_point_force_is_the_rbe3_load_distribution(fe, model):
    """A unit generalised force on A.x stands for the nodal forces w_i = 1/5 in x on A's
    nodes: f = T^-T e_A.x (T square) equals coupling_forces("A", (1, 0))."""
    only_rbe3 = CoupledModel(fe, [Coupling("A", "left")])
    T = only_rbe3.T.tocsc()
    e = np.zeros(only_rbe3.ndof)
    e[only_rbe3.dof("A.x")] = 1.0
    f = sla.spsolve(T.T.tocsc(), e)
    A = fe.mesh.node_set("left")
    expected = np.zeros(fe.ndof)
    expected[2 * A] = 0.2
    np.testing.assert_allclose(f, expected, atol=1e-14)
    np.testing.assert_allclose(only_rbe3.coupling_forces("A", [1.0, 0.0]), expected, atol=1e-15)


@pytest.mark.parametrize("name", ["A", "B", "C"])
def test_coupling_forces_are_statically_equivalent(fe, model, name):
    """Sum of the nodal forces = F, their moment about the point = M, and T^T f is the
    generalised load (F, M) on the point's DOFs and zero on every other coordinate."""
    F, Mz = np.array([3.0, -2.0]), 5.0
    f = model.coupling_forces(name, F, Mz)
    nodes = model.coupling_nodes(name)
    fi = f.reshape(-1, 2)
    assert np.count_nonzero(np.any(fi != 0.0, axis=1)) == nodes.size
    np.testing.assert_allclose(fi[nodes].sum(axis=0), F, rtol=1e-13)
    d = fe.mesh.points[nodes] - model.coupling_point(name)
    assert np.sum(cross(d, fi[nodes])) == pytest.approx(Mz, rel=1e-12)
    Q = model.T.T @ f
    expected = np.zeros(model.ndof)
    expected[[model.dof(f"{name}.{c}") for c in "xyr"]] = [F[0], F[1], Mz]
    np.testing.assert_allclose(Q, expected, atol=1e-12)


@pytest.mark.parametrize("kind", ["rbe2", "rbe3"])
def test_cantilever_through_couplings_is_in_equilibrium(fe, kind):
    """Strip held by an RBE3 point A on its left edge (A.x = A.y = A.r = 0) and loaded at B
    on its right edge (F = (200, -1000) N, M = 30 N m). The reaction at A, K_z z - Q on A's
    DOFs, is minus the load: force -F, moment about A -(M + (X_B - X_A) x F) (statics, to
    1e-9 relative); the mesh's internal forces K u sum to F over B's nodes (the forces the
    coupling applies), to -F over A's and vanish elsewhere.

    The tip deflection is 0..5 % above the beam's, P L^3/(3EI) + P L/(kappa G A) - M L^2/(2EI)
    (3.1 % measured): the RBE3 root holds the edge only on average and takes its reaction
    as equal nodal forces w_i F plus the linear moment distribution, whose local
    deformation makes the strip more flexible than a clamped one (3.0 % at 20 x 2, 2.2 % at
    40 x 4 for the tip force alone, measured; the clamped strip is 0.2 % stiffer than
    Timoshenko, test_plane_fe)."""
    model = CoupledModel(fe, [Coupling("A", "left"), Coupling("B", "right", kind=kind)])
    F, Mz = np.array([200.0, -1000.0]), 30.0
    K = model.stiffness()
    Q = model.T.T @ model.coupling_forces("B", F, Mz)
    held = [model.dof(f"A.{c}") for c in "xyr"]
    free = np.setdiff1d(np.arange(model.ndof), held)
    z = np.zeros(model.ndof)
    z[free] = sla.spsolve(K[free][:, free].tocsc(), Q[free])
    reaction = (K @ z - Q)[held]
    XA, XB = model.coupling_point("A"), model.coupling_point("B")
    np.testing.assert_allclose(reaction[:2], -F, rtol=1e-9)
    assert reaction[2] == pytest.approx(-(Mz + cross(XB - XA, F)), rel=1e-9)

    r = (fe.stiffness() @ (model.T @ z)).reshape(-1, 2)
    A, B = model.coupling_nodes("A"), model.coupling_nodes("B")
    np.testing.assert_allclose(r[B].sum(axis=0), F, rtol=1e-9)
    np.testing.assert_allclose(r[A].sum(axis=0), -F, rtol=1e-9)
    rest = np.setdiff1d(np.arange(fe.n_nodes), np.concatenate([A, B]))
    assert np.abs(r[rest]).max() < 1e-9 * np.abs(F).max()

    I, area, G = THICK * H**3 / 12, THICK * H, E / (2 * (1 + NU))
    P = -F[1]
    timo = P * L**3 / (3 * E * I) + P * L / (5 / 6 * G * area)
    # the moment and the axial force add M L^2/(2EI) and nothing transverse
    expected = -timo + Mz * L**2 / (2 * E * I)
    assert 0.0 < z[model.dof("B.y")] / expected - 1 < 0.05


def test_single_node_coupling_has_no_rotation(fe):
    """One node (or nodes at one position): x and y only; asking for .r or a moment raises."""
    model = CoupledModel(fe, [Coupling("P", np.array([3]))])
    assert model.point_dof_names == ("P.x", "P.y")
    assert not model.has_rotation("P")
    with pytest.raises(ModeSetError, match="'P' has no rotation DOF"):
        model.dof("P.r")
    with pytest.raises(ModeSetError, match="cannot carry moment=1.0"):
        model.coupling_forces("P", [1.0, 0.0], 1.0)
    np.testing.assert_allclose(model.coupling_forces("P", [1.0, 2.0])[6:8], [1.0, 2.0])


def test_point_rows(fe, model):
    """A coupling's rows select its x, y; a node's are rows 2k, 2k+1 of T."""
    s0, S = model.point_rows("B")
    np.testing.assert_allclose(s0, [1.05, 0.02])
    assert S[0, model.dof("B.x")] == 1.0 and S[1, model.dof("B.y")] == 1.0 and S.sum() == 2.0
    s0, S = model.point_rows(17)
    np.testing.assert_allclose(s0, fe.mesh.points[16])
    np.testing.assert_allclose(S, model.T[[32, 33]].toarray())
    s1, S1 = model.point_rows("node17")
    np.testing.assert_array_equal(S1, S)
    with pytest.raises(ModeSetError, match="neither a coupling .* nor a node 1..205"):
        model.point_rows(0)


def test_bad_couplings(fe, model):
    with pytest.raises(ModeSetError, match=r"unknown DOF 'Q.x'; point DOFs: A.x, .*nodes 1..205"):
        model.dof("Q.x")
    with pytest.raises(ModeSetError, match=r"unknown DOF '206x'"):
        model.dof("206x")
    with pytest.raises(InputError, match="used more than once"):
        CoupledModel(fe, [Coupling("A", "left"), Coupling("A", "right")])
    with pytest.raises(InputError, match=r"node index 0 \(node 1\) is also in coupling 'A'"):
        CoupledModel(fe, [Coupling("A", "left"), Coupling("Z", np.array([0, 1]))])
    for bad in ("17x", "node3", "a.b", "12"):
        with pytest.raises(InputError, match="must not look like a node DOF"):
            Coupling(bad, "left")
    with pytest.raises(InputError, match="3 weights for 5 nodes"):
        CoupledModel(fe, [Coupling("A", "left", weights=[1, 2, 3])])
    with pytest.raises(MeshError, match=r"coupling 'A'.*no node set 'tip' \(available: 'left'"):
        CoupledModel(fe, [Coupling("A", "tip")])
    with pytest.raises(InputError, match="did you mean 'rbe2'"):
        Coupling("A", "left", kind="RBE2")
    with pytest.raises(ModeSetError, match="no coupling 'Q'"):
        model.coupling_forces("Q", [1.0, 0.0])
