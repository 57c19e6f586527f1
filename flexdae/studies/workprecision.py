"""Work-precision study: error against cost over a grid of runs of one case.

``work_precision(case)`` runs a case (a module with ``PARAMETERS``, ``run`` and
``probes``, as ``flexdae run`` takes) over a grid of parameter values -- for
the slider-crank: formulation x coordinate set x rtol -- compares every
probe of every run with a reference, and returns a ``WorkPrecision``: one row
per run and probe with the errors (max and RMS, absolute and relative to the
reference's amplitude, raw and after a zero-phase low-pass filter), the cost
(IDA wall time, median of ``repeat`` repeats; build and post-processing
separately; steps, residual and Jacobian calls) and the constraint drift.
``WorkPrecision.write(out)`` writes ``workprecision.csv``, one log-log
error-vs-wall-time PNG per probe and ``workprecision.md`` (Pareto fronts,
the reference and its self-convergence, discretisation vs time-integration
error).

The reference is, by default, a run of the same scene at rtol 1e-10 (or the
tightest of 1e-10, 1e-9, 1e-8 that succeeds) on a finer discretisation
named by the case module's ``WORKPRECISION`` dict (``case_defaults``),
repeated one decade looser to show its own convergence; or a CSV file
with columns ``t`` and probe names (``probes.csv`` from ``flexdae run`` is
one), linearly interpolated onto each run's output times.

Error split: each configuration (a grid point without its rtol) is also
compared with its own tightest-tolerance run (the time-integration error),
and that run with the reference (the discretisation error).

Grid points run in-process (``jobs=1``), in local processes (``jobs=N``, or
any per-point ``timeout``) or on a Dask distributed cluster
(``scheduler=ADDRESS``; dask is imported only then), all through
``flexdae.studies.runner``: a point that raises is recorded as failed with
its message, one over its ``timeout`` as "timeout", one whose worker dies is
run once more and then recorded as failed; the records, and so the files,
are the same whoever ran them. Figures: ``flexdae.studies.plots``. Nothing
here prints; the CLI (``flexdae.cli.workprecision``) does.
"""

from __future__ import annotations

import csv
import logging
import math
import signal
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexdae.errors import InputError, SolverError
from flexdae.solve import interrupts
from flexdae.solve.interrupts import SignalExit
from flexdae.studies import runner
from flexdae.studies.compare import ERROR_KEYS, errors, lowpass, lowpass_edge
from flexdae.studies.grid import RTOLS, TOL_KEY, config_label, expand_grid
from flexdae.studies.io import csv_value, read_probes_csv
from flexdae.studies.journal import Journal, SweepInterrupted, arrays, point_key
from flexdae.studies.loader import case_table, import_case

__all__ = [
    "REFERENCE_RTOLS",
    "Reference",
    "WorkPrecision",
    "case_defaults",
    "expand_grid",
    "lowpass",
    "lowpass_edge",
    "read_reference",
    "work_precision",
]

logger = logging.getLogger(__name__)

REFERENCE_RTOLS = (1e-10, 1e-9, 1e-8)  # tried tightest first
# every error column of a row: against the reference (raw and low-passed), the
# time-integration error (ti_: against the set's own tightest run) and the
# discretisation error (disc_: that tight run against the reference)
_METRIC_KEYS = (
    "ref_amplitude",
    *ERROR_KEYS,
    "lp_ref_amplitude",
    *(f"lp_{k}" for k in ERROR_KEYS),
    "ti_max_rel",
    "ti_rms_rel",
    "ti_lp_max_rel",
    "disc_max_rel",
    "disc_lp_max_rel",
)
_STAT_KEYS = ("steps", "residual_calls", "jacobian_calls")


def case_defaults(module, *, quick: bool = False) -> dict:
    """Base parameters, grid, reference overrides and note for a case module.

    The case declares them in a ``WORKPRECISION`` dict, in its companion module
    ``<case>_sweeps.py`` or in itself (``flexdae.studies.loader.case_table``):

    - ``base``, ``quick_base``: parameters of every run (the grid overrides them);
    - ``grid``, ``quick_grid``: the axes (Cartesian product) or a list of points;
    - ``reference``: parameter overrides of the converged reference run;
    - ``reference_note``: why that reference is converged (goes to the report);
    - ``notes``: further lines for the report.

    A case without one gets a generic grid: ``formulation`` (if the case has
    one) x ``rtol``, with the reference at the same discretisation.
    """
    spec = case_table(module, "WORKPRECISION")
    params = module.PARAMETERS
    if spec is None:
        grid = {}
        if "formulation" in params:
            grid["formulation"] = ("index3", "ggl")
        grid[TOL_KEY] = (1e-3, 1e-5, 1e-7) if quick else RTOLS
        return {
            "base": {},
            "grid": grid,
            "reference": {},
            "reference_note": (
                "the same discretisation as the grid (the case names no finer one): "
                "the errors are time-integration errors only"
            ),
            "notes": (),
        }
    return {
        "base": dict(spec.get("quick_base" if quick else "base", spec.get("base", {}))),
        "grid": spec.get("quick_grid" if quick else "grid", spec.get("grid")),
        "reference": dict(spec.get("reference", {})),
        "reference_note": spec.get("reference_note", ""),
        "notes": tuple(spec.get("notes", ())),
    }


