"""Figures of the studies, and the one figure style of flexdae (matplotlib, imported when drawn).

A leaf module: nothing in flexdae imports it at import time, and its
functions import matplotlib only when called. Figures are drawn with
matplotlib's object interface on the Agg canvas (no pyplot, no global
state), so they work without a display and leave the caller's matplotlib
settings alone. ``viz/`` and ``benchmarks/`` draw with the same style.

The style
---------
* ``STYLE`` (font sizes a reader can take in at the figure's printed size),
  ``styled()`` (the context to draw in) and ``figure()`` (a styled Figure,
  constrained layout);
* ``PALETTE``: Okabe and Ito's colour-blind-safe colours (Okabe & Ito, *Color
  Universal Design*, 2008), then three of Paul Tol's *muted* scheme;
  ``color(i)``; one colour per coordinate set;
* ``linestyle(name)``: one line style per formulation (GGL solid, index 3
  dashed) or beam theory (exact solid, von Karman dashed, linear dotted);
  ``MARKERS``: one marker per mesh;
* ``key_legend(target, entries)``: a legend whose entries are series, or keys
  of one attribute (the colour of a coordinate set, the line style of a
  formulation, the marker of a mesh), so that it shows every encoding once;
* ``place_labels(ax, items)``: labels at the ends of lines, each where it
  overlaps nothing already drawn, or left out; ``fit_category_labels(ax)``:
  long category tick labels wrapped, then rotated, until they stand apart;
* ``check_figure(fig)``: what a reader would find wrong, as a list of
  sentences: an axes without data, text boxes that overlap or leave the
  figure, a numeric axis without a label, a legend that does not match the
  drawn lines in colour, line style and marker. The tests hold every figure
  the package writes to it; ``save()`` logs what it finds.

The figures
-----------
* ``write_plots(wp, out)``: one work-precision PNG per probe of a
  ``WorkPrecision`` (``draw_workprecision``): error against IDA time, log-log,
  the reference's own error drawn;
* ``write_heatmap(st, path)``: the ``Stress`` heat map (``draw_heatmap``);
* ``replot(folder)``: both redrawn from the files a study wrote
  (``workprecision.csv`` and ``workprecision.md``; ``stress.csv``), for
  ``flexdae replot``.
"""

from __future__ import annotations

import contextlib
import csv
import logging
import math
import re
import textwrap
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from flexdae.errors import InputError
from flexdae.studies.grid import TOL_KEY

__all__ = [
    "MARKERS",
    "PALETTE",
    "STYLE",
    "category_ticks",
    "check_figure",
    "color",
    "decade_limits",
    "draw_heatmap",
    "draw_workprecision",
    "figure",
    "fit_category_labels",
    "freeze_layout",
    "key_legend",
    "linestyle",
    "log_axes",
    "place_labels",
    "replot",
    "rtol_text",
    "save",
    "styled",
    "write_heatmap",
    "write_plots",
]

logger = logging.getLogger(__name__)

# -- the style ---------------------------------------------------------------------------
# Okabe-Ito without its yellow (too pale on white), then Tol's muted wine, olive, indigo
PALETTE = (
    "#0072B2",  # blue
    "#D55E00",  # vermillion
    "#009E73",  # bluish green
    "#E69F00",  # orange
    "#CC79A7",  # reddish purple
    "#56B4E9",  # sky blue
    "#000000",  # black
    "#882255",  # wine
    "#999933",  # olive
    "#332288",  # indigo
)
NEUTRAL = "0.35"  # reference levels and guides (grey)
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "h")
_STYLES = {
    # formulations
    "ggl": "-",
    "index3": "--",
    # beam theories
    "exact": "-",
    "von-karman": "--",
    "linear": ":",
}
_MORE_STYLES = ("-", "--", ":", "-.")
FORMULATION_NAMES = {"ggl": "GGL (index 2)", "index3": "index 3"}

STYLE = {
    "font.size": 9.0,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.0,
    "xtick.labelsize": 8.5,
    "ytick.labelsize": 8.5,
    "legend.fontsize": 8.0,
    "legend.title_fontsize": 8.5,
    "figure.titlesize": 10.5,
    "lines.linewidth": 1.5,
    "lines.markersize": 5.0,
    "axes.grid": True,
    "axes.grid.which": "major",
    "grid.alpha": 0.35,
    "grid.linewidth": 0.6,
    "axes.prop_cycle": None,  # set in styled() (needs matplotlib's cycler)
    "savefig.dpi": 120,
    "figure.dpi": 120,
    "image.cmap": "viridis",
}


def color(i: int) -> str:
    """The ``i``-th colour of ``PALETTE`` (cycling)."""
    return PALETTE[i % len(PALETTE)]


def linestyle(name, order: Sequence | None = None) -> str:
    """The line style of a formulation or beam theory (``_STYLES``); others by their
    position in ``order`` (solid, dashed, dotted, dash-dot)."""
    key = str(name).lower()
    if key in _STYLES:
        return _STYLES[key]
    i = list(order).index(name) if order is not None and name in order else 0
    return _MORE_STYLES[i % len(_MORE_STYLES)]


