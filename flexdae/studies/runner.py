"""Running the independent points of a study: here, in local processes, or on Dask.

One runner for the work-precision grid and the stress sweeps.
``Runner(jobs=, scheduler=, timeout=)`` decides where the points run:

- in this process (``jobs=1`` and no ``timeout``): one after the other, not
  isolated (a point that crashes the interpreter ends the study; one that
  hangs hangs it);
- in local processes (``jobs=N > 1``, or any ``timeout``): one process per
  point (forked from this one where the platform can, so compiled code and
  imported cases are inherited), at most ``N`` at a time;
- on a Dask distributed cluster (``scheduler=`` an address or a
  ``distributed.Client``; ``jobs`` is then ignored; dask is imported only
  then).

``Runner.map(tasks, point, lost=...)`` runs ``point(*args)`` for each
``(key, args)`` of ``tasks`` and returns the records by key, the same
whoever ran them (the caller writes its result files from them).
``point`` is a module-level (picklable) function that returns a plain-data
dict and does not raise. What happens otherwise is the same on every backend:

- **per-point timeout** (``timeout`` [s], wall time): the point is recorded
  as ``lost(key, args, "timeout", message, wall)`` and the study goes on. A
  local process is killed. Dask cannot stop a task that is running: the
  point's future is cancelled and its worker process ended, which ends the
  run; the worker's nanny starts a new one (``dask worker`` runs under a
  nanny by default). The other points running on that worker die with it
  and are retried (below). A worker without a nanny (``dask worker
  --no-nanny``) is not ended (nothing would replace it): it runs the point
  to its end, one of its threads busy until then. On Dask the limit counts
  from submission; the runner submits at most as many points as the cluster
  has threads, so that is about when a point starts.
- **a worker that dies** (a local process that ends without sending its
  record: a segfault, ``os._exit``, the OOM killer; a Dask worker lost while
  it had the point): the point is run once more; if its worker dies again it
  is recorded as ``lost(key, args, "crashed", message, wall)``, never
  dropped. Dask's scheduler also reruns such a task on its own, up to its
  ``distributed.scheduler.allowed-failures`` (default 3) times before
  flexdae sees a failure; start it with
  ``DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=0`` for exactly one retry
  (the runner logs a warning when the scheduler allows more).
- **a point that raises** (a bug in ``point``): ``lost(key, args,
  "raised", message with the traceback's tail, wall)``, not retried.

Every record gets ``attempts`` (1, or 2 after a retry) and ``retry`` (why
the first attempt was lost, or ""). ``finish(key, record, done, total)`` is
called after each point and ``abort(records)`` asked: an exception it returns
is raised at once, the points not yet finished being cancelled (killed
locally). With ``bar=True`` a tqdm progress bar counts the points on stderr
(when tqdm is installed and stderr is a terminal); each point is logged at
INFO either way. ``echo(line)`` prints a line without breaking that bar.

Interrupts: a local worker process ignores SIGINT and SIGTERM (a Ctrl-C in a
terminal reaches every process of its group); the signal ends ``map`` in the
calling process (KeyboardInterrupt, or ``interrupts.SignalExit`` under
``sigterm_raises``), which kills the points still running and records
nothing for them, so a resumed study runs them again.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import signal
import time
import traceback
import uuid
from collections import Counter, deque
from collections.abc import Callable, Hashable, Sequence
from multiprocessing.connection import wait

from flexdae.errors import FlexdaeError, InputError
from flexdae.solve import interrupts

__all__ = ["RETRIES", "Runner", "context", "echo"]

logger = logging.getLogger(__name__)

RETRIES = 1  # reruns of a point whose worker died
WHY = ("timeout", "crashed", "raised")  # what ``lost`` is told


def context():
    """The multiprocessing context of the local processes: fork where there is one."""
    methods = mp.get_all_start_methods()
    return mp.get_context("fork" if "fork" in methods else "spawn")


def echo(line: str) -> None:
    """Print ``line`` on stdout above a running progress bar (plain print without tqdm)."""
    try:
        from tqdm import tqdm
    except ImportError:
        print(line, flush=True)
    else:
        tqdm.write(line)


def _raised(exc: BaseException) -> tuple:
    tail = "".join(traceback.format_exception(exc)[-6:])
    return "raised", f"{type(exc).__name__}: {exc}\n{tail}"


def _attempt(point: Callable, args: tuple):
    """Run one point; ``("ok", record)`` or ``("raised", message)``.

    A KeyboardInterrupt or SystemExit is not caught here: in this process it
    ends the study as it would any program.
    """
    try:
        return "ok", point(*args)
    except Exception as exc:  # noqa: BLE001 - reported as the point's record
        return _raised(exc)


def _child(conn, point, args) -> None:
    # a Ctrl-C in the terminal reaches the whole process group: the parent stops the
    # study (and kills this process); the point must not stop itself half-way and be
    # recorded as finished
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)
    try:
        try:
            outcome = _attempt(point, args)
        except BaseException as exc:  # noqa: BLE001 - a worker process reports, then ends
            outcome = _raised(exc)
        conn.send(outcome)
    finally:
        conn.close()


class _Collect:
    """Records by key, the finish/abort callbacks and the progress bar of one ``map``."""

    def __init__(self, n, lost, finish, abort, bar, desc):
        self.records: dict = {}
        self.n = n
        self.lost = lost
        self.finish = finish
        self.abort = abort
        self.counts: Counter = Counter()
        self.bar = None
        if bar and n:
            try:
                from tqdm import tqdm
            except ImportError:
                pass
            else:  # disable=None: no bar when stderr is not a terminal
                self.bar = tqdm(total=n, desc=desc, unit="point", disable=None)

    def add(self, key, args, outcome: tuple, wall: float, attempts: int, retry: str):
        """Record a point's outcome; raise the exception ``abort`` returns, if any."""
        kind, value = outcome
        rec = value if kind == "ok" else self.lost(key, args, kind, value, wall)
        rec["attempts"] = attempts
        rec["retry"] = retry
        self.records[key] = rec
        status = rec.get("status", kind)
        self.counts[status] += 1
        logger.info("[%d/%d] %s: %s", len(self.records), self.n, key, status)
        if self.bar is not None:
            self.bar.set_postfix_str(", ".join(f"{s} {c}" for s, c in self.counts.items()))
            self.bar.update()
        if self.finish is not None:
            self.finish(key, rec, len(self.records), self.n)
        stop = self.abort(self.records) if self.abort is not None else None
        if stop is not None:
            raise stop
        interrupts.raise_pending()  # a signal whose exception Python dropped (sweep_signals)

    def close(self):
        if self.bar is not None:
            self.bar.close()


