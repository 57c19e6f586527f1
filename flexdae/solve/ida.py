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
~25 % slower on 16 elements), and SuperLU_MT on the sparse Jacobian for a mesh body in
nodal coordinates (``_auto_linsolver``: 600 to 20,000 variables, at most 5 % of the
entries nonzero); ``"dense"``, ``"lapackdense"``, or ``"sparse"``. The sparse
Jacobian is written as triplets onto its pattern, the entries the analytic Jacobian
writes (``System.sparse_pattern``, computed once), without an N x N array; its
kinematic rows are scaled for SuperLU_MT's pivots (``System.kinematic_scale``).

Residual and Jacobian (option ``backend``, ``flexdae.dae.system.BACKENDS``):
the one source ``flexdae.dae.equations``, compiled by numba (``"numba"``,
what ``"auto"`` takes when numba is installed) or run as plain Python loops
(``"python"``); both are tested equal to an independent body-by-body oracle
(tests/oracle.py) to 1e-12.

Other IDA options keep SUNDIALS' defaults (max_order 5, first step chosen by
IDA) except the step controller (below). BDF orders 3-5 are not A-stable: an
undamped vibration of frequency w stays stable only while h w is below about
0.5, so with order 5 the stiffest elastic mode sets the step, whatever rtol
(the slider-crank at 2400 rpm, 0.1 s, GGL: h w_max = 0.35-0.5 for 1N1C, 2N1C3F,
Nodal 4 and Nodal 8; the exact consistent Nodal 8 rod, w_max = 2 pi 72 kHz,
took 89,908 / 91,384 / 96,604 steps at rtol 1e-3 / 1e-4 / 1e-6; the figures of
this paragraph were measured with IDA's own step controller). Order 2
(``max_order=2``) is A-stable: it damps the unresolved modes and its steps
follow rtol (7,729 / 31,069 / 412,719). Which wins depends on rtol (measured
2026-12-18, same run, max error of the mid-span deflection against the exact
Nodal 32 rod at rtol 1e-7, or for the linear sets against their own run at rtol
1e-9): exact Nodal 8 consistent, order 2 at rtol 1e-4: 0.23 % in 1.9 s against
order 5's 0.20 % in 4.7 s; but at rtol 1e-6 order 2 took 19.9 s against 5.1 s;
the modal sets (1N1C, 1N1C1F, 2N1C3F) and the paper's linear lumped Nodal 4 rod
were as fast or faster with order 5 at every rtol from 1e-3 to 1e-6 for the
same error (1N1C at rtol 1e-4: order 2 4.4 % off, order 5 0.08 %). Hence the
default stays 5, and nodal rods at loose tolerances take ``max_order=2``
(docs/benchmarks/exact_beams.md), or, faster, quasi-static modes (below). The
older measurement on the 4-element linear Nodal rod at rtol 1e-6 (orders 3 and
2: 5.2x and 0.7x the steps of order 5, 6x and 2.3x its wall time) agrees.
What holds the step on elastic bodies, measured with ``simulate(trace=...)``
and ``flexdae.solve.budget`` (docs/theory/step_size.md): on the exact nodal rod
the velocity errors of modes of 2-70 kHz, which nobody looks at, at both
orders. Quasi-static modes (``FlexibleBody``, ``quasi_static_above``: their
columns of M dropped, their velocities algebraic and excluded from the error
test like the multipliers) take them out of the dynamics, and order 5 then runs
at the stability limit of the highest mode kept (the slider-crank's rod in a
complete Craig-Bampton set, modes above 3 kHz quasi-static: 5,920 steps
instead of 87,266).
Steps are counted as step attempts, from the times of residual calls
(``stats["steps"]``).

Absolute tolerances per variable type (``tolerances``), from ``rtol`` and
the model's length scale L (largest body size), with the coordinate types
of ``StateLayout``: frame positions rtol*L; frame angles rtol; elastic
coordinates rtol*L*1e-2 in translation units (divided by the largest nodal
translation of each mode), or, for a coordinate that moves no node (a nodal
rotation of a consistent-mass "Nodal" set), rtol*L*1e-2 / L_body as a slope
(divided by its largest nodal rotation); velocities the same times a
frequency scale (max of 1 rad/s and the initial angular speeds). Coordinates
without inertia (lumped-mass rotations kept as coordinates: index-1
algebraic, ``dae.equations.massless_rows``) keep their slope tolerance; their
velocities, linear in the other velocities, leave the error test.

That elastic scale is the same for every body, so a body much stiffer than the
paper's rod is barely error-tested: at E x 1e4 (1N1C, half a revolution,
against rtol 1e-9) its mid-span history was 1.5e-2 / 1.0e-2 of its peak off at
rtol 1e-4 / 1e-5, against the paper's rod's 1.0e-4 / 7.1e-6. Option
``elastic_atol="deflection"`` scales each body's elastic atol to its own
expected deflection (``tolerances``, ``expected_deflection``): 1.1e-4 / 3.6e-5,
the paper's accuracy (tests/test_tolerances.py). It is not the default: a
stiff body started quasi-static with it still sticks at low order (below).

Step controller. IDA grows its step only by doubling it, and renews the
Jacobian when cj = alpha / h has changed by 25 %. flexdae lets the step grow
by at most 1.5x per step (``STEP_GROWTH``, IDASetEtaMax) and renews the
Jacobian at a 1 % change of cj (``JACOBIAN_REFRESH``, IDASetDeltaCjLSetup),
through ``ida_native`` (scikit-sundae 1.2 wraps neither; when ``ida_native``
cannot prove IDA's memory, IDA keeps its own controller and a warning says
so). Only up to ``CONTROLLER_MAX_SIZE`` (200) DAE variables: above, the
dense LU it renews more often costs more than the steps it saves (0.1 ms of
the holed plate's "Nodal" run, 1,458 variables, held by BDF 5's stability at
h w_max ~ 0.44: 12.0 ms per step against 10.2 with IDA's controller; the
1287-coordinate Nodal strip, 2 ms: 14.4 against 10.8 ms), so IDA keeps its
own controller there. At every size ``Results.stats`` gets IDA's own
counters through ``ida_native``: accepted steps, error-test and convergence
failures, Jacobian evaluations, last order.

