"""Benchmark of issue 6: the paper's slider-crank at 2400 rpm, cost, accuracy and scaling.

Not a test (nothing here runs in the test suite). Every number printed is
measured in the run, on this machine; speed targets are judged as ratios
measured in the same run.

What is measured
----------------
(a) The paper's configurations: coordinate sets 1N1C and Nodal on the
    paper's 4-element rod, both formulations (ggl, index3), rtol 1e-6,
    ``initial="quasi-static"``, dt_out 1e-4 s, over 0.1 s (4 revolutions).
    For each: wall time (``Results.stats["wall_time"]``, the IDA integration,
    median of ``--repeat`` runs, min-max shown), the whole ``simulate`` call
    (``total``: build, consistent start, integration, post-processing),
    steps, residual calls, Jacobian calls, and the error against the
    converged reference: max abs and max relative (to the reference's
    amplitude) of the probes ``mid_y_local`` and ``reaction_y_local``, the
    latter also low-passed (``flexdae.studies.workprecision``'s zero-phase
    Butterworth filter at its default cut-off, the filter edges skipped).
    The errors are ``flexdae.studies.compare.errors``; the reference is
    ``flexdae.studies.workprecision``'s default reference of the slider-crank (its
    reference overrides: 4N1C on 16 elements, ggl) at the tightest of its
    ``REFERENCE_RTOLS`` (1e-10) that succeeds, run by ``workprecision``'s
    own point runner with the same start, output times and t_end, computed
    once and cached in ``benchmarks/.cache/`` (by default with the old code,
    a fixed commit, so the cache stays valid while the new code changes;
    ``--reference-code new`` to use the working tree, ``--refresh-reference``
    to recompute). The rigid slider-crank (extra rows) shows the fixed cost
    of the solver loop.
    The same configurations also run with the code from before the speed
    work (the worktree ``--old``, default /tmp/flexdae_old at commit
    2ceb329), in the same run, interleaved with the new runs, and the table
    gives old/new wall-time ratios and the new-vs-old probe difference.
(b) Scaling (Nodal, ``--scaling-formulation``, default ggl): wall time,
    steps, wall per step, residual and Jacobian calls, and the time of one
    call of the residual and of the Jacobian that ``simulate`` hands to IDA
    (captured by wrapping ``sksundae.ida.IDA`` in a short extra run, so
    whatever backend built them), timed separately on the initial state,
    with the share of the wall time they account for (the rest is IDA's
    linear algebra and loop), for 4, 8, 16, 32, 64, 128 rod elements; the
    same for the coordinate sets kN1C, k = 1..16, on 32 elements. The
    larger meshes run
    over a shorter t_end (column ``t_end``): the step size of the Nodal
    model shrinks with the mesh (its axial vibration), so the quantity
    compared across meshes is the cost per step. Table and log-log plot
    (``--out``/bench_slider_crank_scaling.png); all numbers also in
    ``--out``/bench_slider_crank.json.
(c) Targets, PASS/FAIL with the measured ratio:
    - Nodal cost per step linear in the element count from 16 to 128:
      (wall/step at 128) / (wall/step at 16) / 8 <= 1;
    - 1N1C over 0.1 s at rtol 1e-6 under 0.1 s wall, each formulation;
    - 4-element Nodal over 0.1 s under 1 s wall, each formulation;
    - the configurations (a) at least 3x faster than the old code, each
      (old/new median wall; a lower bound if the old run hit its budget).
    "wall" is always ``Results.stats["wall_time"]`` (the integration); the
    whole call is the ``total`` column of (a). Only the first repeat pays
    one-time costs inside the process (e.g. loading compiled kernels), so
    one-repeat figures (--quick) are pessimistic for the new code.

Every configuration runs in its own process (``_bench_worker.py``, which
reports JSON lines) with a time budget (``--budget`` seconds for all its
repeats): a run killed at its budget prints ``timeout`` (with how far it
got), and repeats that would not fit are skipped (the count is shown).
Options the new code may gain are used when it accepts them
(``--prefer NAME=VALUE``, default ``linsolver=auto``) and dropped otherwise,
for each code separately; the header says what each side ran with.

How to run
----------
Once, the old code (read-only worktree of the commit before the speed work)::

    git worktree add --detach /tmp/flexdae_old 2ceb329

then, from the repository root::

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 PYTHONPATH=. \\
        .venv/bin/python benchmarks/bench_slider_crank.py            # full
    ... benchmarks/bench_slider_crank.py --quick                     # smoke run

``--quick``: 1 repeat, meshes 4-32 and k in 1, 2, 4, 8, a 90 s budget
(the (a) configurations still over 0.1 s, so the targets are judged, on
one repeat). ``--parts a,b`` selects parts (c judges what was measured);
``--no-old`` skips the old code. The first run computes the reference
(several minutes; ``--reference-budget``). Run on an otherwise idle machine: the
script runs one configuration at a time, but it cannot stop other jobs
from sharing the cores (the load average is printed at start and end).
"""

from __future__ import annotations

