"""Figures of the studies (matplotlib, imported when a figure is drawn).

A leaf module: nothing in flexdae imports it at import time, and its
functions import matplotlib (Agg) only when called.

* ``write_plots(wp, out)``: one log-log error-vs-IDA-wall-time PNG per probe
  of a ``WorkPrecision``;
* ``write_heatmap(st, path)``: the ``Stress`` heat map, drift and energy
  error per sweep (``None`` when matplotlib is missing).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from flexdae.studies.grid import family

__all__ = ["write_heatmap", "write_plots"]


def write_plots(wp, out) -> list[Path]:
    """One PNG per probe: max relative error vs IDA wall time, log-log.

    Three panels: against the reference (raw; low-passed) and against the
    configuration's own tightest run (time-integration error). One line per
    configuration (colour: the configuration without its formulation; solid:
    ggl, dashed: index3), points labelled by rtol; the dotted line is the
    reference's self-convergence level.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    out = Path(out)
    paths = []
    configs = list(dict.fromkeys(r["config"] for r in wp.runs))
    families = list(dict.fromkeys(family(r["point"]) for r in wp.runs))
    fam_of = {r["config"]: family(r["point"]) for r in wp.runs}
    form_of = {r["config"]: r["params"].get("formulation") for r in wp.runs}
    for p in wp.probes:
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), sharex=True)
        panels = (
            (axes[0], "max_rel", "vs reference"),
            (axes[1], "lp_max_rel", f"vs reference, low-passed {wp.cutoff_hz:g} Hz"),
            (axes[2], "ti_max_rel", "time integration: vs own tightest rtol"),
        )
        for ax, metric, title in panels:
            pts = wp.error(p, metric)
            for c in configs:
                sel = [
                    (run["stats"]["wall_time"], max(err, 1e-16), run["rtol"])
                    for run, err in pts
                    if run["config"] == c and math.isfinite(err)
                ]
                if not sel:
                    continue
                sel.sort(key=lambda s: -(s[2] if s[2] is not None else 0))
                x, y, tol = zip(*sel)
                color = f"C{families.index(fam_of[c]) % 10}"
                style = "--" if form_of[c] == "index3" else "-"
                ax.loglog(x, y, style, marker="o", ms=4, label=c, color=color)
                for xi, yi, ti in zip(x, y, tol):
                    if ti is not None:
                        ax.annotate(
                            f"{ti:.0e}",
                            (xi, yi),
                            textcoords="offset points",
                            xytext=(3, 3),
                            fontsize=6,
                            color=color,
                        )
            sc_metric = "max_rel" if metric == "ti_max_rel" else metric
            sc = (wp.reference.self_convergence or {}).get(p)
            if sc and math.isfinite(sc[sc_metric]) and sc[sc_metric] > 0:
                ax.axhline(sc[sc_metric], color="k", ls=":", lw=1, label="reference self-conv.")
            ax.set_title(f"{p}: {title}", fontsize=9)
            ax.set_xlabel("IDA wall time [s]")
            # few ticks: tick layout dominates the cost of these figures
            ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
            ax.yaxis.set_major_locator(LogLocator(base=10, numticks=8))
            for axis in (ax.xaxis, ax.yaxis):
                axis.set_minor_locator(NullLocator())
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel("max |error| / max |reference|")
        axes[2].legend(fontsize=7, loc="best")
        fig.subplots_adjust(left=0.05, right=0.99, bottom=0.12, top=0.92, wspace=0.18)
        path = out / f"wp_{p}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


_LETTER = {
    "solver-error": "S",
    "rejected": "R",
    "unbounded": "B",
    "unclean": "U",
    "timeout": "T",
    "crashed": "C",
}


def write_heatmap(st, path) -> Path | None:
    """Heat map: a row per (case, sweep), columns drift and energy error, cells
    formulation x sweep value with their log10; failed points grey, lettered."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    groups = {}
    for r in st.records:
        groups.setdefault((r["case"], r["sweep"]), []).append(r)
    if not groups:
        return None
    metrics = (
        ("drift_position_rel", "log10 max |Phi| / body length", -12, -2),
        ("energy_error", "log10 energy balance error", -10, 0),
    )
    fig, axes = plt.subplots(
        len(groups),
        2,
        figsize=(13, 1.25 * len(groups) + 1.6),
        squeeze=False,
        constrained_layout=True,
    )
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.85")
    images = [None, None]
    for g, ((case, sweep), recs) in enumerate(groups.items()):
        labels = list(dict.fromkeys(r["label"] for r in recs))
        forms = list(dict.fromkeys(r["formulation"] for r in recs))
        for m, (key, _title, lo, hi) in enumerate(metrics):
            ax = axes[g, m]
            Z = np.full((len(forms), len(labels)), np.nan)
            text = {}
            for r in recs:
                i, j = forms.index(r["formulation"]), labels.index(r["label"])
                v = r.get(key)
                ok = r["status"] == "ok" and isinstance(v, float) and math.isfinite(v) and v > 0
                if ok:
                    Z[i, j] = math.log10(v)
                    text[(i, j)] = (f"{Z[i, j]:.1f}", "normal")
                else:
                    text[(i, j)] = (_LETTER.get(r["status"], "-"), "bold")
            images[m] = ax.imshow(
                np.ma.masked_invalid(Z), cmap=cmap, vmin=lo, vmax=hi, aspect="auto"
            )
            for (i, j), (s, weight) in text.items():
                ax.text(j, i, s, ha="center", va="center", fontsize=7, weight=weight, color="k")
            ax.set_xticks(range(len(labels)), labels, fontsize=7)
            ax.set_yticks(range(len(forms)), forms, fontsize=7)
            ax.set_title(f"{case}: {sweep}", fontsize=8)
    for m, (_, title, _, _) in enumerate(metrics):
        fig.colorbar(
            images[m], ax=axes[:, m].tolist(), orientation="horizontal", shrink=0.8, label=title
        )
    fig.suptitle(
        "flexdae stress (grey: S solver error, R rejected, B unbounded, U unclean, T timeout, "
        "C crashed)",
        fontsize=9,
    )
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
