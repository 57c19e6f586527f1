"""Integration with SUNDIALS IDA (scikit-sundae): the only module that imports it.

Error control. scikit-sundae 1.2 wraps no IDASetSuppressAlg, and IDA fails in
its first steps if index-2/3 variables are in its local error test. flexdae
takes them out with a huge per-variable absolute tolerance (``EXCLUDED``):

- index 3: velocities and multipliers are excluded; only q is error-tested;
- GGL: the multipliers lam and mu are excluded; q and v are error-tested.

The excluded variables also leave IDA's Newton convergence test, so the lam
IDA integrates is not converged: the multipliers reported in Results are
recomputed at every output time from the index-1 system at the integrated
(q, v). In index 3 the velocities are not converged either: Results hold
them projected onto Phi_q v + Phi_t = 0 (mass metric) before that, and
``drift["velocity"]`` the violation of the integrated ones (measured on the
slider-crank at 300 rpm: up to 10.7 m/s; the x reaction, 18 % off GGL
before the projection, within 3 % after). IDA's internal difference-quotient
Jacobian perturbs each variable by about its atol, which the huge atol would
ruin, so flexdae always gives IDA its analytic Jacobian (``dae.System.make_jacobian``).

Jacobian (option ``jacobian``): ``"analytic"`` (default) is flexdae's
analytic Jacobian; ``"dq"`` is scikit-sundae's column-grouped difference
quotient over flexdae's sparsity pattern (its increments scale with |y| and
|h y'|, not with atol, so the excluded variables do not spoil it). Linear
solver (option ``linsolver``): ``"auto"`` (default) is SUNDIALS' own dense LU
up to 200 DAE variables and LAPACK's above (the same factorization; LAPACK's
measured ~20 % faster per step on the 64-element Nodal rod, N = 288, and
~25 % slower on 16 elements); ``"dense"``, ``"lapackdense"``, or ``"sparse"``
(SuperLU_MT on the sparsity pattern). The pattern is the union of the
nonzeros of the analytic Jacobian at three random states: structural zeros
are exact zeros of every term.

Residual and Jacobian (option ``backend``, ``dae.BACKENDS``): ``"auto"``
takes the numba-compiled ones when numba is installed, else the vectorized
numpy ones (``kernel``); ``"reference"`` the body-by-body equations of
``dae``. All are tested equal to the reference to 1e-12.

Other IDA options keep SUNDIALS' defaults: max_order 5 (measured on the
4-element Nodal rod, GGL, rtol 1e-6: orders 3 and 2 took 5.2x and 0.7x the
steps of order 5 but 6x and 2.3x its wall time, with 5-7x the Jacobian
evaluations), first step chosen by IDA. Steps are counted as step attempts,
from the times of residual calls (``stats["steps"]``).

Absolute tolerances per variable type, from ``rtol`` and the model's
length scale L (largest body size): frame positions rtol*L; angles rtol;
elastic coordinates rtol*L*1e-2 in translation units (divided by the largest
nodal translation of each mode); velocities the same times a frequency scale
(max of 1 rad/s and the initial angular speeds).
"""

from __future__ import annotations

import difflib
import logging
import time
import warnings
from dataclasses import dataclass

import numpy as np

from flexdae.dae.initial import consistent_state
from flexdae.dae.system import BACKENDS, FORMULATIONS, System
from flexdae.errors import (
    InputError,
    SolverError,
    check_finite,
    check_int,
    check_nonnegative,
    check_number,
    check_positive,
)
from flexdae.mbs.model import Model
from flexdae.post.results import BodyInfo, Results

log = logging.getLogger(__name__)

EXCLUDED = 1e10  # atol that removes a variable from IDA's error test
LINSOLVERS = ("auto", "dense", "lapackdense", "sparse")
AUTO_LAPACK_SIZE = 200  # linsolver "auto": LAPACK's dense LU above this many variables
JACOBIANS = ("analytic", "dq")

_OPTIONS = {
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
    "linsolver": "auto",
    "jacobian": "analytic",
    "backend": "auto",
    "divergence_bound": 0.5,
    "progress": None,
}


