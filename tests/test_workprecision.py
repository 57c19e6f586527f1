"""Work-precision study (flexdae.studies.workprecision): errors, references, failures, executors.

Two kinds of case:
- the paper's slider-crank (cases/slider_crank.py) on a small grid, 1N1C,
  GGL, rtol 1e-3/1e-5/1e-7 over 0.01 s, against the same discretisation at
  rtol 1e-10: the errors must fall with the tolerance (measured 2026-12:
  mid-span deflection 1.4e-3, 2.6e-5, 6.6e-8 of its amplitude; reactions
  1.5e-3 .. 2.3e-6), and jobs=2 must give the same numbers as jobs=1 (IDA
  is deterministic);
- a synthetic case (a module file written here) whose "run" returns known
  functions of time, so that the interpolation of a reference file, the
  error measures, the Pareto front and the recording of a failed point can
  be checked exactly.
"""

import argparse
import csv
import math
import sys
import textwrap
import time

import numpy as np
import pytest

from flexdae.cases import slider_crank as sc
from flexdae.cli.common import load_case
from flexdae.cli.workprecision import add_workprecision_command
from flexdae.errors import FlexdaeError, InputError, SolverError
from flexdae.studies.workprecision import Reference, expand_grid, read_reference, work_precision

SMALL_BASE = {"t_end": 0.01, "dt_out": 1e-4}
SMALL_GRID = {"coords": ["1N1C"], "formulation": ["ggl"], "rtol": [1e-3, 1e-5, 1e-7]}
SMALL_REF = {"coords": "1N1C", "formulation": "ggl"}  # same discretisation, rtol 1e-10
PROBES = ("mid_y_local", "reaction_x_local", "reaction_y_local", "crank_torque")


@pytest.fixture(scope="module")
def small():
    return work_precision(sc, base_params=SMALL_BASE, grid=SMALL_GRID, reference=SMALL_REF)


def _by_rtol(wp, probe, metric="max_rel"):
    rows = sorted(
        (r for r in wp.rows if r["probe"] == probe), key=lambda r: r["rtol"], reverse=True
    )
    return [r[metric] for r in rows]


@pytest.mark.parametrize("probe", PROBES)
@pytest.mark.parametrize("metric", ["max_rel", "rms_rel", "lp_max_rel"])
def test_errors_fall_as_the_tolerance_tightens(small, probe, metric):
    errs = _by_rtol(small, probe, metric)
    assert len(errs) == 3 and all(math.isfinite(e) for e in errs)
    for loose, tight in zip(errs, errs[1:]):
        assert tight <= 2 * loose
    assert errs[-1] < errs[0] / 10
    # the reference resolves them: its self-convergence (1e-9 vs 1e-10) is far below
    assert small.reference.self_convergence[probe]["max_rel"] < errs[-1] / 5
    assert small.reference.check_rtol == pytest.approx(1e-9)


def test_small_grid_split_and_costs(small):
    """Same discretisation as the reference: the discretisation error is the tight run's error."""
    assert [r["status"] for r in small.runs] == ["ok"] * 3
    for p in PROBES:
        rows = [r for r in small.rows if r["probe"] == p]
        tight = min(rows, key=lambda r: r["rtol"])
        assert all(r["disc_max_rel"] == tight["max_rel"] for r in rows)
        assert math.isnan(tight["ti_max_rel"])
        loose = max(rows, key=lambda r: r["rtol"])
        # at rtol 1e-3 the error against the 1e-7 run is the error against the reference
        assert loose["ti_max_rel"] == pytest.approx(loose["max_rel"], rel=0.05)
    steps = [r["stats"]["steps"] for r in small.runs]
    assert steps == sorted(steps) and steps[-1] > 2 * steps[0]
    for r in small.runs:
        assert r["stats"]["wall_time"] > 0 and r["stats"]["residual_calls"] > r["stats"]["steps"]
        assert r["stats"]["drift_position"] < 1e-4  # m; GGL keeps the constraints


def test_jobs2_gives_the_same_errors(small):
    wp2 = work_precision(
        sc, base_params=SMALL_BASE, grid=SMALL_GRID, reference=small.reference, jobs=2
    )
    assert wp2.executor == "2 local processes"
    assert len(wp2.rows) == len(small.rows)
    for a, b in zip(small.rows, wp2.rows):
        assert (a["config"], a["rtol"], a["probe"]) == (b["config"], b["rtol"], b["probe"])
        assert b["steps"] == a["steps"]
        assert b["max_rel"] == pytest.approx(a["max_rel"], rel=1e-9, abs=1e-300)
        assert b["lp_rms_rel"] == pytest.approx(a["lp_rms_rel"], rel=1e-9, abs=1e-300)


