"""Why the imposed-flow tube rejects steps at tight tolerance (docs/work_precision.md, finding 7).

At z = 0 inflowing fluid carries the equilibrium concentration and outflowing fluid
the local one, so the chemical flux through that end has a kink in time wherever the
imposed flux Q(0, t) = J_net + J_osc cos(ωt) changes sign.  This runs the Fig 5 tube
(fd n = 128, 10 periods from noise on 16 modes, seed 0) with Q changing sign twice a
period (the scene's J_net = 0) and with Q of one sign (J_net = ±3e-13 > J_osc), and
prints the steps, the rejected steps and the temporal error of ε against rtol 1e-11.

    python tests/benchmarks/bench_flow_kink.py

Step counts and errors do not depend on the machine.
"""

from __future__ import annotations

import warnings

import numpy as np

RTOLS = (1e-6, 1e-7, 1e-8, 1e-9)
REFERENCE_RTOL = 1e-11


def _run(j_net: float, rtol: float):
    import simulate

    t_end = 10 * simulate.load_scene("fig3").period_s
    scene = simulate.load_scene(
        "fig5_flow",
        [
            f"flow.J_net={j_net!r}",
            "numerics.n=128",
            f"numerics.rtol={rtol!r}",
            f"numerics.atol={1e-3 * rtol!r}",
            f"run.t_end_s={t_end!r}",
            f"run.save_every_s={t_end!r}",
            "initial.noise_modes=16",
            "initial.seed=0",
        ],
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate.run(scene)


def main() -> None:
    print("J_net [m^3/s]  rtol   steps  rejected  error of eps(10 T) against rtol 1e-11")
    for j_net in (0.0, 3e-13, -3e-13):
        ref = _run(j_net, REFERENCE_RTOL).eps[-1]
        for rtol in RTOLS:
            res = _run(j_net, rtol)
            err = np.sqrt(np.mean((res.eps[-1] - ref) ** 2) / np.mean(ref**2))
            w = res.work
            print(f"{j_net:12.1e}  {rtol:5.0e}  {w['steps']:5d}  {w['rejected']:8d}  {err:.2e}")


if __name__ == "__main__":
    main()
