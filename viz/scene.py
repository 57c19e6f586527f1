"""The scene of an animation: every body drawn, framed and coloured, one image per frame.

``_Scene(series_list, field=..., magnify=...)`` draws every frame of one or two
runs (``viz.frames.Series``) once up front, so that the camera is fixed and
frames the whole motion and the colour range spans it, then ``render(i)``
returns frame i's image. Each flexible body is a tube through its deformed
centre line (``flexdae.post.interpolate.centre_line``), coloured by a field of
the export with a scalar bar; mesh bodies are their cells' surfaces; the rigid
bodies and the ground are grey; a time label and the magnification are on
screen. Deformation is magnified in the body frame: drawn point = R + A (s0 + k u).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from flexdae.errors import InputError
from flexdae.post.interpolate import centre_line, nearest_times

from .checks import check_rendering, require
from .frames import Shape

logger = logging.getLogger(__name__)

__all__ = ["UNITS", "default_magnify"]

BACKGROUND = "white"
RIGID_COLOR = (0.55, 0.57, 0.60)
GROUND_COLOR = (0.25, 0.25, 0.25)
REFERENCE_COLOR = (0.80, 0.80, 0.80)
BAR_Y, BAR_HEIGHT = 0.12, 0.62  # the colour bar's frame in its view (fractions of the height)

# field -> (label, unit, scale)
UNITS = {
    "max_bending_stress": ("max bending stress", "MPa", 1e-6),
    "max_normal_stress": ("max normal stress", "MPa", 1e-6),
    "axial_force": ("axial force", "N", 1.0),
    "shear_force": ("shear force", "N", 1.0),
    "bending_moment_start": ("bending moment (start)", "N m", 1.0),
    "bending_moment_end": ("bending moment (end)", "N m", 1.0),
    "displacement": ("|elastic displacement|", "mm", 1e3),
    "displacement_global": ("|elastic displacement|", "mm", 1e3),
    "velocity": ("|velocity|", "m/s", 1.0),
    "rotation": ("elastic rotation", "mrad", 1e3),
    "von_mises": ("von Mises stress", "MPa", 1e-6),
}


#: ``field="auto"`` (the default): beams only max_bending_stress, mesh bodies only
#: von_mises, both kinds displacement (the one field both have), none: one colour
AUTO_FIELD = "auto"


def _auto_field(series_list) -> str | None:
    """The field ``"auto"`` stands for, from the kinds of flexible body in the frames."""
    kinds = {s.kind for ser in series_list for f in ser.frames[:1] for s in f.values()}
    kinds &= {"flexible", "mesh"}
    if not kinds:
        return None
    if kinds == {"flexible"}:
        return "max_bending_stress"
    return "von_mises" if kinds == {"mesh"} else "displacement"


def _values(shape: Shape, fieldname: str):
    """(values, "point"|"cell") of a field on a flexible body, vectors as magnitudes."""
    if fieldname in shape.cell_data:
        v, where = np.asarray(shape.cell_data[fieldname], float), "cell"
    elif fieldname in shape.point_data:
        v, where = np.asarray(shape.point_data[fieldname], float), "point"
    else:
        raise InputError(
            f"field {fieldname!r} is not in the data of body {shape.name!r} (cell data: "
            f"{sorted(shape.cell_data)}; point data: {sorted(shape.point_data)}). Element "
            "forces and stresses need the beams: export with flexdae.post.export.export_case / "
            "`flexdae run CASE --export vtu`, or pass beams= (animate --case for .h5 files)"
        )
    if v.ndim == 2:
        v = np.linalg.norm(v, axis=1)
    return v * UNITS.get(fieldname, ("", "", 1.0))[2], where


@dataclass
class _Drawn:
    """Plain arrays of one body as drawn in one frame (VTK line-cell layout)."""

    kind: str
    points: np.ndarray  # (p, 3)
    lines: np.ndarray  # flat VTK lines [n, i0, ..., n, j0, ...]
    vert_points: np.ndarray  # (v, 3)
    scalars: np.ndarray | None = None  # (p,) point values, already scaled to display units
    reference: np.ndarray | None = None  # (2, 3): chord of the undeformed frame
    faces: np.ndarray | None = None  # mesh bodies: flat VTK faces


def _segments_flat(pairs: np.ndarray) -> np.ndarray:
    return np.column_stack([np.full(len(pairs), 2), pairs]).ravel().astype(np.int64)


def _draw(shape: Shape, fieldname, magnify, refine) -> _Drawn:
    """A body's drawing: one polyline per element, values per point (cell values held);
    a mesh body: its cells' corner polygons at R + A (s0 + k u)."""
    if shape.kind == "mesh":
        pd = shape.point_data
        pts = pd["reference_position"] + magnify * pd["displacement_global"]
        scalars = None
        if fieldname is not None:
            v, where = _values(shape, fieldname)
            if where != "point":
                raise InputError(
                    f"field {fieldname!r} of mesh body {shape.name!r} is not point data"
                )
            scalars = v
        return _Drawn(
            "mesh", pts, np.zeros(0, np.int64), np.zeros((0, 3)), scalars, None, shape.faces
        )
    if shape.kind != "flexible":
        return _Drawn(
            shape.kind, shape.points, _segments_flat(shape.lines), shape.points[shape.verts]
        )
    pd = shape.point_data
    curve = centre_line(
        pd["reference_position"], pd["displacement"], pd["rotation"], magnify=magnify, refine=refine
    )
    curve = np.column_stack([curve, np.zeros(len(curve))])
    ne = (len(curve) - 1) // refine
    # element e owns points e*refine .. (e+1)*refine; duplicate the shared ends so
    # each element is its own polyline (cell values stay constant along it)
    idx = np.arange(refine + 1)[None, :] + refine * np.arange(ne)[:, None]  # (ne, refine+1)
    pts = curve[idx.ravel()]
    block = np.arange(ne * (refine + 1)).reshape(ne, refine + 1)
    lines = np.column_stack([np.full(ne, refine + 1), block]).ravel().astype(np.int64)
    scalars = None
    if fieldname is not None:
        v, where = _values(shape, fieldname)
        if where == "cell":
            scalars = np.repeat(v, refine + 1)
        else:
            xi = np.linspace(0.0, 1.0, refine + 1)
            scalars = ((1 - xi)[None, :] * v[:-1, None] + xi[None, :] * v[1:, None]).ravel()
    ref = shape.point_data["reference_position"][[0, -1]]
    return _Drawn("flexible", pts, lines, np.zeros((0, 3)), scalars, ref)


