"""Absolute tolerances per DAE variable, and the scales they come from.

``tolerances`` turns simulate's ``rtol`` into one atol per variable from the
model's length scale (``length_scale``), its angular speeds and, for elastic
coordinates, each mode's largest nodal translation or rotation (the rules, and
why: ``flexdae.solve.ida``'s module docstring, "Absolute tolerances per variable
type"); variables IDA must not error-test get ``EXCLUDED``. ``stiffest_frequency``
bounds the step of BDF orders 3-5 on undamped elastic bodies;
``expected_deflection`` is the scale of ``elastic_atol="deflection"``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from flexdae.dae.system import System
from flexdae.mbs.model import Model

EXCLUDED = 1e10  # atol that removes a variable from IDA's error test
ELASTIC_ATOLS = ("length", "deflection")
DEFLECTION_FLOOR = 1e-13  # elastic_atol="deflection": atol >= this x L [m] (about 500 eps L)


def _column_max(A) -> np.ndarray:
    """max |A_ij| over i of each column j of a dense or sparse A (0 for no rows)."""
    if sp.issparse(A):
        return abs(sp.csc_array(A)).max(axis=0).toarray().ravel()
    return np.abs(A).max(axis=0, initial=0.0)


def length_scale(model: Model) -> float:
    L = [b.modes.length for b in model.bodies if getattr(b, "modes", None) is not None]
    for b in model.bodies:
        pts = getattr(b, "points", {})
        L += [float(np.linalg.norm(p)) for p in pts.values()]
    L = [x for x in L if x > 0]
    return max(L) if L else 1.0


def tolerances(
    system: System, q0, v0, rtol: float, formulation: str, elastic_atol: str = "length"
) -> np.ndarray:
    """Per-variable absolute tolerances (module docstring), shape (N,).

    Parameters
    ----------
    system : dae.System
    q0, v0 : ndarray, shape (nq,)
        Consistent initial coordinates and velocities (v0 sets the frequency scale).
    rtol : float
    formulation : {"ggl", "index3"}
    elastic_atol : {"length", "deflection"}
        The translation scale of each body's elastic coordinates: ``"length"``
        (default) 1e-2 L, L the model's length scale, for every body;
        ``"deflection"`` min(1e-2 L, 0.1 d_b), d_b the body's static deflection under
        a uniform acceleration L w_ref^2 (``expected_deflection``), so a stiff body's
        deformation is error-tested to the same fraction of itself as a flexible one's
        (the paper's rod: 0.1 d_b = 3.2 mm > 1e-2 L = 3.05 mm, unchanged), with the
        atol kept above ``DEFLECTION_FLOOR`` L, the round-off of the equations
        (without it a plate 1e4 times stiffer than steel at rtol 1e-8, atol 1e-17 m,
        failed IDA's error test at t = 0).

    Returns
    -------
    ndarray, shape (N,)
        Finite and positive; ``EXCLUDED`` for the variables out of the error test.
    """
    model, L = system.model, system.layout
    Lref = length_scale(model)
    wref = max(1.0, float(np.abs([b.angular_velocity for b in model.bodies]).max()))
    wref = max(wref, float(np.abs(v0[L.theta_indices]).max()))
    aq = np.empty(system.nq)
    aq[L.translation_mask] = rtol * Lref
    aq[L.angle_mask] = rtol
    accel = Lref * wref**2  # the inertia-load scale [m/s^2]
    for b in model.bodies:
        if b.n_elastic:
            scale = 1e-2 * Lref
            if elastic_atol == "deflection":
                scale = min(scale, 0.1 * expected_deflection(b, accel))
                # not below what double precision resolves of the body's motion: the
                # elastic coordinates come out of equations whose terms are ~ L
                scale = max(scale, DEFLECTION_FLOOR * Lref / rtol)
            aq[L.elastic_coordinates(b.name)] = _elastic_tolerances(b, rtol * scale)
    n = L.size(formulation)
    atol = np.full(n, EXCLUDED)
    atol[: system.nq] = aq
    if formulation == "ggl":
        atol[system.nq : 2 * system.nq] = aq * wref
        # the velocities of coordinates without inertia: algebraic and linear in the
        # other velocities ((K_t v)_r = 0, equations.massless_rows), so Newton converges
        # them in one step; in the error test, the round-off of the coordinates times
        # cj = 1/h reached them through K_rt / K_rr and failed Newton's convergence test
        # at the first steps (measured: a lumped exact pendulum stopped at t = 1e-9 s)
        atol[system.nq + system.massless] = EXCLUDED
        atol[system.nq + system.quasi_static] = EXCLUDED  # algebraic: no acceleration
    return atol


def stiffest_frequency(model: Model) -> float:
    """The highest natural frequency [rad/s] of the model's elastic bodies on their own
    reference conditions (``FlexibleBody.dynamic_frequencies``: with their quasi-static
    modes following the others); 0 without elastic bodies. With BDF
    orders 3-5 it bounds the step of an undamped model (h w < ~0.5; module docstring):
    ``Results.summary`` says so when the steps show it."""
    freqs = [float(np.max(b.dynamic_frequencies, initial=0.0)) for b in model.bodies if b.n_elastic]
    return max(freqs, default=0.0)


def expected_deflection(body, accel: float) -> float:
    """The largest nodal translation [m] of a body's static deflection under a uniform
    acceleration ``accel`` [m/s^2] across (body y) or along (body x) its frame, on its
    reference conditions and in its own basis: u = Psi K^-1 (accel C[k]) with
    C = sum w_k E_k the invariant of ``modes.Invariants`` (for the paper's simply
    supported rod under accel across it, 5 q L^4 / (384 E I) with q = rho A accel, to the
    discretization; tests/test_tolerances.py)."""
    loads = accel * body.inv.C.T  # (m, 2): the generalized inertia forces
    try:
        q = np.linalg.solve(body.K, loads)
    except np.linalg.LinAlgError:
        q = np.linalg.lstsq(body.K, loads, rcond=None)[0]
    return float(np.abs(body.modes.translations @ q).max())


def _elastic_tolerances(body, atol_length: float) -> np.ndarray:
    """atol of a body's elastic coordinates from a nodal translation tolerance [m].

    A coordinate whose nodal vector moves some node gets ``atol_length``
    divided by its largest nodal translation; one that moves none (a nodal
    rotation DOF of a consistent-mass "Nodal" set, whose translation rows are
    exactly zero) gets the slope ``atol_length / L_body`` divided by its
    largest nodal rotation, so it stays in IDA's error test.
    """
    modes = body.modes
    trans = _column_max(modes.translations)
    rot = np.abs(modes.rotations).max(axis=0, initial=0.0)
    moves = trans > 1e-12 * max(float(trans.max()), 1e-300)
    out = np.empty(modes.size)
    out[moves] = atol_length / trans[moves]
    slope = atol_length / modes.length
    out[~moves] = slope / np.where(rot[~moves] > 0, rot[~moves], 1.0)
    return out
