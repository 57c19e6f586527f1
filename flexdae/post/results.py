"""Simulation results as plain data, with named views.

A ``Results`` holds arrays over output times and the little geometry needed
to turn them into node positions, deformations and joint reactions, so it can
be saved, loaded and post-processed without the model. It imports no solver
and no plotting library (h5py only when saving or loading).

A ``Results`` is immutable: a frozen dataclass whose arrays are read-only
(``results.q[0, 0] = 1`` raises ValueError); views return new arrays.

HDF5 schema (``Results.save``; h5py)::

    /                     attrs: schema_version (int), status, success, message,
                                 formulation, flexdae_version, options (JSON),
                                 stats (JSON)
    /t                    (T,)        output times [s]
    /q, /v, /a            (T, nq)     coordinates, velocities, accelerations
    /lam                  (T, nc)     multipliers (from the index-1 system)
    /mu                   (T, nc)     GGL multipliers (GGL only)
    /layout               attrs: coord_names, row_names (JSON lists)
    /bodies/<name>        attrs: slice (start, stop), kind, labels (JSON),
                                 beam_theory (optional: flexible bodies whose
                                 theory was recorded)
                          Psi (ndof, m), x0 (n,) for flexible bodies;
                          mesh bodies also y0 (n,), cells (n_cells, k) and
                          attrs node_dofs (2), cell_type (meshio name)
    /joints/<name>        attrs: slice, bodies (JSON list)
    /joints/<name>/<body>/force (T, 2) global force ON <body> BY the joint [N]
    /joints/<name>/<body>/moment (T,) couple ON <body> [N m]
    /drift/position, /drift/velocity  (T,) max |Phi|, max |Phi_q v + Phi_t|
    /energy/kinetic, strain, potential (T,) [J]

Every array of length T above is a time series: chunked and resizable
(``maxshape`` None along T), so that a run can append its outputs as it goes.

Files written as a run goes (``ResultsWriter``; ``simulate(..., save=path)``,
``flexdae run --out``). The root attributes ``complete`` (bool) and ``rows``
(int) say what a file holds: while the run is going ``complete`` is false and
only the first ``rows`` rows of every time series are valid (the datasets may
be longer: a row is counted once it and the file's metadata are flushed to
disk), ``status`` is ``interrupted`` and ``message`` says the file is in
progress. Each append flushes the file (HDF5 ``H5Fflush``, then ``fsync``),
so a process killed at any moment (kill -9, out of memory) leaves a file that
opens and holds every output up to its last flush; ``load`` reads it as
INTERRUPTED results. When the run ends, whatever its status, the writer cuts
the time series to ``rows``, writes the status, message, statistics and
options, and sets ``complete``: true means every output the run computed is
in the file (``status`` says whether it reached t_end). ``segments`` (JSON, a
list of ``{t_start, t_reached, status, steps, wall_time}``) records each run
that wrote the file: more than one when a run was resumed into it.

Files written before ``status`` existed are loaded with the status their
``success`` attribute implies (REACHED_T_END or SOLVER_FAILURE).

Schema versions. ``save`` writes ``SCHEMA_VERSION`` as the root attribute
``schema_version``; ``load`` reads the versions in ``SUPPORTED_SCHEMA_VERSIONS``
and raises ``ResultsFileError`` for any other (a newer flexdae's file says so):

=======  ====================================================================
version  contents
=======  ====================================================================
1        The layout above without ``complete`` and ``rows``: every row of
         every time series is valid. ``status`` may be absent (files older
         than it; see above). Files written before ``schema_version``
         existed have this same layout and no attribute: a missing
         ``schema_version`` is read as version 1, and the layout is then
         checked like any version 1 file (a required dataset or attribute
         missing is an error).
2        Version 1 plus ``complete``, ``rows`` and ``segments``: only the
         first ``rows`` rows are valid (a reader of version 1 would read a
         file in progress wrongly, hence the new version).
=======  ====================================================================

A new version is needed when a reader of the old one would misread the file
(a dataset renamed, re-shaped or given other units); an added optional item
that old readers ignore does not need one.

``load`` raises ``ResultsFileError`` (a ``FlexdaeError``), naming the file and
the problem, for a path that does not exist, a file that is not HDF5, a
truncated file, a missing required dataset, group or attribute, an array of
the wrong shape, or an unsupported schema version; never a bare h5py, OSError
or KeyError.
"""

from __future__ import annotations

import enum
import json
import math
import os
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp

from flexdae.errors import InputError, ModelError, ResultsFileError

SCHEMA_VERSION = 2
"""The ``schema_version`` that ``Results.save`` writes (table in the module docstring)."""

SUPPORTED_SCHEMA_VERSIONS = (1, 2)
"""The schema versions ``Results.load`` reads."""


class Status(enum.StrEnum):
    """How a run ended; a ``str`` (``Status.DIVERGED == "diverged"``).

    REACHED_T_END
        The integration reached t_end.
    SOLVER_FAILURE
        IDA stopped (step limit, error test or Newton failures, ...).
    DIVERGED
        A flexible body's deflection exceeded ``divergence_bound`` x its length.
    CALLBACK_ERROR
        An exception was raised while evaluating the model (a force law, a
        motion) or in the progress callback.
    INTERRUPTED
        SIGINT or SIGTERM stopped the run (``flexdae.solve.interrupts``); also
        the status of a file whose run is still going or was killed
        (``complete`` false in the module docstring).
    """

    REACHED_T_END = "reached_t_end"
    SOLVER_FAILURE = "solver_failure"
    DIVERGED = "diverged"
    CALLBACK_ERROR = "callback_error"
    INTERRUPTED = "interrupted"


