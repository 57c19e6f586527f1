"""Domain errors: each mistake raises its flexdae exception, naming the part and the value.

STYLE.md, convention 5: messages quote the part (body, joint, option), the
offending value and, where one exists, a fix. The physical numbers asserted
here are the ones the messages must carry (the distance a joint is open by,
the time a run stopped at) and the partial results of a failed run.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import flexdae as fd
from flexdae.mbs.bodies import rot


def pendulum(**joint) -> fd.Model:
    """A 1 m pendulum hanging at rest (the same as test_pendulum.py's, simplified)."""
    return fd.Model("pendulum").add(
        fd.RigidBody("bob", 1.0, 1e-3, points={"pin": (0.0, 1.0)}, position=(0.0, -1.0)),
        fd.Revolute("O", ("bob", "pin"), ground=(0.0, 0.0)),
        fd.Gravity(),
    )


def rod_modes(elements=4):
    sec = fd.Section.circle(0.01)
    beam = fd.Beam(0.5, elements, sec, fd.Material(2e11, 7800.0))
    return fd.mode_set(beam, "1N1C")


# -- model structure ---------------------------------------------------------------
def test_joint_on_missing_body():
    model = pendulum().add(fd.Revolute("J", ("bob", "pin"), ("ghost", "cm")))
    with pytest.raises(fd.ModelError) as e:
        fd.simulate(model, 0.1)
    msg = str(e.value)
    assert "'J'" in msg and "'ghost'" in msg and "'bob'" in msg  # joint, bad name, choices


def test_missing_node_of_flexible_body():
    model = fd.Model("m").add(
        fd.FlexibleBody("rod", rod_modes(4)), fd.Revolute("tip", ("rod", 9), ground=(0.5, 0.0))
    )
    with pytest.raises(fd.MeshError) as e:
        fd.simulate(model, 0.1)
    msg = str(e.value)
    assert "'tip'" in msg and "'rod'" in msg and "node 9" in msg and "1..5" in msg


def test_missing_named_point_of_rigid_body():
    model = pendulum().add(fd.Revolute("K", ("bob", "tip"), ground=(1.0, 0.0)))
    with pytest.raises(fd.ModelError) as e:
        fd.simulate(model, 0.1)
    msg = str(e.value)
    assert "'K'" in msg and "'tip'" in msg and "'pin'" in msg  # the point and the ones it has


def test_point_force_on_missing_node():
    model = fd.Model("m").add(
        fd.FlexibleBody("rod", rod_modes(4)), fd.PointForce("f", ("rod", 0), (0, 1))
    )
    with pytest.raises(fd.MeshError) as e:
        fd.simulate(model, 0.1)
    assert "'f'" in str(e.value) and "node 0" in str(e.value)


def test_spring_on_missing_node():
    model = fd.Model("m").add(
        fd.FlexibleBody("rod", rod_modes(4)),
        fd.SpringDamper("sd", ("rod", 6), ground=(1.0, 0.0), stiffness=10.0),
    )
    with pytest.raises(fd.MeshError) as e:
        fd.simulate(model, 0.1)
    assert "'sd'" in str(e.value) and "node 6" in str(e.value)


# -- redundant constraints -----------------------------------------------------------
def test_two_identical_revolutes_are_redundant():
    model = pendulum().add(fd.Revolute("O2", ("bob", "pin"), ground=(0.0, 0.0)))
    with pytest.raises(fd.ConstraintError) as e:
        fd.simulate(model, 0.1)
    msg = str(e.value)
    # the dependent rows and the ones they repeat, by joint and row name
    assert "O2.x" in msg and "O.x" in msg and "redundant" in msg


def test_pin_plus_weld_is_redundant():
    model = pendulum().add(fd.Weld("W", ("bob", "pin")))
    with pytest.raises(fd.ConstraintError) as e:
        fd.simulate(model, 0.1)
    msg = str(e.value)
    assert "W." in msg and "O." in msg


# -- initial conditions ----------------------------------------------------------------
def test_chain_that_cannot_close():
    """Two 1 m links pinned to ground pins 10 m apart: at least 8 m open.

    The Newton projection can only reach the least-squares pose, which leaves
    the chain 10 - 2 = 8 m short, shared among the 4 rows of the 2 pins at the
    ends and the middle pin.
    """
    model = fd.Model("chain").add(
        fd.RigidBody("a", 1.0, 0.1, points={"p": (-0.5, 0), "q": (0.5, 0)}, position=(0.5, 0)),
        fd.RigidBody("b", 1.0, 0.1, points={"p": (-0.5, 0), "q": (0.5, 0)}, position=(1.5, 0)),
        fd.Revolute("left", ("a", "p"), ground=(0.0, 0.0)),
        fd.Revolute("mid", ("a", "q"), ("b", "p")),
        fd.Revolute("right", ("b", "q"), ground=(10.0, 0.0)),
    )
    with pytest.raises(fd.InitialConditionError) as e:
        fd.simulate(model, 0.1)
    msg = str(e.value)
    m = re.search(r"constraint (\S+) is still violated by (\S+)", msg)
    assert m, msg
    joint = m.group(1).split(".")[0]
    assert joint in ("left", "mid", "right")
    # an 8 m gap over the x rows of three pins: the worst row is open by >= 8/3 m
    assert abs(float(m.group(2).rstrip("."))) >= 8 / 3 - 1e-6
    assert "t = 0" in msg


# -- invalid input ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, what",
    [
        ({"mass": 0.0, "inertia": 1.0}, "mass"),
        ({"mass": -2.0, "inertia": 1.0}, "mass"),
        ({"mass": 1.0, "inertia": -1e-3}, "inertia"),
        ({"mass": 1.0, "inertia": float("nan")}, "inertia"),
    ],
)
def test_non_physical_mass_or_inertia(kwargs, what):
    with pytest.raises(fd.InputError) as e:
        fd.RigidBody("link", **kwargs)
    msg = str(e.value)
    assert "'link'" in msg and what in msg and repr(kwargs[what]) in msg


