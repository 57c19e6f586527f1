"""Reading a run's frames for drawing: ``.pvd`` collections, results files, ``Results``.

``load_series(source)`` reads a source into a ``Series``: its output times and,
per time, one ``Shape`` per body (plain arrays: points, segments, cells, data).
A source is a ``.pvd`` file written by ``flexdae.post.export.export_vtu``, a
folder holding exactly one (or a ``results.h5``), a ``Results`` .h5 file, or a
``Results`` object (drawn through ``flexdae.post.export.iter_snapshots``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexdae.errors import InputError

from .checks import require

__all__ = ["MAX_FRAMES", "Series", "Shape", "load_series", "read_pvd"]

# corner nodes of the mesh bodies' cells (meshio names; VTK's node order puts the
# corners first), drawn as flat polygons
CORNERS = {"triangle": 3, "triangle6": 3, "quad": 4, "quad9": 4}


@dataclass
class Shape:
    """One body at one time: points, segments, vertices, data (plain arrays)."""

    name: str
    kind: str  # "flexible", "rigid" or "ground"
    points: np.ndarray  # (p, 3)
    lines: np.ndarray  # (c, 2) point indices
    verts: np.ndarray  # (v,) point indices
    point_data: dict = field(default_factory=dict)
    cell_data: dict = field(default_factory=dict)  # over lines
    faces: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # VTK


@dataclass
class Series:
    """Frames of one run: ``times[i]`` and ``frames[i] = {body name: Shape}``."""

    label: str
    times: np.ndarray
    frames: list


def _kind(name, point_data, faces=()) -> str:
    if "reference_position" in point_data and "rotation" in point_data:
        return "flexible"
    if "reference_position" in point_data and len(faces):
        return "mesh"  # a plane body (flexdae.post.export: its own cells, no rotation)
    if "velocity" in point_data:
        return "rigid"
    return "ground"


def _shape_from_part(part) -> Shape:
    lines = np.zeros((0, 2), dtype=np.int64)
    verts = np.zeros(0, dtype=np.int64)
    polygons = []
    for t, c in part.cells:
        if t == "line":
            lines = np.vstack([lines, c])
        elif t == "vertex":
            verts = np.concatenate([verts, c[:, 0]])
        elif t in CORNERS:
            polygons.append(np.asarray(c)[:, : CORNERS[t]])
    faces = _faces(polygons)
    kind = "mesh" if len(faces) else part.kind
    return Shape(
        part.name,
        kind,
        part.points,
        lines,
        verts,
        dict(part.point_data),
        dict(part.cell_data),
        faces,
    )


def _faces(polygons) -> np.ndarray:
    """Flat VTK faces [n, i0, ..., n, j0, ...] of corner-index arrays (c, n)."""
    out = [np.column_stack([np.full(len(c), c.shape[1]), c]).ravel() for c in polygons]
    return np.concatenate(out).astype(np.int64) if out else np.zeros(0, dtype=np.int64)


def _shape_from_vtk(name, mesh) -> Shape:
    pv = require("pyvista")
    cd = mesh.cells_dict
    lines = np.asarray(cd.get(pv.CellType.LINE, np.zeros((0, 2))), dtype=np.int64)
    verts = np.asarray(cd.get(pv.CellType.VERTEX, np.zeros((0, 1))), dtype=np.int64)[:, 0]
    polygons = [
        np.asarray(cd[ct], dtype=np.int64)[:, :n]
        for ct, n in (
            (pv.CellType.TRIANGLE, 3),
            (pv.CellType.QUADRATIC_TRIANGLE, 3),
            (pv.CellType.QUAD, 4),
            (pv.CellType.BIQUADRATIC_QUAD, 4),
        )
        if ct in cd
    ]
    faces = _faces(polygons)
    pdata = {k: np.asarray(mesh.point_data[k]) for k in mesh.point_data}
    cdata = {}
    if len(verts) == 0:
        cdata = {k: np.asarray(mesh.cell_data[k]) for k in mesh.cell_data}
    kind = _kind(name, pdata, faces)
    return Shape(name, kind, np.asarray(mesh.points, float), lines, verts, pdata, cdata, faces)


def read_pvd(path) -> list[tuple[float, int, str, Path]]:
    """``(time, part, name, file)`` of every DataSet of a .pvd, file made absolute."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        raise InputError(f"{path}: not a readable .pvd collection ({e})") from None
    coll = root.find("Collection")
    if coll is None:
        raise InputError(f"{path}: no <Collection> element; not a .pvd file")
    out = []
    for i, ds in enumerate(coll.findall("DataSet")):
        part = int(ds.get("part", 0))
        name = ds.get("name") or f"part{part}"
        if "file" not in ds.attrib:
            raise InputError(f"{path}: DataSet {i} has no file attribute")
        out.append((float(ds.get("timestep", 0.0)), part, name, path.parent / ds.get("file")))
    if not out:
        raise InputError(f"{path}: the collection is empty")
    return out