def _frozen(a):
    """A read-only array (a view of ``a`` when it is already an ndarray of floats)."""
    if a is None:
        return None
    if sp.issparse(a):  # a sparse "Nodal" mesh set's translations: kept sparse
        return sp.csr_array(a)
    a = np.asarray(a)
    if a.flags.writeable:
        a = a.view()
        a.flags.writeable = False
    return a


@dataclass(frozen=True)
class BodyInfo:
    """What results keep of a body: its slice in q and, if flexible, its nodal basis.

    Attributes
    ----------
    name : str
    slice : slice
        The body's coordinates [x, y, theta, q_f...] in q.
    kind : {"rigid", "flexible"}
    Psi : ndarray, shape (ndof, m), or None
        Nodal DOFs (x, y, rotation per node, body frame) per unit elastic coordinate.
    x0 : ndarray, shape (n_nodes,), or None
        Undeformed node abscissae in the body frame [m].
    labels : tuple of str
        Names of the elastic coordinates.
    beam_theory : {"linear", "von-karman", "exact"} or None
        The flexible body's elastic energy (``FlexibleBody.beam_theory``), which
        gives the nodal DOFs their meaning at large deflections (nodal rotations
        are slopes for von Karman, section angles for the exact theory); None if
        not recorded (``Results.with_beam_theories``).
    node_dofs : int
        Rows of Psi per node: 3 for a beam (x, y, rotation), 2 for a mesh body
        (x, y; Psi is then the mesh nodes' translations, ``ModeSet.translations``).
    y0 : ndarray, shape (n_nodes,), or None
        Undeformed node ordinates in the body frame [m] (mesh bodies; beams: 0).
    cells : ndarray, shape (n_cells, k), or None
        A mesh body's cells (0-based node indices), of meshio type ``cell_type``.
    cell_type : str or None
    """

    name: str
    slice: slice
    kind: str  # "rigid" or "flexible"
    Psi: np.ndarray | None = None  # (ndof, m)
    x0: np.ndarray | None = None  # (n_nodes,)
    labels: tuple = ()
    beam_theory: str | None = None
    node_dofs: int = 3
    y0: np.ndarray | None = None
    cells: np.ndarray | None = None
    cell_type: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "Psi", _frozen(self.Psi))
        object.__setattr__(self, "x0", _frozen(self.x0))
        object.__setattr__(self, "y0", _frozen(self.y0))
        object.__setattr__(self, "cells", _frozen(self.cells))
        object.__setattr__(self, "labels", tuple(self.labels))

    def translations(self, u: np.ndarray) -> np.ndarray:
        """Node translations (..., n_nodes, 2) of nodal DOF vectors u (..., ndof)."""
        k = self.node_dofs
        return np.stack([u[..., 0::k], u[..., 1::k]], axis=-1)

    @property
    def reference_positions(self) -> np.ndarray:
        """Undeformed node positions in the body frame, shape (n_nodes, 2) [m]."""
        y0 = np.zeros_like(self.x0) if self.y0 is None else self.y0
        return np.column_stack([self.x0, y0])

    @classmethod
    def of_modes(cls, name: str, sl: slice, modes) -> BodyInfo:
        """The record of a flexible body with mode set ``modes`` (a beam's or a mesh's)."""
        if modes.is_beam:
            return cls(name, sl, "flexible", modes.Psi, modes.structure.x, modes.labels)
        X = modes.reference_positions
        mesh = modes.structure.fe.mesh
        return cls(
            name,
            sl,
            "flexible",
            modes.translations,
            X[:, 0],
            modes.labels,
            node_dofs=2,
            y0=X[:, 1],
            cells=mesh.cells,
            cell_type=mesh.cell_type,
        )


STABILITY_HINT_STEPS = 5000  # below this many steps the hint is not worth a line


VELOCITY_DRIFT_WARN = 10.0  # index 3: a note when the relative velocity drift exceeds this x rtol


def index3_warning(stats: dict, rtol: float) -> str:
    """The a-posteriori note of an index-3 run whose integrated velocities missed their
    constraints by more than ``VELOCITY_DRIFT_WARN`` x rtol (relative to the run's
    largest velocity; ``stats["velocity_drift_relative"]``), or "".

    Index 3 error-tests the positions only: IDA neither tests nor converges the
    velocities and multipliers, so a run can end with positions, velocities and
    reactions far less accurate than rtol and say nothing; the drift of the
    integrated velocities is the cheap symptom (tests/test_index3_honest.py)."""
    rel = stats.get("velocity_drift_relative")
    if rel is None or not rel > VELOCITY_DRIFT_WARN * rtol:
        return ""
    return (
        f"index 3 did not control the velocities: the integrated ones miss the velocity "
        f"constraints by {rel:.2e} of the largest velocity ({rel / rtol:.0f} x rtol). Index 3 "
        "error-tests the positions only, so positions, velocities and reactions may be much "
        "less accurate than rtol (the reported velocities are projected onto the constraints "
        "and the reactions recomputed from them); formulation='ggl' controls them"
    )


