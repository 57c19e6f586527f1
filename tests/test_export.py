"""flexdae.post.export: element forces against beam statics, VTU/PVD series against Results.

Expected values: simply supported beam statics (M(x) = P b x / L left of the
load), the exact moment release at the pinned ends of a lumped-mass nodal rod,
the joint kinematics of the slider-crank (rod node 1 moves with the crank tip,
node 5 with the slider), and the Results views the files must reproduce.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import flexdae as fd
from flexdae.post.export import (
    beams_from_model,
    element_forces,
    export_vtu,
    iter_snapshots,
    snapshot,
)
from tests import models

ROOT = Path(__file__).resolve().parents[1]
L_CRANK = models.CRANK_LENGTH
GEOMETRY = {
    "crank": [(-L_CRANK / 2, 0.0), (L_CRANK / 2, 0.0)],
    "slider": [(-0.02, -0.01), (0.02, -0.01), (0.02, 0.01), (-0.02, 0.01), (-0.02, -0.01)],
    "ground": [[(0.0, 0.0)], [(0.1, -0.012), (0.5, -0.012)]],
}
FE_CELL_FIELDS = (
    "axial_force",
    "shear_force",
    "bending_moment_start",
    "bending_moment_end",
    "max_bending_stress",
    "max_normal_stress",
)
FE_POINT_FIELDS = (
    "displacement",
    "displacement_global",
    "rotation",
    "reference_position",
    "velocity",
)


# -- element forces: closed-form statics -----------------------------------------------
def _static(beam, loads, fixed):
    """u = K^-1 f on the free DOFs (named loads in N)."""
    K = beam.stiffness()
    f = np.zeros(beam.ndof)
    for name, val in loads.items():
        f[beam.dof(name)] = val
    free = np.setdiff1d(np.arange(beam.ndof), [beam.dof(d) for d in fixed])
    u = np.zeros(beam.ndof)
    u[free] = np.linalg.solve(K[np.ix_(free, free)], f[free])
    return u


@pytest.fixture(scope="module")
def beam():
    return fd.Beam(1.2, 6, fd.Section.circle(0.02), fd.Material(2.0e11, 7850.0))


def test_simply_supported_point_load_moments(beam):
    # P downward at node 3 (a = 0.4 m, b = 0.8 m); pins at node 1 (x, y) and node 7 (y)
    P, L = 250.0, beam.length
    a = beam.x[2]
    b = L - a
    u = _static(beam, {"3y": -P}, ["1x", "1y", "7y"])
    out = element_forces(beam, u)

    def M(x):  # sagging positive (statics of the simply supported beam)
        return np.where(x <= a, P * b * x / L, P * a * (L - x) / L)

    x = beam.x
    tol = 1e-9 * P * L
    np.testing.assert_allclose(out["bending_moment_start"], M(x[:-1]), atol=tol)
    np.testing.assert_allclose(out["bending_moment_end"], M(x[1:]), atol=tol)
    # V = dM/dx: + P b / L left of the load, - P a / L right of it
    V = np.where(x[:-1] < a, P * b / L, -P * a / L)
    np.testing.assert_allclose(out["shear_force"], V, atol=1e-9 * P)
    np.testing.assert_allclose(out["axial_force"], 0.0, atol=1e-9 * P)
    sec = beam.section
    m_abs = np.maximum(np.abs(M(x[:-1])), np.abs(M(x[1:])))
    np.testing.assert_allclose(out["max_bending_stress"], m_abs * sec.depth / sec.second_moment)
    # peak at the load: P a b / L
    assert out["bending_moment_end"][1] == pytest.approx(P * a * b / L, rel=1e-12)


def test_axial_pull_is_tension(beam):
    F = 1.0e3
    u = _static(beam, {"7x": F}, ["1x", "1y", "7y"])
    out = element_forces(beam, u)
    np.testing.assert_allclose(out["axial_force"], F, rtol=1e-12)
    np.testing.assert_allclose(out["max_normal_stress"], F / beam.section.area, rtol=1e-12)
    np.testing.assert_allclose(out["bending_moment_start"], 0.0, atol=1e-9 * F * beam.length)


def test_element_forces_broadcast_and_shape_error(beam):
    u = _static(beam, {"3y": -1.0}, ["1x", "1y", "7y"])
    stack = np.stack([u, 2 * u, -u])
    out = element_forces(beam, stack)
    assert out["axial_force"].shape == (3, beam.elements)
    np.testing.assert_allclose(out["bending_moment_end"][1], 2 * out["bending_moment_end"][0])
    with pytest.raises(fd.InputError, match="DOFs"):
        element_forces(beam, u[:-1])


# -- a short slider-crank run, nodal and modal -----------------------------------------
@pytest.fixture(scope="module")
def runs():
    out = {}
    for coords in ("Nodal", "1N1C"):
        res = models.run_slider_crank(coords=coords, t_end=0.004, dt_out=2e-4)
        assert res.success
        out[coords] = (res, beams_from_model(models.slider_crank(coords=coords)))
    return out


@pytest.fixture(scope="module")
def exported(runs, tmp_path_factory):
    pytest.importorskip("meshio")
    res, beams = runs["Nodal"]
    outdir = tmp_path_factory.mktemp("vtu")
    pvd = export_vtu(res, outdir, beams=beams, geometry=GEOMETRY, every=2)
    return res, beams, pvd


def test_vtu_files_read_back_with_meshio(exported):
    meshio = pytest.importorskip("meshio")
    res, beams, pvd = exported
    ks = range(0, len(res.t), 2)
    pos = res.node_positions("rod")
    for k in ks:
        m = meshio.read(pvd.parent / "motion" / f"rod_{k:06d}.vtu")
        np.testing.assert_allclose(m.points[:, :2], pos[k], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(m.points[:, 2], 0.0)
        for name in FE_POINT_FIELDS:
            assert name in m.point_data, name
        for name in FE_CELL_FIELDS:
            (arr,) = m.cell_data[name]
            assert arr.shape == (beams["rod"].elements,)
        np.testing.assert_allclose(
            m.point_data["displacement"][:, :2], res.deformation("rod")[k], atol=1e-15
        )
        # point j of the file is node j + 1, as joints and Results(node=) number it
        np.testing.assert_array_equal(m.point_data["node"], np.arange(1, len(m.points) + 1))
        np.testing.assert_allclose(
            m.points[2, :2], res.node_positions("rod", node=3)[k], atol=1e-12
        )
        # reference + A u is the deformed node
        np.testing.assert_allclose(
            m.point_data["reference_position"] + m.point_data["displacement_global"],
            m.points,
            atol=1e-12,
        )
    crank = meshio.read(pvd.parent / "motion" / "crank_000004.vtu")
    # crank point O is pinned at the origin
    np.testing.assert_allclose(crank.points[0, :2], 0.0, atol=1e-8)
    assert (pvd.parent / "motion" / "ground.vtu").exists()


def test_pvd_reads_back_with_pyvista(exported):
    pv = pytest.importorskip("pyvista")
    res, _, pvd = exported
    reader = pv.get_reader(str(pvd))
    times = res.t[::2]
    assert reader.number_time_points == len(times)
    np.testing.assert_allclose(reader.time_values, times, rtol=0, atol=0)
    names = list(res.bodies) + ["ground"]
    pos = res.node_positions("rod")
    for i in (0, len(times) // 2, len(times) - 1):
        reader.set_active_time_point(i)
        blocks = reader.read()
        assert len(blocks) == len(names)
        rod = blocks[names.index("rod")]
        np.testing.assert_allclose(rod.points[:, :2], pos[2 * i], rtol=0, atol=1e-12)
        assert "max_bending_stress" in rod.cell_data
        assert "velocity" in rod.point_data


def test_modal_body_exports_its_full_fe_mesh(runs):
    res, beams = runs["1N1C"]
    assert res.bodies["rod"].Psi.shape[1] == 2  # two modal coordinates ...
    parts = snapshot(res, 10, beams=beams)
    rod = parts["rod"]  # ... drawn on all five FE nodes
    assert rod.points.shape == (5, 3)
    np.testing.assert_allclose(rod.points[:, :2], res.node_positions("rod")[10], atol=1e-12)
    assert rod.cell_data["max_bending_stress"].shape == (4,)
    # rigid bodies default to a vertex at the frame origin
    assert parts["slider"].cells[0][0] == "vertex"
    np.testing.assert_allclose(parts["slider"].points[0, 0], res.coordinates("slider")["x"][10])


def test_node_velocities_follow_the_joints(runs):
    # rod node 1 is pinned to the crank tip, which turns at constant omega about O;
    # rod node 5 is pinned to the slider, which runs on the X axis
    res, beams = runs["Nodal"]
    omega = 2400 * 2 * np.pi / 60
    for k, _, parts in iter_snapshots(res, beams=beams, geometry=GEOMETRY, every=5):
        v = parts["rod"].point_data["velocity"]
        theta = res.coordinates("crank")["theta"][k]
        tip = L_CRANK * omega * np.array([-np.sin(theta), np.cos(theta)])
        np.testing.assert_allclose(v[0, :2], tip, rtol=0, atol=1e-5 * np.abs(tip).max())
        vs = parts["slider"].point_data["velocity"][0]
        np.testing.assert_allclose(v[-1, :2], vs[:2], rtol=0, atol=1e-5 * L_CRANK * omega)
        assert abs(v[-1, 1]) < 1e-5 * L_CRANK * omega
        # the crank's pinned end O does not move
        vc = parts["crank"].point_data["velocity"]
        assert np.abs(vc[0]).max() < 1e-5 * L_CRANK * omega


def test_nodal_rod_moment_release_and_continuity(runs):
    # Lumped mass, nodal coordinates: the rotations are massless and unloaded, so the
    # element end moments balance exactly at each node (no nodal moment): M = 0 at the
    # pinned ends and M continuous across interior nodes.
    res, beams = runs["Nodal"]
    out = element_forces(beams["rod"], res.nodal_displacements("rod"))
    m0, m1 = out["bending_moment_start"], out["bending_moment_end"]
    scale = np.abs(np.concatenate([m0, m1], axis=1)).max()
    assert scale > 1.0  # N m: the rod really bends
    assert np.abs(m0[:, 0]).max() < 1e-8 * scale
    assert np.abs(m1[:, -1]).max() < 1e-8 * scale
    np.testing.assert_allclose(m1[:, :-1], m0[:, 1:], rtol=0, atol=1e-8 * scale)


@pytest.fixture(scope="module")
def exact_run():
    """The slider-crank with an exact (co-rotational) rod, lumped Nodal on 4 elements:
    its nodal rotations are coordinates without inertia, solved as algebraic."""
    params = {"coords": "Nodal", "beam_theory": "exact", "elements": 4}
    res = models.run_slider_crank(t_end=0.004, dt_out=2e-4, **params)
    assert res.success
    return res, beams_from_model(models.model_of(params))


def test_exact_rod_moment_release_in_its_own_theory(exact_run, tmp_path):
    # The lumped-mass rotations carry no inertia and no load, so each node's end
    # moments balance in the body's energy: the exact theory's moments vanish at the
    # pins and are continuous at interior nodes to the solver's tolerance (measured
    # 6.6e-7 of the peak moment, rtol 1e-6). The linear formula k_e u_e on the same
    # displacements breaks the balance by 2 % (measured 1.9-2.6 %): what the export
    # reported before it followed the theory. The VTU files carry the theory's forces.
    res, beams = exact_run
    energy = beams["rod"]
    u = res.nodal_displacements("rod")
    for forces, within in (
        (element_forces(energy, u), True),
        (element_forces(energy.modes.beam, u), False),
    ):
        m0, m1 = forces["bending_moment_start"], forces["bending_moment_end"]
        scale = np.abs(np.concatenate([m0, m1], axis=1)).max()
        assert scale > 10.0  # N m: the rod really bends
        worst = max(
            np.abs(m0[:, 0]).max(), np.abs(m1[:, -1]).max(), np.abs(m1[:, :-1] - m0[:, 1:]).max()
        )
        assert (worst < 1e-5 * scale) if within else (worst > 1e-2 * scale)
    expected = element_forces(energy, u)
    meshio = pytest.importorskip("meshio")
    pvd = export_vtu(res, tmp_path, beams=beams, every=10)
    for k in range(0, len(res.t), 10):
        m = meshio.read(pvd.parent / "motion" / f"rod_{k:06d}.vtu")
        for name in FE_CELL_FIELDS:
            np.testing.assert_allclose(m.cell_data[name][0], expected[name][k], rtol=1e-14)


def test_every_and_pvd_entries(runs, tmp_path):
    pytest.importorskip("meshio")
    res, beams = runs["Nodal"]
    pvd = export_vtu(res, tmp_path, beams=beams, geometry=GEOMETRY, every=7, name="run a")
    text = pvd.read_text()
    n_times = len(range(0, len(res.t), 7))
    assert text.count("<DataSet") == n_times * (len(res.bodies) + 1)
    assert text.count('file="run_a/ground.vtu"') == n_times
    assert len(list((tmp_path / "run_a").glob("rod_*.vtu"))) == n_times


def test_bad_inputs_name_the_part(runs, tmp_path):
    res, beams = runs["Nodal"]
    with pytest.raises(fd.ModelError, match="'wheel'"):
        export_vtu(res, tmp_path, geometry={"wheel": [(0, 0)]})
    with pytest.raises(fd.ModelError, match="flexible"):
        export_vtu(res, tmp_path, geometry={"rod": [(0, 0)]})
    with pytest.raises(fd.ModelError, match="rigid"):
        export_vtu(res, tmp_path, beams={"crank": beams["rod"]})
    with pytest.raises(fd.InputError, match=r"geometry\['crank'\]"):
        export_vtu(res, tmp_path, geometry={"crank": [1.0, 2.0, 3.0]})
    with pytest.raises(fd.InputError, match="every"):
        export_vtu(res, tmp_path, every=0)


def test_core_and_simulation_do_not_import_meshio_or_pyvista():
    code = textwrap.dedent(
        """
        import sys
        import flexdae, flexdae.post.export, flexdae.cli
        from tests import models
        flexdae.cli.build_parser()
        res = models.run_slider_crank(coords="1N1C", t_end=5e-4, dt_out=1e-4)
        assert res.success
        import flexdae.viz
        heavy = [m for m in ("meshio", "pyvista", "vtk", "vtkmodules", "imageio")
                 if m in sys.modules]
        print("HEAVY", heavy)
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        env={**__import__("os").environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.returncode == 0, proc.stderr
    assert "HEAVY []" in proc.stdout, proc.stdout
