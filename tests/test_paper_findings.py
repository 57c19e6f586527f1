"""The paper's findings F1-F4 as numbers, on the paper's data.

Shin & Yoo's slider-crank (cases/slider_crank.py), 2400 rpm, 4 lumped-mass
elements, GGL at rtol 1e-6, undeformed start, over the first revolution
(t_end 0.025 s, outputs every 2e-5 s: coarser sampling aliases the
Nodal model's higher axial modes into the filter's pass band; the full 0.1 s study is
``flexdae study slider-crank``). Differences are max |a - b| / max |b|.

Bounds, as measured on 2026-12-14 (values in brackets) with margin:
- F1 [6e-6]: 1A and 1C are the same shape scaled, and flexdae scales the
  elastic atol by each mode's largest translation, so the two runs are the
  same computation up to round-off in the scaled coordinates (0 exactly
  with the body-by-body residual; the compiled one rounds differently, and
  IDA's step sequence reacts to it); bound 1e-4: 100x rtol, 20x below F2.
- F2 [<= 0.44 %]: 1N and 1N1A vs 1N1C; bound 2 %.
- F3 [14-58 %]: 1C vs 1N1C; bound: at least 10 %, i.e. 5x the F2 bound.
- F4: deformation [0.19 %] bound 2 %; low-passed (1 kHz, zero phase, after a
  2 ms window at each end) reactions [x 0.49 %, y 0.82 %] bound 5 %; the Nodal
  x reaction's high-frequency RMS [80 % of the amplitude] at least 20 %: the
  Nodal reactions oscillate about the 1N1C ones (the paper's F4 holds).
"""

import numpy as np
import pytest

from flexdae.cases import slider_crank_study as study

QUICK = {"t_end": 0.025, "dt_out": 2e-5}


@pytest.fixture(scope="module")
def runs():
    out = {}
    for s in study.PAPER_SETS:
        res, probes, _ = study.run_set(s, **QUICK)
        assert res.success
        out[s] = (res.t, probes)
    return out


@pytest.fixture(scope="module")
def f(runs):
    return study.findings(runs)


@pytest.mark.parametrize("probe", study.FIG_PROBES)
def test_f1_attachment_equals_constraint(f, probe):
    assert f[f"F1.{probe}"] < 1e-4


@pytest.mark.parametrize("probe", study.FIG_PROBES)
def test_f2_static_modes_matter_little(f, probe):
    assert f[f"F2.{probe}"] < 0.02


@pytest.mark.parametrize("probe", study.FIG_PROBES)
def test_f3_one_constraint_mode_is_not_enough(f, probe):
    assert f[f"F3.{probe}"] > 0.10
    assert f[f"F3.{probe}"] > 5 * f[f"F2.{probe}"]


def test_f4_nodal_deformation_agrees(f):
    assert f["F4.deformation"] < 0.02


@pytest.mark.parametrize("probe", ["reaction_x_local", "reaction_y_local"])
def test_f4_nodal_reactions_oscillate_about_modal(f, probe):
    assert f[f"F4.lowpass.{probe}"] < 0.05
    # pointwise, the Nodal reactions differ much more than their low-passed values
    assert f[f"F4.pointwise.{probe}"] > 3 * f[f"F4.lowpass.{probe}"]


def test_f4_nodal_axial_reaction_rings(f, runs):
    assert f["F4.hf.reaction_x_local"] > 0.2
    # the ringing is the rod's axial vibration: its spectral peak lies in the kHz range
    t, p = runs["Nodal"]
    x = p["reaction_x_local"] - study.lowpass(t, p["reaction_x_local"])
    freq = np.fft.rfftfreq(x.size, t[1] - t[0])[np.argmax(np.abs(np.fft.rfft(x)))]
    assert 1500 < freq < 4500
