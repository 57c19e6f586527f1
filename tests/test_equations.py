"""flexdae's one set of equations against an independent body-by-body oracle.

``flexdae.dae.equations`` is the single source of the residual, Jacobian and
post-processed quantities; the ``"python"`` backend runs its loops as they are and the
``"numba"`` backend runs the same source compiled (``flexdae.dae.compiled``).
``tests/oracle.py`` evaluates the same physics body by body, joint by joint,
from the model's resolved data, sharing no arithmetic with the library (the
former implementation; its von Karman energy through projected slope
matrices rather than element by element). Both backends must reproduce it
to 1e-12 of the largest entry at random states, for every body, joint and
force type and with geometric stiffening: the same algebra in a different
order, so the expected difference is round-off (measured <= 1e-16 for the
residual, <= 6e-18 for the Jacobian). The exception is the spring-damper's
Jacobian, which the oracle takes by central differences (step 1e-7 |x|):
measured 1.9e-10 of the largest entry, bound 1e-8.

Then whole runs: the same model integrated with each backend gives the same
answer to within the integration tolerance (the step sequences may differ).
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd
from flexdae.dae import compiled
from flexdae.dae.system import System
from tests.models import slider_crank, slider_crank_probes
from tests.oracle import ReferenceSystem
from tests.test_jacobian import SOFT_E, forces_model, random_state

TOL = 1e-12


def models():
    sec = fd.Section.circle(0.01)
    beam = fd.Beam(0.4, 2, sec, fd.Material(SOFT_E, 7800.0))
    nodal_loads = fd.Model("nodal_loads").add(
        fd.FlexibleBody("beam", fd.mode_set(beam, "Nodal"), angle=0.4, angular_velocity=2.0),
        fd.Revolute("pin", ("beam", 1), ground=(0.0, 0.0)),
        fd.PointForce("f2", ("beam", 2), (0.3, -1.0), frame="body"),
        fd.PointForce("f3", ("beam", 3), lambda t: (np.cos(t), 1.0)),
        fd.Driver("x", "beam", fd.Motion.ramp(1.0, 0.5), coordinate="x"),
    )
    rigid = fd.Model("rigid").add(
        fd.RigidBody("a", 1.0, 0.1, points={"p": (0.2, 0.0)}, position=(0.1, 0.0), angle=0.3),
        fd.RigidBody("b", 2.0, 0.3, position=(0.5, 0.2)),
        fd.Revolute("pin", ("a", "cm"), ground=(0.1, 0.0)),
        fd.Revolute("ab", ("a", "p"), ("b", "cm")),
        fd.Gravity(),
    )
    return {
        "1N1C": slider_crank(coords="1N1C"),
        "Nodal": slider_crank(coords="Nodal", elements=8),
        "3N1A consistent": slider_crank(coords="3N1A", mass="consistent"),
        "forces": forces_model(),
        "nodal_loads": nodal_loads,
        "rigid": rigid,
        # an axial constraint mode (5x) and foreshortening shapes: the stiffening
        # tangent is ~2 % of the largest Jacobian entry at the random states
        "1N1C(5x)1F stiffening": slider_crank(coords="1N1C(5x)1F", beam_theory="von-karman"),
    }


MODELS = models()


def evaluate(system, backend, formulation, t, y, yp, cj):
    n = y.size
    r, J = np.full(n, np.nan), np.full((n, n), np.nan)  # IDA reuses JJ: all entries set
    system.residual_function(formulation, backend)(t, y, yp, r)
    system.jacobian_function(formulation, backend)(t, y, yp, r, cj, J)
    return r, J


def evaluate_oracle(model, formulation, t, y, yp, cj):
    oracle = ReferenceSystem(model)
    n = y.size
    r, J = np.zeros(n), np.zeros((n, n))
    oracle.make_residual(formulation)(t, y, yp, r)
    oracle.make_jacobian(formulation)(t, y, yp, r, cj, J)
    return r, J


@pytest.mark.parametrize("formulation", ["index3", "ggl"])
@pytest.mark.parametrize("name", list(MODELS))
def test_backends_agree_at_random_states(name, formulation):
    model = MODELS[name]
    system = System(model)
    backends = ["python"] + (["numba"] if compiled.AVAILABLE else [])
    tol_jac = 1e-8 if name == "forces" else TOL  # the oracle's spring Jacobian: differences
    for seed in (1, 2):
        y, yp, cj = random_state(model, system, formulation, seed)
        r0, J0 = evaluate_oracle(model, formulation, 0.0137, y, yp, cj)
        for b in backends:
            r, J = evaluate(system, b, formulation, 0.0137, y, yp, cj)
            assert np.abs(r - r0).max() <= TOL * np.abs(r0).max(), (b, "residual")
            assert np.abs(J - J0).max() <= tol_jac * np.abs(J0).max(), (b, "Jacobian")


@pytest.mark.parametrize("name", ["forces", "1N1C(5x)1F stiffening", "nodal_loads"])
def test_batched_quantities_agree_with_the_oracle(name):
    """What the post-processing of many output times is built from: M, Phi_q, the
    applied forces Q, gamma, Phi, Phi_q v + Phi_t and the energies, at random
    states of several times at once, equal to the oracle's (1e-12 of each
    quantity's largest entry)."""
    model = MODELS[name]
    system = System(model)
    oracle = ReferenceSystem(model)
    rng = np.random.default_rng(3)
    q0, v0 = model.initial_coordinates()
    T = 5
    Q = q0 + 0.05 * rng.normal(size=(T, q0.size))
    V = v0 + 0.5 * rng.normal(size=(T, q0.size))
    t = np.linspace(0.01, 0.05, T)
    expected = {
        "M": oracle.mass_many(Q),
        "P": oracle.phi_q_many(Q),
        "Q": oracle.applied_many(t, Q, V),
        "gamma": oracle.gamma_many(Q, V, t),
        "phi": oracle.phi_many(Q, t),
        "pv": np.einsum("tij,tj->ti", oracle.phi_q_many(Q), V) + oracle.phi_t_many(t),
        "strain": np.array([oracle.energy(Q[k], V[k])["strain"] for k in range(T)]),
        "potential": np.array([oracle.energy(Q[k], V[k])["potential"] for k in range(T)]),
    }
    for backend in ["python"] + (["numba"] if compiled.AVAILABLE else []):
        got = system._batch(t, Q, V, backend)
        for key, value in zip(expected, got):
            scale = max(np.abs(expected[key]).max(), 1e-300)
            assert np.abs(value - expected[key]).max() <= 1e-12 * scale, (backend, key)


