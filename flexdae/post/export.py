"""Deformed meshes over time: element forces, snapshots, VTU + PVD files.

The last stage of the pipeline and the only flexdae module that imports
meshio (lazily, in the writer). It turns a ``Results`` into one small mesh
per body per output time:

* a flexible beam is a polyline through its finite-element nodes (the full FE
  mesh also for modal bodies: u = Psi q_f gives every nodal DOF), with point
  and cell data (below); a mesh body (plane continuum) is its own mesh, its
  cells of the mesh's type, with the point data below but ``rotation`` and, in
  place of the beam's cell data, ``stress`` (n, 3) sigma_xx, sigma_yy, sigma_xy
  and ``von_mises`` (n,) [Pa], in the body frame, nodal averages over the cells
  (``PlaneElastic.stress``);
* a rigid body is the polyline of the body-frame points given in
  ``geometry[name]`` (or several polylines), by default one vertex at its
  frame origin;
* the ground is ``geometry["ground"]`` (global points), if given.

Point data of a flexible body (the body frame is the FFRF frame; the beam is
straight along body x)::

    displacement         (n, 3) elastic nodal translation u_j, body frame, z = 0 [m]
    displacement_global  (n, 3) A(theta) u_j, the same vector in global axes [m];
                         points + (k - 1) * displacement_global magnifies the
                         deformation k times
    rotation             (n,)   elastic nodal rotation [rad]
    reference_position   (n, 3) R + A s0_j, the undeformed node carried by the frame [m]
    velocity             (n, 3) r_j' = R' + B s_j theta' + A u_j' (global) [m/s]
    node                 (n,)   the node's number 1..n, as joints and DOF names count
                         (VTK's point ids count from 0)

Cell data of a flexible body (one value per element; sign convention below),
in the beam theory of the body (``beams_from_model`` hands the exporter each
body's ``FlexibleBody.stiffening``; a plain ``Beam`` means the linear theory)::

    axial_force          N  [N]    > 0 tension
    shear_force          V  [N]    V = dM/dx = (M(Le) - M(0)) / l
    bending_moment_start M(0) [N m]  at the element's first node
    bending_moment_end   M(Le) [N m] at its second node
    max_bending_stress   max(|M(0)|, |M(Le)|) c / I [Pa]   (c = section.depth)
    max_normal_stress    |N| / A + max_bending_stress [Pa] (outer fibre)

Sign convention: element end forces f = dU_e/du_e, the gradient of the
element's elastic energy in the body's theory (the forces ON the element BY
its nodes, body axes, DOFs u1 v1 r1 u2 v2 r2; ``BeamEnergy.element_end_forces``
evaluates the element function of the energy and the DAE, so there is one
strain measure): linear f = k_e u_e. They are resolved in the element's axes
(``element_axes``: the body axes for linear and von Karman, the chord for the
exact theory), direction (c, s) and length l: N = c f[3] + s f[4];
M = EI w'' (positive sagging: the +y fibre in compression, the -y fibre in
tension), so M(0) = -f[2], M(Le) = f[5], V = (M(Le) - M(0)) / l. So
linear: N = EA u' (= f[3] = -f[0]), V = f[1] = -f[4]; von Karman:
N = EA (u'_e + mean_e v'^2/2), the element's membrane strain as the energy
takes it (its mean; also with ``membrane="pointwise"``, the element's mean
axial force), and V the shear across the element's chord to first order
(f[1] is the body-y force, which also carries N v'); exact: the
co-rotational element's local axial force EA eps and end moments (what
``cr_element`` writes), V across the chord. The end forces are exact for an
element loaded only at its nodes, as with the lumped mass matrix (inertia,
gravity and point loads all act at nodes); with the consistent mass the
element's own distributed inertia is not in them and the moments are the
nodal-load approximation.

A rigid body's point data: ``velocity`` (R' + B s theta') [m/s]. Files::

    outdir/<name>.pvd                    ParaView collection: one DataSet per
                                         (time, body), part = body index,
                                         name = body name
    outdir/<name>/<body>_<k:06d>.vtu     k = output index in Results.t
    outdir/<name>/ground.vtu             referenced at every time
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from flexdae.errors import FlexdaeError, InputError, ModelError
from flexdae.fem.beam import Beam
from flexdae.fem.plane import PlaneElastic
from flexdae.modes.stiffening import BeamEnergy

logger = logging.getLogger(__name__)

__all__ = [
    "DependencyError",
    "Part",
    "beams_from_model",
    "case_drawing",
    "element_forces",
    "export_case",
    "export_vtu",
    "iter_snapshots",
    "snapshot",
    "write_pvd",
]

GROUND = "ground"


class DependencyError(FlexdaeError, ImportError):
    """An optional package needed for this output is not installed."""


@dataclass(frozen=True)
class Part:
    """One body's mesh at one time, as plain arrays (no meshio).

    Attributes
    ----------
    name : str
    kind : {"flexible", "rigid", "ground"}
    points : ndarray, shape (p, 3) [m]
        Global positions, z = 0.
    cells : list of (str, ndarray)
        ``("line", (c, 2))`` segments or ``("vertex", (c, 1))`` points.
    point_data, cell_data : dict[str, ndarray]
        Cell data arrays run over the concatenated cells in order.
    """

    name: str
    kind: str
    points: np.ndarray
    cells: list
    point_data: dict = field(default_factory=dict)
    cell_data: dict = field(default_factory=dict)


# -- element forces --------------------------------------------------------------------
def element_forces(beam: Beam | BeamEnergy, u: np.ndarray) -> dict[str, np.ndarray]:
    """Internal forces of every element from the elastic nodal displacements.

    Parameters
    ----------
    beam : flexdae.fe.Beam or flexdae.modes.stiffening.BeamEnergy
        A ``Beam``: the linear theory (f = k_e u_e). The body's nonlinear
        energy (``FlexibleBody.stiffening``: ``VonKarman``, ``ExactBeam``; what
        ``beams_from_model`` returns for such bodies): the forces of that theory.
    u : ndarray, shape (..., ndof)
        Full nodal DOF vectors [u1 v1 r1 u2 v2 r2 ...] in the body frame [m, rad].

    Returns
    -------
    dict of ndarray, each shape (..., elements)
        ``axial_force`` [N], ``shear_force`` [N], ``bending_moment_start``,
        ``bending_moment_end`` [N m], ``max_bending_stress``,
        ``max_normal_stress`` [Pa]; sign convention and the axes of each
        theory in the module docstring (N > 0 tension, M = EI w'' > 0 sagging).
    """
    energy = beam if isinstance(beam, BeamEnergy) else None
    if energy is not None:
        beam = energy.modes.beam
    if not isinstance(beam, Beam):
        raise InputError(
            "element_forces: beam must be a flexdae.Beam (linear theory) or a body's "
            f"BeamEnergy (FlexibleBody.stiffening), got {type(beam).__name__} {beam!r:.60}"
        )
    u = np.asarray(u, dtype=float)
    if u.shape[-1] != beam.ndof:
        raise InputError(
            f"element_forces: u has {u.shape[-1]} DOFs per state, the beam has {beam.ndof} "
            f"({beam.n_nodes} nodes x 3)"
        )
    if energy is None:
        f = u[..., beam.element_dofs()] @ beam.element_stiffness().T  # k_e symmetric
        c, s, length = 1.0, 0.0, beam.element_length  # body axes
    else:
        f = energy.element_end_forces(u)
        c, s, length = energy.element_axes(u)
    sec = beam.section
    axial = c * f[..., 3] + s * f[..., 4]
    m0, m1 = -f[..., 2], f[..., 5]
    bending = np.maximum(np.abs(m0), np.abs(m1)) * sec.depth / sec.second_moment
    return {
        "axial_force": axial,
        "shear_force": (m1 - m0) / length,
        "bending_moment_start": m0,
        "bending_moment_end": m1,
        "max_bending_stress": bending,
        "max_normal_stress": np.abs(axial) / sec.area + bending,
    }


def beams_from_model(model) -> dict[str, Beam | BeamEnergy]:
    """What ``element_forces`` needs of every flexible body of a ``flexdae.Model``.

    ``{body name: Beam}`` for a body of the linear theory, ``{body name:
    BeamEnergy}`` (its ``stiffening``: ``VonKarman`` or ``ExactBeam``, which
    carries the beam as ``.modes.beam``) for the others, so that exported
    forces and stresses follow each body's ``beam_theory``.
    """
    from flexdae.mbs.bodies import FlexibleBody

    out = {}
    for b in model.bodies:
        if isinstance(b, FlexibleBody):
            if not b.modes.is_beam:  # a mesh body: its plane FE model, for the stresses
                out[b.name] = b.modes.structure.fe
            else:
                out[b.name] = b.beam if b.stiffening is None else b.stiffening
    return out


# -- snapshots -------------------------------------------------------------------------
def _rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def _xyz(p2: np.ndarray) -> np.ndarray:
    return np.column_stack([p2, np.zeros(len(p2))])


def _polylines(value, name: str) -> list[np.ndarray]:
    """A geometry entry as a list of (k, 2) point arrays."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is not None and arr.ndim == 2:
        lines = [arr]
    elif arr is not None and arr.ndim == 3:
        lines = list(arr)
    else:
        try:
            lines = [np.asarray(v, dtype=float) for v in value]
        except (TypeError, ValueError):
            lines = []
    if not lines or any(a.ndim != 2 or a.shape[1] != 2 or len(a) == 0 for a in lines):
        raise InputError(
            f"geometry[{name!r}] must be points of shape (k, 2) or a list of such polylines, "
            f"got {value!r}"
        )
    if not all(np.all(np.isfinite(a)) for a in lines):
        raise InputError(f"geometry[{name!r}] must be finite, got {value!r}")
    return lines


