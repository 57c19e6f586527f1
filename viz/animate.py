"""Off-screen animation of a flexdae run (pyvista, imageio-ffmpeg): the entry points.

``animate(source, "run.mp4")`` renders a run, or two side by side, to a video;
``render_frame(source, i)`` one frame of it as an image. They compose the
reading of the frames (``viz.frames``: ``.pvd``, ``results.h5`` or a
``Results``), the scene (``viz.scene``: bodies, camera, colour bar) and the
writers (``viz.writers``); the beam's centre line between nodes is
``flexdae.post.interpolate.centre_line``. Stresses need the beams
(``flexdae.post.export.beams_from_model``): a .pvd from ``export_case`` has
them; for .h5 and ``Results`` sources pass ``beams=``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from flexdae.errors import InputError
from flexdae.post.interpolate import centre_line

from .checks import RenderingError, require
from .frames import MAX_FRAMES, load_series, read_pvd
from .scene import AUTO_FIELD, _Scene, default_magnify
from .writers import _Gif, _Mp4, _progress

logger = logging.getLogger(__name__)

__all__ = [
    "MAX_FRAMES",
    "RenderingError",
    "animate",
    "centre_line",
    "default_magnify",
    "load_series",
    "read_pvd",
    "render_frame",
]


def _sources(source, side_by_side, every, beams, geometry, labels):
    labels = list(labels) if labels is not None else [None, None]
    if len(labels) != (2 if side_by_side is not None else 1) and labels != [None, None]:
        raise InputError(f"labels {labels!r}: give one label per source")
    out = [load_series(source, every=every, beams=beams, geometry=geometry, label=labels[0])]
    if side_by_side is not None:
        out.append(
            load_series(side_by_side, every=every, beams=beams, geometry=geometry, label=labels[1])
        )
    return out


def animate(
    source,
    out_path,
    *,
    field: str | None = AUTO_FIELD,
    magnify: float | None = None,
    every: int | None = None,
    fps: float = 30,
    side_by_side=None,
    window_size: tuple[int, int] = (1280, 720),
    labels=None,
    beams: dict | None = None,
    geometry: dict | None = None,
    refine: int = 8,
    cmap: str | None = None,
    clim: tuple[float, float] | None = None,
    multi_samples: int = 0,
    progress: bool | None = None,
) -> Path:
    """Render a run (or two, side by side) to an .mp4 or .gif, off-screen.

    Parameters
    ----------
    source : path-like or flexdae.Results
        A .pvd, a folder with one, a Results .h5 file, or a Results.
    out_path : path-like
        ``.mp4`` (H.264 through imageio-ffmpeg) or ``.gif``.
    field : str or None
        Cell or point array of the flexible bodies to colour by (see
        ``flexdae.post.export``); vectors by magnitude; None: one colour;
        ``"auto"`` (default): ``max_bending_stress`` of beams, ``von_mises`` of
        mesh bodies, ``displacement`` when a run has both.
    magnify : float, optional
        Deformation magnification; default ``default_magnify`` (largest
        deformation 6.7-10 % of the mechanism size). Shown on screen.
    every : int or None
        Draw every ``every``-th time of the source; default: the smallest
        step that draws at most MAX_FRAMES (600) frames.
    fps : float
        Frames per second of the video.
    side_by_side : source, optional
        A second run drawn to the right, same camera, colour range and
        magnification, frames matched by nearest time.
    window_size : (int, int)
        Video width and height [pixels] (even for .mp4).
    labels : sequence of str, optional
        Titles of the runs (default the source names; shown side by side).
    beams, geometry : dict, optional
        For .h5 / Results sources (see ``flexdae.post.export.snapshot``).
    refine : int
        Points per element of the drawn centre line.
    cmap, clim : optional
        Colour map and range (scaled units, e.g. MPa); default viridis from
        0 for fields that do not change sign, coolwarm symmetric otherwise.
    multi_samples : int
        MSAA samples (0: none, fastest; 4-8 for smoother edges, 2.5-3.3x
        slower with software OpenGL).
    progress : bool, optional
        tqdm progress bar; default when stderr is a terminal.

    Returns
    -------
    Path
        ``out_path``.
    """
    out_path = Path(out_path)
    suffix = out_path.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise InputError(f"animation output {str(out_path)!r}: use a .mp4 or .gif file name")
    if not fps > 0:
        raise InputError(f"fps must be positive, got {fps!r}")
    series = _sources(source, side_by_side, every, beams, geometry, labels)
    scene = _Scene(
        series,
        field=field,
        magnify=magnify,
        window_size=window_size,
        refine=refine,
        cmap=cmap,
        clim=clim,
        show_labels=side_by_side is not None or labels is not None,
        multi_samples=multi_samples,
    )
    out_path.parent.mkdir(parents=True, exist_ok=True)
    writer = None
    bar = _progress(scene.n_frames, progress)
    try:
        writer = (_Mp4 if suffix == ".mp4" else _Gif)(out_path, window_size, fps)
        for i in range(scene.n_frames):
            writer.add(scene.render(i))
            if bar is not None:
                bar.update()
    finally:
        if bar is not None:
            bar.close()
        scene.close()
        if writer is not None:
            writer.close()
    logger.info("wrote %d frames to %s", scene.n_frames, out_path)
    return out_path


def render_frame(
    source,
    index: int = 0,
    out_png=None,
    *,
    field: str | None = AUTO_FIELD,
    magnify: float | None = None,
    every: int = 1,
    side_by_side=None,
    window_size: tuple[int, int] = (1280, 720),
    labels=None,
    beams: dict | None = None,
    geometry: dict | None = None,
    refine: int = 8,
    cmap: str | None = None,
    clim: tuple[float, float] | None = None,
    multi_samples: int = 0,
) -> np.ndarray:
    """One frame of ``animate`` (same framing, colours, magnification) as an image.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
        Also written to ``out_png`` when given.
    """
    series = _sources(source, side_by_side, every, beams, geometry, labels)
    n = len(series[0].times)
    if not -n <= index < n:
        raise InputError(f"frame index {index} out of range: the source has {n} frames")
    scene = _Scene(
        series,
        field=field,
        magnify=magnify,
        window_size=window_size,
        refine=refine,
        cmap=cmap,
        clim=clim,
        show_labels=side_by_side is not None or labels is not None,
        multi_samples=multi_samples,
    )
    try:
        img = scene.render(index % n)
    finally:
        scene.close()
    if out_png is not None:
        require("imageio.v3").imwrite(out_png, img)
    return img
