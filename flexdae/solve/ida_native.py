"""IDA settings and counters that scikit-sundae 1.2 does not wrap.

scikit-sundae sets IDA's tolerances, orders and step bounds, but not its
step-size controller (``IDASetEtaMax``, ``IDASetDeltaCjLSetup``), nor a stop
time in the middle of a solve (``IDASetStopTime``, with which a signal stops
a run at its next step, or a flush of the outputs pauses it), nor going on with
``IDA.step`` after ``IDA.solve`` returned (``Native.continue_after_solve``), and
it reports no counters beyond residual and Jacobian calls. Both are plain C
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
    "IDAGetEstLocalErrors": (_VOID, _VOID),
    "IDAGetErrWeights": (_VOID, _VOID),
    "IDAGetLastStep": (_VOID, ctypes.POINTER(_REAL)),
    **{name: (_VOID, ctypes.POINTER(ctype)) for name, ctype in COUNTERS.values()},
}
# scikit-sundae 1.2's Cython object: PyObject_HEAD (reference count, type), the
# table of its cdef methods, then its 15 fields in declaration order, the first
# two ``void* mem`` and ``SUNContext ctx``, the last ``object _initialized`` (a
# Python bool: True after init_step, False after solve): 18 words in all
_WORD = ctypes.sizeof(_VOID)
_MEM_OFFSET, _CTX_OFFSET, _OBJECT_SIZE = 3 * _WORD, 4 * _WORD, 18 * _WORD
_INITIALIZED_OFFSET = 17 * _WORD


@functools.cache
def _vectors():
    """SUNDIALS' serial N_Vector library of the scikit-sundae wheel (for the vectors
    IDA fills in ``Native.local_errors``), or None."""
    lib, _ = _library()
    if lib is None:
        return None
    found = sorted(glob.glob(os.path.join(os.path.dirname(lib._name), "libsundials_nvecserial*")))
    if not found:
        return None
    try:
        nv = ctypes.CDLL(found[0])
        nv.N_VNew_Serial.argtypes, nv.N_VNew_Serial.restype = [ctypes.c_int64, _VOID], _VOID
        nv.N_VGetArrayPointer.argtypes = [_VOID]
        nv.N_VGetArrayPointer.restype = ctypes.POINTER(_REAL)
        nv.N_VDestroy.argtypes, nv.N_VDestroy.restype = [_VOID], None
    except (OSError, AttributeError):
        return None
    return nv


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

    def __init__(self, lib, mem: int, cy=None, ctx: int | None = None):
        self._lib, self._mem = lib, mem
        self._cy = cy  # scikit-sundae's object, if its ``_initialized`` field checked out
        self._ctx = ctx  # the SUNContext, for vectors IDA fills (local_errors)
        self._vecs = None  # (N_Vector, array view) x 2, made at the first local_errors

    @property
    def can_continue(self) -> bool:
        """Whether ``continue_after_solve`` can work (the field checked out)."""
        return self._cy is not None

    def continue_after_solve(self) -> bool:
        """Let ``IDA.step`` go on from where ``IDA.solve`` returned (at a stop time),
        with IDA's history, order and step as they are; False if not possible.

        ``IDA.solve`` marks its object uninitialized when it returns, so that ``step``
        would demand an ``init_step`` (IDAReInit: order 1, a new first step). IDA's
        memory is intact, though: this sets the mark back (the Python bool in the
        object's last field, with its reference counts), after checking that it
        holds False, as ``solve`` leaves it (``attach`` saw True after init_step)."""
        if self._cy is None:
            return False
        addr = id(self._cy) + _INITIALIZED_OFFSET
        current = ctypes.c_void_p.from_address(addr).value
        if current == id(True):
            return True
        if current != id(False):
            return False
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(True))
        ctypes.c_void_p.from_address(addr).value = id(True)
        ctypes.pythonapi.Py_DecRef(ctypes.py_object(False))
        return True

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

    def local_errors(self, n: int):
        """(h, local error estimate, error weights) of IDA's last accepted step:
        ``IDAGetLastStep``, ``IDAGetEstLocalErrors`` and ``IDAGetErrWeights`` (arrays
        of the ``n`` DAE variables, copies). IDA's step passes its error test when the
        weighted RMS norm sqrt(mean((ele * ewt)**2)) is at most 1, so the squares
        (ele * ewt)**2 are each variable's share of what held the step. None if
        SUNDIALS' vector library is not there. Valid between steps (after an
        ``IDA.step``), not from inside a callback: IDA reuses the vector the
        estimate is made from while it steps."""
        nv = _vectors()
        if nv is None or self._ctx is None:
            return None
        if self._vecs is None or self._vecs[0][1].size != n:
            import numpy as np

            if self._vecs is not None:  # another size: the old pair goes first
                self._free()

            vecs = []
            for _ in range(2):
                v = nv.N_VNew_Serial(n, self._ctx)
                vecs.append((v, np.ctypeslib.as_array(nv.N_VGetArrayPointer(v), (n,))))
            self._vecs = vecs
            self._free = functools.partial(_destroy, nv, [v for v, _ in vecs])
        (ele, a_ele), (ewt, a_ewt) = self._vecs
        h = _REAL()
        for name, arg in (
            ("IDAGetEstLocalErrors", ele),
            ("IDAGetErrWeights", ewt),
            ("IDAGetLastStep", ctypes.byref(h)),
        ):
            flag = getattr(self._lib, name)(self._mem, arg)
            if flag != 0:
                raise ValueError(f"{name} returned IDA flag {flag}")
        return float(h.value), a_ele.copy(), a_ewt.copy()

    def __del__(self):
        free = getattr(self, "_free", None)
        if free is not None:
            free()

    def counters(self) -> dict:
        """IDA's own statistics since its last (re)initialization (``COUNTERS``;
        None for one IDA refuses)."""
        out = {}
        for key, (name, ctype) in COUNTERS.items():
            x = ctype()
            flag = getattr(self._lib, name)(self._mem, ctypes.byref(x))
            out[key] = int(x.value) if flag == 0 else None
        return out


# SuperLU_MT's column ordering for flexdae's sparse Jacobians (SUNLinSol_SuperLUMTSetOrdering:
# 0 natural, 1 minimum degree on A^T A, 2 minimum degree on A^T + A, 3 COLAMD, SUNDIALS'
# default). Measured on quad9 strip rods in "Nodal" coordinates (GGL, kinematic rows
# scaled, docs/mesh/sparse.md): 2 took 0.84 s where 3 took 1.02-1.38 s and 1 2.5 s (32 x 2,
# N = 1330), 4.3 s where 3 took 9.1-10.6 s (64 x 4, N = 4674), and the 128 x 8 strip
# (N = 17,506) ran, which with 3 ran SuperLU_MT out of its preallocated memory
SUPERLUMT_ORDERING = 2
_LS_OFFSET = 11 * _WORD  # the Cython object's SUNLinearSolver LS (after mem, ctx, 6 fields)


@functools.cache
def _superlumt():
    """(SUNDIALS' core library, its SuperLU_MT library) of the wheel, or None."""
    try:
        import sksundae
    except ImportError:  # pragma: no cover - a hard dependency
        return None
    root = os.path.join(
        os.path.dirname(os.path.dirname(os.path.abspath(sksundae.__file__))), "scikit_sundae.libs"
    )
    libs = []
    for stem in ("libsundials_core", "libsundials_sunlinsolsuperlumt"):
        found = sorted(glob.glob(os.path.join(root, stem + "*")))
        if not found:
            return None
        try:
            libs.append(ctypes.CDLL(found[0]))
        except OSError:
            return None
    core, slu = libs
    try:
        core.SUNLinSolGetID.argtypes, core.SUNLinSolGetID.restype = [_VOID], _INT
        slu.SUNLinSolGetID_SuperLUMT.argtypes = [_VOID]
        slu.SUNLinSolGetID_SuperLUMT.restype = _INT
        slu.SUNLinSol_SuperLUMTSetOrdering.argtypes = [_VOID, _INT]
        slu.SUNLinSol_SuperLUMTSetOrdering.restype = _INT
    except AttributeError:
        return None
    return core, slu


def set_superlumt_ordering(ida, ordering: int = SUPERLUMT_ORDERING) -> bool:
    """Give the SuperLU_MT linear solver of a scikit-sundae ``IDA`` (after its
    ``init_step``, which creates it) the column ``ordering``; it applies from the next
    first factorization (each IDA (re)initialization). True if set; False, touching
    nothing, when the object's layout does not check out (``attach``) or its linear
    solver is not SuperLU_MT (its ID, asked through SUNDIALS' generic call)."""
    libs = _superlumt()
    cy = getattr(ida, "_IDA__IDA", None)
    if libs is None or cy is None or type(cy).__basicsize__ != _OBJECT_SIZE:
        return False
    if attach(ida) is None:  # the memory field must check out first
        return False
    core, slu = libs
    ls = ctypes.c_void_p.from_address(id(cy) + _LS_OFFSET).value
    if not ls or core.SUNLinSolGetID(ls) != slu.SUNLinSolGetID_SuperLUMT(None):
        return False
    return slu.SUNLinSol_SuperLUMTSetOrdering(ls, int(ordering)) == 0


_WHY: set[str] = set()


def attach(ida) -> Native | None:
    """The ``Native`` of a scikit-sundae ``IDA`` whose ``init_step`` has run, or None
    (logged once per reason) when its memory cannot be proven (module docstring);
    ``continue_after_solve`` only if its ``_initialized`` field holds True then."""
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
    initialized = ctypes.c_void_p.from_address(base + _INITIALIZED_OFFSET).value == id(True)
    return Native(lib, mem, cy if initialized else None, ctx)


def _destroy(nv, vectors) -> None:
    for v in vectors:
        nv.N_VDestroy(v)


def _unavailable(why: str) -> None:
    if why not in _WHY:
        _WHY.add(why)
        log.warning("IDA's step controller keeps its defaults: %s", why)
    return None
