"""Running the grid's points: one point in a worker, a list of them on a runner, warm-up.

A point's record (``_run_point``) is picklable and the same whoever ran it:
in this process, a local process or a Dask worker (``flexdae.studies.runner``);
``_gather`` skips the points a journal holds (``flexdae.studies.journal``).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from flexdae.errors import SolverError
from flexdae.studies.grid import config_label
from flexdae.studies.journal import arrays, point_key
from flexdae.studies.loader import import_case

logger = logging.getLogger(__name__)


_STAT_KEYS = ("steps", "residual_calls", "jacobian_calls")


def _run_point(case_name: str, case_file: str | None, params: dict, repeat: int) -> dict:
    """Run one grid point ``repeat`` times; picklable record, never raises.

    Probes and drift come from the first repeat; the times of all repeats
    are kept (``wall_times``) and their medians reported.
    """
    rec = {"params": params, "status": "ok", "message": "", "t": None, "probes": None}
    walls, builds, posts = [], [], []
    try:
        module = import_case(case_name, case_file)
        for k in range(repeat):
            res = module.run(**params)
            if not getattr(res, "success", True):
                raise SolverError(f"run returned success=False: {res.message}", results=res)
            walls.append(float(res.stats.get("wall_time", math.nan)))
            builds.append(float(res.stats.get("build_time", math.nan)))
            posts.append(float(res.stats.get("post_time", math.nan)))
            if k == 0:
                first = res
                rec["t"] = np.asarray(res.t, float)
                rec["probes"] = {n: np.asarray(v, float) for n, v in module.probes(res).items()}
    except Exception as exc:  # noqa: BLE001 - a failed point is data, not a crash
        rec["status"] = "failed"
        rec["message"] = f"{type(exc).__name__}: {exc}"
        partial = getattr(exc, "results", None)
        rec["t"] = rec["probes"] = None
        if not walls and isinstance(getattr(partial, "stats", None), dict):
            first = partial
            walls.append(float(partial.stats.get("wall_time", math.nan)))
            builds.append(float(partial.stats.get("build_time", math.nan)))
            posts.append(float(partial.stats.get("post_time", math.nan)))
        elif not walls:
            first = None
    stats = {k: math.nan for k in _STAT_KEYS}
    if walls:
        stats.update({k: first.stats.get(k, math.nan) for k in _STAT_KEYS})
        stats["n_states"] = first.stats.get("n_states", math.nan)
        stats["wall_times"] = walls
        stats["wall_time"] = float(np.median(walls))
        stats["build_time"] = float(np.median(builds))
        stats["post_time"] = float(np.median(posts))
        drift = getattr(first, "drift", {}) or {}
        for kind in ("position", "velocity"):
            d = drift.get(kind)
            stats[f"drift_{kind}"] = float(np.max(d)) if d is not None and len(d) else math.nan
    rec["stats"] = stats
    return rec


def _lost(key, args, why, message, wall) -> dict:
    """The record of a point the runner lost: ``timeout``, else ``failed`` with the message."""
    return {
        "params": args[2],
        "status": "timeout" if why == "timeout" else "failed",
        "message": message,
        "t": None,
        "probes": None,
        "stats": {k: math.nan for k in _STAT_KEYS},
    }


JOURNAL = "workprecision.jsonl"  # the finished points in ``out`` (studies.journal)


def _journal_key(key, params, repeat) -> str:
    """A point by what defines it: reference or grid point, its parameters, repeats."""
    return point_key("workprecision", key[0], params, repeat)


def _in(journal, task) -> bool:
    key, params, repeat = task
    return _journal_key(key, params, repeat) in journal.done


def _gather(tasks, case_name, case_file, run, progress, abort=None, bar=False, journal=None):
    """Run ``tasks`` (list of (key, params, repeat)) on ``run`` (a ``runner.Runner``).

    Records by key; a point that times out, whose worker dies twice or that
    raises becomes a record with status "timeout" or "failed".
    ``abort(records)`` is asked after each point (``runner.Runner.map``).
    With a ``journal`` (``studies.journal.Journal``) the points it holds are not
    run again and each point that finishes is added to it.
    """
    have = {}
    if journal is not None:
        for key, params, repeat in tasks:
            rec = journal.done.get(_journal_key(key, params, repeat))
            if rec is not None:
                have[key] = arrays(rec, "t", "probes")
    todo = [task for task in tasks if task[0] not in have]
    jkeys = {key: _journal_key(key, params, repeat) for key, params, repeat in todo}

    def finish(key, rec, done, n):
        if journal is not None:
            journal.add(jkeys[key], rec)
        if progress is not None:
            progress({"key": key, "done": done, "total": n, **rec})

    if have and abort is not None:
        stop = abort(have)
        if stop is not None:
            raise stop
    calls = [(key, (case_name, case_file, params, repeat)) for key, params, repeat in todo]
    records = run.map(
        calls,
        _run_point,
        lost=_lost,
        finish=finish,
        abort=None if abort is None else (lambda recs: abort({**have, **recs})),
        bar=bar,
        desc=f"work precision {case_name}",
    )
    return {**have, **records}


def _warm_up(module, tasks) -> None:
    """Run each configuration of ``tasks`` briefly here, so that forked workers start warm.

    Each process forked for a point otherwise loads the compiled residual
    again (the quick slider-crank grid with ``jobs=2``: 19.9 s without,
    measured 2026-12-18). Needs ``t_end`` and ``dt_out`` parameters (10
    output steps are run); a case without them is not warmed up.
    """
    seen = set()
    for _key, params, _repeat in tasks:
        if "t_end" not in params or "dt_out" not in params:
            return
        config = config_label(params)
        if config in seen:
            continue
        seen.add(config)
        try:
            module.run(**{**params, "t_end": 10 * params["dt_out"]})
        except Exception as exc:  # noqa: BLE001 - the grid records the real failure
            logger.info("work_precision: warm-up of %s failed: %s", config, exc)
