"""The slider-crank with a mesh rod (``--set rod_mesh=PATH``) against the beam rod.

The strip is the paper's rod seen from the side: the same length, EA and EI
(height h = sqrt(12 I / A) = 5.4994 mm; the case's default thickness A / h =
5.7586 mm) and mass, plane stress, nu = 0.3, 32 x 2 quadratic quadrilaterals,
pinned through RBE3 couplings on its end edges. Expected differences from the
Euler-Bernoulli rod: shear and rotary inertia lower the first frequency by
(1/2) (pi r / L)^2 (1 + E / (kappa G)) = 0.055 % (Timoshenko, simply supported,
r^2 = h^2 / 12, kappa = 5/6); Poisson's ratio and the couplings' end conditions
add less (nu = 0 moves the histories below by 0.1 % of their peaks). The beam
reference is the consistent-mass 32-element rod with the same mode set.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd
from flexdae.cases import slider_crank as sc
from flexdae.post.export import beams_from_model, snapshot

H = np.sqrt(12 * (np.pi * sc.ROD_DIAMETER**4 / 64) / (np.pi * sc.ROD_DIAMETER**2 / 4))
RUN = {"coords": "1N1C", "mass": "consistent", "t_end": 0.0125, "dt_out": 1e-4, "rtol": 1e-8}


@pytest.fixture(scope="module")
def strip(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("mesh") / "strip.vtu"
    fd.write_mesh(fd.strip_mesh(sc.ROD_LENGTH, H, 32, 2, order=2), path)
    return str(path)


@pytest.fixture(scope="module")
def runs(strip):
    return {
        "beam": sc.run(elements=32, **RUN),
        "mesh": sc.run(rod_mesh=strip, **RUN),
    }


def test_the_strip_is_the_paper_rod_in_area_and_inertia(strip):
    """Mass exact; the frame origin at A (the left edge's centre) puts the centre of
    mass at L/2; J0 about A is the beam's m L^2 / 3 plus the section's m h^2 / 12."""
    assert H == pytest.approx(5.4994e-3, rel=1e-4)
    mesh, beam = (
        sc.build(mass="consistent", **kw).body("rod")
        for kw in ({"rod_mesh": strip}, {"elements": 32})
    )
    assert mesh.inv.mass == pytest.approx(sc.ROD_MASS, rel=1e-12)
    np.testing.assert_allclose(mesh.inv.c0, [sc.ROD_MASS * sc.ROD_LENGTH / 2, 0.0], atol=1e-15)
    m, L = sc.ROD_MASS, sc.ROD_LENGTH
    assert beam.inv.J0 == pytest.approx(m * L**2 / 3, rel=1e-12)
    assert mesh.inv.J0 == pytest.approx(m * L**2 / 3 + m * H**2 / 12, rel=1e-12)


def test_the_strip_bends_at_the_timoshenko_beams_frequency(strip):
    """First frequency of the strip's 1N1C set against the beam's: 0.055 % lower
    by Timoshenko's correction (module docstring); measured -0.044 %."""
    w_mesh = sc.build(rod_mesh=strip, mass="consistent").body("rod").modes.frequencies[0]
    w_beam = sc.build(elements=32, mass="consistent").body("rod").modes.frequencies[0]
    r2 = H**2 / 12
    shear = 0.5 * (np.pi**2 * r2 / sc.ROD_LENGTH**2) * (1 + 2 * (1 + 0.3) / (5 / 6))
    assert w_mesh / w_beam - 1 == pytest.approx(-shear, abs=2.5e-4)


def test_the_strip_slider_crank_reproduces_the_beam_slider_crank(runs):
    """Half a revolution from the undeformed start at rtol 1e-8: the strip's mid-span
    deflection (mean over the nodes across x = L/2) and slider-pin reactions follow
    the beam's within 1 % of their peaks (measured 0.22 %, 0.04 %, 0.29 %; over a
    whole revolution 0.44 %, 0.13 %, 0.41 %: the residual constraint mode's
    frequency is 0.13 % lower, so the ringing drifts in phase)."""
    beam, mesh = (sc.probes(runs[k]) for k in ("beam", "mesh"))
    assert np.abs(beam["mid_y_local"]).max() > 0.015  # the rod bends (17.7 mm)
    for key in ("mid_y_local", "reaction_x_local", "reaction_y_local"):
        err = np.abs(mesh[key] - beam[key]).max() / np.abs(beam[key]).max()
        print(f"{key}: {err:.2e} of the peak")
        assert err < 1e-2, key


def test_the_strips_fibre_stress_is_the_beams_bending_stress(runs, strip):
    """At the peak deflection the exported von Mises stress of the strip's outer
    fibres at mid-span is the beam's |M| c / I with the strip's c = h / 2 (the
    exported beam stress uses the circle's c = d / 2); measured 0.57 % apart, bound
    2 % (shear-free mid-span, so the fibre is uniaxial: von Mises = |sigma_xx|)."""
    k = int(np.argmax(np.abs(sc.probes(runs["beam"])["mid_y_local"])))
    cases = {"beam": {"elements": 32}, "mesh": {"rod_mesh": strip}}
    parts = {
        name: snapshot(runs[name], k, beams=beams_from_model(sc.build(mass="consistent", **kw)))
        for name, kw in cases.items()
    }
    ne = len(parts["beam"]["rod"].cell_data["max_bending_stress"])
    beam_sigma = parts["beam"]["rod"].cell_data["max_bending_stress"][ne // 2]
    rod = runs["mesh"].bodies["rod"]
    fibre = (np.abs(rod.x0 - sc.ROD_LENGTH / 2) < 1e-9) & (np.abs(np.abs(rod.y0) - H / 2) < 1e-9)
    assert fibre.sum() == 2
    pdata = parts["mesh"]["rod"].point_data
    vm = pdata["von_mises"][fibre]
    np.testing.assert_allclose(vm, np.abs(pdata["stress"][fibre, 0]), rtol=1e-3)
    expected = beam_sigma * (H / 2) / (sc.ROD_DIAMETER / 2)
    np.testing.assert_allclose(vm, expected, rtol=2e-2)


def test_export_vtu_with_the_model_writes_the_strips_stress(runs, strip, tmp_path):
    """``export_vtu(results, dir, model=model)``, no ``beams=``: the VTU of the peak
    deflection carries the strip's von Mises stress, and at the mid-span outer fibres
    it is the beam's |M| c / I (c = h / 2) within 2 %, as ``snapshot`` gives it above."""
    meshio = pytest.importorskip("meshio")
    from flexdae.post.export import export_vtu

    k = int(np.argmax(np.abs(sc.probes(runs["beam"])["mid_y_local"])))
    beams = beams_from_model(sc.build(mass="consistent", elements=32))
    beam_rod = snapshot(runs["beam"], k, beams=beams)["rod"].cell_data["max_bending_stress"]
    pvd = export_vtu(runs["mesh"], tmp_path, model=sc.build(mass="consistent", rod_mesh=strip))
    vtu = meshio.read(pvd.parent / "motion" / f"rod_{k:06d}.vtu")
    rod = runs["mesh"].bodies["rod"]
    fibre = (np.abs(rod.x0 - sc.ROD_LENGTH / 2) < 1e-9) & (np.abs(np.abs(rod.y0) - H / 2) < 1e-9)
    expected = beam_rod[len(beam_rod) // 2] * (H / 2) / (sc.ROD_DIAMETER / 2)
    np.testing.assert_allclose(vtu.point_data["von_mises"][fibre], expected, rtol=2e-2)


def test_mesh_results_keep_their_mesh_through_the_results_file(runs, tmp_path):
    res = runs["mesh"]
    res.save(tmp_path / "results.h5")
    back = fd.Results.load(tmp_path / "results.h5")
    b = back.bodies["rod"]
    assert (b.node_dofs, b.cell_type, b.cells.shape) == (2, "quad9", (64, 9))
    np.testing.assert_array_equal(back.deformation("rod"), res.deformation("rod"))
    np.testing.assert_array_equal(back.node_positions("rod"), res.node_positions("rod"))


def test_a_nodal_strip_runs_and_bends_as_the_nodal_beam(tmp_path):
    """ "Nodal" on an 8 x 1 quad9 strip (99 coordinates) against the 8-element Nodal
    beam, 5 ms at rtol 1e-5 with BDF order 2: peak mid-span deflection within 2 %
    (measured 17.50 mm against 17.68 mm, 1.0 %: shear, and the coarse strip)."""
    path = tmp_path / "strip8.vtu"
    fd.write_mesh(fd.strip_mesh(sc.ROD_LENGTH, H, 8, 1, order=2), path)
    kw = {"coords": "Nodal", "mass": "consistent", "t_end": 0.005, "dt_out": 1e-4}
    kw |= {"rtol": 1e-5, "max_order": 2}
    peaks = [
        np.abs(sc.probes(sc.run(**kw, **extra))["mid_y_local"]).max()
        for extra in ({"elements": 8}, {"rod_mesh": str(path)})
    ]
    assert peaks[0] > 0.015
    assert peaks[1] == pytest.approx(peaks[0], rel=2e-2)


def test_a_nodal_mesh_body_is_stored_by_its_element_couplings(tmp_path):
    """The equations store a "Nodal" mesh body's G, M_ff, K and D on their sparsity
    pattern (``dae.arrays.body_pattern``): a node of a quad9 mesh couples with at most
    the 25 nodes of the 4 cells around it, 50 DOFs, so a 64 x 2 strip (1287
    coordinates) stores at most 50 entries a row, not 1287."""
    from flexdae.dae.arrays import body_pattern

    path = tmp_path / "strip64.vtu"
    fd.write_mesh(fd.strip_mesh(sc.ROD_LENGTH, H, 64, 2, order=2), path)
    rod = sc.build(coords="Nodal", rod_mesh=str(path), mass="consistent").body("rod")
    assert rod.n_elastic == 1287
    ptr, cols = body_pattern(rod)
    assert np.diff(ptr).max() <= 50
    assert cols.size == ptr[-1] < 50 * 1287


@pytest.mark.parametrize(
    ("mesh", "params", "match"),
    [
        ((sc.ROD_LENGTH / 2, 4), {}, r"must run from x = 0 to x = L"),
        ((sc.ROD_LENGTH, 3, 1), {}, r"no nodes across x = 0.0762 m, where the 'load' section"),
        ((sc.ROD_LENGTH, 4), {"beam_theory": "exact"}, r"a mesh body .* is linear"),
        ((sc.ROD_LENGTH, 4), {"coords": "1N1F"}, r"beam-only|foreshortening"),
    ],
    ids=["too short", "no load section", "exact theory", "F shapes"],
)
def test_bad_mesh_rods_are_named_before_anything_runs(tmp_path, mesh, params, match):
    length, nx, *order = mesh
    path = tmp_path / "rod.vtu"
    fd.write_mesh(fd.strip_mesh(length, H, nx, 1, order=order[0] if order else 2), path)
    with pytest.raises(fd.FlexdaeError, match=match):
        sc.build(rod_mesh=str(path), **params)