def test_outputs_written(small, tmp_path):
    paths = small.write(tmp_path)
    lines = paths["csv"].read_text().splitlines()
    assert len(lines) == 1 + 3 * 5  # header + runs x probes
    assert lines[0].startswith("config,coords,formulation,rtol,probe,status,wall_time")
    md = paths["md"].read_text()
    assert "## Pareto fronts" in md and "Self-convergence" in md and "rtol=1e-10" in md
    assert {p.name for p in paths["png"]} == {f"wp_{p}.png" for p in small.probes}
    assert all(p.stat().st_size > 10_000 for p in paths["png"])


# -- a synthetic case with known answers ---------------------------------------------------
FAKE_CASE = textwrap.dedent(
    '''
    """Synthetic case: probes are known functions of time on the grid 0.005 + 0.01 k."""
    import os
    import time

    import numpy as np
    from flexdae.errors import SolverError
    from flexdae.scene import Parameter, resolve

    PARAMETERS = {
        "rtol": Parameter(1e-6, "-", "error of the 'line' probe is 3 rtol"),
        "t_end": Parameter(1.0, "s", "end time"),
        "fail_rtol": Parameter(0.0, "-", "raise SolverError at this rtol"),
        "fail_below": Parameter(0.0, "-", "raise SolverError below this rtol"),
        "die_rtol": Parameter(0.0, "-", "end the worker process (os._exit) at this rtol"),
        "die_marker": Parameter("", "-", "... only if this file does not exist (then made)"),
        "hang_rtol": Parameter(0.0, "-", "sleep 60 s at this rtol"),
    }

    class Res:
        success = True
        def __init__(self, t, rtol):
            self.t = t
            self.rtol = rtol
            # cost grows as the tolerance tightens: 0.1 s per decade
            self.stats = {"wall_time": -0.1 * np.log10(rtol), "build_time": 0.01,
                          "post_time": 0.02, "steps": int(-10 * np.log10(rtol)),
                          "residual_calls": 1, "jacobian_calls": 1, "n_states": 3}
            self.drift = {"position": np.full(t.size, rtol), "velocity": np.zeros(t.size)}

    def _at(p, key):
        return abs(p["rtol"] - p[key]) <= 1e-9 * p[key]

    def run(progress=None, **params):
        p = resolve(PARAMETERS, params, "wp_fake_case")
        if _at(p, "die_rtol"):
            if not p["die_marker"]:
                os._exit(3)
            if not os.path.exists(p["die_marker"]):
                open(p["die_marker"], "w").close()
                os._exit(3)
        if _at(p, "hang_rtol"):
            time.sleep(60)
        if _at(p, "fail_rtol") or p["rtol"] < p["fail_below"]:
            raise SolverError("IDA stopped: too much work (mxstep steps taken)")
        n = int(round(p["t_end"] / 0.01))
        return Res(0.005 + 0.01 * np.arange(n), p["rtol"])

    def probes(res):
        return {"square": res.t**2, "line": 2 * res.t + 1 + 3 * res.rtol}
    '''
)


@pytest.fixture(scope="module")
def fake(tmp_path_factory):
    d = tmp_path_factory.mktemp("case")
    path = d / "wp_fake_case.py"
    path.write_text(FAKE_CASE)
    module = load_case(str(path))
    yield module
    sys.modules.pop("wp_fake_case", None)


@pytest.fixture(scope="module")
def ref_csv(tmp_path_factory):
    """t = 0, 0.01, ..., 1 with square = t^2, line = 2 t + 1 (and an unknown column)."""
    path = tmp_path_factory.mktemp("ref") / "ref.csv"
    t = np.linspace(0.0, 1.0, 101)
    np.savetxt(
        path,
        np.column_stack([t, t**2, 2 * t + 1, np.zeros_like(t)]),
        delimiter=",",
        header="t,square,line,unused",
        comments="",
    )
    return path


FAKE_GRID = {"rtol": [1e-2, 1e-4, 1e-6]}


