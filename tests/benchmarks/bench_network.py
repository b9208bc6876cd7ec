"""Benchmark of the network engine: a network against a tube of as many cells, a
200-edge network at the defaults, and the stress solve's node system.

1. ``cost``: a random network (the generator's defaults: 30 points in a square
   of 4 lambda_lin, 45 edges, ~2600 cells) and a periodic finite-volume tube
   with the same number of cells at the same cell size (64 per lambda_lin), both
   from the scenes' default noise, 20 periods at the defaults (rtol 1e-5);
   interleaved, ``--repeat`` times each after an untimed compiling run, medians
   of the integration wall time per period per cell, and per right-hand side
   per cell (the two take different steps: their dynamics differ).
2. ``large``: ``simulate run`` of a random network of about 200 edges (134
   points, 9 lambda_lin square) for 200 periods at the defaults, in a fresh
   process, as a user types it: wall time, the integration's, and the peak
   memory of the process (``ru_maxrss``).
3. ``schur``: the stress solve alone (``NetworkGrid._solve`` jitted, the node
   system dense LU) on random networks of 30, 90 and 134 points, against the
   tridiagonal part alone, to show where the O(nodes^3) node system starts to
   matter.

Command::

    nice -n 10 python tests/benchmarks/bench_network.py [--repeat 3] [--only cost,large,schur]

Not collected by pytest.  Runtime: about 5 minutes.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RANDOM = '[network]\ngenerator = "random"\npoints = {points}\nsize = {size}\nseed = 1\n'


def _scene(text: str, directory: Path, name: str) -> Path:
    path = directory / f"{name}.toml"
    path.write_text(text)
    return path


def cost(repeat: int, directory: Path) -> None:
    from simulate.runs.runner import run
    from simulate.scenes.reading import load_scene

    net = load_scene(
        _scene(RANDOM.format(points=30, size=4.0), directory, "net"), ["run.periods=20"]
    )
    cells = net.numerics.n - net.network.n_edges + net.network.n_nodes  # the state's points
    n = cells + cells % 2
    tube = load_scene("fig3", ["run.periods=20", f"numerics.n={n}", f"tube.length={n / 64}",
                               "numerics.rtol=1e-5"])  # fmt: skip
    print(f"network: {net.network.n_edges} edges, {cells} points; tube: n = {n}, "
          f"L = {n / 64:.1f} lambda_lin")  # fmt: skip
    scenes = {"network": net, "tube": tube}
    for sc in scenes.values():
        run(sc)  # compile
    per_period: dict[str, list[float]] = {k: [] for k in scenes}
    per_rhs: dict[str, list[float]] = {k: [] for k in scenes}
    for _ in range(repeat):
        for name, sc in scenes.items():
            w = run(sc).work
            size = cells if name == "network" else n
            per_period[name].append(w["wall_s"] / 20 / size * 1e6)
            per_rhs[name].append(w["wall_s"] / w["nfev"] / size * 1e9)
    for name in scenes:
        period, rhs = statistics.median(per_period[name]), statistics.median(per_rhs[name])
        print(f"  {name:8s} {period:.3f} us per period per cell, {rhs:.1f} ns per RHS per cell")
    ratio = statistics.median(per_period["network"]) / statistics.median(per_period["tube"])
    rhs = statistics.median(per_rhs["network"]) / statistics.median(per_rhs["tube"])
    print(f"  network / tube: {ratio:.2f} per period per cell, {rhs:.2f} per right-hand side")


def large(directory: Path) -> None:
    scene = _scene(RANDOM.format(points=134, size=9.0), directory, "large")
    out = directory / "large.npz"
    cmd = ["simulate", "run", str(scene), "--set", "run.periods=200", "--quiet", "--json",
           "-o", str(out)]  # fmt: skip
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    if proc.returncode:
        print(f"  large: failed: {proc.stderr.strip()}")
        return
    summary = json.loads(proc.stdout)
    from simulate.scenes.reading import load_scene

    sc = load_scene(scene)
    print(f"large: {sc.network.n_edges} edges, {sc.network.n_nodes} nodes, "
          f"{sc.numerics.n} cells, 200 periods")  # fmt: skip
    w = summary["work"]
    print(f"  simulate run: {wall:.1f} s wall ({w['wall_s']:.1f} s integrating, "
          f"{w['compile_s']:.1f} s compiling), {w['steps']} steps, peak memory "
          f"{peak:.0f} MB, file {out.stat().st_size / 1e6:.0f} MB")  # fmt: skip


def schur(repeat: int) -> None:
    import networkx as nx  # noqa: F401  (the generator's)

    from simulate.engine.jaxconfig import jax, jnp
    from simulate.engine.network_grid import network_grid, padded_lengths
    from simulate.networks import random_network
    from stability.network import network_from_graph

    lam = 7.11e-3
    for points, size in ((30, 4.0), (90, 7.0), (134, 9.0)):
        net = network_from_graph(random_network(points, size, seed=1), length_unit_m=lam,
                                 default_radius_m=1e-4)  # fmt: skip
        cells = [max(2, int(np.ceil(64 * L / lam))) for L in net.lengths_m]
        grid, layout = network_grid(net, cells, a=1e-4)
        L = jnp.asarray(padded_lengths(net, grid.n_edges))
        rng = np.random.default_rng(0)
        c = jnp.asarray(1.0 + 0.1 * rng.random(grid.size))
        m = jnp.asarray(1.0 + 0.1 * rng.random(grid.n_faces)) * 1e-9
        rhs = jnp.asarray(rng.normal(size=grid.size))
        solve = jax.jit(lambda c, m, r, L, g=grid: g._solve(c, m, r, L))
        tri = jax.jit(lambda d, r: jax.lax.linalg.tridiagonal_solve(d * 0.1, d, d * 0.1, r))
        d = jnp.ones(grid.n_interior) * 3.0
        r3 = jnp.ones((grid.n_interior, 3))
        solve(c, m, rhs, L).block_until_ready()
        tri(d, r3).block_until_ready()
        times, tris = [], []
        for _ in range(max(repeat, 3) * 20):
            t0 = time.perf_counter()
            solve(c, m, rhs, L).block_until_ready()
            times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            tri(d, r3).block_until_ready()
            tris.append(time.perf_counter() - t0)
        print(f"schur: {net.n_edges} edges, {net.n_nodes} nodes (padded {grid.n_nodes}), "
              f"{grid.n_interior} interior points: solve {statistics.median(times) * 1e6:.0f} us, "
              f"its tridiagonal part {statistics.median(tris) * 1e6:.0f} us")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--only", default="cost,large,schur")
    args = parser.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.1f}, {time.strftime('%Y-%m-%d %H:%M')}")
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        parts = args.only.split(",")
        if "schur" in parts:
            schur(args.repeat)
        if "cost" in parts:
            cost(args.repeat, directory)
        if "large" in parts:
            large(directory)
    return 0


if __name__ == "__main__":
    sys.exit(main())