@contextlib.contextmanager
def styled():
    """Draw inside this: matplotlib's settings are ``STYLE`` here, restored after."""
    import matplotlib
    from cycler import cycler

    rc = dict(STYLE, **{"axes.prop_cycle": cycler(color=list(PALETTE))})
    with matplotlib.rc_context(rc):
        yield


def figure(nrows: int = 1, ncols: int = 1, *, figsize=(6.4, 4.0), squeeze=False, **subplots):
    """A Figure on the Agg canvas with constrained layout, and its axes.

    Call inside ``styled()``. Returns ``(fig, axes)``; ``axes`` is a 2-D
    array unless ``squeeze``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=squeeze, **subplots)
    return fig, axes


def freeze_layout(fig) -> None:
    """Draw once and keep the constrained layout's positions from now on, so that
    text placed in display units (``place_labels``) stays where it was placed."""
    fig.canvas.draw()
    fig.set_layout_engine("none")


def save(fig, path, *, dpi: int | None = None) -> Path:
    """Write ``fig``; what ``check_figure`` finds is logged as warnings."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for problem in check_figure(fig):  # (it draws the figure)
        logger.warning("%s: %s", path.name, problem)
    fig.savefig(path, dpi=dpi or STYLE["savefig.dpi"])
    return path


def decade_limits(values, *, pad: bool = True) -> tuple[float, float]:
    """Whole decades around the positive finite ``values``: (10**floor, 10**ceil).

    A log axis spanning at least one full decade reads as logarithmic; with
    ``pad`` a value on a decade boundary gets half a decade of room.
    """
    v = np.asarray([x for x in values if x is not None and math.isfinite(x) and x > 0], float)
    if v.size == 0:
        return 0.1, 10.0
    lo, hi = math.log10(v.min()), math.log10(v.max())
    if pad:
        lo, hi = lo - 0.02, hi + 0.02
    lo, hi = math.floor(lo), math.ceil(hi)
    if hi <= lo:
        hi = lo + 1
    return 10.0**lo, 10.0**hi


def log_axes(ax, *, x=True, y=True) -> None:
    """Logarithmic axes with labelled decades (and 2, 5 between them on an axis
    that spans at most two decades), unlabelled minor ticks."""
    from matplotlib.ticker import (
        FuncFormatter,
        LogFormatterSciNotation,
        LogLocator,
        NullFormatter,
        NullLocator,
    )

    for on, axis, setter in ((x, ax.xaxis, ax.set_xscale), (y, ax.yaxis, ax.set_yscale)):
        if not on:
            continue
        setter("log")
        lo, hi = sorted(axis.get_view_interval())
        span = math.log10(hi / lo) if lo > 0 and hi > 0 else 10
        if span <= 2.01:
            axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        else:
            axis.set_major_locator(LogLocator(base=10, numticks=12))
            axis.set_major_formatter(LogFormatterSciNotation())
        # minor ticks where they help to read values (a few decades); over more, their
        # layout is most of a figure's drawing time and the grid of decades reads well
        if span <= 4.01:
            axis.set_minor_locator(LogLocator(base=10, subs=np.arange(2, 10), numticks=12))
        else:
            axis.set_minor_locator(NullLocator())
        axis.set_minor_formatter(NullFormatter())


# -- legends with keys ----------------------------------------------------------------------
def key_handle(*, color="k", linestyle="-", marker="none", **kw):
    """A legend handle (a Line2D with no data)."""
    from matplotlib.lines import Line2D

    return Line2D([], [], color=color, linestyle=linestyle, marker=marker, **kw)


def key_legend(target, entries, **kw):
    """A legend from ``entries`` = [(handle, label, role)], role one of ``series``
    (a drawn line: colour, style and marker must match one), ``color``,
    ``linestyle``, ``marker`` (a key: that attribute must match a drawn line's
    and every drawn line's must be in the keys) or ``header`` (a line of text).

    ``target`` is an Axes or a Figure (then the legend covers all its axes).
    The roles are kept on the legend (``flexdae_roles``) for ``check_figure``.
    """
    handles = [e[0] for e in entries]
    labels = [e[1] for e in entries]
    leg = target.legend(handles, labels, **kw)
    leg.flexdae_roles = [e[2] for e in entries]
    for text, role in zip(leg.get_texts(), leg.flexdae_roles):
        if role == "header":
            text.set_fontweight("bold")
    return leg


def columns(groups):
    """Legend entries that put each group of ``groups`` in a column of its own
    (matplotlib fills a legend's columns top to bottom): shorter groups padded
    with blank lines. Give the legend ``ncols=len(groups)``."""
    n = max(len(g) for g in groups)
    blank = (key_handle(linestyle="none"), "", "header")
    return [e for g in groups for e in [*g, *[blank] * (n - len(g))]]


