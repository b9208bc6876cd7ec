"""Baselines at the model's accuracy (issue 5, section 2): the time each method needs
to reach a relative L2 error of 1e-3 in eps(z, 10 T) against the converged solution
of the model, spatial and temporal error together.

``bench_baselines.py`` compares methods on one semi-discrete system (finite
differences, n = 128), so it measures only the time-stepping error.  But at
n = 128 the finite-difference system is itself 1.7e-2 away from the model's
solution (second order), so none of those runs is within 1e-3 of the model.
Here each method may choose its grid as well as its tolerance.

Scenes (``--scene``), 10 linear periods, noise 0.01 on the first 32 modes of the
tube (seed 0; the same function of z/L on every grid):

* ``fig3``: periodic, L = 2 lambda_lin.  Reference: ours spectral n = 256, rtol
  1e-11, checked against n = 192; errors at each method's nodes, the reference
  interpolated there by its Fourier series (exact for it).
* ``fig2_closed``: closed ends, L = 3 lambda_lin.  Reference: ours fd n = 4096,
  rtol 1e-10, checked against n = 2048 (second order: the reference's own error
  is about a third of that difference); the grids nest, so errors are taken at
  the common nodes.

Methods (right-hand sides in ``baseline_rhs.py``, checked against ours there):

* ``ours spectral`` (periodic only), ``ours fd`` (the default cut-off
  regularisation), dopri5;
* ``numpy`` / ``numba`` + ``LSODA`` / ``RK45``: the baselines a user would write,
  plain (``raw``: what the equations say, with no regularisation) and with the
  model's cut-off added (``+cut``: the tendencies projected on the modes below
  k_c by an rfft pair, of the odd extension for closed ends, as ours does),
  handed to ``solve_ivp``.

For each method, grid size and tolerance (half-decades) the error and the
wall time of one run; the sweep over rtol stops at the first that reaches the
target.  Then the cheapest (n, rtol) per method is timed again, median of
``--repeat`` runs interleaved over the methods, and every ratio is printed.
atol = 1e-3 rtol everywhere.

Command::

    python tests/benchmarks/bench_model_accuracy.py [--scene fig3|fig2_closed]
        [--repeat 3] [--quick]

Not collected by pytest (the name does not start with ``test_``).
"""

from __future__ import annotations

import argparse
import datetime
import statistics
import time

import numpy as np
from baseline_rhs import BUILDERS
from bench_baselines import run_ivp

TARGET = 1e-3
RTOLS = tuple(float(f"{10 ** (-x / 2):.3g}") for x in range(8, 17))  # 1e-4 ... 1e-8

#: Per scene: the reference (method, n, rtol), the coarser grid that checks it, and
#: method -> grid sizes tried.  The finite volumes converge at second order (1.7e-2
#: at n = 128 for Fig 3); the spectral grid once its de-aliased band (n/3 modes)
#: holds the 55 modes below the cut-off.  Closed-tube grids divide the reference's,
#: so its nodes are theirs.
SCENES = {
    "fig3": dict(
        boundary="periodic",
        reference=("spectral", 256, 1e-11),
        check=192,
        grids={
            "ours spectral": (160, 176, 192),
            "ours fd": (512, 640, 768, 1024),
            "numpy+cut LSODA": (512, 640, 768, 1024),
            "numpy+cut RK45": (640, 768),
            "numba+cut LSODA": (512, 640, 768, 1024),
            "numpy raw LSODA": (128, 256, 512),
            "numba raw LSODA": (128, 256, 512, 1024),
        },
        quick={
            "ours spectral": (192,),
            "ours fd": (768,),
            "numpy+cut LSODA": (768,),
            "numba+cut LSODA": (768,),
            "numpy raw LSODA": (128, 256),
        },
    ),
    "fig2_closed": dict(
        boundary="closed",
        reference=("fd", 4096, 1e-10),
        check=2048,
        grids={
            "ours fd": (256, 512, 1024),
            "numpy+cut LSODA": (256, 512, 1024),
            "numpy+cut RK45": (512, 1024),
            "numba+cut LSODA": (256, 512, 1024),
            "numpy raw LSODA": (128, 256, 512),
            "numba raw LSODA": (128, 256, 512, 1024),
        },
        quick={
            "ours fd": (1024,),
            "numpy+cut LSODA": (1024,),
            "numba+cut LSODA": (1024,),
            "numpy raw LSODA": (128, 256),
        },
    ),
}


