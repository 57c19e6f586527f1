"""Plane-stress/strain finite elements (flexdae.fem.plane, flexdae.fem.strip).

Tiers: patch tests (exact to round-off), mass totals (exact integrals),
the cantilever strip against Timoshenko beam theory and its convergence
rate, the clamped-free frequencies against the exact Timoshenko beam, the
mesh errors, and the meshio round trip of ``flexdae mesh strip``.
"""

from __future__ import annotations

import logging

import meshio
import numpy as np
import pytest
import scipy.linalg as sl
import scipy.sparse.linalg as sla
from scipy.optimize import brentq

from flexdae.cli.main import main as cli_main
from flexdae.errors import InputError, MeshError
from flexdae.fem.beam import Material
from flexdae.fem.plane import PlaneElastic, PlaneMesh, read_mesh
from flexdae.fem.strip import strip_mesh

E, NU, RHO, THICK = 2.1e11, 0.3, 7850.0, 0.01
STEEL = Material(E, RHO, poissons_ratio=NU)
G = E / (2 * (1 + NU))
KAPPA = 5.0 / 6.0
KINDS = [("triangle", 1), ("triangle", 2), ("quad", 1), ("quad", 2)]
KIND_IDS = ["tri3", "tri6", "quad4", "quad9"]


def distorted(cell: str, order: int, seed: int = 1) -> PlaneMesh:
    """A 2 x 1 m rectangle, 4 x 3 cells, every interior node moved randomly by up to
    0.12 of the node spacing (mid-side nodes too: curved edges for quadratic cells)."""
    m = strip_mesh(2.0, 1.0, 4, 3, cell=cell, order=order)
    p = m.points.copy()
    hx, hy = 2.0 / (4 * order), 1.0 / (3 * order)
    inner = (p[:, 0] > 1e-9) & (p[:, 0] < 2 - 1e-9) & (np.abs(p[:, 1]) < 0.5 - 1e-9)
    rng = np.random.default_rng(seed)
    p[inner] += rng.uniform(-0.12, 0.12, (inner.sum(), 2)) * [hx, hy]
    return PlaneMesh(p, m.cell_type, m.cells, m.node_sets, name=f"distorted {m.cell_type}")


def boundary_nodes(m: PlaneMesh) -> np.ndarray:
    x0, y0 = m.points.min(axis=0)
    x1, y1 = m.points.max(axis=0)
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    edges = [m.nodes_on_segment(a, b) for a, b in zip(corners, corners[1:] + corners[:1])]
    return np.unique(np.concatenate(edges))


def rigid_motions(points: np.ndarray) -> np.ndarray:
    n = points.shape[0]
    rot = np.column_stack([-points[:, 1], points[:, 0]]).ravel()
    return np.column_stack([np.tile([1.0, 0.0], n), np.tile([0.0, 1.0], n), rot])


# -- patch tests -----------------------------------------------------------------


@pytest.mark.parametrize("plane", ["stress", "strain"])
@pytest.mark.parametrize(("cell", "order"), KINDS, ids=KIND_IDS)
def test_patch_linear_field_gives_exact_constant_stress(cell, order, plane):
    """Linear boundary displacements on a distorted patch: the interior nodes take the
    linear field and every node the constant stress C eps (isoparametric completeness;
    expected to round-off, ~1e-13 measured)."""
    m = distorted(cell, order)
    fe = PlaneElastic(m, STEEL, THICK, plane=plane)
    K = fe.stiffness()
    a = np.array([1e-3, -2e-3])
    B = np.array([[1.0e-3, 2.0e-3], [-5.0e-4, 3.0e-3]])
    exact = (a + m.points @ B.T).ravel()
    bnd = boundary_nodes(m)
    fixed = np.concatenate([2 * bnd, 2 * bnd + 1])
    free = np.setdiff1d(np.arange(fe.ndof), fixed)
    assert free.size > 0
    u = exact.copy()
    u[free] = sla.spsolve(K[free][:, free].tocsc(), -K[free][:, fixed] @ exact[fixed])
    assert np.max(np.abs(u - exact)) < 1e-10 * np.max(np.abs(exact))

    eps = 0.5 * (B + B.T)
    lam, mu = fe.lame
    sig = 2 * mu * eps + lam * np.trace(eps) * np.eye(2)
    sigma, vm = fe.stress(u)
    scale = np.abs(sig).max()
    assert np.max(np.abs(sigma - [sig[0, 0], sig[1, 1], sig[0, 1]])) < 1e-10 * scale
    sxx, syy, sxy = sig[0, 0], sig[1, 1], sig[0, 1]
    if plane == "stress":
        vm_exact = np.sqrt(sxx**2 - sxx * syy + syy**2 + 3 * sxy**2)
        assert lam == pytest.approx(E * NU / (1 - NU**2), rel=1e-14)  # lambda* of plane stress
    else:
        szz = NU * (sxx + syy)
        vm_exact = np.sqrt(
            0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3 * sxy**2
        )
    assert np.max(np.abs(vm - vm_exact)) < 1e-10 * vm_exact


