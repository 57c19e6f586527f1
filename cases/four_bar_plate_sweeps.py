"""The four-bar plate's work-precision grid (``flexdae workprecision
cases/four_bar_plate.py``).

Beside the case (``cases/four_bar_plate.py``); read by
``flexdae.studies.loader.case_table``.
"""

from __future__ import annotations

# The work-precision grid (flexdae workprecision; flexdae.studies.workprecision
# .case_defaults reads these keys).
WORKPRECISION = {
    "base": {"dt_out": 1e-4},
    "grid": {
        "formulation": ("ggl",),
        "coords": ("2N", "4N", "2N1C(B.x)", "4N1C(B.x)", "CB2", "CB4"),
        "rtol": (1e-4, 1e-5, 1e-6, 1e-7, 1e-8),
    },
    "quick_base": {"dt_out": 1e-4, "t_end": 0.005},
    "quick_grid": {
        "formulation": ("ggl",),
        "coords": ("CB4", "2N"),
        "rtol": (1e-4, 1e-6),
    },
    "reference": {"coords": "CB16", "formulation": "ggl"},
    "reference_note": (
        "Craig-Bampton with 16 fixed-interface modes on the same coarse mesh at the "
        "tightest rtol, standing in for Nodal coordinates, which the dense body layer "
        "cannot integrate over a revolution in a study's time (294 s per ms of motion): "
        "the reduction error of the grid's sets (<= 4 normal modes) is measured against a "
        "set four times larger on the same finite elements"
    ),
    "notes": (
        "four-bar plate: first elastic frequency 1726 Hz, 35 times the 50 Hz crank; "
        "the response is mainly quasi-static",
    ),
}
