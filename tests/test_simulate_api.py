"""simulate's keyword-only options, Results' status and immutability, the lean output loop.

Expected values: the free pendulum (1 m, 1 kg, from 1 rad) keeps its energy
m g L (1 - cos 1) to the tolerance; the step-limited shaker, the failing
force law and the soft slider-crank rod are the failure cases of
tests/test_dae_errors.py and tests/test_stress.py, here with ``throw=False``.
"""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

import flexdae as fd
from flexdae.solve import ida
from tests import models

G = 9.81


def pendulum(*forces) -> fd.Model:
    theta0 = 1.0
    c, s = np.cos(theta0), np.sin(theta0)
    return fd.Model("pendulum").add(
        fd.RigidBody("bob", 1.0, 1e-3, points={"pin": (0.0, 1.0)}, position=(s, -c), angle=theta0),
        fd.Revolute("O", ("bob", "pin"), ground=(0.0, 0.0)),
        fd.Gravity(),
        *forces,
    )


# -- the signature --------------------------------------------------------------------
EXPECTED_DEFAULTS = {
    "formulation": "ggl",
    "rtol": 1e-6,
    "atol": None,
    "dt_out": None,
    "t_out": None,
    "t0": 0.0,
    "initial": "undeformed",
    "max_num_steps": 100_000,
    "first_step": 0.0,
    "max_step": 0.0,
    "max_order": 5,
    "elastic_atol": "length",
    "linsolver": "auto",
    "jacobian": "analytic",
    "backend": "auto",
    "divergence_bound": 0.5,
    "progress": None,
    "throw": True,
    "save": None,
    "flush_interval": 10.0,
    "flush_outputs": None,
    "on_flush": None,
    "memory_limit": None,
    "trace": None,
}


def test_options_are_keyword_only_documented_and_have_the_documented_defaults():
    for fn in (ida.simulate, fd.simulate):
        params = inspect.signature(fn).parameters
        assert list(params)[:2] == ["model", "t_end"]
        opts = {k: p for k, p in params.items() if k not in ("model", "t_end")}
        assert {k: p.default for k, p in opts.items()} == EXPECTED_DEFAULTS
        assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in opts.values())
    assert ida.OPTIONS == tuple(EXPECTED_DEFAULTS)
    doc = ida.simulate.__doc__
    for name in EXPECTED_DEFAULTS:
        assert f"\n    {name} :" in doc, name  # each option has its numpydoc entry
    assert fd.simulate.__doc__ == doc


@pytest.mark.parametrize(
    "kwargs, parts",
    [
        ({"rtoll": 1e-6}, ("'rtoll'", "did you mean 'rtol'")),
        ({"dtout": 0.1}, ("'dtout'", "did you mean 'dt_out'")),
        ({"trow": False}, ("'trow'", "did you mean 'throw'")),
        ({"zzz": 1}, ("'zzz'", "options: [")),
    ],
)
def test_unknown_option_is_an_input_error_naming_it(kwargs, parts):
    with pytest.raises(fd.InputError) as info:
        fd.simulate(pendulum(), 0.1, **kwargs)
    for p in parts:
        assert p in str(info.value)


def test_positional_option_is_an_input_error():
    with pytest.raises(fd.InputError, match="keyword-only"):
        fd.simulate(pendulum(), 0.1, "ggl")


def test_throw_must_be_a_bool():
    with pytest.raises(fd.InputError, match="throw must be True or False"):
        fd.simulate(pendulum(), 0.1, throw="no")


# -- Results: status, immutability, round trip ---------------------------------------
@pytest.fixture(scope="module")
def swing():
    """1 s of the free swing, outputs every 0.01 s."""
    return fd.simulate(pendulum(), 1.0, dt_out=0.01, rtol=1e-8)


def test_a_complete_run_reports_reached_t_end(swing):
    assert swing.status is fd.Status.REACHED_T_END and swing.status == "reached_t_end"
    assert swing.success is True and swing.message == "reached t_end"
    assert swing.t[-1] == 1.0 and swing.t.size == 101
    E = swing.total_energy
    assert E[0] == pytest.approx(-G * np.cos(1.0), rel=1e-12)  # V = -m g L cos(theta0)
    assert np.abs(E - E[0]).max() < 1e-6 * G


def test_results_are_immutable(swing):
    with pytest.raises(dataclasses.FrozenInstanceError):
        swing.status = fd.Status.SOLVER_FAILURE
    with pytest.raises(AttributeError):
        swing.success = False  # a property of status
    for arr in (swing.t, swing.q, swing.v, swing.a, swing.lam, swing.mu):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        swing.drift["position"][0] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        swing.joints["O"]["bodies"]["bob"]["force"][0, 0] = 0.0
    # views hand out new arrays the caller may change
    f = swing.reaction("O", on="bob")
    f[0, 0] = 1.0
    assert swing.joints["O"]["bodies"]["bob"]["force"][0, 0] != 1.0


@pytest.mark.parametrize("status", list(fd.Status))
def test_save_and_load_round_trip_the_status(swing, tmp_path, status):
    pytest.importorskip("h5py")
    res = dataclasses.replace(swing, status=status, message=f"test {status}")
    res.save(tmp_path / "r.h5")
    back = fd.Results.load(tmp_path / "r.h5")
    assert back.status is status and back.success == (status is fd.Status.REACHED_T_END)
    assert back.message == f"test {status}"
    np.testing.assert_array_equal(back.q, swing.q)
    np.testing.assert_array_equal(back.reaction("O"), swing.reaction("O"))


