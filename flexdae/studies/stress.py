"""Stress sweeps: flexdae on stiff, fast, fine, long, tight and singular cases.

``stress(cases)`` runs each case over one-at-a-time sweeps of its parameters
(stiffness, speed, mesh, number of modes, end time, tolerance, near-singular
geometry, dead-centre starts), each point with both formulations, and
records for every point what actually happened:

- ``status``: ``ok`` (reached t_end, bounded, finite); ``solver-error`` (a
  clean ``SolverError`` during integration, with its partial results);
  ``rejected`` (a ``FlexdaeError`` before integration: bad input, singular
  initial configuration, ...); ``unbounded`` (reached t_end but a deflection
  exceeds ``BOUND`` x the body length or a value is not finite: a silent wrong
  answer); ``unclean`` (an exception that is not a ``FlexdaeError``: a bug);
  ``timeout`` (killed after ``timeout`` seconds of wall time); ``crashed`` (the
  worker process died without a record: a segfault or the OOM killer);
- the error type and message, wall time, IDA steps, the time reached, the
  maximum position and velocity constraint drift (``Results.drift``), the
  energy balance error (``flexdae.post.energy.energy_balance``, with its
  quadrature-error estimate at the output spacing) and the largest elastic
  deflection relative to the body length.

Every point runs in its own worker process (forked from this one, so the
compiled residual is shared), at most ``jobs`` at a time, or on a Dask
cluster (``scheduler=``), through ``flexdae.studies.runner`` as the
work-precision grid does: a point that exceeds the wall-time limit is killed
(on Dask: its worker restarted) and recorded as ``timeout``; a point whose
worker dies is run once more, then recorded as ``crashed``: one point never
loses the sweep.
``Stress.write(out)`` writes ``stress.csv``, ``stress.md`` (one table per
sweep, the reproduction command of every point that did not end cleanly)
and ``stress.png`` (a heat map per sweep: formulation x value, colour log10 of
the position drift / body length or of the energy error, failed points
lettered; ``flexdae.studies.plots``). The sweeps are the case's: a case module
declares them in ``STRESS_SWEEPS`` (``sweeps_of``). Nothing here prints;
``flexdae.cli.stress`` does.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexdae.errors import FlexdaeError, InputError, SolverError
from flexdae.solve import interrupts
from flexdae.solve.ida import EXACT_BOUND
from flexdae.solve.interrupts import SignalExit
from flexdae.studies import runner
from flexdae.studies.io import csv_value as _csv
from flexdae.studies.journal import Journal, SweepInterrupted, point_key
from flexdae.studies.loader import case_table, load_case

__all__ = [
    "BOUND",
    "STATUSES",
    "Point",
    "Stress",
    "points_for",
    "run_point",
    "run_points",
    "stress",
]

logger = logging.getLogger(__name__)

BOUND = 0.5  # a deflection above BOUND x body length is not a linear-elastic answer
# energy balance errors are trusted where |W_simpson - W_trapezoid| / scale is below
# this (slider-crank, Nodal and 16N1C at dt_out 1e-4: estimate ~8e-3, balance 1e-2
# and 0.11; the same runs at dt_out 2e-6: estimate ~3e-6, balance ~1e-6)
QUAD_RESOLVED = 1e-3
STATUSES = ("ok", "solver-error", "rejected", "unbounded", "unclean", "timeout", "crashed")
CLEAN = ("ok", "solver-error", "rejected")  # what flexdae may do with any input
FORMULATIONS = ("ggl", "index3")


@dataclass(frozen=True)
class Point:
    """One run of a sweep: ``case`` with ``base`` + ``overrides``, one formulation."""

    case: str
    sweep: str
    label: str
    formulation: str
    params: dict  # everything passed to the case's run()/build()

    @property
    def key(self) -> tuple:
        return (self.case, self.sweep, self.label, self.formulation)


def _case_module(case: str):
    """The case module named ``case`` (``flexdae.studies.loader.load_case``)."""
    try:
        return load_case(case, require=())
    except (InputError, ImportError) as e:
        raise InputError(f"stress: case {case!r} cannot be imported: {e}") from None


def sweeps_of(case: str) -> dict:
    """The stress sweeps of the case (its or its companion's ``STRESS_SWEEPS``).

    ``STRESS_SWEEPS = {"size": L, "base": {...}, "full": {sweep: [(label,
    overrides), ...]}, "quick": {...}}``: ``size`` [m] is the body length
    drifts and deflections are measured against, ``base`` the parameters of
    every point, ``full`` and ``quick`` the sweeps (each point runs with
    every formulation).
    """
    module = _case_module(case)
    spec = case_table(module, "STRESS_SWEEPS")
    if spec is None:
        raise InputError(
            f"stress: no sweeps for case {case!r}: neither {getattr(module, '__file__', module)} "
            "nor its companion <case>_sweeps.py declares STRESS_SWEEPS "
            "(cases/slider_crank_sweeps.py and cases/spin_up_beam_sweeps.py do)"
        )
    return spec


def _size(case: str) -> float:
    try:
        return float(sweeps_of(case).get("size", 1.0))
    except InputError:
        return 1.0


def points_for(
    case: str,
    *,
    quick: bool = False,
    sweeps=None,
    formulations=FORMULATIONS,
    base: dict | None = None,
) -> list[Point]:
    """The points of a case's sweeps (``sweeps_of(case)``), each with every formulation.

    Overrides of parameters the case does not declare are dropped (a case that
    has no ``crank_length`` skips that sweep's point), so a sweep table can
    run against an older case file.
    """
    spec = sweeps_of(case)
    module = _case_module(case)
    declared = set(getattr(module, "PARAMETERS", {}))
    table = spec["quick" if quick else "full"]
    names = list(table) if sweeps is None else list(sweeps)
    unknown = [s for s in names if s not in spec["full"] and s not in table]
    if unknown:
        raise InputError(
            f"stress: case {case!r} has no sweep {unknown[0]!r} (sweeps: {', '.join(spec['full'])})"
        )
    for f in formulations:
        if f not in FORMULATIONS:
            raise InputError(f"stress: formulation must be one of {FORMULATIONS}, got {f!r}")
    if base:
        from flexdae.scene import resolve

        resolve(module.PARAMETERS, base, case)  # unknown names and bad values raise here
    common = {**spec["base"], **(base or {})}
    out = []
    for sweep in names:
        for label, over in table.get(sweep, spec["full"].get(sweep, [])):
            params = {**common, **over}
            if any(k not in declared for k in params):
                logger.info(
                    "stress: %s %s %s skipped (parameters not declared)", case, sweep, label
                )
                continue
            for f in formulations:
                out.append(Point(case, sweep, label, f, {**params, "formulation": f}))
    return out


# -- one point (in a worker process) ----------------------------------------------------
def _as_float(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def _finite_max(x) -> float:
    x = np.asarray(x, float)
    return float(np.max(x)) if x.size else math.nan


def _measure(rec: dict, res, model, size: float) -> None:
    """Drift, energy balance and deflection of (partial) results into ``rec``."""
    from flexdae.post.energy import energy_balance

    rec["t_reached"] = float(res.t[-1]) if len(res.t) else math.nan
    rec["outputs"] = int(len(res.t))
    rec["steps"] = res.stats.get("steps", math.nan)
    rec["ida_time"] = res.stats.get("wall_time", math.nan)
    rec["drift_position"] = _finite_max(res.drift["position"])
    rec["drift_velocity"] = _finite_max(res.drift["velocity"])
    rec["finite"] = bool(
        np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.v)) and np.all(np.isfinite(res.lam))
    )
    defl = 0.0
    for name, b in res.bodies.items():
        if b.kind == "flexible" and b.Psi is not None and b.Psi.shape[1]:
            length = float(np.max(b.x0) - np.min(b.x0)) or size
            defl = max(defl, float(np.abs(res.deformation(name)).max()) / length)
    rec["deflection"] = defl
    if model is not None and len(res.t) >= 2:
        try:
            eb = energy_balance(res, model)
            rec["energy_error"] = eb["max_error"]
            rec["energy_quadrature"] = eb["quadrature_error"]
        except Exception as exc:  # noqa: BLE001 - a diagnostic, never the point's status
            rec["note"] = f"energy balance not computed: {type(exc).__name__}: {exc}"


def run_point(point: Point) -> dict:
    """Run one point in this process; a record (plain data) that never raises."""
    import resource

    size = _size(point.case)
    rec = {
        "case": point.case,
        "sweep": point.sweep,
        "label": point.label,
        "formulation": point.formulation,
        "params": dict(point.params),
        "status": "ok",
        "error_type": "",
        "message": "",
        "wall_time": math.nan,
        "ida_time": math.nan,
        "steps": math.nan,
        "outputs": 0,
        "t_end": _as_float(point.params.get("t_end")),
        "t_reached": math.nan,
        "drift_position": math.nan,
        "drift_velocity": math.nan,
        "drift_position_rel": math.nan,
        "energy_error": math.nan,
        "energy_quadrature": math.nan,
        "deflection": math.nan,
        "finite": None,
        "size": size,
        "note": "",
    }
    t0 = time.perf_counter()
    model = res = None
    try:
        module = _case_module(point.case)
        model = module.build(**point.params)
        res = module.run(**point.params)
        if not getattr(res, "success", False):
            raise SolverError(f"run returned success=False: {res.message}", results=res)
    except SolverError as exc:
        rec["status"] = "solver-error"
        rec["error_type"] = type(exc).__name__
        rec["message"] = str(exc)
        res = exc.results
        if res is None:
            rec["note"] = "SolverError without partial results"
    except FlexdaeError as exc:
        rec["status"] = "rejected"
        rec["error_type"] = type(exc).__name__
        rec["message"] = str(exc)
        res = None
    except Exception as exc:  # noqa: BLE001 - an unclean failure is what we look for
        rec["status"] = "unclean"
        rec["error_type"] = type(exc).__name__
        rec["message"] = f"{type(exc).__name__}: {exc}\n" + "".join(
            traceback.format_exception(exc)[-6:]
        )
        res = None
    rec["wall_time"] = time.perf_counter() - t0
    if res is not None:
        try:
            _measure(rec, res, model, size)
        except Exception as exc:  # noqa: BLE001
            rec["note"] = f"measuring failed: {type(exc).__name__}: {exc}"
    rec["drift_position_rel"] = rec["drift_position"] / size
    bound = _bound(model)
    if rec["status"] == "ok" and (rec["finite"] is False or not rec["deflection"] < bound):
        rec["status"] = "unbounded"
        rec["message"] = (
            f"reached t_end but max deflection / length = {rec['deflection']:.3g} "
            f"(bound {bound:g}) or non-finite values (finite: {rec['finite']})"
        )
    rec["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return rec


def _bound(model) -> float:
    """The deflection bound of a point: BOUND, or the solver's bound of exact beams
    (``solve.ida.EXACT_BOUND`` lengths: a geometrically exact rod may fold) when every
    flexible body is one."""
    flex = [b for b in getattr(model, "bodies", ()) if b.n_elastic]
    if flex and all(getattr(b, "beam_theory", "") == "exact" for b in flex):
        return EXACT_BOUND
    return BOUND


def _blank(point: Point, status: str, message: str, wall: float) -> dict:
    return {
        "case": point.case,
        "sweep": point.sweep,
        "label": point.label,
        "formulation": point.formulation,
        "params": dict(point.params),
        "status": status,
        "error_type": "",
        "message": message,
        "wall_time": wall,
        "t_end": _as_float(point.params.get("t_end")),
        "size": _size(point.case),
    }


_LOST_STATUS = {"timeout": "timeout", "crashed": "crashed", "raised": "unclean"}


def _lost(i, args, why, message, wall) -> dict:
    """The record of a point the runner lost (``runner.Runner.map``'s ``lost``)."""
    return _blank(args[0], _LOST_STATUS[why], message, wall)


def run_points(
    points: list[Point],
    *,
    jobs: int = 1,
    timeout: float = 300.0,
    scheduler=None,
    progress: Callable[[dict], None] | None = None,
    warm_up: bool = True,
    bar: bool = False,
) -> list[dict]:
    """Run ``points`` in worker processes, at most ``jobs`` at a time, or on Dask.

    Through ``flexdae.studies.runner``: each point gets ``timeout`` seconds
    of wall time, then it is recorded as ``timeout`` (a local process is
    killed; on Dask the point's worker is restarted). A point whose process
    or Dask worker dies is run once more, then recorded as ``crashed`` (the
    exit code or the worker in the message); ``attempts`` counts the runs.
    Records come back in the order of ``points``, the same whoever ran them.
    ``warm_up`` first runs each case briefly in this process, so that forked
    workers inherit the compiled residual (measured: 2.7 s of numba loading
    per fresh worker otherwise; Dask workers load it once each).
    """
    with _runner(jobs, scheduler, timeout) as run:
        return _run(points, run, progress=progress, warm_up=warm_up, bar=bar)


def _runner(jobs, scheduler, timeout) -> runner.Runner:
    if not (
        isinstance(timeout, int | float) and not isinstance(timeout, bool) and timeout > 0
    ) or not math.isfinite(timeout):
        raise InputError(f"stress: timeout must be a positive number of seconds, got {timeout!r}")
    # a timeout, so never in-process: each local point in its own process
    return runner.Runner(jobs=jobs, scheduler=scheduler, timeout=timeout, who="stress")


def _run(points, run: runner.Runner, *, progress, warm_up, bar, record=None) -> list[dict]:
    """Records of ``points`` in their order; ``record(i, rec)`` after each one finishes."""
    if warm_up and run.forks:
        _warm_up(sorted({p.case for p in points}))

    def finish(i, rec, done, total):
        if rec["retry"]:
            rec["note"] = "; ".join(
                n for n in (rec.get("note", ""), f"retried: {rec['retry']}") if n
            )
        if record is not None:
            record(i, rec)
        if progress is not None:
            progress({**rec, "done": done, "total": total})

    records = run.map(
        [(i, (p,)) for i, p in enumerate(points)],
        run_point,
        lost=_lost,
        finish=finish,
        bar=bar,
        desc="stress",
    )
    return [records[i] for i in range(len(points))]


def _warm_up(cases) -> None:
    """Compile the residual once here, so forked workers start warm."""
    for case in cases:
        try:
            module = _case_module(case)
            base = dict(sweeps_of(case)["base"])
            base["t_end"] = 10 * base["dt_out"]
            for f in FORMULATIONS:
                module.run(**{**base, "formulation": f})
        except Exception as exc:  # noqa: BLE001 - the sweep records the real failure
            logger.info("stress: warm-up of %s failed: %s", case, exc)


# -- the sweep ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Stress:
    """Records of a stress sweep (see the module docstring for the fields).

    Attributes
    ----------
    records : list of dict
        One per point.
    quick : bool
    jobs : int
    timeout : float
        Per-point wall-time limit [s].
    elapsed : float
        Wall-clock time of the sweep [s].
    notes : tuple of str
    executor : str
        What ran the points (``runner.Runner.where``).
    """

    records: list
    quick: bool
    jobs: int
    timeout: float
    elapsed: float
    notes: tuple = field(default_factory=tuple)
    executor: str = ""

    def by_status(self) -> dict:
        out = {s: 0 for s in STATUSES}
        for r in self.records:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out

    def unclean(self) -> list[dict]:
        """Points flexdae did not handle cleanly (anything but ok/solver-error/rejected)."""
        return [r for r in self.records if r["status"] not in CLEAN]

    def to_csv(self, path) -> Path:
        path = Path(path)
        cols = list(CSV_COLUMNS)
        with path.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
            w.writeheader()
            for r in self.records:
                row = {k: _csv(r.get(k)) for k in cols}
                row["params"] = json.dumps(r.get("params", {}), sort_keys=True)
                row["message"] = _first_line(r.get("message", ""))
                w.writerow(row)
        return path

    def report(self) -> str:
        return _report(self)

    def write(self, out, *, heatmap: bool = True) -> dict:
        """Write stress.csv, stress.md and (``heatmap``) stress.png; each file whole
        (written beside and renamed, so a reader never sees half of one)."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        csv_path, md = out / "stress.csv", out / "stress.md"
        tmp = out / ".stress.csv.tmp"
        self.to_csv(tmp)
        tmp.replace(csv_path)
        tmp = out / ".stress.md.tmp"
        tmp.write_text(self.report())
        tmp.replace(md)
        paths = {"csv": csv_path, "md": md, "png": None}
        if heatmap:
            from flexdae.studies.plots import write_heatmap

            paths["png"] = write_heatmap(self, out / "stress.png")
        return paths


CSV_COLUMNS = (
    "case",
    "sweep",
    "label",
    "formulation",
    "status",
    "error_type",
    "wall_time",
    "ida_time",
    "steps",
    "outputs",
    "t_end",
    "t_reached",
    "drift_position",
    "drift_position_rel",
    "drift_velocity",
    "energy_error",
    "energy_quadrature",
    "deflection",
    "finite",
    "rss_mb",
    "attempts",
    "params",
    "message",
    "note",
)


def _first_line(msg: str, n: int = 300) -> str:
    line = (msg or "").strip().splitlines()[0] if (msg or "").strip() else ""
    return line if len(line) <= n else line[: n - 3] + "..."


def stress(
    cases=("slider_crank",),
    *,
    quick: bool = False,
    sweeps=None,
    formulations=FORMULATIONS,
    jobs: int = 1,
    timeout: float | None = None,
    scheduler=None,
    base: dict | None = None,
    progress: Callable[[dict], None] | None = None,
    bar: bool = False,
    out=None,
    resume: bool = False,
) -> Stress:
    """Run the stress sweeps of ``cases``.

    Parameters
    ----------
    cases : sequence of str
        Case names (``"slider_crank"``, ``"spin_up_beam"``: modules of the
        repository's ``cases/``, or importable modules) whose module declares
        ``STRESS_SWEEPS`` (``sweeps_of``); a case that cannot be imported is
        skipped with a note.
    quick : bool
        A handful of points per sweep, short runs (CI: about a minute on 2 cores).
    sweeps : sequence of str, optional
        Only these sweeps (names as in ``sweeps_of(case)["full"]``).
    formulations : sequence of str
    jobs : int
        Worker processes run at the same time.
    timeout : float, optional
        Per-point wall-time limit [s]; default 60 (quick) or 300.
    scheduler : str or distributed.Client, optional
        Run the points on a Dask cluster instead of local processes (``jobs``
        is then ignored; ``run_points`` says what a timeout does there).
    base : dict, optional
        Parameters of every point (the sweeps override them).
    progress : callable(record), optional
        Called after each point with its record plus ``done`` and ``total``.
    bar : bool
        A tqdm progress bar of the points on stderr (tqdm installed, a terminal).
    out : path, optional
        Write the outputs (``Stress.write``) here, and each point as it finishes:
        ``stress.jsonl`` (``studies.journal``) and stress.csv and stress.md of the
        points so far. On SIGINT or SIGTERM the points running are stopped, the files
        of the finished ones written, and ``SweepInterrupted`` raised.
    resume : bool
        With ``out``: run only the points its ``stress.jsonl`` does not hold.
    """
    if resume and out is None:
        raise InputError("stress: resume needs out (the folder of the study to resume)")
    if isinstance(cases, str):
        cases = [cases]
    timeout = (60.0 if quick else 300.0) if timeout is None else timeout
    t0 = time.perf_counter()
    points, notes = [], []
    tables = {}  # case -> its STRESS_SWEEPS; a case that cannot be imported is skipped
    for case in cases:
        try:
            tables[case] = sweeps_of(case)
        except InputError as exc:
            if "cannot be imported" not in str(exc):
                raise
            notes.append(f"{case}: skipped ({exc})")
    if sweeps is not None:
        known = {s for spec in tables.values() for s in spec["full"]}
        missing = [s for s in sweeps if s not in known]
        if missing:
            raise InputError(
                f"stress: no case has a sweep {missing[0]!r} (sweeps: {', '.join(sorted(known))})"
            )
    for case, spec in tables.items():
        mine = sweeps
        if sweeps is not None:
            mine = [s for s in sweeps if s in spec["full"]]
            if not mine:
                notes.append(f"{case}: has none of the sweeps {', '.join(sweeps)}")
                continue
        points += points_for(case, quick=quick, sweeps=mine, formulations=formulations, base=base)
    journal = None if out is None else Journal(Path(out) / JOURNAL, resume=resume, what="stress")
    keys = [point_key("stress", *p.key, p.params) for p in points]
    done = (
        {}
        if journal is None
        else {i: journal.done[k] for i, k in enumerate(keys) if k in journal.done}
    )
    if done:
        notes.append(f"resumed: {len(done)} of {len(points)} points from an earlier run")
    todo = [i for i in range(len(points)) if i not in done]
    where = "in-process"

    def partial(extra=()):
        recs = [done[i] for i in range(len(points)) if i in done]
        return Stress(recs, quick, jobs, timeout, time.perf_counter() - t0, (*notes, *extra), where)

    def record(j, rec):
        i = todo[j]
        done[i] = rec
        if journal is not None:
            journal.add(keys[i], rec)
            partial().write(out, heatmap=False)

    try:
        with interrupts.sweep_signals(), _runner(jobs, scheduler, timeout) as run:
            where = run.where
            _run(
                [points[i] for i in todo],
                run,
                progress=progress,
                warm_up=True,
                bar=bar,
                record=record,
            )
    except (KeyboardInterrupt, SignalExit) as exc:
        signum = interrupt_signal(exc)
        if out is None:
            raise
        what = (
            f"interrupted by {signal_name(signum)} after {len(done)} of {len(points)} points; "
            f"resume with flexdae stress --resume {out}"
        )
        partial((what,)).write(out)
        raise SweepInterrupted(
            f"stress {what} (wrote {Path(out) / 'stress.csv'}, stress.md)", signum
        ) from None
    st = partial()
    if out is not None:
        st.write(out)
    return st


JOURNAL = "stress.jsonl"  # the finished points in ``out`` (studies.journal)


def interrupt_signal(exc: BaseException) -> int:
    """The signal behind an interrupt: SIGTERM for a SignalExit, else SIGINT."""
    import signal

    return getattr(exc, "signum", signal.SIGINT)


def signal_name(signum: int) -> str:
    import signal

    return signal.Signals(signum).name


# -- report ----------------------------------------------------------------------------------
def reproduction(rec: dict) -> str:
    """The ``flexdae run`` command line of a point."""
    try:
        module = _case_module(rec["case"])
    except InputError:
        module = None
    if module is None:
        path = rec["case"]
    elif module.__name__.startswith("flexdae.cases."):  # an installed case, by name
        path = module.__name__.rpartition(".")[2].replace("_", "-")
    else:
        path = getattr(module, "__file__", None) or module.__name__
    sets = " ".join(f"--set {k}={_fmt_param(v)}" for k, v in sorted(rec["params"].items()))
    return f"flexdae run {path} {sets}"


def _fmt_param(v) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _g(x, spec=".2g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, float | int | np.floating | np.integer):
        return format(float(x), spec)
    return str(x)


def _report(st: Stress) -> str:
    counts = st.by_status()
    lines = [
        "# flexdae stress sweeps",
        "",
        f"{len(st.records)} points ({'quick' if st.quick else 'full'}) by "
        f"{st.executor or f'{st.jobs} worker(s)'}, per-point limit {st.timeout:g} s, "
        f"{st.elapsed:.1f} s in all.",
        "",
        "Status counts: " + ", ".join(f"{k} {v}" for k, v in counts.items() if v) + ".",
        "",
        "Statuses: ok (reached t_end, deflection below "
        f"{BOUND} x body length, {EXACT_BOUND:g} for geometrically exact rods, finite); "
        "solver-error (clean SolverError with partial "
        "results); rejected (a FlexdaeError before integration); unbounded (reached t_end "
        "with an unbounded or non-finite answer); unclean (not a FlexdaeError); timeout; "
        "crashed (its worker died twice: a point whose worker dies is run once more). "
        "Drift: max |Phi| / body length and max |Phi_q v + Phi_t| [m/s]; energy: "
        "max |E - E(0) - W| / max(T + U) with its quadrature estimate (Simpson vs "
        "trapezoid at the output spacing) in brackets, * where that estimate exceeds "
        f"{QUAD_RESOLVED:g}: the output spacing does not resolve the power (the highest "
        "modes), so the balance error says nothing about the integrator there (rerun the point "
        "with a smaller dt_out); deflection: max / body length.",
        "",
    ]
    for note in st.notes:
        lines += [f"Note: {note}", ""]
    by = {}
    for r in st.records:
        by.setdefault((r["case"], r["sweep"]), []).append(r)
    for (case, sweep), recs in by.items():
        lines += [
            f"## {case}: {sweep}",
            "",
            "| point | form. | status | wall [s] | steps | t reached [s] | drift pos / L "
            "| drift vel [m/s] | energy (quad.) | defl. / L | message |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in recs:
            msg = _first_line(r.get("message", ""), 120).replace("|", "/")
            lines.append(
                f"| {r['label']} | {r['formulation']} | {r['status']} | {_g(r.get('wall_time'))} "
                f"| {_g(r.get('steps'), '.0f')} | {_g(r.get('t_reached'), '.4g')} "
                f"| {_g(r.get('drift_position_rel'))} | {_g(r.get('drift_velocity'))} "
                f"| {_g(r.get('energy_error'))} ({_g(r.get('energy_quadrature'))})"
                f"{'*' if _as_float(r.get('energy_quadrature')) > QUAD_RESOLVED else ''} "
                f"| {_g(r.get('deflection'))} | {msg} |"
            )
        lines.append("")
    bad = st.unclean()
    lines += ["## Points that did not end cleanly", ""]
    if not bad:
        lines += ["None: every point ended ok, with a SolverError or was rejected.", ""]
    for r in bad:
        lines += [
            f"- {r['case']} {r['sweep']} {r['label']} {r['formulation']}: **{r['status']}** "
            f"{_first_line(r.get('message', ''), 200)}",
            f"  `{reproduction(r)}`",
        ]
    lines.append("")
    return "\n".join(lines)