@pytest.mark.parametrize(("cell", "order"), KINDS, ids=KIND_IDS)
def test_rigid_motions_are_stress_free(cell, order):
    """K annihilates the two translations and the linearised rotation (to round-off)."""
    m = distorted(cell, order)
    K = PlaneElastic(m, STEEL, THICK).stiffness()
    R = rigid_motions(m.points)
    assert np.max(np.abs(K @ R)) < 1e-12 * abs(K).max() * np.abs(R).max()
    assert abs(K - K.T).max() < 1e-12 * abs(K).max()


# -- mass --------------------------------------------------------------------------


@pytest.mark.parametrize(("cell", "order"), KINDS, ids=KIND_IDS)
def test_mass_totals_and_lumped_positivity(cell, order):
    """Consistent and lumped mass carry rho t A per direction (A = 2 m^2 exactly: the
    distortion moves interior nodes only); the lumped diagonal is positive (HRZ on the
    quadratic cells, whose row sums vanish at tri6 corners); the consistent mass gives
    the exact polar moment rho t int |x|^2 dA = rho t (h L^3/3 + L h^3/12)."""
    m = distorted(cell, order)
    total = RHO * THICK * 2.0
    R = rigid_motions(m.points)
    x0 = m.points.ravel()
    for mass in ("consistent", "lumped"):
        fe = PlaneElastic(m, STEEL, THICK, mass=mass)
        M = fe.mass_matrix()
        assert fe.area == pytest.approx(2.0, rel=1e-13)
        assert fe.total_mass == pytest.approx(total, rel=1e-13)
        for k in (0, 1):
            assert R[:, k] @ M @ R[:, k] == pytest.approx(total, rel=1e-13)
        assert R[:, 0] @ M @ R[:, 1] == pytest.approx(0.0, abs=1e-13 * total)
        if mass == "lumped":
            assert M.nnz == fe.ndof and M.diagonal().min() > 0.0
        else:
            J0 = RHO * THICK * (1.0 * 2.0**3 / 3 + 2.0 * 1.0**3 / 12)
            assert x0 @ M @ x0 == pytest.approx(J0, rel=1e-12)
    if order == 2 and cell == "triangle":
        rows = np.asarray(PlaneElastic(m, STEEL, THICK).mass_matrix().sum(axis=1)).ravel()
        assert rows.min() <= 1e-12 * total  # why HRZ: tri6 corner row sums are <= 0


# -- cantilever strip ----------------------------------------------------------------

L_C, H_C, P = 1.0, 0.1, 1000.0  # L/h = 10


def edge_shear_load(m: PlaneMesh, nodes: np.ndarray, total: float, height: float) -> np.ndarray:
    """Consistent nodal loads of a uniform shear traction total/height on a straight
    vertical edge (2-point trapezoid for linear, Simpson 1/6, 4/6, 1/6 for quadratic)."""
    nodes = nodes[np.argsort(m.points[nodes, 1])]
    y = m.points[nodes, 1]
    q = total / height
    f = np.zeros(2 * m.n_nodes)
    step = m.order
    for a in range(0, len(nodes) - 1, step):
        seg = nodes[a : a + step + 1]
        w = [0.5, 0.5] if step == 1 else [1 / 6, 4 / 6, 1 / 6]
        f[2 * seg + 1] += q * (y[a + step] - y[a]) * np.array(w)
    return f


