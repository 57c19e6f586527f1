"""Honest solver outcomes: index 3 says when it did not control what it returns, and a
failure's hint follows from what the run was.

The README's first model (a torque-driven four-bar with a spring) is run as the
README builds it. Measured 2026-12-22 against GGL at rtol 1e-11: index 3 at rtol
1e-6 ends "successfully" with a coordinate 43 % of its range off and velocities
110 % off, its integrated velocities missing the velocity constraints by 74 x rtol
of the largest velocity; GGL at the same rtol is within 1.1e-4 (velocities 3.5e-4),
its drift 0.2 x rtol.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np
import pytest

import flexdae as fd

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.fixture(scope="module")
def four_bar():
    """(model, t_end, options) of the README's first model."""
    code = re.search(
        r"```python\n(.*?)```", README.read_text().split("## A first model in Python", 1)[1], re.S
    ).group(1)
    seen = {}

    def keep(model, t_end, **kw):
        seen.update(model=model, t_end=t_end, kw=kw)
        return fd.simulate(model, t_end, **kw)

    scope = {}
    exec(
        compile(code.replace("fd.simulate(", "_keep("), str(README), "exec"),
        {**scope, "_keep": keep},
    )  # noqa: S102
    return seen["model"], seen["t_end"], {k: v for k, v in seen["kw"].items() if k != "rtol"}


def _error(r, ref):
    """Largest error of any coordinate, relative to that coordinate's range in ref."""
    span = np.ptp(ref.q, axis=0)
    keep = span > 1e-9
    return float((np.abs(r.q - ref.q).max(axis=0)[keep] / span[keep]).max())


def test_index3_says_it_did_not_control_the_run_and_it_did_not(four_bar, caplog):
    model, t_end, kw = four_bar
    ref = fd.simulate(model, t_end, **kw, rtol=1e-11)
    with caplog.at_level(logging.WARNING, logger="flexdae.solve.ida"):
        i3 = fd.simulate(model, t_end, **kw, rtol=1e-6, formulation="index3")
    ggl = fd.simulate(model, t_end, **kw, rtol=1e-6)
    # the note is warranted: index 3 is far off, GGL within 100 x rtol
    assert _error(i3, ref) > 1e-2
    assert _error(ggl, ref) < 1e-3
    assert i3.stats["velocity_drift_relative"] > 10 * 1e-6
    note = "index 3 did not control the velocities"
    assert note in i3.summary() and "formulation='ggl' controls them" in i3.summary()
    assert any(note in rec.getMessage() for rec in caplog.records)
    assert note not in ggl.summary() and ggl.stats["velocity_drift_relative"] is None


@pytest.mark.parametrize(
    "formulation, rtol, says, not_says",
    [
        ("index3", 1e-6, "use formulation='ggl'", "loosen"),
        ("ggl", 1e-6, "tighter rtol", "formulation='ggl'"),
        ("ggl", 1e-12, "loosen it", "tighter rtol"),
    ],
)
def test_a_failure_hint_follows_from_the_run(four_bar, formulation, rtol, says, not_says):
    """A run stopped by IDA (here its step limit) hints at what this run can change: GGL
    after index 3, a looser rtol near round-off, never the formulation it already has."""
    model, t_end, kw = four_bar
    with pytest.raises(fd.SolverError) as info:
        fd.simulate(model, t_end, **kw, rtol=rtol, formulation=formulation, max_num_steps=5)
    hint = str(info.value).split("Hint: ", 1)[1]
    assert says in hint and not_says not in hint


def test_an_rtol_near_round_off_is_warned_about(four_bar, caplog):
    model, t_end, kw = four_bar
    with caplog.at_level(logging.WARNING, logger="flexdae.solve.ida"):
        fd.simulate(model, 0.01, **{**kw, "dt_out": 1e-3}, rtol=1e-12)
    assert any("near the round-off" in rec.getMessage() for rec in caplog.records)
