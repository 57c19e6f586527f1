"""Set strings: ``"1N1C"``, ``"2N"``, ``"3N1A(2y)"``, ``"Nodal"`` (see ``flexdae.modes.sets``)
into (kind, count, DOFs) tokens, and the DOFs of a set's static modes.
"""

from __future__ import annotations

import re

import numpy as np

from flexdae.errors import ModeSetError

__all__ = ["parse_set"]

_TOKEN = re.compile(r"(\d+)(RA|RC|N|A|C|F)(?:\(([^)]*)\))?", re.IGNORECASE)


def parse_set(spec: str) -> list[tuple[str, int, list[str]]]:
    """Parse a set string into (kind, count, dofs) tokens.

    >>> parse_set("1N1A(3y)")
    [('N', 1, []), ('A', 1, ['3y'])]
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ModeSetError(f"mode set {spec!r} must be a non-empty string like '1N1C'")
    s = spec.strip().replace(" ", "")
    if s.lower() == "nodal":
        return [("Nodal", 0, [])]
    pos, tokens = 0, []
    for m in _TOKEN.finditer(s):
        if m.start() != pos:
            break
        kind = m.group(2).upper()
        count = int(m.group(1))
        dofs = [d for d in (m.group(3) or "").split(",") if d]
        if count < 1:
            raise ModeSetError(f"mode set {spec!r}: count of {kind} must be >= 1")
        if dofs and kind == "F":
            raise ModeSetError(
                f"mode set {spec!r}: foreshortening shapes {count}F take no DOFs; they "
                "follow the set's other shapes"
            )
        if dofs and len(dofs) != count:
            raise ModeSetError(
                f"mode set {spec!r}: {count}{kind} lists {len(dofs)} DOFs, need {count}"
            )
        tokens.append((kind, count, dofs))
        pos = m.end()
    if pos != len(s) or not tokens:
        raise ModeSetError(
            f"mode set {spec!r} does not parse at {s[pos:]!r}: write counts and kinds, "
            "e.g. '1N1C', '2N', '1A', '3N1A(2y)', or 'Nodal' (N normal, A attachment, "
            "C constraint, RA/RC residual attachment/constraint, F foreshortening)"
        )
    kinds = [k for k, _, _ in tokens]
    if len(set(kinds)) != len(kinds):
        raise ModeSetError(f"mode set {spec!r} names a kind twice; combine the counts")
    return tokens


def _pick(dofs, default, count, kind, spec, beam=True):
    if dofs:
        return dofs
    one, two = ("2y", "2y,5x") if beam else ("A.y", "A.y,B.x")
    if isinstance(default, str | int | np.integer):
        default = [default]
    elif isinstance(default, list | tuple):
        default = list(default)
    else:
        raise ModeSetError(
            f"mode set {spec!r}: the DOFs of the {kind} modes must be a list of DOF names "
            f"like ['{one}'], got {default!r}"
        )
    if len(default) < count:
        raise ModeSetError(
            f"mode set {spec!r}: {count} {kind} modes need {count} DOFs, but only "
            f"{default} were given; write them as e.g. '{count}{kind[0]}({two})'"
        )
    return default[:count]


# beam has no DOF "2y", so mode_set asks for the DOFs when these are left as they are.
_BEAM_ATTACH = ("2y",)


_BEAM_CONSTRAINT = ("2y",)
