"""Models the library's tests build for themselves, not the example cases.

``slider_crank(...)`` is the paper's slider-crank (Shin & Yoo: a rigid crank
driven at constant speed, an elastic connecting rod of Euler-Bernoulli
elements, a rigid slider on the X axis, three times the rod's weight at the
node at L/4), built here from the paper's data: the mechanism of the example
``cases/slider_crank.py``, owned by the tests, so that an example can change
as an example without moving the tests of the library, and a test says what
it runs. ``run_slider_crank`` simulates it with ``simulate``'s defaults of the
example's parameters; ``slider_crank_probes`` are the paper's outputs.

Tests of the examples themselves (their parameters, the paper's study, the
cases' own checks) import ``flexdae.cases``.
"""

from __future__ import annotations

import inspect

import numpy as np

import flexdae as fd

# the paper's data
CRANK_LENGTH = 1.524e-1  # m
CRANK_MASS = 3.781e-2  # kg
CRANK_INERTIA = 7.328e-5  # kg m^2 about its centre of mass
SLIDER_MASS = 3.781e-2  # kg
SLIDER_INERTIA = 1e-6  # kg m^2; the slider does not rotate (locked), any value works
ROD_LENGTH = 3.048e-1  # m
ROD_DIAMETER = 6.350e-3  # m
ROD_MASS = 7.562e-2  # kg
YOUNGS_MODULUS = 2.0e11  # Pa
GRAVITY = 9.81  # m/s^2, for the load only
RPM = 2400.0  # crank speed


def slider_crank(
    *,
    coords: str = "1N1C",
    elements: int = 4,
    mass: str = "lumped",
    rpm: float = RPM,
    youngs_modulus: float = YOUNGS_MODULUS,
    crank_angle0: float = 0.0,
    crank_length: float = CRANK_LENGTH,
    beam_theory: str = "linear",
    static_dof: str | None = None,
    quasi_static_above: float | None = None,
) -> fd.Model:
    """The paper's slider-crank.

    Parameters
    ----------
    coords : str
        The rod's mode set (``fd.mode_set``): ``"1N1C"``, ``"Nodal"``, ..., or
        ``"CB"``: every fixed-interface mode with the slider pin's axial DOF as
        interface (``fd.craig_bampton``; the span of "Nodal").
    elements : int
        Rod elements, a multiple of 4 (the load acts at the node at L/4).
    mass : {"lumped", "consistent"}
    rpm : float
        Crank speed [rpm].
    youngs_modulus : float
        Of the rod [Pa].
    crank_angle0 : float
        Initial crank angle [rad] (0: every body on the X axis).
    crank_length : float
        [m], at most the rod's length.
    beam_theory : {"linear", "von-karman", "exact"}
    static_dof : str, optional
        DOF of the attachment and constraint modes; default the transverse DOF
        of the loaded node (``"2y"`` on 4 elements).
    quasi_static_above : float, optional
        The rod's ``FlexibleBody`` option [Hz].
    """
    if elements % 4:
        raise ValueError(f"slider_crank: elements must be a multiple of 4, got {elements}")
    sec = fd.Section.circle(ROD_DIAMETER)
    rho = ROD_MASS / (ROD_LENGTH * sec.area)
    beam = fd.Beam(ROD_LENGTH, elements, sec, fd.Material(youngs_modulus, rho), mass=mass)
    load_node = elements // 4 + 1
    dof = static_dof or f"{load_node}y"
    if coords == "CB":
        modes = fd.craig_bampton(beam, [f"{beam.n_nodes}x"])
    else:
        modes = fd.mode_set(
            beam,
            coords,
            attach_dofs=[dof],
            constraint_dofs=[dof],
            rotations="coordinates" if beam_theory == "exact" else "condensed",
        )
    tip = crank_length * np.array([np.cos(crank_angle0), np.sin(crank_angle0)])
    slider_x = tip[0] + np.sqrt(ROD_LENGTH**2 - tip[1] ** 2)
    omega = rpm * 2 * np.pi / 60
    return fd.Model("slider_crank").add(
        fd.RigidBody(
            "crank",
            CRANK_MASS,
            CRANK_INERTIA,
            points={"O": (-crank_length / 2, 0.0), "A": (crank_length / 2, 0.0)},
            position=tip / 2,
            angle=crank_angle0,
        ),
        fd.FlexibleBody(
            "rod",
            modes,
            beam_theory=beam_theory,
            quasi_static_above=quasi_static_above,
            position=tip,
            angle=np.arctan2(-tip[1], slider_x - tip[0]),
        ),
        fd.RigidBody("slider", SLIDER_MASS, SLIDER_INERTIA, position=(slider_x, 0.0)),
        fd.Revolute("O", ("crank", "O"), ground=(0.0, 0.0)),
        fd.Revolute("A", ("crank", "A"), ("rod", 1)),
        fd.Revolute("B", ("rod", beam.n_nodes), ("slider", "cm")),
        fd.Prismatic("slide", ("slider", "cm"), direction=(1.0, 0.0)),
        fd.Driver("drive", "crank", fd.Motion.constant_speed(omega, crank_angle0)),
        fd.PointForce("load", ("rod", load_node), (0.0, -3 * ROD_MASS * GRAVITY)),
    )


