"""Index-3 joint reactions of the paper's Nodal rod against GGL's (issue 14, item 1).

The paper's slider-crank (tests/models.py), 4 lumped linear elements,
coords "Nodal", rtol 1e-8, undeformed start, half a revolution (12.5 ms) at
dt_out 1e-5 s; the probe is the force ON the rod BY the slider pin B in the
rod frame.

What was reported: over 0.1 s at dt_out 1e-4 s, index 3's 1 kHz low-passed
reaction was 4.6 % (x) and 1.2 % (y) off an independent reference, GGL's
0.06 % and 0.008 %. What was measured (2026-12-18, 0.1 s, against GGL at rtol
1e-11, ``flexdae.studies.compare.errors``; raw / low-passed at dt_out 1e-5 /
low-passed after keeping every 10th output, i.e. dt_out 1e-4):

=========  =======  ======  ==============  ==============  ================
run        steps    |dq_f|  x raw           x lp (1e-5)     x lp (1e-4)
=========  =======  ======  ==============  ==============  ================
GGL 1e-8   98,438   1.2e-8  7.1e-4          8.5e-7          6.1e-4
idx3 1e-8  28,766   8.9e-7  4.7e-2          9.4e-4          4.6e-2
idx3 1e-9  54,441   2.6e-7  1.1e-2          1.3e-4          6.3e-3
idx3 1e-10 84,012   3.2e-8  1.7e-3          2.9e-5          1.5e-3
=========  =======  ======  ==============  ==============  ================

(|dq_f|: largest error of the rod's elastic coordinates [m].) So:

1. The figure reported is aliasing. At dt_out 1e-4 s (Nyquist 5 kHz) the
   rod's axial modes (first ~2.7 kHz, the chain's highest above 10 kHz) fold
   into the 1 kHz band: GGL's low-passed error rises 700x, index 3's 50x,
   from 1e-5 to 1e-4 s sampling, to the size of the raw error. Sampled at
   1e-5 s, index 3's low-passed reaction is within 0.1 % (x) over 0.1 s.
2. The raw error is the error of the integrated positions, not of the
   recovery of the reactions: in this model the slider-pin multipliers are
   a function of q alone (the pin joins two point masses, the slider and
   node 5; their accelerations follow from the elastic force of element 4),
   so no better velocity (projected, differentiated from q, or GGL's) changes
   them. Index 3 error-tests q only (solve/ida.py: its velocities cannot be
   in IDA's error test), GGL also v with atol_v = atol_q x ~250 rad/s; for the
   rod's axial ringing (w ~ 1.7e4 rad/s) that makes GGL's test ~70x tighter,
   so at the same rtol index 3 takes 3.4x fewer steps and integrates the
   ringing's phase 70x less accurately. Its error falls with rtol (table).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from flexdae.dae.system import System
from flexdae.studies.compare import errors
from tests import models

PARAMS = dict(
    coords="Nodal",
    elements=4,
    mass="lumped",
    youngs_modulus=2.0e11,
    rpm=2400.0,
    crank_angle0=0.0,
    initial="undeformed",
    beam_theory="linear",
    t_end=0.0125,
    dt_out=1e-5,
)
CUTOFF = 1000.0  # Hz, the low-pass of the slider-crank study
REACTIONS = ("reaction_x_local", "reaction_y_local")


@functools.cache
def _run(formulation: str, rtol: float = 1e-8):
    return models.run_slider_crank(formulation=formulation, rtol=rtol, **PARAMS)


def _discrepancy(name, res, ref, every=1):
    """errors() of the probe ``name`` of ``res`` against ``ref``, on every ``every``-th output."""
    p, r = models.slider_crank_probes(res), models.slider_crank_probes(ref)
    s = slice(None, None, every)
    return errors(res.t[s], p[name][s], ref.t[s], r[name][s], (0.0, None), CUTOFF)


def test_index3_low_passed_reactions_agree_with_ggl():
    """Index 3 and GGL at rtol 1e-8, low-passed at 1 kHz, agree within 0.5 %.

    Measured: 6.2e-4 (x) and 1.1e-4 (y) of the low-passed peak (458 N, 261 N,
    2 ms skipped at both ends); the mid-span deflection within 1.8e-6 of its
    peak raw (4,735 index-3 and 12,536 GGL steps; with the atol of 06e6437,
    3.0e-4, 5.0e-5 and 3.6e-6). Tolerances 0.5 % (the issue's requirement)
    and 2e-5 for the deflection."""
    ggl, idx3 = _run("ggl"), _run("index3")
    assert ggl.success and idx3.success
    for name in REACTIONS:
        e = _discrepancy(name, idx3, ggl)
        assert e["lp_max_rel"] < 5e-3, f"{name}: low-passed discrepancy {e['lp_max_rel']:.2e}"
    e = _discrepancy("mid_y_local", idx3, ggl)
    assert e["max_rel"] < 2e-5, f"mid_y_local: discrepancy {e['max_rel']:.2e}"


def test_slider_pin_reaction_is_a_function_of_the_positions_only():
    """The pin-B multipliers do not depend on the velocities, so the index-3
    discrepancy lies in the integrated q (module docstring, point 2).

    At index 3's output states, B's multipliers from the index-1 system with
    GGL's velocities, with zero velocities and with its own agree to
    round-off (measured 2e-13 N against ~1e3 N), while with zero velocities
    the crank pin A's move by 91 N (so the comparison can see a
    velocity dependence). And
    GGL's q with index 3's velocities gives GGL's B reaction exactly."""
    ggl, idx3 = _run("ggl"), _run("index3")
    system = System(models.model_of(PARAMS))
    B = system.layout.joint("B")
    A = system.layout.joint("A")
    t = idx3.t

    def lam(q, v):
        return system.outputs_many(t, np.array(q), np.array(v))["lam"]

    own = lam(idx3.q, idx3.v)
    scale = np.abs(own[:, B]).max()
    for v in (ggl.v, np.zeros_like(idx3.v)):
        other = lam(idx3.q, v)
        assert np.abs(other[:, B] - own[:, B]).max() < 1e-9 * scale
    # the crank's centripetal load at the pin A (its velocity is the driver's, the
    # same in both runs: only v = 0 changes it)
    assert np.abs(lam(idx3.q, np.zeros_like(idx3.v))[:, A] - own[:, A]).max() > 50.0  # [N]
    np.testing.assert_allclose(lam(ggl.q, idx3.v)[:, B], ggl.lam[:, B], rtol=0, atol=1e-9 * scale)
    # and the reported reactions are those of the integrated q (no other source)
    np.testing.assert_allclose(idx3.lam[:, B], own[:, B], rtol=0, atol=1e-9 * scale)