def test_reference_file_is_interpolated(fake, ref_csv):
    """Run times are the midpoints of the file's: linear interpolation of t^2 is h^2/4 high."""
    wp = work_precision(fake, grid=FAKE_GRID, reference=ref_csv)
    assert wp.probes == ("square", "line")
    assert wp.reference.params is None and "ref.csv" in wp.reference.description
    h = 0.01
    for r in wp.rows:
        if r["probe"] == "square":
            # interp(t^2) at a midpoint = t^2 + h^2/4, so run - reference = -h^2/4 everywhere
            assert r["max_abs"] == pytest.approx(h**2 / 4, rel=1e-9)
            assert r["rms_abs"] == pytest.approx(h**2 / 4, rel=1e-9)
            assert r["ref_amplitude"] == pytest.approx(0.995**2 + h**2 / 4, rel=1e-12)
            # a constant error passes the low-pass unchanged
            assert r["lp_max_abs"] == pytest.approx(h**2 / 4, rel=1e-6)
        else:  # the line interpolates exactly; the error is 3 rtol
            assert r["max_abs"] == pytest.approx(3 * r["rtol"], rel=1e-6)
            assert r["max_rel"] == pytest.approx(3 * r["rtol"] / (2 * 0.995 + 1), rel=1e-6)
            assert r["rms_abs"] == pytest.approx(3 * r["rtol"], rel=1e-6)
        assert r["drift_position"] == r["rtol"]
    # the Pareto front of 'line': each decade reached by the cheapest (loosest) rtol that can
    front = wp.pareto("line")
    levels = [f["level"] for f in front]
    # relative errors 3 rtol / 2.99 = 1.003e-2, 1.003e-4, 1.003e-6: just above 1e-2, 1e-4, 1e-6
    assert levels == pytest.approx([1e-1, 1e-2, 1e-3, 1e-4, 1e-5])
    assert [f["rtol"] for f in front] == [1e-2, 1e-4, 1e-4, 1e-6, 1e-6]
    assert front[0]["wall_time"] == pytest.approx(0.2)


def test_window_skips_the_start(fake, ref_csv):
    wp = work_precision(fake, grid={"rtol": [1e-2]}, reference=ref_csv, window=(0.5, None))
    line = next(r for r in wp.rows if r["probe"] == "line")
    assert line["max_abs"] == pytest.approx(0.03)
    sq = next(r for r in wp.rows if r["probe"] == "square")
    assert sq["ref_amplitude"] == pytest.approx(0.995**2 + 0.01**2 / 4)


def test_reference_must_cover_the_runs(fake, ref_csv):
    with pytest.raises(InputError, match="covers t in"):
        work_precision(fake, base_params={"t_end": 2.0}, grid=FAKE_GRID, reference=ref_csv)


def test_reference_file_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,x\n0,1\n1,2\n")
    with pytest.raises(InputError, match="no column 't'"):
        read_reference(bad)
    bad.write_text("t,x\n0,1\n0,2\n")
    with pytest.raises(InputError, match="strictly increasing"):
        read_reference(bad)


@pytest.mark.parametrize("jobs", [1, 2])
def test_failed_point_is_recorded(fake, ref_csv, tmp_path, jobs):
    wp = work_precision(
        fake,
        base_params={"fail_rtol": 1e-4},
        grid=FAKE_GRID,
        reference=ref_csv,
        jobs=jobs,
    )
    status = {r["point"]["rtol"]: r["status"] for r in wp.runs}
    assert status == {1e-2: "ok", 1e-4: "failed", 1e-6: "ok"}
    failed = wp.failed()[0]
    assert failed["message"].startswith("SolverError: IDA stopped: too much work")
    rows = [r for r in wp.rows if r["rtol"] == 1e-4]
    assert len(rows) == 2 and all(math.isnan(r["max_rel"]) for r in rows)
    ok = [r for r in wp.rows if r["rtol"] == 1e-6 and r["probe"] == "line"][0]
    assert ok["max_abs"] == pytest.approx(3e-6, rel=1e-6)
    wp.to_csv(tmp_path / "workprecision.csv")
    (tmp_path / "workprecision.md").write_text(wp.report())
    csv_text = (tmp_path / "workprecision.csv").read_text()
    assert "failed" in csv_text and "too much work" in csv_text
    assert "## Failed points" in (tmp_path / "workprecision.md").read_text()


def test_reference_run_and_its_self_convergence(fake):
    """Default reference: rtol 1e-10, checked at 1e-9 and 1e-8; 'line' is off by 3 rtol."""
    wp = work_precision(fake, grid={"rtol": [1e-3]})
    ref = wp.reference
    assert ref.rtol == 1e-10 and ref.check_rtol == 1e-9
    assert sorted(ref.ladder) == [1e-9, 1e-8]
    amp = 2 * 0.995 + 1 + 3e-10
    assert ref.self_convergence["line"]["max_rel"] == pytest.approx(2.7e-9 / amp, rel=1e-5)
    assert ref.ladder[1e-8]["line"]["max_rel"] == pytest.approx(2.97e-8 / amp, rel=1e-5)
    assert wp.rows[1]["max_abs"] == pytest.approx(3e-3 - 3e-10, rel=1e-9)
    # the tightest fails: the next one is the reference, one decade looser its check
    wp = work_precision(fake, grid={"rtol": [1e-3]}, reference={"fail_rtol": 1e-10})
    assert wp.reference.rtol == 1e-9 and wp.reference.check_rtol == 1e-8
    assert "rtol 1e-10: SolverError" in wp.reference.description


