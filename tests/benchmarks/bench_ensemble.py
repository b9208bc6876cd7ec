"""Benchmark: the 300-run Fig 3 ensemble of 200 periods on both cores (issue 5, section 3).

Ours: the runs split evenly over ``--workers`` processes, each integrating its
share as one batch (:func:`simulate.stepper.integrate`, the scene's solver and
tolerance, saves every ``save_every`` as an ensemble run keeps them), so the
wall time is that of the integration itself (no result files).  Each run's
pattern over its last ten periods is classified, as a check that the runs are
real.

The numba baseline: the same finite-volume system as a compiled right-hand
side (``baseline_rhs.make_numba_rhs``) handed to ``solve_ivp`` (LSODA, the
same rtol and saves), the same seeds, one run at a time per process on
``--workers`` processes.  With ``--numba-sample K`` only K runs are made and the
wall time is extrapolated to all runs (stated in the output).

    python tests/benchmarks/bench_ensemble.py [--runs 300] [--periods 200] [--workers 2]
        [--method fd] [--rtol R] [--numba-rtol R] [--numba-sample 20]

Not collected by pytest.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing as mp
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))


def _scene(method: str, periods: float, rtol: float | None):
    from simulate.scene import load_scene

    extra = [f"numerics.rtol={rtol!r}", f"numerics.atol={rtol * 1e-3!r}"] if rtol else []
    return load_scene("fig3", [f'numerics.method="{method}"', f"run.periods={periods}", *extra])


def _save_times(scene):
    ts = np.arange(0.0, scene.run.t_end_s + 0.5 * scene.run.save_every_s, scene.run.save_every_s)
    ts[-1] = min(ts[-1], scene.run.t_end_s)
    return ts


def _classes(eps: np.ndarray, ts: np.ndarray, period: float) -> list[str]:
    from simulate.analysis import classify_pattern

    last = ts >= ts[-1] - 10 * period - 1e-9
    return [classify_pattern(e[last]) for e in eps]


def ours_chunk(args):
    method, periods, rtol, seeds = args
    from simulate.stepper import integrate

    from simulate.initial import initial_state
    from simulate.run import build_solver

    scene = _scene(method, periods, rtol)
    grid, rhs = build_solver(scene)
    L = scene.tube.length_m
    y0 = np.concatenate(
        [
            initial_state(dataclasses.replace(scene.initial, seed=s), "periodic", grid, L, rhs)
            for s in seeds
        ]
    )
    ts = _save_times(scene)
    start = time.perf_counter()
    res = integrate(
        rhs,
        y0,
        ts,
        length=lambda t: np.full((len(t), 1), L),
        rtol=scene.numerics.rtol,
        atol=scene.numerics.atol,
    )
    wall = time.perf_counter() - start
    eps = np.sqrt(res.y[:, :, 0]) - 1
    return wall, res.stats.nfev, res.status, _classes(eps, ts, scene.period_s)


def numba_runs(args):
    periods, rtol, seeds = args
    from baseline_rhs import make_numba_rhs
    from scipy.integrate import solve_ivp

    from simulate.initial import initial_state
    from simulate.run import build_solver

    scene = _scene("fd", periods, rtol)
    grid, _ = build_solver(scene)
    p, n, L = scene.parameters, scene.numerics.n, scene.tube.length_m
    f = make_numba_rhs(p, n, L)
    ts = _save_times(scene)
    out = []
    start = time.perf_counter()
    for s in seeds:
        y = initial_state(dataclasses.replace(scene.initial, seed=s), "periodic", grid, L)[0]
        sol = solve_ivp(
            f,
            (0.0, ts[-1]),
            np.concatenate([y[0], y[1]]),
            method="LSODA",
            rtol=scene.numerics.rtol,
            atol=scene.numerics.atol,
            t_eval=ts,
        )
        out.append(np.sqrt(sol.y[:n].T) - 1 if sol.status == 0 else None)
    wall = time.perf_counter() - start
    eps = [e for e in out if e is not None]
    return wall, len(eps), _classes(np.array(eps), ts, scene.period_s) if eps else []


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=300)
    ap.add_argument("--periods", type=float, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--method", default="fd", choices=["fd", "spectral"])
    ap.add_argument("--rtol", type=float, default=None, help="default: the scene's (1e-6)")
    ap.add_argument(
        "--numba-rtol",
        type=float,
        default=None,
        help="the baseline's rtol (default: --rtol); at equal accuracy (1e-3 at 10 periods, "
        "docs/baselines.md) ours needs 3.16e-6 and LSODA 1e-6",
    )
    ap.add_argument("--numba-sample", type=int, default=20, help="0: skip numba")
    args = ap.parse_args(argv)
    from simulate.provenance import machine

    info = machine()
    print(f"# {info['date']}, {info['cpu']}, {info['nproc']} cores, load {info['loadavg']}")
    scene = _scene(args.method, args.periods, args.rtol)
    print(
        f"# Fig 3 scene, {args.method}, n = {scene.numerics.n}, {args.periods:g} periods, "
        f"rtol {scene.numerics.rtol:g}, {args.runs} runs on {args.workers} processes"
    )
    seeds = np.array_split(np.arange(args.runs), args.workers)
    ctx = mp.get_context("fork")
    start = time.perf_counter()
    with ctx.Pool(args.workers) as pool:
        parts = pool.map(
            ours_chunk, [(args.method, args.periods, args.rtol, list(s)) for s in seeds]
        )
    wall = time.perf_counter() - start
    status = Counter(st for part in parts for st in part[2])
    classes = Counter(c for part in parts for c in part[3])
    print(
        f"ours ({args.method}, batches of {len(seeds[0])}): wall {wall:.1f} s in total "
        f"({wall / args.runs:.3f} s per run; per process "
        + ", ".join(f"{p[0]:.1f} s / {p[1]} RHS calls" for p in parts)
        + f"); status {dict(status)}; classes {dict(classes)}"
    )
    if args.numba_sample:
        k = min(args.numba_sample, args.runs)
        sample = np.array_split(np.arange(k), args.workers)
        start = time.perf_counter()
        with ctx.Pool(args.workers) as pool:
            nrtol = args.numba_rtol or args.rtol
            nparts = pool.map(numba_runs, [(args.periods, nrtol, list(s)) for s in sample])
        nwall = time.perf_counter() - start
        compile_s = nwall - max(p[0] for p in nparts)
        per_proc = max(p[0] / max(len(s), 1) for p, s in zip(nparts, sample, strict=True))
        est = per_proc * args.runs / args.workers
        nclasses = Counter(c for p in nparts for c in p[2])
        print(
            f"numba LSODA (rtol {_scene('fd', 1, nrtol).numerics.rtol:g}): {k} runs on "
            f"{args.workers} processes in {nwall:.1f} s "
            f"(of which about {compile_s:.1f} s start-up and compilation); "
            f"{per_proc:.3f} s per run per process; estimated for {args.runs} runs: "
            f"{est:.1f} s (+ compilation); classes of the sample {dict(nclasses)}"
        )
        print(f"ratio numba estimate / ours: {est / wall:.2f} (> 1: ours faster)")


if __name__ == "__main__":
    main()