import argparse
import hashlib
import inspect
import json
import math
import os
import platform
import re
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
WORKER = HERE / "_bench_worker.py"
OLD_COMMIT = "2ceb329"
PROBES = ("mid_y_local", "reaction_y_local")
FORMULATIONS = ("ggl", "index3")
ELEMENTS = (4, 8, 16, 32, 64, 128)
MODES = tuple(range(1, 17))
QUICK_ELEMENTS = (4, 8, 16, 32)
QUICK_MODES = (1, 2, 4, 8)
MODES_MESH = 32
SCALING_T_END = 0.01  # [s] up to 16 elements; 0.01 * 16 / n beyond
LINEAR_FROM, LINEAR_TO = 16, 128
TARGET_1N1C, TARGET_NODAL4, TARGET_SPEEDUP = 0.1, 1.0, 3.0  # [s], [s], old/new


# -- running one configuration in a subprocess -------------------------------------
@dataclass
class Outcome:
    """What a worker reported (see _bench_worker.py)."""

    status: str  # "ok" | "timeout" | "error"
    message: str = ""
    info: dict = field(default_factory=dict)
    calls: dict | None = None
    repeats: list = field(default_factory=list)
    probes: dict | None = None
    progress: dict | None = None
    reference: dict | None = None
    elapsed: float = math.nan

    def stat(self, key):
        """The first repeat's value of a deterministic stat (steps, calls, ...)."""
        return self.repeats[0].get(key) if self.repeats else None

    def median(self, key="wall_time") -> float:
        vals = [r[key] for r in self.repeats if key in r]
        return float(statistics.median(vals)) if vals else math.nan

    def spread(self, key="wall_time") -> tuple[float, float]:
        vals = [r[key] for r in self.repeats if key in r]
        return (min(vals), max(vals)) if vals else (math.nan, math.nan)

    @property
    def timed(self) -> bool:
        return bool(self.repeats)


def run_worker(spec: dict, code_root: Path, budget: float) -> Outcome:
    """Run ``_bench_worker.py`` on ``spec`` with flexdae from ``code_root``."""
    env = {
        **os.environ,
        "PYTHONPATH": str(code_root),
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
    }
    cmd = [sys.executable, str(WORKER), json.dumps({**spec, "budget": budget})]
    t0 = time.perf_counter()
    try:
        p = subprocess.run(
            cmd, env=env, cwd=str(code_root), capture_output=True, text=True, timeout=budget
        )
        stdout, stderr, status = p.stdout, p.stderr, "ok"
    except subprocess.TimeoutExpired as exc:
        stdout, stderr, status = _text(exc.stdout), _text(exc.stderr), "timeout"
    out = Outcome(status=status, elapsed=time.perf_counter() - t0)
    done = False
    for line in stdout.splitlines():
        if not line.startswith("{"):
            continue
        try:
            ev = json.loads(line)
        except json.JSONDecodeError:
            continue
        kind = ev.pop("event", None)
        if kind == "info":
            out.info = ev
        elif kind == "calls":
            out.calls = ev
        elif kind == "progress":
            out.progress = ev
        elif kind == "repeat":
            out.repeats.append(ev)
        elif kind == "probes":
            out.probes = {
                "t": np.asarray(ev["t"]),
                **{k: np.asarray(v) for k, v in ev["probes"].items()},
            }
        elif kind == "reference":
            out.reference = ev
        elif kind == "error":
            out.status, out.message = "error", ev["message"]
        elif kind == "done":
            done = True
    if out.status == "ok" and not done:
        out.status = "error"
        tail = stderr.strip().splitlines()[-3:]
        out.message = "worker stopped without reporting: " + " | ".join(tail)
    if out.status == "timeout":
        where = ""
        if out.progress is not None and not out.repeats:
            where = f", reached t = {out.progress['t']:.4g} s after {out.progress['elapsed']:.1f} s"
        out.message = f"timeout after {budget:g} s{where}"
    return out


def _text(x) -> str:
    if x is None:
        return ""
    return x.decode(errors="replace") if isinstance(x, bytes) else x


# -- the reference ----------------------------------------------------------------------
def reference_params(wp, sc, t_end: float, dt_out: float) -> dict:
    """workprecision's slider-crank reference overrides on this benchmark's base."""
    ref = dict(wp.case_defaults(sc)["reference"])
    return {**ref, "t_end": t_end, "dt_out": dt_out, "initial": "quasi-static"}