def stability_hint(stats: dict, options: dict) -> str:
    """A line for ``Results.summary`` when the step looks bound by stability, not rtol.

    BDF orders 3-5 keep an undamped mode of frequency w stable only while h w stays
    below about 0.5 (``flexdae.solve.ida``): when a run took many steps of mean size h
    with h w_max between 0.1 and 1 (w_max: ``stats["stiffest_frequency"]``) at
    max_order above 2, the stiffest elastic mode, not the tolerance, set the step.
    Empty otherwise, and for results that lack those statistics."""
    w = stats.get("stiffest_frequency", 0.0) or 0.0
    h = stats.get("mean_step", np.nan)
    steps = stats.get("steps") or 0
    order = options.get("max_order", 5)
    hw = w * h
    if order <= 2 or steps < STABILITY_HINT_STEPS or not 0.1 <= hw <= 1.0:
        return ""
    return (
        f"note: {steps} steps of mean {h:.2e} s, h w_max = {hw:.2f} for the stiffest "
        f"elastic mode ({w / (2 * np.pi):.3g} Hz): BDF orders 3-5 are stable only for h w "
        "below ~0.5, so that mode, not rtol, set the step (a looser rtol will not help); "
        "max_order=2 is A-stable and lets rtol set it, often faster for nodal rods at "
        "rtol >= 1e-4 (docs/benchmarks/exact_beams.md)"
    )


