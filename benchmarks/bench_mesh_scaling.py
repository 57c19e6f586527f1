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

With ``--nodal`` it measures instead the "Nodal" rod on the sparse and the dense
path, per step and peak memory against the mesh (``NODAL_DOC``).

writes what it prints to ``DIR/bench_mesh_scaling.txt`` and the figure
``DIR/bench_mesh_scaling.png`` (cost per step and set-up against the mesh
DOFs, log-log, with the linear cost). ``--replot TXT`` draws the figure from
a table an earlier run wrote, without running:

    python benchmarks/bench_mesh_scaling.py --replot docs/mesh/bench_mesh_scaling.txt \\
        --out docs/mesh
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import flexdae as fd
from flexdae.studies.loader import load_case

NODAL_DOC = """the "Nodal" rod on the sparse and the dense path (issue 25).

With ``--nodal``: "Nodal" coordinates only, GGL, BDF order 2, rtol 1e-4, over
``--t-end`` (default 2e-3 s; 5e-4 s above 5000 mesh DOFs), quad9 strips
``--meshes`` (default 32x2, 64x4, 128x8). Each point runs in its own process
(``_mesh_point.py``), which reports its peak resident memory (``ru_maxrss``):

- ``sparse``: this tree, linsolver "sparse" (the Jacobian as triplets on its
  pattern, SuperLU_MT, the sparse post-processing; what "auto" takes from 600 to
  ``ida.AUTO_SPARSE_MAX`` DAE variables);
- ``dense``: this tree, linsolver "lapackdense" (up to ``--dense-max`` mesh DOFs);
- ``old dense``: the code in ``--old DIR`` (e.g. a copy of main: ``git archive main
  | tar -x -C DIR``), linsolver "auto", up to ``--dense-max`` mesh DOFs.

Per step is integration wall time / step attempts (``Results.stats``), the median
of ``--repeat`` runs after a first one (which loads the compiled kernels). Ratios
against the smallest mesh: DOFs, per step, per step / DOFs ("x linear"), memory;
and each mesh's dense and old dense per step over the sparse one. Writes what it
prints to ``DIR/bench_mesh_nodal.txt``:

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_mesh_scaling.py --nodal \\
        [--old /tmp/main] [--meshes 32x2,64x4,128x8] [--repeat 2] [--out DIR]
"""


HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
POINT_TIMEOUT = 1200  # [s] a point of --nodal that takes longer is reported as not done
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


def run_point(code: Path, nx: int, ny: int, options: dict, t_end: float, repeat: int) -> dict:
    """One point in a fresh process with ``code`` on PYTHONPATH; its JSON line, or
    ``{"error": ...}``."""
    spec = {"nx": nx, "ny": ny, "coords": "Nodal", "options": options, "t_end": t_end}
    spec["repeat"] = repeat
    env = dict(os.environ, PYTHONPATH=str(code), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    try:
        proc = subprocess.run(
            [sys.executable, str(HERE / "_mesh_point.py"), json.dumps(spec)],
            env=env,
            capture_output=True,
            text=True,
            timeout=POINT_TIMEOUT,
        )
    except subprocess.TimeoutExpired:
        return {"error": f"not done in {POINT_TIMEOUT} s"}
    for line in reversed(proc.stdout.splitlines()):
        if line.startswith("{"):
            return json.loads(line)
    tail = (proc.stdout + proc.stderr).strip().splitlines()[-3:]
    return {"error": f"exit {proc.returncode}: {' | '.join(tail)}"}


def nodal_main(argv=None):
    ap = argparse.ArgumentParser(description="the Nodal paths (--nodal): " + NODAL_DOC)
    ap.add_argument("--nodal", action="store_true")
    ap.add_argument("--meshes", default="32x2,64x4,128x8", help="nx x ny quad9 cells")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--t-end", type=float, default=2e-3)
    ap.add_argument("--dense-max", type=int, default=1400, help="largest dense run [mesh DOFs]")
    ap.add_argument("--old", help="a copy of older code (e.g. main) to run its dense path")
    ap.add_argument("--out", default=str(HERE / "out"))
    args = ap.parse_args(argv)
    meshes = [tuple(int(x) for x in m.split("x")) for m in args.meshes.split(",")]
    printed = []

    def say(text=""):
        print(text, flush=True)
        printed.append(str(text))

    say(
        f"load average {os.getloadavg()[0]:.2f}; t_end {args.t_end} s (5e-4 s above 5000 "
        f"mesh DOFs); per step: median of {args.repeat} runs after a first"
    )
    say(
        f"{'mesh':>7} {'DOFs':>6} {'N':>6} | {'path':<10} {'linsolver':<11} {'nnz':>9} "
        f"{'set-up':>7} {'per step':>10} {'steps':>6} {'post':>7} {'peak MB':>8}"
    )
    rows = []
    for nx, ny in meshes:
        dofs = 2 * (2 * nx + 1) * (2 * ny + 1)
        t_end = args.t_end if dofs <= 5000 else min(args.t_end, 5e-4)
        # "sparse" named: "auto" takes it up to ida.AUTO_SPARSE_MAX variables only
        paths = [("sparse", ROOT, {"max_order": 2, "linsolver": "sparse"})]
        if dofs <= args.dense_max:
            paths.append(("dense", ROOT, {"max_order": 2, "linsolver": "lapackdense"}))
            if args.old:
                paths.append(("old dense", Path(args.old), {"max_order": 2}))
        for name, code, options in paths:
            r = run_point(code, nx, ny, options, t_end, args.repeat)
            if "error" in r:
                say(f"{nx:>4}x{ny:<2} {dofs:>6} {'':>6} | {name:<10} failed: {r['error']}")
                continue
            r["path"] = name
            rows.append(r)
            say(
                f"{nx:>4}x{ny:<2} {r['mesh_dofs']:>6} {r['N']:>6} | {name:<10} "
                f"{r['linsolver']:<11} {r['nnz']:>9} {r['setup']:>6.2f}s "
                f"{1e3 * r['per_step']:>7.3f} ms {r['steps']:>6} {r['post']:>6.2f}s "
                f"{r['maxrss_mb']:>8.0f}"
            )
    say()
    for name in ("sparse", "dense", "old dense"):
        pts = [r for r in rows if r["path"] == name]
        if len(pts) < 2:
            continue
        r0 = pts[0]
        say(f"{name}: against {r0['mesh_dofs']} mesh DOFs")
        for r in pts[1:]:
            dofs = r["mesh_dofs"] / r0["mesh_dofs"]
            step = r["per_step"] / r0["per_step"]
            say(
                f"  {r['mesh_dofs']:>6} DOFs: x{dofs:.2f} DOFs, per step x{step:.2f} "
                f"({step / dofs:.2f} x linear), peak memory x{r['maxrss_mb'] / r0['maxrss_mb']:.2f}"
            )
    for r in rows:
        if r["path"] != "sparse":
            continue
        for other in ("dense", "old dense"):
            o = [x for x in rows if x["path"] == other and x["mesh_dofs"] == r["mesh_dofs"]]
            if o:
                say(
                    f"{r['mesh_dofs']:>6} DOFs: {other} / sparse per step "
                    f"{o[0]['per_step'] / r['per_step']:.2f}, peak memory "
                    f"{o[0]['maxrss_mb'] / r['maxrss_mb']:.2f}"
                )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_mesh_nodal.txt").write_text("\n".join(printed) + "\n")
    print(f"wrote {out / 'bench_mesh_nodal.txt'}")


def main():
    if "--nodal" in sys.argv[1:]:
        return nodal_main(sys.argv[1:])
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
