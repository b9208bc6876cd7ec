"""What a compiled right-hand side alone would buy (issue 5, section 2): our stepper
with the numba baseline's right-hand side, against our numpy solver and the baselines.

The open speed targets of issue 5 ask our finite-volume solver to be 3x faster than the
best numpy baseline.  Whether a compiled right-hand side would be enough, or the
stepper would have to be compiled too, is a measurement: here
:func:`simulate.stepper.integrate` (dopri5, the same controller, saves and dense output
as every run) drives the numba kernel of ``baseline_rhs.py`` (the same semi-discrete
system as ours with ``regularisation = "resolve"``, to 1e-9) on the Fig 3 scene
(periodic, L = 2 lambda_lin, n = 128, 10 periods, rtol 3.16e-6 where ours reaches 1e-3;
``bench_baselines.py``), one member.  Also timed, side by side and interleaved: our
numpy solver on the same scene, numpy LSODA and numba LSODA at rtol 1e-6 (where they
reach 1e-3).  Prints medians of ``--repeat`` and the split of our stepper's time
between the right-hand side and the stepper itself.

Command::

    python tests/benchmarks/bench_compiled_rhs.py [--repeat 5]

Needs numba (``pip install -e '.[bench]'``).  Not collected by pytest.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from baseline_rhs import make_numba_rhs, make_numpy_rhs
from bench_baselines import run_ivp
from simulate.stepper import integrate

from simulate.initial import initial_state
from simulate.provenance import code_commit, machine
from simulate.run import build_solver, run
from simulate.scene import load_scene

OURS_RTOL = 3.16e-6
LSODA_RTOL = 1e-6


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    print(f"code: {code_commit()}")
    overrides = [
        'numerics.method="fd"',
        'numerics.regularisation="resolve"',
        "numerics.n=128",
        "run.periods=10",
        f"numerics.rtol={OURS_RTOL}",
        f"numerics.atol={OURS_RTOL * 1e-3}",
    ]
    scene = load_scene("fig3", overrides)
    p, n, L = scene.parameters, scene.numerics.n, scene.tube.length_m
    grid, ours_rhs = build_solver(scene)
    y0 = initial_state(scene.initial, "periodic", grid, L)
    kernel = make_numba_rhs(p, n, L)
    if kernel is None:
        raise SystemExit("error: numba is not installed (pip install -e '.[bench]')")
    numpy_rhs = make_numpy_rhs(p, n, L)

    calls = {"n": 0, "s": 0.0}

    def compiled(t, y, Ls):
        # one member: the kernel works on concatenate(A, g)
        t0 = time.perf_counter()
        out = kernel(0.0, y.reshape(-1)).reshape(y.shape)
        calls["n"] += 1
        calls["s"] += time.perf_counter() - t0
        return out

    ts = np.arange(0.0, scene.run.t_end_s + 1e-9, scene.run.save_every_s)

    def stepper_with_compiled_rhs():
        res = integrate(
            compiled, y0, ts, length=lambda t: np.full((len(t), 1), L), rtol=OURS_RTOL,
            atol=OURS_RTOL * 1e-3,
        )  # fmt: skip
        return res.y[0, -1]

    def ours_numpy():
        return run(scene).eps[-1]

    flat = y0[0].reshape(-1)

    def lsoda(f):
        return lambda: run_ivp(f, flat, scene.run.t_end_s, scene.run.save_every_s, "LSODA",
                               LSODA_RTOL)  # fmt: skip

    cases = {
        "our stepper + numba RHS": stepper_with_compiled_rhs,
        "ours (numpy RHS)": ours_numpy,
        "numpy LSODA": lsoda(numpy_rhs),
        "numba LSODA": lsoda(kernel),
    }
    # the compiled-RHS run agrees with ours to the RHS round-off
    a = np.sqrt(stepper_with_compiled_rhs()[0]) - 1
    b = ours_numpy()
    diff = np.linalg.norm(a - b) / np.linalg.norm(b)
    print(f"our stepper + numba RHS vs ours at 10 periods: rel L2 {diff:.1e}")
    walls = {k: [] for k in cases}
    for _ in range(args.repeat):
        for name, f in cases.items():
            t0 = time.perf_counter()
            f()
            walls[name].append(time.perf_counter() - t0)
    calls["n"], calls["s"] = 0, 0.0
    t0 = time.perf_counter()
    stepper_with_compiled_rhs()
    total = time.perf_counter() - t0
    med = {k: statistics.median(v) for k, v in walls.items()}
    print(f"\nwall for 10 periods, median of {args.repeat} (interleaved):")
    for name, w in med.items():
        print(f"  {name:24s} {w:.4f} s")
    best_numpy, with_numba = med["numpy LSODA"], med["our stepper + numba RHS"]
    print(
        f"\nnumpy LSODA / (our stepper + numba RHS): {best_numpy / with_numba:.2f}"
        f"; numpy LSODA / ours: {best_numpy / med['ours (numpy RHS)']:.2f}"
        f"; numba LSODA / (our stepper + numba RHS): "
        f"{med['numba LSODA'] / with_numba:.2f}"
    )
    print(
        f"one run of our stepper + numba RHS: {total:.4f} s, of which the RHS "
        f"{calls['s']:.4f} s in {calls['n']} calls ({1e6 * calls['s'] / calls['n']:.1f} us each); "
        f"the stepper itself {total - calls['s']:.4f} s"
    )


if __name__ == "__main__":
    main()