class Runner:
    """Where the points of a study run; see the module docstring for the rules.

    Parameters
    ----------
    jobs : int
        Local processes at a time (1: in this process unless ``timeout`` is given).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address (``tcp://host:8786``) or a client the caller
        owns (not closed here); ``jobs`` is then ignored.
    timeout : float, optional
        Wall-time limit of each point [s]; None: none.
    who : str
        The caller's name, in error messages.

    Attributes
    ----------
    where : str
        What runs the points (for reports), e.g. ``"2 local processes"``.
    """

    def __init__(self, *, jobs: int = 1, scheduler=None, timeout=None, who: str = "study"):
        if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
            raise InputError(f"{who}: jobs must be an integer >= 1, got {jobs!r}")
        if timeout is not None and not (
            isinstance(timeout, int | float) and not isinstance(timeout, bool) and timeout > 0
        ):
            raise InputError(
                f"{who}: timeout must be a positive number of seconds, got {timeout!r}"
            )
        self.jobs = jobs
        self.timeout = None if timeout is None else float(timeout)
        self.who = who
        self.client = None
        self._own_client = False
        if scheduler is not None:
            self.client, self._own_client = _connect(scheduler, who)
            self.where = f"dask scheduler {self.client.scheduler.address}"
            _warn_allowed_failures(self.client)
        elif jobs == 1 and timeout is None:
            self.where = "in-process"
        else:
            self.where = f"{jobs} local process{'es' if jobs > 1 else ''}"

    @property
    def forks(self) -> bool:
        """Whether points run in processes forked from this one (then warm them up here)."""
        local = self.client is None and self.where != "in-process"
        return local and context().get_start_method() == "fork"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """Close the Dask client if this runner opened it."""
        if self.client is not None and self._own_client:
            self.client.close()
        self.client = None

    def map(
        self,
        tasks: Sequence[tuple[Hashable, tuple]],
        point: Callable,
        *,
        lost: Callable,
        finish: Callable | None = None,
        abort: Callable | None = None,
        bar: bool = False,
        desc: str | None = None,
    ) -> dict:
        """Run ``point(*args)`` for each ``(key, args)``; the records by key.

        ``lost(key, args, why, message, wall)`` makes the record of a point
        that timed out, crashed twice or raised (``why`` one of ``WHY``);
        ``finish``, ``abort`` and ``bar`` as in the module docstring.
        """
        tasks = list(tasks)
        collect = _Collect(len(tasks), lost, finish, abort, bar, desc or self.who)
        try:
            if self.client is not None:
                _map_dask(self.client, tasks, point, self.timeout, collect, self.who)
            elif self.where == "in-process":
                _map_inline(tasks, point, collect)
            else:
                _map_processes(tasks, point, self.jobs, self.timeout, collect)
        finally:
            collect.close()
        return collect.records