@pytest.mark.parametrize("jobs", [1, 2])
def test_no_reference_stops_before_the_grid(fake, jobs):
    seen = []
    with pytest.raises(SolverError, match="no reference run of wp_fake_case succeeded"):
        work_precision(
            fake,
            grid={"rtol": [1e-3]},
            reference={"fail_below": 1e-7},
            jobs=jobs,
            progress=lambda rec: seen.append(rec["key"]),
        )
    if jobs == 1:  # in order: the three reference candidates, then it stops
        assert seen == [("ref", 1e-10), ("ref", 1e-9), ("ref", 1e-8)]


def test_reference_object_and_options(fake):
    t = np.linspace(0, 1, 11)
    ref = Reference(t=t, probes={"line": 2 * t + 1}, description="analytic")
    wp = work_precision(fake, grid={"rtol": [1e-3]}, reference=ref)
    assert wp.probes == ("line",) and any("square" in n for n in wp.notes)
    assert wp.rows[0]["max_abs"] == pytest.approx(3e-3)
    with pytest.raises(InputError, match="jobs"):
        work_precision(fake, grid={"rtol": [1e-3]}, reference=ref, jobs=0)
    with pytest.raises(InputError, match="unknown parameter"):
        work_precision(fake, grid={"rtl": [1e-3]}, reference=ref)
    assert expand_grid({"a": [1, 2], "b": "x"}) == [{"a": 1, "b": "x"}, {"a": 2, "b": "x"}]


