"""What holds IDA's step: the shares of its local error test, per variable and per mode.

IDA accepts a step when the weighted RMS norm of its local error estimate,
sqrt(mean((e_i w_i)**2)) with w_i = 1 / (rtol |y_i| + atol_i), is at most 1, and
sizes the next step from it. So the squares (e_i w_i)**2, divided by their sum,
say which variables the step is spent on. ``error_budget`` runs a model with
simulate's ``trace`` and sums those shares over the accepted steps; for each
flexible body it also splits its elastic coordinates' errors (positions and
velocities) over the body's normal modes (the eigenvectors of its K, M at the
reference configuration, e = Phi eta, over the error-tested components): the
share of mode k is that of the weighted vector Phi_k eta_k (the modes' shares
need not add up to the body's, as the weighted norm is not diagonal in modes).
What was measured with it is in docs/theory/step_size.md
(``benchmarks/step_budget.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from flexdae.dae.system import System
from flexdae.mbs.model import Model


@dataclass
class Budget:
    """The shares of IDA's error test over a run's accepted steps (``error_budget``).

    Attributes
    ----------
    variables : dict
        DAE variable name (``StateLayout.state_names``) -> mean share.
    modes : dict
        Flexible body name -> (frequencies [Hz] (m,), position shares (m,), velocity
        shares (m,)).
    steps, failures : int
        Accepted steps and IDA's failures (error test and convergence) among them.
    h : ndarray
        The accepted steps [s].
    orders : ndarray
        Their BDF orders.
    w_max : float
        The highest frequency of the model's dynamic elastic coordinates [rad/s]
        (``solve.ida.stiffest_frequency``).
    """

    variables: dict
    modes: dict
    steps: int
    failures: int
    h: np.ndarray
    orders: np.ndarray
    w_max: float
    results: object = field(default=None, repr=False)

    def top(self, n: int = 8) -> list[tuple[str, float]]:
        """The n variables with the largest shares, largest first."""
        return sorted(self.variables.items(), key=lambda kv: -kv[1])[:n]

    def groups(self) -> dict:
        """Shares summed by kind of variable: frame positions and velocities, each
        body's elastic positions and velocities, multipliers."""
        out: dict[str, float] = {}
        for name, share in self.variables.items():
            out[_group(name)] = out.get(_group(name), 0.0) + share
        return dict(sorted(out.items(), key=lambda kv: -kv[1]))

    def table(self, top: int = 8, bands=(1e3, 3e3, 1e4, 3e4)) -> str:
        """A text summary: steps, h, orders, h w_max, the largest groups and variables,
        and per body the modes' shares by frequency band [Hz]."""
        h = self.h
        orders = np.bincount(self.orders, minlength=6)[1:]
        lines = [
            f"accepted steps {self.steps}, failures {self.failures}; h median {np.median(h):.3g} s "
            f"(min {h.min():.3g}, max {h.max():.3g}); orders 1-5: {orders.tolist()}; "
            f"h w_max median {np.median(h) * self.w_max:.2f}",
            "shares of the error norm, by kind: "
            + ", ".join(f"{k} {v:.3f}" for k, v in self.groups().items() if v >= 5e-4),
            "largest variables: " + ", ".join(f"{k} {v:.3f}" for k, v in self.top(top)),
        ]
        for body, (f, sq, sv) in self.modes.items():
            edges = [0.0, *bands, np.inf]
            parts = []
            for lo, hi in zip(edges[:-1], edges[1:]):
                sel = (f >= lo) & (f < hi)
                if sel.any():
                    name = f"{lo:g}-{hi:g} Hz" if np.isfinite(hi) else f">{lo:g} Hz"
                    parts.append(f"{name}: q {sq[sel].sum():.3f} v {sv[sel].sum():.3f}")
            lines.append(f"{body}, modes by band: " + "; ".join(parts))
        return "\n".join(lines)


def _group(name: str) -> str:
    """The kind of a DAE variable named as ``StateLayout.state_names`` names it."""
    if name.startswith(("Phi[", "dPhi[")):
        return "multipliers"
    rate = name.startswith("v[")
    body, _, coord = name[2:-1].partition(".")
    kind = "elastic" if coord.startswith("q[") else "frame"
    return f"{'v' if rate else 'q'} {kind}" + (f" {body}" if kind == "elastic" else "")


def error_budget(model: Model, t_end: float, *, skip: float = 0.1, **options) -> Budget:
    """Run ``simulate(model, t_end, trace=..., **options)`` and sum the shares of IDA's
    error test over its accepted steps after the first ``skip`` of the run (its start,
    where the order and step are still growing).

    Parameters
    ----------
    model : Model
    t_end : float
        End time [s].
    skip : float
        Fraction of [t0, t_end] left out of the sums (default 0.1).
    **options
        simulate's options (rtol, max_order, formulation, ...).
    """
    from flexdae.solve.ida import simulate
    from flexdae.solve.tolerances import EXCLUDED, stiffest_frequency

    system = System(model)
    L = system.layout
    names = None
    flex = [b for b in model.bodies if b.n_elastic]
    eig = {}
    for b in flex:
        lam, Phi = sla.eigh(b.modes.K, b.modes.M)
        sl = L.elastic_coordinates(b.name)
        # Phi is M-orthonormal: its inverse is Phi^T M, formed once (eta = Phi^-1 e)
        eig[b.name] = (np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi), Phi, Phi.T @ b.modes.M, sl)
    t0 = float(options.get("t0", 0.0))
    t_from = t0 + skip * (t_end - t0)
    acc = {"n": 0, "fails": 0, "share": None, "h": [], "order": []}
    acc_modes = {name: (np.zeros(len(f)), np.zeros(len(f))) for name, (f, *_) in eig.items()}

    def trace(step):
        acc["fails"] += step.failures
        acc["h"].append(step.h)
        acc["order"].append(step.order)
        if step.t < t_from:
            return
        c = (step.error * step.weight) ** 2
        total = c.sum()
        if not total > 0:
            return
        acc["n"] += 1
        acc["share"] = c / total if acc["share"] is None else acc["share"] + c / total
        nq = system.nq
        for name, (_, Phi, Phi_inv, sl) in eig.items():
            for k, off in enumerate((0, nq)):
                rows = slice(sl.start + off, sl.stop + off)
                tested = step.weight[rows] * EXCLUDED > 1e3  # not left out of the test
                eta = Phi_inv @ (step.error[rows] * tested)
                wk = (step.weight[rows][:, None] * Phi * eta[None, :]) ** 2
                acc_modes[name][k][:] += wk.sum(axis=0) / total

    res = simulate(model, t_end, trace=trace, **options)
    names = L.state_names(res.formulation)
    n = max(acc["n"], 1)
    share = acc["share"] if acc["share"] is not None else np.zeros(len(names))
    return Budget(
        variables={nm: float(s / n) for nm, s in zip(names, share)},
        modes={name: (eig[name][0], q / n, v / n) for name, (q, v) in acc_modes.items()},
        steps=len(acc["h"]),
        failures=int(acc["fails"]),
        h=np.asarray(acc["h"]),
        orders=np.asarray(acc["order"], dtype=int),
        w_max=stiffest_frequency(model),
        results=res,
    )
