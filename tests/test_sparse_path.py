"""The sparse path of nodal bodies: the Jacobian assembled as triplets onto a pattern
computed once per model, SuperLU_MT on it, and the sparse post-processing.

References, in tiers:
- the sparse Jacobian's entries are the dense analytic Jacobian's (one source writes
  both, ``flexdae.fem.loops.put``; the dense one is held to central differences in
  test_jacobian.py) and, for a mesh body, central differences of the residual;
- a mesh rod run on the sparse solver follows the dense solver's run to the run's
  tolerance, and the sparse post-processing (SuperLU on [[M, Phi_q^T], [Phi_q, 0]]
  per output, the kinetic energy from the bodies' products) gives the dense one's
  accelerations, multipliers and energies at the same states;
- physics: the energy balance of the sparse run (kinetic + strain energy against the
  work of the crank's driver, ``post.energy``).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_jacobian import SOFT_E, forces_model, random_state

import flexdae as fd
from cases import slider_crank as sc
from flexdae.dae.system import System
from flexdae.post.energy import energy_balance

H = np.sqrt(12 * (np.pi * 6.35e-3**4 / 64) / (np.pi * 6.35e-3**2 / 4))  # the rod's EI / EA


def strip_rod(tmp_path, nx: int, ny: int = 1, **params) -> fd.Model:
    """The paper's slider-crank with the rod a quad9 strip in "Nodal" coordinates."""
    path = tmp_path / f"strip{nx}x{ny}.vtu"
    fd.write_mesh(fd.strip_mesh(sc.ROD_LENGTH, H, nx, ny, order=2), path)
    return sc.build(coords="Nodal", rod_mesh=str(path), mass="consistent", **params)


def both_jacobians(model, formulation, seed=3, elastic=0.1):
    """The dense analytic Jacobian and the sparse one (as a dense array) at a random
    state, and the pattern."""
    system = System(model)
    y, yp, cj = random_state(model, system, formulation, seed, elastic)
    n = y.size
    dense = np.zeros((n, n))
    system.jacobian_function(formulation)(0.0137, y, yp, np.zeros(n), cj, dense)
    pattern = system.sparse_pattern(formulation)
    data = np.zeros(pattern.nnz)
    system.sparse_jacobian_function(formulation)(0.0137, y, yp, np.zeros(n), cj, data)
    return system, (y, yp, cj), dense, pattern, pattern.matrix(data).toarray()


@pytest.mark.parametrize("formulation", ["index3", "ggl"])
@pytest.mark.parametrize("which", ["forces", "lumped exact Nodal", "mesh strip"])
def test_the_sparse_jacobian_is_the_dense_one_on_its_pattern(tmp_path, which, formulation):
    """Every force type and joint (springs, torsion, body-frame loads, weld, prismatic,
    driver), the velocity-level rows of coordinates without inertia, a mesh body: the
    sparse Jacobian equals the dense one (the same products, summed in the same order:
    exactly, or to roundoff), and no nonzero of the dense one is outside the pattern."""
    if which == "forces":
        model = forces_model()
    elif which == "lumped exact Nodal":
        model = sc.build(
            coords="Nodal", mass="lumped", youngs_modulus=SOFT_E, beam_theory="exact", elements=4
        )
        if formulation == "index3":
            pytest.skip("coordinates without inertia need GGL")
    else:
        model = strip_rod(tmp_path, 4)
    _, _, dense, pattern, sparse = both_jacobians(model, formulation)
    assert np.abs(sparse - dense).max() <= 1e-14 * np.abs(dense).max()
    inside = pattern.matrix().toarray() != 0
    assert not np.any((dense != 0) & ~inside)


def test_a_mesh_body_jacobian_against_central_differences(tmp_path):
    """The sparse Jacobian of a quad9 strip rod (GGL) against central differences of the
    residual, entry by entry (tolerances as in test_jacobian.py), and its pattern is
    sparse: a few percent of N^2."""
    model = strip_rod(tmp_path, 4, youngs_modulus=SOFT_E)
    system, (y, yp, cj), _, pattern, sparse = both_jacobians(model, "ggl", elastic=0.01)
    res = system.residual_function("ggl")  # compiled: 2 N calls
    N = y.size
    numeric = np.empty((N, N))
    rp, rm = np.empty(N), np.empty(N)
    for k in range(N):  # as test_jacobian.fd_jacobian
        e = np.zeros(N)
        e[k] = 1e-5 * max(1.0, abs(y[k]))
        res(0.0137, y + e, yp + cj * e, rp)
        res(0.0137, y - e, yp - cj * e, rm)
        numeric[:, k] = (rp - rm) / (2 * e[k])
    err = np.abs(sparse - numeric)
    assert np.all(err <= 1e-6 * np.abs(numeric) + 1e-8 * np.abs(numeric).max())
    assert pattern.nnz < 0.2 * N * N


@pytest.fixture(scope="module")
def strip_runs(tmp_path_factory):
    """The 8 x 1 strip rod over 1 ms at 2400 rpm on the dense and the sparse solver."""
    model = strip_rod(tmp_path_factory.mktemp("strip"), 8)
    run = {"dt_out": 5e-5, "rtol": 1e-5, "max_order": 2}
    dense = fd.simulate(model, 1e-3, linsolver="lapackdense", **run)
    sparse = fd.simulate(model, 1e-3, linsolver="sparse", **run)
    return model, dense, sparse


