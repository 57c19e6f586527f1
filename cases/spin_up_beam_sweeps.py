"""The spin-up beam's stress sweeps (``flexdae stress spin_up_beam``).

Beside the case (``cases/spin_up_beam.py``); read by
``flexdae.studies.loader.case_table``.
"""

from __future__ import annotations

# The stress sweeps (flexdae stress; flexdae.studies.stress.sweeps_of): name ->
# list of (label, parameter overrides), full and quick lists; each point runs
# with every formulation. "size" is the body length the drifts and deflections
# are measured against; "base" the parameters of every point.
STRESS_SWEEPS = {
    # Kane's beam, L = 10 m; base: the case's default coordinates, 5 s of the
    # 15 s spin-up (the linear model diverges above 1.86 rad/s only later)
    "size": 10.0,
    "base": {"t_end": 5.0, "dt_out": 0.01},
    "full": {
        "speed": [
            (f"{w:g} rad/s", {"spin_rate": w, "spin_up_time": 2.0})
            for w in (1.0, 2.0, 4.0, 10.0, 20.0)
        ],
        "stiffening": [
            (
                f"{w:g} rad/s {'stiff' if g else 'linear'}",
                {"spin_rate": w, "spin_up_time": 2.0, "geometric_stiffening": g},
            )
            for w in (1.0, 4.0, 10.0)
            for g in (True, False)
        ],
        "mesh": [(f"{n} el", {"elements": n}) for n in (4, 10, 20, 40)],
        "modes": [(c, {"coords": c}) for c in ("1N", "3N", "5N", "9N", "Nodal")],
        "end_time": [(f"{t:g} s", {"t_end": t}) for t in (5.0, 20.0, 100.0)],
        "tolerance": [(f"{r:g}", {"rtol": r}) for r in (1e-3, 1e-4, 1e-5, 1e-6, 1e-8, 1e-10)],
    },
    "quick": {
        "stiffening": [
            (
                f"10 rad/s {'stiff' if g else 'linear'}",
                {"spin_rate": 10.0, "t_end": 8.0, "geometric_stiffening": g},
            )
            for g in (True, False)
        ],
        "modes": [(c, {"coords": c}) for c in ("3N", "Nodal")],
        "tolerance": [(f"{r:g}", {"rtol": r}) for r in (1e-3, 1e-7)],
    },
}
