"""The figures flexdae writes, read as a reader would: ``flexdae.studies.plots.check_figure``.

The checker must be able to fail: the first tests build figures with each
defect the issue found in the docs (an empty panel, labels drawn over each
other, a legend that shows a dashed line solid, text cut off at the edge, a
numeric axis without a label) and assert that it names it. Then the
figures of the package -- work-precision diagrams, the stress heat map, probe
histories, the benchmarks' figures -- drawn from the numbers in docs/ (the
files the studies and benchmarks wrote), must pass it: every axes holds
data, no two text boxes overlap, every text is inside the figure, the legend
matches the drawn lines in colour, line style and marker. Expected values
are those properties, and for the work-precision diagram the scales
(log-log) and the drawn level of the reference's own error, read from
docs/workprecision/workprecision.md.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from flexdae.studies import plots  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _fig(n=1):
    with plots.styled():
        fig, axes = plots.figure(1, n, figsize=(6.0, 3.0), squeeze=False)
    return fig, axes[0]


def _data(ax, style="-", color="C0", label="a"):
    ax.plot([1, 2, 3], [1, 4, 9], linestyle=style, color=color, label=label)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [N]")


# -- the checker fails where a reader would ----------------------------------------------
def test_a_clean_figure_passes():
    fig, (ax,) = _fig()
    _data(ax)
    ax.legend()
    assert plots.check_figure(fig) == []


def test_an_empty_panel_is_named():
    """docs/theories/spin.png had a left panel with axes 0-1 and an empty legend."""
    fig, (a, b) = _fig(2)
    _data(a)
    b.set_xlabel("crank speed [rpm]")
    b.set_ylabel("error [-]")
    problems = plots.check_figure(fig)
    assert any("axes 1 holds no data" in p for p in problems), problems
    assert not any("axes 0 holds no data" in p for p in problems)


def test_labels_drawn_over_each_other_are_named():
    """The rtol labels at every point of the old work-precision plots overlapped."""
    fig, (ax,) = _fig()
    _data(ax)
    ax.annotate("1e-03", (2, 4))
    ax.annotate("1e-04", (2, 4.05))
    problems = plots.check_figure(fig)
    assert any("'1e-03' overlaps" in p and "'1e-04'" in p for p in problems), problems


def test_crowded_category_labels_are_named_and_fitted():
    """The stress heat map's column labels ran into one line; wrapping or rotating
    them (``fit_category_labels``) sets them apart."""
    fig, (ax,) = _fig()
    labels = [f"E x 0.01 {t}" for t in ("linear", "von-karman", "exact")] * 3
    ax.imshow(np.arange(9.0)[None, :], aspect="auto")
    plots.category_ticks(ax, "x", labels)
    plots.category_ticks(ax, "y", ["ggl"])
    assert any("x tick" in p and "overlaps" in p for p in plots.check_figure(fig))
    assert plots.fit_category_labels([ax])[0] in ("wrapped", "rotated")
    assert plots.check_figure(fig) == []


def test_a_legend_that_hides_the_line_style_is_named():
    """The old work-precision legend showed every series solid; index 3 was dashed."""
    fig, (ax,) = _fig()
    ax.plot([1, 2], [1, 2], "--", color="C0", label="index3 1N1C")
    ax.plot([1, 2], [2, 3], "-", color="C0", label="ggl 1N1C")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("e [-]")
    from matplotlib.lines import Line2D

    solid = [Line2D([], [], color="C0", linestyle="-") for _ in range(2)]
    ax.legend(solid, ["index3 1N1C", "ggl 1N1C"])
    problems = plots.check_figure(fig)
    assert any("'index3 1N1C'" in p and "not shown in the legend" in p for p in problems)
    # keys that show both encodings pass
    ax.get_legend().remove()
    plots.key_legend(
        ax,
        [
            (plots.key_handle(color="C0"), "1N1C", "color"),
            (plots.key_handle(linestyle="-"), "GGL", "linestyle"),
            (plots.key_handle(linestyle="--"), "index 3", "linestyle"),
        ],
    )
    assert plots.check_figure(fig) == []
    # a key for a style nothing is drawn with is named too
    ax.get_legend().remove()
    plots.key_legend(
        ax,
        [
            (plots.key_handle(color="C0"), "1N1C", "color"),
            (plots.key_handle(linestyle="-"), "GGL", "linestyle"),
            (plots.key_handle(linestyle="--"), "index 3", "linestyle"),
            (plots.key_handle(linestyle=":"), "other", "linestyle"),
        ],
    )
    assert any("key 'other'" in p for p in plots.check_figure(fig))


def test_text_outside_the_figure_and_unlabelled_axes_are_named():
    fig, (ax,) = _fig()
    ax.plot([1, 2], [1, 2])
    fig.text(0.98, 0.5, "a caption running off the page")
    problems = plots.check_figure(fig)
    assert any("leaves the figure" in p for p in problems)
    assert any("x axis has no label" in p for p in problems)
    assert any("y axis has no label" in p for p in problems)


def test_place_labels_leaves_out_what_does_not_fit():
    """Twenty labels at one point: a few fit around it, the rest are left out."""
    fig, (ax,) = _fig()
    _data(ax)
    plots.freeze_layout(fig)
    placed = plots.place_labels(ax, [(2.0, 4.0, f"1e-{k}", "k") for k in range(20)])
    assert 1 <= len(placed) < 20
    assert plots.check_figure(fig) == []


# -- the figures of the package --------------------------------------------------------------
@pytest.fixture(scope="module")
def wp_docs():
    return plots.read_workprecision(DOCS / "workprecision")


@pytest.mark.parametrize("probe", ["mid_y_local", "reaction_y_local"])
def test_workprecision_figure_of_the_docs(wp_docs, probe):
    """docs/workprecision (the mesh grid): log-log, the reference's floor drawn at
    its self-convergence, both formulations and both meshes in the legend."""
    d = wp_docs
    assert d["floors"]["mid_y_local"] == {"max_rel": 1.87e-08, "lp_max_rel": 1.53e-09}
    assert d["floor_rtol"] == pytest.approx(1e-9)
    fig = plots.draw_workprecision(
        d["rows"],
        probe,
        grid_keys=d["grid_keys"],
        floors=d["floors"],
        floor_rtol=d["floor_rtol"],
        cutoff_hz=d["cutoff_hz"],
    )
    assert plots.check_figure(fig) == []
    axes = fig.axes
    assert len(axes) == 3
    for ax, metric in zip(axes, ("max_rel", "lp_max_rel", "max_rel")):
        assert ax.get_xscale() == ax.get_yscale() == "log"
        floor = [line for line in ax.lines if line.get_label() == "reference's own error"]
        assert len(floor) == 1
        assert floor[0].get_ydata()[0] == d["floors"][probe][metric]
    styles = {line.get_linestyle() for line in axes[0].lines if line.get_marker() != "None"}
    assert styles == {"-", "--"}
    legend = " ".join(t.get_text() for t in fig.legends[0].get_texts())
    for text in ("index 3", "GGL", "4 elements", "16 elements", "Nodal", "4N1C"):
        assert text in legend
    # rtol labels only at line ends, and some of them drawn
    labels = [t.get_text() for ax in axes for t in ax.texts]
    assert labels and all(t.startswith("1e-") for t in labels)


def test_a_short_grid_is_log_log_over_whole_decades():
    """The quick grid's old figure read linear in time: its times span less than
    a decade. Now every axis spans whole decades on a log scale."""
    rows = []
    for form in ("ggl", "index3"):
        for k, tol in enumerate((1e-3, 1e-5, 1e-7)):
            rows.append(
                {
                    "config": f"{form} 1N1C",
                    "formulation": form,
                    "coords": "1N1C",
                    "rtol": tol,
                    "probe": "mid_y_local",
                    "status": "ok",
                    "wall_time": 0.03 + 0.01 * k,
                    "max_rel": 3 * tol,
                    "lp_max_rel": 2 * tol,
                    "ti_max_rel": tol if k < 2 else math.nan,
                }
            )
    fig = plots.draw_workprecision(
        rows, "mid_y_local", grid_keys=["formulation", "coords", "rtol"], floors={}
    )
    assert plots.check_figure(fig) == []
    ax = fig.axes[0]
    assert ax.get_xscale() == ax.get_yscale() == "log"
    lo, hi = ax.get_xlim()
    assert math.log10(hi / lo) >= 1 - 1e-9
    assert math.log10(lo) == pytest.approx(round(math.log10(lo)))


@pytest.mark.parametrize("folder", ["stress_theories", "stress"])
def test_stress_heat_maps_of_the_docs(folder):
    """docs/stress_theories' column labels ("E x 0.01 von-karman" ...) ran into
    one line, and docs/stress' colour-bar labels were cut off at the bottom."""
    recs = plots.read_stress(DOCS / folder)
    fig = plots.draw_heatmap(recs)
    assert plots.check_figure(fig) == []
    n = len({(r["case"], r["sweep"]) for r in recs})
    assert len(fig.axes) == 2 * n + 2  # the panels and two colour bars
    labels = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    if folder == "stress_theories":
        assert "E x 0.01\nvon-karman" in labels or fig.axes[0].get_xticklabels()[0].get_rotation()


