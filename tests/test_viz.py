"""viz: the GL check, animation frames and framing, the colour bar, probe plots, the CLI.

Expected values: the frame count and size follow from the run (outputs,
``every``) and the window; the framing keeps the whole motion in view; the
colour bar runs viridis from dark purple (bottom, 0) to yellow (top, max);
the default magnification puts the largest deformation at 6.7-10 % of the
mechanism size.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd
import flexdae.cases.slider_crank as sc
from flexdae.post.export import beams_from_model, export_vtu
from flexdae.viz import checks

L_CRANK = sc.CRANK_LENGTH
GEOMETRY = {
    "crank": [(-L_CRANK / 2, 0.0), (L_CRANK / 2, 0.0)],
    "slider": [(-0.02, -0.01), (0.02, -0.01), (0.02, 0.01), (-0.02, 0.01), (-0.02, -0.01)],
    "ground": [[(0.0, 0.0)], [(0.1, -0.012), (0.5, -0.012)]],
}
W, H = 640, 360


# -- the GL check (pure logic, no rendering) -------------------------------------------
@pytest.fixture
def bare_env(monkeypatch):
    """No GL-related variables; whatever check_rendering sets is undone afterwards."""
    for var in ("FLEXDAE_SKIP_GL_CHECK", "VTK_DEFAULT_OPENGL_WINDOW", "DISPLAY"):
        monkeypatch.setenv(var, "")  # recorded, so restored (or removed) at teardown
        monkeypatch.delenv(var)
    monkeypatch.setattr(checks.sys, "platform", "linux")
    return monkeypatch


def test_missing_egl_names_the_debian_packages(bare_env):
    bare_env.setattr(checks, "_find", lambda name: None)
    with pytest.raises(checks.RenderingError, match="libegl1 libgl1-mesa-dri") as e:
        checks.check_rendering()
    assert "libosmesa6" in str(e.value)


def test_osmesa_request_without_osmesa(bare_env):
    bare_env.setenv("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")
    bare_env.setattr(checks, "_find", lambda name: None)
    with pytest.raises(checks.RenderingError, match="apt-get install libosmesa6"):
        checks.check_rendering()


def test_osmesa_fallback_when_egl_is_missing(bare_env):
    bare_env.setattr(checks, "_find", lambda name: "libOSMesa.so.8" if name == "OSMesa" else None)
    assert checks.check_rendering() == "osmesa"
    assert checks.os.environ["VTK_DEFAULT_OPENGL_WINDOW"] == "vtkOSOpenGLRenderWindow"


def test_egl_found_selects_the_egl_window(bare_env):
    found = {"EGL": "libEGL.so.1", "EGL_mesa": "libEGL_mesa.so.0"}
    bare_env.setattr(checks, "_find", found.get)
    bare_env.setattr(checks, "_mesa_dri_driver", lambda: True)
    assert checks.check_rendering() == "egl"
    assert checks.os.environ["VTK_DEFAULT_OPENGL_WINDOW"] == "vtkEGLRenderWindow"
    bare_env.setattr(checks, "_mesa_dri_driver", lambda: False)
    bare_env.setenv("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    with pytest.raises(checks.RenderingError, match="DRI driver"):
        checks.check_rendering()


# -- rendering -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rendering():
    pytest.importorskip("pyvista")
    pytest.importorskip("imageio_ffmpeg")
    try:
        checks.check_rendering()
    except checks.RenderingError as e:
        pytest.skip(str(e))


@pytest.fixture(scope="module")
def run():
    res = sc.run(coords="Nodal", t_end=0.005, dt_out=1e-4)
    assert res.success
    return res, beams_from_model(sc.build(coords="Nodal"))


def _coloured(img):
    """Mask of saturated pixels: the colour-mapped tube and bar (not grey, white, black)."""
    f = img.astype(float)
    return (f.max(axis=2) - f.min(axis=2)) > 40


def test_animation_frames(rendering, run, tmp_path):
    import imageio.v2 as imageio

    from flexdae.viz.animate import animate

    res, beams = run
    out = animate(
        res, tmp_path / "sc.mp4", every=5, window_size=(W, H), beams=beams, geometry=GEOMETRY
    )
    reader = imageio.get_reader(out)
    frames = np.array([f for f in reader])
    reader.close()
    assert len(frames) == len(range(0, len(res.t), 5)) == 11
    assert frames.shape[1:] == (H, W, 3)
    assert frames.reshape(len(frames), -1).std(axis=1).min() > 10  # not blank
    diffs = np.abs(np.diff(frames.astype(float), axis=0)).mean(axis=(1, 2, 3))
    assert diffs.min() > 0.1  # the mechanism moves (and the time label changes)


def test_gif_from_pvd_folder(rendering, run, tmp_path):
    import imageio.v3 as iio

    from flexdae.viz.animate import animate

    pytest.importorskip("meshio")
    res, beams = run
    export_vtu(res, tmp_path, beams=beams, geometry=GEOMETRY, every=10)
    out = animate(tmp_path, tmp_path / "sc.gif", field="velocity", window_size=(320, 180))
    frames = iio.imread(out, index=None)
    assert frames.shape[:3] == (len(range(0, len(res.t), 10)), 180, 320)


def test_screenshot_framing_and_colour_bar(rendering, run):
    from flexdae.viz.animate import render_frame

    res, beams = run
    bar_left = int(0.86 * W)
    for k in (0, 25, len(res.t) - 1):
        img = render_frame(res, k, window_size=(W, H), beams=beams, geometry=GEOMETRY)
        assert img.shape == (H, W, 3)
        tube = _coloured(img)[:, : bar_left - 5]
        rows, cols = np.nonzero(tube)
        assert len(rows) > 200  # the rod is drawn ...
        # ... entirely inside the frame and left of the colour bar
        assert rows.min() > 2 and rows.max() < H - 3
        assert cols.min() > 2 and cols.max() < bar_left - 8
    # the bar: a vertical viridis gradient, yellow (max) on top, dark purple (0) below
    bar = img[int(0.25 * H) : int(0.80 * H), bar_left + 2 : bar_left + 20]
    assert len(np.unique(bar.reshape(-1, 3), axis=0)) > 20
    col = img[:, bar_left + 10].astype(int)
    is_bar = _coloured(img)[:, bar_left + 10] | (np.abs(col - (68, 1, 84)).max(axis=1) < 40)
    top, bottom = col[np.nonzero(is_bar)[0][[2, -3]]]
    assert np.abs(top - (253, 231, 37)).max() < 45, top
    assert np.abs(bottom - (68, 1, 84)).max() < 45, bottom


def test_side_by_side_shares_the_framing(rendering, run, tmp_path):
    from flexdae.viz.animate import render_frame

    res, beams = run
    img = render_frame(
        res,
        30,
        side_by_side=res,
        labels=["a", "b"],
        window_size=(W, H),
        beams=beams,
        geometry=GEOMETRY,
    )
    left, right = img[:, : W // 2], img[:, W // 2 :]
    # the same run on both sides with the same camera: the same rod pixels
    lt, rt = _coloured(left), _coloured(right)
    rt[:, int(0.70 * W / 2) :] = False  # drop the colour bar of the right view
    lt[:, int(0.70 * W / 2) :] = False
    assert lt.sum() > 100
    assert np.mean(lt == rt) > 0.995


def test_default_magnification_fraction(run):
    from flexdae.viz.animate import default_magnify, load_series

    res, beams = run
    ser = load_series(res, beams=beams, geometry=GEOMETRY)
    k = default_magnify([ser])
    pts = np.vstack([s.points[:, :2] for f in ser.frames for s in f.values()])
    size = np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))
    umax = max(
        np.linalg.norm(f["rod"].point_data["displacement"], axis=1).max() for f in ser.frames
    )
    assert 0.066 <= k * umax / size <= 0.10 + 1e-12
    # a stiff rod is magnified, a floppy one is never shrunk
    assert default_magnify([ser], fraction=1e3) > k
    assert default_magnify([ser], fraction=1e-6) == 1.0


def test_missing_field_is_explained(rendering, run):
    from flexdae.viz.animate import render_frame

    res, _ = run
    with pytest.raises(fd.InputError, match="need the beams"):
        render_frame(res, 0, window_size=(W, H))  # no beams: no stresses


# -- probe plots and the CLI -----------------------------------------------------------
def test_plot_probes_from_csv(run, tmp_path):
    pytest.importorskip("matplotlib")
    import imageio.v3 as iio

    from flexdae.cli import main
    from flexdae.viz.plot import plot_probes, read_probes_csv

    res, _ = run
    probes = sc.probes(res)
    for name, scale in (("a", 1.0), ("b", 2.0)):
        (tmp_path / name).mkdir()
        res.to_csv(tmp_path / name / "probes.csv", {k: scale * v for k, v in probes.items()})
    t, vals = read_probes_csv(tmp_path / "a" / "probes.csv")
    np.testing.assert_allclose(t, res.t, rtol=1e-11)
    np.testing.assert_allclose(vals["mid_y_local"], probes["mid_y_local"], rtol=1e-11, atol=1e-18)
    out = plot_probes({"a": (t, vals)}, ["mid_y_local", "slider_x"], tmp_path / "one.png")
    assert iio.imread(out).shape[0] > 300
    with pytest.raises(fd.InputError, match="no probe 'nope'"):
        plot_probes({"a": (t, vals)}, ["nope"], tmp_path / "x.png")
    argv = ["plot", str(tmp_path / "a" / "probes.csv"), str(tmp_path / "b" / "probes.csv")]
    argv += ["--probe", "mid_y_local", "--out", str(tmp_path / "fig.png")]
    assert main(argv) == 0
    assert (tmp_path / "fig.png").stat().st_size > 1000


def test_cli_animate_png(rendering, run, tmp_path):
    import imageio.v3 as iio

    from flexdae.cli import main

    pytest.importorskip("meshio")
    res, beams = run
    export_vtu(res, tmp_path, beams=beams, geometry=GEOMETRY, every=10)
    out = tmp_path / "f.png"
    assert (
        main(["animate", str(tmp_path), "--out", str(out), "--frame", "3", "--size", "320x240"])
        == 0
    )
    assert iio.imread(out).shape == (240, 320, 3)
    assert main(["animate", str(tmp_path / "missing")]) == 2


def test_drive_angle_label_follows_the_crank():
    """The on-screen crank angle is the direction of the crank's drawn segment.

    For the paper's case driven at 2400 rpm from angle 0, it must equal
    (omega t) mod 360 degrees (closed form of the driver).
    """
    from flexdae.cases import slider_crank as sc
    from flexdae.post.export import case_drawing
    from flexdae.viz.frames import load_series
    from flexdae.viz.scene import _draw, _drive_angle

    res = sc.run(t_end=0.004, dt_out=1e-4)
    beams, geometry = case_drawing(sc, {})
    series = load_series(res, every=7, beams=beams, geometry=geometry)
    omega = 2400 * 2 * np.pi / 60
    for t, frame in zip(series.times, series.frames):
        drawn = {n: _draw(s, None, 1.0, 2) for n, s in frame.items()}
        name, deg = _drive_angle(drawn)
        assert name == "crank"
        expected = np.degrees(omega * t) % 360.0
        assert abs((deg - expected + 180) % 360 - 180) < 1e-6


def test_a_mesh_body_is_drawn_as_its_deformed_cells(rendering, tmp_path):
    """The slider-crank with a strip rod (``rod_mesh``): its frame shows the strip's
    cells coloured by von Mises stress (a gradient of many colours, not one:
    measured 93 colour classes), and magnifying the deformation 20 times spreads
    the bent rod over more rows."""
    from flexdae.viz.animate import render_frame

    path = tmp_path / "strip.vtu"
    fd.write_mesh(fd.strip_mesh(sc.ROD_LENGTH, 5.4994e-3, 16, 2, order=2), path)
    res = sc.run(rod_mesh=str(path), t_end=0.005, dt_out=1e-4)
    beams = beams_from_model(sc.build(rod_mesh=str(path)))
    bar_left = int(0.86 * W)
    rows = {}
    for k in (1.0, 20.0):
        img = render_frame(
            res,
            len(res.t) - 1,
            field="von_mises",
            magnify=k,
            window_size=(W, H),
            beams=beams,
            geometry=GEOMETRY,
        )
        rod = _coloured(img)[:, : bar_left - 5]
        r, _ = np.nonzero(rod)
        assert len(r) > 300  # the strip is drawn (measured 730 pixels at x1)
        colours = img[:, : bar_left - 5][rod]
        assert len(np.unique(colours // 8, axis=0)) > 10  # coloured by its stress field
        rows[k] = r.max() - r.min()
    assert rows[20.0] > rows[1.0] + 50  # measured 254 against 139 rows


def test_animate_colours_a_mesh_body_by_its_stress_by_default(rendering, tmp_path, capsys):
    """The slider-crank with a strip rod, exported with ``model=`` (no ``beams=``), then
    ``flexdae animate`` with its default field: the strip is coloured by von Mises
    stress (the old default, max_bending_stress, is a beam's field and failed); the
    default is "auto", which on this run means von_mises (``viz.scene._auto_field``),
    and a beam run keeps max_bending_stress."""
    from flexdae.cli import main
    from flexdae.viz.frames import load_series
    from flexdae.viz.scene import _auto_field

    path = tmp_path / "strip.vtu"
    fd.write_mesh(fd.strip_mesh(sc.ROD_LENGTH, 5.4994e-3, 16, 2, order=2), path)
    res = sc.run(rod_mesh=str(path), t_end=0.005, dt_out=1e-4)
    model = sc.build(rod_mesh=str(path))
    pvd = export_vtu(res, tmp_path / "out", model=model, geometry=GEOMETRY, every=10)
    series = load_series(pvd)
    assert "von_mises" in series.frames[-1]["rod"].point_data
    assert _auto_field([series]) == "von_mises"
    png = tmp_path / "frame.png"
    args = ["animate", str(pvd), "--out", str(png), "--frame", "5", "--size", f"{W}x{H}"]
    assert main(args) == 0
    import imageio.v3 as iio

    img = iio.imread(png)[..., :3]
    rod = _coloured(img)[:, : int(0.86 * W) - 5]
    assert rod.sum() > 300
    assert len(np.unique(img[:, : int(0.86 * W) - 5][rod] // 8, axis=0)) > 10
    beam_series = load_series(sc.run(t_end=0.001, dt_out=1e-4))
    assert _auto_field([beam_series]) == "max_bending_stress"


@pytest.mark.parametrize("size, views", [((1280, 720), 1), ((640, 360), 1), ((640, 360), 2)])
def test_frame_text_stays_inside_and_apart(rendering, run, size, views):
    """The animation frame's texts (time, magnification, run labels, the colour
    bar's title) and the colour bar's frame lie inside the window and apart
    (docs/animation_frame.png had the bar's title over its top tick label); the
    bar's tick labels (dark pixels above the bar's frame) keep 2 pixels clear of
    the title's box."""
    from flexdae.viz.frames import load_series
    from flexdae.viz.scene import _Scene

    res, beams = run
    ser = load_series(res, beams=beams, geometry=GEOMETRY)
    scene = _Scene(
        [ser] * views,
        field="max_bending_stress",
        magnify=None,
        window_size=size,
        show_labels=views > 1,
    )
    try:
        img = scene.render(30)
        boxes = scene.text_boxes()
    finally:
        scene.close()
    W, H = size
    names = {name for _, name in boxes}
    assert {"time", "magnification", "bar title", "colour bar"} <= names
    assert ("label" in names) == (views > 1)
    for key, (x0, y0, x1, y1) in boxes.items():
        assert 0 <= x0 < x1 <= W and 0 <= y0 < y1 <= H, (key, (x0, y0, x1, y1))
    items = list(boxes.items())
    for i, (ka, a) in enumerate(items):
        for kb, b in items[i + 1 :]:
            apart = a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]
            assert apart, (ka, a, kb, b)
    # pixels (rows from the top): going up from just inside the bar's frame, the dark
    # rows right of its left edge are its top tick label until a gap of 3 blank rows;
    # that label must end 3 rows below the title's box
    bx0, _, _, by1 = boxes[views - 1, "colour bar"]
    _, ty0, _, _ = boxes[views - 1, "bar title"]
    dark = (img.astype(int).max(axis=2) < 100)[:, int(bx0) :].any(axis=1)
    r, blank, label_top = H - int(by1) + 8, 0, None
    while r > 0 and blank < 3:
        r -= 1
        if dark[r]:
            label_top, blank = r, 0
        elif label_top is not None:
            blank += 1
    assert label_top is not None  # the top tick label is drawn
    assert label_top >= H - ty0 + 3, (label_top, H - ty0)
