"""Session set-up: numba's compiled equations exist before any test runs.

The first use of a scene's parts compiles their equations (``flexdae compile``
does it for the installed cases: tens of seconds on two cores) and caches
them. Compiling once here, in the test process, keeps that cost out of the
tests that run flexdae in worker processes under a wall-time limit
(test_fuzz, test_stress), which would otherwise each compile it, in
parallel, against their limits.
"""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session", autouse=True)
def compiled_equations():
    from flexdae.dae import compiled

    if compiled.AVAILABLE:
        from flexdae.cli.compile import compile_cases

        compile_cases(report=lambda line: None)
    yield