def _decade(x: float) -> int:
    """The exponent of the smallest power of ten >= x."""
    return math.ceil(math.log10(max(x, 1e-300)) - 1e-12)


def _fmt(x, spec=".3g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, spec)


# -- the reference --------------------------------------------------------------------
@dataclass(frozen=True)
class Reference:
    """Probe histories that the grid's runs are compared with.

    Attributes
    ----------
    t : ndarray, shape (T,) [s], strictly increasing
    probes : dict[str, ndarray of shape (T,)]
    description : str
        Where it comes from (file, or run parameters and why converged).
    params : dict or None
        Case parameters of the reference run (None for a file).
    self_convergence : dict or None
        ``{probe: {"max_rel", "lp_max_rel", "rms_rel"}}``: the reference run
        against the same run one decade looser in rtol (``check_rtol``),
        relative to the reference's amplitude: the level below which the
        grid's errors are not resolved.
    ladder : dict or None
        ``{rtol: {probe: {...}}}``: the same for every looser reference run
        made (the decade looser one is ``self_convergence``).
    stats : dict or None
        Cost of the reference run.
    """

    t: np.ndarray
    probes: dict
    description: str
    params: dict | None = None
    check_rtol: float | None = None
    self_convergence: dict | None = None
    ladder: dict | None = None
    stats: dict | None = None

    def __post_init__(self):
        t = np.asarray(self.t, float)
        if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0):
            raise InputError(
                f"reference ({self.description}): t must be 1-D, strictly increasing with "
                f"at least 2 samples, got shape {t.shape}"
            )
        for k, v in self.probes.items():
            if np.shape(v) != t.shape:
                raise InputError(
                    f"reference ({self.description}): probe {k!r} has shape {np.shape(v)}, "
                    f"t has {t.shape}"
                )

    @property
    def rtol(self) -> float | None:
        return None if self.params is None else self.params.get(TOL_KEY)


def read_reference(path) -> Reference:
    """A reference from a CSV file with a header ``t,probe1,probe2,...``.

    Values are linearly interpolated onto each run's output times; the file
    must cover the compared window. ``probes.csv`` of ``flexdae run`` is such
    a file.
    """
    path = Path(path)
    t, cols = read_probes_csv(path, what="reference file")
    if not np.all(np.isfinite(t)) or not all(np.all(np.isfinite(v)) for v in cols.values()):
        raise InputError(f"reference file {str(path)!r} contains non-finite values")
    if np.any(np.diff(t) <= 0):
        raise InputError(f"reference file {str(path)!r}: column t must be strictly increasing")
    return Reference(t=t, probes=cols, description=f"file {path}")


def _covers(ref: Reference, t0: float, t1: float) -> bool:
    eps = 1e-9 * max(abs(ref.t[-1] - ref.t[0]), 1e-300)
    return ref.t[0] <= t0 + eps and ref.t[-1] >= t1 - eps


# -- running one point (in a worker) ------------------------------------------------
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


