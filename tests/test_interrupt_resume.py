"""Runs that are interrupted, killed or cannot write lose nothing and can be resumed.

Against files on disk, in subprocesses where signals are involved (issue 26):

- SIGINT / SIGTERM to a running ``flexdae run``: exit 130 / 143, one line on
  stderr, no traceback; probes.csv, results.h5 and run.json hold the outputs
  up to the last output reached, readable by ``Results``; those outputs are
  the uninterrupted run's, bit for bit (the output loop steps IDA exactly as
  one ``IDA.solve`` call does, and a signal only stops it);
- kill -9 mid-run: results.h5 opens, is marked incomplete and holds the
  outputs of its last flush, again the uninterrupted run's;
- a resumed run matches the uninterrupted one within the run's own error
  (against a run at rtol 100 x tighter), on the rigid, the modal (1N1C) and
  the geometrically exact Nodal slider-crank; ``flexdae run --resume``
  appends to the same files;
- an unwritable ``--out`` fails before anything is built;
- a sweep (stress, workprecision) resumed after an interrupt runs only the
  points it had not finished.

The subprocess runs use the paper's lumped Nodal slider-crank over 1 s
(about 10 s of integration), interrupted after about a second.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
import types
from pathlib import Path

import numpy as np
import pytest

import flexdae as fd
from flexdae.cases import slider_crank as sc
from flexdae.errors import OutputError
from flexdae.post.results import Status
from flexdae.solve import outputs
from tests.test_rigid_slider_crank import rigid_slider_crank

h5py = pytest.importorskip("h5py")

ROOT = Path(__file__).resolve().parent.parent
FLEXDAE = [str(Path(sys.executable).parent / "flexdae")]  # the console script
LONG_RUN = ["--set", "coords=Nodal", "--set", "t_end=1.0"]  # ~10 s of integration
DT_OUT = 1e-5  # s, the case's default output interval


def flexdae(*args, env=None) -> subprocess.Popen:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", **(env or {})}
    return subprocess.Popen(
        [*FLEXDAE, *args],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def record(out: Path) -> dict:
    try:
        return json.loads((out / "run.json").read_text())
    except (OSError, ValueError):
        return {}


def wait_for_outputs(proc, out: Path, rows: int = 1000, limit: float = 60.0) -> dict:
    """Wait until run.json reports ``rows`` outputs on disk (the run is integrating)."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < limit:
        info = record(out)
        if info.get("outputs", 0) >= rows:
            return info
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"no {rows} outputs in {out} after {limit} s: {proc.communicate()}")


def read_csv(path: Path):
    header = path.read_text().splitlines()[0].split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def assert_same_run(partial: fd.Results, t_last: float) -> None:
    """``partial`` holds the outputs of the uninterrupted run to ``t_last``: the same
    numbers bit for bit but on the last output interval (this run's stop time,
    t_end = t_last, clips IDA's last step; the interrupted run's was 1 s)."""
    full = sc.run(coords="Nodal", t_end=t_last)
    assert full.t.size == partial.t.size
    np.testing.assert_allclose(partial.t, full.t, rtol=0, atol=1e-15)
    same = partial.t < t_last - 2 * DT_OUT
    assert same.sum() > 1000
    np.testing.assert_array_equal(partial.q[same], full.q[same])
    np.testing.assert_array_equal(partial.lam[same], full.lam[same])