def tip_deflection(cell: str, order: int, nx: int, ny: int) -> float:
    """Mean y displacement of the tip edge [m], left edge clamped (u = v = 0)."""
    m = strip_mesh(L_C, H_C, nx, ny, cell=cell, order=order)
    fe = PlaneElastic(m, STEEL, THICK)
    K = fe.stiffness()
    left = m.node_set("left")
    free = np.setdiff1d(np.arange(fe.ndof), np.concatenate([2 * left, 2 * left + 1]))
    f = edge_shear_load(m, m.node_set("right"), P, H_C)
    assert f.sum() == pytest.approx(P, rel=1e-14)
    u = np.zeros(fe.ndof)
    u[free] = sla.spsolve(K[free][:, free].tocsc(), f[free])
    return float(np.mean(u[2 * m.node_set("right") + 1]))


def timoshenko_tip() -> tuple[float, float]:
    I, A = THICK * H_C**3 / 12, THICK * H_C
    bending = P * L_C**3 / (3 * E * I)
    return bending, bending + P * L_C / (KAPPA * G * A)


def test_cantilever_tip_deflection_matches_timoshenko():
    """Quadratic cells against Timoshenko, delta = P L^3/(3EI) + P L/(kappa G A).

    At L/h = 10 the shear term is 0.78 % of the bending one. The 2D strip differs from
    the beam in two ways: the clamped edge holds every node (no Poisson contraction, no
    warping of the root section) and the shear stress is distributed over the depth as
    the 2D solution makes it, not through kappa = 5/6. Refining quad9 20x2 -> 40x4 -> 80x8
    gives -0.27 %, -0.20 %, -0.18 % (measured): the converged 2D model is ~0.17 % stiffer
    than Timoshenko, a fifth of the shear term. Tolerance 0.4 %, half the shear term: it
    fails if shear flexibility is lost (Euler-Bernoulli is -0.77 %) or doubled.
    """
    eb, timo = timoshenko_tip()
    d = {n: tip_deflection("quad", 2, 10 * n, n) for n in (2, 4, 8)}
    err = {n: v / timo - 1 for n, v in d.items()}
    assert abs(err[4]) < 4e-3 and abs(err[8]) < 4e-3
    assert eb / timo - 1 < -7e-3  # Euler-Bernoulli alone would fail the tolerance
    # refinement: converging (successive changes shrink), to a 2D model stiffer than the beam
    assert abs(d[8] - d[4]) < 0.5 * abs(d[4] - d[2])
    assert -3e-3 < err[8] < 0.0
    assert tip_deflection("triangle", 2, 40, 4) / timo - 1 == pytest.approx(err[4], abs=1e-3)


def test_cantilever_linear_quads_converge_at_second_order():
    """quad4 (shear-locking bilinear cells) at 40x4, 80x8, 160x16 against the quad9 80x8
    reference (itself converged to ~2e-4 relative, previous test): the tip deflection error
    falls as h^2 (displacement error of a linear element in energy-norm h); fitted rate
    1.97 measured, errors 3.1 %, 0.80 %, 0.20 %."""
    ref = tip_deflection("quad", 2, 80, 8)
    hs, errs = [], []
    for n in (4, 8, 16):
        hs.append(H_C / n)
        errs.append(abs(tip_deflection("quad", 1, 10 * n, n) / ref - 1))
    rate = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 1.8 < rate < 2.2
    assert errs[-1] < 3e-3


# -- frequencies ------------------------------------------------------------------------

BETA_L = np.array([1.8751041, 4.6940911, 7.8547574])  # clamped-free Euler-Bernoulli roots