# -- the study ---------------------------------------------------------------------------
@dataclass(frozen=True)
class WorkPrecision:
    """Errors and costs of a grid of runs against a reference.

    Attributes
    ----------
    case : str
        Case module name.
    base_params : dict
        Parameters common to all runs (resolved, so complete).
    grid_keys : tuple of str
        Parameters that vary over the grid (in CSV column order).
    runs : list of dict
        One per grid point: ``point`` (the overrides), ``params`` (resolved),
        ``config`` (label without rtol), ``rtol``, ``status`` ("ok" | "failed"
        | "timeout"), ``message``, ``attempts`` (2: its worker died once and it
        was run again), ``retry`` (why the first attempt was lost, or ""),
        ``stats`` (wall_time [s] median, wall_times, build_time, post_time,
        steps, residual_calls, jacobian_calls, n_states, drift_position,
        drift_velocity), ``t`` and ``probes`` (None if failed).
    rows : list of dict
        One per run x probe: the run's grid values, stats and, for the
        probe, the errors against the reference (``max_abs, rms_abs,
        max_rel, rms_rel``, ``lp_*`` the same low-passed, ``ref_amplitude``,
        ``lp_ref_amplitude``), against the configuration's tightest run
        (``ti_max_rel, ti_rms_rel, ti_lp_max_rel``; NaN for that run) and the
        configuration's discretisation error (``disc_max_rel,
        disc_lp_max_rel``: its tightest run against the reference).
    reference : Reference
    probes : tuple of str
        The compared probes.
    cutoff_hz : float
        Low-pass cut-off [Hz].
    window : (float, float or None)
        Compared time window [s].
    repeat : int
    executor : str
        What ran the points.
    elapsed : float
        Wall-clock time of the whole study [s].
    """

    case: str
    base_params: dict
    grid_keys: tuple
    runs: list
    rows: list
    reference: Reference
    probes: tuple
    cutoff_hz: float
    window: tuple
    repeat: int = 1
    executor: str = "in-process"
    elapsed: float = math.nan
    notes: tuple = field(default_factory=tuple)

    # -- views -----------------------------------------------------------------------
    def failed(self) -> list[dict]:
        return [r for r in self.runs if r["status"] != "ok"]

    def error(self, probe: str, metric: str = "max_rel") -> list[tuple[dict, float]]:
        """(run, error) for the successful runs."""
        by_run = {(r["config"], r[TOL_KEY]): r[metric] for r in self.rows if r["probe"] == probe}
        return [
            (run, by_run[(run["config"], run["rtol"])])
            for run in self.runs
            if run["status"] == "ok"
        ]

    def pareto(self, probe: str, metric: str = "max_rel", *, top: int | None = None) -> list[dict]:
        """Cheapest run (IDA wall time) reaching each error decade.

        Returns ``[{"level", "config", "rtol", "wall_time", "error"}]`` for
        the levels 10**top (default: the decade of the largest error) down
        to the decade of the smallest error reached.
        """
        pts = [
            (run["stats"]["wall_time"], err, run)
            for run, err in self.error(probe, metric)
            if math.isfinite(err)
        ]
        if not pts:
            return []
        best = min(e for _, e, _ in pts)
        worst = max(e for _, e, _ in pts)
        if top is None:
            top = _decade(worst)
        out = []
        for k in range(top, _decade(best) - 1, -1):
            level = 10.0**k
            ok = [p for p in pts if p[1] <= level]
            if not ok:
                continue
            wall, err, run = min(ok, key=lambda p: p[0])
            out.append(
                {
                    "level": level,
                    "config": run["config"],
                    TOL_KEY: run["rtol"],
                    "wall_time": wall,
                    "error": err,
                }
            )
        return out

    def table(self, metric: str = "max_rel") -> str:
        """A short text table: one line per run, ``metric`` for each probe."""
        width = max([len(r["config"]) for r in self.runs] + [6])
        abbrev = [p[:10] for p in self.probes]
        head = f"{'config':<{width}} {TOL_KEY:>7} {'status':>6} {'wall[s]':>8} {'steps':>6}"
        head += "".join(f" {a:>10}" for a in abbrev)
        lines = [f"{metric} (relative to the reference amplitude)", head]
        rows = {(r["config"], r[TOL_KEY], r["probe"]): r for r in self.rows}
        for run in self.runs:
            tol = run["rtol"]
            s = run["stats"]
            line = (
                f"{run['config']:<{width}} {_fmt(tol, '.0e'):>7} {run['status']:>6} "
                f"{_fmt(s.get('wall_time'), '.3f'):>8} {_fmt(s.get('steps'), '.0f'):>6}"
            )
            for p in self.probes:
                line += f" {_fmt(rows[(run['config'], tol, p)][metric], '.2e'):>10}"
            lines.append(line)
        return "\n".join(lines)

    # -- files ------------------------------------------------------------------------
    def to_csv(self, path) -> Path:
        path = Path(path)
        cols = _csv_columns(self.grid_keys)
        with path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
            w.writeheader()
            for r in self.rows:
                w.writerow({k: csv_value(r.get(k)) for k in cols})
        return path

    def report(self) -> str:
        """The markdown report (``workprecision.md``)."""
        return _report(self)

    def write(self, out) -> dict:
        """Write workprecision.csv, wp_<probe>.png (if matplotlib) and workprecision.md.

        Returns ``{"csv": path, "md": path, "png": [paths]}``.
        """
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"csv": self.to_csv(out / "workprecision.csv"), "png": []}
        try:
            from flexdae.studies.plots import write_plots

            paths["png"] = write_plots(self, out)
        except ImportError:
            logger.warning("matplotlib not installed: work-precision plots skipped")
        md = out / "workprecision.md"
        md.write_text(self.report())
        paths["md"] = md
        return paths


def _csv_columns(grid_keys) -> list[str]:
    return [
        "config",
        *grid_keys,
        "probe",
        "status",
        "wall_time",
        "wall_time_min",
        "wall_time_max",
        "repeats",
        "build_time",
        "post_time",
        "steps",
        "residual_calls",
        "jacobian_calls",
        "n_states",
        "drift_position",
        "drift_velocity",
        *_METRIC_KEYS,
        "attempts",
        "message",
    ]


# -- orchestration ----------------------------------------------------------------------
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


def _decade_looser(tol: float) -> float:
    return float(f"{tol * 10:.12g}")