def test_scheduler_without_dask_is_a_clear_error(fake, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    t = np.linspace(0, 1, 11)
    ref = Reference(t=t, probes={"line": 2 * t + 1}, description="analytic")
    with pytest.raises(FlexdaeError, match=r"pip install 'flexdae\[distributed\]'"):
        work_precision(fake, grid={"rtol": [1e-3]}, reference=ref, scheduler="tcp://x:1")


def _csv_without(path, column) -> list[list[str]]:
    with open(path) as fh:
        rows = list(csv.reader(fh))
    k = rows[0].index(column)
    return [r[:k] + r[k + 1 :] for r in rows]


def test_a_worker_killed_mid_grid_is_run_again_or_recorded_failed(fake, ref_csv, tmp_path):
    """jobs=2 (one process per point): the point at rtol 1e-4 ends its process on its first
    attempt and succeeds on the second; the one at 1e-6 always ends it and is recorded as
    failed after two attempts. The rows of the others are those of an in-process run."""
    one = work_precision(fake, grid=FAKE_GRID, reference=ref_csv)
    marker = tmp_path / "died"
    wp = work_precision(
        fake,
        base_params={"die_rtol": 1e-4, "die_marker": str(marker)},
        grid=FAKE_GRID,
        reference=ref_csv,
        jobs=2,
    )
    assert marker.exists()
    assert [r["status"] for r in wp.runs] == ["ok", "ok", "ok"]
    assert [r["attempts"] for r in wp.runs] == [1, 2, 1]
    assert "exit code 3" in wp.runs[1]["retry"]
    assert [r["max_abs"] for r in wp.rows] == [r["max_abs"] for r in one.rows]
    wp.write(tmp_path / "out")
    assert "Points run twice" in (tmp_path / "out" / "workprecision.md").read_text()

    always = work_precision(
        fake, base_params={"die_rtol": 1e-6}, grid=FAKE_GRID, reference=ref_csv, jobs=2
    )
    status = {r["point"]["rtol"]: (r["status"], r["attempts"]) for r in always.runs}
    assert status == {1e-2: ("ok", 1), 1e-4: ("ok", 1), 1e-6: ("failed", 2)}
    msg = always.failed()[0]["message"]
    assert "exit code 3" in msg and "retried once" in msg
    assert [r["max_abs"] for r in always.rows[:4]] == [r["max_abs"] for r in one.rows[:4]]
    always.to_csv(tmp_path / "always.csv")
    last = list(csv.DictReader((tmp_path / "always.csv").read_text().splitlines()))[-1]
    assert (last["status"], last["attempts"]) == ("failed", "2")
    assert "retried once" in last["message"]


def test_a_point_over_its_timeout_is_recorded(fake, ref_csv):
    """jobs=1 with a timeout: one point at a time in its own process; the hung one killed."""
    t0 = time.perf_counter()
    wp = work_precision(
        fake, base_params={"hang_rtol": 1e-4}, grid=FAKE_GRID, reference=ref_csv, timeout=1.5
    )
    assert time.perf_counter() - t0 < 15  # not the 60 s the point sleeps
    assert wp.executor == "1 local process"
    assert [r["status"] for r in wp.runs] == ["ok", "timeout", "ok"]
    assert "1.5 s limit" in wp.runs[1]["message"]
    assert wp.runs[2]["stats"]["wall_time"] == pytest.approx(0.6)  # -0.1 log10(1e-6)
    assert "## Failed points" in wp.report() and "1.5 s limit" in wp.report()


def test_dask_local_cluster_gives_the_same_rows(fake, ref_csv, tmp_path):
    """On a LocalCluster of 2 worker processes (the scheduler's own reruns off): the point
    at rtol 1e-4 kills its worker on the first attempt and is run again; the files are
    those of local processes doing the same, and the errors those of an in-process run."""
    import dask
    import distributed

    one = work_precision(fake, grid=FAKE_GRID, reference=ref_csv)
    local = work_precision(
        fake,
        base_params={"die_rtol": 1e-4, "die_marker": str(tmp_path / "local")},
        grid=FAKE_GRID,
        reference=ref_csv,
        jobs=2,
        out=tmp_path / "local_out",
    )
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster:
            wp = work_precision(
                fake,
                base_params={"die_rtol": 1e-4, "die_marker": str(tmp_path / "dask")},
                grid=FAKE_GRID,
                reference=ref_csv,
                scheduler=cluster.scheduler_address,
                out=tmp_path / "dask_out",
            )
    assert wp.executor == f"dask scheduler {cluster.scheduler_address}"
    assert [r["attempts"] for r in wp.runs] == [1, 2, 1]
    assert "died while running it" in wp.runs[1]["retry"]
    assert [r["max_abs"] for r in wp.rows] == [r["max_abs"] for r in one.rows]
    csv_dask = (tmp_path / "dask_out" / "workprecision.csv").read_text()
    assert csv_dask == (tmp_path / "local_out" / "workprecision.csv").read_text()
    # and the in-process file differs only in the attempts column
    in_process = tmp_path / "one.csv"
    one.to_csv(in_process)
    assert _csv_without(in_process, "attempts") == _csv_without(
        tmp_path / "dask_out" / "workprecision.csv", "attempts"
    )
    assert local.runs[1]["attempts"] == 2


def test_cli(fake, ref_csv, tmp_path, capsys):
    ap = argparse.ArgumentParser(prog="flexdae")
    add_workprecision_command(ap.add_subparsers(dest="command", required=True))
    args = ap.parse_args(
        [
            "workprecision",
            fake.__file__,
            "--rtol",
            "1e-2,1e-4",
            "--reference",
            str(ref_csv),
            "--out",
            str(tmp_path),
            "--set",
            "t_end=0.5",
        ]
    )
    args.func(args)
    text = capsys.readouterr().out
    assert "[2/2]" in text and "max_rel" in text and "wrote" in text
    assert (tmp_path / "workprecision.csv").exists() and (tmp_path / "workprecision.md").exists()
    bad = ap.parse_args(["workprecision", fake.__file__, "--coords", "1N"])
    with pytest.raises(InputError, match="no parameter 'coords'"):
        bad.func(bad)


def test_the_small_grid_figure_reads_at_a_glance(small):
    """The figure of a grid that spans less than a decade of time: log-log over
    whole decades, the reference's own error drawn at its self-convergence, and
    nothing a reader would stumble on (``plots.check_figure``)."""
    pytest.importorskip("matplotlib")
    from flexdae.studies import plots

    ref = small.reference
    fig = plots.draw_workprecision(
        small.rows,
        "mid_y_local",
        grid_keys=small.grid_keys,
        floors=ref.self_convergence,
        floor_rtol=ref.check_rtol,
        cutoff_hz=small.cutoff_hz,
    )
    assert plots.check_figure(fig) == []
    for ax in fig.axes:
        assert ax.get_xscale() == ax.get_yscale() == "log"
        lo, hi = ax.get_xlim()
        assert math.log10(hi / lo) >= 1 - 1e-9
    floor = [line for line in fig.axes[0].lines if line.get_label() == "reference's own error"]
    assert floor[0].get_ydata()[0] == ref.self_convergence["mid_y_local"]["max_rel"]