def _drive_angle(frame: dict):
    """(name, degrees in [0, 360)) of the crank, or of the first rigid body drawn with
    a segment: the direction of its first drawn segment (for the slider-crank
    the crank is drawn along its body x axis, so this is the crank angle)."""
    rigid = [(n, d) for n, d in frame.items() if d.kind == "rigid" and len(d.lines) >= 3]
    if not rigid:
        return None
    name, d = next(((n, d) for n, d in rigid if n == "crank"), rigid[0])
    p0, p1 = d.points[d.lines[1]], d.points[d.lines[2]]
    return name, float(np.degrees(np.arctan2(p1[1] - p0[1], p1[0] - p0[0])) % 360.0)


def _nice_at_most(x: float) -> float:
    """Largest of 1, 1.5, 2, 3, 4, 5, 6, 8 x 10^k not above x (x > 0)."""
    e = math.floor(math.log10(x))
    for m in (8, 6, 5, 4, 3, 2, 1.5, 1):
        if m * 10.0**e <= x * (1 + 1e-12):
            return m * 10.0**e
    return 10.0 ** (e - 1) * 8


def default_magnify(series_list, fraction: float = 0.10) -> float:
    """Magnification putting the largest deformation at 6.7-10 % of the mechanism size.

    Size: diagonal of the bounding box of every point over all frames;
    deformation: the largest |u_j| of any flexible body. Never below 1.
    """
    pts = np.vstack(
        [s.points[:, :2] for ser in series_list for f in ser.frames for s in f.values()]
    )
    size = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    umax = max(
        (
            float(np.linalg.norm(s.point_data["displacement"][:, :2], axis=1).max())
            for ser in series_list
            for f in ser.frames
            for s in f.values()
            if s.kind in ("flexible", "mesh")
        ),
        default=0.0,
    )
    if umax <= 0.0 or size <= 0.0:
        return 1.0
    return max(1.0, _nice_at_most(fraction * size / umax))