def get_reference(wp, sc, args, t_end: float, dt_out: float) -> dict | None:
    """The cached reference, or computed now (tightest REFERENCE_RTOLS first)."""
    use_old = args.reference_code == "old" and args.old_ok
    code_root = args.old if use_old else ROOT
    tag = f"old-{args.old_commit}" if use_old else "new"
    base = reference_params(wp, sc, t_end, dt_out)
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    for rtol in wp.REFERENCE_RTOLS:
        params = {**base, "rtol": rtol}
        key = hashlib.sha1(json.dumps([tag, params], sort_keys=True).encode()).hexdigest()[:12]
        path = cache / f"reference_{key}.npz"
        if path.exists() and not args.refresh_reference:
            z = np.load(path, allow_pickle=False)
            meta = json.loads(str(z["meta"]))
            return {
                "t": z["t"],
                "probes": {p: z[p] for p in meta["probes"]},
                "params": meta["params"],
                "stats": meta["stats"],
                "code": meta["code"],
                "file": str(path),
                "cached": True,
            }
        print(f"  reference: running {params} with the {tag} code ...", flush=True)
        spec = {"task": "reference", "params": params}
        out = run_worker(spec, code_root, args.reference_budget)
        if out.reference is None:
            print(f"  reference at rtol {rtol:g} failed: {out.message}", flush=True)
            continue
        r = out.reference
        meta = {
            "params": r["params"],
            "stats": r["stats"],
            "code": f"{tag} ({out.info.get('flexdae')})",
            "probes": list(r["probes"]),
        }
        arrays = {p: np.asarray(v) for p, v in r["probes"].items()}
        np.savez(path, t=np.asarray(r["t"]), meta=json.dumps(meta), **arrays)
        return {
            "t": np.asarray(r["t"]),
            "probes": arrays,
            **{k: meta[k] for k in ("params", "stats", "code")},
            "file": str(path),
            "cached": False,
        }
    return None


# -- formatting ------------------------------------------------------------------------
def fmt(x, spec=".3g", width=0) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        s = "-"
    else:
        s = format(x, spec)
    return s.rjust(width) if width else s


def table(header: list[str], rows: list[list[str]]) -> str:
    cols = [header, *rows]
    w = [max(len(r[i]) for r in cols) for i in range(len(header))]
    line = lambda r: "  ".join(c.rjust(w[i]) if i else c.ljust(w[i]) for i, c in enumerate(r))  # noqa: E731
    return "\n".join([line(header), "  ".join("-" * x for x in w), *map(line, rows)])


def wall_cell(o: Outcome | None, repeat: int) -> str:
    if o is None:
        return "-"
    if not o.timed:
        return o.status
    lo, hi = o.spread()
    s = f"{o.median():.3f}"
    if len(o.repeats) > 1:
        s += f" [{lo:.3f}-{hi:.3f}]"
    if len(o.repeats) < repeat:
        s += f" ({len(o.repeats)}/{repeat})"
    return s


def solver_note(runs: list[Outcome]) -> str:
    """Options given and the solver set-up reported in stats (string values), over runs.

    A value seen in only some of the runs (e.g. the code changed during the
    benchmark) is followed by its count.
    """
    opts, used, dropped = {}, {}, {}
    for o in runs:
        for k, v in o.info.get("options", {}).items():
            if k not in ("rtol", "dt_out", "formulation"):
                _count(opts, k, str(v))
        for k, why in o.info.get("dropped", {}).items():
            _count(dropped, k, why.split(" not accepted", 1)[0])
        for k, v in (o.repeats[0] if o.repeats else {}).items():
            if isinstance(v, str):
                _count(used, k, v)

    def join(d):
        cells = []
        for k, vals in d.items():
            vs = [
                v if c == len(runs) else f"{v} ({c} of {len(runs)} runs)" for v, c in vals.items()
            ]
            cells.append(f"{k}={'/'.join(vs)}")
        return ", ".join(cells) or "-"

    note = f"options given {join(opts)}; stats report {join(used)}"
    if dropped:
        note += "; preferred options this code rejected (left out): " + join(dropped)
    return note


def _count(d: dict, key: str, value: str) -> None:
    d.setdefault(key, {}).setdefault(value, 0)
    d[key][value] += 1


def say(what: str, o: Outcome, repeat: int) -> None:
    """One progress line on a finished configuration."""
    print(f"{what}: {wall_cell(o, repeat)} s {o.message}".rstrip(), flush=True)


# -- part (a) ----------------------------------------------------------------------------
def part_a(args):
    configs = [("1N1C", f) for f in FORMULATIONS] + [("Nodal", f) for f in FORMULATIONS]
    configs += [("rigid", f) for f in FORMULATIONS]
    base = {"rtol": args.rtol, "dt_out": args.dt_out, "initial": "quasi-static"}
    results = {}
    for coords, form in configs:
        spec = {
            "model": "rigid" if coords == "rigid" else "case",
            "params": {} if coords == "rigid" else {"coords": coords},
            "t_end": args.t_end,
            "options": {**base, "formulation": form},
            "preferred": args.prefer,
            "repeat": args.repeat,
            "probes": coords != "rigid",
        }
        sides = {"new": ROOT}
        if args.old_ok:
            sides["old"] = args.old
        for side, root in sides.items():
            o = run_worker(spec, root, args.budget)
            results[(coords, form, side)] = o
            say(f"  (a) {coords} {form} {side}", o, args.repeat)
    return configs, results


