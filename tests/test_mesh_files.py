"""Mesh bodies from real files (issue 23, item 6): what reading a file does with
malformed and empty files, clockwise cells and length units, the node selectors
a pin hole needs, free-free mode sets, and reference conditions that follow the
line through the pins.

References: scipy's dense ``eigh`` on the same assembled matrices (free-free
sets; the pinned-pinned frame with the constraint across the line A-B written
as a null-space basis), the Euler-Bernoulli free-free beam (beta L = 4.7300,
7.8532, 10.9956), exact invariances (a rotated mesh has the same frequencies, a
mesh k times larger 1/k of them in plane stress), and exact geometry of
generated meshes.
"""

from __future__ import annotations

import logging

import meshio
import numpy as np
import pytest
import scipy.linalg as sla

from flexdae.errors import InputError, MeshError, ModeSetError
from flexdae.fem.beam import Beam, Material, Section
from flexdae.fem.coupling import CoupledModel, Coupling
from flexdae.fem.plane import PlaneElastic, PlaneMesh, read_mesh
from flexdae.fem.strip import strip_mesh
from flexdae.modes.sets import mode_set

E, NU, RHO, THICK = 2.1e11, 0.3, 7850.0, 0.005
STEEL = Material(E, RHO, poissons_ratio=NU)
LOGGER = "flexdae.fem.plane"
KINDS = [("triangle", 1), ("triangle", 2), ("quad", 1), ("quad", 2)]
KIND_IDS = ["tri3", "tri6", "quad4", "quad9"]


def annulus(r0: float, r1: float, n_r: int, n_t: int, centre=(0.0, 0.0)) -> PlaneMesh:
    """A ring of n_r x n_t bilinear quads, nodes on circles of radius
    r0 + (r1 - r0) i / n_r at angles 2 pi j / n_t about ``centre``."""
    r = np.linspace(r0, r1, n_r + 1)
    t = 2 * np.pi * np.arange(n_t) / n_t
    pts = np.array(centre) + np.stack(
        [np.outer(r, np.cos(t)), np.outer(r, np.sin(t))], axis=-1
    ).reshape(-1, 2)
    i, j = np.meshgrid(np.arange(n_r), np.arange(n_t), indexing="ij")
    i, j = i.ravel(), j.ravel()
    jn = (j + 1) % n_t
    cells = np.column_stack([i * n_t + j, (i + 1) * n_t + j, (i + 1) * n_t + jn, i * n_t + jn])
    return PlaneMesh(pts, "quad", cells, name="annulus")


def strip_body(mesh: PlaneMesh) -> CoupledModel:
    """The strip with RBE3 pins A (left end) and B (right end)."""
    fe = PlaneElastic(mesh, STEEL, THICK)
    return CoupledModel(fe, [Coupling("A", "left"), Coupling("B", "right")])


def pinned_frequencies(structure: CoupledModel, across, n: int = 3) -> np.ndarray:
    """Independent reference: A.x = A.y = 0 and across . (B.x, B.y) = 0 as the null
    space of three constraint rows, dense eigh on T^T K T, T^T M T [Hz]."""
    C = np.zeros((3, structure.ndof))
    C[0, structure.dof("A.x")] = C[1, structure.dof("A.y")] = 1.0
    C[2, structure.dof("B.x")], C[2, structure.dof("B.y")] = across
    Z = sla.null_space(C)
    K, M = structure.stiffness().toarray(), structure.mass_matrix().toarray()
    lam = sla.eigh(Z.T @ K @ Z, Z.T @ M @ Z, eigvals_only=True, subset_by_index=[0, n - 1])
    return np.sqrt(lam) / (2 * np.pi)


# -- malformed and empty files ------------------------------------------------


@pytest.mark.parametrize(
    ("name", "content", "words"),
    [
        ("empty.msh", b"", ["is empty (0 bytes"]),
        ("blank.msh", b"\n  \n", ["is empty (4 bytes"]),  # meshio: "need at least one array"
        ("empty.vtu", b"", ["is empty (0 bytes"]),
        (
            "cut.vtu",
            b'<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid"><UnstructuredGrid>',
            ["meshio cannot read it", "Couldn't read file", "as vtu"],  # meshio: sys.exit(1)
        ),
        (
            "bad.msh",
            b"$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 2 1 2\ngarbage\n",
            ["meshio cannot read it"],
        ),
    ],
    ids=["empty-msh", "blank-msh", "empty-vtu", "truncated-vtu", "garbage-msh"],
)
def test_malformed_and_empty_files_raise_mesh_error(tmp_path, name, content, words):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(MeshError) as info:  # not SystemExit, not a bare ValueError
        read_mesh(path)
    msg = str(info.value)
    assert name in msg, msg
    for w in words:
        assert w in msg, msg


