"""A command whose reader has gone (``stability lambda-lin --json | head -1``) ends quietly.

Python ignores SIGPIPE, so a write to a closed pipe raises :class:`BrokenPipeError`,
and a command printed a traceback (and a second one as the interpreter flushed
its output at exit).  :func:`quiet_on_closed_pipe` ends it the way Unix tools
end when their reader closes: no message, exit status 141 (128 + SIGPIPE, what
the shell reports for ``yes | head -1``).  SIGPIPE itself stays ignored (its
default would kill the command on any closed socket or pipe, a dask scheduler's
or a pool worker's included); only a broken standard output or error is taken
as the reader gone.
"""

from __future__ import annotations

import os
import select
import signal
import sys
from collections.abc import Callable

__all__ = ["CLOSED_PIPE_STATUS", "quiet_on_closed_pipe"]

#: The exit status of a command whose output was closed: 128 + SIGPIPE.
CLOSED_PIPE_STATUS = 128 + signal.SIGPIPE


def quiet_on_closed_pipe(command: Callable[[], int]) -> int:
    """``command()``'s exit status, or :data:`CLOSED_PIPE_STATUS` once its standard
    output or error turns out closed (nothing printed, at exit neither)."""
    try:
        status = command()
        sys.stdout.flush()  # buffered output reaches the pipe here
        return status
    except BrokenPipeError:
        closed = [s for s in (sys.stdout, sys.stderr) if _closed(s)]
        if not closed:
            raise  # another pipe broke: not the reader
        devnull = os.open(os.devnull, os.O_WRONLY)
        for stream in closed:  # the interpreter's last flush goes nowhere, quietly
            os.dup2(devnull, stream.fileno())
        os.close(devnull)
        return CLOSED_PIPE_STATUS


def _closed(stream) -> bool:
    """Whether ``stream`` writes to a pipe whose reader has gone (the kernel flags
    the write end of a pipe without readers as an error to ``poll``)."""
    try:
        fd = stream.fileno()
    except (OSError, ValueError):  # not a file (a test's capture), or closed
        return False
    poller = select.poll()
    poller.register(fd, select.POLLOUT)
    return any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0))
