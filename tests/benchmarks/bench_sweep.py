"""Benchmark of sweeps (issue 14 §3): runs per second locally and on a dask cluster,
and the time per run of the nonlinear phase diagram's configuration.

Cases:

* ``local-1``, ``local-2``, ``dask-2``: one small sweep, ``fig3`` with finite
  volumes at ``n = 128`` for 20 periods, ``--vary tube.length=1.5,2,2.5 --vary
  parameters.eps_c=0.28,0.3`` with 8 seeds (48 runs, ``--store summary``), run by
  :func:`simulate.runs.sweep.run_sweep` into a fresh directory with 1 and 2
  local worker processes and on a ``dask.distributed.LocalCluster`` of two
  single-threaded worker processes.  The compiled programs are in the disk
  cache (a warm-up sweep first), so the rate includes starting the workers and
  loading the programs, as a real sweep does, but not compiling.
* ``map``: the configuration of ``figures/nonlinear_phase_diagram.py`` (the
  issue's §1): one batch of 8 seeds at each of seven points of the (α, β) plane
  that stand for its regions, in this process, timed after an untimed batch
  that compiles; and, with ``--sample K``, the map itself on every K-th point
  of its 32 x 32 grid with 2 workers, whose runs per second give the full
  map's wall time (8192 runs).

Command::

    nice -n 10 python tests/benchmarks/bench_sweep.py [--case local-1 ...] [--sample 4]

Not collected by pytest.  Runtime: about 2 minutes for the sweep cases and the
seven points, plus the sample (``--sample 4``: 512 runs, 3-5 minutes); on a
shared machine the load average printed says what the numbers mean.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from simulate.runs.provenance import machine  # noqa: E402

FIGURES = Path(__file__).resolve().parents[2] / "figures"
SCENE = "fig3"
OVERRIDES = ['numerics.method="fd"', "numerics.n=128", "run.periods=20"]
VARY = {"tube.length": [1.5, 2.0, 2.5], "parameters.eps_c": [0.28, 0.3]}
SEEDS = list(range(8))
#: (α, β) of the seven map points: the paper's point, oscillatory near onset, at
#: small β (long periods) and at large α (fast growth); stationary at small β and
#: where a stationary fastest mode gives travelling waves; stable (α < 0, 0 < α < 1).
MAP_POINTS = [(1.39, 12.65), (1.2, 5.0), (1.6, 3.6), (3.0, 15.0), (2.0, 2.0), (2.6, 7.9)]
MAP_POINTS += [(-0.5, 8.0), (0.5, 8.0)]


def figure():
    """``figures/nonlinear_phase_diagram.py`` as a module."""
    if "nonlinear_phase_diagram" in sys.modules:
        return sys.modules["nonlinear_phase_diagram"]
    sys.path.insert(0, str(FIGURES))
    path = FIGURES / "nonlinear_phase_diagram.py"
    spec = importlib.util.spec_from_file_location("nonlinear_phase_diagram", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def sweep_case(case: str) -> dict:
    """Runs per second of the small sweep with the backend of ``case``."""
    from simulate.runs.sweep import run_sweep

    kwargs: dict = {}
    cluster = None
    if case == "local-1":
        kwargs["workers"] = 1
    elif case == "local-2":
        kwargs["workers"] = 2
    else:
        from distributed import LocalCluster

        cluster = LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        )
        kwargs["scheduler"] = cluster.scheduler_address
    try:
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            entries = run_sweep(
                SCENE,
                VARY,
                tmp,
                seeds=SEEDS,
                overrides=OVERRIDES,
                store="summary",
                progress=False,
                **kwargs,
            )
            wall = time.perf_counter() - start
    finally:
        if cluster is not None:
            cluster.close()
    ok = sum(e["status"] == "ok" for e in entries)
    busy = sum(e["wall_s"] for e in entries)
    return {
        "case": case,
        "runs": len(entries),
        "ok": ok,
        "wall_s": wall,
        "runs_per_s": len(entries) / wall,
        "run_s": busy / len(entries),
    }


def map_points() -> list[dict]:
    """Seconds per run of one batch of 8 seeds at each of :data:`MAP_POINTS`."""
    from simulate.runs.store import Storage
    from simulate.runs.task import execute

    npd = figure()
    rows = []
    for alpha, beta in MAP_POINTS:
        point = npd.linear_point(alpha, beta)
        batch = npd.map_batch([point], SEEDS, False)
        args = (batch.base, batch.source, [batch.job_overrides(j) for j in batch.jobs])
        execute(*args, Storage.parse("summary"))  # compiles (or loads) its program
        start = time.perf_counter()
        out = execute(*args, Storage.parse("summary"))
        wall = time.perf_counter() - start
        summaries = [entry["summary"] for entry, _ in out]
        rows.append(
            {
                "alpha": alpha,
                "beta": beta,
                "kind": point.kind,
                "t_end_s": point.t_end_s,
                "s_per_run": wall / len(out),
                "steps": summaries[0]["work"]["steps"],
                "outcomes": sorted({s["outcome"] for s in summaries}),
            }
        )
    return rows


def map_sample(every: int, workers: int) -> dict:
    """The map on every ``every``-th point of its grid (both axes): runs per second."""
    from simulate.runs.jobs import run_batch

    npd = figure()
    alpha, beta = npd.axes(32)
    points = [npd.linear_point(a, b) for b in beta[::every] for a in alpha[::every]]
    batch = npd.map_batch(points, SEEDS, False)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        entries = run_batch(batch, tmp, workers=workers, store="summary", progress=True)
        wall = time.perf_counter() - start
    kinds = {k: sum(p.kind == k for p in points) for k in ("oscillatory", "stationary", "none")}
    rate = len(entries) / wall
    return {
        "every": every,
        "points": len(points),
        "runs": len(entries),
        "kinds": kinds,
        "wall_s": wall,
        "runs_per_s": rate,
        "full_map_s": 32 * 32 * len(SEEDS) / rate,
        "failed": sum(e["status"] != "ok" for e in entries),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    cases = ["local-1", "local-2", "dask-2", "map"]
    parser.add_argument("--case", action="append", choices=cases, help="only these cases")
    parser.add_argument(
        "--sample",
        type=int,
        default=0,
        metavar="K",
        help="also run the map on every K-th point with 2 workers",
    )
    args = parser.parse_args(argv)
    info = machine()
    print(f"# {info['date']}; {info['nproc']} x {info['cpu']}; load average {info['loadavg']}")
    chosen = args.case or cases
    sweeps = [c for c in chosen if c != "map"]
    if sweeps:
        from simulate.runs.sweep import run_sweep

        with tempfile.TemporaryDirectory() as tmp:  # warm the compilation cache
            run_sweep(
                SCENE,
                VARY,
                tmp,
                seeds=SEEDS,
                overrides=OVERRIDES,
                workers=2,
                store="summary",
                progress=False,
            )
        print(
            "| sweep (48 runs, fig3 fd n=128, 20 periods) | wall [s] | runs/s | s per run "
            "in its batch |"
        )
        print("|---|---|---|---|")
        for case in sweeps:
            r = sweep_case(case)
            print(
                f"| {case} | {r['wall_s']:.1f} | {r['runs_per_s']:.2f} | {r['run_s']:.3f} |",
                flush=True,
            )
    if "map" in chosen:
        rows = map_points()
        print(
            "\n| map point (α, β) | kind | t_end [s] | steps | s per run (batch of 8) | outcomes |"
        )
        print("|---|---|---|---|---|---|")
        for r in rows:
            print(
                f"| ({r['alpha']}, {r['beta']}) | {r['kind']} | {r['t_end_s']:.0f} | "
                f"{r['steps']} | {r['s_per_run']:.3f} | {', '.join(r['outcomes'])} |"
            )
        print(f"median {statistics.median(r['s_per_run'] for r in rows):.3f} s per run")
    if args.sample:
        s = map_sample(args.sample, 2)
        print(
            f"\nmap sample: every {s['every']}th point, {s['points']} points {s['kinds']}, "
            f"{s['runs']} runs ({s['failed']} failed) in {s['wall_s']:.1f} s with 2 workers: "
            f"{s['runs_per_s']:.2f} runs/s; the 32 x 32 x 8 map: "
            f"{s['full_map_s'] / 60:.1f} min"
        )
    print(f"# load average at the end {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
