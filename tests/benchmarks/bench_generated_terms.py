"""Generated terms against the hand-written ones they replaced (issue 12, section 4).

1. Equality: every piece of :func:`simulate.engine.terms.assemble` (generated
   from sympy) against ``handwritten_terms.py`` (the code it replaced), for both
   couplings and every effect set, on random states; the largest relative
   difference is printed.
2. Speed: the Fig 3 scene as shipped (60 periods), integration only
   (``work["wall_s"]``, compiled programs warm), with each set of terms.  Each
   set runs in its own process (the compiled program is cached per process by
   the scene's static configuration, so one process cannot hold both), the
   processes alternate, and the medians and their ratio are printed.  Also one
   call of the compiled right-hand side (finite volumes, n = 256), median of
   2000 calls.
3. A variant: the Hill-activation scene, its compile time in a fresh process
   (lambdification included) and its run.

Command::

    python tests/benchmarks/bench_generated_terms.py [--repeat 5]

Not collected by pytest (the name does not start with ``test_``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).parent


def equality() -> float:
    import handwritten_terms as old
    import numpy as np

    from simulate.engine.terms import assemble
    from stability.model import EFFECTS
    from stability.parameters import Parameters

    rng = np.random.default_rng(1)
    eps, g = rng.uniform(-0.3, 0.3, 1000), rng.uniform(0.5, 1.5, 1000)
    v2 = rng.uniform(0, 1e-10, 1000)
    sets = [frozenset(EFFECTS)] + [frozenset(EFFECTS) - {e} for e in EFFECTS] + [frozenset()]
    worst = 0.0
    for coupling in ("local", "integrated"):
        for effects in sets:
            new, ref = (
                assemble(Parameters(), effects, coupling),
                old.assemble(Parameters(), effects, coupling),
            )
            pairs = [
                (new.stress(eps, g), ref.stress(eps, g)),
                (new.reaction(eps, g), ref.reaction(eps, g)),
            ]
            pairs += [(new.mobility(eps), ref.mobility(eps)), (new.viscous(eps), ref.viscous(eps))]
            if ref.dispersivity is not None:
                pairs.append((new.dispersivity(v2), ref.dispersivity(v2)))
            assert (new.dispersivity is None) == (ref.dispersivity is None)
            for a, b in pairs:
                worst = max(worst, float(np.max(np.abs(a - b)) / np.max(np.abs(b))))
    return worst


def _worker(kind: str, repeat: int, scene_name: str) -> dict:
    """Run in a child process: ``kind`` is "generated" or "handwritten"."""
    import time

    import numpy as np

    import simulate.engine.vector_field as vf
    from simulate.runs.runner import run
    from simulate.runs.solver import build_solver
    from simulate.scenes.reading import load_scene

    if kind == "handwritten":
        import handwritten_terms as old

        vf.assemble = lambda params, effects, coupling, laws: old.assemble(
            params, effects, coupling
        )
    scene = load_scene(scene_name)
    first = run(scene)
    walls = [run(scene).work["wall_s"] for _ in range(repeat)]
    fd = load_scene("fig3", ["numerics.n=256"])
    grid, solver = build_solver(fd)
    problem = solver.problem
    X = vf.jnp.asarray(0.01 * np.random.default_rng(0).standard_normal((2, grid.size)))
    f = vf.jax.jit(vf.tendencies)
    f(0.0, X, problem).block_until_ready()
    calls = []
    for _ in range(2000):
        t0 = time.perf_counter()
        f(0.0, X, problem).block_until_ready()
        calls.append(time.perf_counter() - t0)
    return {
        "compile_s": first.work["compile_s"],
        "walls": walls,
        "steps": first.work["steps"],
        "eps_end": float(np.abs(first.eps[-1]).max()),
        "rhs_us": statistics.median(calls) * 1e6,
    }


def _child(kind: str, repeat: int, scene: str) -> dict:
    code = (
        f"import sys, json; sys.path.insert(0, {str(HERE)!r});"
        "import bench_generated_terms as b;"
        f"print(json.dumps(b._worker({kind!r}, {repeat}, {scene!r})))"
    )
    env_cache = {"ACTIVE_TUBE_XLA_CACHE": "off"}  # compile times from scratch
    import os

    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env=os.environ | env_cache,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per process (median)")
    ap.add_argument("--rounds", type=int, default=2, help="alternating processes per kind")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    print(f"1. generated vs hand-written pieces: largest relative difference {equality():.2e}")
    results: dict[str, list[dict]] = {"generated": [], "handwritten": []}
    for _ in range(args.rounds):
        for kind in results:
            results[kind].append(_child(kind, args.repeat, "fig3"))
    print("2. Fig 3 as shipped, 60 periods, integration only (median over processes x runs):")
    med = {}
    for kind, rs in results.items():
        walls = [w for r in rs for w in r["walls"]]
        med[kind] = statistics.median(walls)
        rhs = statistics.median(r["rhs_us"] for r in rs)
        comp = statistics.median(r["compile_s"] for r in rs)
        print(
            f"   {kind:12s} run {med[kind]:.3f} s, one RHS call (fd n=256) {rhs:.1f} us, "
            f"compile {comp:.2f} s, {rs[0]['steps']} steps, max|eps| {rs[0]['eps_end']:.6f}"
        )
    print(f"   ratio generated / hand-written: {med['generated'] / med['handwritten']:.3f}")
    hill = _child("generated", 1, str(HERE.parents[1] / "simulate" / "scenes" / "hill.toml"))
    print(
        f"3. Hill-activation variant (hill.toml): compile {hill['compile_s']:.2f} s in a fresh "
        f"process (cache off), run {hill['walls'][0]:.3f} s"
    )


if __name__ == "__main__":
    main()