# -- clockwise cells ------------------------------------------------------------


def _shifted_clockwise(cells: np.ndarray, cell_type: str, shift: int) -> np.ndarray:
    """The same cells numbered clockwise from corner ``shift``: corners c_s, c_s-1, ...,
    mid-side nodes of the edges in that order (edge c_s-c_s-1 is edge s-1 of the
    counter-clockwise cell), the centre last."""
    nc = 3 if cell_type.startswith("triangle") else 4
    k = (shift - np.arange(nc)) % nc  # corners walked backwards
    order = list(k)
    if cells.shape[1] > nc:  # mid-side node of edge (k_i, k_i - 1) is ccw edge k_i - 1
        order += list(nc + (k - 1) % nc)
    order += list(range(2 * nc, cells.shape[1]))  # the quad9 centre
    return cells[:, order]


@pytest.mark.parametrize(("cell", "order"), KINDS, ids=KIND_IDS)
def test_clockwise_cells_are_renumbered_on_reading(tmp_path, caplog, cell, order):
    """Cells numbered clockwise (every other one, from different corners) read as the
    counter-clockwise mesh: the same stiffness and mass matrices to round-off, and the
    count logged."""
    ref = strip_mesh(0.4, 0.1, 4, 2, cell=cell, order=order)
    cells = ref.cells.copy()
    flip = np.arange(ref.n_cells) % 2 == 0
    for s in range(3):
        pick = flip & (np.arange(ref.n_cells) % 3 == s)
        cells[pick] = _shifted_clockwise(ref.cells[pick], ref.cell_type, s)
    path = tmp_path / "clockwise.vtu"
    pts = np.column_stack([ref.points, np.zeros(ref.n_nodes)])
    meshio.write(path, meshio.Mesh(pts, [(ref.cell_type, cells)]))
    with caplog.at_level(logging.INFO, logger=LOGGER):
        back = read_mesh(path)
    assert f"reoriented {int(flip.sum())} of {ref.n_cells} {ref.cell_type} cells" in caplog.text
    for a, b in (
        (PlaneElastic(ref, STEEL, THICK).stiffness(), PlaneElastic(back, STEEL, THICK).stiffness()),
        (
            PlaneElastic(ref, STEEL, THICK).mass_matrix(),
            PlaneElastic(back, STEEL, THICK).mass_matrix(),
        ),
    ):
        assert abs(a - b).max() <= 1e-12 * abs(a).max()


def test_folded_quadratic_cell_stays_an_error(tmp_path):
    """A quad9 whose mid-side node of edge 0-1 is pushed across the cell is folded
    (Jacobian of both signs), whatever its numbering: still refused on reading."""
    g = np.array([0.0, 0.5, 1.0])
    x, y = np.meshgrid(g, g)
    pts = np.column_stack([x.ravel(), y.ravel(), np.zeros(9)])
    cell = np.array([[0, 2, 8, 6, 1, 5, 7, 3, 4]])  # corners ccw, mid-sides, centre
    pts[1, 1] = 0.8  # the mid-side node of the bottom edge, above the centre
    path = tmp_path / "folded.vtu"
    meshio.write(path, meshio.Mesh(pts, [("quad9", cell)]))
    with pytest.raises(MeshError, match=r"folded.vtu.*cell 0 .*inverted or folded"):
        read_mesh(path)


# -- selectors ---------------------------------------------------------------------