Why: the multipliers of a BDF step lag, and the lag depends on the step. On
the GGL system backward Euler gives multipliers lam_IDA ~ lam(t - h/2), off
the index-1 multipliers of the same state by about -(h/2) dlam/dt, and
M^-1 Phi_q^T turns that into an acceleration of every coordinate the joints
act on. The paper's 1N1C rod started quasi-static at rtol 1e-8 (measured at
t = 6.7 us, h = 0.45 us, order 1): yp(v) - a_index1 equals
M^-1 Phi_q^T (lam_IDA - lam_index1) to the printed digits, -0.99 m/s^2 on
RC(2y), whose true acceleration is 5e-4 m/s^2. The jump of that spurious
acceleration when the step changes is what IDA's error estimate (an
extrapolation of past steps) cannot foresee: weighted error 0.14 at h, and
2.43 when IDA tried 2 h (led by the elastic velocities: RC(2y) -13.5, N1
-6.8), where a smooth order-1 error grows 4x. With IDA's own controller this
became a cycle, accept h, fail 2 h, accept h, and since IDA raises the order
only after k + 2 steps of one size, the order stayed 1 (IDA's counters over
half a revolution: 2,731 accepted steps, 2,492 error-test failures, 5,223
attempts, against 505 attempts from the undeformed start, whose ringing
raised the order before the steps grew). A growth of 1.5x fails the test
no more; the same run takes 244 attempts (242 accepted, 2 failures), fewer
than the undeformed start's 464, and its mid-span history is 1.8e-7 of its
peak off a run at rtol 1e-11 (the trapped run: 3.7e-5;
tests/test_ida_native.py). Measured on the paper's sets (1N1C, 2N1C3F,
Nodal 4 lumped, Nodal 8 consistent; half a revolution, both starts, rtol
1e-4 ... 1e-8, 23 points, same run against IDA's controller): 0.72-0.96x the
steps, the trap itself aside (0.05x), for mid-span errors 0.2-2.0x those of
IDA's controller (smaller at 17 of the 23 points); the renewed Jacobian is
what makes the smaller growth pay (growth 1.5x alone took up to 1.7x the
steps). What it does not fix: a rod at E x 1e4 started quasi-static with
``elastic_atol="deflection"`` (1e4 times finer elastic atols for the same
lag) still spends most of its steps at order 1: 21,782 attempts with 3,855
failures at rtol 1e-4 (IDA's controller: 59,883 and 29,932), 250,963 at
rtol 1e-6 (612,029); from the undeformed start 11,294 at rtol 1e-4. Nor the
order selection among BDF 3-5 on undamped stiff modes: the same rod, "length"
tolerances, started quasi-static, one revolution, took 1,194 to 7,214 steps
for rtol 0.7e-6 ... 1.5e-6 (IDA's controller 938 to 7,747); with
``max_order=2`` 831 to 1,130 (IDA's 1,125 to 1,855).

Output loop. All output times come back from one ``IDA.solve(t_out, ...)``
call (scikit-sundae's C loop over IDASolve in normal mode, stopping at
t_end); no Python runs per output time. The divergence bound and the
progress callback ride on the residual calls (``_Watch``, ~1.3 per step):
when a state IDA tries has a flexible body's largest nodal translation
beyond ``divergence_bound`` x its length, the residual turns NaN, IDA
fails at its last accepted step t_n, and flexdae restarts IDA there and
steps output by output, checking the bound at each output as the loop
before this one did, until the first output past the bound (DIVERGED), or
t_end if the tried state was a predictor's overshoot. (IDA's root function
would do the same, but scikit-sundae calls it at every output time too:
measured ~35 us per output on the 1N1C slider-crank, as much as a Python
loop of ``IDA.step``.) The progress callback is called with the latest
output time that an accepted step has passed. An exception in a callback
(a force law, the progress callback) is kept and turned into a NaN residual
too, so IDA stops with the outputs up to there instead of losing them to
the exception.

Outputs as the run goes. With ``save`` or ``on_flush`` (``flexdae run
--out``), or when IDA's whole state history would not fit in memory
(``outputs.estimate``), the outputs are handed to ``outputs.Outputs``, which
post-processes and flushes them every ``flush_interval`` seconds. They come
from one ``IDA.solve`` call until the first flush is due: the residual then
gives IDA the time of the step attempt under way as its stop time (the step
sequence does not change), and from there one ``IDA.step`` per output time
(normal mode, stop time t_end) with IDA's memory as it was
(``ida_native.continue_after_solve``, no re-initialization): the same steps
and states as one ``IDA.solve`` over the grid, checked bit for bit on the
1N1C and Nodal slider-crank with flushes by time and by count. A run shorter
than the interval costs nothing more; after the first flush each output
costs about 7.8 us more (scikit-sundae's ``step`` call: the default 1N1C
run's 10001 outputs took 0.185 s of IDA stepped against 0.107 s solved).

Interrupts. SIGINT and SIGTERM (``interrupts.catch_interrupts``, installed for
the integration only) set ``_Watch.signal``; the residual, at its next step
attempt, gives IDA that attempt's time as its stop time (``ida_native``), so
the step under way is IDA's last and the outputs up to it come back as from
any early end (status INTERRUPTED); without ``ida_native`` the residual turns
NaN instead, and IDA stops at its last accepted step. Resuming
(``initial=`` results) starts IDA afresh at their last output, made
consistent again (``consistent_state`` with the elastic coordinates kept).
"""

from __future__ import annotations

import functools
import logging
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from flexdae.dae.initial import consistent_state
from flexdae.dae.system import BACKENDS, FORMULATIONS, System
from flexdae.errors import (
    FlexdaeError,
    InputError,
    RunInterrupted,
    SolverError,
    check_finite,
    check_int,
    check_nonnegative,
    check_number,
    check_positive,
)
from flexdae.mbs.model import Model
from flexdae.post.results import Results, Status, index3_warning, peek
from flexdae.solve import ida_native, interrupts, outputs
from flexdae.solve.postprocess import _postprocess
from flexdae.solve.tolerances import (  # the names below: re-exported as they were
    DEFLECTION_FLOOR,  # noqa: F401
    ELASTIC_ATOLS,
    EXCLUDED,  # noqa: F401
    _column_max,
    expected_deflection,  # noqa: F401
    length_scale,  # noqa: F401
    stiffest_frequency,
    tolerances,
)

log = logging.getLogger(__name__)

EXACT_BOUND = 3.0  # divergence bound of exact beams [body lengths]: beyond any small-strain shape
LINSOLVERS = ("auto", "dense", "lapackdense", "sparse")
AUTO_LAPACK_SIZE = 200  # linsolver "auto": LAPACK's dense LU above this many variables
# linsolver "auto": the sparse solver above this many variables, for a Jacobian with at
# most this fraction of its entries nonzero (``_auto_linsolver``; docs/mesh/sparse.md)
AUTO_SPARSE_SIZE = 600
AUTO_SPARSE_DENSITY = 0.05
# ... and at most this many: above, SuperLU_MT (as scikit-sundae 1.2 builds it) may run
# out of the memory it preallocates for its factors, which ends the process (measured on
# quad9 strips with its column ordering set by ida_native: N = 17,506 runs;
# docs/mesh/sparse.md)
AUTO_SPARSE_MAX = 20_000
JACOBIANS = ("analytic", "dq")
STEP_GROWTH = 1.5  # IDASetEtaMax: the largest step growth after a success (IDA's own: 2)
JACOBIAN_REFRESH = 0.01  # IDASetDeltaCjLSetup: a change of cj that renews the Jacobian (0.25)
CONTROLLER_MAX_SIZE = 200  # the two settings above up to this many DAE variables (docstring)


@dataclass(frozen=True)
class AcceptedStep:
    """One step IDA accepted, as simulate's ``trace`` gets it.

    ``error`` is IDA's estimate of the step's local error (IDAGetEstLocalErrors)
    and ``weight`` its error weights 1 / (rtol |y_n-1| + atol) (IDAGetErrWeights:
    IDA sets them from the state the step started from), both per DAE variable:
    the step passed because sqrt(mean((error * weight)**2)) <= 1. ``failures``
    counts IDA's error-test and convergence failures since the step before."""

    t: float
    h: float
    order: int
    y: np.ndarray
    error: np.ndarray
    weight: np.ndarray
    failures: int


def check_option_names(args: tuple, options: dict) -> None:
    """Reject positional or unknown options of ``simulate`` by name (InputError).

    Parameters
    ----------
    args : tuple
        Positional arguments after ``model, t_end`` (there must be none).
    options : dict
        Keyword arguments; each must be one of ``OPTIONS``.
    """
    if args:
        raise InputError(
            f"simulate: options are keyword-only, got {len(args)} extra positional "
            f"argument(s) {args!r}; write e.g. simulate(model, t_end, rtol=1e-6)"
        )
    unknown = [k for k in options if k not in OPTIONS]
    if unknown:
        import difflib

        k = unknown[0]
        close = difflib.get_close_matches(k, list(OPTIONS), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise InputError(f"simulate: unknown option {k!r}{hint} (options: {sorted(OPTIONS)})")


def _check_options(opts: dict) -> dict:
    """Validate the values of simulate's options; returns a copy to complete."""
    opts = dict(opts)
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
    if opts["elastic_atol"] not in ELASTIC_ATOLS:
        raise InputError(
            f"simulate: elastic_atol must be one of {ELASTIC_ATOLS}, got {opts['elastic_atol']!r}"
        )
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
    if not isinstance(opts["throw"], bool):
        raise InputError(f"simulate: throw must be True or False, got {opts['throw']!r}")
    if opts["save"] is not None and not isinstance(opts["save"], str | os.PathLike):
        raise InputError(f"simulate: save must be a file path or None, got {opts['save']!r}")
    check_positive("simulate", "flush_interval", opts["flush_interval"])
    if opts["flush_outputs"] is not None:
        check_int("simulate", "flush_outputs", opts["flush_outputs"], minimum=1)
    if opts["on_flush"] is not None and not callable(opts["on_flush"]):
        raise InputError(
            f"simulate: on_flush must be a callable(Results) or None, got {opts['on_flush']!r}"
        )
    if opts["memory_limit"] is not None:
        check_positive("simulate", "memory_limit", opts["memory_limit"])
    return opts


def _resume_from(initial) -> Results | None:
    """The results a run resumes from (``initial`` a Results or a results file), or None
    for the two elastic starts."""
    from flexdae.dae.initial import ELASTIC_STARTS

    if isinstance(initial, Results):
        results = initial
    elif isinstance(initial, str) and initial in ELASTIC_STARTS:
        return None
    elif isinstance(initial, os.PathLike) or (isinstance(initial, str) and os.path.exists(initial)):
        results = Results.load(initial)
    else:
        raise InputError(
            f"simulate: initial must be one of {ELASTIC_STARTS}, a Results or a results file "
            f"(to resume a run), got {initial!r}"
        )
    if not results.t.size:
        raise InputError("simulate: initial results hold no output time to resume from")
    return results


def _check_resumable(results: Results, system: System) -> None:
    """The results to resume from are of this model (same coordinates and constraints)."""
    L = system.layout
    for what, mine, theirs in (
        ("coordinates", L.coord_names, results.coord_names),
        ("constraint rows", L.row_names, results.row_names),
    ):
        if tuple(mine) != tuple(theirs):
            extra = sorted(set(theirs) ^ set(mine))[:4]
            raise InputError(
                f"simulate: initial results are of another model: their {what} differ from "
                f"this model's ({len(theirs)} against {len(mine)}; e.g. {extra}); resume with "
                "the model that made them"
            )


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


def simulate(
    model: Model,
    t_end: float,
    *,
    formulation: str = "ggl",
    rtol: float = 1e-6,
    atol: np.ndarray | float | None = None,
    dt_out: float | None = None,
    t_out: np.ndarray | None = None,
    t0: float = 0.0,
    initial: str = "undeformed",
    max_num_steps: int = 100_000,
    first_step: float = 0.0,
    max_step: float = 0.0,
    max_order: int = 5,
    elastic_atol: str = "length",
    linsolver: str = "auto",
    jacobian: str = "analytic",
    backend: str = "auto",
    divergence_bound: float = 0.5,
    progress: Callable[[float], None] | None = None,
    throw: bool = True,
    save: str | os.PathLike | None = None,
    flush_interval: float = outputs.FLUSH_INTERVAL,
    flush_outputs: int | None = None,
    on_flush: Callable[[Results], None] | None = None,
    memory_limit: float | None = None,
    trace: Callable[[AcceptedStep], None] | None = None,
) -> Results:
    """Integrate a model from t0 to t_end with IDA.

    Every option is checked before anything is integrated.

    Parameters
    ----------
    model : Model
    t_end : float
        End time [s].
    formulation : {"ggl", "index3"}
        Stabilized index-2 (Gear-Gupta-Leimkuhler, default) or index 3.
    rtol : float
        Relative tolerance in [1e-14, 0.1] (default 1e-6); atol follows per
        variable type (``tolerances``).
    atol : float or ndarray, shape (N,), optional
        Override the absolute tolerances: a scalar or one per DAE variable.
    dt_out : float, optional
        Output interval [s]; default (t_end - t0)/1000. The last interval
        ends at t_end (shorter if dt_out does not divide the span).
    t_out : array_like, shape (T,), optional
        Explicit output times [s], strictly increasing from t0 to t_end
        (instead of ``dt_out``).
    t0 : float
        Start time [s] (default 0).
    initial : {"undeformed", "quasi-static"}, Results or path
        Initial elastic state (``dae.initial.consistent_state``), or the results
        (a ``Results``, or a results file) of an earlier run of this model to
        resume: the run starts from their last output time (``t0`` is taken from
        it; ``dt_out`` too unless given), its coordinates and velocities made
        consistent again (positions and velocities projected onto the
        constraints, accelerations and multipliers from the index-1 system, mu =
        0), so IDA starts afresh from a consistent state.
    max_num_steps : int
        IDA's limit of internal steps between two output times (default 100000).
    first_step : float
        First step size [s]; 0 (default) lets IDA choose.
    max_step : float
        Largest step size [s]; 0 (default) means no limit.
    max_order : int
        Largest BDF order, 1..5 (default 5).
    elastic_atol : {"length", "deflection"}
        Scale of the elastic coordinates' absolute tolerances (``tolerances``):
        ``"length"`` (default) the same length for every body, ``"deflection"``
        each body's own expected deflection, for bodies much stiffer than the
        paper's rod (module docstring: why it is not the default).
    linsolver : {"auto", "dense", "lapackdense", "sparse"}
        Linear solver (module docstring).
    jacobian : {"analytic", "dq"}
        flexdae's analytic Jacobian or scikit-sundae's difference quotient.
    backend : {"auto", "numba", "python"}
        Residual and Jacobian implementation (``dae.BACKENDS``).
    divergence_bound : float
        Stop (status DIVERGED) when a flexible body's largest nodal
        translation exceeds this fraction of its length (default 0.5: far
        past the range of a linear elastic model, and of the von Karman
        strain). Checked on every state IDA tries, and at the output times
        once one has exceeded it (module docstring).
    progress : callable(t) or None
        Called as the integration passes output times, with the latest
        output time passed [s] (at most once per internal step).
    throw : bool
        True (default): a run that stops early raises SolverError (an
        interrupted one ``RunInterrupted``), with the partial results in
        ``err.results``. False: return the partial results; test
        ``results.status`` (or ``results.success``).
    save : path, optional
        A results file (``Results.save``'s schema) written as the run goes: the
        outputs are appended every ``flush_interval`` seconds and flushed to disk,
        so a run killed at any moment leaves a file with every output to its
        last flush (``post.results``, "Files written as a run goes"). The folder
        is checked before anything is built (it must exist and be writable) and
        the disk's free space against the estimated outputs before integrating
        (``OutputError`` naming the path). A resumed run (``initial`` results)
        whose ``save`` file holds the output it resumes from appends to it.
    flush_interval : float
        Seconds of wall time between two flushes of the outputs (default 10),
        with ``save`` or ``on_flush``.
    flush_outputs : int, optional
        Also flush every this many output times.
    on_flush : callable(Results) or None
        Called at each flush with the Results of the output times it adds (in
        time order, once each; after they are in ``save``).
    memory_limit : float, optional
        Bytes the run's outputs may take in memory; default 0.8 x the memory
        available when the run starts. Outputs estimated above it are streamed
        to ``save`` without being held (the returned Results then hold the last
        output time only), or, without ``save``, refused before integrating
        (InputError naming the estimate).
    trace : callable(AcceptedStep) or None
        Called after every step IDA accepts with its time, step, order, state
        and IDA's local error estimate and error weights (``AcceptedStep``):
        what holds the step (``flexdae.solve.budget``). IDA then steps one
        internal step at a time, which costs a little per step; needs
        ``ida_native`` (InputError if IDA's memory cannot be read).

    Returns
    -------
    Results
        ``status`` REACHED_T_END, or (``throw=False``) SOLVER_FAILURE,
        DIVERGED, CALLBACK_ERROR or INTERRUPTED with the outputs up to the stop
        (for DIVERGED, up to the first output time past the bound).

    Interrupts. SIGINT (Ctrl-C) or SIGTERM during the integration stops it
    at its next step (``flexdae.solve.interrupts``; in the main thread only):
    status INTERRUPTED, the outputs up to the last output time reached; a
    second signal aborts at once (KeyboardInterrupt).

    Raises
    ------
    InputError, ModelError, ConstraintError, InitialConditionError, OutputError
        Before integration.
    SolverError
        If IDA stops early and ``throw`` is True; ``err.results`` holds the
        partial results (with their status), ``err.t`` the time reached.
    RunInterrupted
        If a signal stopped the run and ``throw`` is True (a KeyboardInterrupt
        carrying the partial results).
    """
    import sksundae as sun

    given = locals()
    opts = _check_options({k: given[k] for k in OPTIONS})
    if opts["rtol"] < RTOL_FLOOR:
        log.warning(
            "simulate: rtol = %g is below %g, near the round-off of the equations; IDA may stop "
            "with steps near 1e-18 s (then loosen rtol)",
            opts["rtol"],
            RTOL_FLOOR,
        )
    save = outputs.check_save_path(save) if save is not None else None
    resume = _resume_from(initial)
    t0 = check_number("simulate", "t0", t0)
    if resume is not None:
        last = float(resume.t[-1])
        if t0 not in (0.0, last):
            raise InputError(
                f"simulate: t0 = {t0} with initial results, which end at t = {last!r} s: a "
                "resumed run starts there (leave t0 out)"
            )
        t0 = last
        if opts["dt_out"] is None and opts["t_out"] is None:
            opts["dt_out"] = resume.options.get("dt_out")
        opts["initial"] = (
            os.fspath(initial) if not isinstance(initial, Results) else "results"
        ) + f" at t = {last:.9g} s"
    if isinstance(t_end, bool) or not isinstance(t_end, int | float | np.integer | np.floating):
        raise InputError(f"simulate: t_end must be a number, got {t_end!r}")
    t_end = float(t_end)
    if resume is not None and np.isfinite(t_end) and t_end <= t0:
        raise InputError(
            f"simulate: the initial results already reach t = {t0:.9g} s; t_end = {t_end!r} "
            "must be later to resume"
        )
    if not np.isfinite(t_end) or t_end <= t0:
        raise InputError(f"simulate: t_end must be finite and > t0 = {t0}, got {t_end!r}")
    t_out = _output_times(opts, t0, t_end)

    t_build = time.perf_counter()
    system = System(model)
    for which, what in (
        (
            system.massless,
            "coordinates without inertia ({names}, ...: lumped-mass rotations kept as "
            "coordinates) is not supported (its velocity projection needs an inertial "
            "metric); use formulation='ggl' or mass='consistent'",
        ),
        (
            system.quasi_static,
            "quasi-static modes ({names}, ...: FlexibleBody quasi_static_above) is not "
            "supported: their velocities are algebraic, and index 3 error-tests no velocity; "
            "use formulation='ggl'",
        ),
    ):
        if which.size and formulation == "index3":
            names = ", ".join(system.layout.coord_names[i] for i in which[:3])
            raise InputError("simulate: formulation='index3' with " + what.format(names=names))
    if resume is None:
        q0, v0 = model.initial_coordinates()
        q, v, a, lam = consistent_state(system, t0, q0, v0, elastic=initial)
    else:  # the elastic coordinates as they are; the rest made consistent again
        _check_resumable(resume, system)
        q0, v0 = resume.q[-1], resume.v[-1]
        q, v, a, lam = consistent_state(system, t0, q0, v0, elastic="undeformed")
    L = system.layout
    N = L.size(formulation)
    where = _where_outputs_go(system, formulation, t_out.size, opts, save, resume, t0)
    if opts["linsolver"] == "auto":
        opts["linsolver"] = _auto_linsolver(system, formulation, N)
    elif opts["linsolver"] == "sparse" and N > AUTO_SPARSE_MAX:
        log.warning(
            "simulate: linsolver='sparse' with %d DAE variables: SuperLU_MT may run out of "
            "its preallocated memory and end the process (measured above %d)",
            N,
            AUTO_SPARSE_MAX,
        )
    y0 = np.zeros(N)
    yp0 = np.zeros(N)
    y0[L.q()], y0[L.v()], y0[L.lam()] = q, v, lam
    yp0[L.q()], yp0[L.v()] = v, a
    if atol is not None:
        atol = np.asarray(check_finite("simulate", "atol", atol), float).reshape(-1)
        if atol.size not in (1, N) or np.any(atol <= 0):
            raise InputError(
                f"simulate: atol must be positive, a scalar or one per DAE variable ({N}), "
                f"got {atol.size} values"
            )
        atol = np.broadcast_to(atol, (N,)).copy()
    else:
        atol = tolerances(system, q, v, rtol, formulation, opts["elastic_atol"])

    counts = {"res": 0, "jac": 0, "steps": 0, "t_last": np.nan, "h_last": np.nan}
    nnz = N * N
    residual = system.residual_function(formulation, backend)
    # the analytic Jacobian: CSC data on the model's pattern for the sparse solver (no
    # N x N array), its kinematic rows scaled for SuperLU_MT's pivots (and so IDA's
    # residual: System.kinematic_scale); dense otherwise
    ida_residual, jac_fn = residual, system.jacobian_function
    if opts["linsolver"] == "sparse":
        scale = system.kinematic_scale()
        ida_residual = system.residual_function(formulation, backend, kinematic_scale=scale)
        jac_fn = system.sparse_jacobian_function(formulation, backend, kinematic_scale=scale)
    else:
        jac_fn = jac_fn(formulation, backend)
    watch = _Watch(system, t_out, divergence_bound, progress)

    def res(t, y, yp, out):
        # IDA calls the residual at t_n + h in every Newton iteration of a step
        # attempt and never elsewhere (the Jacobian is analytic, outputs are
        # interpolated): a new t is a new attempt. sksundae exposes no nst.
        counts["res"] += 1
        if t != counts["t_last"]:
            counts["steps"] += 1
            if t > counts["t_last"]:  # not a retry: the attempt before was accepted
                counts["h_last"] = t - counts["t_last"]
                if watch.progress is not None:
                    watch.passed(counts["t_last"])
            counts["t_last"] = t
            # the bound, once per step attempt (its first Newton iterate, the predictor)
            if watch.armed:
                watch.beyond(y)
            if watch.signal is not None and not watch.stopping:
                watch.request_stop(t)  # a signal: IDA stops once it reaches t
            if watch.pausing and (t >= watch.pause_t or time.perf_counter() >= watch.pause_at):
                watch.request_pause(t)  # a flush is due: IDA.solve returns at t
        if watch.stop:
            out.fill(np.nan)  # IDA fails: its Newton iteration cannot converge
            return
        try:
            ida_residual(t, y, yp, out)
        except Exception as exc:  # noqa: BLE001 - kept, reported as CALLBACK_ERROR
            watch.fail(exc)
            out.fill(np.nan)

    def jac_dense(t, y, yp, r, cj, JJ) -> bool:
        """The analytic Jacobian into the dense JJ; False once a callback has failed."""
        counts["jac"] += 1
        if watch.stop:
            return False
        try:
            jac_fn(t, y, yp, r, cj, JJ)
        except Exception as exc:  # noqa: BLE001 - kept, reported as CALLBACK_ERROR
            watch.fail(exc)
            return False
        return True

    def jac(t, y, yp, r, cj, JJ):
        jac_dense(t, y, yp, r, cj, JJ)

    pattern = None
    if opts["linsolver"] == "sparse" or jacobian == "dq":
        pattern = sparsity_pattern(system, formulation)
        nnz = pattern.nnz
    with warnings.catch_warnings():
        # sksundae warns that its DQ routine yields to jacfn when both a
        # sparsity pattern (for the sparse solver) and jacfn are given: intended.
        warnings.filterwarnings("ignore", "Custom sparse Jacobian", UserWarning)
        ida = _make_ida(sun, res, jac, pattern, atol, system, N, opts)
    # one call before the clock starts: compiles the numba residual on first use
    # (cached on disk afterwards) and raises model errors before any integration
    residual(t0, y0, yp0, np.empty(N))
    build_time = time.perf_counter() - t_build
    run = _Run(
        system, formulation, t_out, y0, yp0, opts, counts, residual, nnz, build_time, watch, **where
    )
    return _integrate(ida, run)


def _where_outputs_go(system, formulation, T, opts, save, resume, t0) -> dict:
    """How the run collects its outputs (``_Run``'s ``stepping``, ``hold``, ``sink``),
    from the estimate of their memory (``outputs.estimate``) against ``memory_limit``;
    checks the free space for ``save`` (OutputError) and refuses outputs that would
    not fit in memory without one (InputError)."""
    est = outputs.estimate(system, formulation, T)
    limit = opts["memory_limit"]
    if limit is None:
        avail = outputs.available_memory()
        limit = None if avail is None else outputs.MEMORY_FRACTION * avail
    streaming = save is not None or opts["on_flush"] is not None
    hold = True
    if limit is not None and est["results"] > limit:
        if not streaming:
            raise InputError(
                f"simulate: the outputs of this run would take about "
                f"{outputs.size_text(est['results'])} of memory ({T} output times x "
                f"{outputs.row_floats(system, formulation)} numbers), more than the "
                f"{outputs.size_text(limit)} it may use (memory_limit, default "
                f"{outputs.MEMORY_FRACTION:g} x the memory available); output less often (a "
                "larger dt_out, or fewer t_out), or give save=path to stream them to a results "
                "file instead of holding them (flexdae run --out does)"
            )
        hold = False
        log.warning(
            "simulate: outputs of about %s exceed %s of memory: streamed to %s, not held (the "
            "returned Results hold the last output time only)",
            outputs.size_text(est["results"]),
            outputs.size_text(limit),
            save or "on_flush",
        )
    stepping = (
        streaming
        or opts["trace"] is not None
        or (limit is not None and est["results"] + est["history"] > limit)
    )
    sink = None
    if save is not None:
        outputs.check_free_space(save, est["results"])
    if streaming:
        append = (
            resume is not None and save is not None and _holds_output(save, t0, system, formulation)
        )
        sink = outputs.Sink(save, opts["on_flush"], append=append, t0=t0)
    return {"stepping": stepping, "hold": hold, "sink": sink}


def _holds_output(path: str, t0: float, system: System, formulation: str) -> bool:
    """Whether the results file ``path`` is of this model and holds an output at t0 (to
    append to it); InputError if it is, but in another formulation."""
    if not os.path.exists(path):
        return False
    try:
        info = peek(path)
    except FlexdaeError:
        return False
    if tuple(info["coord_names"]) != tuple(system.layout.coord_names) or not np.any(
        info["t"] == t0
    ):
        return False
    if info["formulation"] != formulation:
        raise InputError(
            f"simulate: save = {path!r} holds this run up to t = {t0:.9g} s in formulation "
            f"{info['formulation']!r}, not {formulation!r}: resume with the same formulation, or "
            "save to another file"
        )
    return True


OPTIONS = tuple(simulate.__kwdefaults__)  # simulate's keyword-only options, in order


class _Watch:
    """The divergence bound and the progress callback, checked from the residual.

    ``beyond(y)``: whether some flexible body's largest nodal translation
    exceeds ``bound`` x its length, as one matrix product: W maps the elastic
    coordinates of all flexible bodies to their nodal translations divided
    by the body's length (block diagonal, rows x and y of Psi). Once it has
    been (``tripped``) or a callback has failed (``error``), ``stop`` is set
    and the residual is NaN.
    """

    def __init__(self, system, t_out, bound, progress):
        L = system.layout
        flex = [b for b in system.model.bodies if b.n_elastic]
        self.lengths = [b.modes.length for b in flex]
        # an exact beam may deflect as far as its length allows: only a runaway state
        # (beyond EXACT_BOUND lengths, or not finite) stops it
        self.limits = [
            max(bound, EXACT_BOUND) if getattr(b, "beam_theory", "") == "exact" else bound
            for b in flex
        ]
        blocks = [b.modes.translations * (bound / lim) for b, lim in zip(flex, self.limits)]
        slices = [L.elastic_coordinates(b.name) for b in flex]
        self.rows = np.cumsum([0] + [B.shape[0] for B in blocks])  # body k: rows[k]:rows[k+1]
        if any(sp.issparse(B) for B in blocks):  # a sparse "Nodal" mesh set: W sparse too
            self.W = sp.csr_array(sp.block_diag([B / Lb for B, Lb in zip(blocks, self.lengths)]))
        else:
            self.W = np.zeros((self.rows[-1], sum(B.shape[1] for B in blocks)))
            col = 0
            for k, (B, Lb) in enumerate(zip(blocks, self.lengths)):
                self.W[self.rows[k] : self.rows[k + 1], col : col + B.shape[1]] = B / Lb
                col += B.shape[1]
            if self.W.size > 100_000 and np.count_nonzero(self.W) < 0.05 * self.W.size:
                self.W = sp.csr_array(self.W)  # a "Nodal" mesh set's: one node per column
        # the elastic coordinates in y: a slice for one body (no copy), else indices
        idx = np.concatenate([np.arange(s.start, s.stop) for s in slices]) if flex else []
        self.cols = slices[0] if len(flex) == 1 else np.asarray(idx, dtype=int)
        self.wmax = _column_max(self.W)  # for the cheap bound in beyond
        self.flex = bool(flex)
        self.armed = self.flex  # the residual checks the bound (off while stepping by outputs)
        self.t_out, self.bound, self.progress = t_out, bound, progress
        self.k_reported = 0  # index of the last output time passed to progress
        self.error = None  # the first exception raised in a callback
        self.tripped = False  # a tried state was beyond the bound
        self.stop = False  # the residual is NaN from now on
        self.signal = None  # the signal that asked the run to stop (interrupts)
        self.stopping = False  # IDA was told to stop for it
        self.native = None  # IDA's memory (ida_native) of the current initialization
        # a pause of IDA.solve for a flush (_step_outputs): at the first step attempt
        # past time pause_t or wall-clock time pause_at
        self.pausing, self.paused = False, False
        self.pause_t = self.pause_at = np.inf

    def request_pause(self, t: float) -> None:
        """From the residual: IDA.solve returns once IDA reaches t (its stop time)."""
        self.pausing = False
        try:
            self.native.set_stop_time(t)
            self.paused = True
        except (AttributeError, ValueError, OSError):  # no pause: IDA.solve goes on to t_end
            pass

    def on_signal(self, signum: int) -> None:
        """The first SIGINT or SIGTERM (``interrupts.Interrupts.listeners``)."""
        self.signal = signum

    def request_stop(self, t: float) -> None:
        """From the residual, at a new step attempt to time t after a signal: IDA stops
        when it reaches t (its stop time, ``ida_native``), so the outputs before it come
        back as from any early end; without ida_native the residual turns NaN and IDA
        stops at its last step."""
        self.stopping = True
        if self.native is not None:
            try:
                self.native.set_stop_time(t)
                return
            except (ValueError, OSError):
                pass
        self.stop = True

    def fail(self, exc: BaseException) -> None:
        if self.error is None:
            self.error = exc
        self.stop = True

    def beyond(self, y) -> bool:
        """Whether a deflection in state y exceeds the bound (or is not finite).

        First the cheap upper bound sum_j max_i |W_ij| |q_j| >= max |W q| (one
        product; the exact check, which cost ~16 us per step on the 4-element
        Nodal rod, only where that bound is reached)."""
        if self.wmax @ np.abs(y[self.cols]) <= self.bound:
            return self.tripped
        if self.exceeds(y):
            self.tripped = self.stop = True
        return self.tripped

    def exceeds(self, y) -> bool:
        """The exact check: some |W q| above the bound, or not finite (no state change)."""
        return not np.abs(self.W @ y[self.cols]).max() <= self.bound

    def worst_deflection(self, y) -> tuple[float, float, float]:
        """The largest nodal translation [m] of the body nearest its bound, its length
        and its bound (in lengths)."""
        u = np.abs(self.W @ y[self.cols])
        k = int(np.argmax([u[a:b].max() for a, b in zip(self.rows[:-1], self.rows[1:])]))
        scale = self.lengths[k] * self.limits[k] / self.bound
        worst = float(u[self.rows[k] : self.rows[k + 1]].max() * scale)
        return worst, self.lengths[k], self.limits[k]

    def passed(self, t) -> None:
        """Call progress with the latest output time <= t, if it is a new one."""
        k = int(np.searchsorted(self.t_out, t, side="right")) - 1
        if k > self.k_reported:
            self.k_reported = k
            try:
                self.progress(float(self.t_out[k]))
            except Exception as exc:  # noqa: BLE001 - kept, reported as CALLBACK_ERROR
                self.fail(exc)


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
    watch: _Watch
    stepping: bool = False  # one IDA.step per output time (outputs.Outputs), not IDA.solve
    hold: bool = True  # keep every output in the returned Results
    sink: outputs.Sink | None = None  # the results file and on_flush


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
        algebraic_idx=_algebraic(system, N),
    )


def _algebraic(system, N) -> list[int]:
    """Indices of the algebraic DAE variables: the massless coordinates and their
    velocities (``equations.massless_rows``), the multipliers."""
    ml, qs = system.massless, system.quasi_static
    return sorted(
        int(i) for i in (*ml, *(system.nq + ml), *(system.nq + qs), *range(2 * system.nq, N))
    )


@dataclass(frozen=True)
class _Solution:
    """IDA's outputs: rows at t_out[0..k], and the time reached if it stopped early;
    ``counters``: IDA's own statistics (``ida_native.Native.counters``), or None."""

    t: np.ndarray
    y: np.ndarray
    yp: np.ndarray
    status: int
    success: bool
    message: str
    njev: int
    counters: dict | None = None


def _tune(ida, t0: float, y0, yp0, watch: _Watch | None = None):
    """Initialize IDA at (t0, y0, yp0) and set its step controller (module docstring,
    "Step controller"); returns its ``ida_native.Native`` or None (also ``watch.native``)."""
    ida.init_step(float(t0), y0, yp0)
    ida_native.set_superlumt_ordering(ida)  # (linsolver "sparse" only: docs/mesh/sparse.md)
    native = ida_native.attach(ida)
    if native is not None and len(y0) <= CONTROLLER_MAX_SIZE:
        native.set_step_growth(STEP_GROWTH)
        native.set_jacobian_refresh(JACOBIAN_REFRESH)
    if watch is not None:
        watch.native = native
    return native


def _solve(ida, t_out, y0, yp0, watch: _Watch | None = None) -> _Solution:
    """All output times in one scikit-sundae call (IDA.solve, normal mode, tstop t_end).

    IDA.solve with two times returns IDA's internal steps instead, so a grid
    of two (t0, t_end) is one IDA.step to t_end. The controller settings of
    ``_tune`` outlive the IDAReInit that IDA.solve starts with.
    """
    native = _tune(ida, t_out[0], y0, yp0, watch)
    if t_out.size > 2:
        r = ida.solve(t_out, y0, yp0)
        t, y, yp = r.t, r.y, r.yp
    else:
        r = ida.step(float(t_out[1]), "normal", None)
        t, y, yp = np.array([t_out[0], r.t]), np.vstack([y0, r.y]), np.vstack([yp0, r.yp])
    counters = native.counters() if native is not None else None
    return _Solution(t, y, yp, r.status, r.success, r.message, r.njev, counters)


def _by_outputs(ida, sol: _Solution, t_out, watch: _Watch) -> tuple[_Solution, bool]:
    """After the bound tripped in the residual: IDA restarted at its last step, output by output.

    ``sol``'s last row is IDA's state at its last accepted step t_n (where
    it failed). From there, one ``IDA.step`` per output time with the bound
    checked at each output, until the first output past it (returns True),
    a failure, or t_end (the tried state was an overshoot: returns False).
    """
    n = int(np.searchsorted(t_out, sol.t[-1], side="right"))  # outputs <= t_n are in sol
    if n >= t_out.size:
        return sol, False
    t, y, yp = [sol.t[:n]], [sol.y[:n]], [sol.yp[:n]]
    watch.armed, watch.tripped, watch.stop = False, False, False
    native = _tune(ida, sol.t[-1], sol.y[-1], sol.yp[-1], watch)
    r, diverged = sol, False
    for k in range(n, t_out.size):
        r = ida.step(float(t_out[k]), "normal", None)
        if not r.success or watch.stop or r.t != t_out[k]:
            break
        t.append([r.t]), y.append(r.y[None]), yp.append(r.yp[None])
        if watch.exceeds(r.y):
            diverged = True
            break
        if watch.progress is not None:
            watch.passed(r.t)
        if watch.signal is not None:
            break
    if not r.success or watch.stop or r.t != t_out[k]:  # where it stopped, as IDA.solve gives it
        t.append([r.t]), y.append(r.y[None]), yp.append(r.yp[None])
    out = _Solution(
        np.concatenate(t),
        np.vstack(y),
        np.vstack(yp),
        r.status,
        bool(r.success),
        r.message,
        int(r.njev),
        _add_counters(sol.counters, native.counters() if native is not None else None),
    )
    return out, diverged


def _add_counters(first: dict | None, then: dict | None) -> dict | None:
    """IDA's statistics over a run restarted once: the counts add, the order is the last."""
    if first is None or then is None:
        return None
    out = {k: (v or 0) + (then[k] or 0) for k, v in first.items()}
    out["last_order"] = then["last_order"]
    return out


RTOL_FLOOR = 1e-11  # below it the equations' round-off meets the tolerance (simulate warns)
_HINTS = {
    Status.SOLVER_FAILURE: "try a tighter rtol, a smaller max_step, or check the model near "
    "this time for a singular configuration (a dead centre or a toggle position)",
    Status.CALLBACK_ERROR: "an exception was raised while evaluating the model, in a callback or "
    "while writing the outputs",
    Status.DIVERGED: "the elastic coordinates grew without bound: the linear model may be "
    "unstable here (spin rate above the first bending frequency?); try "
    "geometric stiffening or a stiffer body",
}


def _hint(status: Status, formulation: str, rtol: float) -> str:
    """What to try after a run stopped with ``status``, from what the run was: a
    solver failure at an rtol near round-off asks for a looser one, one in index 3
    for GGL first."""
    if status is not Status.SOLVER_FAILURE:
        return _HINTS[status]
    if rtol < 1e-10:
        return (
            f"rtol = {rtol:g} is near the round-off of the equations (a few 1e-16 times the "
            "conditioning of the index-1 system): loosen it to 1e-10 or more"
            + ("" if formulation == "ggl" else ", or use formulation='ggl'")
        )
    if formulation == "index3":
        return (
            "use formulation='ggl' (index 3 error-tests the positions only), or " + _HINTS[status]
        )
    return _HINTS[status]


def _velocity_drift(parts: dict) -> float | None:
    """max over the outputs of |Phi_q v + Phi_t| of the integrated velocities, divided by
    the largest velocity of the run (None without outputs or motion)."""
    drift, v = parts["drift"]["velocity"], parts["v"]
    scale = float(np.abs(v).max(initial=0.0)) if v.size else 0.0
    if drift.size == 0 or not scale > 0:
        return None
    return float(np.max(drift)) / scale


# options not kept in Results
_PRIVATE = ("progress", "atol", "t_out", "throw", "on_flush", "trace")


@dataclass(frozen=True)
class _End:
    """How the integration ended: ``rows`` output times integrated, the time IDA
    reached and its state there, IDA's message and counters."""

    rows: int
    t_reached: float
    success: bool
    message: str
    njev: int
    counters: dict | None
    diverged: bool
    y: np.ndarray
    yp: np.ndarray


def _counters(native) -> dict | None:
    return native.counters() if native is not None else None


def _step_outputs(ida, run: _Run, out: outputs.Outputs) -> _End:
    """The outputs handed to ``out`` (which flushes them as it goes) until t_end, a
    failure, the divergence bound or a signal.

    First one ``IDA.solve`` call, which the residual pauses (IDA's stop time at the
    step attempt under way) when a flush is due: ``out``'s interval of wall time or
    its buffer of output times; then, from where it paused, one ``IDA.step`` per
    output time (normal mode, stop time t_end), IDA going on as it was
    (``ida_native.continue_after_solve``: no re-initialization). Either way IDA
    takes the steps of one ``IDA.solve`` call over the whole grid, and gives the
    same states; a run shorter than the interval costs nothing more. Without
    ``ida_native``, ``IDA.step`` from the start. After the bound tripped in the
    residual IDA is restarted at its last step and the bound checked at each
    output, as ``_by_outputs`` does."""
    t_out, watch = run.t_out, run.watch
    T, t_end = t_out.size, float(t_out[-1])
    native = _tune(ida, t_out[0], run.y0, run.yp0, watch)
    before = None  # IDA's counters of the initializations before the current one
    njev = 0
    t_reached, y, yp = float(t_out[0]), run.y0, run.yp0
    success, message, diverged = True, "reached t_end", False
    r = None
    times, step, add = t_out.tolist(), ida.step, out.add  # ~1 us less per output
    check, report = False, watch.progress is not None
    add(t_reached, run.y0)  # flushed at once: the file exists from the start
    k, go_on = 1, True
    trace = run.opts["trace"]
    if trace is not None:
        if native is None:
            raise InputError(
                "simulate: trace needs IDA's memory (ida_native), which did not check out"
            )
        step = functools.partial(_traced_step, ida, native, trace, watch, [0, t_reached])
    elif T > 2 and native is not None and native.can_continue:
        k, sol = _solve_until_flush(ida, run, out)
        native = watch.native
        t_reached, y, yp = float(sol.t[-1]), sol.y[-1], sol.yp[-1]
        njev += int(sol.njev)
        if watch.paused and sol.success and k < T and watch.signal is None:
            watch.paused = False
            if not native.continue_after_solve():  # (not expected: IDA restarts there)
                native = _tune(ida, t_reached, y, yp, watch)
        elif not sol.success and watch.armed and watch.tripped and watch.error is None:
            before = _counters(native)
            watch.armed, watch.tripped, watch.stop = False, False, False
            check = watch.flex  # the bound at each output from here
            native = _tune(ida, t_reached, y, yp, watch)
        else:  # the end: t_end, a failure or a signal
            success, message, go_on = bool(sol.success), sol.message, False
    while go_on and k < T and watch.signal is None and out.error is None:
        tk = times[k]
        r = step(tk, "normal", t_end)
        if r.success and r.t == tk and not watch.stop:
            add(tk, r.y)
            k += 1
            if check and watch.exceeds(r.y):
                diverged = True  # the first output past the bound, kept
                break
            if report:
                watch.passed(tk)
            continue
        if not r.success and watch.armed and watch.tripped and watch.error is None:
            before, njev = _add_counters(before, _counters(native)), njev + int(r.njev)
            watch.armed, watch.tripped, watch.stop = False, False, False
            check = watch.flex  # the bound at each output from here
            native = _tune(ida, r.t, r.y, r.yp, watch)
            continue
        success, message = bool(r.success), r.message
        break
    if r is not None:
        t_reached, y, yp = float(r.t), r.y, r.yp
        njev += int(r.njev)
    if out.error is not None:  # writing the outputs failed (outputs.Sink): stop there
        watch.fail(out.error)
    counters = _counters(native) if before is None else _add_counters(before, _counters(native))
    return _End(out.rows, t_reached, success, message, njev, counters, diverged, y, yp)


def _traced_step(ida, native, trace, watch: _Watch, last: list, tk, method, t_end):
    """``IDA.step(tk, method, t_end)`` one internal step at a time, calling
    ``trace`` with each accepted step (simulate's option ``trace``); ``last``: IDA's
    failures counted and the time of the step traced before (IDA's one-step mode
    first returns its latest step again when an output time has been
    interpolated since)."""
    while last[1] < tk:
        r = ida.step(tk, "onestep", t_end)
        if not r.success or watch.stop:
            return r
        if r.t <= last[1]:
            continue
        last[1] = float(r.t)
        h, ele, ewt = native.local_errors(r.y.size)
        c = native.counters()
        fails = (c["error_test_failures"] or 0) + (c["convergence_failures"] or 0)
        trace(AcceptedStep(float(r.t), h, c["last_order"], r.y.copy(), ele, ewt, fails - last[0]))
        last[0] = fails
    return ida.step(tk, method, t_end)  # interpolated at tk


def _solve_until_flush(ida, run: _Run, out: outputs.Outputs) -> tuple[int, _Solution]:
    """``IDA.solve`` over the grid until the first flush is due (``_step_outputs``);
    its outputs handed to ``out``. Returns the output times integrated and IDA's
    rows (the last one where it stopped)."""
    t_out, watch = run.t_out, run.watch
    T = t_out.size
    if out.size < T - 1:  # the buffer of output times
        watch.pause_t = float(t_out[out.size])
    if out.sink is not None:
        watch.pause_at = time.perf_counter() + out.interval
    watch.pausing = np.isfinite(watch.pause_t) or np.isfinite(watch.pause_at)
    try:
        sol = _solve(ida, t_out, run.y0, run.yp0, watch)
    finally:
        watch.pausing = False
    n = min(int(np.searchsorted(t_out, sol.t[-1], side="right")), T)
    while n > 0 and sol.t[n - 1] != t_out[n - 1]:
        n -= 1  # the last row fell on no output time (a stop time, a failure)
    out.extend(sol.t[1:n], sol.y[1:n])
    return n, sol


def _solve_outputs(ida, run: _Run) -> tuple[_End, np.ndarray, np.ndarray]:
    """All outputs from one ``IDA.solve`` call (``_solve``; ``_by_outputs`` after a trip
    of the bound); returns how it ended and the output times and states integrated."""
    t_out, watch = run.t_out, run.watch
    T = t_out.size
    sol = _solve(ida, t_out, run.y0, run.yp0, watch)
    diverged = False
    if watch.tripped and watch.error is None:
        sol, diverged = _by_outputs(ida, sol, t_out, watch)
    # sol holds t_out[0..k] and, if IDA stopped early, one more row at the
    # time it reached (its last step t_n, or the stop time of a signal)
    n_out = min(int(np.searchsorted(t_out, sol.t[-1], side="right")), T)
    while n_out > 0 and sol.t[n_out - 1] != t_out[n_out - 1]:
        n_out -= 1  # the extra row fell on no output time
    end = _End(
        n_out,
        float(sol.t[-1]),
        bool(sol.success),
        sol.message,
        int(sol.njev),
        sol.counters,
        diverged,
        sol.y[-1],
        sol.yp[-1],
    )
    return end, sol.t[:n_out].copy(), sol.y[:n_out]


def _integrate(ida, run: _Run) -> Results:
    """Integrate, with SIGINT and SIGTERM as a request to stop (``interrupts``)."""
    watch, sink = run.watch, run.sink
    with interrupts.catch_interrupts() as intr:
        intr.listeners.append(watch.on_signal)
        if intr.signum is not None:  # an outer block saw one already
            watch.on_signal(intr.signum)
        try:
            results, error = _run_and_collect(ida, run)
            if sink is not None and sink.error is None:
                with intr.critical():
                    sink.finish(results)
        finally:
            intr.listeners.remove(watch.on_signal)
            if sink is not None:
                sink.close()
        if results.status is Status.INTERRUPTED:
            intr.consumed = True
    if error is not None:
        if run.opts["throw"]:
            raise error
        log.info("%s", error)  # throw=False: the caller tests results.status
    return results


def _run_and_collect(ida, run: _Run) -> tuple[Results, Exception | None]:
    system, formulation, opts, counts = run.system, run.formulation, run.opts, run.counts
    t_out, y0, watch = run.t_out, run.y0, run.watch
    N = y0.size
    T = t_out.size
    public = {k: v for k, v in opts.items() if k not in _PRIVATE}

    wall0 = time.perf_counter()
    if run.stepping:
        out = outputs.Outputs(
            lambda t, Y: _postprocess(system, formulation, t, Y),
            lambda parts: outputs.in_progress(formulation, public, parts),
            T,
            N,
            hold=run.hold,
            sink=run.sink,
            interval=opts["flush_interval"],
            every=opts["flush_outputs"],
        )
        end = _step_outputs(ida, run, out)
        if watch.progress is not None and watch.error is None and end.success:
            watch.passed(end.t_reached)
        parts = out.fields()  # the last rows flushed too
        if out.error is not None and watch.error is None:
            watch.fail(out.error)
        wall = time.perf_counter() - wall0 - out.post_time - out.flush_time
        post_time, flushes = out.post_time, run.sink.flushes if run.sink else 0
        flush_time = out.flush_time
    else:
        end, t_res, Y = _solve_outputs(ida, run)
        if watch.progress is not None and watch.error is None and end.success:
            watch.passed(end.t_reached)  # the end: the last step's outputs
        wall = time.perf_counter() - wall0
        t_post = time.perf_counter()
        parts = _postprocess(system, formulation, t_res, Y)
        post_time, flushes, flush_time = time.perf_counter() - t_post, 0, 0.0

    n_out = end.rows
    t_last = float(t_out[n_out - 1]) if n_out else float(t_out[0])
    status, why, t_fail = Status.REACHED_T_END, "reached t_end", end.t_reached
    if watch.error is not None:
        exc = watch.error
        status, why = Status.CALLBACK_ERROR, f"{type(exc).__name__}: {exc}"
        t_fail = t_last
    elif end.diverged:  # the last row: the first output past the bound
        status = Status.DIVERGED
        t_fail = t_last
        defl, Lb, limit = watch.worst_deflection(end.y)
        why = f"elastic deflection {defl:.3e} m exceeds {limit:g} x body length {Lb:g} m"
    elif watch.signal is not None and n_out < T:
        status, t_fail = Status.INTERRUPTED, t_last
        name = interrupts.signal.Signals(watch.signal).name
        why = f"interrupted by {name} at t = {end.t_reached:.6g} s"
    elif not end.success or n_out < T:
        status, why = Status.SOLVER_FAILURE, end.message

    stats = {
        "jacobian": opts["jacobian"],
        "linsolver": opts["linsolver"],
        "jacobian_nonzeros": run.jacobian_nonzeros,
        "steps": counts["steps"],
        "residual_calls": counts["res"],
        "jacobian_calls": counts["jac"] if opts["jacobian"] == "analytic" else end.njev,
        "wall_time": wall,
        "build_time": run.build_time,
        "post_time": post_time,
        "n_states": N,
        "nq": system.nq,
        "nc": system.nc,
        "last_step": float(counts["h_last"]),
        "mean_step": (t_last - float(t_out[0])) / max(counts["steps"], 1) if n_out else np.nan,
        "stiffest_frequency": stiffest_frequency(system.model),
        # per flexible body with quasi-static modes: how many of its coordinates
        "quasi_static_modes": {
            b.name: int(np.count_nonzero(b.quasi_static))
            for b in system.model.bodies
            if np.any(getattr(b, "quasi_static", False))
        },
        "backend": system.backend_used.get(formulation, opts["backend"]),
        "output_loop": "IDA.step per output" if run.stepping else "one IDA.solve",
        "outputs_held": run.hold,
        "flushes": flushes,
        "flush_time": flush_time,
        "t_reached": t_last,
        # index 3: how far the integrated velocities miss Phi_q v + Phi_t = 0, relative
        # to the largest velocity (a-posteriori; IDA does not error-test them)
        "velocity_drift_relative": _velocity_drift(parts) if formulation == "index3" else None,
        # IDA's own statistics (None where ida_native could not reach them)
        **(end.counters or dict.fromkeys(ida_native.COUNTERS)),
    }
    results = Results(
        status=status, message=why, formulation=formulation, stats=stats, options=public, **parts
    )
    warning = index3_warning(stats, opts["rtol"])
    if warning:
        log.warning("simulate: %s", warning)
    if status is Status.REACHED_T_END:
        return results, None
    if status is Status.INTERRUPTED:
        name = interrupts.signal.Signals(watch.signal).name
        return results, RunInterrupted(
            f"simulate: interrupted by {name} at t = {end.t_reached:.6g} s (last output "
            f"{t_last:.6g} s of {float(t_out[-1]):.6g} s, {stats['steps']} steps); the partial "
            "results are in err.results; continue the run with simulate(model, t_end, "
            "initial=err.results)",
            results=results,
            t=t_last,
            signal=name,
        )
    worst = ""
    if status is Status.SOLVER_FAILURE:
        names = system.layout.state_names(formulation)
        res_out = np.zeros(N)
        try:
            run.residual(end.t_reached, end.y, end.yp, res_out)
            idx = np.argsort(-np.abs(res_out))[:3]
            worst = "; largest residuals: " + ", ".join(
                f"{names[i]} = {res_out[i]:.2e}" for i in idx
            )
        except Exception:  # noqa: BLE001 - diagnostics only
            worst = ""
    error = SolverError(
        f"IDA stopped at t = {t_fail:.6g} s (last output {t_last:.6g} s, last step "
        f"{stats['last_step']:.3e} s, {stats['steps']} steps): {why}{worst}. Hint: "
        f"{_hint(status, formulation, opts['rtol'])}. Partial results up to the last output "
        "are in err.results",
        results=results,
        t=t_fail,
    )
    return results, error


def sparsity_pattern(system: System, formulation: str):
    """CSC sparsity of dF/dy + cj dF/dy' (``System.sparse_pattern``: the entries the
    analytic Jacobian writes, and the diagonal), as a scipy csc_matrix of ones."""
    return system.sparse_pattern(formulation).matrix()


def _auto_linsolver(system: System, formulation: str, N: int) -> str:
    """linsolver "auto": SuperLU_MT on the sparse Jacobian above ``AUTO_SPARSE_SIZE``
    DAE variables when at most ``AUTO_SPARSE_DENSITY`` of its entries are nonzero (a
    mesh body in nodal coordinates), else LAPACK's dense LU above ``AUTO_LAPACK_SIZE``,
    SUNDIALS' own below."""
    if AUTO_SPARSE_SIZE < N <= AUTO_SPARSE_MAX and system.sparse_pattern(formulation).nnz <= (
        AUTO_SPARSE_DENSITY * N * N
    ):
        return "sparse"
    if N > AUTO_SPARSE_MAX:
        log.warning(
            "simulate: %d DAE variables, beyond the sparse solver's measured range "
            "(AUTO_SPARSE_MAX = %d): dense LU (O(N^3) per Jacobian); a modal set "
            "(e.g. CB16) keeps the model small",
            N,
            AUTO_SPARSE_MAX,
        )
    return "lapackdense" if N > AUTO_LAPACK_SIZE else "dense"