def _check_options(options):
    unknown = [k for k in options if k not in _OPTIONS]
    if unknown:
        k = unknown[0]
        close = difflib.get_close_matches(k, list(_OPTIONS), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise InputError(f"simulate: unknown option {k!r}{hint} (options: {sorted(_OPTIONS)})")
    opts = {**_OPTIONS, **options}
    if opts["formulation"] not in FORMULATIONS:
        raise InputError(
            f"simulate: formulation must be one of {FORMULATIONS}, got {opts['formulation']!r}"
        )
    rtol = opts["rtol"]
    if not (isinstance(rtol, (int, float)) and 1e-14 <= rtol <= 1e-1):
        raise InputError(f"simulate: rtol must be a number in [1e-14, 0.1], got {rtol!r}")
    if opts["linsolver"] not in LINSOLVERS:
        raise InputError(
            f"simulate: linsolver must be one of {LINSOLVERS}, got {opts['linsolver']!r}"
        )
    if opts["backend"] not in BACKENDS:
        raise InputError(f"simulate: backend must be one of {BACKENDS}, got {opts['backend']!r}")
    if opts["jacobian"] not in JACOBIANS:
        raise InputError(f"simulate: jacobian must be one of {JACOBIANS}, got {opts['jacobian']!r}")
    check_int("simulate", "max_num_steps", opts["max_num_steps"], minimum=1)
    check_int("simulate", "max_order", opts["max_order"], minimum=1)
    if opts["max_order"] > 5:
        raise InputError(f"simulate: max_order must be 1..5 (BDF), got {opts['max_order']!r}")
    check_nonnegative("simulate", "first_step", opts["first_step"])
    check_nonnegative("simulate", "max_step", opts["max_step"])
    check_positive("simulate", "divergence_bound", opts["divergence_bound"])
    if opts["progress"] is not None and not callable(opts["progress"]):
        raise InputError(
            f"simulate: progress must be a callable(t) or None, got {opts['progress']!r}"
        )
    return opts


def _output_times(opts, t0: float, t_end: float) -> np.ndarray:
    """The output grid: t0, t0 + dt, ..., and t_end itself (a shorter last interval)."""
    if opts["t_out"] is not None:
        try:
            t_out = np.asarray(opts["t_out"], dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InputError(f"simulate: t_out must be numbers, got {opts['t_out']!r}") from None
        if t_out.size < 2 or not np.all(np.isfinite(t_out)) or np.any(np.diff(t_out) <= 0):
            raise InputError(
                "simulate: t_out must be at least two finite, strictly increasing times, "
                f"got {opts['t_out']!r}"
            )
        if t_out[0] != t0 or abs(t_out[-1] - t_end) > 1e-12 * max(1.0, abs(t_end)):
            raise InputError(
                f"simulate: t_out must run from t0 = {t0} to t_end = {t_end}, got "
                f"{t_out[0]} .. {t_out[-1]}"
            )
        return t_out
    span = t_end - t0
    dt = opts["dt_out"]
    if dt is None:
        dt = span / 1000
    dt = check_positive("simulate", "dt_out", dt)
    if dt > span * (1 + 1e-12):
        raise InputError(
            f"simulate: dt_out = {dt!r} is longer than the simulated span {span:g} s "
            "(t_end - t0): nothing would be output but the start"
        )
    n = max(1, int(np.ceil(span / dt * (1 - 1e-12))))
    t_out = t0 + dt * np.arange(n + 1)
    t_out[-1] = t_end
    return t_out


def length_scale(model: Model) -> float:
    sizes = [getattr(getattr(b, "modes", None), "beam", None) for b in model.bodies]
    L = [s.length for s in sizes if s is not None]
    for b in model.bodies:
        pts = getattr(b, "points", {})
        L += [float(np.linalg.norm(p)) for p in pts.values()]
    L = [x for x in L if x > 0]
    return max(L) if L else 1.0


def tolerances(system: System, q0, v0, rtol: float, formulation: str) -> np.ndarray:
    """Per-variable absolute tolerances (see module docstring)."""
    model = system.model
    Lref = length_scale(model)
    wref = max(1.0, float(np.abs([b.angular_velocity for b in model.bodies]).max()))
    wref = max(wref, float(np.abs(v0[[s.start + 2 for s in system.sl]]).max()))
    aq = np.empty(system.nq)
    for b, s in zip(model.bodies, system.sl):
        aq[s.start : s.start + 2] = rtol * Lref
        aq[s.start + 2] = rtol
        if b.n_elastic:
            Psi = b.modes.Psi
            trans = np.abs(np.vstack([Psi[0::3], Psi[1::3]])).max(axis=0)
            aq[s.start + 3 : s.stop] = rtol * Lref * 1e-2 / trans
    n = system.layout.size(formulation)
    atol = np.full(n, EXCLUDED)
    atol[: system.nq] = aq
    if formulation == "ggl":
        atol[system.nq : 2 * system.nq] = aq * wref
    return atol


def simulate(model: Model, t_end: float, **options) -> Results:
    """Integrate a model from t0 to t_end with IDA.

    Parameters
    ----------
    model : Model
    t_end : float
        End time [s].
    formulation : {"ggl", "index3"}
        Stabilized index-2 (Gear-Gupta-Leimkuhler, default) or index 3.
    rtol : float
        Relative tolerance (default 1e-6); atol follows per variable type.
    atol : ndarray, optional
        Override the absolute tolerances (length of the DAE state).
    dt_out : float, optional
        Output interval [s]; default (t_end - t0)/1000. Or give ``t_out``.
    t_out : array_like, optional
        Explicit output times (first = t0).
    initial : {"undeformed", "quasi-static"}
        Initial elastic state.
    max_num_steps, first_step, max_step, max_order : IDA options.
    divergence_bound : float
        Stop with a SolverError when a flexible body's largest nodal
        deflection exceeds this fraction of its length (default 0.5: far past
        the range of a linear elastic model, and of the von Karman strain).
    progress : callable(t) or None
        Called at each output time.

    Returns
    -------
    Results

    Raises
    ------
    InputError, ModelError, ConstraintError, InitialConditionError
        Before integration.
    SolverError
        If IDA stops; ``err.results`` holds the partial results.
    """
    import sksundae as sun

    opts = _check_options(options)
    t0 = check_number("simulate", "t0", opts["t0"])
    if isinstance(t_end, bool) or not isinstance(t_end, int | float | np.integer | np.floating):
        raise InputError(f"simulate: t_end must be a number, got {t_end!r}")
    t_end = float(t_end)
    if not np.isfinite(t_end) or t_end <= t0:
        raise InputError(f"simulate: t_end must be finite and > t0 = {t0}, got {t_end!r}")
    t_out = _output_times(opts, t0, t_end)
    formulation = opts["formulation"]

    t_build = time.perf_counter()
    system = System(model)
    q0, v0 = model.initial_coordinates()
    q, v, a, lam = consistent_state(system, t0, q0, v0, elastic=opts["initial"])
    N = system.layout.size(formulation)
    if opts["linsolver"] == "auto":
        opts["linsolver"] = "lapackdense" if N > AUTO_LAPACK_SIZE else "dense"
    y0 = np.zeros(N)
    yp0 = np.zeros(N)
    L = system.layout
    y0[L.q()], y0[L.v()], y0[L.lam()] = q, v, lam
    yp0[L.q()], yp0[L.v()] = v, a
    if opts["atol"] is not None:
        atol = np.asarray(check_finite("simulate", "atol", opts["atol"]), float).reshape(-1)
        if atol.size not in (1, N) or np.any(atol <= 0):
            raise InputError(
                f"simulate: atol must be positive, a scalar or one per DAE variable ({N}), "
                f"got {atol.size} values"
            )
        atol = np.broadcast_to(atol, (N,)).copy()
    else:
        atol = tolerances(system, q, v, opts["rtol"], formulation)

    counts = {"res": 0, "jac": 0, "steps": 0, "t_last": np.nan, "h_last": np.nan}
    nnz = N * N
    residual = system.residual_function(formulation, opts["backend"])
    jacobian = system.jacobian_function(formulation, opts["backend"])

    def res(t, y, yp, out):
        # IDA calls the residual at t_n + h in every Newton iteration of a step
        # attempt and never elsewhere (the Jacobian is analytic, outputs are
        # interpolated): a new t is a new attempt. sksundae exposes no nst.
        counts["res"] += 1
        if t != counts["t_last"]:
            counts["steps"] += 1
            if t > counts["t_last"]:  # not a retry after a rejected attempt
                counts["h_last"] = t - counts["t_last"]
            counts["t_last"] = t
        residual(t, y, yp, out)

    def jac(t, y, yp, r, cj, JJ):
        counts["jac"] += 1
        jacobian(t, y, yp, r, cj, JJ)

    pattern = None
    if opts["linsolver"] == "sparse" or opts["jacobian"] == "dq":
        pattern = sparsity_pattern(system, formulation)
        nnz = pattern.nnz
    if opts["linsolver"] == "sparse" and opts["jacobian"] == "analytic":
        rows, cols = pattern.indices, np.repeat(np.arange(N), np.diff(pattern.indptr))
        dense = np.empty((N, N))

        def jac(t, y, yp, r, cj, JJ):  # noqa: F811 - CSC data of the analytic Jacobian
            counts["jac"] += 1
            jacobian(t, y, yp, r, cj, dense)
            JJ[:] = dense[rows, cols]

    with warnings.catch_warnings():
        # sksundae warns that its DQ routine yields to jacfn when both a
        # sparsity pattern (for the sparse solver) and jacfn are given: intended.
        warnings.filterwarnings("ignore", "Custom sparse Jacobian", UserWarning)
        ida = _make_ida(sun, res, jac, pattern, atol, system, N, opts)
    # one call before the clock starts: compiles the numba residual on first use
    # (cached on disk afterwards) and raises model errors before any integration
    residual(t0, y0, yp0, np.empty(N))
    build_time = time.perf_counter() - t_build
    run = _Run(system, formulation, t_out, y0, yp0, opts, counts, residual, nnz, build_time)
    return _integrate(ida, run)


@dataclass(frozen=True)
class _Run:
    """What the integration loop needs from the set-up of ``simulate``."""

    system: System
    formulation: str
    t_out: np.ndarray
    y0: np.ndarray
    yp0: np.ndarray
    opts: dict
    counts: dict
    residual: object
    jacobian_nonzeros: int
    build_time: float


def _make_ida(sun, res, jac, pattern, atol, system, N, opts):
    return sun.ida.IDA(
        res,
        jacfn=jac if opts["jacobian"] == "analytic" else None,
        sparsity=pattern,
        rtol=opts["rtol"],
        atol=atol,
        linsolver=opts["linsolver"],
        max_num_steps=opts["max_num_steps"],
        first_step=opts["first_step"],
        max_step=opts["max_step"],
        max_order=opts["max_order"],
        algebraic_idx=list(range(2 * system.nq, N)),
    )


def _integrate(ida, run: _Run) -> Results:
    system, formulation, opts, counts = run.system, run.formulation, run.opts, run.counts
    t_out, y0, residual = run.t_out, run.y0, run.residual
    model, t0 = system.model, float(t_out[0])
    N = y0.size
    L = system.layout

    T = t_out.size
    Y = np.empty((T, N))
    Y[0] = y0
    k_done = 1
    ida_jac_evals = 0
    failure = None
    bound = opts["divergence_bound"]
    # divergence check on the nodal translations (rows x, y of Psi), not rotations
    flex = [
        (s, b.modes.Psi[np.arange(b.modes.Psi.shape[0]) % 3 != 2], b.modes.beam.length)
        for b, s in zip(model.bodies, system.sl)
        if b.n_elastic
    ]
    wall0 = time.perf_counter()
    ida.init_step(t0, y0, run.yp0)
    for k in range(1, T):
        try:
            r = ida.step(t_out[k])
        except Exception as exc:  # an error raised inside a callback
            failure = ("callback", f"{type(exc).__name__}: {exc}", None)
            break
        if not r.success:
            failure = ("ida", r.message, r)
            break
        Y[k] = r.y
        k_done = k + 1
        ida_jac_evals = r.njev
        for s, Psi, Lb in flex:
            defl = np.abs(Psi @ r.y[s][3:]).max()
            if not np.isfinite(defl) or defl > bound * Lb:
                failure = (
                    "diverged",
                    f"elastic deflection {defl:.3e} m exceeds {bound:g} x body length {Lb:g} m",
                    None,
                )
                break
        if failure:
            break
        if opts["progress"] is not None:
            opts["progress"](t_out[k])
    wall = time.perf_counter() - wall0

    stats = {
        "jacobian": opts["jacobian"],
        "linsolver": opts["linsolver"],
        "jacobian_nonzeros": run.jacobian_nonzeros,
        "steps": counts["steps"],
        "residual_calls": counts["res"],
        "jacobian_calls": counts["jac"] if opts["jacobian"] == "analytic" else ida_jac_evals,
        "wall_time": wall,
        "build_time": run.build_time,
        "n_states": N,
        "nq": system.nq,
        "nc": system.nc,
        "last_step": float(counts["h_last"]),
        "backend": system.backend_used.get(formulation, opts["backend"]),
    }
    t_post = time.perf_counter()
    results = _postprocess(system, formulation, t_out[:k_done], Y[:k_done], stats, opts)
    stats["post_time"] = time.perf_counter() - t_post
    if failure is None:
        return results
    kind, why, r = failure
    t_fail = float(t_out[k_done - 1])
    results.success = False
    results.message = why
    names = L.state_names(formulation)
    worst = ""
    if r is not None:
        out = np.zeros(N)
        try:
            residual(float(r.t), r.y, r.yp, out)
            idx = np.argsort(-np.abs(out))[:3]
            worst = "; largest residuals: " + ", ".join(f"{names[i]} = {out[i]:.2e}" for i in idx)
        except Exception:  # noqa: BLE001 - diagnostics only
            worst = ""
        t_fail = float(r.t)
    hint = {
        "ida": "try a tighter rtol, formulation='ggl', a smaller max_step, or check the model "
        "near this time for a singular configuration",
        "callback": "an exception was raised while evaluating the model",
        "diverged": "the elastic coordinates grew without bound: the linear model may be "
        "unstable here (spin rate above the first bending frequency?); try "
        "geometric stiffening or a stiffer body",
    }[kind]
    raise SolverError(
        f"IDA stopped at t = {t_fail:.6g} s (last output {t_out[k_done - 1]:.6g} s, last step "
        f"{stats['last_step']:.3e} s, {stats['steps']} steps): {why}{worst}. Hint: {hint}. "
        "Partial results up to the last output are in err.results",
        results=results,
        t=t_fail,
    )


def sparsity_pattern(system: System, formulation: str):
    """CSC sparsity of dF/dy + cj dF/dy': union of nonzeros at three random states."""
    import scipy.sparse as sp

    N = system.layout.size(formulation)
    jacobian = system.make_jacobian(formulation)
    rng = np.random.default_rng(12345)
    nz = np.zeros((N, N), dtype=bool)
    J = np.empty((N, N))
    for _ in range(3):
        y, yp = rng.normal(size=N), rng.normal(size=N)
        jacobian(0.1 * rng.random(), y, yp, np.zeros(N), 1.0 + rng.random(), J)
        nz |= J != 0
    nz |= np.eye(N, dtype=bool)
    return sp.csc_matrix(nz.astype(float))


_CHUNK = 2000  # output times per batched post-processing call


def _postprocess(system: System, formulation, t, Y, stats, opts) -> Results:
    L = system.layout
    T = t.size
    q, v = Y[:, L.q()], Y[:, L.v()]
    a = np.empty_like(q)
    lam = np.empty((T, system.nc))
    dpos, dvel = np.empty(T), np.empty(T)
    energy = {"kinetic": np.empty(T), "strain": np.empty(T), "potential": np.empty(T)}
    # IDA neither error-tests nor converges index-3 velocities (module
    # docstring): measured up to 10 m/s off Phi_q v = -Phi_t on the
    # slider-crank at 300 rpm. They are reported projected; drift keeps theirs.
    project = formulation == "index3"
    if project:
        v = v.copy()
    for k0 in range(0, T, _CHUNK):  # chunks bound the (T, n, n) temporaries
        k1 = min(T, k0 + _CHUNK)
        o = system.outputs_many(t[k0:k1], q[k0:k1], v[k0:k1], project_velocities=project)
        v[k0:k1], a[k0:k1], lam[k0:k1] = o["v"], o["a"], o["lam"]
        dpos[k0:k1], dvel[k0:k1] = o["drift_position"], o["drift_velocity"]
        for key in energy:
            energy[key][k0:k1] = o[key]
    bodies = {}
    for b, s in zip(system.model.bodies, system.sl):
        if hasattr(b, "modes"):  # flexible (possibly with zero modes in view)
            bodies[b.name] = BodyInfo(
                b.name, s, "flexible", b.modes.Psi, b.modes.beam.x, b.modes.labels
            )
        else:
            bodies[b.name] = BodyInfo(b.name, s, "rigid")
    joints = {}
    names = [b.name for b in system.model.bodies]
    for c, sl in zip(system.constraints, system.cl):
        per = {}
        for tm in c.terms:
            bname = names[tm.body]
            ent = per.setdefault(bname, {"force": np.zeros((T, 2)), "moment": np.zeros(T)})
            gen = -lam[:, sl] @ tm.L  # (T, dim): -L^T lam
            if tm.kin.dim == 2:
                ent["force"] += gen
            elif tm.kin.k == 2:
                ent["moment"] += gen[:, 0]
            elif tm.kin.k in (0, 1):
                ent["force"][:, tm.kin.k] += gen[:, 0]
        joints[c.name] = {"slice": sl, "bodies": per}
    return Results(
        success=True,
        message="reached t_end",
        formulation=formulation,
        t=t,
        q=q,
        v=v,
        a=a,
        lam=lam,
        mu=Y[:, L.mu()] if formulation == "ggl" else None,
        coord_names=L.coord_names,
        row_names=L.row_names,
        bodies=bodies,
        joints=joints,
        drift={"position": dpos, "velocity": dvel},
        energy=energy,
        stats=stats,
        options={k: v for k, v in opts.items() if k not in ("progress", "atol", "t_out")},
    )
