"""Time histories of probes from several runs, one subplot per probe (matplotlib).

Uses matplotlib's object interface with the Agg canvas (no pyplot, no global
backend change) and flexdae's figure style (``flexdae.studies.plots``), so it
works without a display and leaves the caller's matplotlib state alone.
Probe CSV files are those of ``flexdae run --out``: header
``t,<probe>,<probe>,...``, one row per output time
(``read_probes_csv`` is ``flexdae.studies.io.read_probes_csv``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexdae.errors import InputError
from flexdae.studies.io import read_probes_csv  # the one reader of probe files

from .checks import require

__all__ = ["draw_probes", "plot_probes", "read_probes_csv", "PROBE_UNITS"]

PROBE_UNITS = {
    "mid_y_local": "m",
    "reaction_x_local": "N",
    "reaction_y_local": "N",
    "slider_x": "m",
    "crank_torque": "N m",
}


def draw_probes(
    runs: dict,
    probes: list,
    title: str | None = None,
    *,
    units: dict | None = None,
):
    """The figure of ``plot_probes`` (a matplotlib Figure on the Agg canvas).

    One subplot per probe, one line per run: colours from flexdae's
    colour-blind-safe palette, and a line style per run as well (solid,
    dashed, dotted, dash-dot) so that overlapping histories stay apart.
    """
    if not runs:
        raise InputError("plot_probes: no runs given")
    probes = [probes] if isinstance(probes, str) else list(probes)
    if not probes:
        raise InputError("plot_probes: give at least one probe")
    for label, (t, values) in runs.items():
        missing = [p for p in probes if p not in values]
        if missing:
            raise InputError(
                f"run {label!r} has no probe {missing[0]!r} (it has: {sorted(values)})"
            )
        for p in probes:
            if np.shape(values[p]) != np.shape(t):
                raise InputError(
                    f"run {label!r}, probe {p!r}: shape {np.shape(values[p])} does not match "
                    f"t {np.shape(t)}"
                )
    require("matplotlib", "plot")
    from flexdae.studies import plots

    units = {**PROBE_UNITS, **(units or {})}
    styles = ("-", "--", ":", "-.")
    with plots.styled():
        fig, axes = plots.figure(
            len(probes), 1, figsize=(8.0, 2.2 * len(probes) + 0.9), sharex=True
        )
        axes = axes[:, 0]
        for ax, p in zip(axes, probes):
            for k, (label, (t, values)) in enumerate(runs.items()):
                ax.plot(
                    t,
                    values[p],
                    label=label,
                    color=plots.color(k),
                    linestyle=styles[k % len(styles)],
                    lw=1.3,
                )
            unit = units.get(p)
            ax.set_ylabel(f"{p} [{unit}]" if unit else p)
        axes[-1].set_xlabel("t [s]")
        if len(runs) > 1:  # below the plots: inside, it would hide the histories
            handles, labels = axes[0].get_legend_handles_labels()
            fig.legend(
                handles, labels, loc="outside lower center", ncols=min(len(runs), 4), frameon=False
            )
        if title:
            fig.suptitle(title)
    return fig


def plot_probes(
    runs: dict,
    probes: list,
    out_png,
    title: str | None = None,
    *,
    units: dict | None = None,
    dpi: int = 120,
) -> Path:
    """Plot probes of several runs over time, one subplot per probe.

    Parameters
    ----------
    runs : dict[str, (ndarray, dict[str, ndarray])]
        ``{label: (t, {probe: values})}``; t [s], values shape like t.
    probes : list of str
        Probe names, one subplot each (top to bottom).
    out_png : path-like
        Output image (any format matplotlib writes: .png, .pdf, .svg).
    title : str, optional
    units : dict[str, str], optional
        Axis units per probe (default ``PROBE_UNITS``).

    Returns
    -------
    Path
        ``out_png``.
    """
    fig = draw_probes(runs, probes, title, units=units)
    from flexdae.studies.plots import save

    return save(fig, out_png, dpi=dpi)
