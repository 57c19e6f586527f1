"""``flexdae stress``: the command-line side of ``flexdae.studies.stress``.

``flexdae.cli.main.build_parser`` calls ``add_stress_command(subparsers)``.

Examples::

    flexdae stress --quick --jobs 2 --out out/stress-quick     # CI: about a minute
    flexdae stress --jobs 2 --out out/stress                   # every sweep (--full)
    flexdae stress slider_crank --sweep tolerance,singular --formulation ggl
    flexdae stress spin_up_beam --timeout 120
    flexdae stress --quick --scheduler tcp://10.0.0.5:8786 --out out/stress-quick
    flexdae stress --quick --jobs 2 --resume out/stress-quick   # after a Ctrl-C

Each point is written as it finishes (``stress.jsonl``, and stress.csv and stress.md
of the points so far); Ctrl-C or SIGTERM stops the points running, writes the
files of the finished ones and exits with 130 or 143; ``--resume OUT`` runs only the
points not yet in OUT.
"""

from __future__ import annotations

from pathlib import Path

from flexdae.cli.common import parse_list, parse_sets
from flexdae.errors import InputError
from flexdae.studies.runner import echo

__all__ = ["add_stress_command", "cmd_stress"]

DEFAULT_OUT = "out/stress"
DEFAULT_CASES = ("slider_crank", "spin_up_beam")  # in flexdae.cases; missing ones skipped


def cmd_stress(args) -> None:
    from flexdae.studies.stress import stress, sweeps_of

    if args.quick and args.full:
        raise InputError("--quick and --full exclude each other")
    cases = [c if c.endswith(".py") else c.replace("-", "_") for c in args.cases or DEFAULT_CASES]
    if args.cases:  # a case named on the command line must exist and declare sweeps
        for case in cases:
            sweeps_of(case)
    base = parse_sets(args.set) or None

    def progress(rec):
        tail = ""
        if rec["status"] != "ok":
            msg = (rec.get("message") or "").strip().splitlines()
            tail = f": {msg[0][:160]}" if msg else ""
        if rec["attempts"] > 1:
            tail += f" (run twice: {rec['retry']})"
        echo(
            f"[{rec['done']}/{rec['total']}] {rec['case']} {rec['sweep']} {rec['label']} "
            f"{rec['formulation']}: {rec['status']} ({rec.get('wall_time', float('nan')):.2f} s)"
            f"{tail}"
        )

    out = Path(args.resume or args.out)
    if args.resume and args.out != DEFAULT_OUT and Path(args.out) != out:
        raise InputError(f"--resume {args.resume} writes to that folder; leave out --out")
    st = stress(
        cases,
        quick=args.quick,
        sweeps=parse_list(args.sweep),
        formulations=parse_list(args.formulation) or ("ggl", "index3"),
        jobs=args.jobs,
        timeout=args.timeout,
        scheduler=args.scheduler,
        base=base,
        progress=progress,
        bar=True,
        out=out,
        resume=bool(args.resume),
    )
    paths = {"csv": out / "stress.csv", "md": out / "stress.md", "png": out / "stress.png"}
    if not paths["png"].exists():
        paths["png"] = None
    print()
    for note in st.notes:
        print(f"note: {note}")
    counts = ", ".join(f"{k} {v}" for k, v in st.by_status().items() if v)
    print(f"{len(st.records)} points in {st.elapsed:.1f} s by {st.executor}: {counts}")
    bad = st.unclean()
    if bad:
        print(f"{len(bad)} points did not end cleanly (see {paths['md']}):")
        for r in bad:
            print(f"  {r['case']} {r['sweep']} {r['label']} {r['formulation']}: {r['status']}")
    png = paths["png"].name if paths["png"] else "no heat map (matplotlib missing)"
    print(f"wrote {paths['csv']}, {paths['md']}, {png}")


def add_stress_command(subparsers) -> None:
    """Register ``stress`` on an argparse subparsers object."""
    s = subparsers.add_parser(
        "stress",
        help="sweeps of stiffness, speed, mesh, modes, end time, tolerance, singular cases",
        description=(
            "Run the cases over one-at-a-time sweeps (both formulations), each point in a "
            "worker process (or on a Dask cluster, --scheduler) with a wall-time limit, and "
            "record for each: status (ok, "
            "solver-error, rejected, unbounded, unclean, timeout, crashed), error message, "
            "wall time, steps, constraint drift, energy balance error and deflection. Writes "
            "stress.csv, stress.md and the heat map stress.png."
        ),
    )
    s.add_argument(
        "cases",
        nargs="*",
        help="slider_crank, spin_up_beam (default both; missing ones skipped) or a case file "
        "that declares STRESS_SWEEPS",
    )
    g = s.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="a few points per sweep, short runs (CI)")
    g.add_argument("--full", action="store_true", help="every sweep point (the default)")
    s.add_argument("--jobs", type=int, default=1, metavar="N", help="parallel worker processes")
    s.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a Dask distributed scheduler instead, e.g. tcp://10.0.0.5:8786",
    )
    s.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="S",
        help="wall-time limit per point [s] (default 60 with --quick, else 300)",
    )
    s.add_argument("--sweep", metavar="LIST", help="only these sweeps, e.g. tolerance,singular")
    s.add_argument("--formulation", metavar="LIST", help="e.g. ggl (default ggl,index3)")
    s.add_argument("--set", action="append", metavar="NAME=VALUE", help="parameter of every point")
    s.add_argument("--out", metavar="DIR", default=DEFAULT_OUT)
    s.add_argument(
        "--resume",
        metavar="OUT",
        help="continue the study in OUT (its --out): run only the points its stress.jsonl lacks",
    )
    s.set_defaults(func=cmd_stress)
