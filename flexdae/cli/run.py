"""``flexdae run``: one scene, its probes, results and run record.

Example::

    flexdae run cases/slider_crank.py --set coords=Nodal --out out/nodal --export vtu
    flexdae run cases/slider_crank.py --resume out/nodal                 # continue it
    flexdae run cases/slider_crank.py --resume out/nodal --set t_end=0.2 # and further

With ``--out DIR`` the folder is created and checked before anything is built
(``OutputError`` naming it), and the outputs go there as the run goes:
``results.h5`` (``simulate(save=...)``: appended and flushed to disk every
``--flush-interval`` seconds), ``probes.csv`` (the same rows, appended after
each flush) and ``run.json`` (rewritten at each flush: status ``running``,
the last output time and the rows on disk). A run killed at any moment
leaves the three with every output to their last flush.

Ctrl-C (SIGINT) or SIGTERM stops the integration at its next step
(``flexdae.solve.interrupts``): the files get the outputs to there and
``run.json`` the status ``interrupted``; one line is printed and the exit
code is 130 (SIGINT) or 143 (SIGTERM). A second Ctrl-C aborts at once (the
files keep their last flush). ``--resume DIR`` continues the run recorded in
DIR (its case parameters from ``run.json``) from the last output of its
``results.h5`` to the case's t_end, or to a new one given with ``--set
t_end=``, and appends to the same three files.
"""

from __future__ import annotations

import inspect
import io
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from flexdae.cli.common import load_case, parse_sets, progress_callback, versions
from flexdae.errors import InputError, OutputError, RunInterrupted, SolverError
from flexdae.solve import interrupts
from flexdae.studies.loader import case_name

__all__ = [
    "RunFiles",
    "add_run_command",
    "cmd_run",
    "prepare_out",
    "run_case",
    "summary_text",
]

FILES = ("probes.csv", "results.h5", "run.json")


def prepare_out(out: Path, what: str = "--out") -> Path:
    """Create the output folder ``out`` (and its parents) and check that a file can be
    written in it; OutputError naming it otherwise. Run before anything is built."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".flexdae-write-test-"):
            pass
    except OSError as exc:
        raise OutputError(
            f"{what} {str(out)!r}: cannot create the folder or write in it "
            f"({exc.strerror or exc}); choose a folder you can write"
        ) from None
    return out


def _replace_text(path: Path, text: str) -> None:
    """Write ``path`` whole (a temporary file renamed over it: never half written)."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _csv_rows(t, probes: dict) -> str:
    data = np.column_stack([np.asarray(t)] + [np.asarray(v) for v in probes.values()])
    buf = io.StringIO()
    np.savetxt(buf, data, delimiter=",", fmt="%.12g")
    return buf.getvalue()


class RunFiles:
    """``probes.csv`` and ``run.json`` of a run in ``out``, written as it goes.

    ``on_flush(chunk)`` (``simulate``'s on_flush, after ``results.h5`` has the rows)
    appends the chunk's probes to ``probes.csv`` and rewrites ``run.json``;
    ``finish(results, ...)`` writes the final ``run.json``. A resumed run starts from
    the ``run.json`` of the run it continues (its segments are kept).
    """

    def __init__(self, out: Path, module, params: dict, previous: dict | None = None):
        self.out, self.module = out, module
        self.csv = out / "probes.csv"
        self.json = out / "run.json"
        self.rows = 0
        self.t_reached = math.nan
        self.probes: dict = {}  # probe name -> list of chunks (for the summary)
        self.info = {
            "case": module.__name__,
            "parameters": params,
            "versions": versions(),
            "status": "running",
            "complete": False,
            "t_reached": None,
            "outputs": 0,
            "segments": list((previous or {}).get("segments", [])),
        }
        self.started = time.perf_counter()
        self.info["segments"].append({"t_start": None, "status": "running"})

    def start(self) -> None:
        self._write_json()

    def restart_csv(self, results) -> None:
        """``probes.csv`` again from the results the run resumes from (all their rows)."""
        probes = self.module.probes(results)
        header = ",".join(["t", *probes])
        _replace_text(self.csv, header + "\n" + _csv_rows(results.t, probes))
        self._keep(results.t, probes)

    def _keep(self, t, probes: dict) -> None:
        for k, v in probes.items():
            self.probes.setdefault(k, []).append(np.asarray(v))
        self.rows += len(t)
        self.t_reached = float(t[-1])
        seg = self.info["segments"][-1]
        if seg["t_start"] is None:
            seg["t_start"] = float(t[0])

    def on_flush(self, chunk) -> None:
        """Append the probes of ``chunk`` (new output times) and rewrite run.json."""
        probes = self.module.probes(chunk)
        try:
            new = not self.csv.exists() or self.rows == 0
            with open(self.csv, "w" if new else "a") as f:
                if new:
                    f.write(",".join(["t", *probes]) + "\n")
                f.write(_csv_rows(chunk.t, probes))
                f.flush()
                os.fsync(f.fileno())
        except OSError as exc:
            raise OutputError(f"writing {str(self.csv)!r} failed ({exc})") from None
        self._keep(chunk.t, probes)
        self._write_json()

    def all_probes(self) -> dict:
        return {k: np.concatenate(v) for k, v in self.probes.items()}

    def finish(self, results, *, status: str, message: str) -> None:
        """The final run.json: how the run ended and its statistics."""
        seg = self.info["segments"][-1]
        seg.update(status=status, t_reached=self.t_reached, steps=results.stats.get("steps"))
        self.info.update(
            status=status,
            complete=True,
            success=status == "reached_t_end",
            message=message,
            stats=results.stats,
            wall_time_total=time.perf_counter() - self.started,
        )
        self._write_json()

    def _write_json(self) -> None:
        self.info["t_reached"] = None if math.isnan(self.t_reached) else self.t_reached
        self.info["outputs"] = self.rows
        try:
            _replace_text(self.json, json.dumps(self.info, indent=2, default=float))
        except OSError as exc:
            raise OutputError(f"writing {str(self.json)!r} failed ({exc})") from None


