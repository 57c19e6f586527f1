"""The paper's findings F1-F4 restated on geometrically exact beams.

Not a test. The paper's slider-crank (4 lumped elements, 2400 rpm, 0.1 s,
undeformed start) with ``beam_theory="exact"`` and the paper's coordinate sets,
each with one foreshortening shape ``F`` (without it a modal basis cannot
shorten its chord and the exact energy locks: 1N1C alone is 94 % off). Errors:
max |mid_y_local - other| / max |reference| against each other (the findings)
and against the peer's converged reference (benchmarks/peer_exudyn, 32 ANCF
elements at 3.125e-7 s; run its script first).

    OPENBLAS_NUM_THREADS=1 python benchmarks/findings_exact.py
"""

import time
from pathlib import Path

import numpy as np

from flexdae.studies.compare import errors
from flexdae.studies.loader import load_case

REF = Path(__file__).resolve().parent / "peer_exudyn" / "out" / "ancf32_h3.125e-7.npz"


def main():
    sc = load_case("cases/slider_crank.py")
    ref = np.load(REF)
    t_ref, yref = ref["t"], ref["mid_y_local"]
    out = {}
    for coords in ("1A1F", "1C1F", "1N1F", "1N1A1F", "1N1C1F", "Nodal"):
        t0 = time.perf_counter()
        r = sc.run(coords=coords, beam_theory="exact")
        y = sc.probes(r)["mid_y_local"]
        out[coords] = y
        err = errors(r.t, y, t_ref, yref, (t_ref[0], None), 1000.0)["max_rel"]
        print(
            f"{coords:7s} {r.status} integration {r.stats['wall_time']:.2f} s "
            f"(run {time.perf_counter() - t0:.2f} s), steps {r.stats['steps']}, "
            f"peak {np.abs(y).max():.5f} m, error vs the converged reference {100 * err:.2f} %"
        )
    s = np.abs(yref).max()

    def d(a, b):
        return f"{100 * np.abs(out[a] - out[b]).max() / s:.3g} %"

    print("F1 1A vs 1C:", d("1A1F", "1C1F"))
    print("F2 1N vs 1N1A:", d("1N1F", "1N1A1F"), "; 1N1A vs 1N1C:", d("1N1A1F", "1N1C1F"))
    print("F3 1C vs 1N1C:", d("1C1F", "1N1C1F"))
    print("F4 Nodal vs 1N1C:", d("Nodal", "1N1C1F"))


if __name__ == "__main__":
    main()
