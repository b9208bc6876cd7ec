"""The error control of the deviation (issue 11, section 2): what rtol buys.

1. Nonlinear: the Fig 3 tube (finite volumes and spectral, n = 128, noise 0.01),
   10 periods: relative L2 error of eps(10 T) against the same grid at rtol
   1e-10, steps and rejections, for rtol 1e-4, 1e-5 (the default), 1e-6.
2. Linear: a mode of amplitude 1e-2, 1e-6, 1e-9 (scene ``mode``, L = lambda_lin,
   10 periods) at the default tolerances, against the same at rtol 1e-10.

The numpy engine's numbers (commit 854217b, its control relative to A ~ 1, measured
2026-12-16 before it was removed) are quoted in docs/engine.md: Fig 3 fd rtol 1e-6
2.2e-4 (143 steps), 1e-5 2.6e-3 (91 steps); a mode of 1e-6 at its defaults 64 %
wrong (issue 11).

Command::

    python tests/benchmarks/bench_error_control.py
"""

from __future__ import annotations

import numpy as np


def rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def main() -> None:
    from simulate.runs.provenance import code_commit, machine
    from simulate.runs.runner import run
    from simulate.scenes.reading import load_scene

    print(f"machine: {machine()}\ncode: {code_commit()}")
    print("\n1. Fig 3 tube, n = 128, 10 periods")
    for method in ("fd", "spectral"):
        base = [f'numerics.method="{method}"', "numerics.n=128", "run.periods=10"]
        ref = run(load_scene("fig3", base + ["numerics.rtol=1e-10"])).eps[-1]
        for rtol in (1e-4, 1e-5, 1e-6):
            r = run(load_scene("fig3", base + [f"numerics.rtol={rtol}"]))
            w = r.work
            print(
                f"  {method:8s} rtol {rtol:g}: error {rel(r.eps[-1], ref):.2e}, "
                f"{w['steps']} steps ({w['rejected']} rejected)"
            )
    print("\n2. a linear mode, L = lambda_lin, 10 periods, default tolerances")
    for method in ("spectral", "fd"):
        for amp in (1e-2, 1e-6, 1e-9):
            sets = [f'numerics.method="{method}"', f"initial.amplitude={amp}", "run.periods=10"]
            ref = run(load_scene("mode", sets + ["numerics.rtol=1e-10", "numerics.atol=1e-30"]))
            r = run(load_scene("mode", sets))
            print(
                f"  {method:8s} amplitude {amp:g}: error {rel(r.eps[-1], ref.eps[-1]):.2e}, "
                f"{r.work['steps']} steps ({r.work['rejected']} rejected)"
            )


if __name__ == "__main__":
    main()