def print_a(args, configs, results, ref, wp, cutoff):
    print()
    print(
        f"(a) slider-crank {args.rpm:g} rpm, t_end {args.t_end:g} s, rtol {args.rtol:g}, "
        f'initial="quasi-static", dt_out {args.dt_out:g} s, the paper\'s 4-element rod'
    )
    print(
        f"    wall = Results.stats['wall_time'] (IDA integration), median of {args.repeat} "
        "[min-max] (n/repeat if the budget cut repeats); total = whole simulate call (median)"
    )
    for side in ("new", "old"):
        runs = [o for (c, f, s), o in results.items() if s == side and o.info]
        if runs:
            print(f"    {side}: {runs[0].info['flexdae']}; {solver_note(runs)}")
    rows = []
    for coords, form in configs:
        n = results[(coords, form, "new")]
        o = results.get((coords, form, "old"))
        ratio = o.median() / n.median() if (o and o.timed and n.timed) else math.nan
        rcell = fmt(ratio, ".2f")
        if o is not None and not o.timed and o.progress and n.timed:
            rcell = f"> {o.progress['elapsed'] / n.median():.2f}"  # old killed mid-run
        rows.append(
            [
                f"{coords} {form}",
                wall_cell(n, args.repeat),
                fmt(n.median("total"), ".3f"),
                fmt(n.stat("steps"), "d"),
                fmt(n.stat("residual_calls"), "d"),
                fmt(n.stat("jacobian_calls"), "d"),
                wall_cell(o, args.repeat),
                fmt(o.stat("steps") if o else None, "d"),
                fmt(o.stat("residual_calls") if o else None, "d"),
                fmt(o.stat("jacobian_calls") if o else None, "d"),
                rcell,
            ]
        )
    print(
        table(
            [
                "config",
                "new wall [s]",
                "total [s]",
                "steps",
                "res calls",
                "jac calls",
                "old wall [s]",
                "old steps",
                "old res",
                "old jac",
                "old/new",
            ],
            rows,
        )
    )
    if ref is None:
        print("    errors: no reference (it failed; see above)")
        return
    p = ref["params"]
    print()
    print(
        f"    errors vs the reference: {p['coords']} on {p['elements']} elements, "
        f"{p['formulation']}, "
        f"rtol {p['rtol']:g}, same start and output times ({ref['code']}; "
        f"{'cached ' if ref['cached'] else ''}{ref['file']}); max over t in [0, t_end]; rel = "
        f"/ max|reference|; lp = low-passed at {cutoff:g} Hz, {wp.lowpass_edge(cutoff):g} s "
        "skipped at both ends; old: the old code's errors; new-old: new against old"
    )
    rows = []
    for coords, form in configs:
        n = results[(coords, form, "new")]
        if coords == "rigid":
            continue
        o = results.get((coords, form, "old"))
        cells = [f"{coords} {form}"]
        e = {}
        if n.probes is not None:
            for pr in PROBES:
                e[pr] = wp.errors(
                    n.probes["t"], n.probes[pr], ref["t"], ref["probes"][pr], (0.0, None), cutoff
                )
        m, r = e.get("mid_y_local", {}), e.get("reaction_y_local", {})
        cells += [
            fmt(m.get("max_abs"), ".2e"),
            fmt(m.get("max_rel"), ".2e"),
            fmt(r.get("max_abs"), ".3g"),
            fmt(r.get("max_rel"), ".2e"),
            fmt(r.get("lp_max_abs"), ".3g"),
            fmt(r.get("lp_max_rel"), ".2e"),
        ]
        d, eo = {}, {}
        if o is not None and o.probes is not None:
            for pr in PROBES:
                eo[pr] = wp.errors(
                    o.probes["t"], o.probes[pr], ref["t"], ref["probes"][pr], (0.0, None), cutoff
                )
                if n.probes is not None:
                    d[pr] = wp.errors(
                        n.probes["t"],
                        n.probes[pr],
                        o.probes["t"],
                        o.probes[pr],
                        (0.0, None),
                        cutoff,
                    )
        cells += [
            fmt(eo.get("mid_y_local", {}).get("max_rel"), ".2e"),
            fmt(eo.get("reaction_y_local", {}).get("max_rel"), ".2e"),
            fmt(eo.get("reaction_y_local", {}).get("lp_max_rel"), ".2e"),
        ]
        cells += [
            fmt(d.get("mid_y_local", {}).get("max_rel"), ".1e"),
            fmt(d.get("reaction_y_local", {}).get("max_rel"), ".1e"),
            fmt(d.get("reaction_y_local", {}).get("lp_max_rel"), ".1e"),
        ]
        rows.append(cells)
    print(
        table(
            [
                "config",
                "mid_y abs [m]",
                "mid_y rel",
                "Ry abs [N]",
                "Ry rel",
                "Ry lp abs [N]",
                "Ry lp rel",
                "old: mid_y rel",
                "Ry rel",
                "Ry lp rel",
                "new-old mid_y",
                "new-old Ry",
                "new-old Ry lp",
            ],
            rows,
        )
    )


# -- part (b) -----------------------------------------------------------------------------
def scaling_t_end(args, n: int) -> float:
    """t_end of the n-element run: scaling_t_end x min(1, 16/n), a multiple of dt_out."""
    k = max(1, round(args.scaling_t_end * min(1.0, LINEAR_FROM / n) / args.dt_out))
    return k * args.dt_out


