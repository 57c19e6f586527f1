"""Domain exceptions of flexdae.

Every message names the part (body, joint, parameter), the offending value and,
where one exists, a fix. Nothing in flexdae prints and continues.
"""

from __future__ import annotations


class FlexdaeError(Exception):
    """Base class of every error flexdae raises on purpose."""


class InputError(FlexdaeError, ValueError):
    """A parameter has a wrong type, a non-physical or non-finite value."""


class MeshError(InputError):
    """A node or degree of freedom that does not exist, or a bad mesh."""


class ModeSetError(InputError):
    """A mode-set string that does not parse, or modes that cannot be built."""


class ModelError(FlexdaeError):
    """An inconsistent model: unknown bodies, missing mass, duplicate names."""


class ConstraintError(ModelError):
    """Redundant or conflicting constraints."""


class InitialConditionError(FlexdaeError):
    """No consistent initial state could be found."""


class SolverError(FlexdaeError):
    """IDA stopped before the end time.

    Attributes
    ----------
    results : flexdae.results.Results or None
        The partial results up to the last successful output time.
    t : float
        Time at which the solver stopped [s].
    """

    def __init__(self, message: str, *, results=None, t: float = float("nan")):
        super().__init__(message)
        self.results = results
        self.t = t


def check_positive(part: str, name: str, value) -> float:
    """Return ``value`` as float if it is finite and > 0, else raise InputError."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{part}: {name} must be a number, got {value!r}") from None
    if not x == x or x in (float("inf"), float("-inf")):
        raise InputError(f"{part}: {name} must be finite, got {value!r}")
    if x <= 0.0:
        raise InputError(f"{part}: {name} must be positive, got {value!r}")
    return x


def check_finite(part: str, name: str, value):
    """Return ``value`` as a float ndarray if all entries are finite."""
    import numpy as np

    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{part}: {name} must be numeric, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{part}: {name} must be finite, got {value!r}")
    return arr