# -- labels that stand apart ------------------------------------------------------------------
# offsets [points] tried around a point, and the alignment of the text there
_OFFSETS = (
    (5, 4, "left", "bottom"),
    (5, -4, "left", "top"),
    (-5, 4, "right", "bottom"),
    (-5, -4, "right", "top"),
    (0, 7, "center", "bottom"),
    (0, -7, "center", "top"),
    (9, 0, "left", "center"),
    (-9, 0, "right", "center"),
    (12, 10, "left", "bottom"),
    (12, -10, "left", "top"),
    (-12, 10, "right", "bottom"),
    (-12, -10, "right", "top"),
)


def _overlap(a, b, tol: float = 0.5) -> bool:
    return min(a.x1, b.x1) - max(a.x0, b.x0) > tol and min(a.y1, b.y1) - max(a.y0, b.y0) > tol


def _inside(a, b, tol: float = 0.5) -> bool:
    return a.x0 >= b.x0 - tol and a.y0 >= b.y0 - tol and a.x1 <= b.x1 + tol and a.y1 <= b.y1 + tol


def _marker_boxes(ax, renderer):
    """Display boxes of the markers drawn in ``ax`` (labels keep off them)."""
    from matplotlib.transforms import Bbox

    out = []
    for line in ax.lines:
        if str(line.get_marker()).lower() in ("none", "", " ") or not line.get_visible():
            continue
        r = 0.5 * line.get_markersize() * ax.figure.dpi / 72.0 + 1.0
        xy = line.get_xydata()
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if not len(xy):
            continue
        for px, py in line.get_transform().transform(xy):
            out.append(Bbox.from_extents(px - r, py - r, px + r, py + r))
    return out


def place_labels(ax, items, *, fontsize=None, avoid: Iterable = (), keep_off_markers=True):
    """Put labels next to points so that none overlaps another or any box in ``avoid``.

    Parameters
    ----------
    ax : Axes
        Call after the layout is final (``freeze_layout``).
    items : iterable of (x, y, text, color)
        Data coordinates of the point labelled; earlier items get the better
        places.
    avoid : iterable of Bbox
        Display boxes to keep clear of (e.g. a legend inside the axes).
    keep_off_markers : bool
        Keep labels off every marker drawn in the axes as well.

    Returns
    -------
    list of Annotation
        The labels placed; a label that fits nowhere around its point inside
        the axes is left out.
    """
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    box = ax.get_window_extent(renderer)
    taken = list(avoid)
    taken += [t.get_window_extent(renderer) for t in ax.texts if t.get_visible()]
    if keep_off_markers:
        taken += _marker_boxes(ax, renderer)
    leg = ax.get_legend()
    if leg is not None:
        taken.append(leg.get_window_extent(renderer))
    fontsize = fontsize or STYLE["legend.fontsize"]
    placed = []
    for x, y, s, c in items:
        if not (math.isfinite(x) and math.isfinite(y)):
            continue
        for dx, dy, ha, va in _OFFSETS:
            t = ax.annotate(
                s,
                (x, y),
                xytext=(dx, dy),
                textcoords="offset points",
                ha=ha,
                va=va,
                color=c,
                fontsize=fontsize,
                annotation_clip=False,
            )
            t.set_in_layout(False)
            bb = t.get_window_extent(renderer)
            if _inside(bb, box) and not any(_overlap(bb, o) for o in taken):
                taken.append(bb)
                placed.append(t)
                break
            t.remove()
    return placed


def category_ticks(ax, axis: str, labels: Sequence[str], **kw) -> None:
    """Categories at 0, 1, ... on an axis, marked as such (``check_figure`` asks no
    axis label of them; ``fit_category_labels`` may wrap and rotate them)."""
    a = ax.xaxis if axis == "x" else ax.yaxis
    (ax.set_xticks if axis == "x" else ax.set_yticks)(range(len(labels)), list(labels), **kw)
    a.flexdae_categories = list(labels)


def fit_category_labels(axes, axis: str = "x", *, rotate: float = 35.0) -> list[str]:
    """Make category tick labels (``category_ticks``) stand apart: on each axes of
    ``axes`` whose labels overlap, wrap them at spaces to the width a category
    has, and rotate those still overlapping by ``rotate`` degrees.

    Returns what was done per axes: ``"as is"``, ``"wrapped"`` or ``"rotated"``.
    """
    axes = list(np.ravel(axes))
    fig = axes[0].figure

    def the_axis(ax):
        return ax.xaxis if axis == "x" else ax.yaxis

    def crowded():
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        out = []
        for ax in axes:
            boxes = [t.get_window_extent(r) for t in _ticklabels(the_axis(ax))]
            out.append(any(_overlap(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1 :]))
        return out, r

    done = ["as is"] * len(axes)
    bad, r = crowded()
    if not any(bad):
        return done
    for k, ax in enumerate(axes):
        cats = getattr(the_axis(ax), "flexdae_categories", None)
        if not bad[k] or not cats:
            continue
        texts = _ticklabels(the_axis(ax))
        box = ax.get_window_extent(r)
        room = (box.width if axis == "x" else box.height) / max(len(cats), 1)
        per_char = max(t.get_window_extent(r).width / max(len(t.get_text()), 1) for t in texts)
        chars = max(4, int(0.9 * room / max(per_char, 1e-9)))
        wrapped = [
            textwrap.fill(c, chars, break_long_words=False, break_on_hyphens=False) for c in cats
        ]
        (ax.set_xticks if axis == "x" else ax.set_yticks)(range(len(cats)), wrapped)
        done[k] = "wrapped"
    bad, _ = crowded()
    for k, ax in enumerate(axes):
        if bad[k]:
            ax.tick_params(axis=axis, labelrotation=rotate)
            for t in the_axis(ax).get_ticklabels():
                t.set_horizontalalignment("right")
                t.set_rotation_mode("anchor")
            done[k] = "rotated"
    return done