def _cells(lines: list[np.ndarray]) -> tuple[np.ndarray, list]:
    """Stacked points and ("line", ...) / ("vertex", ...) blocks of polylines."""
    pts, seg, vert, off = [], [], [], 0
    for a in lines:
        k = len(a)
        pts.append(a)
        if k == 1:
            vert.append([off])
        else:
            seg += [[off + i, off + i + 1] for i in range(k - 1)]
        off += k
    cells = []
    if seg:
        cells.append(("line", np.array(seg, dtype=np.int64)))
    if vert:
        cells.append(("vertex", np.array(vert, dtype=np.int64)))
    return np.vstack(pts), cells


class _Exporter:
    """Per-body arrays over all times, computed once; ``part(name, k)`` slices them."""

    def __init__(self, results, beams=None, geometry=None):
        self.results = results
        beams = dict(beams or {})
        geometry = dict(geometry or {})
        bodies = results.bodies
        for name, beam in beams.items():
            if name not in bodies:
                raise ModelError(f"beams: results have no body {name!r} (bodies: {sorted(bodies)})")
            if bodies[name].kind != "flexible":
                raise ModelError(f"beams: body {name!r} is rigid; give beams of flexible bodies")
            if isinstance(beam, BeamEnergy):
                beam = beam.modes.beam
            if isinstance(beam, PlaneElastic):
                if 2 * beam.n_nodes != bodies[name].Psi.shape[0]:
                    raise ModelError(
                        f"beams[{name!r}]: mesh {beam.mesh.name!r} has {beam.n_nodes} nodes, "
                        f"the body {bodies[name].Psi.shape[0] // 2}: not the mesh of this run"
                    )
                continue
            if not isinstance(beam, Beam):
                raise InputError(
                    f"beams[{name!r}] must be a flexdae.Beam or the body's BeamEnergy "
                    f"(beams_from_model), got {beam!r}"
                )
            if beam.ndof != bodies[name].Psi.shape[0]:
                raise ModelError(
                    f"beams[{name!r}] has {beam.ndof} DOFs, the body's mode matrix "
                    f"{bodies[name].Psi.shape[0]}: not the beam of this run"
                )
        for name in geometry:
            if name == GROUND and name not in bodies:
                continue
            if name not in bodies:
                raise ModelError(
                    f"geometry: results have no body {name!r} (bodies: {sorted(bodies)}; "
                    f"use {GROUND!r} for ground points)"
                )
            if bodies[name].kind == "flexible":
                raise ModelError(
                    f"geometry[{name!r}]: body {name!r} is flexible and drawn from its FE nodes"
                )
        self.beams = beams
        self.geometry = {k: _polylines(v, k) for k, v in geometry.items()}
        self._cache = {}

    def _flex(self, name):
        if name in self._cache:
            return self._cache[name]
        r, b = self.results, self.results.bodies[name]
        sl = b.slice
        th, w = r.q[:, sl][:, 2], r.v[:, sl][:, 2]
        R, Rd = r.q[:, sl][:, :2], r.v[:, sl][:, :2]
        u = r.nodal_displacements(name)  # (T, ndof)
        ud = r.v[:, sl][:, 3:] @ b.Psi.T
        d, dd = b.translations(u), b.translations(ud)  # (T, n, 2)
        s0 = b.reference_positions
        s = d + s0[None]
        A = np.moveaxis(np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]), -1, 0)
        As = np.einsum("tij,tnj->tni", A, s)
        Ad = np.einsum("tij,tnj->tni", A, d)
        # B s theta' = A Itilde s theta' ; Itilde (x, y) = (-y, x)
        Bs = np.stack([-As[..., 1], As[..., 0]], axis=-1) * w[:, None, None]
        data = {
            "pos": R[:, None, :] + As,
            "displacement": d,
            "displacement_global": Ad,
            "reference_position": R[:, None, :] + np.einsum("tij,nj->tni", A, s0),
            "velocity": Rd[:, None, :] + Bs + np.einsum("tij,tnj->tni", A, dd),
        }
        if b.node_dofs == 3:
            data["rotation"] = u[:, 2::3]
        fe = self.beams.get(name)
        if isinstance(fe, PlaneElastic):  # nodal stresses of the plane body, body frame
            sig = np.empty(d.shape[:2] + (3,))
            vm = np.empty(d.shape[:2])
            for i in range(d.shape[0]):
                sig[i], vm[i] = fe.stress(d[i].reshape(-1))
            data["stress"], data["von_mises"] = sig, vm
        elif fe is not None:
            data["cells"] = element_forces(fe, u)
        self._cache[name] = data
        return data

    def part(self, name: str, k: int) -> Part:
        r = self.results
        if name == GROUND and name not in r.bodies:
            pts, cells = _cells(self.geometry[GROUND])
            return Part(GROUND, "ground", _xyz(pts), cells)
        b = r.bodies[name]
        if b.kind == "flexible":
            d = self._flex(name)
            n = d["pos"].shape[1]
            if b.cells is not None:  # a mesh body: its own cells
                cells = [(b.cell_type, np.asarray(b.cells, dtype=np.int64))]
            else:
                seg = np.column_stack([np.arange(n - 1), np.arange(1, n)]).astype(np.int64)
                cells = [("line", seg)]
            vectors = ("displacement", "displacement_global", "reference_position", "velocity")
            pdata = {key: _xyz(d[key][k]) for key in vectors}
            for key in ("rotation", "stress", "von_mises"):
                if key in d:
                    pdata[key] = d[key][k].copy()
            pdata["node"] = np.arange(1.0, n + 1.0)
            cdata = {key: val[k].copy() for key, val in d.get("cells", {}).items()}
            return Part(name, "flexible", _xyz(d["pos"][k]), cells, pdata, cdata)
        c = r.coordinates(name)
        lines = self.geometry.get(name, [np.zeros((1, 2))])
        s, cells = _cells(lines)
        sl = b.slice
        A = _rot(c["theta"][k])
        As = s @ A.T
        R, Rd, w = r.q[k, sl][:2], r.v[k, sl][:2], r.v[k, sl][2]
        vel = Rd[None, :] + w * np.column_stack([-As[:, 1], As[:, 0]])
        return Part(name, "rigid", _xyz(R[None, :] + As), cells, {"velocity": _xyz(vel)})

    def names(self) -> list[str]:
        names = list(self.results.bodies)
        if GROUND in self.geometry and GROUND not in self.results.bodies:
            names.append(GROUND)
        return names


