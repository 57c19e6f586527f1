"""The analytic DAE Jacobian against central differences of the residual.

IDA is always given ``System.make_jacobian`` (solve.py: the huge atol of the
excluded variables would ruin IDA's own difference quotients), so an error in
any derivative in bodies.py, constraints.py, forces.py or dae.py shows up as
slow or failed Newton iterations, never as a wrong answer that is easy to see.
Here every entry of dF/dy + cj dF/dy' is compared with

    (F(y + h e_k, yp + cj h e_k) - F(y - h e_k, yp - cj h e_k)) / (2 h)

at a random, non-trivial state (random q away from the assembled pose, random
v, yp, multipliers and cj), for both formulations. The expected value is the
central difference itself: truncation error O(h^2) ~ 1e-10 and roundoff
~ eps |F| / h ~ 1e-11 relative for h = 1e-5, far below the 1e-6 tolerance.

The rods use a soft Young's modulus: stiffness enters the residual linearly
with a constant matrix, so its value does not change what is tested, but
with the paper's E = 2e11 Pa the K q_f terms (~1e8 per unit q_f) would swamp
the other entries of the same rows with roundoff.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd
from flexdae.dae.system import System
from tests.models import slider_crank

RTOL = 1e-6


def fd_jacobian(system: System, formulation: str, t, y, yp, cj, h=1e-5) -> np.ndarray:
    """Central-difference dF/dy + cj dF/dy' of ``System.make_residual``."""
    res = system.make_residual(formulation)
    n = y.size
    J = np.empty((n, n))
    rp, rm = np.empty(n), np.empty(n)
    for k in range(n):
        e = np.zeros(n)
        e[k] = h * max(1.0, abs(y[k]))
        res(t, y + e, yp + cj * e, rp)
        res(t, y - e, yp - cj * e, rm)
        J[:, k] = (rp - rm) / (2 * e[k])
    return J


def random_state(model: fd.Model, system: System, formulation: str, seed: int, elastic=0.1):
    """A random state near the model's pose: frame coordinates +- 0.1, elastic +- 0.1
    ``elastic``."""
    rng = np.random.default_rng(seed)
    L = system.layout
    n = L.size(formulation)
    y = rng.normal(size=n)
    yp = rng.normal(size=n)
    q0, _ = model.initial_coordinates()
    q = q0 + 0.1 * rng.normal(size=system.nq)
    for s in system.sl:
        q[s.start + 3 : s.stop] *= elastic
    y[L.q()] = q
    cj = float(10 ** rng.uniform(1, 3))
    return y, yp, cj


def assert_jacobian_matches(
    model: fd.Model,
    formulation: str,
    seed: int = 1,
    t: float = 0.0137,
    elastic: float = 0.1,
    h: float = 1e-5,
    rtol: float = RTOL,
):
    system = System(model)
    y, yp, cj = random_state(model, system, formulation, seed, elastic)
    n = y.size
    Ja = np.zeros((n, n))
    system.make_jacobian(formulation)(t, y, yp, np.zeros(n), cj, Ja)
    Jn = fd_jacobian(system, formulation, t, y, yp, cj, h=h)
    # entry-wise relative, with a floor of 1e-8 of the largest entry for the
    # entries that are zero or cancel (e.g. the inner differences of the
    # translational spring-damper, forces.py, are good to ~1e-9 of its scale)
    atol = 1e-8 * np.abs(Jn).max()
    err = np.abs(Ja - Jn)
    bad = np.argwhere(err > rtol * np.abs(Jn) + atol)
    if bad.size:
        names = system.layout.state_names(formulation)
        lines = [
            f"  d{names[i]}/d{names[j]}: analytic {Ja[i, j]:.10g}, differences {Jn[i, j]:.10g}"
            for i, j in bad[:15]
        ]
        pytest.fail(
            f"{model.name} ({formulation}): {len(bad)} Jacobian entries differ:\n"
            + "\n".join(lines)
        )
    # the structure is non-trivial: the residual really depends on q through M, Phi_q, Q
    L = system.layout
    assert np.abs(Ja[L.v(), L.q()]).max() > 1e-3


SOFT_E = 2.0e5  # Pa (see module docstring)


@pytest.mark.parametrize("formulation", ["index3", "ggl"])
@pytest.mark.parametrize(
    "coords, mass",
    [("1N1C", "lumped"), ("1N1C", "consistent"), ("Nodal", "lumped"), ("2N1A", "consistent")],
)
def test_slider_crank_jacobian(coords, mass, formulation):
    model = slider_crank(coords=coords, mass=mass, youngs_modulus=SOFT_E)
    assert_jacobian_matches(model, formulation)


@pytest.mark.parametrize("formulation", ["index3", "ggl"])
@pytest.mark.parametrize(
    "coords, mass",
    [("Nodal", "consistent"), ("Nodal", "lumped"), ("2N1C(5x)2F", "consistent")],
)
def test_exact_beam_jacobian(coords, mass, formulation):
    """The geometrically exact rod at strongly deformed states (nodal coordinates +- 0.05:
    sections turned by up to ~0.15 rad relative to their chords); the lumped
    Nodal set with its rotations as coordinates exercises the velocity-level rows of the
    coordinates without inertia (``equations.massless_rows``, whose q-derivative is a
    central difference of element tangents: good to ~1e-10)."""
    model = slider_crank(
        coords=coords, mass=mass, youngs_modulus=SOFT_E, beam_theory="exact", elements=4
    )
    if coords == "Nodal":
        assert_jacobian_matches(model, formulation, elastic=0.5)
    else:
        # modal coordinates move nodes by up to 214 m per unit (the F shapes of mass-
        # normalised modes): 0.01 keeps the state physical (centimetres), and the
        # differences need a step of 1e-7 (their error falls as h^2: 7e-4 at 1e-5,
        # 7e-6 at 1e-6, 2.5e-7 at 1e-7, up to 1.2e-6 on single entries; measured)
        assert_jacobian_matches(model, formulation, elastic=0.01, h=1e-7, rtol=1e-5)


