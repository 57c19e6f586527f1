"""IDA settings and counters that scikit-sundae 1.2 does not wrap.

scikit-sundae sets IDA's tolerances, orders and step bounds, but not its
step-size controller (``IDASetEtaMax``, ``IDASetDeltaCjLSetup``), nor a stop
time in the middle of a solve (``IDASetStopTime``, with which a signal stops
a run at its next step), and it reports no counters beyond residual and
Jacobian calls. Both are plain C
calls on IDA's memory block, in the SUNDIALS library that the scikit-sundae
wheel ships (``scikit_sundae.libs/libsundials_ida-*.so``). scikit-sundae keeps
the pointer to that block in a private field of its Cython ``IDA`` object.

``attach(ida)`` reads that field and proves it before using it: the object must
have scikit-sundae 1.2's size, and the first member of IDA's memory
(``IDAMemRec.ida_sunctx``) must be the ``SUNContext`` that scikit-sundae stores
in the next field. The library is opened by the path scikit-sundae's extension
loaded it from, so the calls run in the same copy of IDA.
``tests/test_ida_native.py`` checks that IDA's own Jacobian count, read through
the pointer, equals flexdae's own count of its Jacobian callbacks. When
anything does not fit (another wheel layout, another scikit-sundae, a Python
build with another object header) ``attach`` returns None, flexdae logs why
once, and IDA runs with its own controller: results stay correct, only the
tuning of ``flexdae.solve.ida`` and the counters are missing from that run.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import logging
import os

log = logging.getLogger(__name__)

_VOID, _INT, _LONG, _REAL = ctypes.c_void_p, ctypes.c_int, ctypes.c_long, ctypes.c_double
# the counters of ``Native.counters``: name -> (IDA's getter, its C type)
COUNTERS = {
    "accepted_steps": ("IDAGetNumSteps", _LONG),
    "error_test_failures": ("IDAGetNumErrTestFails", _LONG),
    "convergence_failures": ("IDAGetNumNonlinSolvConvFails", _LONG),
    "jacobian_evaluations": ("IDAGetNumJacEvals", _LONG),
    "last_order": ("IDAGetLastOrder", _INT),
}
# every IDA call made here: name -> argument types
_FUNCTIONS = {
    "IDASetEtaMax": (_VOID, _REAL),
    "IDASetDeltaCjLSetup": (_VOID, _REAL),
    "IDASetStopTime": (_VOID, _REAL),
    **{name: (_VOID, ctypes.POINTER(ctype)) for name, ctype in COUNTERS.values()},
}
# scikit-sundae 1.2's Cython object: PyObject_HEAD (reference count, type), the
# table of its cdef methods, then its 15 fields in declaration order, the first
# two ``void* mem`` and ``SUNContext ctx``: 18 words in all
_WORD = ctypes.sizeof(_VOID)
_MEM_OFFSET, _CTX_OFFSET, _OBJECT_SIZE = 3 * _WORD, 4 * _WORD, 18 * _WORD


@functools.cache
def _library():
    """(library, None) or (None, why): SUNDIALS' IDA library of the scikit-sundae wheel."""
    try:
        import sksundae
    except ImportError as exc:  # pragma: no cover - a hard dependency
        return None, f"scikit-sundae does not import ({exc})"
    root = os.path.dirname(os.path.dirname(os.path.abspath(sksundae.__file__)))
    found = sorted(glob.glob(os.path.join(root, "scikit_sundae.libs", "libsundials_ida*")))
    if not found:
        return None, f"no libsundials_ida in {os.path.join(root, 'scikit_sundae.libs')}"
    try:
        lib = ctypes.CDLL(found[0])
        for name, args in _FUNCTIONS.items():
            f = getattr(lib, name)
            f.argtypes, f.restype = list(args), _INT
    except (OSError, AttributeError) as exc:
        return None, f"{found[0]}: {exc}"
    return lib, None


class Native:
    """IDA's memory block of one scikit-sundae ``IDA``, with the calls flexdae makes on it."""

    def __init__(self, lib, mem: int):
        self._lib, self._mem = lib, mem

    def _set(self, name: str, value: float) -> None:
        flag = getattr(self._lib, name)(self._mem, value)
        if flag != 0:
            raise ValueError(f"{name}({value!r}) returned IDA flag {flag}")

    def set_step_growth(self, eta_max: float) -> None:
        """Largest factor by which IDA may grow its step after a success (IDA's own: 2)."""
        self._set("IDASetEtaMax", float(eta_max))

    def set_jacobian_refresh(self, dcj: float) -> None:
        """The relative change of IDA's cj = alpha / h that triggers a new Jacobian
        (IDA's own: 0.25)."""
        self._set("IDASetDeltaCjLSetup", float(dcj))

    def set_stop_time(self, t: float) -> None:
        """Make IDA stop at time ``t`` [s] (ahead of its last step): the step that
        reaches it is the last one of the current ``IDASolve`` call, which returns
        IDA_TSTOP_RETURN with IDA's own state at ``t``. Valid from inside a
        residual call (``flexdae.solve.ida``: a stop requested by a signal); the
        call that started the solve has set its own stop time (t_end) before."""
        self._set("IDASetStopTime", float(t))

    def counters(self) -> dict:
        """IDA's own statistics since its last (re)initialization (``COUNTERS``;
        None for one IDA refuses)."""
        out = {}
        for key, (name, ctype) in COUNTERS.items():
            x = ctype()
            flag = getattr(self._lib, name)(self._mem, ctypes.byref(x))
            out[key] = int(x.value) if flag == 0 else None
        return out


_WHY: set[str] = set()


def attach(ida) -> Native | None:
    """The ``Native`` of a scikit-sundae ``IDA`` whose ``init_step`` has run, or None
    (logged once per reason) when its memory cannot be proven (module docstring)."""
    lib, why = _library()
    if lib is None:
        return _unavailable(why)
    cy = getattr(ida, "_IDA__IDA", None)  # the wrapper's Cython object
    if cy is None:
        return _unavailable(f"{type(ida).__name__} holds no Cython IDA object")
    if type(cy).__basicsize__ != _OBJECT_SIZE:  # not the layout read below: touch nothing
        return _unavailable(
            f"scikit-sundae's IDA object is {type(cy).__basicsize__} bytes, not {_OBJECT_SIZE}"
        )
    base = id(cy)
    mem = ctypes.c_void_p.from_address(base + _MEM_OFFSET).value
    ctx = ctypes.c_void_p.from_address(base + _CTX_OFFSET).value
    if not mem or not ctx or ctypes.c_void_p.from_address(mem).value != ctx:
        return _unavailable("the IDA memory field of scikit-sundae's object did not check out")
    return Native(lib, mem)


def _unavailable(why: str) -> None:
    if why not in _WHY:
        _WHY.add(why)
        log.warning("IDA's step controller keeps its defaults: %s", why)
    return None
