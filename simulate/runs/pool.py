"""Where a batch's tasks run: local worker processes, or a dask.distributed cluster.

Both yield ``(i, value)`` as task ``i`` finishes, where ``value`` is what the
task returned or the exception that took it (the callers' tasks never raise,
so an exception means the worker was lost).  Neither kind of worker writes
anything: results come back to the command, which alone writes the output
directory.

Local workers end with the command
----------------------------------
A pool worker is a child of the command (spawned: JAX is not fork-safe), so the
kernel is asked to kill it
when the command dies (``prctl(PR_SET_PDEATHSIG, SIGKILL)``, Linux; elsewhere
a thread that polls the parent's pid once a second), and a worker whose
parent is already gone when it starts exits at once.  Without that a command
killed with SIGKILL left its workers behind for good: a worker waits on pipes
whose other ends it holds itself (inherited at the fork), so it never sees the
command go.  The signal is bound to the thread that forked the worker; here
that is the thread iterating :func:`local`, which outlives the pool.  (A
watchdog thread alone would also do, but not while a worker holds the GIL in
a long step, and not at once; the kernel's signal needs neither.)

Local workers do not run the user's script
------------------------------------------
CPython's ``spawn`` starts each child by running the parent's main module
again (as ``__mp_main__``, from its path or its module name), so that
functions defined there can be unpickled: a user's script that calls
:func:`simulate.ensemble` at top level, as the README prints it, ran its prints
and its ensemble again in every worker (which then failed on the directory's
lock while the command waited).  The tasks sent here are the library's own
functions on plain data, so the workers need nothing from ``__main__``: they are
started by :class:`_WorkerProcess`, which launches the child while
``sys.modules["__main__"]`` is a blank module, so the preparation data that
multiprocessing sends names no main module to run (as the workers of joblib's
loky do by default).  A script, ``python -m``, a notebook and ``python -c``
then start the same workers, with or without ``if __name__ == "__main__":``.

A worker that dies (killed, out of memory, a crash in C) breaks the whole
:class:`~concurrent.futures.ProcessPoolExecutor`; :func:`local` then starts a
new pool and puts the tasks that were in flight back first.  Each worker marks
in shared memory the task it runs, so the death is counted against that task
only (its siblings, terminated by the broken pool, are innocent); after
:data:`ATTEMPTS` deaths (as dask allows by default) the task gets a
:class:`WorkerDied` naming how its worker died.  Tasks are handed to the pool
no faster than workers free up, so a broken pool takes no queued task with it.
"""

from __future__ import annotations

import ctypes
import importlib
import multiprocessing
import os
import signal
import sys
import threading
import time
import types
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from simulate.runs.store import EnsembleError, one_line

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
    pool: _Pool | None = None
    running: dict[Future, int] = {}
    try:
        while todo or running:
            if pool is None:
                pool = _Pool(min(workers, len(todo) + len(running)))
            broken = False
            while todo and len(running) < workers:
                i = todo.popleft()
                try:
                    running[pool.submit(i, fn, tasks[i])] = i
                except BrokenProcessPool:  # a worker died since the last wait
                    todo.appendleft(i)
                    broken = True
                    break
            # after a break seen at submit, the tasks in flight still end with the
            # pool's BrokenProcessPool (once its manager has reaped the dead worker, so
            # the post-mortem below can name the cause): wait for them as usual
            done = wait(running, return_when=FIRST_COMPLETED)[0] if running else set()
            lost = []
            for future in done:
                i = running.pop(future)
                exc = future.exception()
                if isinstance(exc, BrokenProcessPool):
                    lost.append(i)
                elif exc is not None and not isinstance(exc, Exception):
                    raise exc  # Ctrl-C reached the worker too: an interruption, not a failure
                else:
                    yield i, exc if exc is not None else future.result()
            if not lost and not broken:
                continue
            # Every task still in the pool fails now or soon: all go back to the
            # queue, first, and a task whose worker died counts an attempt.
            lost = sorted(lost + list(running.values()))
            running.clear()
            culprits, cause = pool.post_mortem()
            pool.close()
            pool = None
            todo.extendleft(reversed(lost))
            for i in lost if culprits is None else culprits:
                tries[i] += 1
                if tries[i] >= ATTEMPTS:
                    todo.remove(i)
                    yield i, WorkerDied(f"{cause} while running it ({tries[i]} attempts)")
    finally:
        if pool is not None:
            pool.close(kill=bool(running))


class _WorkerProcess(multiprocessing.context.SpawnProcess):
    """A spawned process that does not run the parent's ``__main__`` (see the module
    docstring).

    ``sys.modules["__main__"]`` is swapped for a blank module only while the child
    is launched (the preparation data read and the process object pickled, then
    the exec: about a millisecond), in the thread that submits to the pool.
    """

    @staticmethod
    def _Popen(process_obj):
        main = sys.modules["__main__"]
        sys.modules["__main__"] = types.ModuleType("__main__")  # no __file__, no __spec__
        try:
            return multiprocessing.context.SpawnProcess._Popen(process_obj)
        finally:
            sys.modules["__main__"] = main


class _SpawnContext(multiprocessing.context.SpawnContext):
    """The ``spawn`` context, its processes :class:`_WorkerProcess`."""

    Process = _WorkerProcess


