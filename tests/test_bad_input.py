"""Bad input as a new user would type it: every public constructor, the case's
parameters and the CLI's ``--set`` reject it with a flexdae error that names
the part, the parameter and the value, before any integration.

STYLE.md, convention 5. Each case below is (what is built, the error class,
substrings the message must contain). Nineteen of them were gaps when this
file was written (a raw TypeError/ValueError from bodies.py,
constraints.py or solve.py, or a silently accepted value) and are fixed.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd
import flexdae.cases.slider_crank as sc
from flexdae.cli import main as cli_main

NAN, INF = float("nan"), float("inf")
SEC = fd.Section.circle(0.01)
MAT = fd.Material(2e11, 7800.0)
BEAM = fd.Beam(0.5, 4, SEC, MAT)
MODES = fd.mode_set(BEAM, "1N1C")


def _raises(make, error, *parts):
    with pytest.raises(error) as info:
        make()
    msg = str(info.value)
    for p in parts:
        assert p in msg, f"{p!r} not in message {msg!r}"
    assert isinstance(info.value, fd.FlexdaeError)
    return msg


# -- fe: Material, Section, Beam ----------------------------------------------------
FE_CASES = {
    "E string": (lambda: fd.Material("2e11", 7800), "youngs_modulus", "'2e11'"),
    "E bool": (lambda: fd.Material(True, 7800), "youngs_modulus", "True"),
    "E list": (lambda: fd.Material([1e9, 2e9], 7800), "youngs_modulus", "[1000000000.0"),
    "E complex": (lambda: fd.Material(2e11 + 1j, 7800), "youngs_modulus", "(200000000000+1j)"),
    "E None": (lambda: fd.Material(None, 7800), "youngs_modulus", "None"),
    "E negative": (lambda: fd.Material(-2e11, 7800), "youngs_modulus", "positive"),
    "E overflow": (lambda: fd.Material(1e400, 7800), "youngs_modulus", "finite"),
    "density inf": (lambda: fd.Material(2e11, INF), "density", "finite"),
    "area zero": (lambda: fd.Section(0.0, 1e-9), "area", "positive, got 0.0"),
    "I nan": (lambda: fd.Section(1e-4, NAN), "second_moment", "finite"),
    "depth negative": (lambda: fd.Section(1e-4, 1e-9, -0.01), "depth", "-0.01"),
    "diameter array": (lambda: fd.Section.circle(np.array([0.01, 0.02])), "diameter", "array"),
    "length string": (lambda: fd.Beam("0.5", 4, SEC, MAT), "length", "'0.5'"),
    "elements float": (lambda: fd.Beam(0.5, 4.0, SEC, MAT), "elements", "4.0"),
    "elements bool": (lambda: fd.Beam(0.5, True, SEC, MAT), "elements", "True"),
    "elements huge": (lambda: fd.Beam(0.5, 10**6, SEC, MAT), "elements", "1000000"),
    "mass typo": (lambda: fd.Beam(0.5, 4, SEC, MAT, mass="lumpd"), "mass", "'lumped'?"),
    "section swapped": (lambda: fd.Beam(0.5, 4, MAT, SEC), "section", "Material("),
    "point_masses list": (lambda: fd.Beam(0.5, 4, SEC, MAT, point_masses=[1.0]), "point_masses"),
    "point mass node bool": (
        lambda: fd.Beam(0.5, 4, SEC, MAT, point_masses={True: 1.0}),
        "point mass at node True",
    ),
    "point mass negative": (
        lambda: fd.Beam(0.5, 4, SEC, MAT, point_masses={2: -0.1}),
        "point_masses[2]",
        "-0.1",
    ),
}


@pytest.mark.parametrize("name", list(FE_CASES))
def test_fe_constructors_reject(name):
    make, *parts = FE_CASES[name]
    _raises(make, fd.InputError, *parts)


# -- modes -----------------------------------------------------------------------------
MODE_CASES = {
    # a static mode at a DOF the reference conditions hold
    "C at held 5y": (lambda: fd.mode_set(BEAM, "1C(5y)"), "5y", "held"),
    "A at held 1x": (lambda: fd.mode_set(BEAM, "1N1A(1x)"), "1x", "held"),
    "C at held 1r, cantilever": (
        lambda: fd.mode_set(BEAM, "1C(1r)", reference="cantilever"),
        "1r",
        "held",
    ),
    # more normal modes than DOFs with mass (7 on 4 lumped elements)
    "8N of 7": (lambda: fd.mode_set(BEAM, "8N"), "8 normal modes", "only 7"),
    "7N1C dependent": (lambda: fd.mode_set(BEAM, "7N1C"), "RC(2y)", "combination"),
    # reference conditions that leave rigid motion (the frame already has it)
    "free rotation": (
        lambda: fd.mode_set(BEAM, "1N", reference=["1x", "1y"]),
        "(1x, 1y)",
        "rotation",
    ),
    "free x translation, Nodal": (
        lambda: fd.mode_set(BEAM, "Nodal", reference=["1y", "3y", "5y"]),
        "x translation",
    ),
    "no reference": (lambda: fd.mode_set(BEAM, "Nodal", reference=[]), "(none)", "rigid"),
    "reference typo": (
        lambda: fd.mode_set(BEAM, "1N", reference="simply_supported"),
        "'simply_supported'",
        "did you mean 'simply-supported'",
    ),
    "reference int": (lambda: fd.mode_set(BEAM, "1N", reference=3), "reference conditions 3"),
    "constraint_dofs None": (
        lambda: fd.mode_set(BEAM, "1C", constraint_dofs=None),
        "constraint modes",
        "None",
    ),
    "beam not a Beam": (lambda: fd.mode_set("rod", "1N"), "'rod'"),
    "spec int": (lambda: fd.mode_set(BEAM, 2), "mode set 2"),
    "spec garbage": (lambda: fd.mode_set(BEAM, "1N+1C"), "'1N+1C'", "does not parse"),
    "CB negative": (lambda: fd.craig_bampton(BEAM, ["3y"], -1), "n_normal", "-1"),
    "CB float": (lambda: fd.craig_bampton(BEAM, ["3y"], 1.5), "n_normal", "1.5"),
    "CB interface string": (lambda: fd.craig_bampton(BEAM, "3y", 1), "interface", "'3y'"),
}


@pytest.mark.parametrize("name", list(MODE_CASES))
def test_mode_sets_that_make_no_sense_are_refused(name):
    make, *parts = MODE_CASES[name]
    _raises(make, fd.InputError, *parts)  # ModeSetError and MeshError are InputErrors


def test_a_rigid_mode_in_the_basis_used_to_run_silently():
    """Holding only 1x, 1y left the rotation about node 1 in a Nodal basis: it
    built (a 2e-4 rad/s 'mode') and simulated without a word, duplicating the
    frame angle; with no reference at all the solver died with a raw
    LinAlgError. Both are refused now, before anything is integrated."""
    for ref in (["1x", "1y"], []):
        with pytest.raises(fd.ModeSetError, match="rigid body"):
            fd.mode_set(BEAM, "Nodal", reference=ref)


# -- forces ------------------------------------------------------------------------------
FORCE_CASES = {
    "gravity scalar": (lambda: fd.Gravity(9.81), "'gravity'", "g must be a vector", "(0, -9.81)"),
    "gravity string": (lambda: fd.Gravity("down"), "g", "'down'"),
    "gravity 3d": (lambda: fd.Gravity((0, 0, -9.81)), "g", "(0, 0, -9.81)"),
    "gravity bodies": (lambda: fd.Gravity(bodies=[1]), "bodies", "[1]"),
    "gravity name": (lambda: fd.Gravity(name=""), "name", "''"),
    "point force 3d": (lambda: fd.PointForce("f", ("rod", 2), (1, 2, 3)), "'f'", "(1, 2, 3)"),
    "point force nan": (lambda: fd.PointForce("f", ("rod", 2), (NAN, 0)), "'f'", "finite"),
    "point force at": (lambda: fd.PointForce("f", "rod", (0, 1)), "'f'", "at", "'rod'"),
    "point force at int body": (lambda: fd.PointForce("f", (1, 2), (0, 1)), "at", "(1, 2)"),
    "point force frame": (
        lambda: fd.PointForce("f", ("rod", 2), (0, 1), frame="Global"),
        "frame",
        "'Global'",
        "did you mean 'global'",
    ),
    "point force name": (lambda: fd.PointForce(None, ("rod", 2), (0, 1)), "name", "None"),
    "spring negative k": (
        lambda: fd.SpringDamper("s", ("a", "cm"), ground=(0, 0), stiffness=-1.0),
        "'s'",
        "stiffness",
        "-1.0",
    ),
    "spring k array": (
        lambda: fd.SpringDamper("s", ("a", "cm"), ground=(0, 0), stiffness=[1.0, 2.0]),
        "stiffness",
    ),
    "spring free length": (
        lambda: fd.SpringDamper("s", ("a", "cm"), ground=(0, 0), free_length=-0.1),
        "free_length",
        "-0.1",
    ),
    "spring a": (lambda: fd.SpringDamper("s", "a", ground=(0, 0)), "'s'", "a must be"),
    "spring ground": (lambda: fd.SpringDamper("s", ("a", "cm"), ground=(0,)), "ground", "(0,)"),
    "torsional a": (lambda: fd.TorsionalSpringDamper("t", 1), "'t'", "a must be a body name"),
    "torsional damping": (
        lambda: fd.TorsionalSpringDamper("t", "a", damping=-0.5),
        "damping",
        "-0.5",
    ),
    "torsional angle0": (lambda: fd.TorsionalSpringDamper("t", "a", angle0="0"), "angle0"),
}


@pytest.mark.parametrize("name", list(FORCE_CASES))
def test_force_constructors_reject(name):
    make, *parts = FORCE_CASES[name]
    _raises(make, fd.InputError, *parts)


def test_a_force_function_returning_garbage_stops_the_run_by_name():
    """A callable force is checked at each call. Wrong from the start (three
    components): refused while the initial state is made consistent, before
    integration, naming the force and t. Turning NaN at t > 0.05 s: the run
    stops there with a SolverError naming the force, partial results kept."""

    def model(fn):
        return fd.Model("p").add(
            fd.RigidBody("bob", 1.0, 1e-3, points={"pin": (0.0, 1.0)}, position=(0.0, -1.0)),
            fd.Revolute("O", ("bob", "pin"), ground=(0.0, 0.0)),
            fd.PointForce("push", ("bob", "cm"), fn),
        )

    _raises(
        lambda: fd.simulate(model(lambda t: (1.0, 0.0, 0.0)), 0.1),
        fd.InputError,
        "'push'",
        "t = 0",
        "(1.0, 0.0, 0.0)",
    )
    with pytest.raises(fd.SolverError) as info:
        fd.simulate(model(lambda t: (NAN if t > 0.05 else 1.0, 0.0)), 0.1, dt_out=0.01)
    err = info.value
    assert "'push'" in str(err) and "finite" in str(err)
    assert err.results is not None and 0.04 - 1e-12 <= err.results.t[-1] <= 0.05 + 1e-12


# -- bodies, joints, drivers, motions, model ----------------------------------------------
OTHER_CASES = [
    pytest.param(lambda: fd.RigidBody("b", 0.0, 1.0), ("'b'", "mass", "0.0"), id="rigid mass 0"),
    pytest.param(lambda: fd.RigidBody("b", "1", 1.0), ("mass", "'1'"), id="rigid mass string"),
    pytest.param(lambda: fd.RigidBody(1, 1.0, 1.0), ("name", "1"), id="rigid name int"),
    pytest.param(
        lambda: fd.RigidBody("b", 1.0, 1.0, position=(NAN, 0)),
        ("position", "nan"),
        id="rigid position nan",
    ),
    pytest.param(
        lambda: fd.RigidBody("b", 1.0, 1.0, position=(1.0,)),
        ("position", "(1.0,)"),
        id="rigid position 1d",
    ),
    pytest.param(
        lambda: fd.RigidBody("b", 1.0, 1.0, angle=(1.0, 2.0)),
        ("angle",),
        id="rigid angle tuple",
    ),
    pytest.param(
        lambda: fd.RigidBody("b", 1.0, 1.0, points=[(0, 1)]),
        ("points",),
        id="rigid points list",
    ),
    pytest.param(
        lambda: fd.FlexibleBody("r", BEAM),
        ("'r'", "modes", "Beam("),
        id="flexible modes=Beam",
    ),
    pytest.param(
        lambda: fd.FlexibleBody("r", MODES, damping=0.01),
        ("damping", "0.01"),
        id="flexible damping float",
    ),
    pytest.param(
        lambda: fd.FlexibleBody("r", MODES, geometric_stiffening="yes"),
        ("geometric_stiffening", "'yes'"),
        id="flexible stiffening string",
    ),
    pytest.param(lambda: fd.Damping.modal(-0.1), ("zeta", "-0.1"), id="damping negative"),
    pytest.param(
        lambda: fd.Damping("viscous", 0.1),
        ("kind", "'viscous'"),
        id="damping unknown kind",
    ),
    pytest.param(
        lambda: fd.Revolute("O", "crank", ground=(0, 0)), ("'O'", "'crank'"), id="revolute a str"
    ),
    pytest.param(
        lambda: fd.Revolute("O", ("c", "O"), ground="00"),
        ("ground", "'00'"),
        id="revolute ground string",
    ),
    pytest.param(
        lambda: fd.Revolute("O", ("c", "O"), ground=(0.0,)),
        ("ground", "(0.0,)"),
        id="revolute ground 1d",
    ),
    pytest.param(
        lambda: fd.Prismatic("s", ("c", "cm"), direction=(0, 0)),
        ("'s'", "direction"),
        id="prismatic zero direction",
    ),
    pytest.param(
        lambda: fd.Prismatic("s", ("c", "cm"), lock_rotation="no"),
        ("lock_rotation", "'no'"),
        id="prismatic lock 'no'",
    ),
    pytest.param(
        lambda: fd.Driver("d", "c", 240.0), ("'d'", "motion", "240.0"), id="driver motion float"
    ),
    pytest.param(
        lambda: fd.Driver("d", "c", fd.Motion.constant(0.0), coordinate="phi"),
        ("coordinate", "'phi'"),
        id="driver coordinate",
    ),
    pytest.param(
        lambda: fd.Motion.constant_speed("fast"), ("speed", "'fast'"), id="motion speed string"
    ),
    pytest.param(
        lambda: fd.Motion.spin_up(4.0, "15"),
        ("duration", "'15'"),
        id="spin_up duration string",
    ),
    pytest.param(
        lambda: fd.Motion.spin_up(4.0, INF),
        ("duration", "inf"),
        id="spin_up duration inf",
    ),
    pytest.param(
        lambda: fd.Motion.ramp(NAN, 1.0),
        ("final_speed", "nan"),
        id="ramp speed nan",
    ),
    pytest.param(lambda: fd.Motion.function(1, 2, 3), ("f", "callable"), id="motion function"),
    pytest.param(
        lambda: fd.Model("m").add(BEAM), ("'m'", "cannot add", "Beam("), id="model add Beam"
    ),
    pytest.param(
        lambda: fd.Model("m").add(fd.RigidBody("b", 1, 1), fd.RigidBody("b", 2, 2)),
        ("'b'", "twice"),
        id="model duplicate",
    ),
]


@pytest.mark.parametrize(("make", "parts"), OTHER_CASES)
def test_other_constructors_reject(make, parts):
    _raises(make, fd.FlexdaeError, *parts)


# -- simulate options ----------------------------------------------------------------------
def pendulum():
    return fd.Model("p").add(
        fd.RigidBody("bob", 1.0, 1e-3, points={"pin": (0.0, 1.0)}, position=(0.0, -1.0)),
        fd.Revolute("O", ("bob", "pin"), ground=(0.0, 0.0)),
        fd.Gravity(),
    )


SIM_CASES = [
    pytest.param(NAN, {}, ("t_end", "nan"), id="t_end nan"),
    pytest.param(-1.0, {}, ("t_end", "-1.0"), id="t_end negative"),
    pytest.param(0.1, {"rtl": 1e-6}, ("'rtl'", "did you mean 'rtol'"), id="unknown option"),
    pytest.param(0.1, {"rtol": "1e-6"}, ("rtol", "'1e-6'"), id="rtol string"),
    pytest.param(0.1, {"rtol": 0.0}, ("rtol", "0.0"), id="rtol zero"),
    pytest.param(0.1, {"formulation": "index-3"}, ("formulation", "'index-3'"), id="formulation"),
    pytest.param(0.1, {"initial": "bent"}, ("initial", "'bent'"), id="initial"),
    pytest.param(0.1, {"dt_out": -1e-3}, ("dt_out", "-0.001"), id="dt_out negative"),
    pytest.param(
        0.1,
        {"dt_out": "1e-3"},
        ("dt_out", "'1e-3'"),
        id="dt_out string",
    ),
    pytest.param(
        0.1,
        {"dt_out": 0.0},
        ("dt_out", "0.0"),
        id="dt_out zero",
    ),
    pytest.param(
        0.1,
        {"dt_out": 1.0},
        ("dt_out", "1.0"),
        id="dt_out > t_end",
    ),
    pytest.param(
        0.1,
        {"t_out": [0.05, 0.0]},
        ("t_out",),
        id="t_out decreasing",
    ),
    pytest.param(
        0.1,
        {"max_num_steps": 0},
        ("max_num_steps", "0"),
        id="max_num_steps 0",
    ),
    pytest.param(
        0.1,
        {"max_order": 7},
        ("max_order", "7"),
        id="max_order 7",
    ),
    pytest.param(
        0.1,
        {"elastic_atol": "stiffness"},
        ("elastic_atol", "stiffness", "deflection"),
        id="elastic_atol unknown",
    ),
    pytest.param(
        0.1,
        {"atol": [1e-6, 1e-6]},
        ("atol",),
        id="atol wrong length",
    ),
    pytest.param(
        0.1,
        {"divergence_bound": -1.0},
        ("divergence_bound", "-1.0"),
        id="divergence_bound negative",
    ),
    pytest.param(
        0.1,
        {"progress": 1},
        ("progress", "1"),
        id="progress not callable",
    ),
]


@pytest.mark.parametrize(("t_end", "options", "parts"), SIM_CASES)
def test_simulate_options_reject_before_integration(t_end, options, parts):
    _raises(lambda: fd.simulate(pendulum(), t_end, **options), fd.InputError, *parts)


# -- the case's parameters and the CLI's --set ------------------------------------------
CASE_CASES = {
    "unknown name": ({"rmp": 2400}, "'rmp'", "Did you mean 'rpm'?"),
    "unparsable": ({"rpm": "fast"}, "rpm='fast'", "float"),
    "nan": ({"rpm": NAN}, "rpm", "nan"),
    "inf string": ({"youngs_modulus": "inf"}, "youngs_modulus", "finite"),
    "E zero": ({"youngs_modulus": 0.0}, "youngs_modulus", "positive"),
    "elements not multiple of 4": ({"elements": 6}, "elements", "multiple of 4", "6"),
    "elements float": ({"elements": 8.0}, "elements", "integer"),
    "coords garbage": ({"coords": "1N1Q"}, "'1N1Q'"),
    "coords int": ({"coords": 5}, "coords", "5"),
    "constraint mode at held DOF": ({"coords": "1C", "constraint_dof": "5y"}, "5y", "held"),
    "too many modes": ({"coords": "8N"}, "8 normal modes"),
    "t_end zero": ({"t_end": 0.0}, "t_end", "0.0"),
    "dt_out negative": ({"dt_out": -1e-5}, "dt_out", "-1e-05"),
    "dt_out zero": ({"dt_out": 0.0}, "dt_out", "positive"),
    "dt_out > t_end": ({"dt_out": 1.0}, "dt_out = 1.0", "t_end"),
    "too many outputs": ({"t_end": 100.0, "dt_out": 1e-6}, "output times"),
    "rtol negative": ({"rtol": -1e-6}, "rtol", "-1e-06"),
    "formulation typo": ({"formulation": "gll"}, "formulation", "did you mean 'ggl'"),
    "initial typo": ({"initial": "quasistatic"}, "initial", "did you mean 'quasi-static'"),
    "mass typo": ({"mass": "Lumped"}, "mass", "'Lumped'"),
    "crank longer than rod": ({"crank_length": 0.5}, "crank_length", "full revolution"),
    "crank length negative": ({"crank_length": -0.1}, "crank_length", "-0.1"),
}


@pytest.mark.parametrize("name", list(CASE_CASES))
def test_slider_crank_parameters_reject(name):
    params, *parts = CASE_CASES[name]
    _raises(lambda: sc.build(**params), fd.InputError, *parts)


@pytest.mark.parametrize(
    ("sets", "parts"),
    [
        (["rpm=fast"], ("rpm='fast'", "does not parse")),
        (["rmp=2400"], ("'rmp'", "Did you mean 'rpm'?", "parameters of slider_crank")),
        (["youngs_modulus=-2e11"], ("youngs_modulus", "positive")),
        (["elements=4.5"], ("elements='4.5'", "int")),
        (["rtol=nan"], ("rtol", "finite")),
        (["coords=2N2C"], ("2N2C",)),
        (["rpm"], ("--set 'rpm'", "name=value")),
        (["formulation=index2"], ("formulation", "'index2'")),
    ],
)
def test_cli_set_rejects_with_a_message_and_exit_code_2(sets, parts, capsys):
    args = ["run", "cases/slider_crank.py"]
    for s in sets:
        args += ["--set", s]
    assert cli_main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexdae: error: ")
    for p in parts:
        assert p in err, f"{p!r} not in {err!r}"
    assert "Traceback" not in err


def test_validation_happens_before_any_integration(monkeypatch):
    """A bad end time is refused by build(): simulate is never reached."""

    def no_integration(*args, **kwargs):
        raise AssertionError("simulate was called with a bad t_end")

    monkeypatch.setattr(fd, "simulate", no_integration)
    with pytest.raises(fd.InputError, match="t_end must be positive, got -1.0"):
        sc.run(t_end=-1.0)
