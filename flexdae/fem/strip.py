"""Structured meshes of a rectangular strip: the 2D side view of a rod.

``strip_mesh(L, h, nx, ny)`` meshes x in [0, L] (the rod's axis) and y in
[-h/2, h/2] (across it, centred on the axis) with a regular grid of
quadrilaterals or triangles, linear or quadratic, and names the edge node
sets a flexible body is usually supported or loaded at.
"""

from __future__ import annotations

import numpy as np

from flexdae.errors import InputError, check_choice, check_int, check_positive
from flexdae.fem.plane import PlaneMesh

__all__ = ["strip_mesh"]


def strip_mesh(
    length: float,
    height: float,
    nx: int,
    ny: int,
    *,
    cell: str = "quad",
    order: int = 1,
) -> PlaneMesh:
    """A structured mesh of the strip x in [0, length], y in [-height/2, height/2].

    Parameters
    ----------
    length, height : float
        L and h [m].
    nx, ny : int
        Cells along x and across y (>= 1). Triangles split each grid cell
        along its diagonal from (x_i, y_j) to (x_i+1, y_j+1): 2 nx ny triangles.
    cell : {"quad", "triangle"}
    order : {1, 2}
        Linear ("quad", "triangle") or quadratic ("quad9", "triangle6") cells,
        mid-side nodes at the edge midpoints.

    Returns
    -------
    PlaneMesh
        Nodes on the grid x_i = i L / (order nx), y_j = -h/2 + j h / (order ny),
        numbered along x first. Node sets ``"left"`` (x = 0), ``"right"``
        (x = L) and ``"mid"`` (x = L/2), the last only when x = L/2 is a node
        line, i.e. when ``order * nx`` is even.

    Raises
    ------
    InputError
        A non-positive size, a count that is not an integer >= 1, or an unknown
        cell or order.
    """
    L = check_positive("strip_mesh", "length", length)
    h = check_positive("strip_mesh", "height", height)
    nx = check_int("strip_mesh", "nx", nx, minimum=1)
    ny = check_int("strip_mesh", "ny", ny, minimum=1)
    check_choice("strip_mesh", "cell", cell, ("quad", "triangle"))
    order = check_int("strip_mesh", "order", order)
    if order not in (1, 2):
        raise InputError(f"strip_mesh: order must be 1 (linear) or 2 (quadratic), got {order!r}")

    mx, my = order * nx, order * ny  # node intervals along x and y
    x = np.linspace(0.0, L, mx + 1)
    y = np.linspace(-0.5 * h, 0.5 * h, my + 1)
    X, Y = np.meshgrid(x, y)  # (my + 1, mx + 1): node (i, j) at column i, row j
    points = np.column_stack([X.ravel(), Y.ravel()])

    def node(i, j):
        return j * (mx + 1) + i

    i, j = np.meshgrid(order * np.arange(nx), order * np.arange(ny))
    i, j = i.ravel(), j.ravel()  # lower-left grid node of each cell
    if cell == "quad" and order == 1:
        cell_type = "quad"
        cells = np.column_stack([node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)])
    elif cell == "quad":
        cell_type = "quad9"
        cells = np.column_stack(
            [
                node(i, j),
                node(i + 2, j),
                node(i + 2, j + 2),
                node(i, j + 2),
                node(i + 1, j),
                node(i + 2, j + 1),
                node(i + 1, j + 2),
                node(i, j + 1),
                node(i + 1, j + 1),
            ]
        )
    elif order == 1:
        cell_type = "triangle"
        lower = np.column_stack([node(i, j), node(i + 1, j), node(i + 1, j + 1)])
        upper = np.column_stack([node(i, j), node(i + 1, j + 1), node(i, j + 1)])
        cells = np.stack([lower, upper], axis=1).reshape(-1, 3)
    else:
        cell_type = "triangle6"
        lower = np.column_stack(
            [
                node(i, j),
                node(i + 2, j),
                node(i + 2, j + 2),
                node(i + 1, j),
                node(i + 2, j + 1),
                node(i + 1, j + 1),
            ]
        )
        upper = np.column_stack(
            [
                node(i, j),
                node(i + 2, j + 2),
                node(i, j + 2),
                node(i + 1, j + 1),
                node(i + 1, j + 2),
                node(i, j + 1),
            ]
        )
        cells = np.stack([lower, upper], axis=1).reshape(-1, 6)

    rows = np.arange(my + 1)
    sets = {"left": node(0, rows), "right": node(mx, rows)}
    if mx % 2 == 0:
        sets["mid"] = node(mx // 2, rows)
    name = f"strip {L:g} x {h:g} m, {nx} x {ny} {cell_type}"
    return PlaneMesh(points, cell_type, cells, sets, name=name)
