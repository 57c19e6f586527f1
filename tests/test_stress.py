"""``flexdae stress``: every point recorded, flexdae failing cleanly at the extremes.

The quick sweep (the CI variant of ``flexdae stress``; measured 20-25 s on 2
cores) runs the slider-crank over stiffness, speed, mesh, mode count, end
time, tolerance, the singular geometry (crank as long as the rod) and a
dead-centre start, and the spin-up beam over stiffening, coordinates and
tolerance, each point with both formulations in worker processes. The
expected outcomes below were measured with this quick sweep; each says what
physics or which error it reflects.
"""

from __future__ import annotations

import csv
import importlib.util
import math
import sys
import textwrap
import time

import pytest

from flexdae.cli import main as cli_main
from flexdae.studies.stress import CLEAN, STATUSES, Point, points_for, reproduction, run_points
from tests.fake_cases import MISBEHAVING_CASE

HAVE_SPIN = importlib.util.find_spec("flexdae.cases.spin_up_beam") is not None


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("stress")
    t0 = time.perf_counter()
    assert cli_main(["stress", "--quick", "--jobs", "2", "--out", str(out)]) == 0
    wall = time.perf_counter() - t0
    with (out / "stress.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    return {"out": out, "rows": rows, "wall": wall}


def _row(rows, case, sweep, label, formulation):
    hits = [
        r
        for r in rows
        if (r["case"], r["sweep"], r["label"], r["formulation"])
        == (case, sweep, label, formulation)
    ]
    assert len(hits) == 1, (case, sweep, label, formulation)
    return hits[0]


def _f(row, key):
    return float(row[key]) if row[key] != "" else math.nan


def test_quick_sweep_records_every_point_and_writes_its_outputs(quick):
    rows = quick["rows"]
    expected = points_for("slider_crank", quick=True)
    if HAVE_SPIN:
        expected += points_for("spin_up_beam", quick=True)
    assert len(rows) == len(expected)  # one record per point, none lost
    assert {r["formulation"] for r in rows} == {"ggl", "index3"}
    assert all(r["status"] in STATUSES for r in rows)
    assert all(math.isfinite(_f(r, "wall_time")) for r in rows)
    assert (quick["out"] / "stress.md").read_text().startswith("# flexdae stress sweeps")
    png = quick["out"] / "stress.png"
    assert png.exists() and png.stat().st_size > 10_000
    print(f"flexdae stress --quick --jobs 2: {quick['wall']:.1f} s")
    assert quick["wall"] < 120  # the CI budget for this command


def test_the_heat_map_reads_at_a_glance(quick):
    """stress.png of the quick sweep: every panel holds data, no label runs into
    another or off the figure (``plots.check_figure``)."""
    pytest.importorskip("matplotlib")
    from flexdae.studies import plots

    fig = plots.draw_heatmap(plots.read_stress(quick["out"]))
    assert plots.check_figure(fig) == []


def test_flexdae_fails_cleanly_at_every_extreme_point(quick):
    """No raw exception, crash or hang: ok, a SolverError, a FlexdaeError before
    integration, or an answer the sweep flags as unbounded."""
    bad = [r for r in quick["rows"] if r["status"] not in CLEAN + ("unbounded",)]
    assert not bad, [(r["sweep"], r["label"], r["formulation"], r["message"]) for r in bad]


@pytest.mark.parametrize("form", ["ggl", "index3"])
def test_a_soft_rod_stops_with_a_solver_error_and_partial_results(quick, form):
    """E x 0.01: the first bending frequency (~85 rad/s) falls below the crank
    speed (251 rad/s), the linear rod's deflection grows past its length in half
    a revolution (measured t = 0.0127 s) and simulate's divergence bound stops
    it with a SolverError; the partial results are measured up to there."""
    r = _row(quick["rows"], "slider_crank", "stiffness", "E x 0.01", form)
    assert r["status"] == "solver-error" and r["error_type"] == "SolverError"
    assert "elastic deflection" in r["message"] and "exceeds" in r["message"]
    assert 0.005 < _f(r, "t_reached") < 0.02
    assert _f(r, "drift_position_rel") < 1e-4  # the constraints held until it stopped


def test_a_singular_start_is_refused_before_integration(quick):
    """Crank as long as the rod, started at pi/2: rod and crank coincide, the
    slider sits on the pivot and Phi_q loses rank; initial-state projection
    refuses it by naming the dependent rows."""
    for form in ("ggl", "index3"):
        r = _row(quick["rows"], "slider_crank", "singular", "Lc = Lr from pi/2", form)
        assert r["status"] == "rejected" and r["error_type"] == "ConstraintError"
        assert "rank deficient" in r["message"] and "slide.normal" in r["message"]


def test_passing_the_singular_position_keeps_the_constraints(quick):
    """Crank as long as the rod, from 0: the mechanism passes the singular
    position (theta = pi/2, slider on the pivot) at 6.25 ms on the smooth branch
    x = 2 Lc cos(theta) and reaches t_end with the drift of a regular run
    (measured 4e-7 L GGL, 2.4e-7 L index 3, as at Lc = Lr/2)."""
    for form in ("ggl", "index3"):
        r = _row(quick["rows"], "slider_crank", "singular", "Lc = Lr", form)
        assert r["status"] == "ok" and _f(r, "t_reached") == pytest.approx(0.025)
        assert _f(r, "drift_position_rel") < 1e-5


def test_drift_follows_the_tolerance(quick):
    """GGL holds Phi = 0 to about its position atol (rtol x L): measured
    max |Phi| / L = 2.5e-5 at rtol 1e-3 and 3.5e-10 at rtol 1e-9."""
    lo = _row(quick["rows"], "slider_crank", "tolerance", "0.001", "ggl")
    hi = _row(quick["rows"], "slider_crank", "tolerance", "1e-09", "ggl")
    assert _f(hi, "drift_position_rel") < 1e-8 < _f(lo, "drift_position_rel") < 1e-3
    assert _f(hi, "energy_error") < 1e-5 < _f(lo, "energy_error")


def test_an_unphysical_deflection_is_flagged(quick):
    """10000 rpm: the linear rod reaches 78 % of its length in a revolution
    (measured) and simulate reports success (its divergence bound is 1 x the
    length); the sweep flags the answer as unbounded (> 0.5 x length)."""
    for form in ("ggl", "index3"):
        r = _row(quick["rows"], "slider_crank", "speed", "10000 rpm", form)
        assert r["status"] in ("unbounded", "solver-error")
        assert _f(r, "deflection") > 0.5


@pytest.mark.skipif(not HAVE_SPIN, reason="cases/spin_up_beam.py not present")
def test_spin_up_beam_linear_model_diverges_cleanly(quick):
    """Kane's beam at 10 rad/s: the linear model passes its first bending
    frequency (1.86 rad/s) in the spin-up and stops with a SolverError when the
    tip deflection exceeds half the length (measured t = 4.73 s); with
    geometric stiffening it reaches t_end bounded (below half the length)."""
    for form in ("ggl", "index3"):
        lin = _row(quick["rows"], "spin_up_beam", "stiffening", "10 rad/s linear", form)
        stiff = _row(quick["rows"], "spin_up_beam", "stiffening", "10 rad/s stiff", form)
        assert lin["status"] == "solver-error" and "exceeds" in lin["message"]
        assert 3.0 < _f(lin, "t_reached") < 8.0
        assert stiff["status"] == "ok" and _f(stiff, "t_reached") == pytest.approx(8.0)


# -- the runner (flexdae.studies.runner): timeouts, crashes and raw exceptions become records
# (the same sweep on a Dask cluster: tests/test_runner.py)
def test_runner_records_timeouts_crashes_and_raw_exceptions(tmp_path, monkeypatch):
    (tmp_path / "stress_probe_case.py").write_text(textwrap.dedent(MISBEHAVING_CASE))
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("stress_probe_case", None)
    modes = ["hang", "crash", "raw", "flexdae", "ok"]
    pts = [Point("stress_probe_case", "runner", m, "-", {"mode": m}) for m in modes]
    t0 = time.perf_counter()
    recs = run_points(pts, jobs=2, timeout=2.0)
    wall = time.perf_counter() - t0
    status = {r["label"]: r["status"] for r in recs}
    assert status == {
        "hang": "timeout",
        "crash": "crashed",
        "raw": "unclean",
        "flexdae": "solver-error",
        "ok": "rejected",
    }
    # the crashing point was run twice (the retry-once rule), then recorded
    assert [r["attempts"] for r in recs] == [1, 2, 1, 1, 1]
    assert "exit code 3" in recs[1]["message"] and "retried once" in recs[1]["message"]
    assert "ValueError: a raw error from inside the model" in recs[2]["message"]
    assert "2 s limit" in recs[0]["message"]
    assert wall < 10  # the hung point was killed at its 2 s limit
    assert "stress_probe_case.py --set mode=hang" in reproduction(recs[0])
