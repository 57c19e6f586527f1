"""The holed plate of ``cases/four_bar_plate.py`` in "Nodal" coordinates over one
revolution, beside Craig-Bampton 16 (issue 25: a reference for its work-precision
study). Not a test.

The "nodal" mesh (364 nodes, 727 coordinates), 3000 rpm, GGL, BDF order 2 for
"Nodal" (its stiffest modes would hold BDF 5's step), the case's quasi-static
start; "Nodal" on the sparse path (linsolver "auto") at ``--rtol`` (default
1e-5), CB16 on the same mesh at 1e-8. Prints the runs' statistics, each probe's
peak and the largest difference between the two histories relative to that peak,
and writes the probes of both to ``DIR/plate_nodal_reference.npz`` and what it
prints to ``DIR/plate_nodal_reference.txt``.

    OPENBLAS_NUM_THREADS=1 python benchmarks/plate_nodal_reference.py [--t-end 0.02] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from pathlib import Path

import numpy as np

import flexdae as fd
from cases import four_bar_plate as fb


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=0.02)
    ap.add_argument("--rtol", type=float, default=1e-5)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "out"))
    args = ap.parse_args()
    printed = []

    def say(text=""):
        print(text, flush=True)
        printed.append(str(text))

    say(f"load average {os.getloadavg()[0]:.2f}; t_end {args.t_end} s; dt_out 5e-5 s")
    runs = {}
    for name, coords, opts in (
        ("Nodal", "Nodal", {"rtol": args.rtol, "max_order": 2}),
        ("CB16", "CB16", {"rtol": 1e-8}),
    ):
        t0 = time.perf_counter()
        model = fb.build(coords=coords, mesh="nodal")
        res = fd.simulate(model, args.t_end, dt_out=5e-5, initial="quasi-static", **opts)
        wall = time.perf_counter() - t0
        st = res.stats
        runs[name] = fb.probes(res)
        say(
            f"{name:>5}: {st['nq']} coordinates, N {st['n_states']}, linsolver "
            f"{st['linsolver']}, {st['jacobian_nonzeros']} Jacobian entries, rtol "
            f"{opts['rtol']:g}, {st['steps']} steps, {1e3 * st['wall_time'] / st['steps']:.3f} "
            f"ms per step, integration {st['wall_time']:.1f} s, total {wall:.1f} s, peak "
            f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB so far"
        )
    say("\nprobe            peak |Nodal|   peak |CB16|   max |Nodal - CB16| / peak |Nodal|")
    for key in fb.PROBES:
        a, b = np.asarray(runs["Nodal"][key]), np.asarray(runs["CB16"][key])
        peak = np.abs(a).max()
        say(f"{key:<16} {peak:>12.5g} {np.abs(b).max():>13.5g} {np.abs(a - b).max() / peak:>12.3e}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.savez(
        out / "plate_nodal_reference.npz",
        **{f"{n}_{k}": np.asarray(v) for n, p in runs.items() for k, v in p.items()},
    )
    (out / "plate_nodal_reference.txt").write_text("\n".join(printed) + "\n")
    print(f"wrote {out / 'plate_nodal_reference.txt'}")


if __name__ == "__main__":
    main()
