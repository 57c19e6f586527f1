"""What holds IDA's step on the exact slider-crank rod and on the spin-up beam (issue 22).

Not a test. Each run goes through ``flexdae.solve.budget.error_budget``: IDA one
step at a time, and for every accepted step the shares of its weighted local
error norm per DAE variable and, for the elastic body, per normal mode (by
frequency band). Printed per run: steps, failures, the median step, the orders,
h w_max (w_max: the highest frequency of the dynamic elastic coordinates), the
shares by kind of variable, the largest variables, and the modes' shares.

    OPENBLAS_NUM_THREADS=1 python benchmarks/step_budget.py [--out DIR]

writes what it prints to ``DIR/step_budget.txt`` (default benchmarks/out);
docs/theory/step_size.md reads it.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from flexdae.solve.budget import error_budget
from flexdae.studies.loader import load_case

HERE = Path(__file__).resolve().parent
ROD = {"rpm": 2400.0, "elements": 8, "mass": "consistent", "beam_theory": "exact"}
SLIDER_RUNS = {
    "exact Nodal 8 consistent, IDA's defaults (rtol 1e-6, order <= 5)": (
        {**ROD, "coords": "Nodal"},
        {"rtol": 1e-6},
    ),
    "exact Nodal 8 consistent, max_order 2, rtol 7e-4": (
        {**ROD, "coords": "Nodal"},
        {"rtol": 7e-4, "max_order": 2},
    ),
    "exact CB 8, modes above 3 kHz quasi-static, rtol 1e-4": (
        {**ROD, "coords": "CB", "quasi_static_hz": 3000.0},
        {"rtol": 1e-4},
    ),
}
SLIDER_T = 0.02  # s: half a revolution of settling (skipped: the first 10 %) and more
SPIN = {"spin_rate": 10.0, "beam_theory": "exact", "elements": 10, "mass": "consistent"}
SPIN_RUNS = {
    "spin-up Os = 10, exact Nodal 10 consistent, rtol 1e-5": ({**SPIN, "coords": "Nodal"}, {}),
    "spin-up Os = 10, exact 30N (complete), modes above 5 Hz quasi-static, rtol 1e-5": (
        {**SPIN, "coords": "30N", "axial_modes": "none", "quasi_static_hz": 5.0},
        {},
    ),
}
SPIN_T = 5.0  # s: a third of the spin-up


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE / "out"))
    args = ap.parse_args()
    lines = []
    for case, runs, t_end, bands in (
        ("cases/slider_crank.py", SLIDER_RUNS, SLIDER_T, (1e3, 3e3, 1e4, 3e4)),
        ("cases/spin_up_beam.py", SPIN_RUNS, SPIN_T, (1.0, 10.0, 100.0, 1e3)),
    ):
        sc = load_case(case)
        for name, (params, options) in runs.items():
            model = sc.build(**params)
            opts = {"dt_out": 1e-5 if "rpm" in params else 0.01, **options}
            if "rpm" not in params:
                opts.setdefault("rtol", 1e-5)
            t0 = time.perf_counter()
            budget = error_budget(model, t_end, **opts)
            wall = time.perf_counter() - t0
            head = f"## {name}, {t_end:g} s ({wall:.1f} s traced)"
            lines += [head, budget.table(bands=bands), ""]
            print("\n".join(lines[-3:]), flush=True)
    lines.append(f"Load average at the end: {os.getloadavg()[0]:.2f} (2 cores).")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "step_budget.txt").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'step_budget.txt'}")


if __name__ == "__main__":
    main()
