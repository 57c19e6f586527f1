"""The equations of ``flexdae.dae.equations`` compiled by numba (optional extra ``fast``).

The source is not copied: this module executes equations.py a second time
into a module of its own (``flexdae.dae._equations_jit``, registered in
``sys.modules`` so that numba can cache it) and replaces each function there
by its numba-compiled form. The entry points (``ENTRY_POINTS``: what
``flexdae.dae.system`` calls) are compiled as functions of their own; every
other function is inlined into them (``inline="always"``), so the on-disk
cache holds four functions and loads in ~0.3 s instead of ~0.7 s for forty,
and a residual call is ~9 us instead of ~16 (measured 2026-12-16 on the
paper's 1N1C model). The plain module stays plain Python. Compiled code is
cached next to equations.py (``__pycache__``): the first run after a change
of equations.py compiles (about two minutes on two cores), later runs load
the cache.
"""

from __future__ import annotations

import sys
import types
from pathlib import Path

from flexdae.dae import equations

try:
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised where numba is absent
    numba = None
    AVAILABLE = False

_NAME = "flexdae.dae._equations_jit"
ENTRY_POINTS = ("residual", "jacobian", "outputs", "powers")
# compiled once and called, not inlined: the beam elements and the massless rows
# are used at several places of every entry point, and inlining each copy took the
# compile from ~2 to ~5 minutes (measured 2026-12-16); a call costs nanoseconds
CALLED = ("nl_element", "nl_element_tangent", "massless_rows")


def _build():
    mod = types.ModuleType(_NAME, equations.__doc__)
    mod.__file__ = equations.__file__
    sys.modules[_NAME] = mod
    source = Path(equations.__file__).read_text()
    exec(compile(source, equations.__file__, "exec"), mod.__dict__)  # noqa: S102
    for name, fn in list(mod.__dict__.items()):
        if isinstance(fn, types.FunctionType) and fn.__code__.co_filename == equations.__file__:
            inline = "never" if name in ENTRY_POINTS + CALLED else "always"
            setattr(mod, name, numba.njit(cache=True, nogil=True, inline=inline)(fn))
    return mod


jit = _build() if AVAILABLE else None
