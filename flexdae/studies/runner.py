"""Running the independent points of a study: in-process, in worker processes, on Dask.

Two ways, for two needs:

- ``pool(jobs, scheduler)`` and ``gather(tasks, run, executor, ...)``: a
  ``concurrent.futures`` executor (none: in this process; a
  ``ProcessPoolExecutor``; a Dask distributed executor, dask imported only
  then) for points that end by themselves (the work-precision grid);
- ``run_isolated(items, run, jobs=, timeout=, ...)``: one forked process per
  point with a wall-time limit, a point that hangs killed and a process that
  dies reported (the stress sweeps, which look for exactly those).

``run`` is a module-level function that returns a plain-data record and
never raises; what a lost point's record holds is the caller's (``lost``).
"""

from __future__ import annotations

import multiprocessing as mp
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from multiprocessing.connection import wait

from flexdae.errors import FlexdaeError

__all__ = ["gather", "pool", "run_isolated"]


def pool(jobs: int, scheduler=None, *, who: str = "work_precision"):
    """An executor for ``gather``: ``(executor or None, description, close(wait=True))``.

    Parameters
    ----------
    jobs : int
        1: None (run in this process); N > 1: a ProcessPoolExecutor of N processes.
    scheduler : str or distributed.Client, optional
        A Dask scheduler address or client (``jobs`` is then ignored).
    who : str
        The caller's name in error messages.
    """
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise FlexdaeError(
                f"{who}: scheduler= needs Dask distributed, which is not installed; "
                "pip install dask distributed (or run with --jobs N for local processes)"
            ) from None
        if isinstance(scheduler, str):
            client = Client(scheduler)
            close = client.close
            where = f"dask scheduler {scheduler}"
        else:  # a distributed.Client the caller owns
            client = scheduler
            close = None
            where = f"dask client {getattr(client, 'scheduler', client)}"
        ex = client.get_executor(pure=False)

        def closer(wait=True):
            ex.shutdown(wait=wait)
            if close is not None:
                close()

        return ex, where, closer
    if jobs == 1:
        return None, "in-process", lambda wait=True: None
    ex = ProcessPoolExecutor(max_workers=jobs)

    def closer(wait=True):
        ex.shutdown(wait=wait, cancel_futures=not wait)

    return ex, f"ProcessPoolExecutor({jobs} processes)", closer


def gather(
    tasks,
    run: Callable,
    executor,
    *,
    lost: Callable,
    finish: Callable | None = None,
    abort: Callable | None = None,
) -> dict:
    """Run ``run(*args)`` for each ``(key, args)`` of ``tasks``; records by key.

    ``executor`` None runs them here in order, else they are submitted to it
    and collected as they complete. A point whose worker is lost gets
    ``lost(key, args, exc)``. ``finish(key, record, done, total)`` is called
    after each point; ``abort(records)`` is asked then, and an exception it
    returns is raised at once, the points not yet started being cancelled.
    """
    records = {}
    n = len(tasks)

    def done(key, rec):
        records[key] = rec
        if finish is not None:
            finish(key, rec, len(records), n)
        return abort(records) if abort is not None else None

    if executor is None:
        for key, args in tasks:
            stop = done(key, run(*args))
            if stop is not None:
                raise stop
        return records
    futures: dict[Future, tuple] = {executor.submit(run, *args): (key, args) for key, args in tasks}
    for fut in as_completed(futures):
        key, args = futures[fut]
        try:
            rec = fut.result()
        except Exception as exc:  # noqa: BLE001 - a lost worker fails the point, not the study
            rec = lost(key, args, exc)
        stop = done(key, rec)
        if stop is not None:
            for f in futures:
                f.cancel()
            raise stop
    return records


def context():
    """The multiprocessing context of ``run_isolated``: fork where there is one."""
    methods = mp.get_all_start_methods()
    return mp.get_context("fork" if "fork" in methods else "spawn")


def _child(conn, run, item) -> None:
    try:
        rec = run(item)
    except BaseException as exc:  # noqa: BLE001 - report, then let the process end
        rec = {"status": "unclean", "error_type": type(exc).__name__, "message": repr(exc)}
    try:
        conn.send(rec)
    finally:
        conn.close()


def run_isolated(
    items: list,
    run: Callable,
    *,
    jobs: int,
    timeout: float,
    lost: Callable,
    finish: Callable | None = None,
) -> list[dict]:
    """Run ``run(item)`` for each item in its own process, at most ``jobs`` at a time.

    Each item gets ``timeout`` seconds of wall time; then its process is
    killed and its record is ``lost(item, "timeout", message, wall)``. A
    process that ends without sending its record gets ``lost(item,
    "crashed", message with the exit code, wall)``. ``finish(record, done,
    total)`` is called as each item ends. Records come back in the order of
    ``items``.
    """
    ctx = context()
    todo = list(enumerate(items))
    running: dict = {}  # conn -> (index, item, process, start)
    records: dict[int, dict] = {}
    n = len(items)

    def done(i, rec):
        records[i] = rec
        if finish is not None:
            finish(rec, len(records), n)

    while todo or running:
        while todo and len(running) < jobs:
            i, item = todo.pop(0)
            r, w = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(w, run, item), daemon=True)
            proc.start()
            w.close()
            running[r] = (i, item, proc, time.perf_counter())
        now = time.perf_counter()
        next_deadline = min(start + timeout for _, _, _, start in running.values())
        ready = wait(list(running), timeout=max(0.0, next_deadline - now))
        for conn in ready:
            i, item, proc, start = running.pop(conn)
            try:
                rec = conn.recv()
            except (EOFError, OSError):
                proc.join(5)
                rec = lost(
                    item,
                    "crashed",
                    f"worker process ended without a record (exit code {proc.exitcode})",
                    time.perf_counter() - start,
                )
            conn.close()
            proc.join(5)
            done(i, rec)
        now = time.perf_counter()
        for conn, (i, item, proc, start) in list(running.items()):
            if now - start >= timeout:
                proc.kill()
                proc.join(5)
                conn.close()
                del running[conn]
                done(i, lost(item, "timeout", f"killed after {timeout:g} s", now - start))
    return [records[i] for i in range(n)]