class _Pool:
    """A :class:`ProcessPoolExecutor` whose workers end with this process and
    say which task each is running (so a death is blamed on the right one)."""

    def __init__(self, workers: int):
        # spawn, not fork: the engine's JAX runs threads, and a forked child of a
        # process with threads can deadlock (it did: the ensemble tests hung).  The
        # worker's parent is still this process (under forkserver it would not be).
        # XLA's threads are left as they are (ACTIVE_TUBE_THREADS unset): one
        # thread per worker measured the same on two cores (60 Fig 3 seeds of 200
        # periods, two workers: 17.7 and 17.7 s against 17.1 and 18.3 s; spectral
        # 27.4 and 30.0 s against 30.2 and 28.8 s), and the flag it sets is part
        # of XLA's cache key, so each program the command or a test compiled was
        # compiled again in the workers (2.9 s, not a 0.3 s load).
        ctx = _SpawnContext()
        # per worker: its pid and the task it runs (-1: none), in shared memory,
        # which a dying worker cannot leave half written or block on
        self.slots = ctx.Array("q", [-1] * (2 * workers), lock=False)
        self.executor = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=ctx,
            initializer=_start_worker,
            initargs=(os.getpid(), self.slots, ctx.Value("i", 0)),
        )
        self.processes: list = []

    def submit(self, i: int, fn: Callable, args: tuple) -> Future:
        # a worker spawned now starts with Ctrl-C ignored (kept across exec), so it
        # cannot take one while it imports, before its initializer runs
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            future = self.executor.submit(_tracked, i, fn, args)
        finally:
            signal.signal(signal.SIGINT, previous)
        # the workers submit started (all at the first under fork, one by one under
        # spawn), kept here because a shutdown drops the executor's own list
        for process in (getattr(self.executor, "_processes", None) or {}).values():
            if process not in self.processes:
                self.processes.append(process)
        return future

    def post_mortem(self) -> tuple[list[int] | None, str]:
        """The tasks whose workers died (not those the pool then terminated), and how.

        None for the tasks if no worker is seen to have died (one terminated
        from outside looks like those the pool terminated): then every task in
        flight is suspect.
        """
        slot = {self.slots[k]: self.slots[k + 1] for k in range(0, len(self.slots), 2)}
        culprits, causes = [], []
        for process in self.processes:
            code = _exit_code(process)
            if code in (None, 0, -signal.SIGTERM):  # alive, or terminated by the pool
                continue
            causes.append(_death(code))
            if slot.get(process.pid, -1) >= 0:  # it died running a task, not idle
                culprits.append(slot[process.pid])
        if not causes:
            return None, "a worker process died"
        return culprits, causes[0]

    def close(self, *, kill: bool = False) -> None:
        """Shut down; with ``kill``, at once, the running work lost."""
        if not kill:
            self.executor.shutdown(wait=True)
            return
        # The executor's manager thread closes its wake-up pipe as it ends, and at
        # interpreter exit Python 3.11 writes to that pipe without its lock
        # (concurrent.futures.process._python_exit): an exit during the close
        # printed "Exception ignored in: <module 'threading'>" and a traceback after
        # an interrupted ensemble.  So the thread is waited for below; its
        # reference is taken first, as shutdown drops it.
        manager = getattr(self.executor, "_executor_manager_thread", None)
        self.executor.shutdown(wait=False, cancel_futures=True)
        for process in self.processes:
            process.kill()
        for process in self.processes:
            process.join(timeout=5)
        if manager is not None:
            manager.join(timeout=5)


def _death(code: int) -> str:
    if code < 0:
        try:
            return f"a worker process died (killed by {signal.Signals(-code).name})"
        except ValueError:
            return f"a worker process died (killed by signal {-code})"
    return f"a worker process died (exit status {code})"


_slot: int | None = None  # in a worker: its place in the pool's slots
_slots = None


def _start_worker(parent: int, slots, counter) -> None:
    """Pool initializer: bind to ``parent``, take a slot, record this pid.

    Ctrl-C is the command's: it reaches the whole process group, and a worker
    that took it would print a traceback; the command stops its workers itself.
    """
    global _slot, _slots
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    bind_to_parent(parent)
    # a module each worker imports first, named by the environment (spawned workers
    # share nothing else with the command: the fault-injection tests patch here)
    hook = os.environ.get("ACTIVE_TUBE_WORKER_INIT")
    if hook:
        importlib.import_module(hook)
    with counter.get_lock():
        _slot, counter.value = counter.value, counter.value + 1
    _slots = slots
    slots[2 * _slot] = os.getpid()


def _tracked(i: int, fn: Callable, args: tuple):
    """``fn(*args)``, with task ``i`` marked as this worker's while it runs."""
    _slots[2 * _slot + 1] = i
    try:
        return fn(*args)
    finally:
        _slots[2 * _slot + 1] = -1


def _exit_code(process, timeout: float = 5.0):
    """``process``'s exit code once it has ended (None if still alive after ``timeout``).

    The executor's manager thread reaps dead workers too: when it wins the race,
    our ``join`` finds no child to wait for and ``exitcode`` reads None for a
    moment, until the manager's wait stores the code in the shared object (seen:
    a worker killed by SIGKILL reported as alive, its cause lost)."""
    from multiprocessing.connection import wait as wait_ready

    if not wait_ready([process.sentinel], timeout):
        return None  # alive
    deadline = time.monotonic() + timeout
    while process.exitcode is None and time.monotonic() < deadline:
        process.join(timeout=0.01)
    return process.exitcode


def bind_to_parent(parent: int) -> None:
    """End this process when ``parent`` dies."""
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