def _drawing_of(model, beams) -> dict | None:
    """``beams`` with every flexible body of ``model`` added (``beams_from_model``);
    the entries of ``beams`` win."""
    if model is None:
        return beams
    if not hasattr(model, "bodies"):
        raise InputError(f"model must be a flexdae.Model (the run's), got {model!r:.80}")
    return {**beams_from_model(model), **(beams or {})}


def snapshot(results, k: int, *, model=None, beams=None, geometry=None) -> dict[str, Part]:
    """All bodies (and the ground) at output index ``k`` as ``Part`` objects.

    Parameters
    ----------
    results : flexdae.Results
    k : int
        Index into ``results.t``.
    model : flexdae.Model, optional
        The run's model: gives every flexible body's entry of ``beams``
        (``beams_from_model``), so beams get element forces and mesh bodies
        stresses without naming them.
    beams : dict[str, flexdae.Beam, BeamEnergy or PlaneElastic], optional
        Per flexible body: its beam, or its nonlinear energy for bodies of the
        von Karman or exact theory (see ``element_forces``), or a mesh body's
        ``PlaneElastic`` (``stress``, ``von_mises``); without a body's entry
        its forces or stresses are not computed.
    geometry : dict[str, array_like], optional
        ``{rigid body: body-frame points (k, 2)}`` drawn as a polyline (or a
        list of polylines); ``"ground"``: global points.
    """
    ex = _Exporter(results, _drawing_of(model, beams), geometry)
    return {name: ex.part(name, k) for name in ex.names()}


