"""The one runner of the studies (flexdae.studies.runner): here, local processes, Dask.

Fake points (module-level, so that Dask workers unpickle them by reference)
stand for simulations: each appends its process id to a log file, one line
per attempt, so a test reads how often and where a point ran; then it
returns a known record, dies (``os._exit``, the way a segfault or the OOM
killer ends a worker), hangs or raises. Every backend must give the same
records: a point whose worker dies once is run again and succeeds, one
whose worker always dies is run exactly twice and recorded as crashed, one
over its timeout is recorded as timed out while the others finish.

The Dask cluster is a LocalCluster of 2 single-threaded worker processes
under nannies (so that a dead worker comes back), with the scheduler's own
reruns off (``allowed-failures`` 0): the runner's retry is the only one.
"""

from __future__ import annotations

import csv
import io
import logging
import os
import sys
import textwrap
import time

import dask
import distributed
import pytest

from flexdae.cli import main as cli_main
from flexdae.studies import runner
from flexdae.studies.runner import Runner
from flexdae.studies.stress import points_for, run_points
from tests.fake_cases import MISBEHAVING_CASE


def point(mode: str, value: int, log: str) -> dict:
    """A fake study point: log this attempt, then do ``mode``."""
    with open(log, "a") as fh:
        fh.write(f"{os.getpid()}\n")
    with open(log) as fh:
        attempt = len(fh.read().split())
    if mode == "die_once" and attempt == 1:
        os._exit(9)
    if mode == "die":
        os._exit(7)
    if mode == "hang":
        time.sleep(60)
    if mode == "raise":
        raise ValueError(f"a bug at value {value}")
    return {"status": "ok", "value": value**2, "pid": os.getpid()}


def lost(key, args, why, message, wall) -> dict:
    return {"status": why, "message": message, "wall": wall, "mode": args[0]}


def pids(log) -> list[int]:
    return [int(x) for x in open(log).read().split()] if os.path.exists(log) else []


def tasks_for(tmp_path, modes) -> list:
    return [(i, (m, i, str(tmp_path / f"{i}.log"))) for i, m in enumerate(modes)]


@pytest.fixture(scope="module")
def client():
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster:
            with distributed.Client(cluster) as c:
                yield c


@pytest.fixture(params=["processes", "dask"])
def backend(request):
    """``(name, Runner factory)``: 2 local processes, or the Dask cluster."""
    if request.param == "processes":
        return "processes", lambda timeout=30.0: Runner(jobs=2, timeout=timeout)
    c = request.getfixturevalue("client")
    c.wait_for_workers(2, timeout=30)  # after a test that restarted one
    return "dask", lambda timeout=30.0: Runner(scheduler=c, timeout=timeout)


DIED = {"processes": "exit code {}", "dask": "died while running it"}


def test_in_process_runs_in_order_and_records_a_raise(tmp_path):
    tasks = tasks_for(tmp_path, ["ok", "raise", "ok"])
    seen = []
    with Runner() as run:
        assert run.where == "in-process"
        recs = run.map(tasks, point, lost=lost, finish=lambda k, r, d, n: seen.append((k, d, n)))
    assert seen == [(0, 1, 3), (1, 2, 3), (2, 3, 3)]
    assert recs[0]["value"] == 0 and recs[2]["value"] == 4
    assert recs[0]["pid"] == os.getpid()  # here, not in a worker
    assert recs[1]["status"] == "raised" and recs[1]["attempts"] == 1
    assert recs[1]["message"].startswith("ValueError: a bug at value 1")


def test_where_the_points_run():
    assert Runner(jobs=3).where == "3 local processes"
    assert Runner(timeout=5).where == "1 local process"  # a timeout needs a process to kill
    with pytest.raises(runner.InputError, match="jobs must be an integer"):
        Runner(jobs=0, who="stress")
    with pytest.raises(runner.InputError, match="timeout must be a positive"):
        Runner(timeout=-1)


def test_a_worker_killed_mid_grid_is_run_once_more(backend, tmp_path):
    tasks = tasks_for(tmp_path, ["ok", "die_once", "ok", "ok"])
    name, make = backend
    with make() as run:
        recs = run.map(tasks, point, lost=lost)
    assert [recs[i]["status"] for i in range(4)] == ["ok"] * 4
    assert [recs[i]["value"] for i in range(4)] == [0, 1, 4, 9]
    first, second = pids(tmp_path / "1.log")  # exactly two attempts
    assert first != second and recs[1]["pid"] == second  # the second process sent it
    assert recs[1]["attempts"] == 2
    assert DIED[name].format(9) in recs[1]["retry"]
    for i in (0, 2, 3):
        assert recs[i]["attempts"] == 1 and recs[i]["retry"] == ""
        assert len(pids(tmp_path / f"{i}.log")) == 1


def test_a_point_whose_worker_always_dies_is_recorded_crashed(backend, tmp_path):
    tasks = tasks_for(tmp_path, ["ok", "die", "ok"])
    name, make = backend
    with make() as run:
        recs = run.map(tasks, point, lost=lost)
    bad = recs[1]
    assert bad["status"] == "crashed" and bad["mode"] == "die" and bad["attempts"] == 2
    assert "retried once" in bad["message"]
    assert DIED[name].format(7) in bad["message"]
    assert len(pids(tmp_path / "1.log")) == 2  # the retry-once rule: not three times
    assert (recs[0]["value"], recs[2]["value"]) == (0, 4)


