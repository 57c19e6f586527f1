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

import numpy as np
import scipy.sparse as sp

from flexdae.errors import ModeSetError
from flexdae.fem.beam import Beam, dof_name

__all__ = ["CANTILEVER", "PROTOCOL", "SIMPLY_SUPPORTED", "check_restrained", "reference_dofs"]

SIMPLY_SUPPORTED = "simply-supported"


CANTILEVER = "cantilever"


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
        ``["A.x", "A.y", "B.y"]`` (named as ``structure.dof`` reads them).

    Returns
    -------
    tuple of int
        Sorted DOF indices.
    """
    if not isinstance(structure, Beam):
        if not isinstance(conditions, list | tuple):
            named = conditions in (SIMPLY_SUPPORTED, CANTILEVER)
            beam_only = " names beam nodes (node 1 and node n)" if named else ""
            raise ModeSetError(
                f"reference conditions {conditions!r}{beam_only}: a {_what(structure)} is "
                f"not a beam; give an explicit list of DOF names like {_EXAMPLE_REFERENCE} "
                f"(its DOFs are {_dof_examples(structure)})"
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
        example = f"the x, y of one point and the y of another: {_EXAMPLE_REFERENCE}"
    held = list(fixed)
    rank = np.linalg.matrix_rank(R[held], tol=1e-9) if held else 0
    if rank < 3:
        free = [
            name
            for name, col in (("x translation", 0), ("y translation", 1), ("rotation", 2))
            if not held or np.abs(R[held][:, col]).max() == 0
        ]
        what = ", ".join(free) if free else "a combination of translation and rotation"
        name = _namer(structure)
        names = ", ".join(name(d) for d in held) or "none"
        raise ModeSetError(
            f"reference conditions ({names}) leave the {_what(structure)} free to move as a "
            f"rigid body ({what}); the body frame already carries that motion, so the mode "
            f"set would be singular. Hold at least 3 DOFs that fix it, e.g. {example}"
        )
