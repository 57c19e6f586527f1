"""Where a run's outputs go while it runs: memory, a results file, a callback.

When the outputs go somewhere as the run goes (``simulate(..., save=path)``
or ``on_flush``), or when holding IDA's whole state history would not fit in
memory, ``flexdae.solve.ida`` hands each integrated state to ``Outputs.add``
(``Outputs.extend`` for the rows of an ``IDA.solve`` call paused for a flush).
``Outputs`` keeps the raw states of the rows not yet post-processed and, when
a flush is due, post-processes them
(``solve.postprocess._postprocess``: the same per-row computations as one call at the end,
so the results are the same numbers), appends them to the results file
(``post.results.ResultsWriter``: flushed to disk each time), calls
``on_flush`` with them, and copies them into the arrays of the final Results
(``hold``; otherwise only the last row is kept).

A flush is due at the first output (so the file exists from the start), then
every ``interval`` seconds of wall time (default ``FLUSH_INTERVAL``), every
``every`` output times if given, when the raw buffer is full (``BUFFER_BYTES``
of states) and at the end. A run killed at
any moment leaves a file with every output to its last flush.

Memory and disk. ``estimate(system, formulation, T)`` gives the bytes of a
run's Results (what they hold over T output times) and of IDA's state history
(y and y' over the T outputs, which a single ``IDA.solve`` call returns);
``available_memory()`` what the machine has free (``MemAvailable``), and
``check_free_space`` refuses a results file that would not fit on its disk.
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
import time
from collections.abc import Callable

import numpy as np

from flexdae.errors import OutputError
from flexdae.post.results import Results, ResultsWriter, Status

__all__ = [
    "BUFFER_BYTES",
    "FLUSH_INTERVAL",
    "MEMORY_FRACTION",
    "Outputs",
    "Sink",
    "available_memory",
    "check_free_space",
    "check_save_path",
    "estimate",
]

log = logging.getLogger(__name__)

FLUSH_INTERVAL = 10.0  # s of wall time between two flushes of a run's outputs (default)
BUFFER_BYTES = 32 * 2**20  # raw states held before they are post-processed and flushed
MEMORY_FRACTION = 0.8  # of the available memory a run's outputs may take (memory_limit default)
CLOCK_EVERY = 16  # outputs between two looks at the clock (a flush is due by wall time)
DISK_MARGIN = 1.05  # a results file needs this x its estimate free on its disk (+ 1 MB)


def row_floats(system, formulation: str) -> int:
    """Numbers a Results holds per output time: t, q, v, a, lam (and mu for GGL),
    force and moment of each joint on each of its bodies, drift and energies."""
    joint_bodies = sum(len({tm.body for tm in c.terms}) for c in system.constraints)
    mu = system.nc if formulation == "ggl" else 0
    return 1 + 3 * system.nq + system.nc + mu + 3 * joint_bodies + 2 + 3


def estimate(system, formulation: str, T: int) -> dict:
    """Memory [bytes] of a run's outputs over ``T`` output times.

    Returns
    -------
    dict
        ``results``: the Results arrays (8-byte floats, ``row_floats`` per row);
        the results file takes about as much. ``history``: IDA's y and y' at every
        output time (2 N floats per row), held at once when all outputs come from one
        ``IDA.solve`` call.
    """
    N = system.layout.size(formulation)
    return {"results": 8 * T * row_floats(system, formulation), "history": 8 * T * 2 * N}


def available_memory() -> int | None:
    """Memory the machine can give without swapping [bytes] (Linux ``MemAvailable``;
    elsewhere the free physical pages), or None if unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def size_text(n: float) -> str:
    """``n`` bytes as a short figure (``"1.4 GB"``)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def check_save_path(save) -> str:
    """The results file ``save`` as a path, if its folder exists and can be written.

    Raises
    ------
    OutputError
        Naming the path: its folder is missing or not a folder, the path is a
        folder, or a file cannot be created there.
    """
    path = os.fspath(save)
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise OutputError(f"simulate: save = {path!r} is a folder; give a file name (results.h5)")
    if not os.path.isdir(folder):
        raise OutputError(
            f"simulate: save = {path!r}: its folder {folder!r} does not exist (or is not a "
            "folder); create it first"
        )
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".flexdae-write-test-"):
            pass
    except OSError as exc:
        raise OutputError(
            f"simulate: save = {path!r}: cannot write in {folder!r} ({exc.strerror or exc})"
        ) from None
    return path


def check_free_space(path: str, need: float, what: str = "simulate: save") -> None:
    """Raise OutputError if the disk of ``path`` has less than ``need`` bytes free (with a
    margin), naming the path, the estimate, the free space and what reduces it."""
    folder = os.path.dirname(os.path.abspath(path))
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return
    if free < DISK_MARGIN * need + 2**20:
        raise OutputError(
            f"{what} = {path!r}: the outputs need about {size_text(need)} and its disk has "
            f"{size_text(free)} free; free some space, write elsewhere, or output less often "
            "(a larger dt_out, fewer t_out)"
        )


class Sink:
    """The results file and the callback a run's outputs go to as it runs.

    Parameters
    ----------
    path : str or None
        The results file (``simulate``'s ``save``).
    on_flush : callable(Results) or None
        Called with each new chunk of outputs once it is in the file.
    append : bool
        Append to ``path`` (a resumed run: the file holds the rows up to ``t0``).
    t0 : float
        The run's first output time [s].
    """

    def __init__(self, path, on_flush: Callable | None, *, append: bool, t0: float):
        self.path, self.on_flush, self.append_to, self.t0 = path, on_flush, append, t0
        self.writer: ResultsWriter | None = None
        self.flushes = 0
        self.error: Exception | None = None  # the first failure: nothing is written after it

    def write(self, chunk: Results, first: bool) -> None:
        """Append ``chunk`` (the first one opens the file) and call ``on_flush``; a
        failure is kept in ``error`` (the file keeps its last flush), not raised."""
        if self.error is not None:
            return
        stage = "file"
        try:
            if first and self.append_to:  # the file has the row at t0 already
                rest = _drop_first(chunk)
            else:
                rest = chunk
            if self.path is not None:
                if first:
                    opener = ResultsWriter.resume if self.append_to else None
                    self.writer = (
                        opener(self.path, self.t0, chunk)
                        if opener
                        else ResultsWriter.create(self.path, chunk)
                    )
                self.writer.append(rest)
            self.flushes += 1
            stage = "callback"
            if self.on_flush is not None and rest.t.size:
                self.on_flush(rest)
        except Exception as exc:  # noqa: BLE001 - the run stops with it (CALLBACK_ERROR)
            if stage == "file" and not isinstance(exc, OutputError):
                exc = OutputError(
                    f"writing the outputs to {self.path!r} failed ({type(exc).__name__}: {exc})"
                )
            self.error = exc
            self.close()

    def finish(self, final: Results) -> None:
        if self.writer is not None:
            self.writer.finish(final)

    def close(self) -> None:
        if self.writer is not None:
            try:
                self.writer.close()
            except Exception:  # noqa: BLE001 - closing after a failure: keep the first error
                pass


def _drop_first(chunk: Results) -> Results:
    from flexdae.post.results import _rows

    return _rows(chunk, slice(1, None))


class Outputs:
    """The integrated states of a run, post-processed and flushed as it goes.

    Parameters
    ----------
    postprocess : callable(t, Y) -> dict
        The Results fields of rows ``t`` (T,), ``Y`` (T, N) (``solve.postprocess._postprocess``).
    make : callable(parts: dict) -> Results
        A Results of post-processed rows (status and options of a run in progress).
    T, N : int
        Output times of the run and DAE variables.
    hold : bool
        Keep every row for the final Results (False: the last one only).
    sink : Sink or None
    interval : float
        Seconds of wall time between flushes.
    every : int or None
        Also flush every this many output times.
    """

    def __init__(self, postprocess, make, T: int, N: int, *, hold, sink, interval, every=None):
        self.postprocess, self.make, self.T = postprocess, make, T
        self.hold, self.sink = hold, sink
        self.interval = float(interval)
        cap = max(16, BUFFER_BYTES // (8 * max(N, 1)))
        self.size = int(min(T, cap if every is None else min(cap, every)))
        self.t = np.empty(self.size)
        self.Y = np.empty((self.size, N))
        self.k = 0  # rows in the raw buffer
        self.n = 0  # rows post-processed
        self.full = None  # the held Results fields of all rows
        self.last = None  # the last chunk's fields (hold=False)
        self.post_time = self.flush_time = 0.0
        self.clock = time.perf_counter()

    @property
    def error(self) -> Exception | None:
        """Why the outputs could not be written (``Sink.error``), or None."""
        return None if self.sink is None else self.sink.error

    def add(self, t: float, y) -> None:
        """One integrated output (time [s], IDA's state); flush when due (the clock is
        read every ``CLOCK_EVERY`` outputs)."""
        k = self.k
        self.t[k] = t
        self.Y[k] = y
        self.k = k + 1
        if self.k == self.size or (
            self.sink is not None
            and not k % CLOCK_EVERY
            and (not self.n or time.perf_counter() - self.clock >= self.interval)
        ):
            self.flush()  # (the first output at once: the file exists from the start)

    def extend(self, t, Y) -> None:
        """Many integrated outputs at once (``IDA.solve``'s rows): flushed when the
        buffer is full, and once at the end if a flush is due."""
        i, n = 0, len(t)
        while i < n:
            m = min(n - i, self.size - self.k)
            self.t[self.k : self.k + m] = t[i : i + m]
            self.Y[self.k : self.k + m] = Y[i : i + m]
            self.k += m
            i += m
            if self.k == self.size:
                self.flush()
        if self.sink is not None and time.perf_counter() - self.clock >= self.interval:
            self.flush()

    @property
    def rows(self) -> int:
        return self.n + self.k

    def flush(self) -> None:
        """Post-process the rows in the buffer and send them on (file, callback)."""
        if not self.k:
            return
        t0 = time.perf_counter()
        # copies: the results' q, v, mu are views of the states, and the buffer is reused
        parts = self.postprocess(self.t[: self.k].copy(), self.Y[: self.k].copy())
        t1 = time.perf_counter()
        first = self.n == 0
        if self.hold:
            if self.full is None:
                self.full = _allocate(parts, self.T)
            _put(self.full, parts, self.n)
        else:
            self.last = parts
        self.n += self.k
        self.k = 0
        self.post_time += t1 - t0
        if self.sink is not None:
            self.sink.write(self.make(parts), first)
        self.flush_time += time.perf_counter() - t1
        self.clock = time.perf_counter()

    def fields(self) -> dict:
        """The Results fields of the rows kept (all, or the last one)."""
        self.flush()
        if self.hold:
            return _take(self.full, slice(0, self.n))
        return _take(self.last, slice(-1, None))


def _allocate(parts, T: int):
    """Arrays of T rows shaped as the series in ``parts`` (nested dicts kept)."""
    if isinstance(parts, dict):
        return {k: _allocate(v, T) for k, v in parts.items()}
    if isinstance(parts, np.ndarray):
        return np.empty((T, *parts.shape[1:]), dtype=parts.dtype)
    return parts


def _put(full, parts, n: int) -> None:
    for k, v in parts.items():
        if isinstance(v, dict):
            _put(full[k], v, n)
        elif isinstance(v, np.ndarray):
            full[k][n : n + v.shape[0]] = v


def _take(full, rows: slice):
    if isinstance(full, dict):
        return {k: _take(v, rows) for k, v in full.items()}
    if isinstance(full, np.ndarray):
        return full[rows]
    return full


def in_progress(formulation: str, options: dict, parts: dict) -> Results:
    """A Results of rows of a run still going (what a flush sends on)."""
    return Results(
        status=Status.INTERRUPTED,
        message="in progress",
        formulation=formulation,
        options=options,
        **parts,
    )