def _check_window(window):
    if window is None:
        return (0.0, None)
    try:
        lo, hi = window
    except (TypeError, ValueError):
        raise InputError(
            f"work_precision: window must be (start, end) [s] (end may be None), got {window!r}"
        ) from None
    lo = 0.0 if lo is None else float(lo)
    hi = None if hi is None else float(hi)
    if hi is not None and not hi > lo:
        raise InputError(f"work_precision: window end {hi} must be after its start {lo}")
    return (lo, hi)


def work_precision(
    case_module,
    *,
    base_params: Mapping | None = None,
    grid=None,
    reference=None,
    jobs: int = 1,
    scheduler=None,
    timeout: float | None = None,
    repeat: int = 1,
    cutoff_hz: float = 1000.0,
    window: tuple | None = None,
    out=None,
    quick: bool = False,
    progress: Callable[[dict], None] | None = None,
    bar: bool = False,
    resume: bool = False,
) -> WorkPrecision:
    """Run a grid of a case's parameters and measure error against cost.

    Parameters
    ----------
    case_module : module
        A case: ``PARAMETERS``, ``run(**params) -> Results``,
        ``probes(results) -> {name: (T,) array}``.
    base_params : mapping, optional
        Parameters of every run, over the case defaults' ``base`` (e.g.
        ``dt_out=1e-4`` for the slider-crank); values may be strings as from
        ``--set``.
    grid : mapping name -> values, or list of dicts, optional
        Default: ``case_defaults(case_module, quick=quick)["grid"]``. The
        ``rtol`` axis orders each configuration's points.
    reference : None, str or Path, mapping, or Reference
        None: a run with the case's reference overrides at the tightest of
        ``REFERENCE_RTOLS`` that succeeds, plus one a decade looser for its
        self-convergence. A path: a CSV file (``read_reference``). A mapping:
        parameter overrides of the reference run (``rtol`` may be given). A
        ``Reference``: used as is.
    jobs : int
        1: in this process (unless ``timeout`` is given); N > 1: N local
        processes, one per point (``flexdae.studies.runner``).
    scheduler : str or distributed.Client, optional
        Run on a Dask cluster instead (``jobs`` is then ignored).
    timeout : float, optional
        Wall-time limit of each point, repeats included [s]; a point over it
        is recorded with status "timeout". None (default): no limit, the
        points end by themselves. A point whose worker dies is run once more,
        then recorded as "failed" (``flexdae.studies.runner``).
    repeat : int
        Runs per point; the wall times reported are medians.
    cutoff_hz : float
        Low-pass cut-off of the filtered errors [Hz].
    window : (start, end), optional
        Compared time interval [s] (end None: to the end), e.g. to skip a
        start-up transient. Default: the whole run.
    out : path, optional
        Write the CSV, plots and report here (``WorkPrecision.write``), and each
        point as it finishes to ``workprecision.jsonl`` (``studies.journal``). On
        SIGINT or SIGTERM the points running are stopped, the CSV and report of the
        finished ones written (without a finished reference, without errors against
        it) and ``SweepInterrupted`` raised.
    quick : bool
        Use the case's small grid and base (ignored for what is given).
    progress : callable(dict), optional
        Called with each finished point's record (``done``, ``total``, ...).
    bar : bool
        A tqdm progress bar of the points on stderr (when tqdm is installed
        and stderr is a terminal).
    resume : bool
        With ``out``: run only the points its ``workprecision.jsonl`` does not hold
        (a point is its reference or grid role, parameters and repeats).

    Returns
    -------
    WorkPrecision

    Raises
    ------
    InputError
        Unknown parameters, a bad grid, window, reference file or option.
    SolverError
        If no reference run succeeds at any of the reference tolerances.
    FlexdaeError
        If ``scheduler`` is given and dask distributed is not installed.
    """
    from flexdae.scene import resolve

    started = time.perf_counter()
    for attr in ("PARAMETERS", "run", "probes"):
        if not hasattr(case_module, attr):
            raise InputError(f"work_precision: case {case_module!r} does not define {attr}")
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise InputError(f"work_precision: repeat must be an integer >= 1, got {repeat!r}")
    if not (isinstance(cutoff_hz, (int, float)) and math.isfinite(cutoff_hz) and cutoff_hz > 0):
        raise InputError(f"work_precision: cutoff_hz must be a positive number, got {cutoff_hz!r}")
    win = _check_window(window)
    name = case_module.__name__
    case_file = getattr(case_module, "__file__", None)
    defaults = case_defaults(case_module, quick=quick)
    base = {**defaults["base"], **dict(base_params or {})}
    base_resolved = resolve(case_module.PARAMETERS, base, name)
    points = expand_grid(defaults["grid"] if grid is None else grid)
    grid_keys = tuple(dict.fromkeys(k for p in points for k in p))
    tasks = []
    for i, point in enumerate(points):
        params = resolve(case_module.PARAMETERS, {**base, **point}, name)
        # typed grid values (strings from the CLI parse to the parameter's type)
        point = {k: params[k] for k in point}
        points[i] = point
        tasks.append((("grid", i), params, repeat))
    labels = [(config_label(p), p.get(TOL_KEY)) for p in points]
    if len(set(labels)) != len(labels):
        raise InputError("work_precision: the grid has repeated points")

    # the reference: given, read, or run with the grid
    ref_given = None
    ref_tasks, tols = [], []
    note = defaults["reference_note"]
    if isinstance(reference, Reference):
        ref_given = reference
    elif isinstance(reference, (str, Path)):
        ref_given = read_reference(reference)
    else:
        overrides = dict(defaults["reference"] if reference is None else reference)
        if reference is not None:
            note = "parameters given by the caller"
        if TOL_KEY in overrides:
            tols = [float(overrides.pop(TOL_KEY))]
        else:
            tols = list(REFERENCE_RTOLS)
        ref_base = {**base, **overrides}
        resolve(case_module.PARAMETERS, ref_base, name)  # check names before running
        ref_tols = list(dict.fromkeys([*tols, _decade_looser(tols[0])]))
        ref_tasks = [
            (("ref", tol), resolve(case_module.PARAMETERS, {**ref_base, TOL_KEY: tol}, name), 1)
            for tol in ref_tols
        ]
    if ref_given is not None:
        t_end = base_resolved.get("t_end")
        hi = win[1] if win[1] is not None else t_end
        if hi is not None and not _covers(ref_given, win[0], float(hi)):
            raise InputError(
                f"reference ({ref_given.description}) covers t in [{ref_given.t[0]:g}, "
                f"{ref_given.t[-1]:g}] s but the runs are compared over [{win[0]:g}, {hi:g}] s; "
                "shorten t_end (--set t_end=...) or give a --window inside the reference"
            )

    def abort(records):
        """Stop early when every reference candidate has failed."""
        done = [records.get(("ref", tol)) for tol in tols]
        if tols and all(r is not None and r["status"] != "ok" for r in done):
            return _no_reference(name, tols, done)
        return None

    if resume and out is None:
        raise InputError("work_precision: resume needs out (the folder of the study to resume)")
    journal = None if out is None else Journal(Path(out) / JOURNAL, resume=resume, what=name)
    resumed = [] if journal is None else [t for t in ref_tasks + tasks if _in(journal, t)]
    notes = list(defaults["notes"])
    if resumed:
        notes.append(
            f"resumed: {len(resumed)} of {len(ref_tasks) + len(tasks)} runs from an earlier study"
        )
    where = "in-process"

    def report(records, ref, extra_notes) -> WorkPrecision:
        """The study of the runs done so far (all of them, or an interrupted sweep's)."""
        runs = _runs_of(points, records)
        probes, more = _compared_probes(runs, ref) if ref is not None else ((), [])
        return WorkPrecision(
            case=name,
            base_params=base_resolved,
            grid_keys=grid_keys,
            runs=runs,
            rows=_rows(runs, ref, probes, grid_keys, win, cutoff_hz),
            reference=ref,
            probes=probes,
            cutoff_hz=float(cutoff_hz),
            window=win,
            repeat=repeat,
            executor=where,
            elapsed=time.perf_counter() - started,
            notes=(*notes, *more, *extra_notes),
        )

    try:
        with (
            interrupts.sweep_signals(),
            runner.Runner(
                jobs=jobs, scheduler=scheduler, timeout=timeout, who="work_precision"
            ) as run,
        ):
            where = run.where
            if run.forks:
                _warm_up(case_module, [t for t in ref_tasks + tasks if t not in resumed])
            # reference first: it is the longest run
            records = _gather(
                ref_tasks + tasks, name, case_file, run, progress, abort, bar, journal
            )
            reference_obj = ref_given
            if reference_obj is None:
                reference_obj = _reference_from_runs(
                    records,
                    ref_tasks,
                    tols,
                    note,
                    name,
                    case_file,
                    run,
                    cutoff_hz,
                    win,
                    progress,
                    journal,
                )
    except (KeyboardInterrupt, SignalExit) as exc:
        if out is None:
            raise
        signum = getattr(exc, "signum", signal.SIGINT)
        done = {
            key: arrays(journal.done[_journal_key(key, params, n)], "t", "probes")
            for key, params, n in ref_tasks + tasks
            if _in(journal, (key, params, n))
        }
        what = (
            f"interrupted by {signal.Signals(signum).name} after {len(done)} of "
            f"{len(ref_tasks) + len(tasks)} runs; resume with flexdae workprecision "
            f"{case_file or name} --resume {out} (and the same options)"
        )
        ref = ref_given
        if ref is None:
            try:
                ref = _reference_from_runs(
                    done, ref_tasks, tols, note, name, case_file, None, cutoff_hz, win, None
                )
            except (SolverError, KeyError):
                ref = None
        report(done, ref, (what,)).write(out)
        raise SweepInterrupted(
            f"workprecision {what} (wrote {Path(out) / 'workprecision.csv'}, workprecision.md)",
            signum,
        ) from None

    wp = report(records, reference_obj, ())
    if out is not None:
        wp.write(out)
    return wp


