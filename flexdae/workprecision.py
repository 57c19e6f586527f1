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
named per case (``CASE_DEFAULTS`` or the case module's ``WORKPRECISION``
dict), repeated one decade looser to show its own convergence; or a CSV file
with columns ``t`` and probe names (``probes.csv`` from ``flexdae run`` is
one), linearly interpolated onto each run's output times.

Error split: each configuration (a grid point without its rtol) is also
compared with its own tightest-tolerance run (the time-integration error),
and that run with the reference (the discretisation error).

Grid points run in-process (``jobs=1``), in a ``ProcessPoolExecutor``
(``jobs=N``) or on a Dask distributed cluster (``scheduler=ADDRESS``; dask is
imported only then). A point that raises is recorded as failed with its
message. Nothing here prints; the CLI (``flexdae.cli_wp``) does.
"""

from __future__ import annotations

import csv
import importlib
import importlib.util
import itertools
import logging
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexdae.errors import FlexdaeError, InputError, SolverError

__all__ = [
    "CASE_DEFAULTS",
    "REFERENCE_RTOLS",
    "Reference",
    "WorkPrecision",
    "case_defaults",
    "expand_grid",
    "lowpass",
    "lowpass_edge",
    "read_reference",
    "work_precision",
    "write_plots",
]

logger = logging.getLogger(__name__)

RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
REFERENCE_RTOLS = (1e-10, 1e-9, 1e-8)  # tried tightest first
TOL_KEY = "rtol"  # the grid axis along which a configuration's points lie

# Per-case defaults, keyed by the case module's short name. A case module may
# instead define ``WORKPRECISION`` with the same keys (it takes precedence).
#   base, quick_base: parameters of every run (the grid overrides them)
#   grid, quick_grid: the axes (Cartesian product) or a list of points
#   reference: parameter overrides of the converged reference run
#   reference_note: why that reference is converged (goes to the report)
CASE_DEFAULTS: dict[str, dict] = {
    "slider_crank": {
        "base": {"dt_out": 1e-4},
        "grid": {
            "formulation": ("index3", "ggl"),
            "coords": ("1A", "1C", "1N", "1N1A", "1N1C", "Nodal", "2N", "4N1C"),
            "rtol": RTOLS,
        },
        "quick_base": {"dt_out": 1e-4, "t_end": 0.025},
        "quick_grid": {
            "formulation": ("index3", "ggl"),
            "coords": ("1N1C", "1N"),
            "rtol": (1e-3, 1e-5, 1e-7),
        },
        "reference": {"coords": "4N1C", "elements": 16, "formulation": "ggl"},
        "reference_note": (
            "modal 4N1C on 16 elements (the load at L/4). In the slider-crank study's "
            "convergence table (flexdae study slider-crank, report.md) 4N1C agrees with Nodal "
            "coordinates on the same 16 elements to a few 1e-5 in the peak mid-span deflection, "
            "while the 16-element mesh itself is a few 1e-3 below the mesh-converged value: "
            "deflection errors below that level are not resolved by this reference. Modal sets "
            "carry no axial vibration: raw reaction errors of Nodal runs contain their ~2.7 kHz "
            "axial ringing; compare the low-passed errors for those"
        ),
        "notes": (
            "slider-crank, Nodal runs: at dt_out 1e-4 s the model's higher axial modes alias "
            "into the low-pass band; use --set dt_out=2e-5 when the low-passed Nodal reactions "
            "matter",
        ),
    },
}

_ERROR_KEYS = ("max_abs", "rms_abs", "max_rel", "rms_rel")
# every error column of a row: against the reference (raw and low-passed), the
# time-integration error (ti_: against the set's own tightest run) and the
# discretisation error (disc_: that tight run against the reference)
_METRIC_KEYS = (
    "ref_amplitude",
    *_ERROR_KEYS,
    "lp_ref_amplitude",
    *(f"lp_{k}" for k in _ERROR_KEYS),
    "ti_max_rel",
    "ti_rms_rel",
    "ti_lp_max_rel",
    "disc_max_rel",
    "disc_lp_max_rel",
)
_STAT_KEYS = ("steps", "residual_calls", "jacobian_calls")


# -- small pieces -----------------------------------------------------------------
def lowpass(t, x, cutoff_hz: float) -> np.ndarray:
    """Zero-phase 4th-order Butterworth low-pass of ``x(t)`` (scipy.signal.filtfilt).

    The same filter as ``cases.slider_crank_study.lowpass``. Non-uniform
    samples are resampled onto a uniform grid of the same size and back.

    Parameters
    ----------
    t : ndarray, shape (T,) [s]
    x : ndarray, shape (T,)
    cutoff_hz : float [Hz]; capped at 0.99 x the Nyquist frequency.

    Returns
    -------
    ndarray, shape (T,), or all NaN when T is too short for filtfilt (T <= 15).
    """
    from scipy.signal import butter, filtfilt

    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if t.size <= 15:
        return np.full_like(x, np.nan)
    dt = np.diff(t)
    uniform = np.ptp(dt) <= 1e-6 * dt.mean()
    tu = t if uniform else np.linspace(t[0], t[-1], t.size)
    xu = x if uniform else np.interp(tu, t, x)
    fs = 1.0 / (tu[1] - tu[0])
    b, a = butter(4, min(cutoff_hz / (fs / 2), 0.99))
    y = filtfilt(b, a, xu)
    return y if uniform else np.interp(t, tu, y)


def expand_grid(grid) -> list[dict]:
    """Grid points as parameter dicts.

    ``grid`` is a mapping name -> sequence of values (Cartesian product, in
    the mapping's order, last name fastest) or a sequence of dicts (explicit
    points, e.g. to pair ``coords="Nodal"`` with several ``elements``).
    """
    if isinstance(grid, Mapping):
        names = list(grid)
        axes = []
        for name in names:
            vals = grid[name]
            if isinstance(vals, str) or not isinstance(vals, Sequence):
                vals = (vals,)
            if len(vals) == 0:
                raise InputError(f"work_precision: grid axis {name!r} has no values")
            axes.append(tuple(vals))
        return [dict(zip(names, combo)) for combo in itertools.product(*axes)]
    points = [dict(p) for p in grid]
    if not points or not all(isinstance(p, dict) for p in grid):
        raise InputError(
            "work_precision: grid must be a mapping name -> values or a non-empty list of "
            f"dicts, got {grid!r}"
        )
    return points


def case_defaults(module, *, quick: bool = False) -> dict:
    """Base parameters, grid, reference overrides and note for a case module.

    From the module's ``WORKPRECISION`` dict, else ``CASE_DEFAULTS`` under the
    module's short name, else a generic grid: ``formulation`` (if the case
    has one) x ``rtol``, with the reference at the same discretisation.
    """
    short = module.__name__.rsplit(".", 1)[-1]
    spec = getattr(module, "WORKPRECISION", None) or CASE_DEFAULTS.get(short)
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


def _config_label(point: Mapping) -> str:
    """Label of a configuration: the grid point without its rtol."""
    parts = []
    for k, v in point.items():
        if k == TOL_KEY:
            continue
        parts.append(str(v) if k in ("formulation", "coords") else f"{k}={v}")
    return " ".join(parts) or "run"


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
    if not path.exists():
        raise InputError(f"reference file {str(path)!r} does not exist")
    with path.open(newline="") as f:
        header = next(csv.reader(f), None)
    if not header:
        raise InputError(f"reference file {str(path)!r} is empty; write a header t,probe,...")
    names = [h.strip() for h in header]
    if "t" not in names:
        raise InputError(
            f"reference file {str(path)!r} has no column 't' (columns: {names}); "
            "write a header t,probe1,probe2,..."
        )
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise InputError(f"reference file {str(path)!r} does not parse as numbers: {exc}") from None
    if data.shape[1] != len(names):
        raise InputError(
            f"reference file {str(path)!r}: {data.shape[1]} columns of data, "
            f"{len(names)} names in the header"
        )
    if not np.all(np.isfinite(data)):
        raise InputError(f"reference file {str(path)!r} contains non-finite values")
    cols = {n: data[:, i] for i, n in enumerate(names)}
    t = cols.pop("t")
    if np.any(np.diff(t) <= 0):
        raise InputError(f"reference file {str(path)!r}: column t must be strictly increasing")
    return Reference(t=t, probes=cols, description=f"file {path}")


def _covers(ref: Reference, t0: float, t1: float) -> bool:
    eps = 1e-9 * max(abs(ref.t[-1] - ref.t[0]), 1e-300)
    return ref.t[0] <= t0 + eps and ref.t[-1] >= t1 - eps


# -- errors -------------------------------------------------------------------------------
def lowpass_edge(cutoff_hz: float) -> float:
    """Width [s] skipped at both ends of a record for the low-passed errors.

    ``filtfilt`` pads the record by odd reflection, so the filtered signal
    keeps its end values: a large error at the first or last sample (e.g. a
    reaction still ringing there) stays unfiltered over a few periods of the
    cut-off. Two periods are skipped.
    """
    return 2.0 / cutoff_hz


def _errors(t, x, t_ref, x_ref, window, cutoff_hz) -> dict:
    """Errors of ``x(t)`` against ``x_ref(t_ref)`` interpolated onto ``t``.

    Raw and low-passed (the filter acts on the error, x - x_ref, over the
    samples the reference covers; it is linear, so this is the difference of
    the filtered signals). Relative errors divide by max |ref| over the
    window (low-passed: max |lowpass(ref)|). The low-passed measures skip
    ``lowpass_edge(cutoff_hz)`` at both ends of the record as well.
    """
    t = np.asarray(t, float)
    eps = 1e-9 * max(abs(t_ref[-1] - t_ref[0]), 1e-300)
    cov = (t >= t_ref[0] - eps) & (t <= t_ref[-1] + eps)
    tc = t[cov]
    xr = np.interp(tc, t_ref, x_ref)
    e = np.asarray(x, float)[cov] - xr
    lo, hi = window
    w = (tc >= lo - eps) & (tc <= (np.inf if hi is None else hi + eps))
    out = {}
    if tc.size:
        edge = lowpass_edge(cutoff_hz)
        w_lp = w & (tc >= tc[0] + edge - eps) & (tc <= tc[-1] - edge + eps)
    else:
        w_lp = w
    for prefix, mask, err, ref in (
        ("", w, e, xr),
        ("lp_", w_lp, lowpass(tc, e, cutoff_hz), lowpass(tc, xr, cutoff_hz)),
    ):
        if not mask.any():
            out.update({f"{prefix}{k}": math.nan for k in ("ref_amplitude", *_ERROR_KEYS)})
            continue
        ew = err[mask]
        amp = float(np.max(np.abs(ref[mask])))
        mx = float(np.max(np.abs(ew)))
        rms = float(np.sqrt(np.mean(ew**2)))
        out[f"{prefix}ref_amplitude"] = amp
        out[f"{prefix}max_abs"] = mx
        out[f"{prefix}rms_abs"] = rms
        out[f"{prefix}max_rel"] = mx / amp if amp > 0 else math.nan
        out[f"{prefix}rms_rel"] = rms / amp if amp > 0 else math.nan
    return out


# -- running one point (in a worker) ------------------------------------------------
def _import_case(name: str, file: str | None):
    """The case module by name (already imported, importable) or from its file."""
    if name in sys.modules:
        return sys.modules[name]
    try:
        return importlib.import_module(name)
    except ImportError:
        if not file or not Path(file).exists():
            raise
    spec = importlib.util.spec_from_file_location(name, file)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _run_point(case_name: str, case_file: str | None, params: dict, repeat: int) -> dict:
    """Run one grid point ``repeat`` times; picklable record, never raises.

    Probes and drift come from the first repeat; the times of all repeats
    are kept (``wall_times``) and their medians reported.
    """
    rec = {"params": params, "status": "ok", "message": "", "t": None, "probes": None}
    walls, builds, posts = [], [], []
    try:
        module = _import_case(case_name, case_file)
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
        ``config`` (label without rtol), ``rtol``, ``status`` ("ok" | "failed"),
        ``message``, ``stats`` (wall_time [s] median, wall_times, build_time,
        post_time, steps, residual_calls, jacobian_calls, n_states,
        drift_position, drift_velocity), ``t`` and ``probes`` (None if failed).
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
                w.writerow({k: _csv_value(r.get(k)) for k in cols})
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
        "message",
    ]


def _csv_value(v):
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return "" if v is None else v


# -- orchestration ----------------------------------------------------------------------
def _executor(jobs: int, scheduler):
    """(executor or None, description, closer)."""
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise FlexdaeError(
                "work_precision: scheduler= needs Dask distributed, which is not installed; "
                "pip install dask distributed (or run with --jobs N for local processes)"
            ) from None
        if isinstance(scheduler, str):
            client = Client(scheduler)
            close = client.close
            where = f"dask scheduler {scheduler}"
        else:  # a distributed.Client the caller owns
            client = scheduler
            close = None
            where = f"dask client {getattr(client, 'scheduler', client)}"
        ex = client.get_executor(pure=False)

        def closer(wait=True):
            ex.shutdown(wait=wait)
            if close is not None:
                close()

        return ex, where, closer
    if jobs == 1:
        return None, "in-process", lambda wait=True: None
    ex = ProcessPoolExecutor(max_workers=jobs)

    def closer(wait=True):
        ex.shutdown(wait=wait, cancel_futures=not wait)

    return ex, f"ProcessPoolExecutor({jobs} processes)", closer


def _gather(tasks, case_name, case_file, executor, progress, abort=None):
    """Run ``tasks`` (list of (key, params, repeat)); records by key.

    Failures, including a lost worker, become records with status "failed".
    ``abort(records)`` is asked after each point; an exception it returns is
    raised at once, the points not yet started being cancelled.
    """
    records = {}
    n = len(tasks)
    done = 0

    def finish(key, rec):
        nonlocal done
        done += 1
        records[key] = rec
        logger.info("[%d/%d] %s: %s %s", done, n, key, rec["status"], rec["stats"].get("wall_time"))
        if progress is not None:
            progress({"key": key, "done": done, "total": n, **rec})

    if executor is None:
        for key, params, repeat in tasks:
            finish(key, _run_point(case_name, case_file, params, repeat))
            stop = abort(records) if abort is not None else None
            if stop is not None:
                raise stop
        return records
    futures: dict[Future, tuple] = {}
    for key, params, repeat in tasks:
        futures[executor.submit(_run_point, case_name, case_file, params, repeat)] = (
            key,
            params,
        )
    for fut in as_completed(futures):
        key, params = futures[fut]
        try:
            rec = fut.result()
        except Exception as exc:  # noqa: BLE001 - a lost worker fails the point, not the study
            rec = {
                "params": params,
                "status": "failed",
                "message": f"{type(exc).__name__}: {exc}",
                "t": None,
                "probes": None,
                "stats": {k: math.nan for k in _STAT_KEYS},
            }
        finish(key, rec)
        stop = abort(records) if abort is not None else None
        if stop is not None:
            for f in futures:
                f.cancel()
            raise stop
    return records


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
    repeat: int = 1,
    cutoff_hz: float = 1000.0,
    window: tuple | None = None,
    out=None,
    quick: bool = False,
    progress: Callable[[dict], None] | None = None,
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
        1: in this process; N > 1: a ProcessPoolExecutor of N processes.
    scheduler : str or distributed.Client, optional
        Run on a Dask cluster instead (``jobs`` is then ignored).
    repeat : int
        Runs per point; the wall times reported are medians.
    cutoff_hz : float
        Low-pass cut-off of the filtered errors [Hz].
    window : (start, end), optional
        Compared time interval [s] (end None: to the end), e.g. to skip a
        start-up transient. Default: the whole run.
    out : path, optional
        Write the CSV, plots and report here (``WorkPrecision.write``).
    quick : bool
        Use the case's small grid and base (ignored for what is given).
    progress : callable(dict), optional
        Called with each finished point's record (``done``, ``total``, ...).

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
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"work_precision: jobs must be an integer >= 1, got {jobs!r}")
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
    labels = [(_config_label(p), p.get(TOL_KEY)) for p in points]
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

    executor, where, close = _executor(jobs, scheduler)
    try:
        # reference first: it is the longest run
        records = _gather(ref_tasks + tasks, name, case_file, executor, progress, abort)
        reference_obj = ref_given
        if reference_obj is None:
            reference_obj = _reference_from_runs(
                records, ref_tasks, tols, note, name, case_file, executor, cutoff_hz, win, progress
            )
    except BaseException:
        close(wait=False)
        raise
    close()

    runs = []
    for i, point in enumerate(points):
        rec = records[("grid", i)]
        runs.append(
            {
                "point": point,
                "params": rec["params"],
                "config": _config_label(point),
                TOL_KEY: rec["params"].get(TOL_KEY),
                "status": rec["status"],
                "message": rec["message"],
                "stats": rec["stats"],
                "t": rec["t"],
                "probes": rec["probes"],
            }
        )
    probes, notes = _compared_probes(runs, reference_obj)
    notes = [*defaults["notes"], *notes]
    rows = _rows(runs, reference_obj, probes, grid_keys, win, cutoff_hz)
    wp = WorkPrecision(
        case=name,
        base_params=base_resolved,
        grid_keys=grid_keys,
        runs=runs,
        rows=rows,
        reference=reference_obj,
        probes=probes,
        cutoff_hz=float(cutoff_hz),
        window=win,
        repeat=repeat,
        executor=where,
        elapsed=time.perf_counter() - started,
        notes=tuple(notes),
    )
    if out is not None:
        wp.write(out)
    return wp


def _reference_from_runs(
    records, ref_tasks, tols, note, name, case_file, executor, cutoff_hz, win, progress
) -> Reference:
    """The tightest successful reference run, with its self-convergence.

    ``tols`` are tried tightest first; the self-convergence run is one decade
    looser than the one that succeeded. Runs not yet made are made here.
    """

    have = {key[1]: records[key] for key, _, _ in ref_tasks}
    template = ref_tasks[0][1]

    def get(tol):
        if tol not in have:
            task = (("ref", tol), {**template, TOL_KEY: tol}, 1)
            have[tol] = _gather([task], name, case_file, executor, progress)[task[0]]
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
    check_rtol = check["params"][TOL_KEY]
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
                e = _errors(rec["t"], x, main["t"], main["probes"][p], win, cutoff_hz)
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
            if run["status"] == "ok":
                row.update(
                    _errors(run["t"], run["probes"][p], ref.t, ref.probes[p], win, cutoff_hz)
                )
                if tr is not None and tr is not run:
                    e = _errors(
                        run["t"], run["probes"][p], tr["t"], tr["probes"][p], win, cutoff_hz
                    )
                    row.update(
                        ti_max_rel=e["max_rel"],
                        ti_rms_rel=e["rms_rel"],
                        ti_lp_max_rel=e["lp_max_rel"],
                    )
            if tr is not None:
                d = _errors(tr["t"], tr["probes"][p], ref.t, ref.probes[p], win, cutoff_hz)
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
    L += ["", "## Reference", "", ref.description + ".", ""]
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
    L += [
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
    failed = wp.failed()
    if failed:
        L += ["## Failed points", ""]
        for run in failed:
            msg = run["message"].replace("\n", " ")
            L.append(f"- {run['config']} rtol {_fmt(run['rtol'], '.0e')}: {msg}")
        L.append("")
    if wp.executor != "in-process":
        L += [
            "Timing note: points ran concurrently; runs sharing cores (or hyper-threads) time "
            "slower than alone. Compare costs from a `--jobs 1` run when they matter.",
            "",
        ]
    return "\n".join(L)


def write_plots(wp: WorkPrecision, out) -> list[Path]:
    """One PNG per probe: max relative error vs IDA wall time, log-log.

    Three panels: against the reference (raw; low-passed) and against the
    configuration's own tightest run (time-integration error). One line per
    configuration (colour: the configuration without its formulation; solid:
    ggl, dashed: index3), points labelled by rtol; the dotted line is the
    reference's self-convergence level.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    out = Path(out)
    paths = []
    configs = list(dict.fromkeys(r["config"] for r in wp.runs))
    families = list(dict.fromkeys(_family(r["point"]) for r in wp.runs))
    fam_of = {r["config"]: _family(r["point"]) for r in wp.runs}
    form_of = {r["config"]: r["params"].get("formulation") for r in wp.runs}
    for p in wp.probes:
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), sharex=True)
        panels = (
            (axes[0], "max_rel", "vs reference"),
            (axes[1], "lp_max_rel", f"vs reference, low-passed {wp.cutoff_hz:g} Hz"),
            (axes[2], "ti_max_rel", "time integration: vs own tightest rtol"),
        )
        for ax, metric, title in panels:
            pts = wp.error(p, metric)
            for c in configs:
                sel = [
                    (run["stats"]["wall_time"], max(err, 1e-16), run["rtol"])
                    for run, err in pts
                    if run["config"] == c and math.isfinite(err)
                ]
                if not sel:
                    continue
                sel.sort(key=lambda s: -(s[2] if s[2] is not None else 0))
                x, y, tol = zip(*sel)
                color = f"C{families.index(fam_of[c]) % 10}"
                style = "--" if form_of[c] == "index3" else "-"
                ax.loglog(x, y, style, marker="o", ms=4, label=c, color=color)
                for xi, yi, ti in zip(x, y, tol):
                    if ti is not None:
                        ax.annotate(
                            f"{ti:.0e}",
                            (xi, yi),
                            textcoords="offset points",
                            xytext=(3, 3),
                            fontsize=6,
                            color=color,
                        )
            sc_metric = "max_rel" if metric == "ti_max_rel" else metric
            sc = (wp.reference.self_convergence or {}).get(p)
            if sc and math.isfinite(sc[sc_metric]) and sc[sc_metric] > 0:
                ax.axhline(sc[sc_metric], color="k", ls=":", lw=1, label="reference self-conv.")
            ax.set_title(f"{p}: {title}", fontsize=9)
            ax.set_xlabel("IDA wall time [s]")
            # few ticks: tick layout dominates the cost of these figures
            ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
            ax.yaxis.set_major_locator(LogLocator(base=10, numticks=8))
            for axis in (ax.xaxis, ax.yaxis):
                axis.set_minor_locator(NullLocator())
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel("max |error| / max |reference|")
        axes[2].legend(fontsize=7, loc="best")
        fig.subplots_adjust(left=0.05, right=0.99, bottom=0.12, top=0.92, wspace=0.18)
        path = out / f"wp_{p}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def _family(point: Mapping) -> str:
    return _config_label({k: v for k, v in point.items() if k != "formulation"})