def test_boundary_circle_and_arc_selectors():
    """A ring of 4 x 24 quads about (0.3, 0.1), hole radius 0.02, outer 0.05."""
    m = annulus(0.02, 0.05, 4, 24, centre=(0.3, 0.1))
    assert m.boundary_nodes().size == 48  # the hole's 24 and the outer edge's 24
    hole = m.nodes_on_circle((0.3, 0.1), 0.02)
    assert hole.tolist() == list(range(24))
    np.testing.assert_allclose(np.linalg.norm(m.points[hole] - [0.3, 0.1], axis=1), 0.02)
    quarter = m.nodes_on_circle((0.3, 0.1), 0.05, angles=(0.0, np.pi / 2))
    assert quarter.size == 7  # 0, 15, ..., 90 deg
    ring = m.nodes_on_circle((0.3, 0.1), 0.035, boundary=False)
    assert ring.size == 24
    with pytest.raises(MeshError, match=r"no boundary node within 3e-05 m .* radius 0\.03 m"):
        m.nodes_on_circle((0.3, 0.1), 0.03)
    # a pin on the hole: RBE3 point at the centre; one node by nearest_node (no rotation)
    fe = PlaneElastic(m, STEEL, THICK)
    tip = m.nearest_node((0.351, 0.1))
    cm = CoupledModel(fe, [Coupling("H", hole), Coupling("P", tip)])
    np.testing.assert_allclose(cm.coupling_point("H"), [0.3, 0.1], atol=1e-15)
    np.testing.assert_allclose(cm.coupling_point("P"), [0.35, 0.1], atol=1e-15)
    assert cm.has_rotation("H") and not cm.has_rotation("P")
    assert cm.point_dof_names == ("H.x", "H.y", "H.r", "P.x", "P.y")


def test_strip_boundary_nodes_are_its_edges():
    m = strip_mesh(1.0, 0.2, 5, 2, cell="quad", order=2)  # 11 x 5 nodes
    b = m.boundary_nodes()
    p = m.points[b]
    on_edge = np.isclose(p[:, 0], 0) | np.isclose(p[:, 0], 1) | np.isclose(np.abs(p[:, 1]), 0.1)
    assert on_edge.all() and b.size == 2 * 11 + 2 * 3


# -- units, scale and rotation ---------------------------------------------------


def test_mesh_in_mm(tmp_path, caplog):
    """A 350 x 40 mm strip written in mm: read as metres, a 5 mm plate 70 times its
    intended size draws a warning naming unit='mm'; read with unit='mm' it is the
    0.5495 kg strip (rho t L H) and quiet."""
    ref = strip_mesh(0.35, 0.04, 14, 2, cell="quad", order=1)
    path = tmp_path / "bracket_mm.vtu"
    meshio.write(path, meshio.Mesh(1e3 * ref.points, [(ref.cell_type, ref.cells)]))
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        wrong = PlaneElastic(read_mesh(path), STEEL, THICK)
    assert wrong.mesh.size_scale == pytest.approx(1e3 * ref.size_scale)
    assert "unit='mm'" in caplog.text and "352 m across" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        fe = PlaneElastic(read_mesh(path, unit="mm"), STEEL, THICK)
    assert caplog.text == ""
    np.testing.assert_allclose(fe.mesh.points, ref.points, rtol=0, atol=1e-15)
    assert fe.total_mass == pytest.approx(RHO * THICK * 0.35 * 0.04, rel=1e-13)
    np.testing.assert_allclose(read_mesh(path, unit=1e-3).points, fe.mesh.points, atol=0)
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        PlaneElastic(ref, STEEL, 5.0)  # a thickness in mm given in m
    assert "thickness in mm" in caplog.text
    with pytest.raises(InputError, match="unit"):
        read_mesh(path, unit="furlong")
    with pytest.raises(InputError, match="unit"):
        read_mesh(path, unit=-1.0)


def test_rotated_and_scaled_mesh_frequencies():
    """Free-free frequencies are invariant under rotation and go as 1/k when the mesh
    is k times larger (plane stress, same thickness: K unchanged, M times k^2)."""
    m = strip_mesh(0.35, 0.04, 14, 2, cell="quad", order=2)
    f = mode_set(CoupledModel(PlaneElastic(m, STEEL, THICK)), "3N", reference="free")
    r = m.rotated(0.7, about=(0.1, 0.02))
    fr = mode_set(CoupledModel(PlaneElastic(r, STEEL, THICK)), "3N", reference="free")
    np.testing.assert_allclose(fr.frequencies, f.frequencies, rtol=1e-9)
    s = m.scaled(2.0)
    fs = mode_set(CoupledModel(PlaneElastic(s, STEEL, THICK)), "3N", reference="free")
    np.testing.assert_allclose(fs.frequencies, f.frequencies / 2.0, rtol=1e-9)
    np.testing.assert_allclose(s.points, 2.0 * m.points, rtol=0, atol=1e-16)
    np.testing.assert_allclose(
        np.linalg.norm(r.points - [0.1, 0.02], axis=1),
        np.linalg.norm(m.points - [0.1, 0.02], axis=1),
        atol=1e-15,
    )
    assert sorted(s.node_sets) == sorted(m.node_sets)
    with pytest.raises(InputError, match="scale must be positive"):
        m.scaled(-1.0)


