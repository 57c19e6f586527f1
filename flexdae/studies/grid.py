"""Grids of case parameters: points, configurations and their labels.

A grid is a mapping name -> values (their Cartesian product) or a list of
points (dicts). A configuration is a grid point without its tolerance
(``TOL_KEY``): the points of one configuration differ only in ``rtol``.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence

from flexdae.errors import InputError

__all__ = ["RTOLS", "TOL_KEY", "config_label", "expand_grid", "family"]

RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)  # the default tolerance axis
TOL_KEY = "rtol"  # the grid axis along which a configuration's points lie


def expand_grid(grid) -> list[dict]:
    """Grid points as parameter dicts.

    ``grid`` is a mapping name -> sequence of values (Cartesian product, in
    the mapping's order, last name fastest) or a sequence of dicts (explicit
    points, e.g. to pair ``coords="Nodal"`` with several ``elements``).
    """
    if isinstance(grid, Mapping):
        names = list(grid)
        axes = []
        for name in names:
            vals = grid[name]
            if isinstance(vals, str) or not isinstance(vals, Sequence):
                vals = (vals,)
            if len(vals) == 0:
                raise InputError(f"work_precision: grid axis {name!r} has no values")
            axes.append(tuple(vals))
        return [dict(zip(names, combo)) for combo in itertools.product(*axes)]
    points = [dict(p) for p in grid]
    if not points or not all(isinstance(p, dict) for p in grid):
        raise InputError(
            "work_precision: grid must be a mapping name -> values or a non-empty list of "
            f"dicts, got {grid!r}"
        )
    return points


def config_label(point: Mapping) -> str:
    """Label of a configuration: the grid point without its rtol."""
    parts = []
    for k, v in point.items():
        if k == TOL_KEY:
            continue
        parts.append(str(v) if k in ("formulation", "coords") else f"{k}={v}")
    return " ".join(parts) or "run"


def family(point: Mapping) -> str:
    """Label of a configuration without its formulation (one colour in the plots)."""
    return config_label({k: v for k, v in point.items() if k != "formulation"})