def part_b(args):
    base = {"rtol": args.rtol, "dt_out": args.dt_out, "initial": "quasi-static"}
    base["formulation"] = args.scaling_formulation
    mesh, modes = {}, {}
    for n in args.elements:
        t_end = scaling_t_end(args, n)
        spec = {
            "params": {"coords": "Nodal", "elements": n},
            "t_end": t_end,
            "options": base,
            "preferred": args.prefer,
            "repeat": args.scaling_repeat,
            "time_calls": True,
        }
        mesh[n] = (t_end, run_worker(spec, ROOT, args.budget))
        say(f"  (b) Nodal {n} elements", mesh[n][1], args.scaling_repeat)
    for k in args.modes:
        spec = {
            "params": {"coords": f"{k}N1C", "elements": MODES_MESH},
            "t_end": args.scaling_t_end,
            "options": base,
            "preferred": args.prefer,
            "repeat": args.scaling_repeat,
            "time_calls": True,
        }
        modes[k] = (args.scaling_t_end, run_worker(spec, ROOT, args.budget))
        say(f"  (b) {k}N1C on {MODES_MESH} elements", modes[k][1], args.scaling_repeat)
    return mesh, modes


def per_step(o: Outcome) -> float:
    steps = o.stat("steps")
    return o.median() / steps if o.timed and steps else math.nan


def call_time(o: Outcome, kind: str) -> float:
    v = (o.calls or {}).get(kind)
    return math.nan if v is None else float(v)


def scaling_rows(runs: dict, label) -> list[list[str]]:
    rows = []
    for key, (t_end, o) in runs.items():
        res, jac = call_time(o, "residual"), call_time(o, "jacobian")
        wall = o.median()
        rc, jc = o.stat("residual_calls"), o.stat("jacobian_calls")
        rows.append(
            [
                label(key),
                fmt(o.stat("n_states"), "d"),
                fmt(t_end, "g"),
                wall_cell(o, 1) if o.timed else o.message,
                fmt(o.stat("steps"), "d"),
                fmt(per_step(o) * 1e3, ".3f"),
                fmt(rc, "d"),
                fmt(res * 1e3, ".3f"),
                fmt(rc * res / wall if rc and o.timed else None, ".0%"),
                fmt(jc, "d"),
                fmt(jac * 1e3, ".3f"),
                fmt(jc * jac / wall if jc and o.timed else None, ".0%"),
            ]
        )
    return rows


SCALING_HEADER = [
    "",
    "states",
    "t_end [s]",
    "wall [s]",
    "steps",
    "wall/step [ms]",
    "res calls",
    "res/call [ms]",
    "res share",
    "jac calls",
    "jac/call [ms]",
    "jac share",
]


def print_b(args, mesh, modes, calls_why):
    print()
    print(
        f'(b) scaling, {args.scaling_formulation}, rtol {args.rtol:g}, initial="quasi-static"; '
        f"t_end {args.scaling_t_end:g} s up to {LINEAR_FROM} elements, {args.scaling_t_end:g} x "
        f"{LINEAR_FROM}/n beyond (shorter runs for the big meshes: the cost per step is the "
        "quantity compared); wall = IDA integration"
        + (f", median of {args.scaling_repeat}" if args.scaling_repeat > 1 else ", one run")
    )
    print(
        "    res/call, jac/call: one call of the residual / Jacobian callback that simulate "
        "gives IDA, timed separately on the initial state (best batch mean); share = calls x "
        "time/call / wall (the rest: IDA's linear algebra and loop)"
    )
    if calls_why:
        print(f"    per-call timing not measured: {calls_why}")
    runs = [o for _, o in [*mesh.values(), *modes.values()] if o.info]
    if runs:
        print(f"    {runs[0].info['flexdae']}; {solver_note(runs)}")
    if mesh:
        print("    Nodal, rod elements:")
        print(table(["elements", *SCALING_HEADER[1:]], scaling_rows(mesh, str)))
    if modes:
        print(f"    kN1C on {MODES_MESH} elements:")
        print(table(["coords", *SCALING_HEADER[1:]], scaling_rows(modes, lambda k: f"{k}N1C")))


def plot_b(args, mesh, modes) -> Path | None:
    """The scaling figure of part (b) (``scaling_figure``) in ``--out``."""

    def rows(runs):
        return {
            k: (per_step(o), call_time(o, "residual"), call_time(o, "jacobian"))
            for k, (_, o) in runs.items()
            if o.timed
        }

    title = (
        f"slider-crank, {args.scaling_formulation}, rtol {args.rtol:g}: cost per step and per "
        f"call ({platform.node()}, {time.strftime('%Y-%m-%d %H:%M')})"
    )
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("    (matplotlib not installed: no plot)")
        return None
    return scaling_figure(
        rows(mesh), rows(modes), title, Path(args.out) / "bench_slider_crank_scaling.png"
    )