def _accepts(module, name: str) -> bool:
    return name in inspect.signature(module.run).parameters


def run_case(
    module,
    params: dict,
    out: Path | None,
    *,
    quiet=False,
    resume: dict | None = None,
    flush_interval: float | None = None,
) -> dict:
    """Run a case; write probes.csv, results.h5 and run.json to ``out`` as it goes.

    Returns ``{"results", "probes", "info", "interrupted"}``; ``interrupted`` is the
    ``RunInterrupted`` of a run a signal stopped (its files written), else None.
    ``resume``: the ``run.json`` of the run in ``out`` to continue (``--resume``).
    A SolverError is raised after the files hold the partial outputs.
    """
    from flexdae.post.results import Results
    from flexdae.scene import resolve

    if out is not None:
        prepare_out(out)
    p = resolve(module.PARAMETERS, params, case_name(module))
    streamed = out is not None and _accepts(module, "simulate_options")
    if resume is not None and not streamed:
        raise InputError(
            f"--resume: the case {case_name(module)}'s run() takes no simulate_options, which "
            "resuming needs (the cases of this repository take them)"
        )
    files = RunFiles(out, module, p, resume) if out is not None else None
    options = {}
    if streamed:
        options = {"save": out / "results.h5", "on_flush": files.on_flush}
        if flush_interval is not None:
            options["flush_interval"] = flush_interval
        if resume is not None:
            start = Results.load(out / "results.h5")
            files.restart_csv(start)
            files.info["segments"][-1]["t_start"] = float(start.t[-1])
            options["initial"] = out / "results.h5"
    if files is not None:
        files.start()
    kwargs = {"simulate_options": options} if options else {}
    cb, bar = (None, None) if quiet else progress_callback(float(p.get("t_end", 1.0)))
    if cb is not None and _accepts(module, "progress"):
        kwargs["progress"] = cb
    t0 = time.perf_counter()
    interrupted = error = None
    try:
        res = module.run(**p, **kwargs)
    except RunInterrupted as exc:
        if exc.results is None:
            raise
        res, interrupted = exc.results, exc
    except SolverError as exc:
        if exc.results is None or files is None:
            raise
        res, error = exc.results, exc
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    if files is not None:
        # a signal while the last files are written waits for them (then it is raised)
        with interrupts.catch_interrupts():
            if not streamed:  # written at the end, as the run's own files
                res.save(out / "results.h5")
                files.rows = 0
                files.on_flush(res)
            files.finish(res, status=res.status.value, message=res.message)
    probes = files.all_probes() if files is not None else module.probes(res)
    info = {
        "case": module.__name__,
        "parameters": p,
        "versions": versions(),
        "stats": res.stats,
        "wall_time_total": wall,
        "success": res.success,
        "status": res.status.value,
        "message": res.message,
    }
    if files is not None:
        info = files.info
    if error is not None:
        raise error
    return {"results": res, "probes": probes, "info": info, "interrupted": interrupted}