def test_nan_position():
    with pytest.raises(fd.InputError) as e:
        fd.RigidBody("link", 1.0, 1.0, position=(np.nan, 0.0))
    msg = str(e.value)
    assert "link" in msg and "position" in msg and "nan" in msg


def test_nan_angular_velocity_of_flexible_body():
    with pytest.raises(fd.InputError) as e:
        fd.FlexibleBody("rod", rod_modes(), angular_velocity=float("inf"))
    assert "rod" in str(e.value) and "angular_velocity" in str(e.value)


def test_unknown_simulate_option_suggests_the_name():
    with pytest.raises(fd.InputError) as e:
        fd.simulate(pendulum(), 0.1, rtoll=1e-6)
    msg = str(e.value)
    assert "'rtoll'" in msg and "did you mean 'rtol'" in msg


@pytest.mark.parametrize(
    "options, text",
    [
        ({"formulation": "index2"}, "'index2'"),
        ({"rtol": 0.5}, "0.5"),
        ({"initial": "relaxed"}, "'relaxed'"),
    ],
)
def test_bad_simulate_option_values(options, text):
    with pytest.raises(fd.InputError) as e:
        fd.simulate(pendulum(), 0.1, **options)
    assert text in str(e.value)


def test_end_time_before_start():
    with pytest.raises(fd.InputError) as e:
        fd.simulate(pendulum(), -1.0)
    assert "-1.0" in str(e.value)


# -- failures during the run -----------------------------------------------------------
def swinging_pendulum() -> fd.Model:
    theta0 = 1.0
    return fd.Model("pendulum").add(
        fd.RigidBody(
            "bob",
            1.0,
            1e-3,
            points={"pin": (0.0, 1.0)},
            position=-rot(theta0) @ np.array([0.0, 1.0]),
            angle=theta0,
        ),
        fd.Revolute("O", ("bob", "pin"), ground=(0.0, 0.0)),
        fd.Gravity(),
    )


def test_step_limit_gives_solver_error_with_partial_results():
    """A 500 Hz shaker switched on at t = 0.3 s under max_num_steps=100 per output.

    The free swing needs ~20 steps per 0.05 s output interval at rtol 1e-8; the
    shaken one ~20 steps per 2 ms period, so IDA runs out of steps within
    about 10 periods after 0.3 s and the last output kept is t = 0.3 s.
    """

    def shaker(t):
        return (5.0 * np.sin(2 * np.pi * 500 * t), 0.0) if t > 0.3 else (0.0, 0.0)

    model = swinging_pendulum().add(fd.PointForce("shaker", ("bob", "cm"), shaker))
    t_end = 1.0
    with pytest.raises(fd.SolverError) as e:
        fd.simulate(model, t_end, rtol=1e-8, dt_out=0.05, max_num_steps=100)
    err = e.value
    res = err.results
    assert res is not None and res.success is False and "max_num_steps" in res.message
    assert res.t[-1] == pytest.approx(0.3, abs=1e-12) and res.t[-1] < t_end
    assert 0.3 < err.t < 0.32  # stopped about 10 shaker periods after it started
    m = re.search(r"IDA stopped at t = (\S+) s", str(err))
    assert m and float(m.group(1)) == pytest.approx(err.t, rel=1e-5)
    assert "err.results" in str(err)
    # the partial results are physical: the free swing from 1 rad keeps its energy
    assert res.coordinates("bob")["theta"][0] == pytest.approx(1.0, abs=1e-12)
    E = res.total_energy
    assert np.abs(E - E[0]).max() < 1e-6 * 9.81


def test_exception_in_a_force_gives_solver_error_with_partial_results():
    """A force law that fails after t = 0.3 s: the run stops there, not later."""

    def force(t):
        if t > 0.3:
            raise ValueError(f"lookup table ends at 0.3 s, asked for t = {t:.3f}")
        return (0.0, 0.0)

    model = swinging_pendulum().add(fd.PointForce("table", ("bob", "cm"), force))
    with pytest.raises(fd.SolverError) as e:
        fd.simulate(model, 1.0, rtol=1e-6, dt_out=0.05)
    err = e.value
    res = err.results
    assert res.success is False
    assert "lookup table ends at 0.3 s" in str(err) and "ValueError" in str(err)
    # IDA steps past an output time and interpolates back, so the last output
    # kept is one of the two before the force failed at 0.3 s (dt_out 0.05 s)
    assert 0.2 - 1e-12 <= res.t[-1] <= 0.3 + 1e-12
    assert err.t == pytest.approx(res.t[-1], abs=1e-12)
    assert f"t = {res.t[-1]:.6g} s" in str(err)
    # up to there the motion is the free swing: energy kept to 1e-5 of m g L
    E = res.total_energy
    assert np.abs(E - E[0]).max() < 1e-5 * 9.81
