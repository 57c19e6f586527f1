"""How the mode computation of a mesh body grows with the mesh (issue 13).

Not a test. Strips of the paper's rod (the equivalent plane-stress strip of
tests/test_mesh_body.py: same EA, EI and mass per length, plane stress, nu = 0.3),
quad9 cells (20 s) x s for s = 3, 6, 12, 24, 32 (1.7k .. 167k DOFs), RBE3 points A, B
on the end edges, the paper's reference A.x, A.y, B.y. Per mesh, ``--repeat`` times
from scratch in this one process, medians [s]:

- mesh: ``strip_mesh`` (with PlaneMesh's Jacobian and connectivity checks);
- K, M: ``PlaneElastic.stiffness()`` (includes the scikit-fem basis) and
  ``mass_matrix()`` (consistent);
- coupled: ``CoupledModel`` construction (T), and its T^T K T, T^T M T;
- 1N1C: ``mode_set(model, "1N1C(Ny)")`` with N the mesh node at (L/4, 0), the load
  point of the paper's rod (SuperLU once, shift-invert eigsh, the residual constraint
  mode, the invariants);
- CB: ``craig_bampton(model, ["A.r", "B.x", "B.r"], 4)``;
- RBE3 load: the same 1N1C set with the load point an RBE3 across x = L/4,
  ``"1N1C(load.y)"``, including its CoupledModel and T^T K T. Its master-DOF
  elimination gives load.y a diagonal stiffness ~ (2 ny + 1)^2 times a node's; the
  unscaled 1-norm condition estimate of the sparse path's singularity test then
  passed 1e14 from 94k DOFs and refused it, until the test was made on the
  Jacobi-scaled K (8595f59); the line of each mesh says whether it was refused (the
  time is then up to the refusal).

Then the time per DOF [us] and, per stage, the growth exponent
log(t_i / t_i-1) / log(n_i / n_i-1) between consecutive meshes (1: linear).

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_mesh_modes.py [--repeat 3] [--sizes 3 6 12]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import resource
import subprocess
import time

import numpy as np
import scipy
import skfem

from flexdae.cases.slider_crank import PARAMETERS, ROD_DIAMETER, ROD_LENGTH, ROD_MASS
from flexdae.errors import ModeSetError
from flexdae.fem.beam import Material
from flexdae.fem.coupling import CoupledModel, Coupling
from flexdae.fem.plane import PlaneElastic
from flexdae.fem.strip import strip_mesh
from flexdae.modes.sets import craig_bampton, mode_set

L = ROD_LENGTH
A = np.pi * ROD_DIAMETER**2 / 4
I = np.pi * ROD_DIAMETER**4 / 64
H = np.sqrt(12 * I / A)
THICK = A / H
MATERIAL = Material(PARAMETERS["youngs_modulus"].default, ROD_MASS / (L * A), poissons_ratio=0.3)
REFERENCE = ["A.x", "A.y", "B.y"]
INTERFACE = ["A.r", "B.x", "B.r"]
STAGES = ("mesh", "K", "M", "coupled", "TtKT+TtMT", "1N1C", "CB", "RBE3 load")
PIPELINE = STAGES[:-1]  # "total": without the RBE3 variant


def one_run(s: int) -> tuple[dict[str, float], int, int, float, str]:
    """Stage times [s] of one strip of (20 s) x s quad9 cells, from scratch, the
    frequency of the 1N1C set's first mode [rad/s] and what became of the RBE3 variant."""
    t = {}
    t0 = time.perf_counter()
    mesh = strip_mesh(L, H, 20 * s, s, cell="quad", order=2)
    t["mesh"] = time.perf_counter() - t0
    fe = PlaneElastic(mesh, MATERIAL, THICK)
    t0 = time.perf_counter()
    K = fe.stiffness()
    t["K"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    fe.mass_matrix()
    t["M"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    model = CoupledModel(fe, [Coupling("A", "left"), Coupling("B", "right")])
    t["coupled"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    model.stiffness(), model.mass_matrix()
    t["TtKT+TtMT"] = time.perf_counter() - t0
    node = mesh.node_number((L / 4, 0.0))  # its number 1..n: the DOF "{node}y"
    t0 = time.perf_counter()
    ms = mode_set(model, f"1N1C({node}y)", reference=REFERENCE)
    t["1N1C"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cb = craig_bampton(model, INTERFACE, 4, reference=REFERENCE)
    t["CB"] = time.perf_counter() - t0
    assert ms.frequencies[0] > 0 and cb.size == 7
    # the same with the load point an RBE3 across x = L/4 (its model and mode set)
    t0 = time.perf_counter()
    load = mesh.nodes_on_segment((L / 4, -H / 2), (L / 4, H / 2))
    rbe3 = CoupledModel(fe, [Coupling("A", "left"), Coupling("B", "right"), Coupling("load", load)])
    try:
        mode_set(rbe3, "1N1C(load.y)", reference=REFERENCE)
        outcome = "ok"
    except ModeSetError as e:
        cond = re.search(r"cond\(K\) = ([0-9.e+]+)", str(e))
        outcome = f"refused as singular (cond_1 estimate {cond.group(1) if cond else '?'})"
    t["RBE3 load"] = time.perf_counter() - t0
    return t, model.ndof, K.nnz, float(ms.frequencies[0]), outcome


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", type=int, nargs="+", default=[3, 6, 12, 24, 32])
    args = ap.parse_args()
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
    ).stdout.strip()
    print(
        f"bench_mesh_modes: quad9 strips of the paper's rod, (20 s) x s cells, median of "
        f"{args.repeat} in one process\nmachine: {platform.machine()}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"scikit-fem {skfem.__version__}, OPENBLAS_NUM_THREADS="
        f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}; code at {commit}\n"
        f"load average (1, 5, 15 min) at the start: "
        + " ".join(f"{x:.2f}" for x in os.getloadavg()),
        flush=True,
    )
    one_run(2)  # warm-up: imports, scikit-fem's first basis
    rows = []
    for s in args.sizes:
        runs = []
        for _ in range(args.repeat):
            t, n, nnz, w1, outcome = one_run(s)
            runs.append(t)
        med = {k: float(np.median([r[k] for r in runs])) for k in STAGES}
        spread = {k: (min(r[k] for r in runs), max(r[k] for r in runs)) for k in STAGES}
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        rows.append((s, n, nnz, med, spread, rss, outcome))
        total = sum(med[k] for k in PIPELINE)
        print(
            f"  s = {s}: {n} DOFs, nnz(K) {nnz}, total {total:.2f} s, w1 {w1:.3f} rad/s, "
            f"peak RSS {rss:.0f} MB so far; 1N1C(load.y) with the RBE3 load point: {outcome}",
            flush=True,
        )
    lines = ["", "median time [s] (min-max) per stage; total without the RBE3 variant:"]
    head = f"| cells | DOFs | nnz(K) | {' | '.join(STAGES)} | total | peak RSS [MB] |"
    lines += [head, "|" + "---|" * (head.count("|") - 1)]
    for s, n, nnz, med, spread, rss, outcome in rows:
        cells = " | ".join(f"{med[k]:.3g} ({spread[k][0]:.3g}-{spread[k][1]:.3g})" for k in STAGES)
        if outcome != "ok":
            cells += " refused"
        total = sum(med[k] for k in PIPELINE)
        lines.append(f"| {20 * s}x{s} | {n} | {nnz} | {cells} | {total:.3g} | {rss:.0f} |")
    lines += ["", "time per DOF [us]:"]
    head = f"| DOFs | {' | '.join(STAGES)} | total |"
    lines += [head, "|" + "---|" * (head.count("|") - 1)]
    for _, n, _, med, _, _, _ in rows:
        per = [1e6 * med[k] / n for k in STAGES] + [1e6 * sum(med[k] for k in PIPELINE) / n]
        lines.append(f"| {n} | " + " | ".join(f"{p:.2f}" for p in per) + " |")
    lines += [
        "",
        "growth exponent log(t_i / t_i-1) / log(n_i / n_i-1) from the previous mesh (1 = linear):",
    ]
    head = f"| DOFs | {' | '.join(STAGES)} | total |"
    lines += [head, "|" + "---|" * (head.count("|") - 1)]
    for prev, row in zip(rows[:-1], rows[1:]):
        (n0, med0), (n, med) = (prev[1], prev[3]), (row[1], row[3])
        totals = [sum(m[k] for k in PIPELINE) for m in (med, med0)]
        cols = [(med[k], med0[k]) for k in STAGES] + [tuple(totals)]
        r = np.log(n / n0)
        lines.append(f"| {n} | " + " | ".join(f"{np.log(a / b) / r:.2f}" for a, b in cols) + " |")
    lines.append(
        "\nload average (1, 5, 15 min) at the end: " + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
