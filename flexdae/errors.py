"""Domain exceptions of flexdae.

Every message names the part (body, joint, parameter), the offending value and,
where one exists, a fix. Nothing in flexdae prints and continues.
"""

from __future__ import annotations

import difflib
import math
import signal

import numpy as np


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


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by SIGINT or SIGTERM (``simulate``, ``throw=True``).

    A ``KeyboardInterrupt``, not a ``FlexdaeError``: ``except Exception`` does not
    swallow it (a study or a user's loop stops as on any Ctrl-C), while
    ``except KeyboardInterrupt`` or ``except RunInterrupted`` catches it with the
    partial results.

    Attributes
    ----------
    results : flexdae.results.Results or None
        The results up to the last output time reached (status INTERRUPTED).
    t : float
        The last output time reached [s].
    signal : str
        The signal's name, ``"SIGINT"`` or ``"SIGTERM"``.
    """

    def __init__(self, message: str, *, results=None, t: float = float("nan"), signal: str = ""):
        super().__init__(message)
        self.results = results
        self.t = t
        self.signal = signal


class SweepInterrupted(KeyboardInterrupt):
    """A study (``flexdae.studies``) stopped by SIGINT or SIGTERM after writing its
    partial outputs; a KeyboardInterrupt, as ``RunInterrupted``. ``signum`` is the
    signal, the message says what was written and how to resume."""

    def __init__(self, message: str, signum: int = signal.SIGINT):
        super().__init__(message)
        self.signum = signum


class OutputError(FlexdaeError):
    """An output location that cannot be created or written, or lacks the free space
    the run's outputs need. The message names the path."""


class ResultsFileError(FlexdaeError):
    """A results file that cannot be read (``Results.load``).

    It does not exist, is not HDF5, is truncated or malformed, or has a schema
    version this flexdae does not read. The message names the file and the problem.
    """


def _scalar(part: str, name: str, value) -> float:
    """``value`` as a float if it is a real number (not a bool, string or array)."""
    try:
        scalar = np.ndim(value) == 0
    except ValueError:  # a ragged sequence
        scalar = False
    if isinstance(value, (bool, np.bool_, str, bytes)) or not scalar:
        raise InputError(f"{part}: {name} must be a number, got {value!r}")
    if isinstance(value, complex | np.complexfloating):
        raise InputError(f"{part}: {name} must be a real number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{part}: {name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{part}: {name} must be finite, got {value!r}")
    return x


def check_number(part: str, name: str, value) -> float:
    """Return ``value`` as float if it is a finite real number, else raise InputError."""
    return _scalar(part, name, value)


def check_positive(part: str, name: str, value) -> float:
    """Return ``value`` as float if it is finite and > 0, else raise InputError.

    Strings, bools and arrays are rejected (a string from the command line is
    parsed by ``flexdae.scene`` before it gets here).
    """
    x = _scalar(part, name, value)
    if x <= 0.0:
        raise InputError(f"{part}: {name} must be positive, got {value!r}")
    return x


def check_nonnegative(part: str, name: str, value) -> float:
    """Return ``value`` as float if it is finite and >= 0, else raise InputError."""
    x = _scalar(part, name, value)
    if x < 0.0:
        raise InputError(f"{part}: {name} must be >= 0, got {value!r}")
    return x


def check_int(part: str, name: str, value, minimum: int | None = None) -> int:
    """Return ``value`` as int if it is an integer (not a bool or float) >= minimum."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise InputError(f"{part}: {name} must be an integer, got {value!r}")
    if minimum is not None and value < minimum:
        raise InputError(f"{part}: {name} must be >= {minimum}, got {value!r}")
    return int(value)


def check_finite(part: str, name: str, value):
    """Return ``value`` as a float ndarray if it is numeric and all entries are finite.

    Strings, bools, None and mixed objects are rejected by name.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise InputError(f"{part}: {name} must be numeric, got {value!r}") from None
    if raw.dtype.kind not in "iuf":
        raise InputError(f"{part}: {name} must be numeric, got {value!r}")
    arr = raw.astype(float)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{part}: {name} must be finite, got {value!r}")
    return arr


def check_vector(part: str, name: str, value, n: int = 2) -> np.ndarray:
    """Return ``value`` as a finite float vector of length ``n``, else raise InputError."""
    arr = check_finite(part, name, value)
    if arr.shape != (n,):
        what = "(x, y)" if n == 2 else f"{n} numbers"
        raise InputError(f"{part}: {name} must be {what}, got {value!r}")
    return arr


def check_choice(part: str, name: str, value, choices) -> str:
    """Return ``value`` if it is one of ``choices``, else InputError with a did-you-mean."""
    choices = tuple(choices)
    if isinstance(value, str) and value in choices:
        return value
    hint = ""
    if isinstance(value, str):
        close = difflib.get_close_matches(value, choices, n=1)
        if not close:
            close = [c for c in choices if c.lower() == value.lower()]
        hint = f"; did you mean {close[0]!r}?" if close else ""
    raise InputError(
        f"{part}: {name} must be one of {', '.join(map(repr, choices))}, got {value!r}{hint}"
    )


def check_name(part: str, value) -> str:
    """Return ``value`` if it is a non-empty string (a name of a body, joint, force)."""
    if not isinstance(value, str) or not value.strip():
        raise InputError(f"{part}: name must be a non-empty string, got {value!r}")
    return value