def forces_model() -> fd.Model:
    """Every force type and a weld, on rigid and modal bodies, with a timed driver.

    Gravity; a body-frame point force on a flexible node and a time-varying
    global one; a translational spring-damper between two bodies and one to the
    ground; a torsional spring-damper between two bodies and one to the ground;
    welds body-body and body-ground; a prismatic joint without rotation lock on
    an oblique line; a relative angle driver with the spin-up motion (so Phi_t
    and gamma depend on t); stiffness-proportional damping on the beam.
    """
    sec = fd.Section.circle(0.01)
    beam = fd.Beam(0.5, 3, sec, fd.Material(SOFT_E, 7800.0), mass="consistent")
    modes = fd.mode_set(beam, "2N1C", constraint_dofs=["3y"])
    return fd.Model("forces").add(
        fd.RigidBody(
            "a", 1.2, 0.03, points={"p": (0.1, 0.05), "q": (-0.2, 0.0)}, position=(0.1, 0.2)
        ),
        fd.FlexibleBody(
            "beam", modes, damping=fd.Damping.stiffness(1e-3), position=(0.3, 0.1), angle=-0.2
        ),
        fd.RigidBody("c", 0.7, 0.01, points={"w": (0.05, -0.02)}, position=(0.9, 0.0)),
        fd.Revolute("pin", ("a", "q"), ground=(0.0, 0.0)),
        fd.Revolute("ab", ("a", "p"), ("beam", 1)),
        fd.Weld("weld", ("beam", 4), ("c", "w")),
        fd.Weld("weld_ground", ("c", (0.01, 0.02))),
        fd.Prismatic("slide", ("c", "cm"), direction=(1.0, 0.5), lock_rotation=False),
        fd.Driver("drive", "a", fd.Motion.spin_up(5.0, 1.0), relative_to="c"),
        fd.Gravity(),
        fd.PointForce("body_load", ("beam", 3), (1.5, -2.0), frame="body"),
        fd.PointForce("timed_load", ("a", "p"), lambda t: (np.sin(3 * t), 2.0)),
        fd.SpringDamper(
            "spring", ("a", "p"), ("beam", 2), stiffness=50.0, damping=3.0, free_length=0.1
        ),
        fd.SpringDamper(
            "spring_ground", ("beam", 3), ground=(1.0, 1.0), stiffness=20.0, damping=1.0
        ),
        fd.TorsionalSpringDamper("torsion", "a", "beam", stiffness=4.0, damping=0.5, angle0=0.1),
        fd.TorsionalSpringDamper("torsion_ground", "c", stiffness=2.0, damping=0.2),
    )


@pytest.mark.parametrize("formulation", ["index3", "ggl"])
@pytest.mark.parametrize("seed", [1, 2])
def test_forces_and_weld_jacobian(formulation, seed):
    assert_jacobian_matches(forces_model(), formulation, seed=seed)


def test_nodal_body_frame_force_jacobian():
    """A body-frame force on every node of a nodal beam: hess + rotation terms with E != 0."""
    sec = fd.Section.circle(0.01)
    beam = fd.Beam(0.4, 2, sec, fd.Material(SOFT_E, 7800.0))
    model = fd.Model("nodal_loads").add(
        fd.FlexibleBody("beam", fd.mode_set(beam, "Nodal"), angle=0.4, angular_velocity=2.0),
        fd.Revolute("pin", ("beam", 1), ground=(0.0, 0.0)),
        *[
            fd.PointForce(f"f{k}", ("beam", k), (0.3 * k, -1.0 + k), frame="body")
            for k in (1, 2, 3)
        ],
        fd.Gravity(g=(1.0, -9.81)),
    )
    for formulation in ("index3", "ggl"):
        assert_jacobian_matches(model, formulation, seed=3)


@pytest.mark.parametrize("formulation", ["index3", "ggl"])
@pytest.mark.parametrize("theory", ["linear", "exact"])
def test_quasi_static_modes_jacobian(theory, formulation):
    """Quasi-static modes (FlexibleBody quasi_static_above) drop their columns of M:
    the cj M columns of their velocities leave the Jacobian and their accelerations
    leave d(M a)/dq. A complete Craig-Bampton rod (``coords="CB"``) whose modes above
    3 Hz at the soft modulus (3 kHz at the paper's: 19 of 24) are quasi-static."""
    model = slider_crank(
        coords="CB",
        mass="consistent",
        youngs_modulus=SOFT_E,
        beam_theory=theory,
        elements=8,
        quasi_static_above=3.0,
    )
    system = System(model)
    assert system.quasi_static.size == 19
    assert_jacobian_matches(model, formulation, elastic=0.01, h=1e-7, rtol=1e-5)
