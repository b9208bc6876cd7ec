"""Benchmark of the network's exact linear spectrum (``stability.network_modes``).

For a star (three unequal arms), a random network of about 30 edges (20 points in
a square of 3 lambda_lin) and one of about 200 edges (134 points in 9 lambda_lin,
``bench_network.py``'s large network), each with equal radii and with log-normal
radii (spread 0.3), seed 0: the wall time of ``network_modes(count=10)`` in this
process after one untimed call (median of ``--repeat``), split into the
finite-volume guesses and the rest (Newton on the exact problem, the shapes),
with the sizes that set it: finite-volume unknowns, shift-invert solves, pieces
and the exact problem's unknowns.  Then ``stability network SCENE --json`` on
the 200-edge network in a fresh process, as a user types it.

Command::

    nice -n 10 python tests/benchmarks/bench_network_spectrum.py [--repeat 3]

Not collected by pytest.  Runtime: about 2 minutes.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

LAM = 7.1099e-3  # lambda_lin at the paper's parameters [m]


def networks():
    from simulate.networks import random_network, star
    from stability.network import network_from_graph

    out = {}
    G = star(3)
    for (u, v, k), L in zip(G.edges(keys=True), (0.9, 1.37, 0.61), strict=True):
        G.edges[u, v, k]["length"] = L
    out["star"] = (G, 0.0)
    for spread in (0.0, 0.3):
        out[f"random 20 points, spread {spread}"] = (
            random_network(20, 3.0, seed=0, radius_spread=spread),
            spread,
        )
        out[f"random 134 points, spread {spread}"] = (
            random_network(134, 9.0, seed=0, radius_spread=spread),
            spread,
        )
    return {
        name: network_from_graph(G, length_unit_m=LAM, default_radius_m=100e-6)
        for name, (G, _) in out.items()
    }


def timed(net, repeat: int) -> dict:
    import stability.network.modes as modes

    spent = {"guesses": 0.0}
    original = modes._guesses

    def guesses(*args):
        t = time.perf_counter()
        out = original(*args)
        spent["guesses"] += time.perf_counter() - t
        spent["fv_size"] = 3 * len(out.layout.free)
        return out

    modes._guesses = guesses
    try:
        modes.network_modes(net, count=10)  # untimed: lambdify, caches
        walls, fv = [], []
        for _ in range(repeat):
            spent["guesses"] = 0.0
            t = time.perf_counter()
            found = modes.network_modes(net, count=10)
            walls.append(time.perf_counter() - t)
            fv.append(spent["guesses"])
    finally:
        modes._guesses = original
    problem = found[0]._problem
    return {
        "edges": net.n_edges,
        "wall_s": statistics.median(walls),
        "guesses_s": statistics.median(fv),
        "fv_unknowns": spent["fv_size"],
        "pieces": int(sum(problem.per_edge)),
        "exact_unknowns": problem.size,
        "modes": len(found),
        "max_residual": max(m.residual for m in found),
        "fastest": found[0].s,
    }


SCENE = """
[network]
generator = "random"
points = 134
size = 9.0
seed = 0
radius_spread = 0.3
"""


def command_line() -> float:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "net.toml"
        path.write_text(SCENE)
        t = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "stability.cli", "network", str(path), "--json"],
            capture_output=True,
            text=True,
            env=dict(os.environ, MPLBACKEND="Agg"),
        )
        wall = time.perf_counter() - t
    if proc.returncode:
        raise SystemExit(proc.stderr)
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    from threadpoolctl import threadpool_limits

    print(f"{'network':<32} {'edges':>5} {'wall s':>7} {'FV s':>6} {'FV unk':>7}"
          f" {'pieces':>6} {'M unk':>6} {'modes':>5} {'residual':>9}  fastest s [1/s]")  # fmt: skip
    with threadpool_limits(1):
        for name, net in networks().items():
            r = timed(net, args.repeat)
            print(
                f"{name:<32} {r['edges']:>5} {r['wall_s']:>7.2f} {r['guesses_s']:>6.2f}"
                f" {r['fv_unknowns']:>7} {r['pieces']:>6} {r['exact_unknowns']:>6}"
                f" {r['modes']:>5} {r['max_residual']:>9.1e}  {np.round(r['fastest'], 6)}"
            )
    print(f"stability network (200 edges, spread 0.3), fresh process: {command_line():.2f} s")


if __name__ == "__main__":
    main()