@dataclass(frozen=True)
class Results:
    """Output of ``simulate``: scipy-like (status, success, message, t, ...) plus views.

    Attributes
    ----------
    status : Status
        How the run ended; test it rather than parse ``message``.
    message : str
    formulation : str
    t : ndarray, shape (T,) [s]
    q, v, a : ndarray, shape (T, nq)
        Generalized coordinates, velocities [m, rad, modal units] and accelerations.
    lam : ndarray, shape (T, nc)
        Lagrange multipliers recomputed at each output time from the index-1
        system at the integrated (q, v) (IDA does not error-control them).
    mu : ndarray or None
        GGL stabilizing multipliers (should stay ~0).
    coord_names, row_names : tuple of str
    bodies : dict[str, BodyInfo]
    joints : dict[str, dict]
        ``{"slice": slice, "bodies": {body: {"force": (T, 2), "moment": (T,)}}}``.
    drift : dict[str, ndarray]
        ``position``: max |Phi| [m or rad]; ``velocity``: max |Phi_q v + Phi_t|
        of the integrated velocities (index 3: before their projection, solve/ida.py).
    energy : dict[str, ndarray]
        ``kinetic``, ``strain``, ``potential`` [J].
    stats : dict
        steps (step attempts, rejected ones included), residual_calls,
        jacobian_calls, wall_time [s] (the integration), build_time, post_time,
        last_step [s], backend, linsolver, ...
    options : dict
        The options of the run.
    success : bool
        ``status == Status.REACHED_T_END`` (a property).
    """

    status: Status
    message: str
    formulation: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    lam: np.ndarray
    mu: np.ndarray | None
    coord_names: tuple
    row_names: tuple
    bodies: dict
    joints: dict
    drift: dict
    energy: dict
    stats: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)

    def __post_init__(self):
        try:
            status = Status(self.status)
        except ValueError:
            raise InputError(
                f"Results: status must be one of {[s.value for s in Status]}, got {self.status!r}"
            ) from None
        put = object.__setattr__
        put(self, "status", status)
        for k in ("t", "q", "v", "a", "lam", "mu"):
            put(self, k, _frozen(getattr(self, k)))
        put(self, "coord_names", tuple(self.coord_names))
        put(self, "row_names", tuple(self.row_names))
        put(self, "drift", {k: _frozen(x) for k, x in self.drift.items()})
        put(self, "energy", {k: _frozen(x) for k, x in self.energy.items()})
        joints = {}
        for name, j in self.joints.items():
            per = {
                b: {"force": _frozen(fm["force"]), "moment": _frozen(fm["moment"])}
                for b, fm in j["bodies"].items()
            }
            joints[name] = {"slice": j["slice"], "bodies": per}
        put(self, "joints", joints)
        put(self, "bodies", dict(self.bodies))
        put(self, "stats", dict(self.stats))
        put(self, "options", dict(self.options))

    @property
    def success(self) -> bool:
        """Whether the run reached t_end."""
        return self.status is Status.REACHED_T_END

    # -- views ------------------------------------------------------------------
    def _body(self, name) -> BodyInfo:
        try:
            return self.bodies[name]
        except KeyError:
            raise ModelError(
                f"results have no body {name!r} (bodies: {sorted(self.bodies)})"
            ) from None

    def coordinates(self, body: str) -> dict:
        """``{"x", "y", "theta", "qf"}`` of a body's frame over time."""
        s = self._body(body).slice
        q = self.q[:, s]
        return {"x": q[:, 0], "y": q[:, 1], "theta": q[:, 2], "qf": q[:, 3:]}

    def velocities(self, body: str) -> dict:
        """``{"x", "y", "theta", "qf"}`` rates of a body's frame coordinates over time
        [m/s, rad/s, and the elastic coordinates' units per s]."""
        s = self._body(body).slice
        v = self.v[:, s]
        return {"x": v[:, 0], "y": v[:, 1], "theta": v[:, 2], "qf": v[:, 3:]}

    def nodal_displacements(self, body: str) -> np.ndarray:
        """Full nodal DOF vector u = Psi q_f (body frame), shape (T, ndof)."""
        b = self._body(body)
        if b.kind != "flexible":
            raise ModelError(f"body {body!r} is rigid: it has no nodes")
        return self.q[:, b.slice][:, 3:] @ b.Psi.T

    def with_beam_theories(self, theories: dict) -> Results:
        """A copy whose flexible bodies record their beam theory (``BodyInfo.beam_theory``).

        Parameters
        ----------
        theories : dict[str, str]
            ``{flexible body: "linear" | "von-karman" | "exact"}``, e.g.
            ``{b.name: b.beam_theory for b in model.bodies if isinstance(b, FlexibleBody)}``.

        Raises
        ------
        ModelError
            A name that is not a flexible body of these results.
        InputError
            A theory that is not one of the three.
        """
        from flexdae.modes.stiffening import THEORIES

        bodies = dict(self.bodies)
        for name, theory in theories.items():
            if self._body(name).kind != "flexible":
                raise ModelError(f"with_beam_theories: body {name!r} is rigid")
            if theory not in THEORIES:
                raise InputError(
                    f"with_beam_theories: body {name!r}: beam theory must be one of "
                    f"{THEORIES}, got {theory!r}"
                )
            bodies[name] = replace(bodies[name], beam_theory=theory)
        return replace(self, bodies=bodies)

    def deformation(self, body: str, node: int | None = None) -> np.ndarray:
        """Node translations in the body frame [m].

        Parameters
        ----------
        body : str
            A flexible body.
        node : int, optional
            A node number, 1..n, as in the joints' ``(body, node)`` and the DOF
            names (``"3y"``): node 1 is the beam's first node, a mesh body's node
            k the mesh's ``points[k - 1]``.

        Returns
        -------
        ndarray, shape (T, n_nodes, 2), or (T, 2) with ``node``
            Without ``node`` the node axis is in node order, so node k is
            ``[:, k - 1]`` (numpy counts from 0); ``deformation(body, node=k)``
            says it by number.
        """
        u = self._body(body).translations(self.nodal_displacements(body))
        return u if node is None else u[:, self._node_index(body, node)]

    def node_positions(self, body: str, node: int | None = None) -> np.ndarray:
        """Global node positions [m], shape (T, n_nodes, 2), or (T, 2) for the node
        numbered ``node`` (1..n; see ``deformation``)."""
        b = self._body(body)
        c = self.coordinates(body)
        s = self.deformation(body) + b.reference_positions[None]
        ct, st = np.cos(c["theta"])[:, None], np.sin(c["theta"])[:, None]
        X = c["x"][:, None] + ct * s[..., 0] - st * s[..., 1]
        Y = c["y"][:, None] + st * s[..., 0] + ct * s[..., 1]
        xy = np.stack([X, Y], axis=-1)
        return xy if node is None else xy[:, self._node_index(body, node)]

    def _node_index(self, body: str, node) -> int:
        """The position on the node axis of node number ``node`` (1..n)."""
        n = self._body(body).x0.size
        if isinstance(node, bool) or not isinstance(node, int | np.integer) or not 1 <= node <= n:
            raise ModelError(
                f"body {body!r}: node {node!r} does not exist; nodes are numbered 1..{n} "
                "(as in the joints' (body, node) and the DOF names)"
            )
        return int(node) - 1

    def reaction(self, joint: str, on: str | None = None, frame: str = "global") -> np.ndarray:
        """Force ON body ``on`` BY joint ``joint``, shape (T, 2) [N].

        Parameters
        ----------
        on : str, optional
            Body the force acts on; default the joint's first body.
        frame : {"global", "body"} or a body name
            ``"body"`` expresses it in the frame of ``on``.
        """
        jb = self._joint(joint)
        on = on or next(iter(jb))
        if on not in jb:
            raise ModelError(f"joint {joint!r} does not act on body {on!r} (it acts on {list(jb)})")
        f = jb[on]["force"]
        if frame == "global":
            return f.copy()
        th = self.coordinates(on if frame == "body" else frame)["theta"]
        c, s = np.cos(th), np.sin(th)
        return np.stack([c * f[:, 0] + s * f[:, 1], -s * f[:, 0] + c * f[:, 1]], axis=-1)

    def reaction_moment(self, joint: str, on: str | None = None) -> np.ndarray:
        """Couple ON body ``on`` BY the joint about +Z, shape (T,) [N m]."""
        jb = self._joint(joint)
        on = on or next(iter(jb))
        return jb[on]["moment"].copy()

    def _joint(self, joint):
        try:
            return self.joints[joint]["bodies"]
        except KeyError:
            raise ModelError(
                f"results have no joint {joint!r} (joints: {sorted(self.joints)})"
            ) from None

    def multipliers(self, joint: str) -> np.ndarray:
        return self.lam[:, self.joints[joint]["slice"]]

    @property
    def total_energy(self) -> np.ndarray:
        return self.energy["kinetic"] + self.energy["strain"] + self.energy["potential"]

    def summary(self) -> str:
        s = self.stats
        lines = [
            f"{'success' if self.success else 'FAILED'} ({self.status.value}): {self.message}",
            f"formulation {self.formulation}, {len(self.t)} outputs to t = {self.t[-1]:.6g} s",
            f"steps {s.get('steps')}, residual calls {s.get('residual_calls')}, "
            f"jacobian calls {s.get('jacobian_calls')}, wall time {s.get('wall_time', 0):.3f} s",
        ]
        if s.get("accepted_steps") is not None:  # IDA's own counters (solve.ida_native)
            lines.append(
                f"IDA: {s['accepted_steps']} accepted steps, {s['error_test_failures']} error-test "
                f"and {s['convergence_failures']} convergence failures, last order "
                f"{s['last_order']}"
            )
        lines += [
            f"max drift: position {self.drift['position'].max():.2e}, "
            f"velocity {self.drift['velocity'].max():.2e}",
        ]
        if s.get("quasi_static_modes"):  # FlexibleBody quasi_static_above
            lines.append(
                "quasi-static modes: "
                + ", ".join(f"{name} {n}" for name, n in s["quasi_static_modes"].items())
                + f" (the highest dynamic frequency {s['stiffest_frequency'] / (2 * np.pi):.4g} Hz)"
            )
        note = index3_warning(s, float(self.options.get("rtol", 1e-6)))
        hint = stability_hint(s, self.options)
        return "\n".join(lines + [x for x in (note, hint) if x])

    # -- files --------------------------------------------------------------------
    def save(self, path) -> None:
        """Write the schema in the module docstring to an HDF5 file (complete)."""
        writer = ResultsWriter.create(path, self)
        try:
            writer.append(self)
            writer.finish(self)
        finally:
            writer.close()

    @classmethod
    def concatenate(cls, parts) -> Results:
        """One Results of consecutive runs of a model, e.g. a run and its resumption.

        Parameters
        ----------
        parts : sequence of Results
            In time order, each starting where the one before ends (a first row at
            the previous part's last time, as a resumed run has, is dropped); all
            of the same model (coordinate and constraint names) and formulation.

        Returns
        -------
        Results
            The rows of all parts; status, message, stats and options of the last.
        """
        parts = list(parts)
        if not parts:
            raise InputError("Results.concatenate: no results given")
        first, last = parts[0], parts[-1]
        keep = [first]
        for prev, part in zip(parts[:-1], parts[1:]):
            if (part.coord_names, part.row_names, part.formulation) != (
                first.coord_names,
                first.row_names,
                first.formulation,
            ):
                raise InputError(
                    "Results.concatenate: the parts are not of one model and formulation "
                    "(coordinate or constraint names, or formulation, differ)"
                )
            skip = 1 if part.t.size and prev.t.size and part.t[0] == prev.t[-1] else 0
            if part.t.size > skip and prev.t.size and part.t[skip] <= prev.t[-1]:
                raise InputError(
                    f"Results.concatenate: a part starts at t = {part.t[skip]:g} s, not after "
                    f"the end of the one before ({prev.t[-1]:g} s)"
                )
            keep.append(_rows(part, slice(skip, None)))
        series = [dict(_series(p)) for p in keep]
        joined = {k: np.concatenate([s[k] for s in series]) for k in series[0]}
        return _with_series(last, joined)

    @classmethod
    def load(cls, path) -> Results:
        """Read a file written by ``save`` (any of ``SUPPORTED_SCHEMA_VERSIONS``).

        Raises
        ------
        ResultsFileError
            The path does not exist, is not an HDF5 file, is truncated or
            malformed, or has another schema version (module docstring).
        """
        return _read(path, cls._from_h5)

    @classmethod
    def _from_h5(cls, r: _Reader) -> Results:
        """Results from an open file (version checked first, then each required item)."""
        h = r.h
        r.check_version()
        r.check_rows()
        bodies = {}
        for name, g in r.group(h, "bodies").items():
            a, b = r.attr(g, "slice")
            kind = str(r.attr(g, "kind"))
            flexible = kind == "flexible" or "Psi" in g  # then Psi and x0 are required
            bodies[name] = BodyInfo(
                name,
                slice(int(a), int(b)),
                kind,
                r.dataset(g, "Psi") if flexible else None,
                r.dataset(g, "x0") if flexible else None,
                tuple(r.json_attr(g, "labels")),
                str(g.attrs["beam_theory"]) if "beam_theory" in g.attrs else None,
                int(g.attrs.get("node_dofs", 3)),
                r.dataset(g, "y0") if "y0" in g else None,
                r.dataset(g, "cells") if "cells" in g else None,
                str(g.attrs["cell_type"]) if "cell_type" in g.attrs else None,
            )
        joints = {}
        for name, g in r.group(h, "joints").items():
            a, b = r.attr(g, "slice")
            per = {}
            for bn in r.json_attr(g, "bodies"):
                gb = r.group(g, bn)
                per[bn] = {"force": r.series(gb, "force"), "moment": r.series(gb, "moment")}
            joints[name] = {"slice": slice(int(a), int(b)), "bodies": per}
        if "status" in h.attrs:
            raw = str(h.attrs["status"])
            try:
                status = Status(raw)
            except ValueError:
                raise r.fail(
                    f"attribute 'status' of / is {raw!r}, not one of {[s.value for s in Status]}"
                ) from None
        else:  # written before status existed
            ok = bool(r.attr(h, "success"))
            status = Status.REACHED_T_END if ok else Status.SOLVER_FAILURE
        arrays = {k: r.series(h, k) for k in ("t", "q", "v", "a", "lam")}
        arrays["mu"] = r.series(h, "mu") if "mu" in h else None
        r.check_shapes(arrays)
        lay = r.group(h, "layout")
        drift, energy = r.group(h, "drift"), r.group(h, "energy")
        for g, keys in ((drift, ("position", "velocity")), (energy, _ENERGY_KEYS)):
            for k in keys:
                r.series(g, k)  # required
        return cls(
            status=status,
            message=str(r.attr(h, "message")),
            formulation=str(r.attr(h, "formulation")),
            **arrays,
            coord_names=tuple(r.json_attr(lay, "coord_names")),
            row_names=tuple(r.json_attr(lay, "row_names")),
            bodies=bodies,
            joints=joints,
            drift={k: r.series(drift, k) for k in drift},
            energy={k: r.series(energy, k) for k in energy},
            stats=r.json_attr(h, "stats"),
            options=r.json_attr(h, "options"),
        )

    def to_csv(self, path, columns: dict) -> None:
        """Write ``t`` and the given named arrays (each shape (T,)) as CSV."""
        names = list(columns)
        data = np.column_stack([self.t] + [np.asarray(columns[n]) for n in names])
        np.savetxt(
            path, data, delimiter=",", header=",".join(["t"] + names), comments="", fmt="%.12g"
        )