def scaling_figure(mesh, modes, title, path) -> Path:
    """Cost per step and per call, log-log: against the Nodal mesh (left) and the
    normal modes k of kN1C (right), with the linear cost through the target's
    base mesh (16 elements) or the first point.

    ``mesh``, ``modes``: ``{n or k: (wall per step, residual call, Jacobian call)}`` [s].
    """
    from flexdae.studies import plots

    with plots.styled():
        fig, axes = plots.figure(1, 2, figsize=(12.0, 4.8), squeeze=True)
        for ax, runs, xlabel in (
            (axes[0], mesh, "rod elements (Nodal)"),
            (axes[1], modes, f"k normal modes + 1 constraint mode (kN1C, {MODES_MESH} elements)"),
        ):
            keys = sorted(runs)
            if not keys:
                ax.set_axis_off()
                ax.set_title("no run finished in its budget")
                continue
            x = np.array(keys, float)
            ys_all = []
            for i, (label, mk) in enumerate(
                (
                    ("wall time per step", "o"),
                    ("one residual call", "s"),
                    ("one Jacobian call", "^"),
                )
            ):
                ys = np.array([runs[k][i] for k in keys], float) * 1e3
                ok = np.isfinite(ys)
                if ok.any():
                    ax.plot(x[ok], ys[ok], marker=mk, color=plots.color(i), label=label)
                    ys_all += list(ys[ok])
            ws = np.array([runs[k][0] for k in keys], float) * 1e3
            i0 = keys.index(LINEAR_FROM) if runs is mesh and LINEAR_FROM in keys else 0
            ax.plot(
                x,
                ws[i0] * x / x[i0],
                color=plots.NEUTRAL,
                linestyle=":",
                lw=1.4,
                label="linear (slope 1)",
            )
            ys_all += list(ws[i0] * x / x[i0])
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_ylim(*plots.decade_limits(ys_all))
            plots.log_axes(ax, x=False)
            ticks = x if x.size <= 8 else x[np.isin(x, 2.0 ** np.arange(8))]
            ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
            ax.xaxis.set_minor_locator(_null_locator())
            ax.set_xlabel(xlabel)
            ax.set_ylabel("time [ms]")
            ax.legend(loc="upper left")
        fig.suptitle(title)
    return plots.save(fig, path)


def _null_locator():
    from matplotlib.ticker import NullLocator

    return NullLocator()


_SCALING_HEAD = re.compile(r"^\(b\) scaling, (\w+), rtol ([0-9.e+-]+)")
_SCALING_ROW = re.compile(
    r"^(\d+)(N1C)?\s+\d+\s+[0-9.e-]+\s+[0-9.]+\s+\d+\s+([0-9.]+)\s+\d+\s+([0-9.]+)\s+\S+"
    r"\s+\d+\s+([0-9.]+)\s+\S+\s*$"
)


def read_scaling(path):
    """(mesh, modes, title) of part (b) from this benchmark's printed output (a
    run's stdout saved, e.g. docs/benchmarks/bench_slider_crank.txt): the rows
    whose wall, steps and calls are numbers (a timed-out run's are not)."""
    mesh, modes, title = {}, {}, "slider-crank: cost per step and per call"
    for line in Path(path).read_text().splitlines():
        m = _SCALING_HEAD.match(line)
        if m:
            title = f"slider-crank, {m[1]}, rtol {float(m[2]):g}: cost per step and per call"
        m = _SCALING_ROW.match(line)
        if m:
            target = modes if m[2] else mesh
            target[int(m[1])] = tuple(float(m[i]) * 1e-3 for i in (3, 4, 5))
    if not (mesh or modes):
        raise SystemExit(f"{path}: no part (b) table of bench_slider_crank in it")
    return mesh, modes, f"{title} (from {Path(path).name})"


# -- part (c) ------------------------------------------------------------------------------
def verdict(ok) -> str:
    return "NOT MEASURED" if ok is None else ("PASS" if ok else "FAIL")


