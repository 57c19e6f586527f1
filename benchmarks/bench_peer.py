"""flexdae's exact beams against the peer code Exudyn (ANCF cable) on the slider-crank.

Not a test. The paper's slider-crank at 2400 rpm over 0.1 s (outputs every
1e-5 s), rod undeformed at the start. In the same run:

- the peer: ``benchmarks/peer_exudyn/slider_crank_exudyn.py`` in its own venv
  (``--peer-python``, default /work/peer-venv/bin/python; see that folder's
  README: Exudyn is never a flexdae dependency), ANCF cable 4 and 8
  elements, generalized-alpha, fixed step 1e-5 s, each run ``--repeat``
  times as its own process;
- flexdae: ``FLEXDAE_RUNS`` (exact Nodal and modal sets), each ``--repeat``
  times in this process after one warm-up run (the compiled equations loaded);

all against one reference: the peer's 32-element mesh at a step of 3.125e-7 s
(``--reference``, computed once by the peer's script; its convergence is in
the peer README: about 1e-5 of the peak), cross-checked in the table against
flexdae's exact Nodal 16 and 32.

Error: max |mid_y_local - reference| / max |reference|. Times: the median of
the repeats, the integration (flexdae: ``Results.stats["wall_time"]``; peer:
around ``SolveDynamic``) and the whole call or process.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_peer.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from flexdae.studies.compare import errors
from flexdae.studies.loader import load_case

HERE = Path(__file__).resolve().parent
PEER = HERE / "peer_exudyn"
BASE = {"rpm": 2400.0, "t_end": 0.1, "dt_out": 1e-5}
ORDER2 = {"max_order": 2, "rtol": 1e-4}  # A-stable BDF2: see flexdae.solve.ida, "max_order"
FLEXDAE_RUNS = {
    "exact Nodal 4 consistent": {"coords": "Nodal", "elements": 4, "mass": "consistent"},
    "exact Nodal 8 consistent": {"coords": "Nodal", "elements": 8, "mass": "consistent"},
    "exact Nodal 8 lumped": {"coords": "Nodal", "elements": 8, "mass": "lumped"},
    "exact Nodal 16 consistent": {"coords": "Nodal", "elements": 16, "mass": "consistent"},
    "exact Nodal 8 consistent, max_order 2, rtol 1e-4": {
        "coords": "Nodal",
        "elements": 8,
        "mass": "consistent",
        **ORDER2,
    },
    "exact Nodal 8 consistent, max_order 2, rtol 3e-4": {
        "coords": "Nodal",
        "elements": 8,
        "mass": "consistent",
        **ORDER2,
        "rtol": 3e-4,
    },
    "exact Nodal 8 consistent, max_order 2, rtol 5e-4": {
        "coords": "Nodal",
        "elements": 8,
        "mass": "consistent",
        **ORDER2,
        "rtol": 5e-4,
    },
    "exact Nodal 8 consistent, max_order 2, rtol 7e-4": {
        "coords": "Nodal",
        "elements": 8,
        "mass": "consistent",
        **ORDER2,
        "rtol": 7e-4,
    },
    "exact Nodal 8 lumped, max_order 2, rtol 1e-4": {
        "coords": "Nodal",
        "elements": 8,
        "mass": "lumped",
        **ORDER2,
    },
    "exact Nodal 16 consistent, max_order 2, rtol 1e-4": {
        "coords": "Nodal",
        "elements": 16,
        "mass": "consistent",
        **ORDER2,
    },
    "exact 1N1C1F (8 el)": {"coords": "1N1C1F", "elements": 8},
    "exact 2N1C3F (8 el)": {"coords": "2N1C3F", "elements": 8},
    "linear 1N1C (the paper)": {"coords": "1N1C", "beam_theory": "linear"},
}
LOWPASS_HZ = 1000.0  # errors() also low-passes; only its raw max_rel is used here
CROSS_CHECK = {"coords": "Nodal", "elements": 32, "mass": "consistent", "rtol": 1e-7}


def error(t, y, ref):
    """max |y - ref| / max |ref| (``flexdae.studies.compare.errors``: ref (t, y))."""
    return errors(t, y, ref[0], ref[1], (ref[0][0], None), LOWPASS_HZ)["max_rel"]


def peer(python, elements, step, repeat, ref):
    out = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            f = Path(tmp) / "run.npz"
            t0 = time.perf_counter()
            subprocess.run(
                [
                    python,
                    "slider_crank_exudyn.py",
                    "--elements",
                    str(elements),
                    "--step",
                    str(step),
                    "--out",
                    str(f),
                ],
                cwd=PEER,
                check=True,
                capture_output=True,
                env={**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
            )
            process = time.perf_counter() - t0
            d = np.load(f)
            out.append((float(d["solve_wall_s"]), process, error(d["t"], d["mid_y_local"], ref)))
    return out


def flexdae_runs(sc, params, repeat, ref):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = sc.run(**BASE, **{"beam_theory": "exact", **params})
        total = time.perf_counter() - t0
        y = sc.probes(r)["mid_y_local"]
        out.append((r.stats["wall_time"], total, error(r.t, y, ref), r.stats["steps"]))
    return out


def row(name, runs):
    a = np.array([r[:3] for r in runs])
    med = np.median(a, axis=0)
    lo, hi = a[:, 0].min(), a[:, 0].max()
    steps = f" | {runs[0][3]}" if len(runs[0]) > 3 else " | fixed"
    return (
        f"| {name} | {100 * med[2]:.2f} % | {med[0]:.2f} ({lo:.2f}-{hi:.2f}) | "
        f"{med[1]:.2f}{steps} |"
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--peer-python", default="/work/peer-venv/bin/python")
    ap.add_argument("--reference", default=str(PEER / "out" / "ancf32_h3.125e-7.npz"))
    args = ap.parse_args()
    d = np.load(args.reference)
    ref = (d["t"], d["mid_y_local"])
    sc = load_case("cases/slider_crank.py")
    lines = [
        "| model | max error | integration [s] median (min-max) | whole call / process [s] "
        "| steps |",
        "|---|---|---|---|---|",
    ]
    if Path(args.peer_python).exists():
        for n in (4, 8):
            lines.append(
                row(
                    f"peer: Exudyn ANCF cable {n}, h = 1e-5",
                    peer(args.peer_python, n, 1e-5, args.repeat, ref),
                )
            )
            print(lines[-1], flush=True)
    else:
        print(f"no peer venv at {args.peer_python}: flexdae only", file=sys.stderr)
    sc.run(**{**BASE, "t_end": 1e-3}, coords="Nodal", elements=4, beam_theory="exact")  # warm-up
    for name, params in FLEXDAE_RUNS.items():
        lines.append(row(f"flexdae: {name}", flexdae_runs(sc, params, args.repeat, ref)))
        print(lines[-1], flush=True)
    cross = flexdae_runs(sc, CROSS_CHECK, 1, ref)[0]
    lines += [
        "",
        f"Cross-check of the reference: flexdae exact Nodal 32 consistent (rtol 1e-7) differs "
        f"from it by {100 * cross[2]:.3f} % ({cross[0]:.1f} s).",
        f"Load average at the end: {os.getloadavg()[0]:.2f} (2 cores).",
    ]
    print("\n".join(lines))


if __name__ == "__main__":
    main()
