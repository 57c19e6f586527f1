"""Cost per step and set-up time of a mesh rod against its mesh size (issue 13, item 4).

Not a test. The paper's slider-crank at 2400 rpm with the rod a strip of its EA,
EI and mass (``--set rod_mesh``; quad9, ny = 2, nx = 8 ... 128, consistent mass),
GGL, over ``--t-end`` (default 2e-3 s, every mesh the same). For each mesh:

- set-up: the mesh read, the sparse assembly, the couplings and the mode set
  (``build``), for the modal set and for "Nodal";
- per step: integration wall time / step attempts (``Results.stats``), the
  modal set "1N1C" at BDF order 5 and "Nodal" at order 2 (rtol 1e-4; "Nodal"
  only up to ``--nodal-max`` coordinates: the body layer's matrices are dense
  m x m and the Jacobian is assembled dense, N x N).

Each point ``--repeat`` times in this process after a warm-up, medians. The
modal body's cost per step does not depend on the mesh (a few coordinates
whatever the mesh); its set-up grows with the mesh (sparse factorisation and
shift-invert Lanczos); "Nodal" grows with the square of the coordinates or
worse. Ratios are printed against the smallest mesh.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_mesh_scaling.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import flexdae as fd
from flexdae.studies.loader import load_case

NX = (8, 16, 32, 64, 128)
H = np.sqrt(12 * (np.pi * 6.35e-3**4 / 64) / (np.pi * 6.35e-3**2 / 4))


def median_time(fn, repeat):
    fn()  # warm-up (compilation, caches)
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=2e-3)
    ap.add_argument("--nodal-max", type=int, default=1400, help="largest Nodal set run")
    args = ap.parse_args()
    sc = load_case("cases/slider_crank.py")
    print(f"load average {os.getloadavg()[0]:.2f}; t_end {args.t_end} s; medians of {args.repeat}")
    head = (
        f"{'nx':>4} {'mesh DOFs':>9} {'Nodal m':>7} | {'1N1C set-up':>11} {'per step':>9}"
        f" {'steps':>6} | {'Nodal set-up':>12} {'per step':>9} {'steps':>6}"
    )
    print(head)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for nx in NX:
            path = Path(tmp) / f"strip{nx}.vtu"
            fd.write_mesh(fd.strip_mesh(sc.ROD_LENGTH, H, nx, 2, order=2), path)
            base = {"rod_mesh": str(path), "mass": "consistent"}
            t_mod, model = median_time(lambda b=base: sc.build(coords="1N1C", **b), args.repeat)
            run = {"t_end": args.t_end, "dt_out": args.t_end / 20, "rtol": 1e-4}

            def modal(model=model):
                return fd.simulate(model, run["t_end"], dt_out=run["dt_out"], rtol=run["rtol"])

            _, res = median_time(modal, args.repeat)
            walls = [modal().stats for _ in range(args.repeat)]
            step_mod = float(np.median([s["wall_time"] / s["steps"] for s in walls]))
            steps_mod = walls[0]["steps"]
            ndof = 2 * model.body("rod").modes.structure.n_nodes
            t_nod, nodal = median_time(lambda b=base: sc.build(coords="Nodal", **b), 1)
            m = nodal.body("rod").n_elastic
            step_nod = steps_nod = np.nan
            if m <= args.nodal_max:

                def nod(model=nodal):
                    return fd.simulate(
                        model, run["t_end"], dt_out=run["dt_out"], rtol=run["rtol"], max_order=2
                    ).stats

                nod()
                walls = [nod() for _ in range(args.repeat)]
                step_nod = float(np.median([s["wall_time"] / s["steps"] for s in walls]))
                steps_nod = walls[0]["steps"]
            rows.append((nx, ndof, m, t_mod, step_mod, t_nod, step_nod))
            print(
                f"{nx:>4} {ndof:>9} {m:>7} | {t_mod:>9.3f} s {1e6 * step_mod:>6.0f} us"
                f" {steps_mod:>6} | {t_nod:>10.3f} s {1e6 * step_nod:>6.0f} us {steps_nod:>6}",
                flush=True,
            )
    r0 = rows[0]
    print("\nratios against nx = 8 (mesh DOFs x, 1N1C set-up x, 1N1C per step x, Nodal per step x)")
    for r in rows:
        print(
            f"  nx {r[0]:>4}: DOFs x{r[1] / r0[1]:.1f}, set-up x{r[3] / r0[3]:.1f}, "
            f"1N1C per step x{r[4] / r0[4]:.2f}, Nodal per step x{r[6] / r0[6]:.1f}"
        )


if __name__ == "__main__":
    main()