# -- the checker --------------------------------------------------------------------------------
def _visible_text(t) -> bool:
    return t is not None and t.get_visible() and bool(t.get_text().strip())


def _ticklabels(axis):
    try:
        ticks = axis._update_ticks()  # the ticks matplotlib draws (inside the view)
    except AttributeError:  # pragma: no cover - older matplotlib
        ticks = axis.get_major_ticks()
    out = []
    for tick in ticks:
        out += [lab for lab in (tick.label1, tick.label2) if _visible_text(lab)]
    return out


def _texts(fig, renderer):
    """(description, display box) of every visible text of the figure; a legend
    counts as one box."""
    out = []

    def add(what, artist):
        out.append((what, artist.get_window_extent(renderer)))

    for t in fig.texts:
        if _visible_text(t):
            add(f"figure text {t.get_text()!r}", t)
    for leg in fig.legends:
        if leg.get_visible():
            add("figure legend", leg)
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible():
            continue
        name = f"axes {k}" + (f" ({ax.get_title()!r})" if ax.get_title() else "")
        for t in (ax.title, getattr(ax, "_left_title", None), getattr(ax, "_right_title", None)):
            if _visible_text(t):
                add(f"{name} title {t.get_text()!r}", t)
        if ax.axison:
            for axis, a in ((ax.xaxis, "x"), (ax.yaxis, "y")):
                if _visible_text(axis.label):
                    add(f"{name} {a} label {axis.label.get_text()!r}", axis.label)
                if _visible_text(axis.offsetText):
                    add(f"{name} {a} offset {axis.offsetText.get_text()!r}", axis.offsetText)
                for lab in _ticklabels(axis):
                    add(f"{name} {a} tick {lab.get_text()!r}", lab)
        for t in ax.texts:
            if _visible_text(t):
                add(f"{name} text {t.get_text()!r}", t)
        leg = ax.get_legend()
        if leg is not None and leg.get_visible():
            add(f"{name} legend", leg)
    return out


