"""Benchmark of the engine's members (issue 11 §1): the shared case against the
integrate of another commit, and the cost of per-member arguments.

One Fig 3 run (``fig3``, finite volumes at its default n = 256, 10 periods, one
member) integrated by :func:`simulate.engine.integrate.integrate` of this tree
with shared ``args`` (``shared``), with the same ``args`` given per member
(``batched``: ``batched_args=True``, save times ``(1, n_save)``), and, with
``--before FILE``, by the ``integrate.py`` of another commit loaded from
``FILE`` (``git show f5bfa7e:simulate/engine/integrate.py > /tmp/before.py``).
The cases are interleaved, ``--repeat`` times each (a first untimed call of
each compiles), and the medians of the integration wall time are printed with
the load average.

Command::

    nice -n 10 python tests/benchmarks/bench_members.py [--before FILE] [--repeat 5]

Not collected by pytest.  Runtime: about a minute.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import sys

import numpy as np

from simulate.engine import integrate as here
from simulate.engine.jaxconfig import jax
from simulate.engine.vector_field import node_flux, tendencies
from simulate.runs.runner import build_solver, save_times
from simulate.runs.solver import RADIUS_FLOOR
from simulate.scenes.initial import initial_state
from simulate.scenes.reading import load_scene


def load(path: str):
    """The ``integrate`` module in ``path``, as a module of its own."""
    spec = importlib.util.spec_from_file_location("integrate_before", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--before", default=None, help="an integrate.py of another commit")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--periods", type=float, default=10.0)
    args = parser.parse_args(argv)
    sc = load_scene("fig3", [f"run.periods={args.periods}"])
    grid, solver = build_solver(sc)
    y0 = initial_state(sc.initial, sc.tube.boundary, grid, sc.tube.length_m, solver)
    t = save_times(sc)
    options = dict(rtol=sc.numerics.rtol, atol=sc.numerics.atol, radius_floor=RADIUS_FLOOR)
    options["observe"] = node_flux
    batched = jax.tree_util.tree_map(lambda v: np.asarray(v, float)[None], solver.problem)
    cases = {
        "shared": lambda: here.integrate(tendencies, y0 - 1.0, t, solver.problem, **options),
        "batched": lambda: here.integrate(
            tendencies, y0 - 1.0, t[None], batched, batched_args=True, **options
        ),
    }
    if args.before:
        old = load(args.before)
        cases["before"] = lambda: old.integrate(tendencies, y0 - 1.0, t, solver.problem, **options)
    walls: dict[str, list[float]] = {name: [] for name in cases}
    steps = {}
    for name, case in cases.items():  # compile (or load) each program
        res = case()
        steps[name] = int(res.steps[0])
        last = res.y[0, -1]
        print(f"# {name}: {steps[name]} steps, eps_max {np.abs(last[0]).max():.6g}")
    for _ in range(args.repeat):
        for name, case in cases.items():
            walls[name].append(case().wall_s)
    print(f"# load average {os.getloadavg()}; fig3 fd n={sc.numerics.n}, {args.periods:g} periods")
    print("| case | steps | median wall [s] | all [s] |")
    print("|---|---|---|---|")
    for name, w in walls.items():
        all_s = " ".join(f"{x:.3f}" for x in w)
        print(f"| {name} | {steps[name]} | {statistics.median(w):.3f} | {all_s} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
