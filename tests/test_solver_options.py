"""Jacobian and linear-solver options give the same answer.

The analytic Jacobian (dense or as CSC data for SuperLU_MT) and
scikit-sundae's grouped difference quotients over flexdae's sparsity pattern
change how IDA's Newton iteration converges, not the solution: over the
paper's slider-crank (1N1C, GGL, rtol 1e-6, 10 ms) the mid-span deflection of
every combination agrees with the analytic dense run to 1e-5 of its
amplitude (measured: <= 1e-7). The pattern must be much sparser than dense.
"""

import numpy as np
import pytest

import flexdae as fd
from flexdae.dae.system import System
from flexdae.solve.ida import sparsity_pattern
from tests.models import slider_crank, slider_crank_probes


def mid(**opts):
    r = fd.simulate(slider_crank(coords="1N1C"), 0.01, rtol=1e-6, dt_out=1e-4, **opts)
    assert r.success
    return slider_crank_probes(r)["mid_y_local"], r.stats


@pytest.fixture(scope="module")
def reference():
    return mid()[0]


@pytest.mark.parametrize(
    "opts",
    [
        {"linsolver": "sparse"},
        {"jacobian": "dq"},
        {"jacobian": "dq", "linsolver": "sparse"},
        {"linsolver": "lapackdense"},
    ],
)
def test_options_agree(reference, opts):
    y, stats = mid(**opts)
    assert np.abs(y - reference).max() < 1e-5 * np.abs(reference).max()
    assert stats["jacobian"] == opts.get("jacobian", "analytic")


def test_pattern_is_sparse_and_covers_the_jacobian():
    s = System(slider_crank(coords="Nodal", elements=8))
    P = sparsity_pattern(s, "ggl").toarray() != 0
    assert P.mean() < 0.25
    jac = s.make_jacobian("ggl")
    rng = np.random.default_rng(7)
    N = P.shape[0]
    J = np.empty((N, N))
    jac(0.03, rng.normal(size=N), rng.normal(size=N), np.zeros(N), 2.0, J)
    assert not np.any((J != 0) & ~P)


def test_unknown_option_values_are_rejected():
    with pytest.raises(fd.InputError, match="jacobian"):
        fd.simulate(slider_crank(), 0.01, jacobian="numeric")
    with pytest.raises(fd.InputError, match="linsolver"):
        fd.simulate(slider_crank(), 0.01, linsolver="gmres")


def test_summary_says_when_the_stiffest_mode_sets_the_step():
    """The exact consistent Nodal 8 rod at BDF order 5: the step settles where h w_max
    ~ 0.5 for its stiffest mode (2 pi x 72 kHz; BDF orders 3-5 are not A-stable), and
    the summary says so; at max_order 2 (A-stable) its steps follow rtol, and fewer
    (measured 2026-12-18 at rtol 1e-4 over these 8 ms: 4,584 against 5,278; with
    IDA's own step controller 4,448 against 7,377), and no note; the paper's 1N1C
    run gets none either."""
    model = slider_crank(coords="Nodal", elements=8, mass="consistent", beam_theory="exact")
    runs = {k: fd.simulate(model, 0.008, rtol=1e-4, max_order=k) for k in (5, 2)}
    w = runs[5].stats["stiffest_frequency"]
    assert w == pytest.approx(model.body("rod").modes.frequencies.max())
    assert 2 * np.pi * 60e3 < w < 2 * np.pi * 90e3
    hw = w * runs[5].stats["mean_step"]
    assert 0.2 < hw < 0.8
    assert "not rtol, set the step" in runs[5].summary()
    assert "note:" not in runs[2].summary()
    assert runs[2].stats["steps"] < runs[5].stats["steps"]
    paper = fd.simulate(slider_crank(coords="1N1C"), 0.1, rtol=1e-6)
    assert "note:" not in paper.summary()
