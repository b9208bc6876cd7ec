"""What compiling a run costs: tracing and lowering, then XLA's compile, per program.

Runs ``simulate.runs.runner.run_many`` on the Fig 3 scene (as shipped: fd n =
256) for batches of ``--members`` seeds with the caches off, so every program is
traced and compiled in this process, and prints for each program the seconds of
tracing and lowering, of XLA's compile, and the size of its StableHLO.

Command::

    python tests/benchmarks/bench_compile.py [--members 1 8] [--set KEY=VALUE ...]

Not collected by pytest (the name does not start with ``test_``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ["ACTIVE_TUBE_XLA_CACHE"] = "off"  # before the engine reads it


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--members", type=int, nargs="+", default=[1, 8])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)

    from simulate.engine import exported
    from simulate.engine.jaxconfig import jax
    from simulate.runs.provenance import code_commit, machine
    from simulate.runs.runner import run_many
    from simulate.scenes.reading import load_scene

    print(f"machine: {machine()}")
    print(f"code: {code_commit()}")
    rows = []

    def timed(fn, call_args, static, *, name, options=None):
        t0 = time.perf_counter()
        lowered = jax.jit(fn, static_argnames=tuple(static)).lower(*call_args, **static)
        t1 = time.perf_counter()
        size = len(lowered.as_text()) / 1e6
        t2 = time.perf_counter()
        program = exported._compile(lowered, options)  # the engine's options
        t3 = time.perf_counter()
        label = name + ("" if options is None else " (legacy emitters)")
        rows.append((label, t1 - t0, t3 - t2, size))
        return program, t3 - t0

    exported.compiled = timed  # every program through here, timed
    import diffrax  # noqa: F401 -- its import (about 1 s) is not tracing

    for M in args.members:
        scenes = [load_scene("fig3", [*args.set, f"initial.seed={i}"]) for i in range(M)]
        rows.clear()
        run_many(scenes)
        for name, trace, compile_s, size in rows:
            print(
                f"M = {M:3d}  {name:34s} tracing and lowering {trace:5.2f} s, "
                f"compile {compile_s:5.2f} s, StableHLO {size:.2f} MB"
            )
    sys.stdout.flush()


if __name__ == "__main__":
    main()
