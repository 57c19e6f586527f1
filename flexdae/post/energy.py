"""Energy balance of a run: what the bodies store against what was put in.

For holonomic constraints Phi(q, t) = 0 the equations of motion
M v' + Phi_q^T lam = Q give, with the kinetic energy T = v^T M v / 2, the
strain energy U and the potential V of the conservative applied forces
(Shabana 2005, sec. 3.9; Haug 1989, sec. 6.6)

    d(T + U + V)/dt = -lam^T Phi_q v + P_nc = lam^T Phi_t + P_nc,

because the constraint forces -Phi_q^T lam act on the velocities v, and
Phi_q v + Phi_t = 0. Scleronomic joints (Phi_t = 0) do no work; a driver
Phi = theta - f(t) feeds the power lam^T Phi_t = -lam f'(t). P_nc is the power
of the applied forces without a potential (time-dependent or body-frame
loads: sum_i Q_i . v_i; for a force with a potential, the power of its
velocity-dependent part, (Q(x, v) - Q(x, 0)) . v, e.g. a spring-damper's
damping) and of the bodies' elastic damping (-v_f^T D v_f). So

    E(t) - E(0) - W(t) = 0,   E = T + U + V,
    W(t) = int_0^t (lam^T Phi_t + P_nc) dt,

and its violation, relative to the largest stored energy max(T + U), measures
how well the integrator kept the physics (flexdae's multipliers are
recomputed from the index-1 system at the integrated (q, v), so a run that
satisfies its equations to rtol closes this balance to about rtol, plus the
quadrature error of W at the output spacing).

Quadrature: W is integrated over the output times with the trapezoid rule
(error ~ h^2/12 max|P''| per unit time, h = dt_out) and, when there are at
least three outputs, Simpson's rule (fourth order; ``scipy.integrate.
cumulative_simpson``). ``energy_balance`` reports both and uses Simpson;
their difference estimates the trapezoid's quadrature error, and a balance
error far above it is the integrator's, not the quadrature's.
"""

from __future__ import annotations

import numpy as np

from flexdae.errors import InputError

__all__ = ["energy_balance"]


def _cumulative(t: np.ndarray, p: np.ndarray, rule: str) -> np.ndarray:
    """Cumulative integral of p(t) from t[0], shape (T,)."""
    out = np.zeros_like(p, dtype=float)
    if t.size < 2:
        return out
    if rule == "simpson" and t.size >= 3:
        from scipy.integrate import cumulative_simpson

        out[1:] = cumulative_simpson(p, x=t)
        return out
    out[1:] = np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))
    return out


def energy_balance(results, model, *, rule: str = "simpson") -> dict:
    """Energies and work over a run's output times, and the balance error.

    Parameters
    ----------
    results : Results
        A run of ``model`` (successful or the partial results of a failed one).
    model : Model
        The model that was simulated (for the constraints' Phi_t, the forces'
        potentials and powers and the bodies' damping).
    rule : {"simpson", "trapezoid"}
        Quadrature of the work integrals over the output times.

    Returns
    -------
    dict of ndarray, shape (T,) unless noted
        ``t`` [s]; ``kinetic``, ``strain``, ``potential`` [J] (potential of the
        forces that have one; all three from ``results.energy``); ``work_drivers`` [J]: the
        work of the rheonomic constraints int lam^T Phi_t dt;
        ``work_drivers_by_joint``: dict joint name -> (T,) for the joints with
        Phi_t != 0; ``work_applied`` [J]: of the applied forces beyond their
        potentials (time-dependent and body-frame loads, dampers);
        ``work_damping`` [J] (<= 0): of the bodies' elastic damping;
        ``work`` [J]: the sum; ``balance`` [J]: E - E(0) - work;
        ``scale`` (float) [J]: max(kinetic + strain), or max |work| or 1 if
        that is zero; ``error`` (T,): balance / scale; ``max_error`` (float):
        max |error|; ``quadrature_error`` (float): max |W_simpson -
        W_trapezoid| / scale, the trapezoid rule's error estimate at this
        output spacing (Simpson's is much smaller where P is smooth).

    Raises
    ------
    InputError
        If ``results`` and ``model`` do not have the same state layout, or
        ``rule`` is unknown.
    """
    from flexdae.dae.system import System

    if rule not in ("simpson", "trapezoid"):
        raise InputError(f"energy_balance: rule must be 'simpson' or 'trapezoid', got {rule!r}")
    system = System(model)
    t = np.asarray(results.t, float)
    Q, V, lam = np.asarray(results.q), np.asarray(results.v), np.asarray(results.lam)
    if Q.shape[1:] != (system.nq,) or lam.shape[1:] != (system.nc,):
        raise InputError(
            f"energy_balance: results have {Q.shape[1]} coordinates and {lam.shape[1]} "
            f"multipliers, model {model.name!r} has {system.nq} and {system.nc}: "
            "pass the model that was simulated"
        )
    T = t.size
    kinetic = np.asarray(results.energy["kinetic"], float)
    strain = np.asarray(results.energy["strain"], float)
    potential = np.asarray(results.energy["potential"], float)

    # forces with a potential V (gravity, constant global loads, springs): V (above), and
    # the power of their velocity-dependent part (dampers); the others (time-dependent and
    # body-frame loads): their power Q . v; the bodies' elastic damping -v_f.D v_f
    p_applied, p_damping = system.powers_many(t, Q, V) if T else (np.zeros(0), np.zeros(0))

    # rheonomic constraints: power lam^T Phi_t
    phit = system.phi_t_many(t) if system.nc else np.zeros((T, 0))
    p_joint = lam * phit
    by_joint = {}
    for c, sl in zip(model.constraints, system.cl):
        if np.any(phit[:, sl]):
            by_joint[c.name] = _cumulative(t, p_joint[:, sl].sum(axis=1), rule)
    p_drivers = p_joint.sum(axis=1)

    w_drivers = _cumulative(t, p_drivers, rule)
    w_applied = _cumulative(t, p_applied, rule)
    w_damping = _cumulative(t, p_damping, rule)
    work = w_drivers + w_applied + w_damping
    power = p_drivers + p_applied + p_damping
    other = "trapezoid" if rule == "simpson" else "simpson"
    quad = np.abs(work - _cumulative(t, power, other)).max(initial=0.0)

    E = kinetic + strain + potential
    balance = E - E[0] - work if T else E
    stored = kinetic + strain
    scale = float(np.max(stored, initial=0.0))
    if not scale > 0:
        scale = float(np.max(np.abs(work), initial=0.0)) or 1.0
    error = balance / scale
    return {
        "t": t,
        "kinetic": kinetic,
        "strain": strain,
        "potential": potential,
        "work_drivers": w_drivers,
        "work_drivers_by_joint": by_joint,
        "work_applied": w_applied,
        "work_damping": w_damping,
        "work": work,
        "balance": balance,
        "scale": scale,
        "error": error,
        "max_error": float(np.max(np.abs(error), initial=0.0)),
        "quadrature_error": float(quad) / scale,
    }
