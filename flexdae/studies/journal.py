"""The finished points of a study, on disk as they finish, to resume it.

A ``Journal`` is a JSON-lines file in the study's output folder
(``stress.jsonl``, ``workprecision.jsonl``): one line per finished point,
``{"key": ..., "record": ...}``, appended, flushed and fsync'ed when the point
finishes, so a study stopped at any moment (Ctrl-C, SIGTERM, kill -9) keeps
every point it finished. ``key`` names the point by what defines it (its case,
sweep, label, formulation and parameters), not by its place in the grid, so
resuming a study whose grid changed reruns exactly the new points. A last line
cut short by a crash is ignored. Arrays in a record (a work-precision point's
output times and probe histories) are written as lists of floats (JSON keeps
every bit of a float) and read back as arrays (``arrays``).

``SweepInterrupted`` (``flexdae.errors``, re-exported here) is what a study
raises after a signal stopped it and its partial outputs were written.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import numpy as np

from flexdae.errors import InputError, SweepInterrupted

__all__ = ["Journal", "SweepInterrupted", "arrays", "point_key"]

logger = logging.getLogger(__name__)


def point_key(*parts) -> str:
    """A point's identity as canonical JSON (sorted keys; floats exactly)."""
    return json.dumps(parts, sort_keys=True, default=str)


def _plain(x):
    """``x`` with arrays as lists and numpy scalars as Python numbers (JSON-ready)."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


class Journal:
    """The finished points of a study in ``path``, appended one line each.

    Parameters
    ----------
    path : path-like
    resume : bool
        Read the points already there (``done``); False starts a new journal (an
        existing one is replaced).
    what : str
        The study's name, for messages.
    """

    def __init__(self, path, *, resume: bool, what: str = "study"):
        self.path = Path(path)
        self.done: dict[str, dict] = {}
        if resume:
            if not self.path.exists():
                raise InputError(
                    f"{what}: --resume: no {self.path.name} in {str(self.path.parent)!r} (the "
                    f"finished points of an earlier {what} with that --out)"
                )
            self.done = self._read()
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text("")

    def _read(self) -> dict:
        done = {}
        with self.path.open() as f:
            for n, line in enumerate(f, 1):
                if not line.strip():
                    continue
                try:
                    item = json.loads(line)
                    done[item["key"]] = item["record"]
                except (ValueError, KeyError, TypeError):
                    logger.warning("%s: line %d is cut short or malformed: ignored", self.path, n)
        return done

    def add(self, key: str, record: dict) -> None:
        """Append a finished point (on disk when this returns)."""
        line = json.dumps({"key": key, "record": _plain(record)}, allow_nan=True)
        with self.path.open("a") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.done[key] = record


def arrays(record: dict, *keys) -> dict:
    """``record`` with the lists under ``keys`` (a list, or a dict of lists) as float
    arrays; None stays None."""
    out = dict(record)
    for k in keys:
        v = out.get(k)
        if isinstance(v, dict):
            out[k] = {n: np.asarray(x, float) for n, x in v.items()}
        elif v is not None:
            out[k] = np.asarray(v, float)
    return out
