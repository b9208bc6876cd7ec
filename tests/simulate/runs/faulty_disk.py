"""The ``simulate`` command on a disk that is slow, or that refuses writes from some point on.

::

    python faulty_disk.py [--slow SECONDS] [--fail-at N] -- ENSEMBLE-OR-SWEEP-ARGUMENTS

``--slow`` makes every write into the output directory take about SECONDS
(the bytes go in eight pieces, flushed one by one), so that a kill lands in a
write often; ``--fail-at N`` makes the N-th write and every later one raise
``OSError(ENOSPC)``, as a full disk does.  Both act on
:func:`simulate.runs.store._write_bytes`, the one place where the command's bytes
reach the disk (tests/simulate/runs/test_reliability.py runs this file).
"""

from __future__ import annotations

import argparse
import errno
import sys
import time

from simulate.commands import main as cli
from simulate.runs import store


def main(argv: list[str]) -> int:
    cut = argv.index("--")
    p = argparse.ArgumentParser(prog="faulty_disk.py")
    p.add_argument("--slow", type=float, default=0.0)
    p.add_argument("--fail-at", type=int, default=None)
    opts = p.parse_args(argv[:cut])
    calls = 0

    def write(f, data: bytes) -> None:
        nonlocal calls
        calls += 1
        if opts.fail_at is not None and calls >= opts.fail_at:
            raise OSError(errno.ENOSPC, "No space left on device", f.name)
        if not opts.slow:
            f.write(data)
            return
        step = -(-len(data) // 8) or 1
        for i in range(0, len(data), step):
            f.write(data[i : i + step])
            f.flush()
            time.sleep(opts.slow / 8)

    store._write_bytes = write
    return cli.main(argv[cut + 1 :])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
