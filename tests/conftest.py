"""Session set-up: numba's compiled equations exist before any test runs.

The first use of ``flexdae.dae.compiled`` in a fresh checkout compiles the
equations (about two minutes on two cores) and caches them next to
equations.py. Compiling once here, in the test process, keeps that cost out
of the tests that run flexdae in worker processes under a wall-time limit
(test_fuzz, test_stress), which would otherwise each compile it, in
parallel, against their limits.
"""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="session", autouse=True)
def compiled_equations():
    from flexdae.dae import compiled

    if compiled.AVAILABLE:
        from cases import slider_crank
        from flexdae.dae.system import System

        system = System(slider_crank.build(coords="1N1C", geometric_stiffening=True))
        for formulation in ("ggl", "index3"):
            system.residual_function(formulation, "numba")
            system.jacobian_function(formulation, "numba")
        q, v = system.model.initial_coordinates()
        system.outputs_many(np.zeros(2), np.tile(q, (2, 1)), np.tile(v, (2, 1)), backend="numba")
        system.powers_many(np.zeros(2), np.tile(q, (2, 1)), np.tile(v, (2, 1)), backend="numba")
    yield