def _in(journal, task) -> bool:
    key, params, repeat = task
    return _journal_key(key, params, repeat) in journal.done


def _runs_of(points, records) -> list[dict]:
    """The grid's runs from the records by key (points without a record left out)."""
    runs = []
    for i, point in enumerate(points):
        rec = records.get(("grid", i))
        if rec is None:
            continue
        runs.append(
            {
                "point": point,
                "params": rec["params"],
                "config": config_label(point),
                TOL_KEY: rec["params"].get(TOL_KEY),
                "status": rec["status"],
                "message": rec["message"],
                "attempts": rec["attempts"],
                "retry": rec["retry"],
                "stats": rec["stats"],
                "t": rec["t"],
                "probes": rec["probes"],
            }
        )
    return runs


def _reference_from_runs(
    records, ref_tasks, tols, note, name, case_file, run, cutoff_hz, win, progress, journal=None
) -> Reference:
    """The tightest successful reference run, with its self-convergence.

    ``tols`` are tried tightest first; the self-convergence run is one decade
    looser than the one that succeeded. Runs not yet made are made here (none
    when ``run`` is None: then only those in ``records`` count).
    """

    have = {key[1]: records[key] for key, _, _ in ref_tasks if key in records}
    template = ref_tasks[0][1]

    def get(tol):
        if tol not in have:
            if run is None:  # (an interrupted study: nothing more is run)
                return {"status": "not run", "message": "not run (interrupted)", "params": {}}
            task = (("ref", tol), {**template, TOL_KEY: tol}, 1)
            have[tol] = _gather([task], name, case_file, run, progress, journal=journal)[task[0]]
        return have[tol]

    messages = []
    for tol in tols:
        main = get(tol)
        if main["status"] == "ok":
            break
        messages.append(f"rtol {tol:g}: {main['message']}")
    else:  # (abort() normally raises this before the grid has run)
        raise _no_reference(name, tols, [have[t] for t in tols])
    check = get(_decade_looser(tol))
    params = main["params"]
    check_rtol = _decade_looser(tol)
    sc = None
    if check["status"] != "ok":
        messages.append(f"self-convergence run at rtol {check_rtol:g}: {check['message']}")
    ladder = {}
    for t_other, rec in sorted(have.items()):
        if t_other <= tol or rec["status"] != "ok":
            continue
        ladder[t_other] = {}
        for p, x in rec["probes"].items():
            if p in main["probes"]:
                e = errors(rec["t"], x, main["t"], main["probes"][p], win, cutoff_hz)
                ladder[t_other][p] = {k: e[k] for k in ("max_rel", "rms_rel", "lp_max_rel")}
    sc = ladder.get(check_rtol)
    desc = f"run of {name} at " + ", ".join(
        f"{k}={params[k]}" for k in (TOL_KEY, "formulation", "coords", "elements") if k in params
    )
    if note:
        desc += f"; {note}"
    if messages:
        desc += " (failed: " + "; ".join(messages) + ")"
    return Reference(
        t=main["t"],
        probes=main["probes"],
        description=desc,
        params=params,
        check_rtol=check_rtol,
        self_convergence=sc,
        ladder=ladder,
        stats=main["stats"],
    )