def _timeout_message(timeout: float) -> str:
    return f"still running after the {timeout:g} s limit"


def _crash_message(first: str, again: str) -> str:
    if first == again:
        return f"{again}, on both attempts (retried once)"
    return f"{again}; on the first attempt: {first} (retried once)"


# -- in this process ------------------------------------------------------------------------
def _map_inline(tasks, point, collect: _Collect) -> None:
    for key, args in tasks:
        t0 = time.perf_counter()
        outcome = _attempt(point, args)
        collect.add(key, args, outcome, time.perf_counter() - t0, 1, "")


# -- local processes ------------------------------------------------------------------------
def _map_processes(tasks, point, jobs: int, timeout, collect: _Collect) -> None:
    ctx = context()
    todo = deque((key, args, 1, "") for key, args in tasks)
    running: dict = {}  # conn -> (key, args, attempt, retry, process, start)

    def end(conn, proc):
        conn.close()
        proc.join(5)

    try:
        while todo or running:
            while todo and len(running) < jobs:
                key, args, attempt, retry = todo.popleft()
                r, w = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_child, args=(w, point, args), daemon=True)
                proc.start()
                w.close()
                running[r] = (key, args, attempt, retry, proc, time.perf_counter())
            limit = None
            if timeout is not None:
                first = min(item[-1] for item in running.values())
                limit = max(0.0, first + timeout - time.perf_counter())
            for conn in wait(list(running), timeout=limit):
                key, args, attempt, retry, proc, start = running.pop(conn)
                try:
                    outcome = conn.recv()
                except (EOFError, OSError):
                    outcome = None
                end(conn, proc)
                wall = time.perf_counter() - start
                if outcome is not None:
                    collect.add(key, args, outcome, wall, attempt, retry)
                    continue
                why = f"worker process ended without a record (exit code {proc.exitcode})"
                if attempt <= RETRIES:
                    logger.warning("%s: %s; running it once more", key, why)
                    todo.appendleft((key, args, attempt + 1, why))
                else:
                    collect.add(
                        key, args, ("crashed", _crash_message(retry, why)), wall, attempt, retry
                    )
            now = time.perf_counter()
            for conn, (key, args, attempt, retry, proc, start) in list(running.items()):
                if timeout is not None and now - start >= timeout:
                    proc.kill()
                    del running[conn]
                    end(conn, proc)
                    message = f"killed: {_timeout_message(timeout)}"
                    collect.add(key, args, ("timeout", message), now - start, attempt, retry)
    finally:
        for conn, (*_, proc, _start) in running.items():
            proc.kill()
            end(conn, proc)


# -- Dask -------------------------------------------------------------------------------------
def _connect(scheduler, who: str):
    """``(client, owned)`` for a scheduler address or a caller's client."""
    try:
        from distributed import Client
    except ImportError:
        raise FlexdaeError(
            f"{who}: scheduler= needs Dask distributed, which is not installed: "
            "pip install 'flexdae[distributed]' (or pip install dask distributed), "
            "or run with --jobs N for local processes"
        ) from None
    if isinstance(scheduler, str):
        try:
            return Client(scheduler, timeout="20s"), True
        except OSError as exc:  # includes the connection's TimeoutError
            raise FlexdaeError(
                f"{who}: cannot reach the Dask scheduler at {scheduler!r} ({exc}); "
                "start one with `dask scheduler` and give the address it prints"
            ) from None
    return scheduler, False