def test_an_old_file_without_status_loads_from_success(swing, tmp_path):
    h5py = pytest.importorskip("h5py")
    swing.save(tmp_path / "r.h5")
    with h5py.File(tmp_path / "r.h5", "a") as h:
        del h.attrs["status"]
        h.attrs["success"] = False
    assert fd.Results.load(tmp_path / "r.h5").status is fd.Status.SOLVER_FAILURE


def test_status_is_validated():
    with pytest.raises(fd.InputError, match="status must be one of"):
        fd.Results(
            status="fine", message="", formulation="ggl", t=np.zeros(1), q=np.zeros((1, 1)),
            v=np.zeros((1, 1)), a=np.zeros((1, 1)), lam=np.zeros((1, 0)), mu=None,
            coord_names=(), row_names=(), bodies={}, joints={}, drift={}, energy={},
        )  # fmt: skip


# -- failures: throw=False returns, throw=True raises; both carry the status ---------
def shaker(t):
    return (5.0 * np.sin(2 * np.pi * 500 * t), 0.0) if t > 0.3 else (0.0, 0.0)


def test_solver_failure_with_throw_false_returns_the_partial_results():
    """500 Hz shaker from 0.3 s under max_num_steps 100 (test_dae_errors): IDA
    runs out of steps in the interval after the output at 0.3 s."""
    model = pendulum(fd.PointForce("shaker", ("bob", "cm"), shaker))
    kw = {"rtol": 1e-8, "dt_out": 0.05, "max_num_steps": 100}
    res = fd.simulate(model, 1.0, throw=False, **kw)
    assert res.status is fd.Status.SOLVER_FAILURE and not res.success
    assert "max_num_steps" in res.message
    assert res.t[-1] == pytest.approx(0.3, abs=1e-12)
    with pytest.raises(fd.SolverError) as info:
        fd.simulate(model, 1.0, **kw)
    err = info.value
    assert err.results.status is fd.Status.SOLVER_FAILURE
    np.testing.assert_array_equal(err.results.q, res.q)  # the same run either way


def test_callback_error_keeps_the_outputs_before_it():
    def table(t):
        if t > 0.3:
            raise ValueError("table ends at 0.3 s")
        return (0.0, 0.0)

    res = fd.simulate(
        pendulum(fd.PointForce("table", ("bob", "cm"), table)), 1.0, dt_out=0.05, throw=False
    )
    assert res.status is fd.Status.CALLBACK_ERROR and "ValueError: table ends" in res.message
    assert 0.2 - 1e-12 <= res.t[-1] <= 0.3 + 1e-12
    assert np.abs(res.total_energy - res.total_energy[0]).max() < 1e-5 * G


def test_divergence_stops_at_the_bound_with_status_diverged():
    """E x 0.01: the rod's first bending frequency falls below the crank speed
    and its deflection grows past half its length (tests/test_stress.py); the
    root function stops IDA where the largest nodal translation reaches
    0.5 x 0.3048 m, and the results end at the next output time, the first
    past the bound (measured 8.6 ms)."""
    model = models.slider_crank(coords="1N1C", youngs_modulus=2e9)
    res = fd.simulate(model, 0.03, dt_out=1e-4, throw=False)
    assert res.status is fd.Status.DIVERGED and "exceeds 0.5 x body length" in res.message
    u = res.deformation("rod")  # (T, nodes, 2)
    defl = np.abs(u).max(axis=(1, 2))
    assert defl[-1] > 0.5 * models.ROD_LENGTH and np.all(defl[:-1] < 0.5 * models.ROD_LENGTH)
    assert 0.005 < res.t[-1] < 0.02
    np.testing.assert_allclose(res.t, 1e-4 * np.arange(res.t.size), rtol=0, atol=1e-15)
    with pytest.raises(fd.SolverError) as info:
        fd.simulate(model, 0.03, dt_out=1e-4)
    assert info.value.results.status is fd.Status.DIVERGED
    assert info.value.t == pytest.approx(res.t[-1], rel=1e-12)


# -- progress --------------------------------------------------------------------------
def test_progress_sees_increasing_output_times_up_to_t_end():
    seen = []
    res = fd.simulate(pendulum(), 1.0, dt_out=0.01, progress=seen.append)
    assert res.success and seen[-1] == 1.0
    assert np.all(np.diff(seen) > 0) and set(seen) <= set(res.t.tolist())


def test_an_exception_in_progress_is_a_callback_error():
    def cb(t):
        if t >= 0.5:
            raise RuntimeError("stop here")

    res = fd.simulate(pendulum(), 1.0, dt_out=0.01, progress=cb, throw=False)
    assert res.status is fd.Status.CALLBACK_ERROR and "RuntimeError: stop here" in res.message
    assert 0.4 < res.t[-1] < 0.6


# -- the output grid costs no extra steps -------------------------------------------
def test_output_times_do_not_change_the_integration():
    """IDA interpolates the outputs (normal mode): 10x more output times take
    the same steps and give the same states at the common times (to the
    interpolation error, far below the tolerance)."""
    coarse = fd.simulate(pendulum(), 1.0, dt_out=0.01)
    fine = fd.simulate(pendulum(), 1.0, dt_out=0.001)
    assert fine.stats["steps"] == coarse.stats["steps"]
    np.testing.assert_allclose(fine.q[::10], coarse.q, rtol=0, atol=1e-12)