def test_sparse_and_dense_solvers_give_the_same_run(strip_runs):
    """The same DAE on two linear solvers: the same history to well within the run's
    tolerance (the Newton iterations differ by roundoff only), the sparse run's
    Jacobian stored by its pattern."""
    model, dense, sparse = strip_runs
    assert sparse.stats["linsolver"] == "sparse" and dense.stats["linsolver"] == "lapackdense"
    assert sparse.stats["jacobian_nonzeros"] < 0.15 * dense.stats["jacobian_nonzeros"]
    # the two runs take their own steps (2578 and 2687 here: their Newton iterates differ
    # by roundoff, and so do the error tests that follow), so they agree to the tolerance
    # (rtol 1e-5): measured 3e-5 of the peak nodal displacement, 1.4e-3 of the peak
    # multiplier (the index-1 multipliers carry the rod's fastest accelerations)
    u_d, u_s = dense.nodal_displacements("rod"), sparse.nodal_displacements("rod")
    assert np.abs(u_s - u_d).max() < 1e-4 * np.abs(u_d).max()
    assert np.abs(sparse.q[:, :3] - dense.q[:, :3]).max() < 1e-9  # the crank [m, rad]
    assert np.abs(sparse.lam - dense.lam).max() < 5e-3 * np.abs(dense.lam).max()


def test_sparse_post_processing_is_the_dense_one(strip_runs):
    """At the same states, the sparse post-processing (``System.sparse``) gives the
    dense one's accelerations, multipliers, drifts and energies (both solve the same
    index-1 systems, SuperLU against LAPACK: they agree to the roundoff of those
    systems, measured 1.1e-9 of the largest acceleration)."""
    model, dense, _ = strip_runs
    t, q, v = dense.t, np.array(dense.q), np.array(dense.v)
    a = System(model, sparse=False).outputs_many(t, q, v)
    b = System(model, sparse=True).outputs_many(t, q, v)
    for key in ("a", "lam", "kinetic", "strain", "potential", "drift_position"):
        scale = np.abs(a[key]).max()
        assert np.abs(b[key] - a[key]).max() <= 1e-7 * scale, key
    # the index-3 velocity projection shares the factorisation
    pa = System(model, sparse=False).outputs_many(t, q, v, project_velocities=True)
    pb = System(model, sparse=True).outputs_many(t, q, v, project_velocities=True)
    assert np.abs(pb["v"] - pa["v"]).max() <= 1e-9 * np.abs(pa["v"]).max()


def test_the_sparse_run_balances_its_energy(strip_runs):
    """Kinetic + strain energy of the rod and slider against the crank driver's work
    int lam^T Phi_t dt (``post.energy.energy_balance``): the sparse run keeps the
    balance to the tolerance of the dense one."""
    model, dense, sparse = strip_runs
    eb_s, eb_d = energy_balance(sparse, model), energy_balance(dense, model)
    scale = np.abs(eb_d["kinetic"]).max()
    assert eb_s["max_error"] < 1e-3 * scale
    assert eb_s["max_error"] <= 1.5 * eb_d["max_error"] + 1e-9 * scale


def test_auto_picks_the_sparse_solver_for_a_mesh_body_and_dense_for_a_beam(tmp_path):
    """linsolver "auto": the sparse solver for a 32 x 1 strip (over 600 DAE variables,
    a few percent of its Jacobian nonzero), dense LU for the paper's beam rod; the
    choice is in Results.stats."""
    short = {"dt_out": 2e-5, "rtol": 1e-4, "max_order": 2}
    mesh = fd.simulate(strip_rod(tmp_path, 32), 2e-5, **short)
    beam = fd.simulate(sc.build(coords="Nodal", elements=8), 2e-5, **short)
    assert mesh.stats["n_states"] > 600 and mesh.stats["linsolver"] == "sparse"
    assert beam.stats["linsolver"] in ("dense", "lapackdense")


def test_initial_values_with_a_sparse_mass_matrix(tmp_path):
    """The consistent initial state (the quasi-static start, the index-1 accelerations
    and multipliers) with M kept sparse (``System.sparse``) is the dense one's: q to
    the quasi-static iteration's 1e-10, v to its 1e-8 (central differences of the
    elastic coordinates), a and lam to 1e-5 of their peaks (a
    stiffness of 1e10 N/m turns a 1e-12 m difference of the deflections into 1e-2
    m/s^2; measured 1.4e-6)."""
    from flexdae.dae.initial import consistent_state

    model = strip_rod(tmp_path, 8)
    q0, v0 = model.initial_coordinates()
    dense = consistent_state(System(model, sparse=False), 0.0, q0, v0, elastic="quasi-static")
    sparse = consistent_state(System(model, sparse=True), 0.0, q0, v0, elastic="quasi-static")
    for d, s, tol in zip(dense, sparse, (1e-10, 1e-8, 1e-5, 1e-5)):
        assert np.abs(s - d).max() <= tol * np.abs(d).max()