def _find_pvd(folder: Path) -> Path:
    pvds = sorted(folder.glob("*.pvd"))
    if len(pvds) == 1:
        return pvds[0]
    if not pvds:
        h5 = folder / "results.h5"
        if h5.exists():
            return h5
        raise InputError(
            f"{folder}: no .pvd collection and no results.h5 here; export one with "
            "`flexdae run CASE --out DIR --export vtu`"
        )
    raise InputError(f"{folder}: several .pvd files ({[p.name for p in pvds]}); name one")


MAX_FRAMES = 600  # default frame budget: ``every=None`` keeps at most this many times


def _auto_every(every, n_times: int) -> int:
    return max(1, -(-n_times // MAX_FRAMES)) if every is None else every


def load_series(
    source, *, every: int | None = None, beams=None, geometry=None, label=None
) -> Series:
    """Read the frames of a source (see the module docstring) into memory.

    Parameters
    ----------
    source : path-like or flexdae.Results
    every : int or None
        Keep every ``every``-th time of the source; None: the smallest step
        that keeps at most MAX_FRAMES times.
    beams, geometry : dict, optional
        Passed to ``flexdae.post.export.snapshot`` for .h5 and ``Results`` sources.
    label : str, optional
        Name shown over the run in side-by-side videos.
    """
    from flexdae import Results
    from flexdae.post.export import _check_every, iter_snapshots

    results = None
    if isinstance(source, Results):
        results, default_label = source, "run"
    else:
        path = Path(source)
        if not path.exists():
            raise InputError(f"animation source {str(path)!r} does not exist")
        if path.is_dir():
            path = _find_pvd(path)
        default_label = path.parent.name if path.stem in ("results", "motion") else path.stem
        if path.suffix in (".h5", ".hdf5"):
            results = Results.load(path)
        elif path.suffix != ".pvd":
            raise InputError(f"animation source {str(path)!r}: expected a .pvd, .h5 or a folder")
    label = label or default_label
    if results is not None:
        every = _check_every(_auto_every(every, len(results.t)))
        times, frames = [], []
        for _, t, parts in iter_snapshots(results, beams=beams, geometry=geometry, every=every):
            times.append(t)
            frames.append({n: _shape_from_part(p) for n, p in parts.items()})
        return Series(label, np.array(times), frames)
    pv = require("pyvista")
    entries = read_pvd(path)
    all_times = sorted({e[0] for e in entries})
    times = all_times[:: _check_every(_auto_every(every, len(all_times)))]
    keep = set(times)
    by_time = {t: [] for t in times}
    for e in sorted(entries, key=lambda e: (e[0], e[1])):
        if e[0] in keep:
            by_time[e[0]].append(e)
    cache = {}
    frames = []
    for t in times:
        frame = {}
        for _, _, name, file in by_time[t]:
            if file not in cache:
                if not file.exists():
                    raise InputError(f"{path}: the collection names {file}, which does not exist")
                cache[file] = _shape_from_vtk(name, pv.read(file))
            frame[name] = cache[file]  # the ground file is shared by all times
        frames.append(frame)
    return Series(label, np.array(times), frames)
