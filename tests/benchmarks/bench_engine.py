"""The engine's targets (issue 11, section 4), measured side by side in one run.

1. One 60-period Fig 3 run at the shipped scene's settings: the integration
   (``work["wall_s"]``, compiled programs warm) against the baselines of
   ``baseline_rhs.py`` (the same finite-volume equations, n = 128, handed to
   ``scipy.integrate.solve_ivp`` LSODA at rtol 1e-6, in numpy and compiled with
   numba); median of ``--repeat``, interleaved.  Like for like, also: ours on
   the baselines' grid and tolerance (fd n = 128, rtol 1e-6), and numba LSODA on
   the scene's grid (n = 256, rtol 1e-6).
2. The whole command a user types, ``simulate run fig3 -o X.npz --quiet``, with
   a warm compilation cache (one run first), against the whole process of
   ``numpy_baseline.py`` (the numpy baseline as a user's script: 60 periods,
   LSODA, an ``.npz`` written); median of ``--repeat``, interleaved.
3. Batches: the integration of 10 periods for M = 1, 8, 32, 128, 300 members
   (seeds), per run, against one run alone.
4. With ``--ensemble``: the 300-run Fig 3 ensemble of 200 periods end to end,
   ``simulate ensemble fig3 --seeds 300 --set run.periods=200 -o DIR --quiet``
   (the defaults: all cores, batches of :func:`simulate.runs.jobs.most_members`,
   ``--store last:10``), twice on one fresh cache: cold, then warm.

Command::

    python tests/benchmarks/bench_engine.py [--repeat 5] [--quick]

Not collected by pytest (the name does not start with ``test_``).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from baseline_rhs import make_numba_rhs, make_numpy_rhs
from bench_baselines import run_ivp

HERE = Path(__file__).parent


def _median(xs):
    return statistics.median(xs)


def single_run(repeat: int) -> dict:
    from simulate.runs.runner import build_solver, run
    from simulate.scenes.initial import initial_state
    from simulate.scenes.reading import load_scene

    scene = load_scene("fig3")
    nu = scene.numerics

    def start(n):  # the baselines' y = (A, g) of the scene's initial state on n cells
        fd = load_scene("fig3", ['numerics.method="fd"', f"numerics.n={n}"])
        grid, _ = build_solver(fd)
        y = initial_state(fd.initial, "periodic", grid, fd.tube.length_m)[0]
        return fd, np.concatenate([y[0], y[1]])

    fd, y0 = start(128)
    p, L = fd.parameters, fd.tube.length_m
    t_end, save = fd.run.t_end_s, fd.run.save_every_s
    baselines = {"numpy LSODA": (make_numpy_rhs(p, 128, L), y0)}
    for n in (128, nu.n):  # the baselines' grid, and the scene's
        numba = make_numba_rhs(p, n, L)
        if numba is not None:
            y0_n = start(n)[1]
            numba(0.0, y0_n)  # compile
            baselines["numba LSODA" + ("" if n == 128 else f" n={n}")] = (numba, y0_n)
    print(f"scene fig3 as shipped: {nu.method}, n = {nu.n}, rtol {nu.rtol:g}, {nu.stepper}")
    first = run(scene)
    print(f"  first run in this process: compile {first.work['compile_s']:.2f} s")
    # like for like: the baselines' grid (fd n = 128) and tolerance (rtol 1e-6)
    alike = load_scene("fig3", ['numerics.method="fd"', "numerics.n=128", "numerics.rtol=1e-6"])
    run(alike)
    walls = {"ours (fig3 scene)": [], "ours (n=128, rtol 1e-6)": [], **{k: [] for k in baselines}}
    work = {}
    for _ in range(repeat):
        r = run(scene)
        walls["ours (fig3 scene)"].append(r.work["wall_s"])
        work = r.work
        walls["ours (n=128, rtol 1e-6)"].append(run(alike).work["wall_s"])
        for name, (f, y_start) in baselines.items():
            walls[name].append(run_ivp(f, y_start, t_end, save, "LSODA", 1e-6)[1])
    med = {k: _median(v) for k, v in walls.items()}
    print(f"  ours: {work['steps']} steps ({work['rejected']} rejected), {work['nfev']} RHS")
    for k, v in med.items():
        print(f"  {k:22s} {v:8.4f} s  (median of {repeat})")
    ours = med["ours (fig3 scene)"]
    for k in baselines:
        print(f"  ratio {k} / ours: {med[k] / ours:.2f}")
    for k in ("numpy LSODA", "numba LSODA"):
        if k in med:
            ratio = med[k] / med["ours (n=128, rtol 1e-6)"]
            print(f"  ratio {k} / ours on the baselines' grid and rtol: {ratio:.2f}")
    return med


def whole_process(repeat: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ)
        # --force: every repeat writes the same file (a run refuses to replace one)
        ours = ["simulate", "run", "fig3", "-o", f"{tmp}/ours.npz", "--quiet", "--force"]
        base = [sys.executable, str(HERE / "numpy_baseline.py"), f"{tmp}/base.npz"]
        subprocess.run(ours, check=True, env=env, capture_output=True)  # warm the cache
        walls = {"simulate run fig3": [], "numpy baseline script": []}
        for _ in range(repeat):
            for name, cmd in (("simulate run fig3", ours), ("numpy baseline script", base)):
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, env=env, capture_output=True)
                walls[name].append(time.perf_counter() - t0)
    med = {k: _median(v) for k, v in walls.items()}
    for k, v in med.items():
        print(f"  {k:24s} {v:6.2f} s  (median of {repeat}, whole process)")
    ratio = med["simulate run fig3"] / med["numpy baseline script"]
    print(f"  ratio ours / baseline script: {ratio:.2f}")
    return med


def batches(sizes) -> None:
    from simulate.runs.runner import build_solver
    from simulate.scenes.initial import initial_state
    from simulate.scenes.reading import load_scene

    for method in ("fd", "spectral"):
        sc = load_scene("fig3", [f'numerics.method="{method}"', "numerics.n=128", "run.periods=10"])
        grid, solver = build_solver(sc)
        L = sc.tube.length_m
        ts = np.arange(0.0, sc.run.t_end_s + 1e-6, sc.run.save_every_s)
        per_run = {}
        for M in sizes:
            y0 = np.concatenate(
                [
                    initial_state(dataclasses.replace(sc.initial, seed=s), "periodic", grid, L)
                    for s in range(M)
                ]
            )
            solver.integrate(y0, ts, L=L, rtol=sc.numerics.rtol)  # compile
            walls = [solver.integrate(y0, ts, L=L, rtol=sc.numerics.rtol).wall_s for _ in range(3)]
            per_run[M] = _median(walls) / M
        alone = per_run[sizes[0]]
        cells = "  ".join(f"M={M}: {v * 1e3:.2f} ms" for M, v in per_run.items())
        print(
            f"  {method:9s} per run  {cells}   alone / per run at M={sizes[-1]}: "
            f"{alone / per_run[sizes[-1]]:.2f}"
        )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="2 repeats, batches to 32")
    ap.add_argument("--ensemble", action="store_true", help="also the 300-run ensemble")
    args = ap.parse_args(argv)
    repeat = 2 if args.quick else args.repeat
    from simulate.runs.provenance import code_commit, machine

    print(f"date: {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')}")
    print(f"machine: {machine()}")
    print(f"code: {code_commit()}")
    print("\n1. one 60-period Fig 3 run, integration only")
    single_run(repeat)
    print("\n2. the whole command, warm compilation cache")
    whole_process(repeat)
    print("\n3. batches, 10 periods, integration only")
    batches((1, 8, 32) if args.quick else (1, 8, 32, 128, 300))
    if args.ensemble:
        print("\n4. the 300-run Fig 3 ensemble, 200 periods, the whole command")
        # twice on one fresh cache: a user's first ensemble compiles its programs
        # (one per batch size), a later one loads them
        with tempfile.TemporaryDirectory() as tmp:
            cmd = ["simulate", "ensemble", "fig3", "--seeds", "300", "--set", "run.periods=200"]
            env = os.environ | {"ACTIVE_TUBE_CACHE": f"{tmp}/cache"}
            for label, out in (("cold caches", "ens1"), ("warm caches", "ens2")):
                t0 = time.perf_counter()
                subprocess.run([*cmd, "-o", f"{tmp}/{out}", "--quiet"], check=True, env=env)
                print(f"  {label}: {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
