"""The spectral grid with and without the 2/3 rule (docs/baselines.md, "At the model's accuracy").

With the cut-off at the band edge (Fourier mode 55 on the Fig 3 tube), the 2/3
rule at n = 128 keeps only 42 modes, so it truncates modes the model keeps.
This runs the Fig 3 scene for 60 periods (seeds 0, 1, 2, rtol 1e-8) on the
spectral grid with the rule at n = 256 (the reference) and n = 128, and
without it (``SpectralGrid(dealias=False)``, not a scene option) at n = 96,
128 and 160, and prints the wall time, the pattern class and the relative
difference of max|eps| over the last ten periods from the reference.

Command::

    python tests/benchmarks/bench_dealias.py     # about 2 minutes

Not collected by pytest (the name does not start with ``test_``).
"""

from __future__ import annotations

import time

import simulate.runs.runner as R
from simulate.runs.provenance import code_commit, machine
from simulate.scenes.reading import load_scene

CASES = ((256, True), (128, True), (128, False), (96, False), (160, False))


def run(seed: int, n: int, dealias: bool, rtol: float = 1e-8):
    default = R.SOLVERS["spectral"]

    def grid(scene, n_, k_cut):
        g = default(scene, n_, k_cut)
        g.dealias = dealias
        return g

    R.SOLVERS["spectral"] = grid
    try:
        scene = load_scene(
            "fig3",
            [
                f"initial.seed={seed}",
                f"numerics.n={n}",
                f"numerics.rtol={rtol}",
                f"numerics.atol={rtol * 1e-3}",
            ],
        )
        t0 = time.perf_counter()
        summary = R.run(scene).summary()
        return time.perf_counter() - t0, summary
    finally:
        R.SOLVERS["spectral"] = default


def main() -> None:
    print(f"machine: {machine()}")
    print(f"code: {code_commit()}")
    for seed in (0, 1, 2):
        ref = None
        for n, dealias in CASES:
            wall, s = run(seed, n, dealias)
            ref = ref or s["max_abs_eps"]
            diff = abs(s["max_abs_eps"] - ref) / ref
            print(
                f"seed {seed}  n = {n:3d}  2/3 rule {'on ' if dealias else 'off'}  {wall:5.1f} s  "
                f"{s['pattern']:18s} max|eps| {s['max_abs_eps']:.8f}  vs n = 256: {diff:.1e}",
                flush=True,
            )


if __name__ == "__main__":
    main()
