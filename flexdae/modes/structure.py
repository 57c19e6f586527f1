"""The structure a mode set is built on, and its reference conditions.

Besides a ``flexdae.fem.beam.Beam``, every function of ``flexdae.modes`` takes
any object that provides

- ``ndof`` (int) and ``mass`` (``"consistent"`` or ``"lumped"``);
- ``dof(name) -> int`` (ModeSetError for an unknown name) and
  ``dof_name(i) -> str``, e.g. ``"A.y"`` or ``"17x"``;
- ``stiffness()``, ``mass_matrix()``: shape (ndof, ndof), ndarray or
  scipy.sparse;
- ``rigid_modes()``: shape (ndof, 3), the x translation, y translation and
  rotation by 1 rad about the origin in the structure's DOFs;
- ``mesh_mass()`` (2N, 2N), ``mesh_positions()`` (2N,) [m] and ``T``
  (2N, ndof): the mesh-level mass matrix and node coordinates, interleaved
  [u_0x, u_0y, u_1x, ...], and the map u_mesh = T z from the structure's
  DOFs (``Invariants.from_mass_matrix``);
- ``point_rows(where) -> (s0 (2,), S (2, ndof))``: a material point's
  reference position [m] and the rows giving its displacement
  (``ModeSet.point_matrix``).

``flexdae.fem.coupling.CoupledModel`` (a plane mesh with interpolation
points) is one. The reference conditions are the DOFs held to define the body
frame (``reference_dofs``); they must remove the structure's rigid motion
(``check_restrained``).
"""

from __future__ import annotations

import difflib
import re

import numpy as np
import scipy.sparse as sp

from flexdae.errors import ModeSetError
from flexdae.fem.beam import Beam, dof_name

_NODE_DOF = re.compile(r"^(\d+)([xy])$")

__all__ = [
    "CANTILEVER",
    "FREE",
    "PROTOCOL",
    "SIMPLY_SUPPORTED",
    "check_frame",
    "check_restrained",
    "reference_dofs",
    "rigid_basis",
]

SIMPLY_SUPPORTED = "simply-supported"


CANTILEVER = "cantilever"
#: no reference conditions: the free-free normal modes, M-orthogonal to the rigid motions
FREE = "free"
# B.y held with pins A, B: B slides along the x axis, so A-B must be along it; the
# sine of the angle between the line A-B and that axis allowed
_LINE_TOL = 1e-4


# What mode_set needs of a structure that is not a Beam (module docstring).
PROTOCOL = (
    "ndof",
    "mass",
    "dof",
    "dof_name",
    "stiffness",
    "mass_matrix",
    "rigid_modes",
    "mesh_mass",
    "mesh_positions",
    "T",
    "point_rows",
)


_EXAMPLE_REFERENCE = "['A.x', 'A.y', 'B.y']"


def _check_structure(where: str, structure) -> None:
    """Raise ModeSetError unless ``structure`` is a Beam or has the whole protocol."""
    if isinstance(structure, Beam):
        return
    missing = [a for a in PROTOCOL if not hasattr(structure, a)]
    if missing:
        raise ModeSetError(
            f"{where}: structure must be a flexdae.Beam or an object providing "
            f"{', '.join(PROTOCOL)} (flexdae.modes.structure module docstring), got "
            f"{structure!r:.80} (missing {', '.join(missing)})"
        )


def _namer(structure):
    """The structure's DOF-name function: index -> name such as ``"2y"`` or ``"A.y"``."""
    if isinstance(structure, Beam):
        return dof_name
    return lambda i: str(structure.dof_name(int(i)))


def _what(structure) -> str:
    """What error messages call the structure."""
    return "beam" if isinstance(structure, Beam) else f"structure ({type(structure).__name__})"


def _dof_examples(structure) -> str:
    """A few of a structure's DOF names, for error messages."""
    name, n = _namer(structure), structure.ndof
    shown = [name(i) for i in range(min(n, 3))]
    return ", ".join(shown) + (f", ..., {name(n - 1)}" if n > 3 else "")


