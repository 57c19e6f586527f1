"""The study's outcome: ``WorkPrecision``, its rows of errors and costs, and its files.

One row per run and probe (``_rows``): errors against the reference, against
the configuration's tightest run and of that run against the reference;
views (``error``, ``pareto``, ``table``) and ``write`` (CSV, plots, report).
"""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

from flexdae.errors import InputError
from flexdae.studies.compare import ERROR_KEYS, errors
from flexdae.studies.grid import TOL_KEY, config_label
from flexdae.studies.io import csv_value
from flexdae.studies.workprecision.points import _STAT_KEYS
from flexdae.studies.workprecision.reference import Reference
from flexdae.studies.workprecision.report import _decade, _fmt, _report

logger = logging.getLogger(__name__)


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