def _has_data(ax) -> bool:
    """Some line point inside the view, a collection, an image with data or a patch."""
    (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
    for line in ax.lines:
        if not line.get_visible():
            continue
        xy = np.asarray(line.get_xydata(), float)
        if xy.size == 0:
            continue
        if line.get_transform() != ax.transData:  # axhline and the like: count if finite
            if np.isfinite(xy).all(axis=1).any():
                return True
            continue
        ok = np.isfinite(xy).all(axis=1)
        ok &= (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
        if ok.any():
            return True
    for c in ax.collections:
        if c.get_visible() and (len(c.get_paths()) or len(c.get_offsets())):
            return True
    for im in ax.images:
        a = im.get_array()
        if a is not None and np.ma.count(a) > 0:
            return True
    return any(p.get_visible() for p in ax.patches)


def _none(m) -> bool:
    return m is None or str(m).lower() in ("none", "", " ")


def _line_key(line):
    from matplotlib.colors import to_rgba

    rgba = tuple(round(v, 3) for v in to_rgba(line.get_color()))
    marker = None if _none(line.get_marker()) else str(line.get_marker())
    style = line.get_linestyle()
    style = None if _none(style) else style
    return rgba, style, marker


def _legend_problems(leg, axes, where) -> list[str]:
    from matplotlib.lines import Line2D

    roles = getattr(leg, "flexdae_roles", None) or ["series"] * len(leg.legend_handles)
    entries = [
        (h, t.get_text(), role)
        for h, t, role in zip(leg.legend_handles, leg.get_texts(), roles)
        if isinstance(h, Line2D) and role != "header"
    ]
    lines = [
        line
        for ax in axes
        for line in ax.lines
        if line.get_visible() and not str(line.get_label()).startswith("_")
    ]
    drawn = [(_line_key(line), line.get_label()) for line in lines]
    problems = []
    keys = {
        r: {_line_key(h)[i] for h, _, role in entries if role == r}
        for i, r in enumerate(("color", "linestyle", "marker"))
    }
    series = [(_line_key(h), label) for h, label, role in entries if role == "series"]
    for h, label, role in entries:
        k = _line_key(h)
        if role == "series":
            if not any(d == k for d, _ in drawn):
                problems.append(
                    f"{where}: entry {label!r} (colour {k[0]}, line {k[1]}, marker {k[2]}) "
                    "matches no drawn line"
                )
        else:
            i = ("color", "linestyle", "marker").index(role)
            if not any(d[i] == k[i] for d, _ in drawn):
                problems.append(f"{where}: {role} key {label!r} ({k[i]}) is on no drawn line")
    any_keys = any(keys.values())
    for d, label in drawn:
        if any(d == s for s, _ in series):
            continue
        # a line is keyed when each of its attributes is among its kind's keys (if the
        # legend has keys of that kind and the line has the attribute: no line style
        # for markers alone, no marker for plain lines)
        if any_keys and all(
            not keys[r] or (i > 0 and d[i] is None) or d[i] in keys[r]
            for i, r in enumerate(("color", "linestyle", "marker"))
        ):
            continue
        problems.append(
            f"{where}: line {label!r} (colour {d[0]}, line {d[1]}, marker {d[2]}) is not "
            "shown in the legend"
        )
    return problems


def check_figure(fig) -> list[str]:
    """What a reader would find wrong with ``fig``, one sentence per problem.

    After drawing the figure: every visible axes with its axis on holds data
    (a line point inside its view, a collection, an image, a patch); every
    numeric axis with tick labels has a label; the boxes of all visible text
    (titles, axis and tick labels, offset texts, annotations, colour-bar
    labels; a legend as one box) lie inside the figure and no two overlap;
    every legend's entries match the lines of the axes it covers (a figure
    legend: all of them) in colour, line style and marker, and every labelled
    line is in it (``key_legend``'s keys match one attribute each).

    Returns
    -------
    list of str
        Empty for a figure without problems.
    """
    from matplotlib.ticker import FixedFormatter, NullFormatter

    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    problems = []
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible() or not ax.axison:
            continue
        name = f"axes {k}" + (f" ({ax.get_title()!r})" if ax.get_title() else "")
        if not _has_data(ax):
            problems.append(f"{name} holds no data")
        for axis, a in ((ax.xaxis, "x"), (ax.yaxis, "y")):
            fmt = axis.get_major_formatter()
            if (
                isinstance(fmt, (FixedFormatter, NullFormatter))
                or getattr(axis, "flexdae_categories", None)
                or not _ticklabels(axis)
            ):
                continue
            if not _visible_text(axis.label):
                problems.append(f"{name}: the {a} axis has no label")
    boxes = _texts(fig, renderer)
    page = fig.bbox
    for what, b in boxes:
        if not _inside(b, page, tol=1.0):
            problems.append(f"{what} leaves the figure")
    if boxes:
        e = np.array([[b.x0, b.y0, b.x1, b.y1] for _, b in boxes])
        w = np.minimum(e[:, None, 2], e[None, :, 2]) - np.maximum(e[:, None, 0], e[None, :, 0])
        h = np.minimum(e[:, None, 3], e[None, :, 3]) - np.maximum(e[:, None, 1], e[None, :, 1])
        for i, j in zip(*np.nonzero(np.triu((w > 0.5) & (h > 0.5), 1))):
            problems.append(f"{boxes[i][0]} overlaps {boxes[j][0]}")
    for leg in fig.legends:
        problems += _legend_problems(leg, fig.axes, "figure legend")
    for k, ax in enumerate(fig.axes):
        leg = ax.get_legend()
        if leg is not None:
            problems += _legend_problems(leg, [ax], f"legend of axes {k}")
    return problems


# -- work-precision diagrams ------------------------------------------------------------------
_PANELS = (
    ("max_rel", "max_rel", "against the reference"),
    ("lp_max_rel", "lp_max_rel", "against the reference, low-passed at {cutoff:g} Hz"),
    ("ti_max_rel", "max_rel", "time integration: against its own tightest rtol"),
)


def _number(v):
    if v is None or v == "":
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        return v


def rtol_text(tol) -> str:
    """``1e-4`` for 1e-4 (whole decades), else ``3e-04``."""
    e = math.log10(tol)
    return f"1e{round(e)}" if abs(e - round(e)) < 1e-9 else f"{tol:.0e}"


_KEY_NAMES = {"coords": "coordinate set", "elements": "mesh"}


def _mesh_text(key, value) -> str:
    return f"{value} elements" if key == "elements" else f"{key} {value}"


def draw_workprecision(
    rows, probe, *, grid_keys, floors=None, floor_rtol=None, cutoff_hz=1000.0, title=None
):
    """The work-precision figure of one probe: error against IDA time, log-log.

    Three panels: max error against the reference (raw; low-passed at
    ``cutoff_hz``) and against the configuration's own tightest run (the
    time-integration error). One line per configuration through its
    tolerances; colour: the coordinate set, line style: the formulation,
    marker: the remaining grid keys (the mesh); rtol labelled at the ends of
    each line where there is room. The reference's own error (``floors``:
    ``{probe: {"max_rel", "lp_max_rel"}}``, its self-convergence) is the
    dotted grey level; ``floor_rtol`` the looser run it was measured with.

    Parameters
    ----------
    rows : list of dict
        ``WorkPrecision.rows`` or the rows of ``workprecision.csv``: ``config``,
        the grid keys, ``rtol``, ``probe``, ``status``, ``wall_time`` [s] and the
        metrics.
    grid_keys : sequence of str
        The grid's parameters (rtol among them).

    Returns
    -------
    Figure
    """
    pts = [r for r in rows if r["probe"] == probe and r.get("status") == "ok"]
    keys = [k for k in grid_keys if k != TOL_KEY]
    form_key = "formulation" if "formulation" in keys else None
    colour_key = "coords" if "coords" in keys else None
    marker_keys = [k for k in keys if k not in (form_key, colour_key)]
    if colour_key is None and marker_keys:  # no coordinate axis: colour the first other key
        colour_key, marker_keys = marker_keys[0], marker_keys[1:]

    def values(k):
        return list(dict.fromkeys(r.get(k) for r in rows if k is not None))

    colours = values(colour_key) if colour_key else [None]
    forms = values(form_key) if form_key else [None]
    meshes = list(dict.fromkeys(tuple(r.get(k) for k in marker_keys) for r in rows))
    configs = list(dict.fromkeys(r["config"] for r in rows))
    floor = (floors or {}).get(probe) or {}

    with styled():
        fig, axes = figure(1, 3, figsize=(13.0, 4.6), sharex=True, sharey=True, squeeze=True)
        xs, ys = [], []
        ends = {ax: [] for ax in axes}
        used = {"colour": set(), "form": set(), "mesh": set()}
        for ax, (metric, floor_metric, what) in zip(axes, _PANELS):
            for c in configs:
                sel = [r for r in pts if r["config"] == c]
                sel = [
                    (r["wall_time"], max(r[metric], 1e-16), r[TOL_KEY])
                    for r in sel
                    if isinstance(r[metric], float)
                    and math.isfinite(r[metric])
                    and isinstance(r["wall_time"], float)
                    and r["wall_time"] > 0
                ]
                if not sel:
                    continue
                sel.sort(key=lambda s: -(s[2] if isinstance(s[2], float) else 0.0))
                x, y, tol = zip(*sel)
                r0 = next(r for r in pts if r["config"] == c)
                col = color(colours.index(r0.get(colour_key))) if colour_key else color(0)
                ls = linestyle(r0.get(form_key), forms) if form_key else "-"
                mk = MARKERS[meshes.index(tuple(r0.get(k) for k in marker_keys)) % len(MARKERS)]
                ax.plot(x, y, linestyle=ls, marker=mk, color=col, label=c, markersize=4.5)
                used["colour"].add(r0.get(colour_key))
                used["form"].add(r0.get(form_key))
                used["mesh"].add(tuple(r0.get(k) for k in marker_keys))
                xs += x
                ys += y
                for i in {0, len(x) - 1}:
                    if isinstance(tol[i], float):
                        ends[ax].append((x[i], y[i], rtol_text(tol[i]), col))
            level = floor.get(floor_metric)
            if isinstance(level, float) and math.isfinite(level) and level > 0:
                ax.axhline(level, color=NEUTRAL, ls=":", lw=1.4, label="reference's own error")
                ys.append(level / 2)  # room below the level: it is no axis line
            ax.set_title(what.format(cutoff=cutoff_hz))
            ax.set_xlabel("IDA integration time [s]")
        axes[0].set_ylabel(f"max |error| / max |reference| of {probe}")
        axes[0].set_xlim(*decade_limits(xs))
        axes[0].set_ylim(*decade_limits(ys))
        for ax in axes:
            log_axes(ax)
            ax.grid(True, which="major")
        groups = []
        if colour_key and used["colour"]:
            groups.append(
                [
                    (
                        key_handle(linestyle="none"),
                        "colour: " + _KEY_NAMES.get(colour_key, colour_key),
                        "header",
                    )
                ]
                + [
                    (key_handle(color=color(i), linestyle="-"), str(v), "color")
                    for i, v in enumerate(colours)
                    if v in used["colour"]
                ]
            )
        if marker_keys:
            groups.append(
                [
                    (
                        key_handle(linestyle="none"),
                        "marker: " + ", ".join(_KEY_NAMES.get(k, k) for k in marker_keys),
                        "header",
                    )
                ]
                + [
                    (
                        key_handle(
                            color=NEUTRAL, linestyle="none", marker=MARKERS[i % len(MARKERS)]
                        ),
                        ", ".join(_mesh_text(k, v) for k, v in zip(marker_keys, m)),
                        "marker",
                    )
                    for i, m in enumerate(meshes)
                    if m in used["mesh"]
                ]
            )
        if form_key:
            groups.append(
                [(key_handle(linestyle="none"), "line: formulation", "header")]
                + [
                    (
                        key_handle(color="k", linestyle=linestyle(f, forms)),
                        FORMULATION_NAMES.get(f, str(f)),
                        "linestyle",
                    )
                    for f in forms
                    if f in used["form"]
                ]
            )
        if any(line.get_label() == "reference's own error" for ax in axes for line in ax.lines):
            groups.append(
                [
                    (key_handle(linestyle="none"), "level", "header"),
                    (
                        key_handle(color=NEUTRAL, linestyle=":", lw=1.4),
                        "reference's own error"
                        + (f" (its rtol {rtol_text(floor_rtol)} run)" if floor_rtol else ""),
                        "series",
                    ),
                ]
            )
        if not groups:
            groups.append([(key_handle(color=color(0), marker=MARKERS[0]), "runs", "series")])
        entries = columns(groups)
        key_legend(
            fig,
            entries,
            loc="outside lower center",
            ncols=len(groups),
            frameon=False,
            handlelength=2.6,
        )
        fig.suptitle(
            title
            or f"{probe}: error against integration time; a line per configuration, from its "
            "loosest to its tightest rtol (labelled at its ends)"
        )
        freeze_layout(fig)
        for ax in axes:
            place_labels(ax, ends[ax], fontsize=7.0)
    return fig


def write_plots(wp, out) -> list[Path]:
    """One PNG per probe of a ``WorkPrecision``: ``wp_<probe>.png`` in ``out``
    (``draw_workprecision``)."""
    ref = wp.reference
    return _write_wp(
        wp.rows, wp.probes, wp.grid_keys, ref.self_convergence, ref.check_rtol, wp.cutoff_hz, out
    )


def _write_wp(rows, probes, grid_keys, floors, floor_rtol, cutoff_hz, out) -> list[Path]:
    out = Path(out)
    paths = []
    for p in probes:
        fig = draw_workprecision(
            rows,
            p,
            grid_keys=grid_keys,
            floors=floors,
            floor_rtol=floor_rtol,
            cutoff_hz=cutoff_hz,
        )
        paths.append(save(fig, out / f"wp_{p}.png"))
    return paths


def read_workprecision(folder) -> dict:
    """What ``replot`` needs from a folder ``flexdae workprecision`` wrote.

    ``workprecision.csv`` gives the rows and the grid keys (the columns
    between ``config`` and ``probe``); ``workprecision.md``, when there, the
    low-pass cut-off and the reference's self-convergence (its first
    column: the run one decade looser than the reference).

    Returns
    -------
    dict
        ``rows``, ``probes``, ``grid_keys``, ``floors``, ``floor_rtol``, ``cutoff_hz``.
    """
    folder = Path(folder)
    path = folder / "workprecision.csv"
    if not path.exists():
        raise InputError(
            f"{folder}: no workprecision.csv here (write one with flexdae workprecision)"
        )
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        cols = reader.fieldnames or []
        rows = [
            {
                k: (
                    v
                    if k in ("config", "probe", "status", "message", "formulation", "coords")
                    else _number(v)
                )
                for k, v in r.items()
            }
            for r in reader
        ]
    if "config" not in cols or "probe" not in cols:
        raise InputError(f"{path}: not a work-precision table (no config and probe columns)")
    grid_keys = cols[cols.index("config") + 1 : cols.index("probe")]
    for r in rows:  # integer grid values (elements) read back as numbers: as written
        for k in grid_keys:
            v = r[k]
            if isinstance(v, float) and v.is_integer() and k != TOL_KEY:
                r[k] = int(v)
    probes = list(dict.fromkeys(r["probe"] for r in rows))
    floors, floor_rtol, cutoff = {}, None, 1000.0
    md = folder / "workprecision.md"
    if md.exists():
        text = md.read_text()
        m = re.search(r"low-pass at ([0-9.eE+-]+) Hz", text)
        if m:
            cutoff = float(m.group(1))
        m = re.search(r"Self-convergence:.*?\n\n(\|.*?)\n\n", text, re.S)
        if m:
            head = re.search(r"rtol ([0-9.eE+-]+)", m.group(1).splitlines()[0])
            floor_rtol = float(head.group(1)) if head else None
            for line in m.group(1).splitlines()[2:]:
                cells = [c.strip() for c in line.strip("|").split("|")]
                pair = re.match(r"([0-9.eE+-]+) \(([0-9.eE+-]+)\)", cells[1])
                if pair:
                    floors[cells[0]] = {
                        "max_rel": float(pair.group(1)),
                        "lp_max_rel": float(pair.group(2)),
                    }
    return {
        "rows": rows,
        "probes": probes,
        "grid_keys": grid_keys,
        "floors": floors,
        "floor_rtol": floor_rtol,
        "cutoff_hz": cutoff,
    }


# -- the stress heat map ------------------------------------------------------------------------
_LETTER = {
    "solver-error": "S",
    "rejected": "R",
    "unbounded": "B",
    "unclean": "U",
    "timeout": "T",
    "crashed": "C",
}
_METRICS = (
    ("drift_position_rel", "log10 of the position drift, max |Phi| / body length [-]", -12, -2),
    ("energy_error", "log10 of the energy balance error, relative to max (T + U) [-]", -10, 0),
)


def draw_heatmap(records):
    """The stress heat map: a row per (case, sweep), columns drift and energy error,
    cells formulation x sweep value with their log10; failed points grey, lettered.

    ``records``: ``Stress.records`` or the rows of ``stress.csv`` (``case``,
    ``sweep``, ``label``, ``formulation``, ``status``, ``drift_position_rel``,
    ``energy_error``). Returns the Figure, or None when there is no record.
    """
    from matplotlib.colors import Normalize

    groups = {}
    for r in records:
        groups.setdefault((r["case"], r["sweep"]), []).append(r)
    if not groups:
        return None
    n = len(groups)
    with styled():
        # the last row holds the two colour bars (as axes of their own: constrained
        # layout then keeps their labels inside the figure)
        fig, grid = figure(
            n + 1,
            2,
            figsize=(13.0, 1.45 * n + 2.0),
            gridspec_kw={"height_ratios": [1.0] * n + [0.12]},
        )
        axes, bars = grid[:n], grid[n]
        cmap = _cmap().with_extremes(bad="0.85")
        images = [None, None]
        for g, ((case, sweep), recs) in enumerate(groups.items()):
            labels = list(dict.fromkeys(str(r["label"]) for r in recs))
            forms = list(dict.fromkeys(r["formulation"] for r in recs))
            for m, (key, _title, lo, hi) in enumerate(_METRICS):
                ax = axes[g, m]
                Z = np.full((len(forms), len(labels)), np.nan)
                text = {}
                for r in recs:
                    i, j = forms.index(r["formulation"]), labels.index(str(r["label"]))
                    v = r.get(key)
                    ok = r["status"] == "ok" and isinstance(v, float) and math.isfinite(v) and v > 0
                    if ok:
                        Z[i, j] = math.log10(v)
                        text[(i, j)] = (f"{Z[i, j]:.1f}", "normal")
                    else:
                        text[(i, j)] = (_LETTER.get(r["status"], "-"), "bold")
                norm = Normalize(lo, hi)
                images[m] = ax.imshow(np.ma.masked_invalid(Z), cmap=cmap, norm=norm, aspect="auto")
                for (i, j), (s, weight) in text.items():
                    dark = math.isfinite(Z[i, j]) and norm(Z[i, j]) < 0.45
                    ax.text(
                        j,
                        i,
                        s,
                        ha="center",
                        va="center",
                        fontsize=7.5,
                        weight=weight,
                        color="white" if dark else "black",
                    )
                category_ticks(ax, "x", labels, fontsize=7.5)
                category_ticks(ax, "y", [FORMULATION_NAMES.get(f, f) for f in forms], fontsize=7.5)
                ax.grid(False)
                ax.set_title(f"{case}: {sweep}", fontsize=8.5)
        for m, (_, title, _, _) in enumerate(_METRICS):
            cb = fig.colorbar(images[m], cax=bars[m], orientation="horizontal")
            cb.set_label(title)
            bars[m].grid(False)
        fig.suptitle(
            "flexdae stress sweeps: colour and number log10 of the quantity; grey cells failed: "
            "S solver error, R rejected, B unbounded,\nU unclean, T timeout, C crashed",
        )
        fit_category_labels(axes, "x")
    return fig


def _cmap():
    import matplotlib

    return matplotlib.colormaps["viridis"]


def write_heatmap(st, path) -> Path | None:
    """Draw the heat map of a ``Stress`` (``draw_heatmap``) to ``path``; None when
    matplotlib is missing or there is no record."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return None
    fig = draw_heatmap(st.records)
    return None if fig is None else save(fig, path)


def read_stress(folder) -> list[dict]:
    """The records of ``stress.csv`` in ``folder`` (the columns the heat map needs as numbers)."""
    path = Path(folder) / "stress.csv"
    if not path.exists():
        raise InputError(f"{folder}: no stress.csv here (write one with flexdae stress)")
    with path.open(newline="") as f:
        recs = list(csv.DictReader(f))
    for r in recs:
        for k in ("drift_position_rel", "energy_error"):
            r[k] = _number(r.get(k))
    return recs


# -- redrawing from a study's files ---------------------------------------------------------------
def replot(folder, probes: Sequence[str] | None = None) -> list[Path]:
    """Redraw the figures of a study folder from the files the study wrote.

    ``workprecision.csv`` (with ``workprecision.md``): the ``wp_<probe>.png``
    (of ``probes`` only, if given); ``stress.csv``: ``stress.png``. The numbers
    are the study's; only the drawing is redone (for a figure style newer than
    the run).
    """
    folder = Path(folder)
    paths = []
    if (folder / "workprecision.csv").exists():
        d = read_workprecision(folder)
        if probes:
            unknown = [p for p in probes if p not in d["probes"]]
            if unknown:
                raise InputError(
                    f"{folder}: no probe {unknown[0]!r} in workprecision.csv (it has "
                    f"{', '.join(d['probes'])})"
                )
            d["probes"] = [p for p in d["probes"] if p in probes]
        paths += _write_wp(
            d["rows"],
            d["probes"],
            d["grid_keys"],
            d["floors"],
            d["floor_rtol"],
            d["cutoff_hz"],
            folder,
        )
    if (folder / "stress.csv").exists():
        fig = draw_heatmap(read_stress(folder))
        if fig is not None:
            paths.append(save(fig, folder / "stress.png"))
    if not paths:
        raise InputError(
            f"{folder}: neither workprecision.csv nor stress.csv here: nothing to redraw"
        )
    return paths