_ENERGY_KEYS = ("kinetic", "strain", "potential")


def _series(res: Results):
    """``(path, array)`` of every time series of ``res`` (module docstring), file order."""
    for k in ("t", "q", "v", "a", "lam"):
        yield k, getattr(res, k)
    if res.mu is not None:
        yield "mu", res.mu
    for name, j in res.joints.items():
        for bname, fm in j["bodies"].items():
            yield f"joints/{name}/{bname}/force", fm["force"]
            yield f"joints/{name}/{bname}/moment", fm["moment"]
    for grp in ("drift", "energy"):
        for k, val in getattr(res, grp).items():
            yield f"{grp}/{k}", val


def _with_series(res: Results, series: dict) -> Results:
    """``res`` with its time series replaced by ``series`` (paths of ``_series``)."""
    joints = {
        name: {
            "slice": j["slice"],
            "bodies": {
                b: {
                    "force": series[f"joints/{name}/{b}/force"],
                    "moment": series[f"joints/{name}/{b}/moment"],
                }
                for b in j["bodies"]
            },
        }
        for name, j in res.joints.items()
    }
    return replace(
        res,
        **{k: series[k] for k in ("t", "q", "v", "a", "lam")},
        mu=series.get("mu"),
        joints=joints,
        drift={k: series[f"drift/{k}"] for k in res.drift},
        energy={k: series[f"energy/{k}"] for k in res.energy},
    )