def timoshenko_frequencies(L, h, t, n_modes=3) -> np.ndarray:
    """Exact clamped-free Timoshenko beam frequencies [rad/s] (shear, kappa = 5/6, and rotary
    inertia): roots of the 2x2 free-end block of the transfer matrix expm(A L) of
    y = (w, psi, M, V): w' = psi + V/(kappa G A), psi' = M/(E I), M' = -V - rho I w^2 psi,
    V' = -rho A w^2 w; y(0) = (0, 0, M0, V0), M(L) = V(L) = 0."""
    I, A = t * h**3 / 12, t * h
    w_eb = BETA_L[:n_modes] ** 2 * np.sqrt(E * I / (RHO * A * L**4))

    def det(w):
        Am = np.array(
            [
                [0.0, 1.0, 0.0, 1.0 / (KAPPA * G * A)],
                [0.0, 0.0, 1.0 / (E * I), 0.0],
                [0.0, -RHO * I * w**2, 0.0, -1.0],
                [-RHO * A * w**2, 0.0, 0.0, 0.0],
            ]
        )
        return np.linalg.det(sl.expm(Am * L)[2:, 2:])

    out = []
    for w0 in w_eb:  # the Timoshenko root lies a few % below Euler-Bernoulli's
        grid = np.linspace(0.85 * w0, 1.001 * w0, 120)
        d = np.array([det(w) for w in grid])
        k = np.flatnonzero(np.sign(d[:-1]) != np.sign(d[1:]))[-1]
        out.append(brentq(det, grid[k], grid[k + 1], xtol=1e-10 * w0))
    return np.array(out), w_eb


@pytest.mark.parametrize("mass", ["consistent", "lumped"])
def test_clamped_free_strip_frequencies(mass):
    """First three bending frequencies of a clamped-free strip, L/h = 20, quad9 80x4.

    Euler-Bernoulli w_n = (beta_n L)^2 sqrt(E I/(rho A L^4)) overestimates them by the
    shear and rotary inertia that the Timoshenko beam adds: its exact frequencies are
    0.20 %, 1.36 %, 3.14 % lower. The 2D strip lies within 0.07, 0.09, 0.14 % of
    Timoshenko (consistent; refining to 160x8 changes this by < 0.01 %: what is left is
    the 2D shear distribution against kappa = 5/6 and the clamped root); tolerance
    0.3 %, below the Timoshenko correction of modes 2 and 3. The fourth mode is the first
    axial one, (pi/2) sqrt(E/rho)/L, within 0.06 % (measured; tolerance 0.2 %).
    """
    L, h = 1.0, 0.05
    m = strip_mesh(L, h, 80, 4, cell="quad", order=2)
    fe = PlaneElastic(m, STEEL, THICK, mass=mass)
    left = m.node_set("left")
    free = np.setdiff1d(np.arange(fe.ndof), np.concatenate([2 * left, 2 * left + 1]))
    K = fe.stiffness()[free][:, free].tocsc()
    M = fe.mass_matrix()[free][:, free].tocsc()
    vals = sla.eigsh(K, k=4, M=M, sigma=0.0, which="LM", return_eigenvectors=False)
    w = np.sqrt(np.sort(vals))
    w_t, w_eb = timoshenko_frequencies(L, h, THICK)
    np.testing.assert_allclose(w_t / w_eb - 1, [-0.0020, -0.0136, -0.0314], atol=2e-4)
    assert np.all(np.abs(w[:3] / w_t - 1) < 3e-3)
    assert w[2] / w_eb[2] - 1 < -0.02  # Euler-Bernoulli would be 3 % off
    assert w[3] / (0.5 * np.pi * np.sqrt(E / RHO) / L) == pytest.approx(1.0, abs=2e-3)


# -- bad meshes ------------------------------------------------------------------------


def square_tris(points=None, cells=None, **kw) -> meshio.Mesh:
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]) if points is None else points
    cl = [("triangle", np.array([[0, 1, 2], [0, 2, 3]]))] if cells is None else cells
    return meshio.Mesh(pts, cl, **kw)


