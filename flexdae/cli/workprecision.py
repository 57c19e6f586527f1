"""``flexdae workprecision``: the command-line side of ``flexdae.studies.workprecision``.

``flexdae.cli.main.build_parser`` calls ``add_workprecision_command(subparsers)``.

Examples::

    flexdae workprecision cases/slider_crank.py --quick --jobs 2 --out out/wp-quick
    flexdae workprecision cases/slider_crank.py --jobs 2 --out out/wp
    flexdae workprecision cases/slider_crank.py --coords 1N1C,Nodal --elements 4,8 \\
        --rtol 1e-4,1e-6,1e-8 --set t_end=0.05 --window 0.005
    flexdae workprecision cases/slider_crank.py --reference out/nodal64/probes.csv
    flexdae workprecision cases/slider_crank.py --scheduler tcp://10.0.0.5:8786 --timeout 600
    flexdae workprecision cases/slider_crank.py --quick --resume out/wp-quick  # after Ctrl-C

Each point is written to ``workprecision.jsonl`` as it finishes; Ctrl-C or SIGTERM
stops the points running, writes the CSV and report of the finished ones and exits
with 130 or 143; ``--resume OUT`` (with the same grid options) runs only the points
not yet in OUT.
"""

from __future__ import annotations

import math
from pathlib import Path

from flexdae.cli.common import load_case, parse_list, parse_sets
from flexdae.errors import InputError
from flexdae.studies.runner import echo

__all__ = ["add_workprecision_command", "cmd_workprecision"]

DEFAULT_OUT = "out/workprecision"


def _window(text: str | None):
    if text is None:
        return None
    lo, _, hi = text.partition(":")
    try:
        return (float(lo) if lo else 0.0, float(hi) if hi else None)
    except ValueError:
        raise InputError(f"--window {text!r}: write START[:END] in seconds, e.g. 0.005") from None


def _grid(args, defaults_grid, params) -> object:
    """The case's default grid with the axes given on the command line replaced."""
    axes = {
        "formulation": args.formulation,
        "coords": args.coords,
        "elements": args.elements,
        "rtol": args.rtol,
    }
    given = {k: parse_list(v) for k, v in axes.items() if v is not None}
    unknown = [k for k in given if k not in params]
    if unknown:
        raise InputError(
            f"--{unknown[0]}: the case has no parameter {unknown[0]!r} "
            f"(its parameters: {', '.join(params)})"
        )
    if not given:
        return None
    if not isinstance(defaults_grid, dict):
        return given  # an explicit point list cannot be edited axis-wise: use the axes given
    grid = dict(defaults_grid)
    grid.update(given)
    return grid


def cmd_workprecision(args) -> None:
    from flexdae.studies.workprecision import case_defaults, work_precision

    module = load_case(args.case)
    defaults = case_defaults(module, quick=args.quick)
    grid = _grid(args, defaults["grid"], module.PARAMETERS)
    out = Path(args.resume or args.out)
    if args.resume and args.out != DEFAULT_OUT and Path(args.out) != out:
        raise InputError(f"--resume {args.resume} writes to that folder; leave out --out")

    def progress(rec):
        s = rec["stats"]
        wall = s.get("wall_time", math.nan)
        kind, key = rec["key"]
        what = f"reference rtol {key:g}" if kind == "ref" else _point_label(rec["params"])
        tail = "" if rec["status"] == "ok" else f": {rec['message'].splitlines()[0][:160]}"
        if rec["attempts"] > 1:
            tail += f" (run twice: {rec['retry']})"
        echo(f"[{rec['done']}/{rec['total']}] {what}: {rec['status']}, IDA {wall:.3g} s{tail}")

    wp = work_precision(
        module,
        base_params=parse_sets(args.set),
        grid=grid,
        reference=args.reference,
        jobs=args.jobs,
        scheduler=args.scheduler,
        timeout=args.timeout,
        repeat=args.repeat,
        cutoff_hz=args.cutoff,
        window=_window(args.window),
        quick=args.quick,
        progress=progress,
        bar=True,
        out=out,
        resume=bool(args.resume),
    )
    paths = {
        "csv": out / "workprecision.csv",
        "md": out / "workprecision.md",
        "png": sorted(out.glob("wp_*.png")),
    }
    print()
    print(f"reference: {wp.reference.description}")
    if wp.reference.self_convergence:
        sc = ", ".join(f"{p} {e['max_rel']:.1e}" for p, e in wp.reference.self_convergence.items())
        print(f"reference self-convergence (rtol {wp.reference.check_rtol:g}, max rel): {sc}")
    print(wp.table())
    if wp.failed():
        print(f"{len(wp.failed())} of {len(wp.runs)} points failed (see workprecision.md)")
    print(f"{len(wp.runs)} runs in {wp.elapsed:.1f} s by {wp.executor}")
    pngs = ", ".join(p.name for p in paths["png"]) or "no plots (matplotlib missing)"
    print(f"wrote {paths['csv']}, {paths['md']}, {pngs}")


def _point_label(params: dict) -> str:
    keys = ("formulation", "coords", "elements", "rtol")
    return " ".join(f"{k}={params[k]}" for k in keys if k in params)


def add_workprecision_command(subparsers) -> None:
    """Register ``workprecision`` on an argparse subparsers object."""
    w = subparsers.add_parser(
        "workprecision",
        help="error against run time over formulations, coordinate sets and tolerances",
        description=(
            "Run a case over a grid (formulation x coordinate set x rtol by default), compare "
            "every probe with a converged reference, and write workprecision.csv, one "
            "error-vs-wall-time PNG per probe and workprecision.md (Pareto fronts, reference "
            "self-convergence, discretisation vs time-integration error)."
        ),
    )
    w.add_argument(
        "case", help="case file (cases/slider_crank.py), installed case (slider-crank) or module"
    )
    w.add_argument(
        "--set", action="append", metavar="NAME=VALUE", help="parameter of every run (repeatable)"
    )
    w.add_argument("--out", metavar="DIR", default=DEFAULT_OUT)
    w.add_argument(
        "--resume",
        metavar="OUT",
        help="continue the study in OUT (its --out; give the same grid options): run only "
        "the points its workprecision.jsonl lacks",
    )
    w.add_argument(
        "--quick", action="store_true", help="the case's small grid (a minute or two on 2 cores)"
    )
    w.add_argument("--jobs", type=int, default=1, metavar="N", help="parallel processes")
    w.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a Dask distributed scheduler instead, e.g. tcp://10.0.0.5:8786",
    )
    w.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="S",
        help="wall-time limit per point [s], recorded as timeout (default: none)",
    )
    w.add_argument(
        "--reference", metavar="FILE", help="CSV with columns t and probe names (default: a run)"
    )
    w.add_argument("--repeat", type=int, default=1, metavar="K", help="runs per point (median)")
    w.add_argument("--cutoff", type=float, default=1000.0, metavar="HZ", help="low-pass cut-off")
    w.add_argument(
        "--window", metavar="START[:END]", help="compared time window [s], e.g. 0.005 to skip"
    )
    w.add_argument("--formulation", metavar="LIST", help="grid axis, e.g. index3,ggl")
    w.add_argument("--coords", metavar="LIST", help="grid axis, e.g. 1N1C,Nodal,4N1C")
    w.add_argument("--elements", metavar="LIST", help="grid axis (mesh sizes), e.g. 4,8,16")
    w.add_argument("--rtol", metavar="LIST", help="grid axis, e.g. 1e-3,1e-5,1e-7")
    w.set_defaults(func=cmd_workprecision)
