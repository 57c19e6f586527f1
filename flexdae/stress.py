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
  energy balance error (``flexdae.energy.energy_balance``, with its
  quadrature-error estimate at the output spacing) and the largest elastic
  deflection relative to the body length.

Every point runs in its own worker process (forked from this one, so the
compiled residual is shared), at most ``jobs`` at a time; a point that
exceeds the wall-time limit is killed and recorded as ``timeout``, a worker
that dies is recorded as ``crashed``: one point never loses the sweep.
``Stress.write(out)`` writes ``stress.csv``, ``stress.md`` (one table per
sweep, the reproduction command of every point that did not end cleanly)
and ``stress.png`` (a heat map per sweep: formulation x value, colour log10 of
the position drift / body length or of the energy error, failed points
lettered). Nothing here prints; ``flexdae.cli_stress`` does.
"""

from __future__ import annotations

import csv
import importlib
import json
import logging
import math
import multiprocessing as mp
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import wait
from pathlib import Path

import numpy as np

from flexdae.errors import FlexdaeError, InputError, SolverError
from flexdae.workprecision import _csv_value as _csv

__all__ = [
    "BOUND",
    "CASES",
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

_ROD = 0.3048  # m, the slider-crank's rod (cases/slider_crank.py ROD_LENGTH)
_REV = 0.025  # s, one crank revolution at 2400 rpm
_E_ROD = 2.0e11  # Pa
_E_SCALES = (1e-2, 1e-1, 1.0, 1e1, 1e2, 1e3, 1e4)


def _rev(rpm: float) -> float:
    return 60.0 / rpm


# Sweeps per case: name -> list of (label, parameter overrides). Full and quick
# lists; each point runs with every formulation. "size" is the body length
# the drifts and deflections are measured against.
CASES: dict[str, dict] = {
    "slider_crank": {
        "module": "cases.slider_crank",
        "size": _ROD,
        "base": {"coords": "1N1C", "t_end": _REV, "dt_out": 1e-4, "rtol": 1e-6},
        "full": {
            "stiffness": [(f"E x {s:g}", {"youngs_modulus": _E_ROD * s}) for s in _E_SCALES],
            "speed": [
                (f"{r:g} rpm", {"rpm": float(r), "t_end": _rev(r), "dt_out": _rev(r) / 250})
                for r in (300, 1000, 2400, 5000, 10000)
            ],
            "mesh": [(f"{n} el", {"elements": n}) for n in (4, 8, 16, 32, 64, 128)],
            "mesh_nodal": [
                (f"Nodal {n} el", {"coords": "Nodal", "elements": n})
                for n in (4, 8, 16, 32, 64, 128)
            ],
            # 32 elements, simply supported: 2 x 33 - 3 = 63 DOFs with mass, so up to
            # 62 normal modes plus the constraint mode fit
            "modes": [
                (f"{k}N1C", {"coords": f"{k}N1C", "elements": 32}) for k in (1, 2, 4, 8, 16, 32)
            ],
            "end_time": [(f"{k} rev", {"t_end": k * _REV, "dt_out": 1e-4}) for k in (1, 10, 100)],
            "tolerance": [
                (f"{r:g}", {"rtol": r}) for r in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
            ],
            "singular": [
                ("Lc = 0.99 Lr", {"crank_length": 0.99 * _ROD}),
                ("Lc = Lr", {"crank_length": _ROD}),
                ("Lc = Lr, Nodal", {"crank_length": _ROD, "coords": "Nodal"}),
                ("Lc = Lr from pi/2", {"crank_length": _ROD, "crank_angle0": math.pi / 2}),
            ],
            "toggle": [
                (f"start {name}", {"crank_angle0": a})
                for name, a in (
                    ("0", 0.0),
                    ("pi/2", math.pi / 2),
                    ("pi", math.pi),
                    ("3pi/2", 1.5 * math.pi),
                )
            ],
        },
        "quick": {
            "stiffness": [(f"E x {s:g}", {"youngs_modulus": _E_ROD * s}) for s in (1e-2, 1.0, 1e4)],
            "speed": [
                (f"{r:g} rpm", {"rpm": float(r), "t_end": _rev(r), "dt_out": _rev(r) / 250})
                for r in (300, 10000)
            ],
            "mesh": [(f"{n} el", {"elements": n}) for n in (4, 64)],
            "mesh_nodal": [("Nodal 4 el", {"coords": "Nodal", "elements": 4, "t_end": _REV / 4})],
            "modes": [(f"{k}N1C", {"coords": f"{k}N1C", "elements": 32}) for k in (1, 8)],
            "end_time": [(f"{k} rev", {"t_end": k * _REV}) for k in (1, 4)],
            "tolerance": [(f"{r:g}", {"rtol": r}) for r in (1e-3, 1e-9)],
            "singular": [
                ("Lc = Lr", {"crank_length": _ROD}),
                ("Lc = Lr from pi/2", {"crank_length": _ROD, "crank_angle0": math.pi / 2}),
            ],
            "toggle": [("start pi", {"crank_angle0": math.pi})],
        },
    },
    "spin_up_beam": {
        # Kane's beam, L = 10 m; base: the case's default coordinates, 5 s of the
        # 15 s spin-up (the linear model diverges above 1.86 rad/s only later)
        "module": "cases.spin_up_beam",
        "size": 10.0,
        "base": {"t_end": 5.0, "dt_out": 0.01},
        "full": {
            "speed": [
                (f"{w:g} rad/s", {"spin_rate": w, "spin_up_time": 2.0})
                for w in (1.0, 2.0, 4.0, 10.0, 20.0)
            ],
            "stiffening": [
                (
                    f"{w:g} rad/s {'stiff' if g else 'linear'}",
                    {"spin_rate": w, "spin_up_time": 2.0, "geometric_stiffening": g},
                )
                for w in (1.0, 4.0, 10.0)
                for g in (True, False)
            ],
            "mesh": [(f"{n} el", {"elements": n}) for n in (4, 10, 20, 40)],
            "modes": [(c, {"coords": c}) for c in ("1N", "3N", "5N", "9N", "Nodal")],
            "end_time": [(f"{t:g} s", {"t_end": t}) for t in (5.0, 20.0, 100.0)],
            "tolerance": [(f"{r:g}", {"rtol": r}) for r in (1e-3, 1e-4, 1e-5, 1e-6, 1e-8, 1e-10)],
        },
        "quick": {
            "stiffening": [
                (
                    f"10 rad/s {'stiff' if g else 'linear'}",
                    {"spin_rate": 10.0, "t_end": 8.0, "geometric_stiffening": g},
                )
                for g in (True, False)
            ],
            "modes": [(c, {"coords": c}) for c in ("3N", "Nodal")],
            "tolerance": [(f"{r:g}", {"rtol": r}) for r in (1e-3, 1e-7)],
        },
    },
}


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
    spec = CASES.get(case, {}).get("module", case)
    try:
        return importlib.import_module(spec)
    except ImportError as e:
        raise InputError(f"stress: case {case!r} ({spec}) cannot be imported: {e}") from None


def points_for(
    case: str,
    *,
    quick: bool = False,
    sweeps=None,
    formulations=FORMULATIONS,
    base: dict | None = None,
) -> list[Point]:
    """The points of a case's sweeps (``CASES[case]``), each with every formulation.

    Overrides of parameters the case does not declare are dropped (a case that
    has no ``crank_length`` skips that sweep's point), so a sweep table can
    run against an older case file.
    """
    if case not in CASES:
        raise InputError(f"stress: no sweeps for case {case!r} (cases: {sorted(CASES)})")
    spec = CASES[case]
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

    size = CASES.get(point.case, {}).get("size", 1.0)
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
    if rec["status"] == "ok" and (rec["finite"] is False or not rec["deflection"] < BOUND):
        rec["status"] = "unbounded"
        rec["message"] = (
            f"reached t_end but max deflection / length = {rec['deflection']:.3g} "
            f"(bound {BOUND}) or non-finite values (finite: {rec['finite']})"
        )
    rec["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return rec


def _child(conn, point: Point) -> None:
    try:
        rec = run_point(point)
    except BaseException as exc:  # noqa: BLE001 - report, then let the process end
        rec = {"status": "unclean", "error_type": type(exc).__name__, "message": repr(exc)}
    try:
        conn.send(rec)
    finally:
        conn.close()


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
        "size": CASES.get(point.case, {}).get("size", 1.0),
    }


def _context():
    methods = mp.get_all_start_methods()
    return mp.get_context("fork" if "fork" in methods else "spawn")


def run_points(
    points: list[Point],
    *,
    jobs: int = 1,
    timeout: float = 300.0,
    progress: Callable[[dict], None] | None = None,
    warm_up: bool = True,
) -> list[dict]:
    """Run ``points`` in worker processes, at most ``jobs`` at a time.

    Each point gets ``timeout`` seconds of wall time; then its process is
    killed and the point recorded as ``timeout``. A process that ends without
    sending its record is ``crashed`` (exit code in the message). Records come
    back in the order of ``points``. ``warm_up`` first runs each case briefly
    in this process, so that forked workers inherit the compiled residual
    (measured: 2.7 s of numba loading per fresh worker otherwise).
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"stress: jobs must be an integer >= 1, got {jobs!r}")
    if not (isinstance(timeout, int | float) and timeout > 0 and math.isfinite(timeout)):
        raise InputError(f"stress: timeout must be a positive number of seconds, got {timeout!r}")
    ctx = _context()
    if warm_up and ctx.get_start_method() == "fork":
        _warm_up(sorted({p.case for p in points}))
    todo = list(enumerate(points))
    running: dict = {}  # conn -> (index, point, process, start)
    records: dict[int, dict] = {}
    n = len(points)

    def finish(i, rec):
        records[i] = rec
        if progress is not None:
            progress({**rec, "done": len(records), "total": n})

    while todo or running:
        while todo and len(running) < jobs:
            i, point = todo.pop(0)
            r, w = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(w, point), daemon=True)
            proc.start()
            w.close()
            running[r] = (i, point, proc, time.perf_counter())
        now = time.perf_counter()
        next_deadline = min(start + timeout for _, _, _, start in running.values())
        ready = wait(list(running), timeout=max(0.0, next_deadline - now))
        for conn in ready:
            i, point, proc, start = running.pop(conn)
            try:
                rec = conn.recv()
            except (EOFError, OSError):
                proc.join(5)
                rec = _blank(
                    point,
                    "crashed",
                    f"worker process ended without a record (exit code {proc.exitcode})",
                    time.perf_counter() - start,
                )
            conn.close()
            proc.join(5)
            finish(i, rec)
        now = time.perf_counter()
        for conn, (i, point, proc, start) in list(running.items()):
            if now - start >= timeout:
                proc.kill()
                proc.join(5)
                conn.close()
                del running[conn]
                finish(i, _blank(point, "timeout", f"killed after {timeout:g} s", now - start))
    return [records[i] for i in range(n)]


