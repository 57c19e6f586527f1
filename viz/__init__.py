"""Rendering and plotting of flexdae results (the only place that imports pyvista).

The repository's ``viz/``, installed as ``flexdae.viz``:

* ``animate``: off-screen animation (.mp4/.gif) of exported meshes or
  results, and single-frame screenshots, composed of ``frames`` (reading a
  run), ``scene`` (drawing it, pyvista) and ``writers`` (imageio);
* ``plot``: probe time histories (matplotlib, Agg);
* ``checks``: the system OpenGL check that runs before VTK loads.

Importing ``viz`` imports none of pyvista, vtk or matplotlib; the names in
``__all__`` load their module on first use. The animation entry point is
``from flexdae.viz.animate import animate``.
"""

from __future__ import annotations

import importlib

__all__ = ["check_rendering", "plot_probes", "read_probes_csv", "render_frame"]

_WHERE = {
    "render_frame": "animate",
    "plot_probes": "plot",
    "read_probes_csv": "plot",
    "check_rendering": "checks",
}


def __getattr__(name):
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
