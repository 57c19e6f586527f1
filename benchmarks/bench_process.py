"""What one ``flexdae run`` costs as a process: warm (issue 11) and first runs (issue 21).

Not a test. Every number is measured in this run on this machine, as the
median of ``--repeat`` (>= 5) repetitions interleaved round by round, and
the targets are ratios of numbers measured in the same run:

(i)   ``python -c "import sksundae"``: the process floor of any run (Python,
      numpy, scipy and scikit-sundae's import);
(ii)  the whole process ``flexdae run cases/slider_crank.py --set coords=1N1C
      --out <tmp>`` (all defaults: t_end 0.1 s, dt_out 1e-5 s: 10001 outputs);
(iii) IDA's integration time (``stats["wall_time"]`` in run.json) of that run
      and of the same run with ``--set dt_out=1e-4`` (1001 outputs).

Ratios printed: whole process / import sksundae (target <= 1.6) and
IDA(dt_out 1e-5) / IDA(dt_out 1e-4) (target <= 2).

Breakdown: an in-process timer script (``_PHASES``, run in its own process
``--repeat`` times) times the phases of the same run: imports (numpy +
scipy, sksundae, numba, flexdae), the model build, the set-up of simulate
(``stats["build_time"]``: System, consistent start, tolerances, numba
kernel load from its on-disk cache and first residual call), IDA, the
post-processing (``stats["post_time"]``) and the file writing (results.h5,
probes.csv, run.json); and ``python -X importtime`` lists the largest
imports of the whole process.

First runs (``--first-run N``, N >= 1 rounds): a new venv in a temporary
folder, ``pip install <repo>[all]`` (not editable: the compiled equations'
cache starts empty in its site-packages), then in each round, with that
cache emptied first: (a) ``flexdae run cases/four_bar.py`` (a closed-loop
mechanism of rigid links, a spring and a drive; target <= 15 s), then (b)
``flexdae run cases/slider_crank.py --set coords=1N1C`` (target <= 30 s),
each a whole process; and once (c) the exact Nodal slider-crank
(``--set coords=Nodal --set beam_theory=exact``, 0.1 s), reported. Each
run's own "compiled the equations of this scene in X s" line is quoted.

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_process.py \\
        [--repeat 5] [--first-run 3] [--out docs/benchmarks/bench_process.txt]

The flexdae imported is whatever the interpreter finds (``PYTHONPATH`` may
point to another worktree); the CLI is the ``flexdae`` script next to
``sys.executable`` run by that interpreter, else ``python -m flexdae.cli``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "slider_crank.py"
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}

_PHASES = r"""
import json, sys, time
T = {}
t = time.perf_counter()
import numpy, scipy.linalg, scipy.sparse  # noqa: E401
T["import numpy + scipy"] = time.perf_counter() - t
t = time.perf_counter()
import sksundae  # noqa: F401
T["import sksundae"] = time.perf_counter() - t
t = time.perf_counter()
try:
    import numba  # noqa: F401
except ImportError:
    pass
T["import numba"] = time.perf_counter() - t
t = time.perf_counter()
import flexdae as fd  # noqa: F401
T["import flexdae (rest)"] = time.perf_counter() - t
sys.path.insert(0, sys.argv[1])
t = time.perf_counter()
import slider_crank as sc
model = sc.build(coords="1N1C")
T["import case + build model"] = time.perf_counter() - t
t = time.perf_counter()
res = fd.simulate(model, 0.1, dt_out=float(sys.argv[3]))
T["simulate (all)"] = time.perf_counter() - t
T["  set-up (System, start, numba kernel load)"] = res.stats["build_time"]
T["  IDA"] = res.stats["wall_time"]
T["  post-processing"] = res.stats["post_time"]
t = time.perf_counter()
probes = sc.probes(res)
res.to_csv(sys.argv[2] + "/probes.csv", probes)
res.save(sys.argv[2] + "/results.h5")
with open(sys.argv[2] + "/run.json", "w") as f:
    json.dump({"stats": res.stats}, f, default=float)