# -- signals to flexdae run -----------------------------------------------------------------
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_flexdae_run_and_its_files_hold_the_run_so_far(tmp_path, sig, code):
    out = tmp_path / "run"
    proc = flexdae("run", "cases/slider_crank.py", *LONG_RUN, "--out", str(out))
    wait_for_outputs(proc, out, rows=1)  # integrating: the first output is on disk
    time.sleep(1.0)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    assert stdout == ""
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    name = signal.Signals(sig).name
    assert lines[0].startswith(f"flexdae: interrupted by {name} at t = ")
    assert f"--resume {out}" in lines[0]

    res = fd.Results.load(out / "results.h5")
    info = record(out)
    assert res.status is Status.INTERRUPTED and f"interrupted by {name}" in res.message
    assert info["status"] == "interrupted" and info["complete"]
    assert info["t_reached"] == res.t[-1] and info["outputs"] == res.t.size
    assert 0.005 < res.t[-1] < 0.9  # stopped well before t_end = 1 s
    with h5py.File(out / "results.h5", "r") as h:
        assert h.attrs["complete"] and h.attrs["rows"] == res.t.size
    header, csv = read_csv(out / "probes.csv")
    probes = sc.probes(res)
    assert header == ["t", *probes] and csv.shape == (res.t.size, 1 + len(probes))
    np.testing.assert_array_equal(csv[:, 0], np.array([float(f"{t:.12g}") for t in res.t]))
    for j, p in enumerate(probes, 1):  # %.12g in the file
        np.testing.assert_allclose(csv[:, j], probes[p], rtol=1e-11, atol=1e-300, err_msg=p)
    assert_same_run(res, float(res.t[-1]))

    if sig != signal.SIGINT:
        return
    # --resume continues it into the same files, to a new t_end
    t_end = round(float(res.t[-1]) + 0.01, 5)
    again = flexdae("run", "cases/slider_crank.py", "--resume", str(out), "--set", f"t_end={t_end}")
    stdout, stderr = again.communicate(timeout=120)
    assert again.returncode == 0, stderr
    whole = fd.Results.load(out / "results.h5")
    assert whole.status is Status.REACHED_T_END and whole.t[-1] == t_end
    assert np.all(np.diff(whole.t) > 0)
    np.testing.assert_allclose(np.diff(whole.t), DT_OUT, rtol=1e-6)  # one grid, no gap
    np.testing.assert_array_equal(whole.q[: res.t.size], res.q)  # the first part kept
    info = record(out)
    assert [s["status"] for s in info["segments"]] == ["interrupted", "reached_t_end"]
    assert info["outputs"] == whole.t.size and read_csv(out / "probes.csv")[1].shape[0] == (
        whole.t.size
    )


def test_kill_9_leaves_a_file_with_the_outputs_to_its_last_flush(tmp_path):
    out = tmp_path / "run"
    proc = flexdae(
        "run", "cases/slider_crank.py", *LONG_RUN, "--out", str(out), "--flush-interval", "0.1"
    )
    wait_for_outputs(proc, out, rows=2000)  # some flushes done
    time.sleep(0.35)
    proc.kill()
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    res = fd.Results.load(out / "results.h5")
    assert res.status is Status.INTERRUPTED and "incomplete" in res.message
    with h5py.File(out / "results.h5", "r") as h:
        assert not h.attrs["complete"] and h.attrs["rows"] == res.t.size
    # run.json and probes.csv are written after each flush of results.h5
    info = record(out)
    _, csv = read_csv(out / "probes.csv")
    assert info["status"] == "running" and not info["complete"]
    assert 2000 <= info["outputs"] <= csv.shape[0] <= res.t.size
    np.testing.assert_allclose(csv[:, 0], res.t[: csv.shape[0]], rtol=1e-11)
    assert_same_run(res, float(res.t[-1]))


def test_a_second_ctrl_c_aborts_at_once_and_the_file_keeps_its_last_flush(tmp_path):
    """With a flush interval of 30 s only the first output is on disk when the signals
    come: the first asks the run to stop (its last outputs are then post-processed,
    ~1 s of work); the second aborts that."""
    out = tmp_path / "run"
    proc = flexdae(
        "run", "cases/slider_crank.py", *LONG_RUN, "--out", str(out), "--flush-interval", "30"
    )
    wait_for_outputs(proc, out, rows=1)
    time.sleep(1.5)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert len(stderr.strip().splitlines()) == 1 and "Traceback" not in stderr, stderr
    assert stderr.startswith("flexdae: aborted by a second SIGINT")
    res = fd.Results.load(out / "results.h5")
    assert res.status is Status.INTERRUPTED and res.t.size == 1  # the first flush only
    assert record(out)["status"] == "running"


