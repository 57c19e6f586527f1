"""Benchmark: the paper's slider-crank over 0.1 s, rigid and flexible, both formulations.

Not a test: prints wall time (median of --repeat runs), steps, residual and
Jacobian calls for each configuration. Run:

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_slider_crank.py
"""

from __future__ import annotations

import argparse
import os
import statistics

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import flexdae as fd  # noqa: E402
from cases import slider_crank as sc  # noqa: E402


def rigid_model(rpm=2400.0):
    Lc, Lr = sc.CRANK_LENGTH, sc.ROD_LENGTH
    return fd.Model("rigid slider-crank").add(
        fd.RigidBody(
            "crank",
            sc.CRANK_MASS,
            sc.CRANK_INERTIA,
            points={"O": (-Lc / 2, 0), "A": (Lc / 2, 0)},
            position=(Lc / 2, 0),
        ),
        fd.RigidBody(
            "rod",
            sc.ROD_MASS,
            sc.ROD_MASS * Lr**2 / 12,
            points={"A": (-Lr / 2, 0), "B": (Lr / 2, 0)},
            position=(Lc + Lr / 2, 0),
        ),
        fd.RigidBody("slider", sc.SLIDER_MASS, sc.SLIDER_INERTIA, position=(Lc + Lr, 0)),
        fd.Revolute("O", ("crank", "O"), ground=(0, 0)),
        fd.Revolute("A", ("crank", "A"), ("rod", "A")),
        fd.Revolute("B", ("rod", "B"), ("slider", "cm")),
        fd.Prismatic("slide", ("slider", "cm")),
        fd.Driver("drive", "crank", fd.Motion.constant_speed(rpm * 2 * np.pi / 60)),
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=0.1)
    ap.add_argument("--rtol", type=float, default=1e-6)
    args = ap.parse_args()
    configs = [("rigid", None), ("1N1C", "1N1C"), ("Nodal", "Nodal")]
    print(
        f"slider-crank, 2400 rpm, t_end {args.t_end} s, rtol {args.rtol}, dt_out 1e-4 s, "
        f"median of {args.repeat}"
    )
    print(
        f"{'model':8s} {'form':7s} {'wall [s]':>9s} {'post [s]':>9s} {'steps':>7s} "
        f"{'res calls':>10s} {'jac calls':>10s}"
    )
    for label, coords in configs:
        for form in ("ggl", "index3"):
            walls, posts = [], []
            for _ in range(args.repeat):
                model = rigid_model() if coords is None else sc.build(coords=coords)
                r = fd.simulate(model, args.t_end, formulation=form, rtol=args.rtol, dt_out=1e-4)
                walls.append(r.stats["wall_time"])
                posts.append(r.stats["post_time"])
            s = r.stats
            print(
                f"{label:8s} {form:7s} {statistics.median(walls):9.3f} "
                f"{statistics.median(posts):9.3f} {s['steps']:7d} {s['residual_calls']:10d} "
                f"{s['jacobian_calls']:10d}"
            )


if __name__ == "__main__":
    main()