def test_sampling_at_1e_4_aliases_the_raw_discrepancy_into_the_low_pass_band():
    """Kept every 10th output (dt_out 1e-4 s) the low-passed discrepancy grows
    to the size of the raw one (module docstring, point 1).

    Measured on 12.5 ms: x 6.2e-4 -> 6.8e-3 (11x), y 1.1e-4 -> 8.8e-4 (8.2x)
    low-passed; raw 8.4e-3 -> 8.2e-3 and 2.1e-3 -> 1.9e-3 (the same errors,
    fewer samples). Asserted: low-passed growth above 5x, the raw
    discrepancies within 0.7..1.1 of each other, and the coarse low-passed
    one above 0.3x the raw one (measured 0.83, 0.46)."""
    ggl, idx3 = _run("ggl"), _run("index3")
    for name in REACTIONS:
        fine, coarse = _discrepancy(name, idx3, ggl), _discrepancy(name, idx3, ggl, every=10)
        assert coarse["lp_max_rel"] > 5 * fine["lp_max_rel"], (name, fine, coarse)
        assert 0.7 < coarse["max_rel"] / fine["max_rel"] < 1.1, (name, fine, coarse)
        assert coarse["lp_max_rel"] > 0.3 * coarse["max_rel"], (name, coarse)


@pytest.mark.parametrize("name", REACTIONS)
def test_index3_raw_reaction_error_falls_with_rtol(name):
    """The raw discrepancy is index 3's integration error: it falls with rtol.

    Measured on 12.5 ms (raw, against GGL at rtol 1e-8): x 8.4e-3 at rtol
    1e-8 (4,735 steps), 2.2e-4 at 1e-10 (10,680 steps); y 2.1e-3, 9.6e-5.
    Asserted: 1e-10 at least 5x below 1e-8."""
    ggl = _run("ggl")
    loose, tight = (
        _discrepancy(name, _run("index3"), ggl),
        _discrepancy(name, _run("index3", 1e-10), ggl),
    )
    assert tight["max_rel"] < loose["max_rel"] / 5, (name, loose["max_rel"], tight["max_rel"])
