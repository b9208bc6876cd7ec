"""A user's numpy script: the Fig 3 tube (finite volumes, n = 128) for 60 periods
by ``scipy.integrate.solve_ivp`` (LSODA, rtol 1e-6), written to an ``.npz``.

The right-hand side is ``baseline_rhs.make_numpy_rhs``; the parameters, length,
period and initial state are the paper's and the scene's, computed here with
numpy only (the noise is the scene's seed-0 modes, as in ``simulate.scenes.initial``),
so the process imports what such a script would: numpy, scipy and the RHS.

Command::

    python tests/benchmarks/numpy_baseline.py OUT.npz
"""

from __future__ import annotations

import sys
from types import SimpleNamespace

import numpy as np
from baseline_rhs import make_numpy_rhs
from scipy.integrate import solve_ivp

LAMBDA_LIN, PERIOD = 7.1099e-3, 98.84  # m and s: ``stability lambda-lin``
N, SEED, NOISE, MODES = 128, 0, 0.01, 32


def main() -> None:
    p = SimpleNamespace(
        mu=1.5e-3,
        a=100e-6,
        E=10.0,
        eta=240.0,
        kappa=1000.0,
        sigma0=30.0,
        D=3.33e-10,
        d_c=100e-6 / 192,
        eps_c=0.3,
        eps_sigma=2.0,
    )
    L = 2 * LAMBDA_LIN
    xi = np.arange(N) / N
    rng = np.random.default_rng(SEED)
    eps = np.zeros(N)
    var = 0.0
    for m in range(1, MODES + 1):
        for shape in (np.cos(2 * np.pi * m * xi), np.sin(2 * np.pi * m * xi)):
            c = rng.normal()
            eps += c * shape
            var += c * c / 2
    eps *= NOISE / np.sqrt(var)
    A = (1 + eps) ** 2
    f = make_numpy_rhs(p, N, L)
    t_end = 60 * PERIOD
    ts = np.linspace(0.0, t_end, 601)
    sol = solve_ivp(
        f, (0.0, t_end), np.concatenate([A, A]), "LSODA", t_eval=ts, rtol=1e-6, atol=1e-9
    )
    np.savez_compressed(sys.argv[1], t=sol.t, eps=np.sqrt(sol.y[:N].T) - 1, g=sol.y[N:].T)


if __name__ == "__main__":
    main()