T["probes + file writing"] = time.perf_counter() - t
print(json.dumps(T))
"""


def _cli() -> list[str]:
    script = Path(sys.executable).with_name("flexdae")  # a Python script: run it with -X
    if script.exists():
        return [sys.executable, str(script)]
    return [sys.executable, "-m", "flexdae.cli"]


def _wall(cmd: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, check=True, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return time.perf_counter() - t


def _run_case(out: Path, dt_out: str | None) -> tuple[float, dict]:
    if out.exists():
        shutil.rmtree(out)
    cmd = _cli() + ["run", str(CASE), "--set", "coords=1N1C", "--out", str(out)]
    if dt_out is not None:
        cmd += ["--set", f"dt_out={dt_out}"]
    wall = _wall(cmd)
    return wall, json.loads((out / "run.json").read_text())


def _importtime(out: Path) -> list[tuple[float, str]]:
    """The largest cumulative imports of the whole run (python -X importtime)."""
    cmd = [sys.executable, "-X", "importtime", *_cli()[1:]]
    cmd += ["run", str(CASE), "--set", "coords=1N1C", "--out", str(out)]
    p = subprocess.run(cmd, env=ENV, capture_output=True, text=True)
    rows = []
    for line in p.stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        _, cum, name = line.split("|")
        try:
            depth = (len(name) - len(name.lstrip())) // 2
            rows.append((int(cum) / 1e6, depth, name.strip()))
        except ValueError:
            continue
    top = [(c, n) for c, d, n in rows if d <= 1]  # the imports of the run itself
    return sorted(top, reverse=True)[:15]


def _code() -> str:
    """The flexdae imported (its directory) and the commit of ROOT, with local changes."""
    p = subprocess.run(
        [sys.executable, "-c", "import flexdae; print(flexdae.__file__)"],
        env=ENV,
        capture_output=True,
        text=True,
    )
    git = subprocess.run(
        ["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True, text=True
    )
    return f"{Path(p.stdout.strip()).parent} at {git.stdout.strip() or 'unknown commit'}"


def _med(xs):
    return statistics.median(xs)


def _first_runs(rounds: int, tmp: Path) -> list[str]:
    """The first-run figures (module docstring), as report lines."""
    venv = tmp / "venv"
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    subprocess.run(
        [str(py), "-m", "pip", "install", "-q", f"{ROOT}[all]"],
        check=True,
        env=ENV,
        stdout=subprocess.DEVNULL,
    )
    install = time.perf_counter() - t
    cli = [str(py), str(venv / "bin" / "flexdae")]
    # (run from tmp: from the repository, python -c would import its flexdae/)
    cache = subprocess.run(
        [str(py), "-c", "from flexdae.dae import compiled; print(compiled.cache_dir())"],
        env=ENV,
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp,
    ).stdout.strip()
    runs = {
        "(a) four-bar (rigid, spring, drive)": ["run", str(ROOT / "cases" / "four_bar.py")],
        "(b) slider-crank 1N1C after (a)": ["run", str(CASE), "--set", "coords=1N1C"],
    }
    times = {k: [] for k in runs}
    compile_lines = {k: [] for k in runs}

    def one(args, out):
        t = time.perf_counter()
        p = subprocess.run(
            [*cli, *args, "--out", str(out)],
            env=ENV,
            capture_output=True,
            text=True,
            check=True,
            cwd=tmp,
        )
        lines = [ln for ln in p.stderr.splitlines() if "compiled the equations" in ln]
        return time.perf_counter() - t, lines

    for _ in range(rounds):
        shutil.rmtree(cache, ignore_errors=True)
        for k, args in runs.items():
            w, lines = one(args, tmp / "first")
            times[k].append(w)
            compile_lines[k] += lines
    shutil.rmtree(cache, ignore_errors=True)
    exact = ["run", str(CASE), "--set", "coords=Nodal", "--set", "beam_theory=exact"]
    w_exact, lines_exact = one(exact, tmp / "first_exact")
    L = [
        f"first runs: a new venv, pip install .[all] (not editable, {install:.0f} s), the "
        f"compiled equations' cache ({cache}) emptied before each round; {rounds} rounds, "
        "whole processes [s], median (min-max):"
    ]
    targets = {"(a)": 15.0, "(b)": 30.0}
    for k, xs in times.items():
        target = targets[k[:3]]
        met = "met" if _med(xs) <= target else "NOT met"
        L.append(
            f"  {k:40s} {_med(xs):7.2f}  ({min(xs):.2f}-{max(xs):.2f})  target <= {target:.0f}: "
            f"{met}"
        )
        for ln in compile_lines[k]:
            L.append(f"      {ln}")
    L.append(f"  {'(c) exact Nodal slider-crank, empty cache':40s} {w_exact:7.2f}  (one run)")
    for ln in lines_exact:
        L.append(f"      {ln}")
    return L


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument(
        "--first-run", type=int, default=0, metavar="N", help="N rounds of first runs (0: none)"
    )
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "benchmarks" / "bench_process.txt")
    args = ap.parse_args(argv)
    if args.repeat < 5:
        ap.error("--repeat must be >= 5 (medians)")
    tmp = Path(tempfile.mkdtemp(prefix="bench_process_"))
    load0 = os.getloadavg()
    t_start = time.perf_counter()
    # one warm-up of everything (numba's on-disk cache, the OS file cache)
    _run_case(tmp / "warm", None)
    sk, whole, ida5, ida4, whole4, phases = [], [], [], [], [], []
    for _ in range(args.repeat):  # interleaved: the load drifts alike for all
        sk.append(_wall([sys.executable, "-c", "import sksundae"]))
        w, info = _run_case(tmp / "r5", None)
        whole.append(w)
        ida5.append(info["stats"]["wall_time"])
        w, info = _run_case(tmp / "r4", "1e-4")
        whole4.append(w)
        ida4.append(info["stats"]["wall_time"])
        (tmp / "ph").mkdir(exist_ok=True)
        p = subprocess.run(
            [sys.executable, "-c", _PHASES, str(ROOT / "cases"), str(tmp / "ph"), "1e-5"],
            env=ENV,
            capture_output=True,
            text=True,
            check=True,
        )
        phases.append(json.loads(p.stdout.strip().splitlines()[-1]))
    imports = _importtime(tmp / "it")
    first = _first_runs(args.first_run, tmp) if args.first_run else []
    load1 = os.getloadavg()
    elapsed = time.perf_counter() - t_start
    shutil.rmtree(tmp, ignore_errors=True)

    r_proc = _med(whole) / _med(sk)
    r_ida = _med(ida5) / _med(ida4)
    L = []
    L.append("bench_process: `flexdae run cases/slider_crank.py --set coords=1N1C` as a process")
    L.append("warm: the compiled equations in their cache (a warm-up run first)")
    L.append(
        f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}; load average (1, 5, 15 min) before "
        f"{load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, after {load1[0]:.2f} {load1[1]:.2f} "
        f"{load1[2]:.2f}; {args.repeat} repetitions, interleaved, {elapsed:.0f} s in all"
    )
    L.append(f"code: {_code()}")
    L.append("medians [s] (min-max):")

    def row(name, xs):
        L.append(f"  {name:46s} {_med(xs):7.3f}  ({min(xs):.3f}-{max(xs):.3f})")

    row("(i)   python -c 'import sksundae'", sk)
    row("(ii)  flexdae run, dt_out 1e-5 (whole process)", whole)
    row("      flexdae run, dt_out 1e-4 (whole process)", whole4)
    row("(iii) IDA wall_time, dt_out 1e-5 (10001 outputs)", ida5)
    row("      IDA wall_time, dt_out 1e-4 (1001 outputs)", ida4)
    L.append("ratios:")
    L.append(
        f"  whole process / import sksundae = {r_proc:.2f}  (target <= 1.6: "
        f"{'met' if r_proc <= 1.6 else 'NOT met'})"
    )
    L.append(
        f"  IDA(dt_out 1e-5) / IDA(dt_out 1e-4) = {r_ida:.2f}  (target <= 2: "
        f"{'met' if r_ida <= 2 else 'NOT met'})"
    )
    L.append("breakdown of the same run in one process (in-process timers, medians [s]):")
    for k in phases[0]:
        row(k, [p[k] for p in phases])
    total = _med([sum(v for k, v in p.items() if not k.startswith("  ")) for p in phases])
    L.append(f"  {'sum of the phases (interpreter start not included)':46s} {total:7.3f}")
    L.append("largest imports of the whole process (-X importtime, cumulative [s], one run):")
    for c, n in imports:
        L.append(f"  {n:46s} {c:7.3f}")
    L += first
    text = "\n".join(L) + "\n"
    print(text, end="")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
