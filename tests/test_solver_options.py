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
from cases import slider_crank as sc
from flexdae.dae.system import System
from flexdae.solve.ida import sparsity_pattern


def mid(**opts):
    r = fd.simulate(sc.build(coords="1N1C"), 0.01, rtol=1e-6, dt_out=1e-4, **opts)
    assert r.success
    return sc.probes(r)["mid_y_local"], r.stats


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
    s = System(sc.build(coords="Nodal", elements=8))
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
        fd.simulate(sc.build(), 0.01, jacobian="numeric")
    with pytest.raises(fd.InputError, match="linsolver"):
        fd.simulate(sc.build(), 0.01, linsolver="gmres")
