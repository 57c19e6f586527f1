"""SIGINT and SIGTERM as a request to stop a run, not a crash.

``catch_interrupts()`` installs handlers for SIGINT (Ctrl-C) and SIGTERM for
the duration of a ``with`` block and restores the previous ones after it.
The first signal only records itself (``Interrupts.signum``); the code in the
block looks at it when it can stop cleanly (``flexdae.solve.ida`` between IDA
steps). A second signal aborts at once: SIGINT raises ``KeyboardInterrupt``,
SIGTERM ``SignalExit`` (or, on the command line, ``abort_exits``: the process
ends), except inside ``Interrupts.critical()`` (a flush of the outputs to
disk), which is finished first.

Handlers are installed only in the main thread of the main interpreter
(Python delivers signals there only; a Dask worker runs ``simulate`` in
threads) and only for a signal the process does not ignore: a process
started with SIGINT ignored (``nohup``, a study's worker process) is not
stopped by it. Nested blocks share the outer block's handlers and state.
A signal that arrives when the block no longer looks at it (after the
integration ended) is delivered again to the restored handler on leaving
the block, so it is never lost.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

__all__ = [
    "SIGNALS",
    "Interrupts",
    "SignalExit",
    "abort_exits",
    "catch_interrupts",
    "exit_code",
    "raise_pending",
    "sigterm_raises",
    "sweep_signals",
]

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class SignalExit(BaseException):
    """Raised by a SIGTERM that is not a request to stop a run (``sigterm_raises``) or
    by a second SIGTERM during one; ``exit_code`` 143. A BaseException, as
    ``KeyboardInterrupt`` is, so ``except Exception`` does not swallow it."""

    def __init__(self, signum: int):
        super().__init__(f"terminated by {signal.Signals(signum).name}")
        self.signum = signum


def exit_code(signum: int) -> int:
    """The shell's exit status of a process ended by ``signum``: 128 + signum
    (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + int(signum)


_EXIT_LINE: list[str] = []  # set by ``abort_exits``: a second signal ends the process


def abort_exits(line: str) -> None:
    """Make a second signal end the process at once (``os._exit(128 + signum)``) after
    writing ``line`` (``{name}``: the signal's name) to stderr, instead of raising.

    The command line's choice: an exception raised at an arbitrary point of the
    program can land inside a compiled extension's call back into Python (numba
    loading a cached kernel turned the KeyboardInterrupt into a SystemError with a
    traceback); ending the process leaves every file as after its last flush, as
    kill -9 does, which they are written to survive."""
    _EXIT_LINE[:] = [line]


def _abort(signum: int):
    if _EXIT_LINE:
        name = signal.Signals(signum).name
        os.write(2, (_EXIT_LINE[0].format(name=name) + "\n").encode())
        os._exit(exit_code(signum))
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise SignalExit(signum)


class Interrupts:
    """The signals seen by one ``catch_interrupts`` block.

    Attributes
    ----------
    signum : int or None
        The first signal received (None: none yet).
    consumed : bool
        Set by the code that stopped for the signal; a signal not consumed when
        the block ends is delivered again (module docstring).
    active : bool
        Whether handlers are installed (False in other threads: nothing arrives).
    """

    def __init__(self, active: bool):
        self.signum: int | None = None
        self.consumed = False
        self.active = active
        self.listeners: list = []  # called with signum at the first signal
        self._critical = 0
        self._pending: int | None = None

    @property
    def name(self) -> str:
        """The first signal's name (``"SIGINT"``), or ``""``."""
        return signal.Signals(self.signum).name if self.signum is not None else ""

    def handle(self, signum, frame=None) -> None:
        """The signal handler: record the first signal, abort on the second."""
        if self.signum is None:
            self.signum = signum
            for listener in self.listeners:
                listener(signum)
            return
        if self._critical:
            self._pending = signum
            return
        _abort(signum)

    @contextlib.contextmanager
    def critical(self):
        """A section that a second signal must not cut short (it aborts after it)."""
        self._critical += 1
        try:
            yield
        finally:
            self._critical -= 1
        if not self._critical and self._pending is not None:
            signum, self._pending = self._pending, None
            _abort(signum)


_ACTIVE: list[Interrupts] = []


def _installable(signum) -> bool:
    current = signal.getsignal(signum)
    return current is not None and current is not signal.SIG_IGN


@contextlib.contextmanager
def catch_interrupts():
    """Handle SIGINT and SIGTERM as a request to stop for the duration of the block.

    Yields the ``Interrupts`` that records them (module docstring for the rules).
    """
    if _ACTIVE:
        yield _ACTIVE[-1]
        return
    if threading.current_thread() is not threading.main_thread():
        yield Interrupts(active=False)
        return
    state = Interrupts(active=True)
    previous = {}
    for signum in SIGNALS:
        if _installable(signum):
            previous[signum] = signal.signal(signum, state.handle)
    state.active = bool(previous)
    _ACTIVE.append(state)
    try:
        yield state
    except BaseException:
        state.consumed = True  # the block ends with an exception (an abort): nothing to resend
        raise
    finally:
        _ACTIVE.remove(state)
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if state.signum is not None and not state.consumed and state.signum in previous:
            signal.raise_signal(state.signum)  # to the restored handler: not lost


def _raise_signal_exit(signum, frame):
    raise SignalExit(signum)


@contextlib.contextmanager
def sigterm_raises():
    """SIGTERM raises ``SignalExit`` in the main thread for the duration of the block
    (the command line: a terminated study writes what it has, as on Ctrl-C).
    Nothing is changed where SIGTERM is ignored or in other threads."""
    if threading.current_thread() is not threading.main_thread() or not _installable(
        signal.SIGTERM
    ):
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_signal_exit)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


_SWEEP: list[int] = []  # the signals a ``sweep_signals`` handler raised for


@contextlib.contextmanager
def sweep_signals():
    """For a sweep of many points run from this process (``flexdae.studies``): SIGINT
    raises ``KeyboardInterrupt`` and SIGTERM ``SignalExit``, as Python's default and
    ``sigterm_raises`` do, and each signal is remembered.

    An exception raised by a signal handler can be dropped by Python: raised while
    it runs an at-fork or finalizer callback, it is reported as "Exception ignored
    in ..." and the program goes on (seen once in CI: a Ctrl-C met logging's at-fork
    callback of a worker process's fork, and the sweep ran to its end).
    ``raise_pending``, called after each point (``runner``), raises such a signal
    again; Python's report of the dropped exception (``sys.unraisablehook``) is left
    out for these. Nothing changes in other threads or for a signal the process
    ignores."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handle(signum, frame):
        _SWEEP.append(signum)
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise SignalExit(signum)

    def unraisable(info):  # Python's report of a dropped exception: silent for ours
        if not (isinstance(info.exc_value, KeyboardInterrupt | SignalExit) and _SWEEP):
            hook(info)

    previous = {}
    for signum in SIGNALS:
        if _installable(signum):
            previous[signum] = signal.signal(signum, handle)
    hook, sys.unraisablehook = sys.unraisablehook, unraisable
    try:
        yield
    finally:
        sys.unraisablehook = hook
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        _SWEEP.clear()


def raise_pending() -> None:
    """Raise the interrupt of a signal that ``sweep_signals`` saw, if its exception was
    dropped (see there); nothing otherwise."""
    if _SWEEP:
        signum = _SWEEP[-1]
        _SWEEP.clear()
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise SignalExit(signum)