def print_c(args, a_results, mesh):
    print()
    print("(c) targets (ratio = measured / limit; PASS if <= 1, or old/new >= 3)")
    lines = []
    # 1. cost per step linear in the element count
    hi = LINEAR_TO if LINEAR_TO in mesh else max((n for n in mesh if n > LINEAR_FROM), default=None)
    if mesh and LINEAR_FROM in mesh and hi is not None:
        w0, w1 = per_step(mesh[LINEAR_FROM][1]), per_step(mesh[hi][1])
        r = w1 / w0 / (hi / LINEAR_FROM)
        ok = None if not math.isfinite(r) else r <= 1.0
        why = (
            "" if math.isfinite(r) else f" ({mesh[hi][1].message or mesh[LINEAR_FROM][1].message})"
        )
        note = "" if hi == LINEAR_TO else f" (only up to {hi} elements measured)"
        lines.append(
            f"[{verdict(ok)}] Nodal wall/step linear in elements: ({hi} vs {LINEAR_FROM}) "
            f"{fmt(w1 * 1e3, '.3f')} / {fmt(w0 * 1e3, '.3f')} ms / {hi // LINEAR_FROM} = "
            f"{fmt(r, '.2f')}{note}{why}"
        )
    else:
        lines.append("[NOT MEASURED] Nodal wall/step linear in elements: part (b) not run")
    # 2-3. absolute targets on the (a) runs
    full = math.isclose(args.t_end, 0.1) and math.isclose(args.rtol, 1e-6)
    for coords, limit in (("1N1C", TARGET_1N1C), ("Nodal", TARGET_NODAL4)):
        for form in FORMULATIONS:
            o = (a_results or {}).get((coords, form, "new"))
            name = f"{coords} {form} (4 el) 0.1 s at rtol 1e-6 under {limit:g} s"
            if o is None or not full:
                lines.append(
                    f"[NOT MEASURED] {name}: "
                    + (
                        "part (a) not run"
                        if o is None
                        else f"part (a) ran t_end {args.t_end:g} s, rtol {args.rtol:g}"
                    )
                )
            elif not o.timed:
                lines.append(f"[FAIL] {name}: {o.message}")
            else:
                w = o.median()
                lines.append(f"[{verdict(w < limit)}] {name}: {w:.3f} s, ratio {w / limit:.2f}")
    # 4. old / new
    if not a_results:
        lines.append("[NOT MEASURED] 3x faster than the old code: part (a) not run")
    elif not args.old_ok:
        lines.append(
            f"[NOT MEASURED] 3x faster than the old code: no old worktree ({args.old_why})"
        )
    else:
        parts, oks = [], []
        for coords in ("1N1C", "Nodal"):
            for form in FORMULATIONS:
                n, o = a_results[(coords, form, "new")], a_results[(coords, form, "old")]
                if n.timed and o.timed:
                    r = o.median() / n.median()
                    parts.append(f"{coords} {form} {r:.2f}")
                    oks.append(r >= TARGET_SPEEDUP)
                elif n.timed and o.progress:
                    r = o.progress["elapsed"] / n.median()  # lower bound: old killed mid-run
                    parts.append(f"{coords} {form} > {r:.2f} (old timed out)")
                    oks.append(True if r >= TARGET_SPEEDUP else None)
                else:
                    parts.append(f"{coords} {form} n/a ({(n if not n.timed else o).message})")
                    oks.append(None if n.timed else False)
        ok = False if False in oks else (None if None in oks else True)
        lines.append(
            f"[{verdict(ok)}] (a) >= {TARGET_SPEEDUP:g}x faster than {OLD_COMMIT} (old/new wall): "
            + "; ".join(parts)
        )
    for line in lines:
        print("    " + line)
    return lines


# -- main ------------------------------------------------------------------------------------
def parse_args(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--quick", action="store_true", help="1 repeat, meshes 4-32, k in 1,2,4,8, 90 s budget"
    )
    ap.add_argument("--repeat", type=int, default=None, help="repeats of (a) (default 5; quick 1)")
    ap.add_argument("--scaling-repeat", type=int, default=1, help="repeats of (b) (default 1)")
    ap.add_argument(
        "--budget",
        type=float,
        default=None,
        help="seconds per configuration (default 300; quick 90)",
    )
    ap.add_argument(
        "--reference-budget", type=float, default=3600.0, help="seconds for the reference run"
    )
    ap.add_argument("--parts", default="a,b,c", help="comma-separated subset of a,b,c")
    ap.add_argument("--t-end", type=float, default=0.1, help="t_end of (a) [s] (targets need 0.1)")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--dt-out", type=float, default=1e-4)
    ap.add_argument(
        "--scaling-t-end",
        type=float,
        default=SCALING_T_END,
        help="t_end of (b) up to 16 elements [s]",
    )
    ap.add_argument("--scaling-formulation", default="ggl", choices=FORMULATIONS)
    ap.add_argument("--elements", default=None, help="comma-separated meshes of (b)")
    ap.add_argument("--modes", default=None, help="comma-separated k of kN1C in (b)")
    ap.add_argument(
        "--prefer",
        action="append",
        default=None,
        metavar="NAME=VALUE",
        help="simulate option used where accepted (repeatable; default linsolver=auto; 'none')",
    )
    ap.add_argument(
        "--old", type=Path, default=Path("/tmp/flexdae_old"), help="worktree of the old code"
    )
    ap.add_argument("--no-old", action="store_true", help="skip the old code")
    ap.add_argument("--reference-code", choices=("old", "new"), default="old")
    ap.add_argument("--refresh-reference", action="store_true")
    ap.add_argument("--cache", default=str(HERE / ".cache"))
    ap.add_argument("--out", default=str(HERE / "out"))
    ap.add_argument(
        "--replot",
        metavar="TXT",
        help="draw bench_slider_crank_scaling.png into --out from the printed output of an "
        "earlier run (its part (b) tables), without running",
    )
    args = ap.parse_args(argv)
    args.repeat = args.repeat or (1 if args.quick else 5)
    args.budget = args.budget or (90.0 if args.quick else 300.0)
    ints = lambda s: tuple(int(x) for x in s.split(","))  # noqa: E731
    args.elements = (
        ints(args.elements) if args.elements else (QUICK_ELEMENTS if args.quick else ELEMENTS)
    )
    args.modes = ints(args.modes) if args.modes else (QUICK_MODES if args.quick else MODES)
    args.parts = set(args.parts.split(","))
    prefer = args.prefer if args.prefer is not None else ["linsolver=auto"]
    args.prefer = {}
    for item in prefer:
        if item == "none":
            continue
        name, _, value = item.partition("=")
        args.prefer[name] = _parse_value(value)
    return args


