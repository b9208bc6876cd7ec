"""``flock`` with a deadline: the one locking loop of the store and the program cache.

The kernel drops an ``flock`` when its holder dies, however it dies, so a lock
is never stale; a holder that hangs is what the deadline is for.
"""

from __future__ import annotations

import time

try:
    import fcntl
except ImportError:  # not POSIX: callers go on without a lock
    fcntl = None

__all__ = ["available", "lock_by"]


def available() -> bool:
    """Whether this platform has ``flock``."""
    return fcntl is not None


def lock_by(fd, deadline: float, poll_s: float = 0.05) -> bool:
    """Take the exclusive lock of ``fd`` (a descriptor or an open file), waiting
    until ``time.monotonic()`` passes ``deadline``; whether it was taken."""
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            if time.monotonic() > deadline:
                return False
            time.sleep(poll_s)