@pytest.mark.parametrize(
    ("mesh", "words"),
    [
        (
            square_tris(cells=[("quad8", np.arange(8)[None, :])], points=np.zeros((8, 3))),
            ["'quad8'", "not supported", "triangle, triangle6, quad, quad9"],
        ),
        (square_tris(cells=[("line", np.array([[0, 1]]))]), ["no 2D cells", "line"]),
        (
            square_tris(
                cells=[("triangle", np.array([[0, 1, 2]])), ("quad", np.array([[0, 1, 2, 3]]))]
            ),
            ["mixes 2D cell types", "1 'quad'", "1 'triangle'"],
        ),
        (
            square_tris(points=np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.02], [0, 1, 0.0]])),
            ["not planar", "max |z| = 0.02", "node index 2"],
        ),
        (
            square_tris(cells=[("quad", np.array([[0, 1, 3, 2]]))]),  # a bow tie
            ["cell 0", "inverted or folded", "counter-clockwise", "a cell they pass on"],
        ),
        (
            square_tris(
                points=np.array(
                    [[0, 0, 0], [1, 0, 0], [0, 1, 0], [3, 0, 0], [4, 0, 0], [3, 1, 0.0]]
                ),
                cells=[("triangle", np.array([[0, 1, 2], [3, 4, 5]]))],
            ),
            ["2 disconnected parts", "3, 3"],
        ),
        (
            square_tris(
                points=np.array([[0, 0, 0], [1, 0, 0], [0.5, 1e-9, 0]]),
                cells=[("triangle", np.array([[0, 1, 2]]))],
            ),
            ["cell 0", "degenerate", "5.00e-10"],
        ),
        (
            square_tris(cells=[("tetra", np.array([[0, 1, 2, 3]]))]),
            ["3D cells", "tetra"],
        ),
    ],
    ids=["unsupported", "no-2d", "mixed", "z", "folded", "disconnected", "sliver", "3d"],
)
def test_bad_meshes_raise_mesh_error(mesh, words):
    with pytest.raises(MeshError) as info:
        PlaneMesh.from_meshio(mesh, name="bad.msh")
    msg = str(info.value)
    assert "bad.msh" in msg
    for w in words:
        assert w in msg, msg


def test_node_set_errors_and_selectors():
    m = strip_mesh(2.0, 0.5, 4, 2)
    with pytest.raises(MeshError, match=r"no node set 'tip' \(available: 'left', 'right', 'mid'\)"):
        m.node_set("tip")
    with pytest.raises(MeshError, match="node set 'e' is empty"):
        m.with_node_set("e", [])
    with pytest.raises(MeshError, match="refers to node index 99"):
        m.with_node_set("e", [99])
    with pytest.raises(MeshError, match=r"no node within .*nearest: 0.1 m away"):
        m.nodes_on_segment([0.0, 0.35], [2.0, 0.35])
    with pytest.raises(MeshError, match="no node in the box"):
        m.nodes_in_box([0.1, -0.1], [0.2, 0.1])
    top = m.nodes_on_segment([0.0, 0.25], [2.0, 0.25])
    np.testing.assert_allclose(m.points[top, 1], 0.25)
    assert top.size == 5
    np.testing.assert_array_equal(m.nodes_in_box([-1, -1], [0.0, 1.0]), m.node_set("left"))
    assert m.nearest_node([1.02, 0.01]).tolist() == [int(m.node_set("mid")[1])]
    assert m.node_number([1.02, 0.01]) == int(m.node_set("mid")[1]) + 1
    m2 = m.with_node_set("top", top)
    assert "top" in m2.node_sets and "top" not in m.node_sets  # a new mesh; m unchanged
    with pytest.raises(ValueError):
        m.points[0, 0] = 1.0  # read-only arrays


def test_material_and_model_arguments():
    with pytest.raises(InputError, match=r"poissons_ratio must be in \(-1, 0.5\), got 0.5"):
        Material(E, RHO, poissons_ratio=0.5)
    m = strip_mesh(1.0, 0.1, 2, 1)
    with pytest.raises(InputError, match="poissons_ratio is None"):
        PlaneElastic(m, Material(E, RHO), THICK)
    with pytest.raises(InputError, match="thickness must be positive"):
        PlaneElastic(m, STEEL, 0.0)
    with pytest.raises(InputError, match="did you mean 'strain'"):
        PlaneElastic(m, STEEL, THICK, plane="strian")
    with pytest.raises(InputError, match="nx must be >= 1, got 0"):
        strip_mesh(1.0, 0.1, 0, 1)
    with pytest.raises(InputError, match="order must be 1 .* or 2 .*, got 3"):
        strip_mesh(1.0, 0.1, 2, 1, order=3)
    with pytest.raises(MeshError, match="does not exist"):
        read_mesh("no/such/mesh.msh")


