"""Fuzzing the slider-crank's parameters: build (and a short run) or a flexdae error.

Random parameter sets (seeded numpy RNG) mix valid values, borderline ones
(zero, tiny, huge, at the mesh's limits, singular geometry) and invalid ones
(NaN, inf, wrong types, strings that parse and strings that do not, unknown
names). Each set must either build a Model or raise a FlexdaeError; a short
run of some of them must end with Results, a SolverError or another
FlexdaeError: no other exception type, no crash, no hang. The runs go through
``flexdae.studies.stress.run_points`` (a worker process each, with a wall-time limit),
which records an unclean exception as "unclean", a dead worker as "crashed"
and a hang as "timeout".
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexdae as fd
import flexdae.cases.slider_crank as sc
from flexdae.studies.stress import Point, run_points

NAN, INF = float("nan"), float("inf")
ROD = sc.ROD_LENGTH

INVALID = [NAN, INF, -INF, None, "", "abc", [1.0], (1, 2), {"a": 1}, True, object(), 1j]
# per parameter: (valid values, borderline or wrong ones)
VALUES = {
    "rpm": ([2400.0, 300.0, -1000.0, 6000.0, "2400", "1e3"], [0.0, 1e-3, 1e9, "fast"]),
    "coords": (
        ["1N1C", "1A", "1C", "1N", "1N1A", "2N", "4N1C", "Nodal", "nodal", " 1n1c ", "1N1C(3x)"],
        [
            "1N1A(2r)",
            "7N",
            "40N",
            "7N1C",
            "0N",
            "1N1C(1y)",
            "1C(9y)",
            "1N1N",
            "1X",
            "N",
            "1N1C(",
            "RC",
            "3F",
            "1N1F",
        ],
    ),
    "elements": ([4, 8, 16, "8"], [1, 2, 3, 6, 0, -4, 32, 2004, 10**6, 4.0, "eight"]),
    "mass": (["lumped", "consistent"], ["Lumped", "diag"]),
    "attach_dof": (["load", "2y", "3y"], ["3x", "2r", "1y", "5y", "9y", "q", "", 3]),
    "constraint_dof": (["load", "2y", "3y"], ["3x", "2r", "1y", "5y", "9y", "q", "", 3]),
    "youngs_modulus": ([2e11, 2e10, "2e11"], [2e9, 2e15, 2e5, 0.0, -2e11, "x", 1e300]),
    "crank_angle0": ([0.0, math.pi, -1.0, "3.14"], [math.pi / 2, 1e10, "pi"]),
    "crank_length": ([sc.CRANK_LENGTH, 0.1], [ROD, 0.999 * ROD, 1.01 * ROD, 1e-6, 0.0, -0.1]),
    "t_end": ([0.025, "0.01"], [1e-6, 0.0, -1.0, 1e3]),
    "dt_out": ([1e-4, 1e-5, "1e-4"], [0.0, -1e-4, 1.0, 1e-12]),
    "formulation": (["ggl", "index3"], ["GGL", "index-3", "gll", 3]),
    "rtol": ([1e-6, 1e-3, 1e-8, "1e-6"], [1e-10, 1e-14, 1e-15, 0.0, 0.5, -1e-6]),
    "initial": (["undeformed", "quasi-static"], ["quasistatic", "bent"]),
    "geometric_stiffening": ([False, True, "true", "no"], [1, 0]),
}
UNKNOWN = ["rmp", "coord", "element", "E", "youngs", ""]


def random_parameters(rng: np.random.Generator) -> dict:
    """One parameter set: each declared parameter with probability 1/2, drawn
    from its valid values (85 %), its borderline or wrong ones (10 %) or from
    values wrong for any parameter (5 %); an unknown name in 5 % of the sets."""
    out = {}
    for name, (valid, other) in VALUES.items():
        if name not in sc.PARAMETERS or rng.random() < 0.5:
            continue
        u = rng.random()
        pool = valid if u < 0.85 else other if u < 0.95 else INVALID
        out[name] = pool[rng.integers(len(pool))]
    if rng.random() < 0.05:
        out[UNKNOWN[rng.integers(len(UNKNOWN))]] = 1.0
    return out


def test_random_parameters_build_or_raise_a_flexdae_error():
    """400 sets (seed 20240601): each builds or raises a FlexdaeError. The mix
    is such that both outcomes are common (measured: about half build)."""
    rng = np.random.default_rng(20240601)
    built, errors = 0, {}
    for _ in range(400):
        params = random_parameters(rng)
        try:
            model = sc.build(**params)
        except fd.FlexdaeError as e:
            errors[type(e).__name__] = errors.get(type(e).__name__, 0) + 1
            continue
        except Exception as e:  # noqa: BLE001 - the failure this test looks for
            pytest.fail(f"sc.build(**{params!r}) raised {type(e).__name__}: {e}")
        assert isinstance(model, fd.Model)
        built += 1
    print(f"built {built} of 400; errors {errors}")
    assert 50 <= built <= 350, built  # both outcomes exercised
    assert errors.get("InputError", 0) > 20 and errors.get("ModeSetError", 0) > 5


def test_short_runs_end_with_results_or_a_flexdae_error():
    """Sets that build, run for 2 ms of simulated time in worker processes (a
    60 s limit each): every run ends ok, with a SolverError, rejected by a
    FlexdaeError or unbounded (an answer the stress sweep flags, not an
    exception); never unclean, crashed or timed out."""
    rng = np.random.default_rng(7)
    points = []
    while len(points) < 24:
        params = random_parameters(rng)
        params.update(t_end=2e-3, dt_out=1e-3)
        try:
            sc.build(**params)
        except fd.FlexdaeError:
            continue
        elements = params.get("elements", 4)
        if isinstance(elements, int) and elements > 32:
            continue  # a 128-element Nodal rod takes minutes even for 2 ms
        points.append(Point("slider_crank", "fuzz", str(len(points)), "-", params))
    records = run_points(points, jobs=2, timeout=60.0)
    statuses = [r["status"] for r in records]
    bad = [
        (r["status"], r["params"], r["message"][:300])
        for r in records
        if r["status"] not in ("ok", "solver-error", "rejected", "unbounded")
    ]
    print("statuses:", {s: statuses.count(s) for s in set(statuses)})
    assert not bad, bad
    assert statuses.count("ok") >= 8  # most short runs succeed