# -- the same in the library -----------------------------------------------------------------
def _signal_at(t_signal: float, sig=signal.SIGINT):
    """A progress callback that sends ``sig`` to this process once t >= t_signal."""
    sent = []

    def progress(t):
        if t >= t_signal and not sent:
            sent.append(t)
            os.kill(os.getpid(), sig)

    return progress


@pytest.mark.parametrize("streamed", [False, True])
def test_simulate_returns_or_raises_the_partial_results_of_an_interrupt(streamed):
    model = sc.build(coords="1N1C")
    full = fd.simulate(model, 0.02, dt_out=1e-4)
    chunks = []
    kw = {"on_flush": chunks.append, "flush_outputs": 40} if streamed else {}
    res = fd.simulate(model, 0.02, dt_out=1e-4, throw=False, progress=_signal_at(0.005), **kw)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    assert res.status is Status.INTERRUPTED and "interrupted by SIGINT" in res.message
    assert 0.005 <= res.t[-1] < 0.0055  # stopped at the next step (steps ~2e-5 s)
    n = res.t.size
    np.testing.assert_array_equal(res.q, full.q[:n])  # the same steps, only cut short
    np.testing.assert_array_equal(res.lam, full.lam[:n])
    if streamed:
        np.testing.assert_array_equal(np.concatenate([c.t for c in chunks]), res.t)
    with pytest.raises(fd.RunInterrupted) as info:
        fd.simulate(model, 0.02, dt_out=1e-4, progress=_signal_at(0.005), **kw)
    err = info.value
    assert isinstance(err, KeyboardInterrupt) and err.signal == "SIGINT"
    assert err.t == res.t[-1] and err.results.status is Status.INTERRUPTED
    np.testing.assert_array_equal(err.results.q, res.q)
    assert "initial=err.results" in str(err)


@pytest.mark.parametrize("flush", [{"flush_outputs": 77}, {"flush_interval": 1e-3}])
def test_flushing_does_not_change_the_integration(flush):
    """Outputs handed on as the run goes (IDA.solve paused at a flush, then IDA.step
    with IDA as it was) are those of one IDA.solve over the grid, bit for bit."""
    model = sc.build(coords="1N1C")
    plain = fd.simulate(model, 0.02, dt_out=1e-5)
    chunks = []
    res = fd.simulate(model, 0.02, dt_out=1e-5, on_flush=chunks.append, **flush)
    assert res.stats["flushes"] > 3 and plain.stats["output_loop"] == "one IDA.solve"
    assert res.stats["steps"] == plain.stats["steps"]
    assert res.stats["accepted_steps"] == plain.stats["accepted_steps"]
    for k in ("t", "q", "v", "lam", "mu"):
        np.testing.assert_array_equal(getattr(res, k), getattr(plain, k), err_msg=k)
    np.testing.assert_array_equal(np.concatenate([c.q for c in chunks]), plain.q)


def test_simulate_in_a_thread_installs_no_handler():
    """Dask workers run simulate in threads, where Python refuses signal handlers."""
    model = sc.build(coords="1N1C")
    main = fd.simulate(model, 0.005, dt_out=1e-4)
    box = {}
    worker = threading.Thread(target=lambda: box.update(res=fd.simulate(model, 0.005, dt_out=1e-4)))
    worker.start()
    worker.join()
    np.testing.assert_array_equal(box["res"].q, main.q)


# -- resume -------------------------------------------------------------------------------
MODELS = {
    "rigid": (rigid_slider_crank, 0.05, 1e-4),
    "1N1C": (lambda: sc.build(coords="1N1C"), 0.05, 1e-5),
    "exact Nodal": (lambda: sc.build(coords="Nodal", beam_theory="exact"), 0.0125, 1e-5),
}


