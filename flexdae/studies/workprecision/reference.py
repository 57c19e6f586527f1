"""The reference the grid's runs are compared with: a file, or the case's converged run.

``Reference`` holds probe histories; ``read_reference`` reads them from a CSV
file; ``_reference_from_runs`` picks the tightest successful reference run of
``REFERENCE_RTOLS`` and measures its self-convergence against the runs a decade
looser.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexdae.errors import InputError, SolverError
from flexdae.studies.compare import errors
from flexdae.studies.grid import TOL_KEY
from flexdae.studies.io import read_probes_csv
from flexdae.studies.workprecision.points import _gather

REFERENCE_RTOLS = (1e-10, 1e-9, 1e-8)  # tried tightest first


@dataclass(frozen=True)
class Reference:
    """Probe histories that the grid's runs are compared with.

    Attributes
    ----------
    t : ndarray, shape (T,) [s], strictly increasing
    probes : dict[str, ndarray of shape (T,)]
    description : str
        Where it comes from (file, or run parameters and why converged).
    params : dict or None
        Case parameters of the reference run (None for a file).
    self_convergence : dict or None
        ``{probe: {"max_rel", "lp_max_rel", "rms_rel"}}``: the reference run
        against the same run one decade looser in rtol (``check_rtol``),
        relative to the reference's amplitude: the level below which the
        grid's errors are not resolved.
    ladder : dict or None
        ``{rtol: {probe: {...}}}``: the same for every looser reference run
        made (the decade looser one is ``self_convergence``).
    stats : dict or None
        Cost of the reference run.
    """

    t: np.ndarray
    probes: dict
    description: str
    params: dict | None = None
    check_rtol: float | None = None
    self_convergence: dict | None = None
    ladder: dict | None = None
    stats: dict | None = None

    def __post_init__(self):
        t = np.asarray(self.t, float)
        if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0):
            raise InputError(
                f"reference ({self.description}): t must be 1-D, strictly increasing with "
                f"at least 2 samples, got shape {t.shape}"
            )
        for k, v in self.probes.items():
            if np.shape(v) != t.shape:
                raise InputError(
                    f"reference ({self.description}): probe {k!r} has shape {np.shape(v)}, "
                    f"t has {t.shape}"
                )

    @property
    def rtol(self) -> float | None:
        return None if self.params is None else self.params.get(TOL_KEY)


def read_reference(path) -> Reference:
    """A reference from a CSV file with a header ``t,probe1,probe2,...``.

    Values are linearly interpolated onto each run's output times; the file
    must cover the compared window. ``probes.csv`` of ``flexdae run`` is such
    a file.
    """
    path = Path(path)
    t, cols = read_probes_csv(path, what="reference file")
    if not np.all(np.isfinite(t)) or not all(np.all(np.isfinite(v)) for v in cols.values()):
        raise InputError(f"reference file {str(path)!r} contains non-finite values")
    if np.any(np.diff(t) <= 0):
        raise InputError(f"reference file {str(path)!r}: column t must be strictly increasing")
    return Reference(t=t, probes=cols, description=f"file {path}")


def _covers(ref: Reference, t0: float, t1: float) -> bool:
    eps = 1e-9 * max(abs(ref.t[-1] - ref.t[0]), 1e-300)
    return ref.t[0] <= t0 + eps and ref.t[-1] >= t1 - eps


def _decade_looser(tol: float) -> float:
    return float(f"{tol * 10:.12g}")


def _reference_from_runs(
    records, ref_tasks, tols, note, name, case_file, run, cutoff_hz, win, progress, journal=None
) -> Reference:
    """The tightest successful reference run, with its self-convergence.

    ``tols`` are tried tightest first; the self-convergence run is one decade
    looser than the one that succeeded. Runs not yet made are made here (none
    when ``run`` is None: then only those in ``records`` count).
    """

    have = {key[1]: records[key] for key, _, _ in ref_tasks if key in records}
    template = ref_tasks[0][1]

    def get(tol):
        if tol not in have:
            if run is None:  # (an interrupted study: nothing more is run)
                return {"status": "not run", "message": "not run (interrupted)", "params": {}}
            task = (("ref", tol), {**template, TOL_KEY: tol}, 1)
            have[tol] = _gather([task], name, case_file, run, progress, journal=journal)[task[0]]
        return have[tol]

    messages = []
    for tol in tols:
        main = get(tol)
        if main["status"] == "ok":
            break
        messages.append(f"rtol {tol:g}: {main['message']}")
    else:  # (abort() normally raises this before the grid has run)
        raise _no_reference(name, tols, [have[t] for t in tols])
    check = get(_decade_looser(tol))
    params = main["params"]
    check_rtol = _decade_looser(tol)
    sc = None
    if check["status"] != "ok":
        messages.append(f"self-convergence run at rtol {check_rtol:g}: {check['message']}")
    ladder = {}
    for t_other, rec in sorted(have.items()):
        if t_other <= tol or rec["status"] != "ok":
            continue
        ladder[t_other] = {}
        for p, x in rec["probes"].items():
            if p in main["probes"]:
                e = errors(rec["t"], x, main["t"], main["probes"][p], win, cutoff_hz)
                ladder[t_other][p] = {k: e[k] for k in ("max_rel", "rms_rel", "lp_max_rel")}
    sc = ladder.get(check_rtol)
    desc = f"run of {name} at " + ", ".join(
        f"{k}={params[k]}" for k in (TOL_KEY, "formulation", "coords", "elements") if k in params
    )
    if note:
        desc += f"; {note}"
    if messages:
        desc += " (failed: " + "; ".join(messages) + ")"
    return Reference(
        t=main["t"],
        probes=main["probes"],
        description=desc,
        params=params,
        check_rtol=check_rtol,
        self_convergence=sc,
        ladder=ladder,
        stats=main["stats"],
    )


def _no_reference(name, tols, records) -> SolverError:
    why = "; ".join(
        f"rtol {t:g}: {r['message'].splitlines()[0][:300]}" for t, r in zip(tols, records)
    )
    return SolverError(
        f"work_precision: no reference run of {name} succeeded ({why}). Give reference "
        "parameters with a looser rtol or a coarser discretisation, or a reference file "
        "(--reference FILE); the grid was not run"
    )
