"""Probe CSV files and CSV cells of the studies.

A probe file is what ``flexdae run --out`` writes (``probes.csv``): a
header ``t,<probe>,<probe>,...`` (a leading ``#`` is allowed), one row per
output time. ``read_probes_csv`` reads it for ``flexdae plot`` and for a
work-precision reference file; ``csv_value`` formats a cell of the studies'
result tables.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from flexdae.errors import InputError

__all__ = ["csv_value", "read_probes_csv"]


def read_probes_csv(path, *, what: str = "probe file") -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Read a probe CSV into ``(t, {probe: values})``.

    Parameters
    ----------
    path : path-like
        CSV with a header naming a column ``t`` [s] and the probes.
    what : str
        How error messages name the file ("probe file", "reference file").

    Returns
    -------
    t : ndarray, shape (T,) [s]
    probes : dict[str, ndarray of shape (T,)]
        Every other column, in file order.

    Raises
    ------
    InputError
        If the file is missing, empty, has no ``t`` column, no data rows, a
        row that does not parse as numbers or a column count that does not
        match the header.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{what} {str(path)!r} does not exist")
    with path.open(newline="") as f:
        header = next(csv.reader(f), None)
    if header:
        header[0] = header[0].lstrip().lstrip("#")
    names = [h.strip() for h in header or []]
    if not any(names):
        raise InputError(f"{what} {str(path)!r} is empty; write a header t,probe,...")
    if "t" not in names:
        raise InputError(
            f"{what} {str(path)!r} has no column 't' (columns: {names}); "
            "write a header t,probe1,probe2,..."
        )
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise InputError(f"{what} {str(path)!r} does not parse as numbers: {exc}") from None
    if data.shape[0] == 0 or data.shape[1] != len(names):
        raise InputError(
            f"{what} {str(path)!r}: {data.shape[1] if data.size else 0} columns of data, "
            f"{len(names)} names in the header"
        )
    cols = {n: data[:, i] for i, n in enumerate(names)}
    t = cols.pop("t")
    return t, cols


def csv_value(v):
    """A CSV cell: floats to 6 significant digits, non-finite and None empty."""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return "" if v is None else v