def _probes(res: fd.Results) -> dict:
    out = {
        "slider_x": res.coordinates("slider")["x"],
        "crank_torque": res.reaction_moment("drive", on="crank"),
    }
    if res.bodies["rod"].kind == "flexible":
        out["mid_y_local"] = res.deformation("rod")[:, 2, 1]
    return out


@pytest.mark.parametrize("name", list(MODELS))
def test_a_resumed_run_matches_the_uninterrupted_one_within_its_own_error(name, tmp_path):
    """The run stopped half-way and resumed (re-initialised consistently from its last
    output) against the run without a stop: their difference is within the run's own
    error, measured against the same run at rtol 1e-8 (measured ratios 0.05 to 0.8:
    the restart perturbs less than the integration itself)."""
    make, t_end, dt = MODELS[name]
    model = make()
    full = fd.simulate(model, t_end, dt_out=dt, rtol=1e-6)
    tight = fd.simulate(model, t_end, dt_out=dt, rtol=1e-8)
    half = float(full.t[(full.t.size - 1) // 2])
    path = tmp_path / "results.h5"
    first = fd.simulate(model, half, dt_out=dt, rtol=1e-6, save=path)
    rest = fd.simulate(model, t_end, rtol=1e-6, initial=path, save=path)  # dt_out: the file's
    assert rest.t[0] == half and rest.options["dt_out"] == dt
    both = fd.Results.load(path)
    assert both.status is Status.REACHED_T_END and both.t.size == full.t.size
    np.testing.assert_allclose(both.t, full.t, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(both.q[: first.t.size], first.q)
    joined = fd.Results.concatenate([first, rest])
    np.testing.assert_array_equal(joined.q, both.q)
    pf, pt, pb = _probes(full), _probes(tight), _probes(both)
    for p in pf:
        amplitude = np.abs(pt[p]).max()
        own = np.abs(pf[p] - pt[p]).max() / amplitude
        resumed = np.abs(pb[p] - pf[p]).max() / amplitude
        assert 0 < resumed <= own, (p, resumed, own)


def test_resume_refuses_results_of_another_model(tmp_path):
    res = fd.simulate(sc.build(coords="1N1C"), 0.002, dt_out=1e-4)
    with pytest.raises(fd.InputError, match="another model"):
        fd.simulate(sc.build(coords="1N"), 0.004, initial=res)
    with pytest.raises(fd.InputError, match="already reach"):
        fd.simulate(sc.build(coords="1N1C"), 0.002, initial=res)


# -- where the outputs go: checked before anything is integrated -----------------------------
def test_an_unwritable_out_fails_before_anything_is_built(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    t0 = time.perf_counter()
    base = flexdae("run", "cases/slider_crank.py", "--help")
    base.communicate(timeout=60)
    startup = time.perf_counter() - t0
    for out in (blocker / "out", Path("/proc/flexdae-out")):
        t0 = time.perf_counter()
        proc = flexdae("run", "cases/slider_crank.py", *LONG_RUN, "--out", str(out))
        _, stderr = proc.communicate(timeout=60)
        elapsed = time.perf_counter() - t0
        assert proc.returncode == 2 and "Traceback" not in stderr, stderr
        assert stderr.startswith(f"flexdae: error: --out {str(out)!r}: cannot create")
        # the bound; twice the start-up of the same command when the machine is
        # loaded (what it costs to fail before the case is even built)
        assert elapsed < max(2.0, 2 * startup), (elapsed, startup)


def test_simulate_checks_the_save_path_and_the_free_space_first(tmp_path, monkeypatch):
    from flexdae.dae.system import System

    model = sc.build(coords="1N1C")
    with pytest.raises(OutputError, match="does not exist"):
        fd.simulate(model, 0.01, save=tmp_path / "missing" / "results.h5")
    need = outputs.estimate(System(model), "ggl", 1001)  # 1001 outputs: the default dt_out
    monkeypatch.setattr(
        outputs.shutil, "disk_usage", lambda p: types.SimpleNamespace(total=0, used=0, free=1000)
    )
    path = tmp_path / "results.h5"
    with pytest.raises(OutputError, match="free") as info:
        fd.simulate(model, 0.01, save=path)
    assert str(path) in str(info.value) and outputs.size_text(need["results"]) in str(info.value)
    assert not path.exists()  # nothing written, nothing integrated


# -- memory ------------------------------------------------------------------------------
def test_the_memory_estimate_and_what_happens_above_the_limit(tmp_path):
    from flexdae.dae.system import System

    model = sc.build(coords="1N1C")
    full = fd.simulate(model, 0.01, dt_out=1e-5)
    held = sum(
        x.nbytes
        for x in (
            full.t,
            full.q,
            full.v,
            full.a,
            full.lam,
            full.mu,
            *full.drift.values(),
            *full.energy.values(),
            *(fm[k] for j in full.joints.values() for fm in j["bodies"].values() for k in fm),
        )
    )
    est = outputs.estimate(System(model), "ggl", full.t.size)
    assert est["results"] == held  # the estimate is what the results hold, exactly
    limit = held / 2
    with pytest.raises(fd.InputError) as info:
        fd.simulate(model, 0.01, dt_out=1e-5, memory_limit=limit)
    for part in (outputs.size_text(held), "dt_out", "save="):
        assert part in str(info.value)
    path = tmp_path / "results.h5"
    streamed = fd.simulate(model, 0.01, dt_out=1e-5, memory_limit=limit, save=path)
    assert not streamed.stats["outputs_held"] and streamed.t.size == 1
    assert streamed.t[-1] == full.t[-1]
    back = fd.Results.load(path)
    np.testing.assert_array_equal(back.q, full.q)
    np.testing.assert_array_equal(back.energy["kinetic"], full.energy["kinetic"])


# -- sweeps ---------------------------------------------------------------------------------
SLOW_CASE = textwrap.dedent(
    '''
    """Points that take 0.4 s each and log that they ran (sweep resume tests)."""
    import os
    import time

    import numpy as np

    import flexdae as fd
    from flexdae.scene import Parameter, resolve

    PARAMETERS = {
        "k": Parameter(0, "-", "point number"),
        "rtol": Parameter(1e-6, "-", "rtol"),
        "t_end": Parameter(0.05, "s", "end time"),
    }
    LOG = os.environ["SLOW_CASE_LOG"]
    STRESS_SWEEPS = {
        "size": 1.0,
        "base": {},
        "full": {"points": [(f"k{k}", {"k": k}) for k in range(8)]},
        "quick": {"points": [(f"k{k}", {"k": k}) for k in range(8)]},
    }

    class Res:
        success = True
        def __init__(self, t, rtol):
            import numpy as np
            self.t = t
            self.rtol = rtol
            self.stats = {"wall_time": 0.4, "steps": 1}
            self.drift = {"position": np.zeros(t.size), "velocity": np.zeros(t.size)}

    def build(**params):
        return fd.Model("nothing")

    def run(progress=None, **params):
        import numpy as np
        stress_point = params.pop("formulation", None) is not None
        p = resolve(PARAMETERS, params, "slow_case")
        time.sleep(0.4)
        with open(LOG, "a") as f:
            f.write(f"{p['k']} {p['rtol']}\\n")
        if stress_point:  # rejected, after its 0.4 s
            raise fd.InputError("nothing to integrate")
        return Res(np.linspace(0.0, p["t_end"], 501), p["rtol"])

    def probes(res):  # an "error" of rtol at 100 Hz, inside the low-pass band
        return {"line": res.t + res.rtol * np.sin(2 * np.pi * 100 * res.t)}
    '''
)


def _log(path: Path) -> list[str]:
    return path.read_text().split("\n")[:-1] if path.exists() else []


def _interrupt_and_resume(tmp_path, command: list[str], journal: str, total: int):
    """Run a sweep, SIGINT it after 3 points, resume it; returns the two logs and out."""
    case = tmp_path / "slow_case.py"
    case.write_text(SLOW_CASE)
    log = tmp_path / "points.log"
    out = tmp_path / "out"
    env = {"SLOW_CASE_LOG": str(log)}
    proc = flexdae(*command, str(case), "--out", str(out), env=env)
    t0 = time.perf_counter()
    while len(_log(out / journal)) < 3 and time.perf_counter() - t0 < 60:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    # the last line says it (the heat map of these points without data warns above it)
    assert "Traceback" not in stderr, stderr
    stderr = stderr.strip().splitlines()[-1]
    assert f"--resume {out}" in stderr
    done = len(_log(out / journal))
    assert 3 <= done < total
    first = _log(log)
    log.unlink()
    again = flexdae(*command, str(case), "--resume", str(out), env=env)
    _, stderr2 = again.communicate(timeout=120)
    assert again.returncode == 0, stderr2
    return first, _log(log), done, out, stderr


def test_a_stress_sweep_resumed_after_an_interrupt_runs_only_the_missing_points(tmp_path):
    first, second, done, out, stderr = _interrupt_and_resume(
        tmp_path, ["stress", "--formulation", "ggl", "--timeout", "30"], "stress.jsonl", 8
    )
    assert "interrupted by SIGINT after" in stderr
    rows = (out / "stress.csv").read_text().splitlines()
    assert len(rows) == 1 + 8
    ran = {line.split()[0] for line in second}
    assert len(second) == 8 - done and len(ran) == 8 - done  # each missing point once
    finished_first = {json.loads(x)["record"]["label"] for x in _log(out / "stress.jsonl")[:done]}
    assert ran.isdisjoint({label[1:] for label in finished_first})
    assert "resumed: " in (out / "stress.md").read_text()


def test_a_workprecision_study_resumed_after_an_interrupt_runs_only_the_missing_points(
    tmp_path,
):
    grid = ["--rtol", "1e-2,1e-3,1e-4,1e-5,1e-6,1e-7"]
    ref = tmp_path / "ref.csv"
    t = np.linspace(0.0, 0.05, 501)
    np.savetxt(ref, np.column_stack([t, t]), delimiter=",", header="t,line", comments="")
    first, second, done, out, stderr = _interrupt_and_resume(
        tmp_path, ["workprecision", *grid, "--reference", str(ref)], "workprecision.jsonl", 6
    )
    assert "interrupted by SIGINT after" in stderr
    assert len(second) == 6 - done
    assert {line.split()[1] for line in second}.isdisjoint(
        {line.split()[1] for line in first[:done]}
    )
    rows = (out / "workprecision.csv").read_text().splitlines()
    assert len(rows) == 1 + 6  # one probe, every point
    assert "resumed: " in (out / "workprecision.md").read_text()


def test_a_signal_whose_exception_python_dropped_is_raised_at_the_next_point(capsys):
    """A KeyboardInterrupt raised inside a finalizer is dropped by Python ("Exception
    ignored in ..."), as one raised inside an at-fork callback was in CI (the sweep
    then ran to its end); ``sweep_signals`` remembers the signal and
    ``raise_pending`` (the runner calls it after each point) raises it again."""
    import gc

    from flexdae.solve import interrupts

    class Finalizer:
        def __del__(self):
            signal.raise_signal(signal.SIGINT)

    with interrupts.sweep_signals():
        Finalizer()  # deleted at once: its __del__ raises, and Python drops it
        gc.collect()
        with pytest.raises(KeyboardInterrupt):
            interrupts.raise_pending()
        interrupts.raise_pending()  # raised once only
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert "Exception ignored" not in capsys.readouterr().err  # no report of the drop