def run_slider_crank(
    *,
    t_end: float = 0.1,
    dt_out: float = 1e-5,
    formulation: str = "ggl",
    rtol: float = 1e-6,
    max_order: int = 5,
    elastic_atol: str = "length",
    initial: str = "undeformed",
    **model,
) -> fd.Results:
    """``simulate`` the slider-crank of ``slider_crank(**model)`` (4 revolutions by default)."""
    return fd.simulate(
        slider_crank(**model),
        t_end,
        dt_out=dt_out,
        formulation=formulation,
        rtol=rtol,
        max_order=max_order,
        elastic_atol=elastic_atol,
        initial=initial,
    )


def slider_crank_probes(results: fd.Results) -> dict:
    """The paper's outputs over time.

    mid_y_local       local y deformation of the mid-span node [m]
    reaction_x_local  force ON the rod BY the slider, rod frame x [N] (>0: tension)
    reaction_y_local  the same, rod frame y [N]
    slider_x          global X of the slider [m]
    crank_torque      torque of the driver on the crank about +Z [N m]
    """
    defl = results.deformation("rod")
    reac = results.reaction("B", on="rod", frame="body")
    return {
        "mid_y_local": defl[:, defl.shape[1] // 2, 1],
        "reaction_x_local": reac[:, 0],
        "reaction_y_local": reac[:, 1],
        "slider_x": results.coordinates("slider")["x"],
        "crank_torque": results.reaction_moment("drive", on="crank"),
    }


def sprung_pendulum() -> fd.Model:
    """A rigid bar pinned to the ground at one end, a spring-damper from its other end
    to the ground, gravity: the rigid parts and a spring, nothing flexible."""
    return fd.Model("sprung_pendulum").add(
        fd.RigidBody(
            "bar",
            1.0,
            1.0 / 12 * 0.5**2,
            center_of_mass=(0.25, 0.0),
            points={"end": (0.5, 0.0)},
        ),
        fd.Revolute("O", ("bar", "origin"), ground=(0.0, 0.0)),
        fd.SpringDamper(
            "spring", ("bar", "end"), ground=(0.5, 0.3), stiffness=50.0, free_length=0.2
        ),
        fd.Gravity((0.0, -9.81)),
    )


PROBES = ("mid_y_local", "reaction_x_local", "reaction_y_local", "slider_x", "crank_torque")


def model_of(params: dict) -> fd.Model:
    """``slider_crank`` of a run's parameters (``run_slider_crank``'s; the solver's left out)."""
    keep = inspect.signature(slider_crank).parameters
    return slider_crank(**{k: v for k, v in params.items() if k in keep})
