"""The markdown report of a work-precision study (``workprecision.md``).

The base parameters and grid, the reference and its self-convergence, the
Pareto fronts per probe, discretisation vs time-integration error, and the
table of runs with the points run twice and the failed ones. ``wp`` is a
``WorkPrecision`` (``results``, which calls this module: it is not imported
here).
"""

from __future__ import annotations

import math

from flexdae.studies.compare import lowpass_edge
from flexdae.studies.grid import TOL_KEY


def _decade(x: float) -> int:
    """The exponent of the smallest power of ten >= x."""
    return math.ceil(math.log10(max(x, 1e-300)) - 1e-12)


def _fmt(x, spec=".3g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, spec)


def _pair(row, raw, lp) -> str:
    return f"{_fmt(row[raw], '.2e')} ({_fmt(row[lp], '.2e')})"


def _report(wp) -> str:
    ref = wp.reference
    L = [f"# Work-precision study: {wp.case}", ""]
    base = ", ".join(f"{k}={v}" for k, v in wp.base_params.items() if k not in wp.grid_keys)
    L.append(f"- base parameters: {base}")
    axes = {k: list(dict.fromkeys(r["point"].get(k) for r in wp.runs)) for k in wp.grid_keys}
    L.append("- grid: " + "; ".join(f"{k} in {v}" for k, v in axes.items()))
    L.append(
        f"- {len(wp.runs)} runs ({len(wp.failed())} failed) by {wp.executor}, "
        f"{wp.elapsed:.1f} s in all; wall time = IDA integration only, median of {wp.repeat} "
        "repeat(s); build and post-processing are reported separately in the CSV"
    )
    hi = "end" if wp.window[1] is None else f"{wp.window[1]:g} s"
    L.append(
        f"- errors over t in [{wp.window[0]:g} s, {hi}]: max and RMS of run - reference, "
        "relative to max |reference| over that window; `lp`: after a zero-phase 4th-order "
        f"Butterworth low-pass at {wp.cutoff_hz:g} Hz (of the error and of the reference), "
        f"skipping {lowpass_edge(wp.cutoff_hz):g} s at both ends of the record (filter edges)"
    )
    dt = wp.base_params.get("dt_out")
    if dt:
        L.append(
            f"- output interval dt_out = {dt:g} s (Nyquist {0.5 / dt:g} Hz): content of a run "
            "above the Nyquist frequency aliases into the low-pass band"
        )
    for n in wp.notes:
        L.append(f"- {n}")
    L += ["", "## Reference", ""]
    if ref is None:
        L += [
            "Not finished: the study was interrupted before its reference run; the errors "
            "against it are missing (resume the study to get them).",
            "",
        ]
        return "\n".join(L + _runs_table(wp))
    L += [ref.description + ".", ""]
    if ref.stats:
        L.append(
            f"Reference cost: {_fmt(ref.stats.get('wall_time'), '.2f')} s IDA, "
            f"{_fmt(ref.stats.get('steps'), '.0f')} steps."
        )
        L.append("")
    if ref.ladder:
        tols = sorted(ref.ladder)
        L.append(
            "Self-convergence: the same run at looser tolerances against it, max relative "
            "error (low-passed in brackets). The reference's own time-integration error is "
            f"below the rtol {ref.check_rtol:g} column (that run's error); grid errors near "
            "those levels are not resolved:"
        )
        L += [
            "",
            "| probe | " + " | ".join(f"rtol {t:g}" for t in tols) + " |",
            "|---|" + "---|" * len(tols),
        ]
        for p in ref.ladder[tols[0]]:
            cells = [_pair(ref.ladder[t][p], "max_rel", "lp_max_rel") for t in tols]
            L.append(f"| {p} | " + " | ".join(cells) + " |")
        L.append("")
    elif ref.params is not None:
        L += ["Self-convergence: not known (the looser reference runs failed).", ""]
    elif ref.params is None:
        L += ["Self-convergence: not known (reference from a file).", ""]
    L += ["## Pareto fronts: the cheapest configuration reaching each error level", ""]
    for p in wp.probes:
        L += [f"### {p}", ""]
        L += [
            "| max rel error <= | raw: configuration | rtol | wall [s] | error "
            "| low-passed: configuration | rtol | wall [s] | error |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        errs = [e for m in ("max_rel", "lp_max_rel") for _, e in wp.error(p, m)]
        errs = [e for e in errs if math.isfinite(e)]
        top = _decade(max(errs)) if errs else None
        raw = {r["level"]: r for r in wp.pareto(p, "max_rel", top=top)}
        lp = {r["level"]: r for r in wp.pareto(p, "lp_max_rel", top=top)}
        for level in sorted(set(raw) | set(lp), reverse=True):
            cells = [f"1e{round(math.log10(level)):d}"]
            for front in (raw, lp):
                r = front.get(level)
                if r is None:
                    cells += ["-", "-", "-", "-"]
                else:
                    cells += [
                        r["config"],
                        _fmt(r[TOL_KEY], ".0e"),
                        _fmt(r["wall_time"], ".3f"),
                        _fmt(r["error"], ".2e"),
                    ]
            L.append("| " + " | ".join(cells) + " |")
        L.append("")
    L += [
        "## Discretisation vs time integration",
        "",
        "Discretisation: each configuration's tightest-tolerance run against the reference. "
        "Time integration: each run against its configuration's tightest run. "
        "Max relative errors (low-passed in brackets).",
        "",
    ]
    tols = sorted({r["rtol"] for r in wp.runs if r["rtol"] is not None}, reverse=True)
    configs = list(dict.fromkeys(r["config"] for r in wp.runs))
    rows = {(r["config"], r[TOL_KEY], r["probe"]): r for r in wp.rows}
    for p in wp.probes:
        L += [f"### {p}", ""]
        L.append(
            "| configuration | discretisation | "
            + " | ".join(f"rtol {_fmt(t, '.0e')}" for t in tols)
            + " |"
        )
        L.append("|---|---|" + "---|" * len(tols))
        for c in configs:
            cells = [c]
            any_row = next((r for (cc, _, pp), r in rows.items() if cc == c and pp == p), None)
            cells.append(_pair(any_row, "disc_max_rel", "disc_lp_max_rel") if any_row else "-")
            for t in tols:
                r = rows.get((c, t, p))
                if r is None:
                    cells.append("")
                elif r["status"] != "ok":
                    cells.append("failed")
                elif not math.isfinite(r["ti_max_rel"]):
                    cells.append("(tightest)")
                else:
                    cells.append(_pair(r, "ti_max_rel", "ti_lp_max_rel"))
            L.append("| " + " | ".join(cells) + " |")
        L.append("")
    L += _runs_table(wp)
    return "\n".join(L)


def _runs_table(wp) -> list[str]:
    """The report's table of runs, the points run twice and the failed points."""
    L = [
        "## Runs",
        "",
        "| configuration | rtol | status | wall [s] | build [s] | post [s] | steps | residuals "
        "| Jacobians | drift pos | drift vel |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for run in wp.runs:
        s = run["stats"]
        L.append(
            f"| {run['config']} | {_fmt(run['rtol'], '.0e')} | {run['status']} | "
            f"{_fmt(s.get('wall_time'), '.3f')} | {_fmt(s.get('build_time'), '.3f')} | "
            f"{_fmt(s.get('post_time'), '.3f')} | {_fmt(s.get('steps'), '.0f')} | "
            f"{_fmt(s.get('residual_calls'), '.0f')} | {_fmt(s.get('jacobian_calls'), '.0f')} | "
            f"{_fmt(s.get('drift_position'), '.1e')} | {_fmt(s.get('drift_velocity'), '.1e')} |"
        )
    L.append("")
    retried = [r for r in wp.runs if r["attempts"] > 1]
    if retried:
        L += ["## Points run twice (their worker died on the first attempt)", ""]
        for run in retried:
            L.append(f"- {run['config']} rtol {_fmt(run['rtol'], '.0e')}: {run['retry']}")
        L.append("")
    failed = wp.failed()
    if failed:
        L += ["## Failed points", ""]
        for run in failed:
            msg = run["message"].replace("\n", " ")
            L.append(f"- {run['config']} rtol {_fmt(run['rtol'], '.0e')}: {msg}")
        L.append("")
    if wp.executor not in ("in-process", "1 local process"):
        L += [
            "Timing note: points ran concurrently; runs sharing cores (or hyper-threads) time "
            "slower than alone. Compare costs from a `--jobs 1` run when they matter.",
            "",
        ]
    return L
