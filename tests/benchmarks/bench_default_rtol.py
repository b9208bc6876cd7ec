"""What the Fig 3 default's rtol buys: error and steps of fd n = 256 against rtol.

The Fig 3 tube from a mode-3 start of amplitude 0.01, 10 linear periods; the
relative L2 error of eps at the end against the converged run (spectral n = 256,
rtol 1e-10), the reference evaluated at each grid's nodes by its Fourier series
(exact for it).  Step counts are deterministic; the wall times are only indicative
(one run each).

Command::

    python tests/benchmarks/bench_default_rtol.py

Not collected by pytest (the name does not start with ``test_``).
"""

from __future__ import annotations

import numpy as np

import simulate

CASES = ((256, 1e-5), (256, 3e-5), (256, 1e-4), (256, 3e-4), (192, 1e-4))


def run(method: str, n: int, rtol: float):
    sets = [
        f'numerics.method="{method}"',
        f"numerics.n={n}",
        f"numerics.rtol={rtol}",
        f"numerics.atol={rtol * 1e-11}",
        "initial.mode=3",
        "initial.amplitude=0.01",
        "run.periods=10",
    ]
    return simulate.run(simulate.load_scene("fig3", sets))


def at_nodes(ref, z: np.ndarray) -> np.ndarray:
    """The reference's last eps at positions ``z`` by its Fourier series."""
    eps = np.asarray(ref.eps)[-1]
    n = eps.size
    coef = np.fft.rfft(eps) / n
    weight = np.full(coef.size, 2.0)
    weight[0] = 1.0
    if n % 2 == 0:
        weight[-1] = 1.0
    L = float(np.asarray(ref.L).ravel()[-1])
    k = np.arange(coef.size)
    return (np.exp(2j * np.pi * np.outer(z / L, k)) @ (weight * coef)).real


def main() -> None:
    ref = run("spectral", 256, 1e-10)
    print(f"{'n':>4} {'rtol':>7} {'error':>9} {'steps':>6} {'rejected':>8} {'wall_s':>7}")
    for n, rtol in CASES:
        r = run("fd", n, rtol)
        e = np.asarray(r.eps)[-1]
        exact = at_nodes(ref, np.asarray(r.z).ravel())
        err = np.linalg.norm(e - exact) / np.linalg.norm(exact)
        w = r.work
        counts = f"{w['steps']:6d} {w['rejected']:8d} {w['wall_s']:7.3f}"
        print(f"{n:4d} {rtol:7.0e} {err:9.3e} {counts}")


if __name__ == "__main__":
    main()
