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

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_mesh_scaling.py [--repeat 3] [--out DIR]

writes what it prints to ``DIR/bench_mesh_scaling.txt`` and the figure
``DIR/bench_mesh_scaling.png`` (cost per step and set-up against the mesh
DOFs, log-log, with the linear cost). ``--replot TXT`` draws the figure from
a table an earlier run wrote, without running:

    python benchmarks/bench_mesh_scaling.py --replot docs/mesh/bench_mesh_scaling.txt \\
        --out docs/mesh
"""

from __future__ import annotations

import argparse
import os
import re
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


_ROW = re.compile(
    r"^\s*(\d+)\s+(\d+)\s+(\d+) \|\s+([0-9.]+) s\s+([0-9.]+|nan) us\s+(\d+|nan) \|"
    r"\s+([0-9.]+) s\s+([0-9.]+|nan) us\s+(\d+|nan)\s*$"
)


def read_table(path):
    """Rows (nx, mesh DOFs, Nodal m, 1N1C set-up [s], 1N1C per step [s], Nodal set-up
    [s], Nodal per step [s]) of the table this benchmark printed (``--out``'s
    bench_mesh_scaling.txt)."""
    rows = []
    for line in Path(path).read_text().splitlines():
        m = _ROW.match(line)
        if m:
            g = m.groups()
            rows.append(
                (
                    int(g[0]),
                    int(g[1]),
                    int(g[2]),
                    float(g[3]),
                    float(g[4]) * 1e-6,
                    float(g[6]),
                    float(g[7]) * 1e-6,
                )
            )
    if not rows:
        raise SystemExit(f"{path}: no rows of bench_mesh_scaling's table in it")
    return rows


def figure(rows, path):
    """Cost per step (left) and set-up time (right) against the mesh DOFs, log-log,
    the modal set and "Nodal", with the linear cost through the smallest mesh."""
    from flexdae.studies import plots

    dofs = np.array([r[1] for r in rows], float)
    with plots.styled():
        fig, axes = plots.figure(1, 2, figsize=(12.0, 4.8), squeeze=True)
        for ax, (i_mod, i_nod), ylabel, title, scale in (
            (axes[0], (4, 6), "wall time per step [us]", "cost per step (GGL, rtol 1e-4)", 1e6),
            (axes[1], (3, 5), "set-up time [s]", "set-up: mesh, assembly, couplings, modes", 1.0),
        ):
            ys = []
            for i, label, c, mk in (
                (i_mod, "1N1C (BDF order 5)" if scale > 1 else "1N1C", 0, "o"),
                (i_nod, '"Nodal" (BDF order 2)' if scale > 1 else '"Nodal"', 1, "s"),
            ):
                y = np.array([r[i] for r in rows], float) * scale
                ok = np.isfinite(y)
                ax.plot(dofs[ok], y[ok], marker=mk, color=plots.color(c), label=label)
                ys += list(y[ok])
                if ok.any():
                    x0, y0 = dofs[ok][0], y[ok][0]
                    ax.plot(
                        dofs[ok],
                        y0 * dofs[ok] / x0,
                        color=plots.color(c),
                        linestyle=":",
                        lw=1.2,
                        label=f"linear from {label.split(' (')[0]}",
                    )
                    ys.append(y0 * dofs[ok][-1] / x0)
            ax.set_xlim(*plots.decade_limits(dofs))
            ax.set_ylim(*plots.decade_limits(ys))
            plots.log_axes(ax)
            ax.set_xlabel("mesh DOFs (quad9 strip, 8 to 128 cells along)")
            ax.set_ylabel(ylabel)
            ax.set_title(title)
            ax.legend(loc="upper left")
        fig.suptitle("the slider-crank with a plane mesh rod: cost against the mesh")
    return plots.save(fig, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=2e-3)
    ap.add_argument("--nodal-max", type=int, default=1400, help="largest Nodal set run")
    ap.add_argument(
        "--out",
        default=str(Path(__file__).resolve().parent / "out"),
        help="folder for bench_mesh_scaling.txt and .png (default benchmarks/out)",
    )
    ap.add_argument(
        "--replot", metavar="TXT", help="draw the figure from a table an earlier run wrote"
    )
    args = ap.parse_args()
    out = Path(args.out)
    if args.replot:
        print(f"wrote {figure(read_table(args.replot), out / 'bench_mesh_scaling.png')}")
        return
    printed = []

    def say(text="", **kw):
        """Print, and keep the line for ``--out``'s bench_mesh_scaling.txt."""
        print(text, **kw)
        printed.append(str(text))

    sc = load_case("cases/slider_crank.py")
    say(f"load average {os.getloadavg()[0]:.2f}; t_end {args.t_end} s; medians of {args.repeat}")
    head = (
        f"{'nx':>4} {'mesh DOFs':>9} {'Nodal m':>7} | {'1N1C set-up':>11} {'per step':>9}"
        f" {'steps':>6} | {'Nodal set-up':>12} {'per step':>9} {'steps':>6}"
    )
    say(head)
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
            say(
                f"{nx:>4} {ndof:>9} {m:>7} | {t_mod:>9.3f} s {1e6 * step_mod:>6.0f} us"
                f" {steps_mod:>6} | {t_nod:>10.3f} s {1e6 * step_nod:>6.0f} us {steps_nod:>6}",
                flush=True,
            )
    r0 = rows[0]
    say("\nratios against nx = 8 (mesh DOFs x, 1N1C set-up x, 1N1C per step x, Nodal per step x)")
    for r in rows:
        say(
            f"  nx {r[0]:>4}: DOFs x{r[1] / r0[1]:.1f}, set-up x{r[3] / r0[3]:.1f}, "
            f"1N1C per step x{r[4] / r0[4]:.2f}, Nodal per step x{r[6] / r0[6]:.1f}"
        )
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_mesh_scaling.txt").write_text("\n".join(printed) + "\n")
    print(f"wrote {out / 'bench_mesh_scaling.txt'}, {figure(rows, out / 'bench_mesh_scaling.png')}")


if __name__ == "__main__":
    main()
