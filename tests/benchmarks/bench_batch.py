"""Benchmark: the cost per run of integrating a batch of M runs as one array.

Fig 3 scene (periodic, L = 2 lambda_lin, noise 0.01, n = 128), ``--periods``
periods, seeds 0..M-1, for the spectral and the finite-volume solver; prints
the median wall time over ``--repeat`` repetitions (interleaved over the
sizes), the cost per run and the ratio to M = 1, measured side by side in one
process.

    python tests/benchmarks/bench_batch.py [--periods 10] [--repeat 3] [--sizes 1,8,32,128,300]
        [--methods spectral,fd]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np
from simulate.stepper import integrate

from simulate.initial import initial_state
from simulate.provenance import machine
from simulate.run import build_solver
from simulate.scene import load_scene


def one(scene, M: int) -> tuple[float, int]:
    grid, rhs = build_solver(scene)
    L = scene.tube.length_m
    y0 = np.concatenate(
        [
            initial_state(dataclasses.replace(scene.initial, seed=s), "periodic", grid, L)
            for s in range(M)
        ]
    )
    ts = np.arange(0.0, scene.run.t_end_s + 1e-9, scene.run.save_every_s)
    start = time.perf_counter()
    res = integrate(rhs, y0, ts, length=lambda t: np.full((len(t), 1), L), rtol=scene.numerics.rtol)
    return time.perf_counter() - start, res.stats.nfev


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--periods", type=float, default=10)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", default="1,8,32,128,300")
    ap.add_argument("--methods", default="spectral,fd")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    info = machine()
    print(
        f"# {info['date']}, {info['cpu']}, {info['nproc']} cores, load {info['loadavg']}, "
        f"Python {info['python']}, numpy {info['numpy']}"
    )
    print(f"{'solver':<10} {'M':>4} {'median s':>9} {'per run s':>10} {'speed-up':>9} {'nfev':>6}")
    for method in args.methods.split(","):
        scene = load_scene("fig3", [f"run.periods={args.periods}", f'numerics.method="{method}"'])
        # Repeats interleaved over the sizes (round robin), so that a change of the
        # machine's load during the benchmark biases no size against another.
        runs: dict[int, list[tuple[float, int]]] = {M: [] for M in sizes}
        for _ in range(args.repeat):
            for M in sizes:
                runs[M].append(one(scene, M))
        base = None
        for M in sizes:
            wall = statistics.median(r[0] for r in runs[M])
            per = wall / M
            base = base or per
            print(
                f"{method:<10} {M:>4} {wall:>9.2f} {per:>10.3f} {base / per:>9.1f} "
                f"{runs[M][0][1]:>6}",
                flush=True,
            )


if __name__ == "__main__":
    main()