def test_gmsh_groups_and_unused_nodes(tmp_path, caplog):
    """A gmsh 2.2 file as gmsh writes it: physical line and point groups name node sets, a
    geometry point that no 2D cell uses is dropped and the sets renumbered."""
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [5, 5, 0.0]])  # node 4 unused
    cells = [
        meshio.CellBlock("triangle", np.array([[0, 1, 2], [0, 2, 3]])),
        meshio.CellBlock("line", np.array([[1, 2]])),
        meshio.CellBlock("vertex", np.array([[4], [3]])),
    ]
    mesh = meshio.Mesh(
        pts,
        cells,
        cell_data={
            "gmsh:physical": [np.array([7, 7]), np.array([1]), np.array([2, 2])],
            "gmsh:geometrical": [np.array([1, 1]), np.array([2]), np.array([3, 4])],
        },
        field_data={"right": np.array([1, 1]), "pts": np.array([2, 0]), "plate": np.array([7, 2])},
    )
    path = tmp_path / "plate.msh"
    meshio.write(path, mesh, file_format="gmsh22", binary=False)
    with caplog.at_level(logging.INFO, logger="flexdae.fem.plane"):
        m = read_mesh(path)
    assert "dropped 1 node" in caplog.text
    assert m.n_nodes == 4 and m.cell_type == "triangle"
    assert m.node_set("right").tolist() == [1, 2]
    assert m.node_set("pts").tolist() == [3]  # node 4 went with the unused point
    assert m.node_set("plate").tolist() == [0, 1, 2, 3]
    # cell sets (gmsh 4 physical groups, or any meshio mesh) and point sets
    cs = meshio.Mesh(
        pts[:4],
        [cells[0], cells[1]],
        cell_sets={"edge": [np.array([], dtype=int), np.array([0])]},
        point_sets={"corner": np.array([0])},
    )
    m = PlaneMesh.from_meshio(cs)
    assert m.node_set("edge").tolist() == [1, 2] and m.node_set("corner").tolist() == [0]


@pytest.mark.parametrize("suffix", [".vtu", ".msh"])
@pytest.mark.parametrize(("cell", "order"), [("quad", 2), ("triangle", 1)])
def test_strip_mesh_round_trip(tmp_path, capsys, suffix, cell, order):
    """``flexdae mesh strip`` writes the mesh and its node sets; read_mesh gets the same
    points, cells and sets back (a 3 x 2 quad9 strip has 7 x 5 = 35 nodes)."""
    out = tmp_path / f"strip{suffix}"
    args = ["mesh", "strip", "--length", "1.5", "--height", "0.2", "--nx", "3", "--ny", "2"]
    assert cli_main([*args, "--cell", cell, "--order", str(order), str(out)]) == 0
    ref = strip_mesh(1.5, 0.2, 3, 2, cell=cell, order=order)
    printed = capsys.readouterr().out
    assert f"{ref.n_nodes} nodes, {ref.n_cells} {ref.cell_type} cells" in printed
    assert ("mid" in ref.node_sets) == (order == 2)  # x = L/2 is a node line if order nx is even
    if order == 2:
        assert ref.n_nodes == 35
    back = read_mesh(out)
    assert back.cell_type == ref.cell_type
    np.testing.assert_allclose(back.points, ref.points, atol=1e-15)
    np.testing.assert_array_equal(back.cells, ref.cells)
    assert sorted(back.node_sets) == sorted(ref.node_sets)
    for k, v in ref.node_sets.items():
        np.testing.assert_array_equal(back.node_set(k), v)


def test_strip_mesh_sets_and_sizes():
    """Node counts (order nx + 1)(order ny + 1), the mid line only when order nx is even,
    and counter-clockwise cells covering the area L h."""
    for cell, order, nx, ny, n_cells in [("quad", 1, 3, 2, 6), ("triangle", 2, 3, 1, 6)]:
        m = strip_mesh(3.0, 0.3, nx, ny, cell=cell, order=order)
        assert m.n_nodes == (order * nx + 1) * (order * ny + 1)
        assert m.n_cells == n_cells
        assert ("mid" in m.node_sets) == (order * nx % 2 == 0)
        assert PlaneElastic(m, STEEL, 1.0).area == pytest.approx(0.9, rel=1e-14)
        np.testing.assert_allclose(m.points[m.node_set("right"), 0], 3.0)
        np.testing.assert_allclose(m.points[:, 1].min(), -0.15)
    assert strip_mesh(1.0, 0.1, 3, 1, cell="triangle", order=2).node_set("mid").size == 3