def test_numba_is_used_when_installed():
    """ "auto" takes the compiled equations where numba imports; they are the same
    functions as the plain module's (one source), compiled."""
    system = System(MODELS["1N1C"])
    system.residual_function("ggl", "auto")
    assert system.backend_used["ggl"] == ("numba" if compiled.AVAILABLE else "python")
    if compiled.AVAILABLE:
        import inspect

        import numba.core.registry

        from flexdae.dae.equations import entry

        eqs = system.equations("auto")
        assert isinstance(eqs.residual, numba.core.registry.CPUDispatcher)
        assert inspect.getsource(eqs.residual.py_func) == inspect.getsource(entry.residual)


def test_unknown_backend_is_rejected():
    with pytest.raises(fd.InputError, match="backend"):
        fd.simulate(MODELS["rigid"], 0.01, backend="fortran")


@pytest.mark.parametrize("formulation", ["index3", "ggl"])
def test_whole_runs_agree_between_backends(formulation):
    """0.0125 s of the paper's 1N1C run (half a crank turn): probes equal to ~rtol.

    Undeformed start: from the quasi-static one GGL at rtol 1e-8 takes ~5000
    step attempts (half rejected) in this window on every backend, a known
    oddity of that start at tight tolerances (the residual-constraint mode's
    velocity; not resolved), which made this test slow."""
    runs = {}
    backends = ["python"] + (["numba"] if compiled.AVAILABLE else [])
    for b in backends:
        r = fd.simulate(
            slider_crank(coords="1N1C"),
            0.0125,
            dt_out=1e-4,
            formulation=formulation,
            rtol=1e-8,
            initial="undeformed",  # (quasi-static at rtol 1e-8 in GGL: 5000 steps, see notes)
            backend=b,
        )
        assert r.stats["backend"] == b
        runs[b] = slider_crank_probes(r)
    ref = runs["python"]
    # rtol 1e-8: the runs differ by their step sequences only. Measured: GGL
    # ~1e-8 of the peak, index 3 1.5e-5 (its velocities are outside IDA's
    # error test, solve.py): bounds 1e-6 and 1e-4, far below physical effects
    bound = 1e-6 if formulation == "ggl" else 1e-4
    for b in backends[1:]:
        for key in ("mid_y_local", "reaction_y_local"):
            scale = np.abs(ref[key]).max()
            err = np.abs(runs[b][key] - ref[key]).max()
            assert err < bound * scale, (b, key, err / scale)