def summary_text(run: dict) -> str:
    res, probes, info = run["results"], run["probes"], run["info"]
    lines = [res.summary(), f"parameters: {json.dumps(info['parameters'], default=str)}"]
    lines.append(f"{'probe':20s} {'min':>12s} {'max':>12s} {'rms':>12s}")
    for k, v in probes.items():
        v = np.asarray(v)
        lines.append(f"{k:20s} {v.min():12.5g} {v.max():12.5g} {np.sqrt(np.mean(v**2)):12.5g}")
    return "\n".join(lines)


def _resumed(args, module) -> tuple[Path, dict, dict]:
    """The folder, run.json and parameters of ``--resume DIR`` (``--set t_end`` only)."""
    from flexdae.post.results import peek

    out = Path(args.resume)
    if args.out and Path(args.out).resolve() != out.resolve():
        raise InputError(f"--resume {args.resume} writes to that folder; leave out --out")
    record = out / "run.json"
    try:
        info = json.loads(record.read_text())
        params = dict(info["parameters"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(
            f"--resume {args.resume!r}: no readable run record {str(record)!r} ({exc}); give "
            "the --out folder of an earlier flexdae run"
        ) from None
    # by the module's own name: a run of cases/slider_crank.py recorded before the cases
    # were installed as flexdae.cases says "slider_crank" or "cases.slider_crank"
    if str(info.get("case")).rpartition(".")[2] != case_name(module):
        raise InputError(
            f"--resume {args.resume!r}: that run is of case {info.get('case')!r}, not "
            f"{case_name(module)!r}"
        )
    sets = parse_sets(args.set)
    other = sorted(k for k in sets if k != "t_end")
    if other:
        raise InputError(
            f"--resume continues the same run: --set {other[0]} cannot change; only t_end can "
            "(start a new run with --out for other parameters)"
        )
    params.update(sets)
    last = peek(out / "results.h5")["t"]
    t_end = float(params.get("t_end", math.inf)) if "t_end" not in sets else float(sets["t_end"])
    if last.size and t_end <= last[-1] * (1 + 1e-12):
        raise InputError(
            f"--resume {args.resume!r}: the run already reached t = {last[-1]:.9g} s "
            f"(t_end {t_end:g} s); give a later --set t_end=... to continue it"
        )
    return out, info, params


def cmd_run(args) -> int:
    module = load_case(args.case)
    if args.resume:
        out, previous, params = _resumed(args, module)
    else:
        out, previous, params = (Path(args.out) if args.out else None), None, parse_sets(args.set)
    if args.export and out is None:
        raise InputError("--export needs --out DIR")
    run = run_case(module, params, out, resume=previous, flush_interval=args.flush_interval)
    stop = run["interrupted"]
    if stop is not None:
        res = run["results"]
        where = (
            f"wrote {out}: {', '.join(FILES)}; resume with: flexdae run {args.case} --resume {out}"
            if out is not None
            else "nothing written (no --out)"
        )
        print(
            f"flexdae: interrupted by {stop.signal} at t = {res.t[-1]:.6g} s "
            f"({res.stats.get('steps')} steps); {where}",
            file=sys.stderr,
        )
        return interrupts.exit_code(interrupts.signal.Signals[stop.signal])
    print(summary_text(run))
    if args.export:
        from flexdae.post.export import export_case

        if not run["results"].stats.get("outputs_held", True):
            raise InputError(
                "--export: the outputs were too large to hold in memory (streamed to "
                f"{out / 'results.h5'} only); export a run with a larger dt_out"
            )

        pvd = export_case(run["results"], module, run["info"]["parameters"], out, every=args.every)
        print(f"exported {pvd}")
    if out is not None:
        print(f"wrote {out / 'probes.csv'}, {out / 'results.h5'}, {out / 'run.json'}")
    return 0


def add_run_command(subparsers) -> None:
    """Register ``run`` on an argparse subparsers object."""
    r = subparsers.add_parser(
        "run", help="run one scene and write probes.csv, results.h5, run.json"
    )
    r.add_argument(
        "case", help="case file (cases/slider_crank.py), installed case (slider-crank) or module"
    )
    r.add_argument("--set", action="append", metavar="NAME=VALUE", help="scene parameter")
    r.add_argument("--out", metavar="DIR")
    r.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the run in DIR (its --out) from its last output, appending to its files",
    )
    r.add_argument(
        "--flush-interval",
        type=float,
        default=None,
        metavar="S",
        help="seconds between two flushes of the outputs to --out (default 10)",
    )
    r.add_argument("--export", choices=["vtu"], help="also export deformed meshes")
    r.add_argument("--every", type=int, default=1, help="export every N-th output time")
    r.set_defaults(func=cmd_run)
