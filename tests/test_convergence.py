"""Our own convergence evidence for the slider-crank (issue: paper study, item 4).

Nodal coordinates under mesh refinement, and modal sets with more normal
modes on a 16-element rod, converge to one answer: the peak mid-span local
deflection over the first 10 ms (quasi-static start, rtol 1e-7), with the load
at the node at L/4 on every mesh. Measured on 2026-12-14 [m]: Nodal 4/8/16
elements 1.38083e-2 / 1.43587e-2 / 1.44967e-2 (differences 5.5e-4 then
1.4e-4: ratio 0.25, about h^2); 1N/2N/4N on 16 elements 1.45322e-2 /
1.45322e-2 / 1.44934e-2 (4N within 0.023 % of Nodal 16). The test asserts the trend, not these
digits: successive differences shrink (ratio < 0.7), and 4N is closer to the
16-element Nodal value than 1N and within 0.5 %.
"""

import pytest

from flexdae.cases import slider_crank_study as study

PARAMS = {"t_end": 0.01, "dt_out": 1e-4, "rtol": 1e-7, "initial": "quasi-static"}


def peak(coords, elements):
    return study._conv_row(coords, elements, PARAMS, echo=lambda *_: None)["mid_peak"]


@pytest.fixture(scope="module")
def nodal():
    return {n: peak("Nodal", n) for n in (4, 8, 16)}


def test_nodal_refinement_converges(nodal):
    d1 = abs(nodal[8] - nodal[4])
    d2 = abs(nodal[16] - nodal[8])
    assert d2 < 0.7 * d1
    assert d2 / nodal[16] < 0.02


def test_modal_sets_approach_nodal(nodal):
    ref = nodal[16]
    errs = [abs(peak(s, 16) - ref) / ref for s in ("1N", "2N", "4N")]
    assert errs[2] <= errs[0] + 1e-4
    assert errs[2] < 0.005
