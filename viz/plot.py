"""Time histories of probes from several runs, one subplot per probe (matplotlib).

Uses matplotlib's object interface with the Agg canvas (no pyplot, no global
backend change), so it works without a display and leaves the caller's
matplotlib state alone. Probe CSV files are those of ``flexdae run --out``:
header ``t,<probe>,<probe>,...``, one row per output time
(``read_probes_csv`` is ``flexdae.studies.io.read_probes_csv``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexdae.errors import InputError
from flexdae.studies.io import read_probes_csv  # the one reader of probe files

from .checks import require

__all__ = ["plot_probes", "read_probes_csv", "PROBE_UNITS"]

PROBE_UNITS = {
    "mid_y_local": "m",
    "reaction_x_local": "N",
    "reaction_y_local": "N",
    "slider_x": "m",
    "crank_torque": "N m",
}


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
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    units = {**PROBE_UNITS, **(units or {})}
    fig = Figure(figsize=(8.0, 2.2 * len(probes) + 0.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(probes), 1, sharex=True, squeeze=False)[:, 0]
    for ax, p in zip(axes, probes):
        for label, (t, values) in runs.items():
            ax.plot(t, values[p], label=label, lw=1.2)
        unit = units.get(p)
        ax.set_ylabel(f"{p} [{unit}]" if unit else p)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    if len(runs) > 1:
        axes[0].legend(loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=dpi)
    return out_png