# -- free-free mode sets ------------------------------------------------------------


def test_free_free_beam_matches_euler_bernoulli():
    """40 consistent-mass Euler-Bernoulli elements, free-free: omega_n = (beta_n L)^2
    sqrt(EI / (rho A L^4)), beta L = 4.730041, 7.853205, 10.995608 (measured within
    4e-6); the modes carry no momentum of the frame (C = 0, b0 = 0)."""
    L, A, I = 1.0, 2e-4, 0.02 * 0.01**3 / 12
    beam = Beam(L, 40, Section(A, I), Material(E, RHO), mass="consistent")
    ms = mode_set(beam, "3N", reference="free")
    bl = np.array([4.730040745, 7.853204624, 10.99560784])
    np.testing.assert_allclose(ms.frequencies, bl**2 * np.sqrt(E * I / (RHO * A * L**4)), rtol=1e-5)
    np.testing.assert_allclose(ms.invariants.C, 0.0, atol=1e-14)
    np.testing.assert_allclose(ms.invariants.b0, 0.0, atol=1e-14)
    np.testing.assert_allclose(ms.M, np.eye(3), atol=1e-12)


@pytest.mark.parametrize(("nx", "path"), [(8, "dense"), (28, "sparse")])
def test_free_free_mesh_matches_dense_eigh(nx, path):
    """A quad9 strip, nothing held: the set's frequencies are eigenvalues 4..7 of the
    assembled (K, M) by scipy's dense eigh, whose lowest three are the rigid motions
    (below 1e-6 of the fourth); the shapes are M-orthogonal to the rigid motions (C = 0,
    b0 = 0: mean axes). 8 x 2 cells: 170 DOFs (dense path), 28 x 2: 570 (sparse)."""
    m = strip_mesh(0.35, 0.04, nx, 2, cell="quad", order=2)
    fe = PlaneElastic(m, STEEL, THICK)
    s = CoupledModel(fe)
    ms = mode_set(s, "4N", reference="free")
    lam = sla.eigh(
        fe.stiffness().toarray(),
        fe.mass_matrix().toarray(),
        eigvals_only=True,
        subset_by_index=[0, 6],
    )
    assert np.abs(lam[:3]).max() < 1e-6 * lam[3]
    np.testing.assert_allclose(ms.frequencies, np.sqrt(lam[3:]), rtol=1e-9)
    mass = fe.total_mass
    np.testing.assert_allclose(ms.invariants.C, 0.0, atol=1e-12 * np.sqrt(mass))
    np.testing.assert_allclose(ms.invariants.b0, 0.0, atol=1e-12 * np.sqrt(mass) * 0.35)
    assert ms.fixed == ()
    with pytest.raises(ModeSetError, match="with reference='free': only normal modes"):
        mode_set(s, "2N1C(1x)", reference="free")
    with pytest.raises(ModeSetError, match="only normal modes"):
        mode_set(s, "Nodal", reference="free")
    from flexdae.modes.sets import craig_bampton

    with pytest.raises(ModeSetError, match="craig_bampton: reference='free'"):
        craig_bampton(s, ["1x"], 2, reference="free")


