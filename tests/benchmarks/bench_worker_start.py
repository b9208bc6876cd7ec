"""How long local pool workers take to start, by the way they are started.

::

    python tests/benchmarks/bench_worker_start.py [--repeats 5]

A user's script (written to a temporary folder, its work under
``if __name__ == "__main__":`` so that every start method can run it) imports
what a user's analysis typically does (numpy, scipy, matplotlib, stability,
simulate), then times two workers from the executor's creation to the answer
of one trivial task each (``os.getpid``), for:

* ``spawn``: CPython's, which runs the script again in each worker (as
  ``__mp_main__``, its imports included);
* ``ours``: :class:`simulate.runs.pool._SpawnContext`, which launches the same
  interpreter without the main module;
* ``forkserver``: a server forked from once (its children are not children of
  the command, so the kernel cannot end them with it: not an option for the pool,
  measured for comparison).

Interleaved, medians of ``--repeats``; read the ratios, not the seconds.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

SCRIPT = textwrap.dedent(
    """
    import multiprocessing, os, statistics, sys, time
    from concurrent.futures import ProcessPoolExecutor

    import matplotlib.pyplot
    import numpy
    import scipy.optimize

    import simulate
    import stability
    from simulate.runs import pool

    def start(ctx):
        t0 = time.perf_counter()
        with ProcessPoolExecutor(2, mp_context=ctx) as executor:
            pids = {f.result() for f in [executor.submit(os.getpid) for _ in range(2)]}
        return time.perf_counter() - t0, len(pids)

    if __name__ == "__main__":
        ways = {
            "spawn": multiprocessing.get_context("spawn"),
            "ours": pool._SpawnContext(),
            "forkserver": multiprocessing.get_context("forkserver"),
        }
        times = {name: [] for name in ways}
        for _ in range(int(sys.argv[1])):
            for name, ctx in ways.items():
                times[name].append(start(ctx)[0])
        base = statistics.median(times["spawn"])
        for name, ts in times.items():
            m = statistics.median(ts)
            print(f"{name:>10}: median {m:.3f} s of {len(ts)} ({min(ts):.3f}-{max(ts):.3f});"
                  f" {m / base:.2f} x spawn's")
    """
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        script = Path(folder) / "user_script.py"
        script.write_text(SCRIPT)
        subprocess.run([sys.executable, str(script), str(args.repeats)], check=True, cwd=folder)


if __name__ == "__main__":
    main()