def _warn_allowed_failures(client) -> None:
    try:
        allowed = client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.allowed_failures)
    except Exception as exc:  # noqa: BLE001 - a diagnostic only
        logger.info("could not read the scheduler's allowed-failures: %s", exc)
        return
    if allowed:
        logger.warning(
            "the Dask scheduler reruns a task whose worker died up to %d times before "
            "flexdae's one retry; start it with DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=0 "
            "for a single retry",
            allowed,
        )


def _threads(client) -> int:
    return sum(client.nthreads().values())


def _cancel_and_restart(client, fut) -> str:
    """Cancel ``fut`` and end the worker running it, if a nanny will start a new one.

    Dask cannot interrupt a running task, and ``Client.restart_workers`` first
    waits for the worker to close gracefully, which waits for that very task
    (and then for the new worker to connect): the study would stall. So the
    worker process is ended at once (``os._exit`` run on it) and its nanny
    starts a new one, as after any crash. Returns what happened, for the
    point's message.
    """
    worker = next((w for w, keys in client.processing().items() if fut.key in keys), None)
    fut.cancel()
    if worker is None:
        return "its worker was not found (it may have finished meanwhile)"
    info = client.scheduler_info()["workers"].get(worker, {})
    if not info.get("nanny"):
        return f"its worker {worker} has no nanny to restart it and runs the point to its end"
    client.run(os._exit, 1, workers=[worker], on_error="return")
    return f"its worker {worker} was ended (its nanny starts a new one)"


def _lost_message(exc: Exception) -> str:
    """Why Dask gave no result: the worker that died (KilledWorker), or Dask's error."""
    worker = getattr(getattr(exc, "last_worker", None), "address", None)
    if worker is not None:
        return f"its Dask worker {worker} died while running it"
    text = str(exc).strip().splitlines()
    return f"Dask lost it ({type(exc).__name__}: {text[0][:200] if text else ''})"


def _map_dask(client, tasks, point, timeout, collect: _Collect, who: str) -> None:
    from distributed import wait as dask_wait

    tag = f"flexdae-{who}-{uuid.uuid4().hex[:8]}"
    todo = deque((i, key, args, 1, "") for i, (key, args) in enumerate(tasks))
    running: dict = {}  # future -> (i, key, args, attempt, retry, submitted)
    waiting_logged = False

    try:
        while todo or running:
            free = _threads(client) - len(running)
            while todo and free > 0:
                i, key, args, attempt, retry = todo.popleft()
                fut = client.submit(_attempt, point, args, key=f"{tag}-{i}-{attempt}", pure=False)
                running[fut] = (i, key, args, attempt, retry, time.perf_counter())
                free -= 1
            if not running:
                if not waiting_logged:
                    logger.warning("%s: the Dask cluster has no workers yet; waiting", who)
                    waiting_logged = True
                time.sleep(0.5)
                continue
            limit = 1.0  # look at the cluster's threads at least every second
            if timeout is not None:
                first = min(item[-1] for item in running.values())
                limit = min(limit, max(0.0, first + timeout - time.perf_counter()))
            try:
                with client.as_current():
                    ready = dask_wait(list(running), timeout=limit, return_when="FIRST_COMPLETED")
                finished = ready.done
            except TimeoutError:
                finished = ()
            for fut in finished:
                i, key, args, attempt, retry, start = running.pop(fut)
                wall = time.perf_counter() - start
                try:
                    outcome = fut.result()
                except Exception as exc:  # noqa: BLE001 - the worker was lost, not the point
                    why = _lost_message(exc)
                    if attempt <= RETRIES:
                        logger.warning("%s: %s; running it once more", key, why)
                        todo.appendleft((i, key, args, attempt + 1, why))
                    else:
                        outcome = ("crashed", _crash_message(retry, why))
                        collect.add(key, args, outcome, wall, attempt, retry)
                    continue
                finally:
                    fut.release()
                collect.add(key, args, outcome, wall, attempt, retry)
            now = time.perf_counter()
            for fut, (_i, key, args, attempt, retry, start) in list(running.items()):
                if timeout is not None and now - start >= timeout:
                    del running[fut]
                    what = _cancel_and_restart(client, fut)
                    message = f"{_timeout_message(timeout)}: cancelled, {what}"
                    logger.info("%s: %s", key, message)
                    collect.add(key, args, ("timeout", message), now - start, attempt, retry)
    finally:
        for fut in running:
            fut.cancel()
