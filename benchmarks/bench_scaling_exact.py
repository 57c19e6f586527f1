"""Cost per step of the geometrically exact Nodal rod against its mesh (issue 12, item 2).

Not a test. The paper's slider-crank at 2400 rpm, rod ``beam_theory=exact``,
consistent mass, rotations as coordinates, 16 / 32 / 64 / 128 elements, GGL,
``max_order`` 2, rtol 1e-4 (the settings of the README's fastest exact runs), over
``--t-end`` (default 5e-4 s, every mesh the same); each mesh and linear solver
``--repeat`` times in this process after a warm-up, medians reported:

- wall time per step (``Results.stats``: integration wall / step attempts);
- the time of one residual and one Jacobian call (compiled, at a random
  small state), and the calls per step.

Target: cost per step linear in the element count from 16 to 128, i.e.
(per step at 128) / (per step at 16) / 8 <= 1, for each linear solver.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_scaling_exact.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import flexdae as fd
from flexdae.dae.system import System
from flexdae.studies.loader import load_case

ELEMENTS = (16, 32, 64, 128)
SOLVERS = ("auto", "sparse")


def per_call(fn, args, n):
    fn(*args)
    t0 = time.perf_counter()
    for _ in range(n):
        fn(*args)
    return (time.perf_counter() - t0) / n


def call_times(model):
    """(residual, Jacobian) seconds per call, compiled, at a random small state."""
    system = System(model)
    res = system.residual_function("ggl", "numba")
    jac = system.jacobian_function("ggl", "numba")
    N = system.layout.size("ggl")
    rng = np.random.default_rng(0)
    y, yp = 1e-4 * rng.normal(size=N), 1e-4 * rng.normal(size=N)
    out, J = np.empty(N), np.empty((N, N))
    return per_call(res, (0.0, y, yp, out), 200), per_call(jac, (0.0, y, yp, out, 1e3, J), 20)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=5e-4)
    args = ap.parse_args()
    sc = load_case("cases/slider_crank.py")
    base = {"beam_theory": "exact", "coords": "Nodal", "mass": "consistent"}
    models = {n: sc.build(**base, elements=n) for n in ELEMENTS}
    fd.simulate(models[16], 1e-5, rtol=1e-4, max_order=2)  # warm-up: loads the kernels
    lines = [
        "| elements | N | residual [us] | Jacobian [us] | linear solver | steps | "
        "Jacobians | per step [us] median (min-max) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    per_step = {}
    for n, model in models.items():
        tr, tj = call_times(model)
        for ls in SOLVERS:
            walls = []
            for _ in range(args.repeat):
                r = fd.simulate(
                    model, args.t_end, rtol=1e-4, max_order=2, dt_out=args.t_end / 10, linsolver=ls
                )
                walls.append(r.stats["wall_time"] / r.stats["steps"])
            w = np.array(walls)
            per_step[n, ls] = float(np.median(w))
            lines.append(
                f"| {n} | {r.stats['n_states']} | {1e6 * tr:.0f} | {1e6 * tj:.0f} | {ls} | "
                f"{r.stats['steps']} | {r.stats['jacobian_calls']} | "
                f"{1e6 * np.median(w):.0f} ({1e6 * w.min():.0f}-{1e6 * w.max():.0f}) |"
            )
            print(lines[-1], flush=True)
    lines.append("")
    for ls in SOLVERS:
        ratio = per_step[128, ls] / per_step[16, ls] / 8
        verdict = "PASS" if ratio <= 1 else "FAIL"
        lines.append(
            f"linear cost per step, {ls}: (per step at 128) / (at 16) / 8 = {ratio:.2f} {verdict}"
        )
    lines.append(f"Load average at the end: {os.getloadavg()[0]:.2f} (2 cores).")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
