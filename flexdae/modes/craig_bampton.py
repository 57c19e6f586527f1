"""The Craig-Bampton set: fixed-interface normal modes plus constraint modes
(Craig & Bampton 1968).
"""

from __future__ import annotations

import numpy as np

from flexdae.errors import ModeSetError
from flexdae.fem.beam import Beam, condensation_basis
from flexdae.modes.basis import ModeSet, _finish
from flexdae.modes.kinds import _constraint, _normal_modes
from flexdae.modes.linalg import _Problem
from flexdae.modes.structure import (
    FREE,
    SIMPLY_SUPPORTED,
    _check_structure,
    check_frame,
    check_restrained,
    reference_dofs,
)

__all__ = ["craig_bampton"]


def craig_bampton(
    structure, interface, n_normal: int | None = None, *, reference=SIMPLY_SUPPORTED
) -> ModeSet:
    """Craig-Bampton set: fixed-interface normal modes plus constraint modes.

    The normal modes are computed with the reference DOFs *and* the interface
    DOFs held; one constraint mode per interface DOF (Craig & Bampton 1968).

    Parameters
    ----------
    structure : Beam or structure (``flexdae.modes.structure``)
    interface : list of DOF names
        E.g. ``["5x", "5y"]`` on a beam, ``["A.x", "A.y", "B.x", "B.y"]`` on a mesh.
    n_normal : int or None
        Number of fixed-interface normal modes; None (default): all of them, so
        that the set spans every DOF that the reference conditions leave free
        (the space of ``"Nodal"``, in modal coordinates whose frequencies a
        ``FlexibleBody`` can tell apart: ``quasi_static_above``).
    reference : str or list of DOF names
        As in ``mode_set`` (a list for a structure that is not a beam).
    """
    _check_structure("craig_bampton", structure)
    example = "['5x']" if isinstance(structure, Beam) else "['A.x', 'A.y']"
    if isinstance(interface, str) or not isinstance(interface, list | tuple) or not interface:
        raise ModeSetError(
            f"craig_bampton: interface must be a non-empty list of DOF names like {example}, "
            f"got {interface!r}"
        )
    if n_normal is not None and (
        isinstance(n_normal, bool | np.bool_)
        or not isinstance(n_normal, int | np.integer)
        or n_normal < 0
    ):
        raise ModeSetError(
            f"craig_bampton: n_normal must be an integer >= 0 or None, got {n_normal!r}"
        )
    if isinstance(reference, str) and reference == FREE:
        raise ModeSetError(
            "craig_bampton: reference='free' is for free-free normal modes "
            "(mode_set(structure, 'kN', reference='free')); a Craig-Bampton set's "
            "constraint modes need reference conditions that hold the structure"
        )
    fixed = reference_dofs(structure, reference)
    check_restrained(structure, fixed)
    check_frame(structure, fixed)
    idx = [structure.dof(d) for d in interface]
    if len(set(idx)) != len(idx):
        raise ModeSetError(f"craig_bampton: interface {list(interface)} repeats a DOF")
    p_fixed = _Problem(structure, tuple(sorted(set(fixed) | set(idx))))
    if n_normal is None:
        n_normal = _mass_dofs(p_fixed)
    Phi, _ = _normal_modes(p_fixed, n_normal)
    p = _Problem(structure, fixed)
    cols = [Phi] + [_constraint(p, d, [o for o in idx if o != d])[:, None] for d in idx]
    labels = [f"N{j + 1}" for j in range(n_normal)] + [f"C({p.name(d)})" for d in idx]
    return _finish(f"CB{n_normal}N", structure, fixed, np.hstack(cols), labels)


def _mass_dofs(p: _Problem) -> int:
    """How many normal modes the problem has: its free DOFs with mass (after the
    condensation of massless ones)."""
    if p.sparse:
        return int(np.count_nonzero(np.asarray(abs(p.M).sum(axis=1)).ravel()))
    return condensation_basis(p.K, p.M).shape[1]