def _rows(res: Results, rows: slice) -> Results:
    """The rows ``rows`` of ``res`` (views)."""
    return _with_series(res, {k: x[rows] for k, x in _series(res)})


def _chunk_rows(width: int) -> int:
    """Rows per HDF5 chunk of a time series of ``width`` numbers per row (~256 kB)."""
    return int(max(16, min(4096, 32768 // max(width, 1))))


class ResultsWriter:
    """A results file written as the run goes (module docstring, "Files written as a
    run goes").

    ``create(path, head)`` writes the parts of ``head`` that do not change over time
    (layout, bodies, joints) and empty time series, marked in progress;
    ``append(chunk)`` adds the rows of a Results of the same run and flushes the file
    to disk; ``finish(final)`` cuts the series to the rows written, records
    ``final``'s status, message, stats and options and marks the file complete;
    ``close()`` closes it as it is (after an abort: the file keeps its last flush).
    ``resume(path, after)`` reopens a file to append the rows after time ``after``.
    """

    def __init__(self, h, path: str):
        self.h = h
        self.path = path
        self.part = None  # the temporary name of a new file until its first rows are in
        self.rows = int(h.attrs.get("rows", 0))
        self.segments = json.loads(h.attrs.get("segments", "[]"))

    @classmethod
    def create(cls, path, head: Results) -> ResultsWriter:
        """A new file (an existing one is replaced) for the run of ``head``.

        It is made under a temporary name beside ``path`` and renamed to it once its
        layout and first rows are flushed (``append``): a process killed while HDF5
        lays out the file (measured: 1 of 30 kill -9 at random times landed there and
        left an unreadable 96-byte file) leaves no ``path`` rather than a broken or an
        empty one."""
        import h5py

        from flexdae import __version__

        name = os.fspath(path)
        part = os.path.join(os.path.dirname(name), f".{os.path.basename(name)}.part")
        h = h5py.File(part, "w")
        try:
            h.attrs["schema_version"] = SCHEMA_VERSION
            h.attrs["formulation"] = head.formulation
            h.attrs["flexdae_version"] = __version__
            h.attrs["options"] = json.dumps(head.options, default=str)
            h.attrs["stats"] = json.dumps(head.stats, default=float)
            for key, x in _series(head):
                shape = (0, *x.shape[1:])
                width = int(np.prod(x.shape[1:], dtype=int))
                h.create_dataset(
                    key,
                    shape=shape,
                    maxshape=(None, *x.shape[1:]),
                    chunks=(_chunk_rows(width), *x.shape[1:]),
                    dtype="f8",
                )
            lay = h.require_group("layout")
            lay.attrs["coord_names"] = json.dumps(list(head.coord_names))
            lay.attrs["row_names"] = json.dumps(list(head.row_names))
            gb = h.create_group("bodies")
            for bname, b in head.bodies.items():
                g = gb.create_group(bname)
                g.attrs["slice"] = (b.slice.start, b.slice.stop)
                g.attrs["kind"] = b.kind
                g.attrs["labels"] = json.dumps(list(b.labels))
                if b.beam_theory is not None:
                    g.attrs["beam_theory"] = b.beam_theory
                if b.Psi is not None:
                    g["Psi"] = b.Psi.toarray() if sp.issparse(b.Psi) else b.Psi
                    g["x0"] = b.x0
                if b.node_dofs != 3:
                    g.attrs["node_dofs"] = b.node_dofs
                for key in ("y0", "cells"):
                    if getattr(b, key) is not None:
                        g[key] = getattr(b, key)
                if b.cell_type is not None:
                    g.attrs["cell_type"] = b.cell_type
            gj = h.require_group("joints")
            for jname, j in head.joints.items():
                g = gj.require_group(jname)
                g.attrs["slice"] = (j["slice"].start, j["slice"].stop)
                g.attrs["bodies"] = json.dumps(list(j["bodies"]))
            for grp in ("drift", "energy"):
                h.require_group(grp)
            writer = cls(h, name)
            writer.part = part
            writer._mark_running(float(head.t[0]) if head.t.size else math.nan)
            return writer
        except BaseException:
            h.close()
            raise

    @classmethod
    def resume(cls, path, after: float, head: Results) -> ResultsWriter:
        """Reopen ``path`` to append the rows after time ``after`` [s].

        The file must be of the run of ``head`` (same coordinates, constraints and
        formulation) and hold a row at ``after``; rows after it (a killed run's
        datasets past ``rows``, or outputs beyond the resumed state) are dropped.

        Raises
        ------
        ResultsFileError
            The file cannot be read, is of another model, or has no row at ``after``.
        """
        import h5py

        back = _Peeked(**peek(path))  # checks the file; its t is cut to the valid rows
        name = os.fspath(path)
        if (back.coord_names, back.row_names, back.formulation) != (
            head.coord_names,
            head.row_names,
            head.formulation,
        ):
            raise _file_error(
                name,
                "is of another model or formulation than the resumed run (coordinate or "
                "constraint names, or formulation, differ): resume into a new file",
            )
        hits = np.flatnonzero(back.t == after)
        if hits.size != 1:
            raise _file_error(
                name,
                f"has no output at t = {after!r} s, where the run resumes (its outputs end "
                f"at t = {back.t[-1]:.9g} s)",
            )
        rows = int(hits[0]) + 1
        h = h5py.File(name, "r+")
        try:
            writer = cls(h, name)
            writer.rows = rows
            writer._mark_running(after)
            return writer
        except BaseException:
            h.close()
            raise

    def _mark_running(self, t_start: float) -> None:
        h = self.h
        h.attrs["schema_version"] = SCHEMA_VERSION
        h.attrs["complete"] = False
        h.attrs["rows"] = self.rows
        h.attrs["status"] = Status.INTERRUPTED.value
        h.attrs["success"] = False
        self.segments.append({"t_start": t_start, "status": "running"})
        h.attrs["segments"] = json.dumps(self.segments, default=float)
        self._set_message()
        self.flush()

    def _set_message(self) -> None:
        t = self.h["t"]
        last = float(t[self.rows - 1]) if self.rows else math.nan
        self.h.attrs["message"] = (
            f"incomplete: {self.rows} outputs to t = {last:.9g} s, written by a run that is "
            "still going or was killed (the file holds the outputs to its last flush)"
        )

    def append(self, chunk: Results) -> None:
        """Add the rows of ``chunk`` (after those written) and flush the file to disk."""
        n = chunk.t.size
        if not n:
            return
        h = self.h
        for key, x in _series(chunk):
            ds = h[key]
            if ds.shape[0] < self.rows + n:
                ds.resize(self.rows + n, axis=0)
            ds[self.rows : self.rows + n] = x
        self.rows += n
        h.attrs["rows"] = self.rows
        self._set_message()
        self.flush()
        self._born()

    def _born(self) -> None:
        """A new file takes its name (the open file keeps its descriptor)."""
        if self.part is not None:
            os.replace(self.part, self.path)
            self.part = None

    def flush(self) -> None:
        """HDF5's flush, then the operating system's (fsync), so a crash keeps it."""
        self.h.flush()
        try:
            os.fsync(self.h.id.get_vfd_handle())
        except (OSError, TypeError, ValueError):  # a driver without a file descriptor
            pass

    def finish(self, final: Results) -> None:
        """Cut the series to the rows written and record how the run ended."""
        h = self.h
        for key in list(_series_keys(h)):
            if h[key].shape[0] != self.rows:
                h[key].resize(self.rows, axis=0)
        h.attrs["status"] = final.status.value
        h.attrs["success"] = final.success
        h.attrs["message"] = final.message
        h.attrs["options"] = json.dumps(final.options, default=str)
        h.attrs["stats"] = json.dumps(final.stats, default=float)
        seg = self.segments[-1]
        seg.update(
            t_reached=float(final.t[-1]) if final.t.size else math.nan,
            status=final.status.value,
            steps=final.stats.get("steps"),
            wall_time=final.stats.get("wall_time"),
        )
        h.attrs["segments"] = json.dumps(self.segments, default=float)
        h.attrs["complete"] = True
        self.flush()
        self._born()

    def close(self) -> None:
        if self.h.id.valid:
            self.h.close()


@dataclass(frozen=True)
class _Peeked:
    formulation: str
    coord_names: tuple
    row_names: tuple
    t: np.ndarray
    complete: bool
    status: str


def _series_keys(h):
    """The paths of the time series in an open file (every dataset as long as /t or
    resizable along its first axis)."""
    out = []

    def visit(name, obj):
        import h5py

        if isinstance(obj, h5py.Dataset) and obj.maxshape and obj.maxshape[0] is None:
            out.append(name)

    h.visititems(visit)
    return out


def _file_error(name: str, problem: str) -> ResultsFileError:
    return ResultsFileError(f"results file {name!r} {problem}")


def _read(path, read):
    """``read(_Reader)`` on the results file ``path``; every failure a ResultsFileError."""
    import h5py

    name = os.fspath(path)
    if not os.path.exists(name):
        raise _file_error(name, "does not exist")
    if os.path.isdir(name):
        raise _file_error(name, "is a directory, not a results file")
    try:
        is_hdf5 = h5py.is_hdf5(name)
    except OSError as e:
        raise _file_error(name, f"cannot be read ({e})") from e
    if not is_hdf5:
        raise _file_error(
            name, "is not an HDF5 file (no HDF5 signature); expected a file written by "
            "Results.save (flexdae run writes results.h5)"
        )  # fmt: skip
    try:
        h = h5py.File(name, "r")
    except OSError as e:
        if "truncated" in str(e):
            problem = (
                f"is truncated ({os.path.getsize(name)} bytes; HDF5: {e}): it was cut "
                "short while being written or copied; write it again"
            )
        else:
            problem = f"is not a readable HDF5 file ({e})"
        raise _file_error(name, problem) from e
    with h:
        try:
            return read(_Reader(h, name))
        except ResultsFileError:
            raise
        except (OSError, RuntimeError) as e:  # HDF5 could not read a block
            raise _file_error(name, f"is corrupt or truncated (HDF5: {e})") from e
        except (KeyError, ValueError, TypeError) as e:
            raise _file_error(name, f"is malformed ({type(e).__name__}: {e})") from e


def _peek(r: _Reader) -> dict:
    r.check_version()
    r.check_rows()
    lay = r.group(r.h, "layout")
    return {
        "formulation": str(r.attr(r.h, "formulation")),
        "coord_names": tuple(r.json_attr(lay, "coord_names")),
        "row_names": tuple(r.json_attr(lay, "row_names")),
        "t": r.series(r.h, "t"),
        "complete": bool(r.h.attrs.get("complete", True)),
        "status": str(r.h.attrs.get("status", "")),
    }


def peek(path) -> dict:
    """What a results file is of, without reading its arrays but /t.

    Returns
    -------
    dict
        ``formulation``, ``coord_names``, ``row_names``, ``t`` (the valid output
        times [s]), ``complete`` and ``status`` (module docstring).

    Raises
    ------
    ResultsFileError
        As ``Results.load``.
    """
    return _read(path, _peek)


class _Reader:
    """Required items of an open results file, each missing one an error naming it."""

    def __init__(self, h, name: str):
        self.h = h
        self.name = name
        self.rows = None  # the valid rows of the time series (``rows``; None: all)

    def check_rows(self) -> None:
        """Read ``rows`` (a file written as a run goes; module docstring)."""
        raw = self.h.attrs.get("rows")
        if raw is None:
            return
        if isinstance(raw, bool | np.bool_) or not isinstance(raw, int | np.integer) or raw < 0:
            raise self.fail(f"attribute 'rows' of / is {raw!r}, not a count of rows")
        self.rows = int(raw)

    def series(self, obj, key: str) -> np.ndarray:
        """A time series: its first ``rows`` rows."""
        import h5py

        item = obj.get(key)
        if not isinstance(item, h5py.Dataset):
            what = "missing" if item is None else "not a dataset"
            raise self.fail(f"required dataset {_join(obj.name, key)} is {what}")
        if self.rows is None:
            return item[()]
        if item.ndim == 0 or item.shape[0] < self.rows:
            raise self.fail(
                f"dataset {_join(obj.name, key)} has shape {item.shape}, shorter than the "
                f"T = {self.rows} rows the file says it holds (attribute 'rows')"
            )
        return item[: self.rows]

    def fail(self, problem: str) -> ResultsFileError:
        return _file_error(self.name, f"is malformed: {problem}")

    def check_version(self) -> int:
        """The file's schema version (a missing attribute is version 1), if supported."""
        raw = self.h.attrs.get("schema_version")
        if raw is None:
            return 1  # written before schema_version existed: the version 1 layout
        if isinstance(raw, bool | np.bool_) or not isinstance(raw, int | np.integer):
            raise self.fail(f"attribute 'schema_version' of / is {raw!r}, not an integer")
        version = int(raw)
        if version not in SUPPORTED_SCHEMA_VERSIONS:
            from flexdae import __version__

            n = len(SUPPORTED_SCHEMA_VERSIONS)
            supported = ", ".join(map(str, SUPPORTED_SCHEMA_VERSIONS))
            problem = (
                f"has schema version {version}; flexdae {__version__} reads "
                f"version{'s' if n > 1 else ''} {supported}"
            )
            if version > SCHEMA_VERSION:
                by = self.h.attrs.get("flexdae_version")
                by = f" ({by})" if by and str(by) != __version__ else ""
                problem += (
                    f": the file was written by a newer flexdae{by}; upgrade flexdae to read it"
                )
            raise _file_error(self.name, problem)
        return version

    def attr(self, obj, key: str):
        if key not in obj.attrs:
            raise self.fail(f"required attribute {key!r} of {obj.name} is missing")
        return obj.attrs[key]

    def json_attr(self, obj, key: str):
        raw = self.attr(obj, key)
        try:
            return json.loads(raw)
        except (TypeError, ValueError):
            raise self.fail(f"attribute {key!r} of {obj.name} is not JSON: {raw!r}") from None

    def group(self, obj, key: str):
        import h5py

        item = obj.get(key)
        if not isinstance(item, h5py.Group):
            what = "missing" if item is None else "not a group"
            raise self.fail(f"required group {_join(obj.name, key)} is {what}")
        return item

    def dataset(self, obj, key: str) -> np.ndarray:
        import h5py

        item = obj.get(key)
        if not isinstance(item, h5py.Dataset):
            what = "missing" if item is None else "not a dataset"
            raise self.fail(f"required dataset {_join(obj.name, key)} is {what}")
        return item[()]

    def check_shapes(self, arrays: dict) -> None:
        """/t is (T,); /q, /v, /a are (T, nq); /lam and /mu are (T, nc)."""
        t = arrays["t"]
        if t.ndim != 1:
            raise self.fail(f"dataset /t has shape {t.shape}, expected (T,)")
        nq = arrays["q"].shape[1] if arrays["q"].ndim == 2 else None
        for k in ("q", "v", "a", "lam", "mu"):
            x = arrays[k]
            if x is None:
                continue
            n = nq if k in ("q", "v", "a") else arrays["lam"].shape[-1]
            if x.ndim != 2 or x.shape[0] != t.shape[0] or (n is not None and x.shape[1] != n):
                want = "(T, nq)" if k in ("q", "v", "a") else "(T, nc)"
                raise self.fail(
                    f"dataset /{k} has shape {x.shape}, expected {want} with T = {t.shape[0]} "
                    "(the length of /t)"
                )


def _join(parent: str, key: str) -> str:
    return f"{parent.rstrip('/')}/{key}"