def test_a_point_over_its_timeout_is_recorded_and_the_others_finish(backend, tmp_path):
    tasks = tasks_for(tmp_path, ["hang", "ok", "ok", "ok"])
    name, make = backend
    t0 = time.perf_counter()
    with make(timeout=1.5) as run:
        recs = run.map(tasks, point, lost=lost)
    wall = time.perf_counter() - t0
    hung = recs[0]
    assert hung["status"] == "timeout" and hung["attempts"] == 1
    assert 1.5 <= hung["wall"] < 6 and "1.5 s limit" in hung["message"]
    if name == "processes":
        assert hung["message"].startswith("killed")
    else:  # Dask cannot stop the task: its worker process was ended, which does
        assert "was ended (its nanny starts a new one)" in hung["message"]
    assert [recs[i]["value"] for i in (1, 2, 3)] == [1, 4, 9]
    assert len(pids(tmp_path / "0.log")) == 1  # a timeout is not retried
    assert wall < 20  # not the 60 s the point would hang


def test_a_restarted_dask_worker_takes_points_again(client, tmp_path):
    """After the timeout test restarted a worker, the cluster has two again and both work."""
    client.wait_for_workers(2, timeout=30)
    with Runner(scheduler=client) as run:
        recs = run.map(tasks_for(tmp_path, ["ok"] * 6), point, lost=lost)
    assert [recs[i]["value"] for i in range(6)] == [i * i for i in range(6)]
    workers = client.run(os.getpid)
    assert {r["pid"] for r in recs.values()} <= set(workers.values())


def test_abort_stops_the_grid(tmp_path):
    tasks = tasks_for(tmp_path, ["ok"] * 5)

    def abort(records):
        return RuntimeError("enough") if len(records) == 2 else None

    with pytest.raises(RuntimeError, match="enough"):
        Runner(jobs=1, timeout=30).map(tasks, point, lost=lost, abort=abort)
    assert [len(pids(tmp_path / f"{i}.log")) for i in range(5)] == [1, 1, 0, 0, 0]


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_counts_the_points(tmp_path, monkeypatch):
    pytest.importorskip("tqdm")  # the `progress` extra; the fallback is tested below
    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    Runner().map(tasks_for(tmp_path, ["ok", "raise", "ok"]), point, lost=lost, bar=True, desc="g")
    text = err.getvalue()
    assert "g: 100%" in text and "3/3" in text and "ok 2, raised 1" in text


def test_without_tqdm_the_callback_and_plain_lines_remain(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm -> ImportError
    Runner().map(
        tasks_for(tmp_path, ["ok", "ok"]),
        point,
        lost=lost,
        bar=True,
        finish=lambda k, r, d, n: runner.echo(f"[{d}/{n}] {k}: {r['value']}"),
    )
    captured = capsys.readouterr()
    assert captured.out.splitlines() == ["[1/2] 0: 0", "[2/2] 1: 1"]
    assert captured.err == ""  # no bar


def test_dask_warns_when_the_scheduler_reruns_tasks_itself(caplog):
    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 3}),
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
    ):
        with caplog.at_level(logging.WARNING, logger="flexdae.studies.runner"):
            with Runner(scheduler=cluster.scheduler_address) as run:
                assert run.where == f"dask scheduler {cluster.scheduler_address}"
    assert "up to 3 times" in caplog.text and "ALLOWED_FAILURES=0" in caplog.text


# -- the stress sweep through the same runner -------------------------------------------------
def test_stress_on_dask_records_what_local_processes_record(client, tmp_path, capsys):
    """``flexdae stress CASE --scheduler ADDRESS`` records what local processes record
    (``run_points`` with ``jobs=2``): the hung point timed out (on Dask: its worker
    ended), the crashing one run twice and then crashed, the raw exception unclean,
    the SolverError and the InputError clean."""
    case = tmp_path / "stress_dask_case.py"
    case.write_text(textwrap.dedent(MISBEHAVING_CASE))
    client.wait_for_workers(2, timeout=30)
    pts = points_for(str(case), quick=True, formulations=("ggl",))
    local = run_points(pts, jobs=2, timeout=2.0)
    out = tmp_path / "dask"
    argv = ["stress", str(case), "--quick", "--formulation", "ggl", "--timeout", "2"]
    assert cli_main([*argv, "--out", str(out), "--scheduler", client.scheduler.address]) == 0
    assert f"by dask scheduler {client.scheduler.address}" in capsys.readouterr().out
    with (out / "stress.csv").open() as fh:
        on_dask = list(csv.DictReader(fh))
    want = {
        "hang": ("timeout", 1),
        "crash": ("crashed", 2),
        "raw": ("unclean", 1),
        "flexdae": ("solver-error", 1),
        "ok": ("rejected", 1),
    }
    assert {r["label"]: (r["status"], r["attempts"]) for r in local} == want
    assert {r["label"]: (r["status"], int(r["attempts"])) for r in on_dask} == want
    for rows in (local, on_dask):
        by = {r["label"]: r for r in rows}
        assert by["raw"]["message"].startswith("ValueError: a raw error from inside the model")
        assert by["flexdae"]["error_type"] == "SolverError"
        assert by["ok"]["error_type"] == "InputError"
        assert "2 s limit" in by["hang"]["message"]
        assert "retried once" in by["crash"]["message"]
    assert "exit code 3" in local[1]["message"]
    assert "died while running it" in on_dask[1]["message"]
    assert "was ended" in on_dask[0]["message"]
    md = (out / "stress.md").read_text()
    assert f"by dask scheduler {client.scheduler.address}" in md
