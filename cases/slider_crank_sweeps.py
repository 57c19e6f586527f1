"""The slider-crank's study tables: the work-precision grid and the stress sweeps.

Beside the case (``cases/slider_crank.py``), read by ``flexdae workprecision
cases/slider_crank.py`` and ``flexdae stress slider_crank``
(``flexdae.studies.loader.case_table``).
"""

from __future__ import annotations

import math

from flexdae.cases.slider_crank import ROD_LENGTH, YOUNGS_MODULUS

# The work-precision grid (flexdae workprecision; flexdae.studies.workprecision
# .case_defaults reads these keys):
#   base, quick_base: parameters of every run (the grid overrides them)
#   grid, quick_grid: the axes (Cartesian product) or a list of points
#   reference: parameter overrides of the converged reference run
#   reference_note: why that reference is converged (goes to the report)
#   notes: further lines of the report
WORKPRECISION = {
    "base": {"dt_out": 1e-4},
    "grid": {
        "formulation": ("index3", "ggl"),
        "coords": ("1A", "1C", "1N", "1N1A", "1N1C", "Nodal", "2N", "4N1C"),
        "rtol": (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9),
    },
    "quick_base": {"dt_out": 1e-4, "t_end": 0.025},
    "quick_grid": {
        "formulation": ("index3", "ggl"),
        "coords": ("1N1C", "1N"),
        "rtol": (1e-3, 1e-5, 1e-7),
    },
    "reference": {"coords": "4N1C", "elements": 16, "formulation": "ggl"},
    "reference_note": (
        "modal 4N1C on 16 elements (the load at L/4). In the slider-crank study's "
        "convergence table (flexdae study slider-crank, report.md) 4N1C agrees with Nodal "
        "coordinates on the same 16 elements to a few 1e-5 in the peak mid-span deflection, "
        "while the 16-element mesh itself is a few 1e-3 below the mesh-converged value: "
        "deflection errors below that level are not resolved by this reference. Modal sets "
        "carry no axial vibration: raw reaction errors of Nodal runs contain their ~2.7 kHz "
        "axial ringing; compare the low-passed errors for those"
    ),
    "notes": (
        "slider-crank, Nodal runs: at dt_out 1e-4 s the model's higher axial modes alias "
        "into the low-pass band; use --set dt_out=2e-5 when the low-passed Nodal reactions "
        "matter",
    ),
}

_REV = 60.0 / 2400.0  # s, one crank revolution at the default 2400 rpm
_E_SCALES = (1e-2, 1e-1, 1.0, 1e1, 1e2, 1e3, 1e4)


def _rev(rpm: float) -> float:
    return 60.0 / rpm


# The stress sweeps (flexdae stress; flexdae.studies.stress.sweeps_of): name ->
# list of (label, parameter overrides), full and quick lists; each point runs
# with every formulation. "size" is the body length the drifts and deflections
# are measured against; "base" the parameters of every point.
STRESS_SWEEPS = {
    "size": ROD_LENGTH,
    "base": {"coords": "1N1C", "t_end": _REV, "dt_out": 1e-4, "rtol": 1e-6},
    "full": {
        "stiffness": [(f"E x {s:g}", {"youngs_modulus": YOUNGS_MODULUS * s}) for s in _E_SCALES],
        "speed": [
            (f"{r:g} rpm", {"rpm": float(r), "t_end": _rev(r), "dt_out": _rev(r) / 250})
            for r in (300, 1000, 2400, 5000, 10000)
        ],
        "mesh": [(f"{n} el", {"elements": n}) for n in (4, 8, 16, 32, 64, 128)],
        "mesh_nodal": [
            (f"Nodal {n} el", {"coords": "Nodal", "elements": n}) for n in (4, 8, 16, 32, 64, 128)
        ],
        # 32 elements, simply supported: 2 x 33 - 3 = 63 DOFs with mass, so up to
        # 62 normal modes plus the constraint mode fit
        "modes": [(f"{k}N1C", {"coords": f"{k}N1C", "elements": 32}) for k in (1, 2, 4, 8, 16, 32)],
        "end_time": [(f"{k} rev", {"t_end": k * _REV, "dt_out": 1e-4}) for k in (1, 10, 100)],
        "tolerance": [
            (f"{r:g}", {"rtol": r}) for r in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
        ],
        "singular": [
            ("Lc = 0.99 Lr", {"crank_length": 0.99 * ROD_LENGTH}),
            ("Lc = Lr", {"crank_length": ROD_LENGTH}),
            ("Lc = Lr, Nodal", {"crank_length": ROD_LENGTH, "coords": "Nodal"}),
            ("Lc = Lr from pi/2", {"crank_length": ROD_LENGTH, "crank_angle0": math.pi / 2}),
        ],
        "toggle": [
            (f"start {name}", {"crank_angle0": a})
            for name, a in (
                ("0", 0.0),
                ("pi/2", math.pi / 2),
                ("pi", math.pi),
                ("3pi/2", 1.5 * math.pi),
            )
        ],
        # the extreme points with the three beam theories side by side (1N1C1F: the
        # foreshortening shape lets the exact and von Karman rods bend without locking)
        "theories": [
            (f"{label} {theory}", {**over, "coords": "1N1C1F", "beam_theory": theory})
            for label, over in (
                ("E x 0.01", {"youngs_modulus": YOUNGS_MODULUS * 1e-2}),
                ("E x 0.1", {"youngs_modulus": YOUNGS_MODULUS * 1e-1}),
                ("10000 rpm", {"rpm": 1e4, "t_end": _rev(1e4), "dt_out": _rev(1e4) / 250}),
            )
            for theory in ("linear", "von-karman", "exact")
        ],
    },
    "quick": {
        "stiffness": [
            (f"E x {s:g}", {"youngs_modulus": YOUNGS_MODULUS * s}) for s in (1e-2, 1.0, 1e4)
        ],
        "speed": [
            (f"{r:g} rpm", {"rpm": float(r), "t_end": _rev(r), "dt_out": _rev(r) / 250})
            for r in (300, 10000)
        ],
        "mesh": [(f"{n} el", {"elements": n}) for n in (4, 64)],
        "mesh_nodal": [("Nodal 4 el", {"coords": "Nodal", "elements": 4, "t_end": _REV / 4})],
        "modes": [(f"{k}N1C", {"coords": f"{k}N1C", "elements": 32}) for k in (1, 8)],
        "end_time": [(f"{k} rev", {"t_end": k * _REV}) for k in (1, 4)],
        "tolerance": [(f"{r:g}", {"rtol": r}) for r in (1e-3, 1e-9)],
        "singular": [
            ("Lc = Lr", {"crank_length": ROD_LENGTH}),
            ("Lc = Lr from pi/2", {"crank_length": ROD_LENGTH, "crank_angle0": math.pi / 2}),
        ],
        "toggle": [("start pi", {"crank_angle0": math.pi})],
    },
}