def _parse_value(s: str):
    for conv in (int, float):
        try:
            return conv(s)
        except ValueError:
            pass
    return {"true": True, "false": False, "none": None}.get(s.lower(), s)


def check_old(args) -> None:
    args.old_ok, args.old_why, args.old_commit = False, "", "?"
    if args.no_old:
        args.old_why = "--no-old"
        return
    if not (args.old / "flexdae" / "__init__.py").exists():
        args.old_why = (
            f"{args.old} missing; create it with: git worktree add --detach {args.old} {OLD_COMMIT}"
        )
        return
    p = subprocess.run(
        ["git", "-C", str(args.old), "rev-parse", "--short=7", "HEAD"],
        capture_output=True,
        text=True,
    )
    args.old_commit = p.stdout.strip() or "?"
    if not args.old_commit.startswith(OLD_COMMIT[:7]):
        print(f"warning: {args.old} is at {args.old_commit}, not {OLD_COMMIT}")
    args.old_ok = True


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "?"


def main(argv=None) -> None:
    args = parse_args(argv)
    if args.replot:
        mesh, modes, title = read_scaling(args.replot)
        path = Path(args.out) / "bench_slider_crank_scaling.png"
        print(f"wrote {scaling_figure(mesh, modes, title, path)}")
        return
    sys.path.insert(0, str(ROOT))
    from flexdae.cases import slider_crank as sc
    from flexdae.studies import workprecision as wp

    check_old(args)
    args.rpm = sc.PARAMETERS["rpm"].default
    cutoff = inspect.signature(wp.work_precision).parameters["cutoff_hz"].default
    started = time.perf_counter()
    load0 = os.getloadavg()
    print(
        f"bench_slider_crank: {platform.node()}, {os.cpu_count()} CPUs ({cpu_name()}), python "
        f"{platform.python_version()}, load average {load0[0]:.2f} at start"
    )
    print(
        f"new code: {ROOT}; old code: "
        + (f"{args.old} at {args.old_commit}" if args.old_ok else f"not run ({args.old_why})")
    )
    print(f"budget {args.budget:g} s per configuration, preferred options {args.prefer or 'none'}")
    ref = a_results = None
    configs = []
    mesh, modes = {}, {}
    if "a" in args.parts:
        # over 0.1 s at least: one cached reference serves shorter --t-end runs too
        ref = get_reference(wp, sc, args, max(args.t_end, 0.1), args.dt_out)
        configs, a_results = part_a(args)
    if "b" in args.parts:
        mesh, modes = part_b(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    dump_path = out / "bench_slider_crank.json"
    dump = {
        "args": {
            k: (sorted(v) if isinstance(v, set) else str(v) if isinstance(v, Path) else v)
            for k, v in vars(args).items()
        },
        "reference": None
        if ref is None
        else {k: ref[k] for k in ("params", "stats", "code", "file")},
        "a": {" ".join(k): _dump(o) for k, o in (a_results or {}).items()},
        "b_elements": {str(n): {"t_end": t, **_dump(o)} for n, (t, o) in mesh.items()},
        "b_modes": {f"{k}N1C": {"t_end": t, **_dump(o)} for k, (t, o) in modes.items()},
        "load_average_start": load0[0],
    }
    # the measurements are on disk before any table is printed
    dump_path.write_text(json.dumps(dump, indent=1, default=str))
    if a_results is not None:
        print_a(args, configs, a_results, ref, wp, cutoff)
    if mesh or modes:
        whys = {o.calls.get("why") for _, o in [*mesh.values(), *modes.values()] if o.calls}
        print_b(args, mesh, modes, "; ".join(w for w in whys if w))
        png = plot_b(args, mesh, modes)
        if png:
            print(f"    plot: {png}")
            dump["plot"] = str(png)
    if "c" in args.parts:
        dump["targets"] = print_c(args, a_results, mesh)
    load1 = os.getloadavg()
    dump["load_average_end"] = load1[0]
    dump_path.write_text(json.dumps(dump, indent=1, default=str))
    print()
    print(
        f"elapsed {time.perf_counter() - started:.0f} s; load average {load1[0]:.2f} at end "
        f"(above ~1 on this {os.cpu_count()}-CPU machine: other jobs shared the cores); "
        f"all numbers: {dump_path}"
    )


def _dump(o: Outcome) -> dict:
    return {
        "status": o.status,
        "message": o.message,
        "info": o.info,
        "calls": o.calls,
        "repeats": o.repeats,
        "wall_time_median": o.median(),
        "progress": o.progress,
    }


if __name__ == "__main__":
    main()
