"""``work_precision``: run a case's grid and its reference, and measure error against cost.

The entry point of the study (see ``flexdae.studies.workprecision``): checks the
options, expands the grid (``case_defaults``), runs the reference and the grid
on one runner, and writes what was finished when interrupted.
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Callable, Mapping
from pathlib import Path

from flexdae.errors import InputError, SolverError
from flexdae.solve import interrupts
from flexdae.solve.interrupts import SignalExit
from flexdae.studies import runner
from flexdae.studies.grid import RTOLS, TOL_KEY, config_label, expand_grid
from flexdae.studies.journal import Journal, SweepInterrupted, arrays
from flexdae.studies.loader import case_table
from flexdae.studies.workprecision.points import JOURNAL, _gather, _in, _journal_key, _warm_up
from flexdae.studies.workprecision.reference import (
    REFERENCE_RTOLS,
    Reference,
    _covers,
    _decade_looser,
    _no_reference,
    _reference_from_runs,
    read_reference,
)
from flexdae.studies.workprecision.results import WorkPrecision, _compared_probes, _rows, _runs_of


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