def _warm_up(cases) -> None:
    """Compile the residual once here, so forked workers start warm."""
    for case in cases:
        if case not in CASES:
            continue
        try:
            module = _case_module(case)
            base = dict(CASES[case]["base"])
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
    """

    records: list
    quick: bool
    jobs: int
    timeout: float
    elapsed: float
    notes: tuple = field(default_factory=tuple)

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

    def write(self, out) -> dict:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"csv": self.to_csv(out / "stress.csv")}
        md = out / "stress.md"
        md.write_text(self.report())
        paths["md"] = md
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
    base: dict | None = None,
    progress: Callable[[dict], None] | None = None,
) -> Stress:
    """Run the stress sweeps of ``cases``.

    Parameters
    ----------
    cases : sequence of str
        Keys of ``CASES`` (``"slider_crank"``, ``"spin_up_beam"``); a case that
        cannot be imported is skipped with a note.
    quick : bool
        A handful of points per sweep, short runs (CI: about a minute on 2 cores).
    sweeps : sequence of str, optional
        Only these sweeps (names as in ``CASES[case]["full"]``).
    formulations : sequence of str
    jobs : int
        Worker processes run at the same time.
    timeout : float, optional
        Per-point wall-time limit [s]; default 60 (quick) or 300.
    base : dict, optional
        Parameters of every point (the sweeps override them).
    progress : callable(record), optional
        Called after each point with its record plus ``done`` and ``total``.
    """
    if isinstance(cases, str):
        cases = [cases]
    timeout = (60.0 if quick else 300.0) if timeout is None else timeout
    t0 = time.perf_counter()
    points, notes, used = [], [], []
    if sweeps is not None:
        known = {s for c in cases if c in CASES for s in CASES[c]["full"]}
        missing = [s for s in sweeps if s not in known]
        if missing:
            raise InputError(
                f"stress: no case has a sweep {missing[0]!r} (sweeps: {', '.join(sorted(known))})"
            )
    for case in cases:
        mine = sweeps
        if sweeps is not None and case in CASES:
            mine = [s for s in sweeps if s in CASES[case]["full"]]
            if not mine:
                notes.append(f"{case}: has none of the sweeps {', '.join(sweeps)}")
                continue
        try:
            pts = points_for(case, quick=quick, sweeps=mine, formulations=formulations, base=base)
        except InputError as exc:
            if "cannot be imported" in str(exc):
                notes.append(f"{case}: skipped ({exc})")
                continue
            raise
        points += pts
        used.append(case)
    records = run_points(points, jobs=jobs, timeout=timeout, progress=progress)
    return Stress(records, quick, jobs, timeout, time.perf_counter() - t0, tuple(notes))


# -- report ----------------------------------------------------------------------------------
def reproduction(rec: dict) -> str:
    """The ``flexdae run`` command line of a point."""
    module = CASES.get(rec["case"], {}).get("module", rec["case"])
    path = module.replace(".", "/") + ".py"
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
        f"{len(st.records)} points ({'quick' if st.quick else 'full'}), {st.jobs} worker(s), "
        f"per-point limit {st.timeout:g} s, {st.elapsed:.1f} s in all.",
        "",
        "Status counts: " + ", ".join(f"{k} {v}" for k, v in counts.items() if v) + ".",
        "",
        "Statuses: ok (reached t_end, deflection below "
        f"{BOUND} x body length, finite); solver-error (clean SolverError with partial "
        "results); rejected (a FlexdaeError before integration); unbounded (reached t_end "
        "with an unbounded or non-finite answer); unclean (not a FlexdaeError); timeout; "
        "crashed. Drift: max |Phi| / body length and max |Phi_q v + Phi_t| [m/s]; energy: "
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


_LETTER = {
    "solver-error": "S",
    "rejected": "R",
    "unbounded": "B",
    "unclean": "U",
    "timeout": "T",
    "crashed": "C",
}


def write_heatmap(st: Stress, path) -> Path | None:
    """Heat map: a row per (case, sweep), columns drift and energy error, cells
    formulation x sweep value with their log10; failed points grey, lettered."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    groups = {}
    for r in st.records:
        groups.setdefault((r["case"], r["sweep"]), []).append(r)
    if not groups:
        return None
    metrics = (
        ("drift_position_rel", "log10 max |Phi| / body length", -12, -2),
        ("energy_error", "log10 energy balance error", -10, 0),
    )
    fig, axes = plt.subplots(
        len(groups),
        2,
        figsize=(13, 1.25 * len(groups) + 1.6),
        squeeze=False,
        constrained_layout=True,
    )
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.85")
    images = [None, None]
    for g, ((case, sweep), recs) in enumerate(groups.items()):
        labels = list(dict.fromkeys(r["label"] for r in recs))
        forms = list(dict.fromkeys(r["formulation"] for r in recs))
        for m, (key, _title, lo, hi) in enumerate(metrics):
            ax = axes[g, m]
            Z = np.full((len(forms), len(labels)), np.nan)
            text = {}
            for r in recs:
                i, j = forms.index(r["formulation"]), labels.index(r["label"])
                v = r.get(key)
                ok = r["status"] == "ok" and isinstance(v, float) and math.isfinite(v) and v > 0
                if ok:
                    Z[i, j] = math.log10(v)
                    text[(i, j)] = (f"{Z[i, j]:.1f}", "normal")
                else:
                    text[(i, j)] = (_LETTER.get(r["status"], "-"), "bold")
            images[m] = ax.imshow(
                np.ma.masked_invalid(Z), cmap=cmap, vmin=lo, vmax=hi, aspect="auto"
            )
            for (i, j), (s, weight) in text.items():
                ax.text(j, i, s, ha="center", va="center", fontsize=7, weight=weight, color="k")
            ax.set_xticks(range(len(labels)), labels, fontsize=7)
            ax.set_yticks(range(len(forms)), forms, fontsize=7)
            ax.set_title(f"{case}: {sweep}", fontsize=8)
    for m, (_, title, _, _) in enumerate(metrics):
        fig.colorbar(
            images[m], ax=axes[:, m].tolist(), orientation="horizontal", shrink=0.8, label=title
        )
    fig.suptitle(
        "flexdae stress (grey: S solver error, R rejected, B unbounded, U unclean, T timeout, "
        "C crashed)",
        fontsize=9,
    )
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
