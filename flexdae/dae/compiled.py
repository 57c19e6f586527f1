"""The equations of ``flexdae.dae.equations`` compiled by numba (optional extra ``fast``).

The source is not copied: this module executes equations.py a second time
into a module of its own (``flexdae.dae._equations_jit``, registered in
``sys.modules`` so that numba can cache it) and replaces each function there
by its numba-compiled form; the compiled functions then call each other. The
plain module stays plain numpy. Compiled code is cached on disk next to
equations.py (``__pycache__``): the first run after a change of equations.py
compiles (about a minute on two cores), later runs load the cache.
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


def _build():
    mod = types.ModuleType(_NAME, equations.__doc__)
    mod.__file__ = equations.__file__
    sys.modules[_NAME] = mod
    source = Path(equations.__file__).read_text()
    exec(compile(source, equations.__file__, "exec"), mod.__dict__)  # noqa: S102
    for name, fn in list(mod.__dict__.items()):
        if isinstance(fn, types.FunctionType) and fn.__code__.co_filename == equations.__file__:
            setattr(mod, name, numba.njit(cache=True, nogil=True)(fn))
    return mod


jit = _build() if AVAILABLE else None