def test_a_free_free_body_spinning_in_space_keeps_its_centre_of_mass():
    """A strip with its frame origin at its centre of mass, free-free "3N", spun at 300
    rad/s from rest and undeformed, no force: the centrifugal load sets it vibrating
    (elastic coordinates up to 6e-6), and with mean-axis modes (C = 0) the frame origin
    is the centre of mass, which stays put (measured 2e-16 m); energy is kept to the
    integrator's tolerance (measured 6.5e-8 of the kinetic energy at rtol 1e-8)."""
    import flexdae as fd
    from flexdae.post.energy import energy_balance

    m = strip_mesh(0.35, 0.04, 14, 2, cell="quad", order=2).transformed(offset=(-0.175, 0.0))
    ms = mode_set(CoupledModel(PlaneElastic(m, STEEL, THICK)), "3N", reference="free")
    np.testing.assert_allclose(ms.invariants.c0, 0.0, atol=1e-15)
    model = fd.Model("spinning plate").add(fd.FlexibleBody("plate", ms, angular_velocity=300.0))
    res = fd.simulate(model, 0.02, dt_out=1e-4, rtol=1e-8)
    c = res.coordinates("plate")
    assert np.abs(res.q[:, res.bodies["plate"].slice][:, 3:]).max() > 1e-6  # it vibrates
    assert max(np.abs(c["x"]).max(), np.abs(c["y"]).max()) < 1e-12 * 0.35
    assert energy_balance(res, model)["max_error"] < 1e-6


# -- reference conditions and the line through the pins ---------------------------


def test_pins_at_the_same_x_get_a_recommendation_that_works():
    """A strip meshed upright (pins A below B at x = 0): A.x, A.y, B.y leave the
    rotation about A free; the error recommends A.x, A.y, B.x, and that set gives the
    frequencies of the strip meshed along x with A.x, A.y, B.y (rotation invariance)."""
    flat = strip_body(strip_mesh(0.35, 0.04, 14, 2, cell="quad", order=2))
    up = strip_body(strip_mesh(0.35, 0.04, 14, 2, cell="quad", order=2).rotated(np.pi / 2))
    with pytest.raises(ModeSetError) as info:
        mode_set(up, "2N", reference=["A.x", "A.y", "B.y"])
    msg = str(info.value)
    assert "rotation about [0.0, 0.0]" in msg and "['A.x', 'A.y', 'B.x']" in msg, msg
    with pytest.raises(ModeSetError, match=r"e\.g\. \['A\.x', 'A\.y', 'B\.y'\]"):
        mode_set(flat, "2N", reference=["A.x", "A.y", "B.x"])  # and the other way round
    f_up = mode_set(up, "3N", reference=["A.x", "A.y", "B.x"]).frequencies
    f_flat = mode_set(flat, "3N", reference=["A.x", "A.y", "B.y"]).frequencies
    np.testing.assert_allclose(f_up, f_flat, rtol=1e-9)


def test_reference_conditions_follow_the_line_through_the_pins():
    """A strip meshed at 60 deg: B.y held would let B slide along the mesh's x axis, at
    60 deg to A-B (the frequencies of another support: measured 725.5 and 2317 Hz
    against the pinned-pinned 749.8 and 2834 Hz of this strip); it is refused, naming the
    angle and mesh.aligned. The aligned mesh's set has the pinned-pinned frequencies of
    the angled mesh computed with the constraint across A-B (null space, dense eigh)."""
    angle = np.radians(60.0)
    tilted = strip_body(strip_mesh(0.35, 0.04, 14, 2, cell="quad", order=2).rotated(angle))
    with pytest.raises(ModeSetError) as info:
        mode_set(tilted, "2N", reference=["A.x", "A.y", "B.y"])
    msg = str(info.value)
    assert "at 60 deg to the x axis" in msg and "mesh.aligned(" in msg, msg
    a, b = tilted.coupling_point("A"), tilted.coupling_point("B")
    aligned = strip_body(tilted.fe.mesh.aligned(a, b))
    np.testing.assert_allclose(aligned.coupling_point("B"), [0.35, 0.0], atol=1e-15)
    f = mode_set(aligned, "3N", reference=["A.x", "A.y", "B.y"]).frequencies / (2 * np.pi)
    across = (-np.sin(angle), np.cos(angle))
    np.testing.assert_allclose(f, pinned_frequencies(tilted, across), rtol=1e-9)
    sliding = pinned_frequencies(tilted, (0.0, 1.0))  # B.y in the mesh's axes
    assert f[0] / sliding[0] - 1 > 0.03 and f[1] / sliding[1] - 1 > 0.2
    # Craig-Bampton checks the frame as mode_set does
    from flexdae.modes.sets import craig_bampton

    with pytest.raises(ModeSetError, match="at 60 deg"):
        craig_bampton(tilted, ["B.x"], 2, reference=["A.x", "A.y", "B.y"])