def reference_dofs(structure, conditions) -> tuple[int, ...]:
    """Indices of the DOFs held by the body's reference conditions.

    Parameters
    ----------
    structure : Beam or structure (module docstring)
    conditions : str or sequence of DOF names
        ``"simply-supported"`` (node 1 x, y and node n y held: the body x axis
        runs from node 1 to node n, as in the paper), ``"cantilever"`` (node 1
        x, y, r held: the body frame is tangent at node 1), or an explicit list
        such as ``["1x", "1y", "5y"]``. The two names are beam-only: a
        structure that is not a Beam needs the list, e.g.
        ``["A.x", "A.y", "B.y"]`` (named as ``structure.dof`` reads them):
        A fixed, B sliding along the structure's x axis, so the frame's x axis
        is the line A-B only when B lies on the x axis through A
        (``check_frame``; ``PlaneMesh.aligned`` moves a mesh there).
        ``"free"`` (any structure): nothing held, the free-free normal modes
        (``mode_set``).

    Returns
    -------
    tuple of int
        Sorted DOF indices.
    """
    if isinstance(conditions, str) and conditions == FREE:
        return ()
    if not isinstance(structure, Beam):
        if not isinstance(conditions, list | tuple):
            named = conditions in (SIMPLY_SUPPORTED, CANTILEVER)
            beam_only = " names beam nodes (node 1 and node n)" if named else ""
            raise ModeSetError(
                f"reference conditions {conditions!r}{beam_only}: a {_what(structure)} is "
                f"not a beam; give an explicit list of DOF names like {_EXAMPLE_REFERENCE} "
                f"(its DOFs are {_dof_examples(structure)}), or 'free'"
            )
        dofs = tuple(sorted({int(structure.dof(c)) for c in conditions}))
        if len(dofs) != len(list(conditions)):
            raise ModeSetError(f"reference conditions {list(conditions)} repeat a DOF")
        return dofs
    n = structure.n_nodes
    if isinstance(conditions, str):
        if conditions == SIMPLY_SUPPORTED:
            conditions = ["1x", "1y", f"{n}y"]
        elif conditions == CANTILEVER:
            conditions = ["1x", "1y", "1r"]
        else:
            close = difflib.get_close_matches(conditions, [SIMPLY_SUPPORTED, CANTILEVER], n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ModeSetError(
                f"reference conditions {conditions!r}{hint}: use 'simply-supported', "
                f"'cantilever' or a list of DOF names like ['1x', '1y', '{n}y']"
            )
    if not isinstance(conditions, list | tuple):
        raise ModeSetError(
            f"reference conditions {conditions!r}: use 'simply-supported', "
            f"'cantilever' or a list of DOF names like ['1x', '1y', '{n}y']"
        )
    dofs = tuple(sorted({structure.dof(c) for c in conditions}))
    if len(dofs) != len(list(conditions)):
        raise ModeSetError(f"reference conditions {list(conditions)} repeat a DOF")
    return dofs


def _rigid_modes(structure) -> np.ndarray:
    """The structure's rigid-body modes, shape (ndof, 3), checked."""
    R = structure.rigid_modes()
    R = R.toarray() if sp.issparse(R) else np.asarray(R, dtype=float)
    if R.shape != (structure.ndof, 3):
        raise ModeSetError(
            f"{_what(structure)}: rigid_modes() must have shape ({structure.ndof}, 3) "
            f"(x translation, y translation, rotation), got {R.shape}"
        )
    return R


def rigid_basis(structure) -> np.ndarray:
    """The three rigid motions in the structure's DOFs, shape (ndof, 3): unit x and y
    translations and a rotation by 1 rad about the origin (a beam: u_y = x, r = 1 on
    its x axis; another structure: its ``rigid_modes()``)."""
    if not isinstance(structure, Beam):
        return _rigid_modes(structure)
    R = np.zeros((structure.ndof, 3))
    R[0::3, 0] = 1.0
    R[1::3, 1] = 1.0
    R[1::3, 2] = structure.x
    R[2::3, 2] = 1.0
    return R


def check_restrained(structure, fixed) -> None:
    """Raise ModeSetError unless the held DOFs remove the structure's rigid motion.

    A floating frame already describes the body's rigid motion, so its
    deformation basis must not contain any: the three planar rigid-body
    motions (x, y translation, rotation; for a beam about node 1: u_y = x
    theta, r = theta; for another structure its ``rigid_modes()``, each column
    scaled to a largest entry of 1) restricted to the held DOFs must have
    rank 3. Otherwise the body's mass matrix is singular (a normal mode of
    zero frequency duplicates a frame coordinate) and static modes do not
    exist.
    """
    if isinstance(structure, Beam):
        x = structure.x
        R = np.zeros((structure.ndof, 3))
        R[0::3, 0] = 1.0
        R[1::3, 1] = 1.0
        R[1::3, 2] = x / structure.length
        R[2::3, 2] = 1.0 / structure.length
        example = f"'simply-supported' (1x, 1y, {structure.n_nodes}y) or 'cantilever' (1x, 1y, 1r)"
    else:
        R = _rigid_modes(structure)
        scale = np.abs(R).max(axis=0)
        R = R / np.where(scale > 0, scale, 1.0)
    held = list(fixed)
    rank = np.linalg.matrix_rank(R[held], tol=1e-9) if held else 0
    if rank < 3:
        if not isinstance(structure, Beam):
            good = _suggest_reference(structure, held, R)
            example = (
                f"{good} (the x, y of one point and, of a second, the DOF across the line "
                "between them)"
                if good
                else f"the x, y of one point and the y of another: {_EXAMPLE_REFERENCE}"
            )
        free = [
            name
            for name, col in (("x translation", 0), ("y translation", 1), ("rotation", 2))
            if not held or np.abs(R[held][:, col]).max() == 0
        ]
        what = ", ".join(free) if free else "a combination of translation and rotation"
        if not free and not isinstance(structure, Beam):
            what = _free_motion(R[held], scale)
        name = _namer(structure)
        names = ", ".join(name(d) for d in held) or "none"
        raise ModeSetError(
            f"reference conditions ({names}) leave the {_what(structure)} free to move as a "
            f"rigid body ({what}); the body frame already carries that motion, so the mode "
            f"set would be singular. Hold at least 3 DOFs that fix it, e.g. {example}; "
            "or reference='free' for free-free normal modes"
        )


def _free_motion(R_held: np.ndarray, scale: np.ndarray) -> str:
    """The rigid motion the held rows leave free (the null vector of R_held, columns
    scaled by ``scale``), in words: a rotation about a point, or a translation."""
    v = np.linalg.svd(R_held)[2][-1] / np.where(scale > 0, scale, 1.0)
    tx, ty, theta = v
    if abs(theta) * max(1.0, float(np.max(scale[:2]))) > 1e-9 * np.hypot(tx, ty) and theta:
        c = np.array([-ty / theta, tx / theta])
        return f"rotation about {(c.round(9) + 0.0).tolist()}"
    d = np.array([tx, ty]) / np.hypot(tx, ty)
    return f"translation along {d.round(6).tolist()}"


def _owner(structure, i: int):
    """(point, component) of DOF ``i`` of a structure that is not a Beam: ``"A.y"`` ->
    ``("A", "y")``, ``"17x"`` -> ``(17, "x")``; None for a name of neither form."""
    name = str(structure.dof_name(int(i))).strip()
    base, dot, comp = name.rpartition(".")
    if dot and base and comp in ("x", "y", "r"):
        return base, comp
    m = _NODE_DOF.match(name)
    return (int(m.group(1)), m.group(2)) if m else None


def _position(structure, point) -> np.ndarray | None:
    try:
        return np.asarray(structure.point_rows(point)[0], dtype=float)
    except (ModeSetError, TypeError, ValueError):
        return None


def _suggest_reference(structure, held, R) -> list[str] | None:
    """Reference conditions that do fix the structure: x, y of a point P (the held
    one, or the first coupling point) and, of the point Q farthest from P, the
    component across the line P-Q (y if it is nearer the x axis, else x)."""
    names = list(getattr(structure, "point_dof_names", ()) or ())
    points = []
    for i in list(held) + [structure.dof(n) for n in names]:
        own = _owner(structure, i)
        if own and own[1] in "xy" and own[0] not in points:
            points.append(own[0])
    where = {pt: _position(structure, pt) for pt in points}
    where = {pt: x for pt, x in where.items() if x is not None}
    if len(where) < 2:
        return None
    P = next(iter(where))
    Q = max(where, key=lambda q: float(np.linalg.norm(where[q] - where[P])))
    d = where[Q] - where[P]
    across = "y" if abs(d[0]) >= abs(d[1]) else "x"
    suggestion = [f"{P}.x", f"{P}.y", f"{Q}.{across}"]
    try:
        rows = [structure.dof(n) for n in suggestion]
    except ModeSetError:
        return None
    return suggestion if np.linalg.matrix_rank(R[rows], tol=1e-9) == 3 else None


def check_frame(structure, fixed) -> None:
    """Raise ModeSetError if held DOFs ``P.x, P.y, Q.y`` (or ``Q.x``) do not make the
    frame follow the line P-Q.

    Holding Q's y lets Q slide along the structure's x axis: the body frame's
    x axis is then the line P-Q (the simply supported frame of a beam, the
    pinned-pinned frame of a link) only if Q lies on the x axis through P.
    Otherwise the frame turns with a line at an angle to the pins and the
    modes are those of a different support (Q sliding off the line P-Q),
    silently. The same for ``Q.x`` and the y axis. Beams (nodes on the x
    axis) and other patterns of held DOFs are not checked.
    """
    if isinstance(structure, Beam) or len(fixed) != 3:
        return
    owners = [_owner(structure, i) for i in fixed]
    if any(o is None or o[1] == "r" for o in owners):
        return
    by_point: dict = {}
    for pt, comp in owners:
        by_point.setdefault(pt, []).append(comp)
    if len(by_point) != 2:
        return
    (P, cp), (Q, cq) = sorted(by_point.items(), key=lambda kv: -len(kv[1]))
    if sorted(cp) != ["x", "y"]:
        return
    a, b = _position(structure, P), _position(structure, Q)
    if a is None or b is None or not np.linalg.norm(b - a) > 0:
        return
    d = (b - a) / np.linalg.norm(b - a)
    held, along = cq[0], ("x" if cq[0] == "y" else "y")
    off = abs(d[1]) if held == "y" else abs(d[0])
    if off <= _LINE_TOL:
        return
    angle = np.degrees(np.arctan2(d[1], d[0]))
    other = f"{Q}.{along}"
    raise ModeSetError(
        f"reference conditions ({P}.x, {P}.y, {Q}.{held}): holding {Q}.{held} lets {Q} "
        f"slide along the structure's {along} axis, but the line {P}-{Q} from "
        f"{a.round(9).tolist()} to {b.round(9).tolist()} is at {angle:.4g} deg to the x axis, "
        f"so the body frame would not follow the line through {P} and {Q} ({Q} would slide "
        f"off it: the modes of another support). Put {Q} on the {along} axis through {P}: "
        f"mesh.aligned({a.round(9).tolist()}, {b.round(9).tolist()}) before coupling"
        + (f", or hold {other} if {P}-{Q} is nearer the {held} axis" if off > 0.5**0.5 else "")
    )