def iter_snapshots(results, *, model=None, beams=None, geometry=None, every: int = 1):
    """Yield ``(k, t_k, {name: Part})`` for every ``every``-th output time (``model``,
    ``beams``, ``geometry`` as in ``snapshot``)."""
    every = _check_every(every)
    ex = _Exporter(results, _drawing_of(model, beams), geometry)
    names = ex.names()
    for k in range(0, len(results.t), every):
        yield k, float(results.t[k]), {n: ex.part(n, k) for n in names}


def _check_every(every) -> int:
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise InputError(f"every must be a positive integer, got {every!r}")
    return int(every)


# -- files -----------------------------------------------------------------------------
def _safe(name: str) -> str:
    return re.sub(r"[^\w.-]", "_", name)


def _meshio():
    try:
        import meshio
    except ImportError as e:
        raise DependencyError(
            f"VTU export needs meshio ({e}): "
            "`pip install 'flexdae[export]'` or `pip install meshio`"
        ) from None
    return meshio


def _to_meshio(part: Part):
    meshio = _meshio()

    cell_data = {}
    if part.cell_data:
        # only flexible bodies carry cell data, and they have one "line" block
        cell_data = {k: [np.asarray(v, dtype=float)] for k, v in part.cell_data.items()}
    return meshio.Mesh(
        part.points,
        [(t, c) for t, c in part.cells],
        point_data={k: np.asarray(v, dtype=float) for k, v in part.point_data.items()},
        cell_data=cell_data,
    )