def _no_reference(name, tols, records) -> SolverError:
    why = "; ".join(
        f"rtol {t:g}: {r['message'].splitlines()[0][:300]}" for t, r in zip(tols, records)
    )
    return SolverError(
        f"work_precision: no reference run of {name} succeeded ({why}). Give reference "
        "parameters with a looser rtol or a coarser discretisation, or a reference file "
        "(--reference FILE); the grid was not run"
    )


def _compared_probes(runs, ref: Reference):
    notes = []
    run_probes = next((r["probes"] for r in runs if r["status"] == "ok"), None)
    if run_probes is None:
        return tuple(ref.probes), ["no grid point succeeded"]
    probes = tuple(p for p in run_probes if p in ref.probes)
    missing = [p for p in run_probes if p not in ref.probes]
    if not probes:
        raise InputError(
            f"reference ({ref.description}) has none of the case's probes {list(run_probes)} "
            f"(it has {list(ref.probes)})"
        )
    if missing:
        notes.append(f"probes not in the reference, not compared: {', '.join(missing)}")
    return probes, notes


def _tol_key(run) -> float:
    return math.inf if run[TOL_KEY] is None else run[TOL_KEY]


def _rows(runs, ref: Reference, probes, grid_keys, win, cutoff_hz) -> list[dict]:
    # each configuration's tightest successful run
    tight = {}
    for run in runs:
        if run["status"] != "ok":
            continue
        cur = tight.get(run["config"])
        if cur is None or _tol_key(run) < _tol_key(cur):
            tight[run["config"]] = run
    rows = []
    for run in runs:
        s = run["stats"]
        walls = s.get("wall_times") or [math.nan]
        base = {
            "config": run["config"],
            **{k: run["point"].get(k, run["params"].get(k)) for k in grid_keys},
            TOL_KEY: run["rtol"],
            "status": run["status"],
            "message": run["message"],
            "wall_time": s.get("wall_time", math.nan),
            "wall_time_min": float(min(walls)),
            "wall_time_max": float(max(walls)),
            "repeats": len(s.get("wall_times") or []),
            "attempts": run["attempts"],
            **{
                k: s.get(k, math.nan)
                for k in (
                    "build_time",
                    "post_time",
                    *_STAT_KEYS,
                    "n_states",
                    "drift_position",
                    "drift_velocity",
                )
            },
        }
        tr = tight.get(run["config"])
        for p in probes:
            row = dict(base, probe=p)
            if run["status"] == "ok" and ref is not None:
                row.update(errors(run["t"], run["probes"][p], ref.t, ref.probes[p], win, cutoff_hz))
            if run["status"] == "ok":
                if tr is not None and tr is not run:
                    e = errors(run["t"], run["probes"][p], tr["t"], tr["probes"][p], win, cutoff_hz)
                    row.update(
                        ti_max_rel=e["max_rel"],
                        ti_rms_rel=e["rms_rel"],
                        ti_lp_max_rel=e["lp_max_rel"],
                    )
            if tr is not None and ref is not None:
                d = errors(tr["t"], tr["probes"][p], ref.t, ref.probes[p], win, cutoff_hz)
                row.update(disc_max_rel=d["max_rel"], disc_lp_max_rel=d["lp_max_rel"])
            for k in _METRIC_KEYS:
                row.setdefault(k, math.nan)
            rows.append(row)
    return rows