def test_probe_histories():
    from flexdae.viz.plot import draw_probes

    t = np.linspace(0, 0.1, 201)
    runs = {
        "1N1C": (
            t,
            {"mid_y_local": 0.02 * np.sin(80 * t), "reaction_x_local": 500 * np.cos(80 * t)},
        ),
        "Nodal": (
            t,
            {"mid_y_local": 0.021 * np.sin(80 * t), "reaction_x_local": 510 * np.cos(80 * t)},
        ),
    }
    fig = draw_probes(runs, ["mid_y_local", "reaction_x_local"], "Fig. 7: a long title")
    assert plots.check_figure(fig) == []
    styles = [line.get_linestyle() for line in fig.axes[0].lines]
    assert styles == ["-", "--"]  # a second run is told apart by its style as well
    assert fig.axes[0].get_ylabel() == "mid_y_local [m]"
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["1N1C", "Nodal"]


# -- the benchmarks' figures, from the numbers they printed ----------------------------------------
def _benchmark(name):
    spec = importlib.util.spec_from_file_location(
        f"bench_{name}", ROOT / "benchmarks" / f"{name}.py"
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def _clean(caplog):
    """What ``plots.save`` logged about the figures it wrote (nothing for a good figure)."""
    return [r.getMessage() for r in caplog.records if r.name == "flexdae.studies.plots"]


def test_peer_comparison_figure(tmp_path, caplog):
    """bench_peer's figure from its table in docs/theories/bench_peer.txt (the
    slider-crank's rows, each once; the spin-up's table below it is not read): the
    peer's fixed steps beside flexdae's settings, error against time on log-log axes;
    each row with its mid-span and both reactions' errors (the peer's are the same in
    every run: fixed steps)."""
    bench = _benchmark("bench_peer")
    rows = bench.read_table(DOCS / "theories" / "bench_peer.txt")
    assert len(rows) == len(bench.PEER_RUNS) + len(bench.FLEXDAE_RUNS)
    name, mid, *_, rx, ry = rows[2]
    assert name == "peer: Exudyn ANCF cable 8, h = 4e-05"
    assert (mid, rx, ry) == pytest.approx((0.0035, 0.0358, 0.0111))
    path = bench.figure(rows, tmp_path / "bench_peer.png")
    assert path.stat().st_size > 20_000
    assert _clean(caplog) == []


def test_which_theory_figures(tmp_path, caplog):
    """theory_study's figure from the slider-crank's log and the spin-up's report
    (docs/theories): one panel per case that has rows -- the old spin.png drew an
    empty slider-crank panel."""
    bench = _benchmark("theory_study")
    slider = bench.read_rows(DOCS / "theories" / "slider_log.txt")
    spin = bench.read_rows(DOCS / "theories" / "report_spin.md")
    assert len(slider["slider"]) == 4 * 6 and not slider["spin"]
    assert len(spin["spin"]) == 5 * 5 and not spin["slider"]
    assert spin["spin"][0][1:4] == ("linear 3N + axial", "reached_t_end", pytest.approx(0.238))
    assert bench.theory_and_basis("von Karman Nodal 8") == ("von-karman", "Nodal 8 lumped")
    both = {"slider": slider["slider"], "spin": spin["spin"]}
    assert bench.figure_name(both) == "theories.png"
    assert bench.figure_name(spin) == "spin.png"
    for cases in (both, spin):
        bench.figure(cases, tmp_path / bench.figure_name(cases))
    assert _clean(caplog) == []


def test_scaling_figures(tmp_path, caplog):
    """The scaling benchmarks' figures from their tables in docs/: cost per step
    against the size, log-log, with the linear cost."""
    exact = _benchmark("bench_scaling_exact")
    rows = exact.read_table(DOCS / "theories" / "bench_scaling_exact.txt")
    assert len(rows) == 8 and rows[-1][:2] == (128, 804) and rows[-1][7] == 355.0
    exact.figure(rows, tmp_path / "exact.png")
    mesh = _benchmark("bench_mesh_scaling")
    rows = mesh.read_table(DOCS / "mesh" / "bench_mesh_scaling.txt")
    assert [r[1] for r in rows] == [170, 330, 650, 1290, 2570]
    assert math.isnan(rows[-1][6])  # the 2567-coordinate Nodal body was not run
    mesh.figure(rows, tmp_path / "mesh.png")
    sc = _benchmark("bench_slider_crank")
    m, k, _ = sc.read_scaling(DOCS / "benchmarks" / "bench_slider_crank.txt")
    assert sorted(m) == [4, 8, 16, 32, 64, 128] and sorted(k) == list(range(1, 17))
    assert m[128][0] == pytest.approx(0.569e-3)
    sc.scaling_figure(m, k, "scaling", tmp_path / "scaling.png")
    assert _clean(caplog) == []


def test_case_study_figures(tmp_path, caplog):
    """The paper's Figs. 4-5 (mode shapes) and the stiffening study's figure."""
    from flexdae.cases import slider_crank as sc
    from flexdae.cases import slider_crank_study, stiffening_study

    paths = slider_crank_study.mode_figures(sc.build().body("rod").beam, tmp_path)
    assert [p.name for p in paths] == ["fig4_attachment_modes.png", "fig5_constraint_modes.png"]
    speeds = [
        {
            "rpm": r,
            "linear": {"mid_peak": 1e-4 * r / 300},
            "stiffened": {"mid_peak": 9e-5 * r / 300},
        }
        for r in (300, 1200, 2400)
    ]
    t = np.linspace(0, 0.025, 101)
    history = {"linear": (t, 0.02 * np.sin(250 * t)), "stiffened": (t, 0.01 * np.sin(250 * t))}
    stiffening_study.figure(tmp_path / "stiffening.png", speeds, history)
    assert _clean(caplog) == []


def test_flexdae_replot_redraws_a_study_folder(tmp_path):
    """``flexdae replot DIR --probes ...`` writes the figures of those probes from
    the folder's CSV and nothing else; an unknown probe or folder is an error."""
    import shutil

    from flexdae.cli import main

    folder = tmp_path / "wp"
    shutil.copytree(DOCS / "mesh" / "four_bar_plate", folder)
    for png in folder.glob("*.png"):
        png.unlink()
    assert main(["replot", str(folder), "--probes", "P_y_local"]) == 0
    assert sorted(p.name for p in folder.glob("*.png")) == ["wp_P_y_local.png"]
    assert main(["replot", str(folder), "--probes", "nope"]) == 2
    assert main(["replot", str(tmp_path)]) == 2
