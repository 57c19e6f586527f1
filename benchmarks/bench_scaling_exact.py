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

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_scaling_exact.py [--repeat 3] [--out DIR]

writes the table to ``DIR/bench_scaling_exact.txt`` (and prints it) and the
figure ``DIR/bench_scaling_exact.png`` (cost per step and per call against the
DAE's size, log-log, with the linear cost). ``--replot TXT`` draws the figure
from a table an earlier run wrote, without running:

    python benchmarks/bench_scaling_exact.py --replot docs/theories/bench_scaling_exact.txt \\
        --out docs/theories
"""

from __future__ import annotations

import argparse
import os
import re
import time
from pathlib import Path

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


_ROW = re.compile(
    r"^\| (\d+) \| (\d+) \| ([0-9.]+) \| ([0-9.]+) \| (\w+) \| (\d+) \| (\d+) \| "
    r"([0-9.]+) \(([0-9.]+)-([0-9.]+)\) \|$"
)


def read_table(path):
    """Rows (elements, N, residual [us], Jacobian [us], linear solver, steps,
    Jacobians, per step [us] median, min, max) of a table this benchmark printed
    (``--out``'s bench_scaling_exact.txt), each once."""
    rows = {}
    for line in Path(path).read_text().splitlines():
        m = _ROW.match(line.strip())
        if m:
            g = m.groups()
            rows.setdefault(
                (g[0], g[4]),
                (
                    int(g[0]),
                    int(g[1]),
                    float(g[2]),
                    float(g[3]),
                    g[4],
                    int(g[5]),
                    int(g[6]),
                    *map(float, g[7:]),
                ),
            )
    if not rows:
        raise SystemExit(f"{path}: no rows of bench_scaling_exact's table in it")
    return list(rows.values())


def figure(rows, path):
    """Cost per step and per call against the DAE's size, log-log, with the linear
    cost through the smallest mesh's step (slope 1) to read the target against."""
    from flexdae.studies import plots

    solvers = list(dict.fromkeys(r[4] for r in rows))
    names = {"auto": "dense LAPACK (auto)", "sparse": "sparse SuperLU_MT"}
    with plots.styled():
        fig, axes = plots.figure(1, 1, figsize=(7.6, 5.0), squeeze=True)
        ax = axes
        n_all = sorted({r[1] for r in rows})
        for k, ls in enumerate(solvers):
            sel = sorted((r for r in rows if r[4] == ls), key=lambda r: r[1])
            n = [r[1] for r in sel]
            ax.plot(
                n,
                [r[7] for r in sel],
                marker="o",
                color=plots.color(0),
                linestyle=("-", "--")[k % 2],
                label=f"per step, {names.get(ls, ls)}",
            )
        first = sorted((r for r in rows if r[4] == solvers[0]), key=lambda r: r[1])
        n = [r[1] for r in first]
        ax.plot(
            n,
            [r[2] for r in first],
            marker="s",
            color=plots.color(1),
            linestyle="-",
            label="one residual call",
        )
        ax.plot(
            n,
            [r[3] for r in first],
            marker="^",
            color=plots.color(2),
            linestyle="-",
            label="one Jacobian call",
        )
        x = np.array([min(n_all), max(n_all)], float)
        ax.plot(
            x,
            first[0][7] * x / x[0],
            color=plots.NEUTRAL,
            linestyle=":",
            lw=1.4,
            label="linear in the size (slope 1)",
        )
        ax.set_xlim(*plots.decade_limits(n_all))
        ys = [v for r in rows for v in (r[2], r[3], r[7])] + [first[0][7] * x[1] / x[0]]
        ax.set_ylim(*plots.decade_limits(ys))
        plots.log_axes(ax)
        for r in first:
            ax.annotate(
                f"{r[0]} el.",
                (r[1], r[7]),
                xytext=(0, -14),
                textcoords="offset points",
                ha="center",
                fontsize=7.5,
                color=plots.color(0),
            )
        ax.set_xlabel("DAE variables N (exact consistent Nodal rod, 16 to 128 elements)")
        ax.set_ylabel("time [us]")
        ax.set_title("cost per step (GGL, BDF order 2, rtol 1e-4) and per call")
        ax.legend(loc="upper left")
    return plots.save(fig, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=5e-4)
    ap.add_argument(
        "--out",
        default=str(Path(__file__).resolve().parent / "out"),
        help="folder for bench_scaling_exact.txt and .png (default benchmarks/out)",
    )
    ap.add_argument(
        "--replot", metavar="TXT", help="draw the figure from a table an earlier run wrote"
    )
    args = ap.parse_args()
    out = Path(args.out)
    if args.replot:
        print(f"wrote {figure(read_table(args.replot), out / 'bench_scaling_exact.png')}")
        return
    sc = load_case("cases/slider_crank.py")
    base = {"beam_theory": "exact", "coords": "Nodal", "mass": "consistent"}
    models = {n: sc.build(**base, elements=n) for n in ELEMENTS}
    fd.simulate(models[16], 1e-5, rtol=1e-4, max_order=2)  # warm-up: loads the kernels
    lines = [
        "| elements | N | residual [us] | Jacobian [us] | linear solver | steps | "
        "Jacobians | per step [us] median (min-max) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    per_step, rows = {}, []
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
            rows.append(
                (
                    n,
                    r.stats["n_states"],
                    1e6 * tr,
                    1e6 * tj,
                    ls,
                    r.stats["steps"],
                    r.stats["jacobian_calls"],
                    1e6 * np.median(w),
                    1e6 * w.min(),
                    1e6 * w.max(),
                )
            )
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
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_scaling_exact.txt").write_text("\n".join(lines) + "\n")
    print(
        f"wrote {out / 'bench_scaling_exact.txt'}, {figure(rows, out / 'bench_scaling_exact.png')}"
    )


if __name__ == "__main__":
    main()
