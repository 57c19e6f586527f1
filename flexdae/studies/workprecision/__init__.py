"""Work-precision study: error against cost over a grid of runs of one case.

``work_precision(case)`` runs a case (a module with ``PARAMETERS``, ``run`` and
``probes``, as ``flexdae run`` takes) over a grid of parameter values -- for
the slider-crank: formulation x coordinate set x rtol -- compares every
probe of every run with a reference, and returns a ``WorkPrecision``: one row
per run and probe with the errors (max and RMS, absolute and relative to the
reference's amplitude, raw and after a zero-phase low-pass filter), the cost
(IDA wall time, median of ``repeat`` repeats; build and post-processing
separately; steps, residual and Jacobian calls) and the constraint drift.
``WorkPrecision.write(out)`` writes ``workprecision.csv``, one log-log
error-vs-wall-time PNG per probe and ``workprecision.md`` (Pareto fronts,
the reference and its self-convergence, discretisation vs time-integration
error).

The reference is, by default, a run of the same scene at rtol 1e-10 (or the
tightest of 1e-10, 1e-9, 1e-8 that succeeds) on a finer discretisation
named by the case module's ``WORKPRECISION`` dict (``case_defaults``),
repeated one decade looser to show its own convergence; or a CSV file
with columns ``t`` and probe names (``probes.csv`` from ``flexdae run`` is
one), linearly interpolated onto each run's output times.

Error split: each configuration (a grid point without its rtol) is also
compared with its own tightest-tolerance run (the time-integration error),
and that run with the reference (the discretisation error).

Grid points run in-process (``jobs=1``), in local processes (``jobs=N``, or
any per-point ``timeout``) or on a Dask distributed cluster
(``scheduler=ADDRESS``; dask is imported only then), all through
``flexdae.studies.runner``: a point that raises is recorded as failed with
its message, one over its ``timeout`` as "timeout", one whose worker dies is
run once more and then recorded as failed; the records, and so the files,
are the same whoever ran them. Figures: ``flexdae.studies.plots``. Nothing
here prints; the CLI (``flexdae.cli.workprecision``) does.

Each concern has its own module of this package, and every public name is
also importable from here:

=============  =========================================================
``study``      ``work_precision``, ``case_defaults``: the entry point
``points``     running the grid's points (``_run_point``, warm-up)
``reference``  ``Reference``, ``read_reference``, the reference run
``results``    ``WorkPrecision``: rows of errors and costs, views, files
``report``     the markdown report (``workprecision.md``)
=============  =========================================================
"""

from flexdae.studies.compare import errors, lowpass, lowpass_edge  # noqa: F401 - benchmarks use errors
from flexdae.studies.grid import expand_grid
from flexdae.studies.workprecision.points import JOURNAL, _run_point  # noqa: F401 - benchmarks use _run_point
from flexdae.studies.workprecision.reference import REFERENCE_RTOLS, Reference, read_reference
from flexdae.studies.workprecision.results import WorkPrecision
from flexdae.studies.workprecision.study import case_defaults, work_precision

__all__ = [
    "REFERENCE_RTOLS",
    "Reference",
    "WorkPrecision",
    "case_defaults",
    "expand_grid",
    "lowpass",
    "lowpass_edge",
    "read_reference",
    "work_precision",
]
