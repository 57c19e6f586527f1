"""What the command modules share: ``--set`` parsing, case loading, progress, versions."""

from __future__ import annotations

import platform
import sys

from flexdae.errors import InputError
from flexdae.studies.loader import load_case as _load_case

__all__ = ["load_case", "parse_list", "parse_sets", "progress_callback", "versions"]


def load_case(spec: str):
    """A case from a file path (``cases/slider_crank.py``), a module name or a name in cases/.

    See ``flexdae.studies.loader.load_case``; the case must define
    ``PARAMETERS``, ``run`` and ``probes``.
    """
    return _load_case(spec)


def parse_sets(items) -> dict:
    """``["name=value", ...]`` (repeated ``--set``) as ``{name: "value"}``."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--set {item!r}: write name=value")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def parse_list(text: str | None) -> list[str] | None:
    """A comma-separated option value as a list (None stays None)."""
    if text is None:
        return None
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise InputError(f"{text!r}: give a comma-separated list")
    return items


def progress_callback(t_end: float):
    """A tqdm bar on a terminal; None when not a TTY or tqdm is missing."""
    if not sys.stderr.isatty():
        return None, None
    try:
        from tqdm import tqdm
    except ImportError:
        return None, None
    bar = tqdm(total=t_end, unit="s", unit_scale=True, leave=False, mininterval=1.0, delay=1.0)
    state = {"t": 0.0}

    def cb(t):
        bar.update(t - state["t"])
        state["t"] = t

    return cb, bar


def versions() -> dict:
    """Versions of python and of flexdae's dependencies (for run.json)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for pkg in ("flexdae", "scikit-sundae", "numpy", "scipy", "h5py"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out
