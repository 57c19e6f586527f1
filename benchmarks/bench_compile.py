"""Compile time of the equations per scene and per kernel group, from an empty cache.

Not a test. In one process with ``FLEXDAE_COMPILE_JOBS=1`` (no helper
process, so that numba's compile events of every kernel are seen here) and
a new, empty ``FLEXDAE_CACHE_DIR``, compiles the scenes of ``SCENES`` in
turn, each after the ones before it (what a user meets scene by scene), and
attributes numba's compile time to the group of the kernel compiled
(``flexdae.dae.compiled.GROUPS``; "numpy" for numba's own implementations of
numpy functions), exclusive of the kernels each one calls. Prints, per
scene, the wall time of ``System.equations()`` and the seconds per group.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_compile.py [--out FILE]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = (  # (case, parameters)
    ("four_bar", {}),
    ("slider_crank", {"coords": "1N1C"}),
    ("slider_crank", {"coords": "Nodal", "beam_theory": "von-karman"}),
    ("slider_crank", {"coords": "Nodal", "beam_theory": "exact", "mass": "consistent"}),
    ("slider_crank", {"coords": "Nodal", "beam_theory": "exact"}),
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    os.environ["FLEXDAE_COMPILE_JOBS"] = "1"
    os.environ["FLEXDAE_CACHE_DIR"] = tempfile.mkdtemp(prefix="bench_compile_")
    sys.path.insert(0, str(ROOT))
    import importlib

    from numba.core import event

    from flexdae.dae import compiled
    from flexdae.dae.system import System

    def group_of(module: str) -> str:
        if module.startswith("flexdae_eq_"):
            return module.split("_")[2]
        return "numpy" if module.startswith("numba") else module

    class Listener(event.Listener):
        def __init__(self):
            self.stack, self.seconds = [], Counter()

        def on_start(self, ev):
            fn = ev.data["dispatcher"].py_func
            self.stack.append([group_of(fn.__module__), time.perf_counter(), 0.0])

        def on_end(self, ev):
            group, t0, inner = self.stack.pop()
            dt = time.perf_counter() - t0
            self.seconds[group] += dt - inner
            if self.stack:
                self.stack[-1][2] += dt

    load0 = os.getloadavg()
    lines = [
        "bench_compile: numba compile time per scene and kernel group, empty cache, one process",
        f"machine: {platform.node()}, {os.cpu_count()} cores, python {platform.python_version()}, "
        f"load before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}",
    ]
    groups = [*compiled.GROUPS, "numpy"]
    lines.append(f"{'scene':58s} {'wall [s]':>8s}  " + " ".join(f"{g:>8s}" for g in groups))
    total = 0.0
    for case, params in SCENES:
        module = importlib.import_module(f"flexdae.cases.{case}")
        system = System(module.build(**params))
        listener = Listener()
        t0 = time.perf_counter()
        with event.install_listener("numba:compile", listener):
            system.equations("numba")
        wall = time.perf_counter() - t0
        total += wall
        name = f"{case} {params}" if params else case
        parts = compiled.describe(compiled.parts(system.arrays.I))
        lines.append(
            f"{name[:58]:58s} {wall:8.1f}  "
            + " ".join(f"{listener.seconds.get(g, 0.0):8.1f}" for g in groups)
            + f"   ({parts})"
        )
    load1 = os.getloadavg()
    lines.append(f"all scenes: {total:.1f} s; load after {load1[0]:.2f} {load1[1]:.2f}")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