def scene(name: str, method: str, n: int, rtol: float, periods: int = 10, *extra: str):
    from simulate.scenes.reading import load_scene

    return load_scene(
        name,
        [
            f'numerics.method="{method}"',
            f"numerics.n={n}",
            f"run.periods={periods}",
            f"numerics.rtol={rtol!r}",
            f"numerics.atol={rtol * 1e-3!r}",
            *extra,
        ],
    )


def resample(ref: np.ndarray, size: int, boundary: str) -> np.ndarray:
    """The reference field at the ``size`` nodes of a coarser grid: by its Fourier
    series on a periodic tube (exact for a band-limited field), by taking every
    k-th node on a closed one (whose grids nest)."""
    if boundary != "periodic":
        return ref[:: (ref.size - 1) // (size - 1)]
    N = ref.size
    X = np.fft.rfft(ref)
    out = np.zeros(size // 2 + 1, dtype=complex)
    k = min(N // 2, size // 2)
    out[:k] = X[:k]
    return np.fft.irfft(out, n=size) * (size / N)


def with_cutoff(rhs, n: int, L: float, k_cut: float, boundary: str):
    """The baseline's tendencies projected on the modes below ``k_cut``: of the
    periodic field, or of the odd extension (period 2 L) that matches closed ends."""
    if boundary == "periodic":
        size, period = n, L
    else:
        size, period = n + 1, 2 * L
    n_ext = round(n * period / L)
    keep = 2 * np.pi * np.arange(n_ext // 2 + 1) / period <= k_cut

    def f(t, y):
        d = rhs(t, y).reshape(2, size)
        if boundary != "periodic":
            d = np.concatenate([d, -d[:, -2:0:-1]], axis=1)
        return np.fft.irfft(np.fft.rfft(d) * keep, n=n_ext)[:, :size].reshape(-1)

    f.counter = rhs.counter
    return f


class Methods:
    """One run of any method at ``(n, rtol)``: ``(eps at 10 T, wall s, RHS calls)``."""

    def __init__(self, scene_name: str, boundary: str):
        self.scene_name, self.boundary = scene_name, boundary
        self._rhs = {}

    def baseline(self, name: str, n: int):
        key = (name, n)
        if key not in self._rhs:
            from simulate.runs.runner import build_solver
            from simulate.scenes.initial import initial_state

            sc = scene(self.scene_name, "fd", n, 1e-6)
            p, L = sc.parameters, sc.tube.length_m
            grid, _ = build_solver(sc)
            y = initial_state(sc.initial, self.boundary, grid, L)[0]
            library = name.split("+")[0].split()[0]
            rhs = BUILDERS[library](p, n, L, self.boundary)
            if rhs is not None:
                # the same semi-discrete system as ours without the cut-off, checked once
                raw = scene(self.scene_name, "fd", n, 1e-6, 10, 'numerics.regularisation="resolve"')
                ours = build_solver(raw)[1](np.zeros(1), y[None], np.array([[L]]))[0].reshape(-1)
                diff = np.abs(rhs(0.0, y.reshape(-1)) - ours).max() / np.abs(ours).max()
                print(f"    ({library} RHS vs ours (resolve), n = {n}: {diff:.1e})")
            if rhs is not None and "+cut" in name:
                rhs = with_cutoff(rhs, n, L, grid.k_cut, self.boundary)
            self._rhs[key] = (rhs, y.reshape(-1), sc.run.t_end_s, sc.run.save_every_s)
        return self._rhs[key]

    def __call__(self, name: str, n: int, rtol: float, periods: int = 10):
        if name.startswith("ours"):
            from simulate.runs.runner import run

            sc = scene(self.scene_name, name.split()[1], n, rtol, periods)
            t0 = time.perf_counter()
            res = run(sc)
            return res.eps[-1], time.perf_counter() - t0, res.work["nfev"]
        rhs, y0, T10, save_dt = self.baseline(name, n)
        if rhs is None:
            return None, float("nan"), 0
        return run_ivp(rhs, y0, T10 * periods / 10, save_dt, name.split()[-1], rtol)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", choices=sorted(SCENES), default="fig3")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="one grid per method, 1 repeat")
    args = ap.parse_args(argv)
    cfg = SCENES[args.scene]
    boundary = cfg["boundary"]
    grids = cfg["quick"] if args.quick else cfg["grids"]
    repeat = 1 if args.quick else args.repeat

    from simulate.runs.provenance import code_commit, machine
    from simulate.runs.runner import run

    started = time.perf_counter()
    print(f"date: {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')}")
    print(f"machine: {machine()}")
    print(f"code: {code_commit()}")
    print(f"scene: {args.scene}, 10 periods, target {TARGET:g}")
    method, n_ref, rtol_ref = cfg["reference"]
    run(scene(args.scene, method, 128, 1e-6, 1))  # warm-up: imports, FFT plans
    t0 = time.perf_counter()
    ref = run(scene(args.scene, method, n_ref, rtol_ref)).eps[-1]
    check = run(scene(args.scene, method, cfg["check"], rtol_ref)).eps[-1]
    print(
        f"reference: ours {method} n = {n_ref}, rtol {rtol_ref:g} "
        f"({time.perf_counter() - t0:.1f} s with its check); n = {cfg['check']} vs {n_ref}: "
        f"{np.linalg.norm(check - resample(ref, check.size, boundary)) / np.linalg.norm(check):.2e}"
    )

    def error(eps):
        if eps is None:
            return float("nan")
        exact = resample(ref, eps.size, boundary)
        return float(np.linalg.norm(eps - exact) / np.linalg.norm(exact))

    one = Methods(args.scene, boundary)
    print("\nsweep: relative L2 error of eps(10 T) against the model (wall s, RHS calls)")
    best = {}
    for name, ns in grids.items():
        for n in ns:
            cells = []
            previous = np.inf
            for rtol in RTOLS:
                eps, wall, nfev = one(name, n, rtol)
                if eps is None and wall != wall:
                    cells.append("numba not installed")
                    break
                e = error(eps)
                cells.append(f"{rtol:.3g}: {e:.2e} ({wall:.2f} s, {nfev})")
                if e <= TARGET:
                    if name not in best or wall < best[name][2]:
                        best[name] = (n, rtol, wall)
                    break
                if e > 0.5:  # no continuum limit: the short-wave band has grown
                    break
                if e > 0.9 * previous:  # the grid's own error: tighter steps buy nothing
                    break
                previous = e
            print(f"  {name:16s} n = {n:4d}  " + " | ".join(cells), flush=True)

    print(
        f"\ncheapest (n, rtol) reaching {TARGET:g}, timed again: median of {repeat}, "
        f"repeats interleaved over the methods"
    )
    walls = {name: [] for name in best}
    calls = {}
    for _ in range(repeat):
        for name, (n, rtol, _) in best.items():
            _, w, calls[name] = one(name, n, rtol)
            walls[name].append(w)
    med = {name: statistics.median(w) for name, w in walls.items()}
    for name, (n, rtol, _) in best.items():
        print(
            f"  {name:16s} n = {n:4d} rtol {rtol:8.3g}  {med[name]:7.3f} s  {calls[name]:6d} calls"
        )
    for name in grids:
        if name not in best:
            print(f"  {name:16s} never reaches {TARGET:g} on the grids tried")
    print("\nratios (baseline wall / ours wall; > 1: ours faster)")
    for ours in ("ours spectral", "ours fd"):
        if ours not in med:
            continue
        others = [f"{b} {med[b] / med[ours]:.2f}" for b in med if not b.startswith("ours")]
        print(f"  {ours}: " + ", ".join(others))
    print(f"total benchmark wall: {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