class _Scene:
    """Plotter, persistent meshes and actors; ``render(i)`` returns frame i's image."""

    def __init__(
        self,
        series_list,
        *,
        field,
        magnify,
        window_size,
        refine=8,
        cmap=None,
        clim=None,
        show_labels=False,
        multi_samples=0,
    ):
        check_rendering()
        self.pv = pv = require("pyvista")
        self.series = series_list
        if field == AUTO_FIELD:
            field = _auto_field(series_list)
        self.field = field
        self.refine = int(refine)
        if self.refine < 1:
            raise InputError(f"refine must be >= 1, got {refine!r}")
        if magnify is None:
            self.magnify = default_magnify(series_list)
        elif isinstance(magnify, (int, float)) and not isinstance(magnify, bool):
            self.magnify = float(magnify)
        else:
            raise InputError(f"magnify must be a number, got {magnify!r}")
        if not (self.magnify > 0 and math.isfinite(self.magnify)):
            raise InputError(f"magnify must be positive, got {magnify!r}")
        logger.info("deformation magnified x%g", self.magnify)
        base = series_list[0]
        self.index = [np.arange(len(base.times))]
        for ser in series_list[1:]:  # a second run's frames at the first run's times
            self.index.append(nearest_times(ser.times, base.times))
        # every frame drawn once up front: the bounds and colour range of the whole motion
        self.drawn = [
            [
                {n: _draw(s, field, self.magnify, self.refine) for n, s in f.items()}
                for f in ser.frames
            ]
            for ser in series_list
        ]
        allp = [d.points for sd in self.drawn for f in sd for d in f.values()]
        allp += [d.vert_points for sd in self.drawn for f in sd for d in f.values()]
        allp = np.vstack([p for p in allp if len(p)])
        lo, hi = allp[:, :2].min(axis=0), allp[:, :2].max(axis=0)
        self.size = float(max(np.linalg.norm(hi - lo), 1e-9))
        self.radius = 0.008 * self.size
        pad = 4 * self.radius
        lo, hi = lo - pad, hi + pad
        vals = [
            d.scalars for sd in self.drawn for f in sd for d in f.values() if d.scalars is not None
        ]
        if field is not None and not vals:
            raise InputError(f"field {field!r}: there is no flexible body to colour")
        if field is not None and clim is None:
            allv = np.concatenate(vals)
            vmin, vmax = float(np.nanmin(allv)), float(np.nanmax(allv))
            if vmin < 0.0 < vmax or vmax <= 0.0 < -vmin:
                m = max(abs(vmin), abs(vmax))
                clim = (-m, m)
            else:
                clim = (min(vmin, 0.0), vmax)
            if clim[1] <= clim[0]:
                clim = (clim[0] - 1.0, clim[0] + 1.0)
        self.clim = clim
        if cmap is None:
            cmap = "coolwarm" if clim is not None and clim[0] < 0 else "viridis"
        self.cmap = cmap
        label, unit, _ = UNITS.get(field, (field, "", 1.0)) if field else ("", "", 1.0)
        bar_title = f"{label}\n[{unit}]" if unit else str(label)

        n = len(series_list)
        W, H = window_size
        # colour bar at the right of the (last) view; its title needs room in a narrow view
        self.bar_x = 0.86 if n == 1 else 0.74
        self.plotter = pl = pv.Plotter(
            off_screen=True, window_size=(int(W), int(H)), shape=(1, n), border=False
        )
        # MSAA is the cost of software rendering: 8 samples (pyvista's default) made a
        # 1280x720 frame 3.3x slower on llvmpipe than none
        pl.render_window.SetMultiSamples(int(multi_samples))
        fs = max(8, round(14 * H / 720))
        dt = np.diff(base.times)
        dt = dt[dt > 0]
        self.tdigits = max(1, math.ceil(-math.log10(dt.min()) - 1e-6)) if len(dt) else 3
        self.meshes, self.time_text = [], []
        self.texts = []  # per view: {name: text actor}, for text_boxes()
        self.labelled = bool(show_labels)
        self.bar = None  # the colour bar actor (its title is a text actor of its own)
        for c, ser in enumerate(series_list):
            pl.subplot(0, c)
            pl.set_background(BACKGROUND)
            first = self.drawn[c][0]
            meshes = {}
            kw = {"color": (0.2, 0.4, 0.8)}  # how flexible bodies are coloured
            if field is not None:
                kw = {
                    "scalars": "value",
                    "clim": clim,
                    "cmap": cmap,
                    "show_scalar_bar": c == n - 1,
                    "scalar_bar_args": {
                        "title": bar_title,
                        "vertical": True,
                        "position_x": self.bar_x,
                        "position_y": BAR_Y,
                        "width": 0.06 * n,
                        "height": BAR_HEIGHT,
                        "fmt": "%.3g",
                        "color": "black",
                        "title_font_size": fs,
                        "label_font_size": fs,
                        "n_labels": 5,
                    },
                }
            for name, d in first.items():
                if d.kind == "mesh":
                    surf = self._surface(d)
                    pl.add_mesh(surf, show_edges=True, edge_color=(0.3, 0.3, 0.3), **kw)
                    meshes[name] = {"surface": surf}
                elif d.kind == "flexible":
                    ref = pv.PolyData(d.reference.copy(), lines=np.array([2, 0, 1]))
                    pl.add_mesh(ref, color=REFERENCE_COLOR, line_width=2)
                    tube = self._tube(d)
                    pl.add_mesh(tube, smooth_shading=True, **kw)
                    meshes[name] = {"tube": tube, "ref": ref}
                else:
                    color = RIGID_COLOR if d.kind == "rigid" else GROUND_COLOR
                    r = self.radius * (1.5 if d.kind == "rigid" else 0.8)
                    m = {}
                    if len(d.lines):
                        m["lines"] = self._segments(d, r)
                        pl.add_mesh(m["lines"], color=color, smooth_shading=True)
                    if len(d.vert_points):
                        m["verts"] = self._spheres(d, 1.6 * r)
                        pl.add_mesh(m["verts"], color=color, smooth_shading=True)
                    meshes[name] = m
            self.meshes.append(meshes)
            texts = {}
            texts["time"] = pl.add_text(
                "t", position=(0.02, 0.93), viewport=True, font_size=fs, color="black"
            )
            self.time_text.append(texts["time"])
            texts["magnification"] = pl.add_text(
                f"deformation x{self.magnify:g}",
                position=(0.02, 0.03),
                viewport=True,
                font_size=max(8, fs - 2),
                color="black",
            )
            if field is not None and c == n - 1:
                # VTK draws a scalar bar's title over its top label when the view is
                # small; the title goes above the bar's frame instead, at the view's edge
                self.bar = pl.scalar_bars[bar_title]
                self.bar.SetTitle("")
                top = BAR_Y + BAR_HEIGHT + 0.025
                title = pl.add_text(
                    bar_title,
                    position=(0.985, top),
                    viewport=True,
                    font_size=fs,
                    color="black",
                )
                title.GetTextProperty().SetJustificationToRight()
                title.GetTextProperty().SetVerticalJustificationToBottom()
                texts["bar title"] = title
            if show_labels:
                # under the time line (beside it, a long time line ran into it)
                texts["label"] = pl.add_text(
                    ser.label, position=(0.02, 0.87), viewport=True, font_size=fs, color="black"
                )
            self.texts.append(texts)
            self._camera(lo, hi, W / n / H)

    # geometry builders (a new PolyData each frame, copied into the persistent mesh)
    def _tube(self, d: _Drawn):
        poly = self.pv.PolyData(d.points.copy(), lines=d.lines)
        if d.scalars is not None:
            poly.point_data["value"] = d.scalars
        return poly.tube(radius=self.radius, n_sides=16, capping=False)

    def _surface(self, d: _Drawn):
        poly = self.pv.PolyData(d.points.copy(), faces=d.faces)
        if d.scalars is not None:
            poly.point_data["value"] = d.scalars
        return poly

    def _segments(self, d: _Drawn, r):
        return self.pv.PolyData(d.points.copy(), lines=d.lines).tube(radius=r, n_sides=12)

    def _spheres(self, d: _Drawn, r):
        pv = self.pv
        sphere = pv.Sphere(radius=r, theta_resolution=16, phi_resolution=16)
        return pv.PolyData(d.vert_points.copy()).glyph(geom=sphere, scale=False, orient=False)

    def _camera(self, lo, hi, aspect):
        # leave the right of the view for the colour bar, the top and bottom for text
        x0, x1, y0, y1 = 0.03, self.bar_x - 0.04, 0.09, 0.84 if self.labelled else 0.90
        w, h = hi - lo
        scale = max(h / (2 * (y1 - y0)), w / (2 * (x1 - x0) * aspect))
        cx, cy = (lo + hi) / 2
        fx = cx - ((x0 + x1) / 2 - 0.5) * 2 * scale * aspect
        fy = cy - ((y0 + y1) / 2 - 0.5) * 2 * scale
        pl = self.plotter
        pl.camera_position = [(fx, fy, 10 * self.size), (fx, fy, 0.0), (0.0, 1.0, 0.0)]
        pl.enable_parallel_projection()
        pl.camera.parallel_scale = scale

    @property
    def n_frames(self) -> int:
        return len(self.series[0].times)

    def render(self, i: int) -> np.ndarray:
        """Image of frame ``i``, shape (H, W, 3), uint8."""
        for c, ser in enumerate(self.series):
            j = int(self.index[c][i])
            for name, d in self.drawn[c][j].items():
                m = self.meshes[c].get(name)
                if m is None:
                    raise InputError(f"{ser.label}: body {name!r} appears after the first frame")
                if d.kind == "mesh":
                    m["surface"].copy_from(self._surface(d))
                elif d.kind == "flexible":
                    m["tube"].copy_from(self._tube(d))
                    m["ref"].points = d.reference
                elif d.kind == "rigid":
                    if "lines" in m:
                        m["lines"].copy_from(self._segments(d, self.radius * 1.5))
                    if "verts" in m:
                        m["verts"].copy_from(self._spheres(d, 2.4 * self.radius))
            label = f"t = {ser.times[j]:.{self.tdigits}f} s"
            angle = _drive_angle(self.drawn[c][j])
            if angle is not None:
                label += f"   {angle[0]} angle {angle[1]:5.1f} deg"
            self.time_text[c].SetInput(label)
        self.plotter.render()
        return np.asarray(self.plotter.screenshot(return_img=True))

    def text_boxes(self) -> dict:
        """Where the frame's texts and colour bar are, after ``render``.

        Returns
        -------
        dict
            ``{(view, name): (x0, y0, x1, y1)}`` [pixels from the window's lower
            left corner]: each text actor's box (``time``, ``magnification``,
            ``label``, ``bar title``) and, as ``colour bar``, the frame the
            scalar bar draws its bar and tick labels in.
        """
        out = {}
        for c, (texts, ren) in enumerate(zip(self.texts, self.plotter.renderers)):
            for name, actor in texts.items():
                if not actor.GetInput():
                    continue
                bb = [0.0] * 4
                actor.GetBoundingBox(ren, bb)  # relative to the actor's anchor
                ax, ay = actor.GetPositionCoordinate().GetComputedDisplayValue(ren)
                out[c, name] = (ax + bb[0], ay + bb[2], ax + bb[1], ay + bb[3])
        if self.bar is not None:
            ren = self.plotter.renderers[len(self.texts) - 1]
            x0, y0 = self.bar.GetPositionCoordinate().GetComputedDisplayValue(ren)
            x1, y1 = self.bar.GetPosition2Coordinate().GetComputedDisplayValue(ren)
            out[len(self.texts) - 1, "colour bar"] = (x0, y0, x1, y1)
        return out

    def close(self):
        self.plotter.close()