def write_pvd(path, datasets) -> Path:
    """Write a ParaView collection file.

    Parameters
    ----------
    path : path-like
    datasets : iterable of (time, part, name, file)
        ``file`` relative to the .pvd's folder.
    """
    path = Path(path)
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "  <Collection>",
    ]
    for t, part, name, file in datasets:
        lines.append(
            f'    <DataSet timestep="{float(t)!r}" group="" part="{int(part)}" '
            f"name={quoteattr(str(name))} file={quoteattr(str(file))}/>"
        )
    lines += ["  </Collection>", "</VTKFile>", ""]
    path.write_text("\n".join(lines))
    return path


def export_vtu(
    results,
    outdir,
    *,
    model=None,
    beams: dict | None = None,
    geometry: dict | None = None,
    every: int = 1,
    name: str = "motion",
) -> Path:
    """Write every ``every``-th output time as VTU files plus a ``.pvd`` collection.

    Parameters
    ----------
    results : flexdae.Results
    outdir : path-like
        Created if missing; gets ``<name>.pvd`` and the folder ``<name>/``.
    model : flexdae.Model, optional
        The run's model: element forces of its beams and stresses of its mesh
        bodies (``beams_from_model(model)``; see ``snapshot``).
    beams : dict[str, flexdae.Beam, BeamEnergy or PlaneElastic], optional
        The same per body, given one by one (entries win over ``model``'s).
    geometry : dict[str, array_like], optional
        Rigid-body polylines in body coordinates and ``"ground"`` in global
        coordinates (see ``snapshot``).
    every : int
        Export output indices 0, every, 2 every, ...
    name : str
        Stem of the collection file and of the VTU folder.

    Returns
    -------
    Path
        The ``.pvd`` file; open it in ParaView or with ``viz.animate``.
    """
    _meshio()
    outdir = Path(outdir)
    sub = outdir / _safe(name)
    sub.mkdir(parents=True, exist_ok=True)
    datasets, ground_file, count = [], None, 0
    for k, t, parts in iter_snapshots(
        results, model=model, beams=beams, geometry=geometry, every=every
    ):
        for i, (bname, part) in enumerate(parts.items()):
            if part.kind == "ground":
                if ground_file is None:
                    ground_file = f"{sub.name}/{GROUND}.vtu"
                    _to_meshio(part).write(outdir / ground_file)
                file = ground_file
            else:
                file = f"{sub.name}/{_safe(bname)}_{k:06d}.vtu"
                _to_meshio(part).write(outdir / file)
            datasets.append((t, i, bname, file))
        count += 1
    pvd = write_pvd(outdir / f"{_safe(name)}.pvd", datasets)
    logger.info("wrote %d time steps to %s", count, pvd)
    return pvd


def case_drawing(module, params: dict) -> tuple[dict | None, dict | None]:
    """Beams and geometry of a case: ``module.build(**params)``, ``module.GEOMETRY``.

    ``GEOMETRY`` may be a dict (as in ``export_vtu``) or a callable
    ``GEOMETRY(**params)`` returning one; both are optional.
    """
    beams = beams_from_model(module.build(**params)) if hasattr(module, "build") else None
    geometry = getattr(module, "GEOMETRY", None)
    if callable(geometry):
        geometry = geometry(**params)
    return beams, geometry


def export_case(results, module, params: dict, outdir, *, every: int = 1) -> Path:
    """Export a case's run with the beams and geometry of ``case_drawing``.

    Parameters
    ----------
    results : flexdae.Results
    module : module
        A case module (``cases.slider_crank``) with ``build(**params)`` and
        optionally ``GEOMETRY``.
    params : dict
        The run's parameters.
    outdir : path-like
    every : int

    Returns
    -------
    Path
        ``outdir/motion.pvd``.
    """
    beams, geometry = case_drawing(module, params)
    return export_vtu(results, outdir, beams=beams, geometry=geometry, every=every)
