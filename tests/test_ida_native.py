"""IDA's step controller and counters through ``flexdae.solve.ida_native``.

The quasi-static start's trap (``flexdae.solve.ida`` module docstring, "Step
controller"): with IDA's own controller the paper's 1N1C rod, GGL, started
quasi-static at rtol 1e-8, spends half a revolution at BDF order 1 with one
failed doubling per accepted step; with flexdae's (growth <= 1.5x, a new
Jacobian when cj changes by 1 %) it reaches order 5 at once.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

import flexdae as fd
from flexdae.solve import ida, ida_native
from tests.models import slider_crank, slider_crank_probes

HALF_REV = 0.0125  # half a revolution at 2400 rpm [s]


def _run(rtol, initial, **kw):
    return fd.simulate(
        slider_crank(coords="1N1C"),
        HALF_REV,
        rtol=rtol,
        dt_out=HALF_REV / 125,
        initial=initial,
        **kw,
    )


def test_counters_are_idas_own():
    """IDA's Jacobian count read through the pointer equals flexdae's count of its
    own Jacobian callbacks (an independent tally: a wrong pointer cannot match it),
    and IDA's accepted steps plus its failures are the step attempts flexdae counts
    from the residual calls (measured: 505 = 503 + 2 + 0)."""
    res = _run(1e-6, "undeformed")
    s = res.stats
    assert s["jacobian_evaluations"] == s["jacobian_calls"] > 0
    attempts = s["accepted_steps"] + s["error_test_failures"] + s["convergence_failures"]
    assert abs(attempts - s["steps"]) <= 2
    assert 1 <= s["last_order"] <= 5
    assert f"IDA: {s['accepted_steps']} accepted steps" in res.summary()


def test_quasi_static_start_no_longer_sticks_at_order_one(monkeypatch):
    """Measured 2026-12-18 (half a revolution, rtol 1e-8): IDA's controller 5,223
    attempts for 2,731 accepted steps (2,492 failed doublings), flexdae's 244 for
    242 (2 failures), fewer than the 464 of the undeformed start, which has the rod's
    ringing to resolve; mid-span history 1.8e-7 of its peak off a run at rtol 1e-11
    (the trapped run: 3.7e-5)."""
    tuned = _run(1e-8, "quasi-static")
    undeformed = _run(1e-8, "undeformed")
    reference = slider_crank_probes(_run(1e-11, "quasi-static"))["mid_y_local"]
    s = tuned.stats
    assert s["error_test_failures"] < 0.05 * s["accepted_steps"]
    assert s["steps"] < undeformed.stats["steps"]
    y = slider_crank_probes(tuned)["mid_y_local"]
    assert np.abs(y - reference).max() < 1e-6 * np.abs(reference).max()

    # IDA's own controller, as flexdae leaves it above CONTROLLER_MAX_SIZE variables
    monkeypatch.setattr(ida, "CONTROLLER_MAX_SIZE", 0)
    trapped = _run(1e-8, "quasi-static").stats
    assert trapped["error_test_failures"] > 0.5 * trapped["accepted_steps"]
    assert trapped["steps"] > 10 * s["steps"]
    assert trapped["last_order"] is not None  # the counters come at every size


def test_a_run_without_the_pointer_has_no_counters(monkeypatch):
    """ida_native unavailable: IDA's controller, the counters None, the results intact."""
    monkeypatch.setattr(ida_native, "attach", lambda ida: None)
    res = _run(1e-6, "undeformed")
    assert res.success
    assert res.stats["accepted_steps"] is None and res.stats["last_order"] is None
    assert "accepted steps" not in res.summary()


def test_attach_leaves_an_unknown_object_alone(caplog):
    """Anything but scikit-sundae 1.2's object layout: no pointer, one warning, and
    nothing read from memory."""

    class Wrapper:
        _IDA__IDA = object()  # another size than scikit-sundae's Cython IDA

    with caplog.at_level(logging.WARNING, logger="flexdae.solve.ida_native"):
        assert ida_native.attach(Wrapper()) is None
    assert "keeps its defaults" in caplog.text


def test_a_refused_setting_raises_with_the_call_and_flag():
    """IDA's error flag (here IDA_MEM_NULL, -20, for a null memory) comes back as an
    error naming the call, not as a silently ignored setting."""
    native = ida_native.Native(ida_native._library()[0], None)
    with pytest.raises(ValueError, match=r"IDASetEtaMax\(1.5\) returned IDA flag -20"):
        native.set_step_growth(1.5)


def test_trace_gives_idas_error_test_of_every_accepted_step():
    """simulate's ``trace``: for every accepted step IDA's weighted RMS norm of its
    local error estimate is at most 1 (its acceptance test, SUNDIALS IDA guide eq.
    (2.8)); the weights are 1 / (rtol |y_n-1| + atol) of the state the step started
    from (IDA sets them before each step; computed here from the tolerances flexdae
    gave IDA); the steps join up from t0 to t_end;
    their number is IDA's own count of accepted steps."""
    model = slider_crank(coords="1N1C")
    steps = []
    res = fd.simulate(model, 0.004, rtol=1e-6, dt_out=1e-3, trace=steps.append)
    assert len(steps) == res.stats["accepted_steps"] > 50
    t = np.array([s.t for s in steps])
    h = np.array([s.h for s in steps])
    np.testing.assert_allclose(t, np.cumsum(h), rtol=1e-12, atol=1e-15)
    assert t[-1] == pytest.approx(0.004, rel=1e-12)
    norms = np.array([np.sqrt(np.mean((s.error * s.weight) ** 2)) for s in steps])
    assert norms.max() <= 1.0 and norms.max() > 0.05
    from flexdae.dae.system import System

    system = System(model)
    q0, v0 = res.q[0], res.v[0]
    atol = ida.tolerances(system, q0, v0, 1e-6, "ggl")
    for before, s in list(zip(steps, steps[1:]))[::25]:
        np.testing.assert_allclose(s.weight, 1.0 / (1e-6 * np.abs(before.y) + atol), rtol=1e-12)
    assert {s.order for s in steps} <= {1, 2, 3, 4, 5}
