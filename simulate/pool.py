"""Where a batch's tasks run: local worker processes, or a dask.distributed cluster.

Both yield ``(i, value)`` as task ``i`` finishes, where ``value`` is what the
task returned or the exception that took it (the callers' tasks never raise,
so an exception means the worker was lost).  Neither kind of worker writes
anything: results come back to the command, which alone writes the output
directory.

Local workers end with the command
----------------------------------
A pool worker is forked from the command, so the kernel is asked to kill it
when the command dies (``prctl(PR_SET_PDEATHSIG, SIGKILL)``, Linux; elsewhere
a thread that polls the parent's pid once a second).  Without it a command
killed with SIGKILL left its workers behind for good: a worker finishing its
run blocks on the full result pipe, whose reading end it inherited itself.
The signal is bound to the thread that forked the worker; here that is the
thread iterating :func:`local`, which lives as long as the pool.

A worker that dies (killed, out of memory, a crash in C) breaks the whole
:class:`~concurrent.futures.ProcessPoolExecutor`; :func:`local` then starts a
new pool and gives the tasks that were in flight another try, up to
:data:`ATTEMPTS` in all (as dask does by default), after which the task gets a
:class:`WorkerDied` naming how the worker died.  Tasks are handed to the pool
no faster than workers free up, so a broken pool takes no queued task with it.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from .store import EnsembleError, one_line

__all__ = ["ATTEMPTS", "WorkerDied", "bind_to_parent", "dask_client", "local", "on_dask"]

#: Attempts at a task whose worker dies under it (dask's default
#: ``distributed.scheduler.allowed-failures`` is 3 retries).
ATTEMPTS = 3

#: Linux ``PR_SET_PDEATHSIG`` (``<linux/prctl.h>``).
_PR_SET_PDEATHSIG = 1


class WorkerDied(RuntimeError):
    """The process running a task died under it, every time it was tried."""


# ----------------------------------------------------------------------
# Local processes
# ----------------------------------------------------------------------
def local(fn: Callable, tasks: Sequence[tuple], workers: int) -> Iterator[tuple[int, object]]:
    """``fn(*tasks[i])`` in ``workers`` local processes, yielded as each ends.

    Closing the generator early (an interruption, a failed write) kills the
    workers at once instead of waiting for their runs.
    """
    todo = deque(range(len(tasks)))
    tries = [0] * len(tasks)
    pool: ProcessPoolExecutor | None = None
    running: dict[Future, int] = {}
    try:
        while todo or running:
            if pool is None:
                pool = _pool(min(workers, len(todo) + len(running)))
            while todo and len(running) < workers:
                i = todo.popleft()
                tries[i] += 1
                running[pool.submit(fn, *tasks[i])] = i
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            lost = []
            for future in done:
                i = running.pop(future)
                exc = future.exception()
                if isinstance(exc, BrokenProcessPool):
                    lost.append(i)
                else:
                    yield i, exc if exc is not None else future.result()
            if lost:  # the pool is broken: every task in it fails now or soon
                lost += list(running.values())
                running.clear()
                cause = _how_it_died(pool)
                pool.shutdown(wait=True)
                pool = None
                for i in sorted(lost, reverse=True):
                    if tries[i] < ATTEMPTS:
                        todo.appendleft(i)  # first in the new pool
                    else:
                        yield i, WorkerDied(f"{cause} while running it ({tries[i]} attempts)")
    finally:
        if pool is not None:
            if running:
                _abandon(pool)
            else:
                pool.shutdown(wait=True)


def _pool(workers: int) -> ProcessPoolExecutor:
    # fork, as Python 3.11 does by default on Linux: no re-import per worker, and
    # the worker's parent is this process (under forkserver it would not be).
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    return ProcessPoolExecutor(
        max_workers=max(workers, 1),
        mp_context=multiprocessing.get_context(method),
        initializer=bind_to_parent,
        initargs=(os.getpid(),),
    )


def bind_to_parent(parent: int) -> None:
    """End this process when ``parent`` dies (a pool initializer)."""
    bound = False
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            bound = libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
        except (OSError, AttributeError):
            bound = False
    # The parent may have died between the fork and the prctl: then no signal comes.
    if os.getppid() != parent:
        os._exit(1)
    if not bound:
        threading.Thread(target=_watch, args=(parent,), daemon=True).start()


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)


def _how_it_died(pool: ProcessPoolExecutor) -> str:
    """``"a worker process died (killed by SIGKILL)"`` or the like, from the exit codes.

    The pool terminates (SIGTERM) its other workers once one has died; the
    first other exit code is the cause.
    """
    codes = [p.exitcode for p in (getattr(pool, "_processes", None) or {}).values()]
    codes = [c for c in codes if c not in (None, 0, -signal.SIGTERM)] or codes
    for code in codes:
        if code is not None and code < 0:
            try:
                return f"a worker process died (killed by {signal.Signals(-code).name})"
            except ValueError:
                return f"a worker process died (killed by signal {-code})"
        if code:
            return f"a worker process died (exit status {code})"
    return "a worker process died"


def _abandon(pool: ProcessPoolExecutor) -> None:
    """Shut ``pool`` down at once, its running work lost."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.kill()
    for process in processes:
        process.join(timeout=5)


# ----------------------------------------------------------------------
# dask.distributed
# ----------------------------------------------------------------------
def dask_client(address: str):
    """A client of the scheduler at ``address`` (10 s to connect).

    Raises
    ------
    EnsembleError
        One line: dask.distributed is missing, or the scheduler did not answer.
    """
    try:
        from distributed import Client
    except ImportError:
        raise EnsembleError(
            "--scheduler needs dask.distributed, which is not installed: "
            "pip install 'active-tube[dask]'"
        ) from None
    try:
        return Client(address, timeout="10s", set_as_default=False)
    except Exception as exc:
        raise EnsembleError(
            f"cannot reach the dask scheduler at {address}: {one_line(exc)}"
        ) from None


def on_dask(client, fn: Callable, tasks: Sequence[tuple]) -> Iterator[tuple[int, object]]:
    """``fn(*tasks[i])`` on the cluster of ``client``, yielded as each ends.

    The scheduler retries a task whose worker died (``allowed-failures``); after
    that the task's value is the :class:`distributed.KilledWorker` it raises.
    Closing the generator cancels what has not finished.
    """
    from distributed import as_completed

    if not tasks:
        return
    futures = [client.submit(fn, *task, pure=False) for task in tasks]
    where = {f.key: i for i, f in enumerate(futures)}
    try:
        for future in as_completed(futures, loop=client.loop):
            try:
                value = future.result()
            except Exception as exc:  # the cluster lost the task
                value = exc
            yield where[future.key], value
    finally:
        client.cancel(futures)