# -- report and plots ----------------------------------------------------------------------
def _pair(row, raw, lp) -> str:
    return f"{_fmt(row[raw], '.2e')} ({_fmt(row[lp], '.2e')})"


def _report(wp: WorkPrecision) -> str:
    ref = wp.reference
    L = [f"# Work-precision study: {wp.case}", ""]
    base = ", ".join(f"{k}={v}" for k, v in wp.base_params.items() if k not in wp.grid_keys)
    L.append(f"- base parameters: {base}")
    axes = {k: list(dict.fromkeys(r["point"].get(k) for r in wp.runs)) for k in wp.grid_keys}
    L.append("- grid: " + "; ".join(f"{k} in {v}" for k, v in axes.items()))
    L.append(
        f"- {len(wp.runs)} runs ({len(wp.failed())} failed) by {wp.executor}, "
        f"{wp.elapsed:.1f} s in all; wall time = IDA integration only, median of {wp.repeat} "
        "repeat(s); build and post-processing are reported separately in the CSV"
    )
    hi = "end" if wp.window[1] is None else f"{wp.window[1]:g} s"
    L.append(
        f"- errors over t in [{wp.window[0]:g} s, {hi}]: max and RMS of run - reference, "
        "relative to max |reference| over that window; `lp`: after a zero-phase 4th-order "
        f"Butterworth low-pass at {wp.cutoff_hz:g} Hz (of the error and of the reference), "
        f"skipping {lowpass_edge(wp.cutoff_hz):g} s at both ends of the record (filter edges)"
    )
    dt = wp.base_params.get("dt_out")
    if dt:
        L.append(
            f"- output interval dt_out = {dt:g} s (Nyquist {0.5 / dt:g} Hz): content of a run "
            "above the Nyquist frequency aliases into the low-pass band"
        )
    for n in wp.notes:
        L.append(f"- {n}")
    L += ["", "## Reference", ""]
    if ref is None:
        L += [
            "Not finished: the study was interrupted before its reference run; the errors "
            "against it are missing (resume the study to get them).",
            "",
        ]
        return "\n".join(L + _runs_table(wp))
    L += [ref.description + ".", ""]
    if ref.stats:
        L.append(
            f"Reference cost: {_fmt(ref.stats.get('wall_time'), '.2f')} s IDA, "
            f"{_fmt(ref.stats.get('steps'), '.0f')} steps."
        )
        L.append("")
    if ref.ladder:
        tols = sorted(ref.ladder)
        L.append(
            "Self-convergence: the same run at looser tolerances against it, max relative "
            "error (low-passed in brackets). The reference's own time-integration error is "
            f"below the rtol {ref.check_rtol:g} column (that run's error); grid errors near "
            "those levels are not resolved:"
        )
        L += [
            "",
            "| probe | " + " | ".join(f"rtol {t:g}" for t in tols) + " |",
            "|---|" + "---|" * len(tols),
        ]
        for p in ref.ladder[tols[0]]:
            cells = [_pair(ref.ladder[t][p], "max_rel", "lp_max_rel") for t in tols]
            L.append(f"| {p} | " + " | ".join(cells) + " |")
        L.append("")
    elif ref.params is not None:
        L += ["Self-convergence: not known (the looser reference runs failed).", ""]
    elif ref.params is None:
        L += ["Self-convergence: not known (reference from a file).", ""]
    L += ["## Pareto fronts: the cheapest configuration reaching each error level", ""]
    for p in wp.probes:
        L += [f"### {p}", ""]
        L += [
            "| max rel error <= | raw: configuration | rtol | wall [s] | error "
            "| low-passed: configuration | rtol | wall [s] | error |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        errs = [e for m in ("max_rel", "lp_max_rel") for _, e in wp.error(p, m)]
        errs = [e for e in errs if math.isfinite(e)]
        top = _decade(max(errs)) if errs else None
        raw = {r["level"]: r for r in wp.pareto(p, "max_rel", top=top)}
        lp = {r["level"]: r for r in wp.pareto(p, "lp_max_rel", top=top)}
        for level in sorted(set(raw) | set(lp), reverse=True):
            cells = [f"1e{round(math.log10(level)):d}"]
            for front in (raw, lp):
                r = front.get(level)
                if r is None:
                    cells += ["-", "-", "-", "-"]
                else:
                    cells += [
                        r["config"],
                        _fmt(r[TOL_KEY], ".0e"),
                        _fmt(r["wall_time"], ".3f"),
                        _fmt(r["error"], ".2e"),
                    ]
            L.append("| " + " | ".join(cells) + " |")
        L.append("")
    L += [
        "## Discretisation vs time integration",
        "",
        "Discretisation: each configuration's tightest-tolerance run against the reference. "
        "Time integration: each run against its configuration's tightest run. "
        "Max relative errors (low-passed in brackets).",
        "",
    ]
    tols = sorted({r["rtol"] for r in wp.runs if r["rtol"] is not None}, reverse=True)
    configs = list(dict.fromkeys(r["config"] for r in wp.runs))
    rows = {(r["config"], r[TOL_KEY], r["probe"]): r for r in wp.rows}
    for p in wp.probes:
        L += [f"### {p}", ""]
        L.append(
            "| configuration | discretisation | "
            + " | ".join(f"rtol {_fmt(t, '.0e')}" for t in tols)
            + " |"
        )
        L.append("|---|---|" + "---|" * len(tols))
        for c in configs:
            cells = [c]
            any_row = next((r for (cc, _, pp), r in rows.items() if cc == c and pp == p), None)
            cells.append(_pair(any_row, "disc_max_rel", "disc_lp_max_rel") if any_row else "-")
            for t in tols:
                r = rows.get((c, t, p))
                if r is None:
                    cells.append("")
                elif r["status"] != "ok":
                    cells.append("failed")
                elif not math.isfinite(r["ti_max_rel"]):
                    cells.append("(tightest)")
                else:
                    cells.append(_pair(r, "ti_max_rel", "ti_lp_max_rel"))
            L.append("| " + " | ".join(cells) + " |")
        L.append("")
    L += _runs_table(wp)
    return "\n".join(L)


def _runs_table(wp: WorkPrecision) -> list[str]:
    """The report's table of runs, the points run twice and the failed points."""
    L = [
        "## Runs",
        "",
        "| configuration | rtol | status | wall [s] | build [s] | post [s] | steps | residuals "
        "| Jacobians | drift pos | drift vel |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for run in wp.runs:
        s = run["stats"]
        L.append(
            f"| {run['config']} | {_fmt(run['rtol'], '.0e')} | {run['status']} | "
            f"{_fmt(s.get('wall_time'), '.3f')} | {_fmt(s.get('build_time'), '.3f')} | "
            f"{_fmt(s.get('post_time'), '.3f')} | {_fmt(s.get('steps'), '.0f')} | "
            f"{_fmt(s.get('residual_calls'), '.0f')} | {_fmt(s.get('jacobian_calls'), '.0f')} | "
            f"{_fmt(s.get('drift_position'), '.1e')} | {_fmt(s.get('drift_velocity'), '.1e')} |"
        )
    L.append("")
    retried = [r for r in wp.runs if r["attempts"] > 1]
    if retried:
        L += ["## Points run twice (their worker died on the first attempt)", ""]
        for run in retried:
            L.append(f"- {run['config']} rtol {_fmt(run['rtol'], '.0e')}: {run['retry']}")
        L.append("")
    failed = wp.failed()
    if failed:
        L += ["## Failed points", ""]
        for run in failed:
            msg = run["message"].replace("\n", " ")
            L.append(f"- {run['config']} rtol {_fmt(run['rtol'], '.0e')}: {msg}")
        L.append("")
    if wp.executor not in ("in-process", "1 local process"):
        L += [
            "Timing note: points ran concurrently; runs sharing cores (or hyper-threads) time "
            "slower than alone. Compare costs from a `--jobs 1` run when they matter.",
            "",
        ]
    return L
