"""Deformation mode sets of a beam or of any planar structure (Craig 1981, ch. 17-19).

Second stage of the pipeline: from a structure (a ``Beam``, or anything with
the structure protocol of ``flexdae.modes.structure``, such as a continuum
mesh) and its reference (boundary) conditions, build the reduced basis Psi
that maps the body's elastic coordinates q_f to the structure's DOF vector,
``u = Psi q_f``, and the floating-frame inertia invariants that make the mass
matrix and quadratic velocity vector a few small products (``Invariants``).

This module reads a set string and puts the set together; each concern has its
own module, and every public name is also importable from here:

==============================  ===============================================
``flexdae.modes.structure``     the structure protocol, reference conditions
``flexdae.modes.invariants``    ``Invariants`` (inertia shape integrals)
``flexdae.modes.linalg``        K, M on the free DOFs, dense or sparse paths
``flexdae.modes.kinds``         normal, attachment, constraint modes
``flexdae.modes.parse``         ``parse_set``
``flexdae.modes.foreshortening``  ``F`` shapes of a beam
``flexdae.modes.basis``         ``ModeSet``: the basis and its reduced model
``flexdae.modes.craig_bampton`` ``craig_bampton``
==============================  ===============================================

Mode kinds (all on the free DOFs, i.e. with the reference conditions held):

- ``N`` normal modes: K phi = w^2 M phi, mass-normalised;
- ``A`` attachment mode of DOF k: K^-1 e_k (unit force at k);
- ``RA`` residual attachment mode: K^-1 e_k - Phi W^-2 Phi^T e_k
  (Craig eq. 19.38), M- and K-orthogonal to the kept normal modes;
- ``C`` constraint mode of DOF b: unit displacement at b, the other boundary
  DOFs held, the interior unloaded (Craig eq. 19.50);
- ``RC`` residual constraint mode: the constraint mode M-orthogonalised
  against the kept normal modes;
- ``F`` foreshortening shape of a pair of the set's other shapes (beams
  only): the axial
  field u_ij = -1/2 int_0^x psi_i' psi_j' dx, which lets a body with
  geometric stiffening bend without spurious membrane strain (``stiffening``);
  pairs (1,1), (1,2), (2,2), ... in the order of the other shapes; a pair
  whose shape is a combination of the shapes before it is skipped (logged at
  INFO) and the next pair taken, e.g. F(N1,N3) in ``"3N1C(17x)5F"``.

A set string combines them: ``"1N1C"``, ``"2N"``, ``"1A"``, ``"3N1A1C"``,
``"Nodal"``, ``"1N1C(5x)1F"``. As in the paper, ``A`` and ``C`` in a set that also has normal
modes mean the residual kinds; ``RA``/``RC`` may be written explicitly. The
DOF of the i-th static mode is the i-th entry of ``attach_dofs`` /
``constraint_dofs``, or is written in parentheses: ``"1N1A(3y)"``,
``"1N1C(A.y)"``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from flexdae.errors import ModeSetError
from flexdae.fem.beam import Beam, condensation_basis, dof_name
from flexdae.modes.basis import ModeSet, _finish
from flexdae.modes.craig_bampton import craig_bampton
from flexdae.modes.foreshortening import _foreshortening_shapes
from flexdae.modes.invariants import ITILDE, Invariants
from flexdae.modes.kinds import (
    _attachment,
    _constraint,
    _free_modes,
    _normal_modes,
    _residual_attachment,
    _residual_constraint,
    attachment_mode,
    constraint_mode,
    free_modes,
    normal_modes,
    residual_attachment_mode,
)
from flexdae.modes.linalg import SPARSE_MIN_DOFS, SPARSE_NODAL, _banded_order, _Problem
from flexdae.modes.parse import _BEAM_ATTACH, _BEAM_CONSTRAINT, _pick, parse_set
from flexdae.modes.structure import (
    _EXAMPLE_REFERENCE,
    CANTILEVER,
    FREE,
    PROTOCOL,
    SIMPLY_SUPPORTED,
    _check_structure,
    _dof_examples,
    _what,
    check_frame,
    check_restrained,
    reference_dofs,
    rigid_basis,
)

__all__ = [
    "CANTILEVER",
    "FREE",
    "ITILDE",
    "PROTOCOL",
    "SIMPLY_SUPPORTED",
    "SPARSE_MIN_DOFS",
    "SPARSE_NODAL",
    "Invariants",
    "ModeSet",
    "attachment_mode",
    "check_frame",
    "check_restrained",
    "constraint_mode",
    "craig_bampton",
    "free_modes",
    "mode_set",
    "normal_modes",
    "parse_set",
    "reference_dofs",
    "residual_attachment_mode",
    "rigid_basis",
]


def mode_set(
    structure,
    spec: str,
    *,
    reference=SIMPLY_SUPPORTED,
    attach_dofs=_BEAM_ATTACH,
    constraint_dofs=_BEAM_CONSTRAINT,
    rotations: str = "condensed",
) -> ModeSet:
    """Build a named mode set.

    Parameters
    ----------
    structure : Beam or structure (``flexdae.modes.structure``)
        A beam, or e.g. a continuum mesh with interpolation points.
    spec : str
        ``"Nodal"`` or counts and kinds, e.g. ``"1N1C"`` (see module docstring).
        ``"Nodal"`` is the identity on the free DOFs: the body layer's matrices
        are dense m x m, so on a mesh of several thousand DOFs it is
        memory-bound (and its frequencies come from a dense m x m eigh).
    reference : str or list of DOF names
        Reference conditions of the body frame (see ``reference_dofs``); a
        structure that is not a beam needs the list, e.g. ``["A.x", "A.y", "B.y"]``
        (checked: B must lie on the x axis through A, ``check_frame``).
        ``"free"``: no reference conditions, the set ``"kN"`` of the k lowest
        free-free elastic modes, M-orthogonal to the rigid motions (mean axes,
        ``flexdae.modes.kinds.free_modes``).
    attach_dofs, constraint_dofs : sequence of DOF names
        DOFs of the attachment / constraint modes, in order (default ``("2y",)``
        on a beam; another structure needs them given, here or in the set string).
    rotations : {"condensed", "coordinates"}
        ``"Nodal"`` on a lumped-mass beam only: the massless nodal rotations are
        condensed out linearly (``flexdae.fem.beam.condensation_basis``, default: exact for the
        linear beam) or kept as coordinates without inertia (needed by the exact
        beam theory; the DAE treats them as algebraic, ``equations.massless_rows``).
        Ignored for other structures (a continuum's lumped mass has no massless DOF).

    Raises
    ------
    ModeSetError
        Unparseable set, too many modes, a static mode on a held DOF, a free
        (singular) structure for static modes, dependent/duplicate shapes, or
        F shapes or named reference conditions on a structure that is not a beam.
    """
    _check_structure("mode_set", structure)
    is_beam = isinstance(structure, Beam)
    tokens = parse_set(spec)
    if not is_beam and any(k == "F" for k, _, _ in tokens):
        raise ModeSetError(
            f"mode set {spec!r}: foreshortening shapes (F) are beam-only (the axial field "
            "-1/2 int psi_i' psi_j' dx along a beam's axis), and this is a mesh body "
            f"({type(structure).__name__}); drop the F token"
        )
    if rotations not in ("condensed", "coordinates"):
        raise ModeSetError(
            f"mode_set: rotations must be 'condensed' or 'coordinates', got {rotations!r}"
        )
    fixed = reference_dofs(structure, reference)
    if isinstance(reference, str) and reference == FREE:
        return _free_set(structure, spec, tokens)
    check_restrained(structure, fixed)
    check_frame(structure, fixed)
    p = _Problem(structure, fixed)
    if tokens[0][0] == "Nodal":
        condense = is_beam and structure.mass == "lumped" and rotations == "condensed"
        if not condense:
            order = np.arange(p.free.size) if is_beam else _banded_order(p)
            if is_beam or p.free.size <= SPARSE_NODAL:
                Psi = p.expand(np.eye(p.free.size))[:, order]
            else:  # unit columns, kept sparse (``SPARSE_NODAL``)
                m = p.free.size
                Psi = sp.csr_array(
                    (np.ones(m), (p.free[order], np.arange(m))), shape=(structure.ndof, m)
                )
            labels = [p.name(d) for d in p.free[order]]
            # unit columns are independent; a beam's consistent set is checked as
            # it always was, a large mesh's is not (m lstsq of up to m x m)
            check = is_beam and structure.mass == "consistent"
            return _finish("Nodal", structure, fixed, Psi, labels, check=check, selection=True)
        T = condensation_basis(p.K, p.M)
        kept = np.flatnonzero(np.any(T != 0, axis=1) & np.isclose(np.abs(T).max(axis=1), 1.0))
        kept = [i for i in kept if np.count_nonzero(T[i]) == 1]
        labels = [dof_name(p.free[i]) for i in kept]
        Psi = p.expand(T)
        return _finish("Nodal", structure, fixed, Psi, labels, condensed=True)
    counts = {k: (c, d) for k, c, d in tokens}
    n_normal = counts.get("N", (0, []))[0]
    try:
        Phi, omega = _normal_modes(p, n_normal)
    except ModeSetError as e:
        raise ModeSetError(f"mode set {spec!r}: {e}") from None
    cols, labels = [Phi], [f"N{j + 1}" for j in range(n_normal)]
    for kind in ("A", "RA", "C", "RC"):
        if kind not in counts:
            continue
        count, dofs = counts[kind]
        residual = kind.startswith("R") or n_normal > 0
        base = kind[-1]
        what = "attachment" if base == "A" else "constraint"
        default = attach_dofs if base == "A" else constraint_dofs
        if not is_beam and not dofs and (default is _BEAM_ATTACH or default is _BEAM_CONSTRAINT):
            option = "attach_dofs" if base == "A" else "constraint_dofs"
            raise ModeSetError(
                f"mode set {spec!r}: name the DOFs of the {what} modes of a "
                f"{_what(structure)}, e.g. '{count}{kind}(A.y)' or {option}=['A.y'] (its "
                f"DOFs are {_dof_examples(structure)}); the default {default} is a beam's"
            )
        names = _pick(dofs, default, count, what, spec, beam=is_beam)
        idx = [structure.dof(d) for d in names]
        if len(set(idx)) != len(idx):
            raise ModeSetError(f"mode set {spec!r}: DOFs {names} repeat a DOF")
        for d in idx:
            others = [o for o in idx if o != d]
            if base == "A":
                psi = _residual_attachment(p, d, Phi, omega) if residual else _attachment(p, d)
            else:
                psi = (
                    _residual_constraint(p, d, others, Phi)
                    if residual
                    else _constraint(p, d, others)
                )
            cols.append(psi[:, None])
            labels.append(f"{'R' if residual else ''}{base}({p.name(d)})")
    if "F" in counts:
        Fs, flabels = _foreshortening_shapes(p, np.hstack(cols), labels, counts["F"][0], spec)
        cols.append(Fs)
        labels += flabels
    Psi = np.hstack(cols)
    return _finish(spec, structure, fixed, Psi, labels)


def _free_set(structure, spec: str, tokens) -> ModeSet:
    """``mode_set(structure, "kN", reference="free")``: k free-free normal modes."""
    kinds = [k for k, _, _ in tokens]
    if kinds != ["N"]:
        raise ModeSetError(
            f"mode set {spec!r} with reference='free': only normal modes ('kN', e.g. "
            "'4N') have no reference conditions; static modes need held DOFs (the free "
            "stiffness is singular) and 'Nodal' holds the rigid motions the frame carries. "
            f"Give reference conditions (e.g. {_EXAMPLE_REFERENCE}) for {spec!r}"
        )
    n = tokens[0][1]
    try:
        Phi, _ = _free_modes(_Problem(structure, ()), n)
    except ModeSetError as e:
        raise ModeSetError(f"mode set {spec!r}, reference 'free': {e}") from None
    return _finish(spec, structure, (), Phi, [f"N{j + 1}" for j in range(n)])
