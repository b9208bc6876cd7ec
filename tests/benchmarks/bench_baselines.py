"""Baselines side by side (issue 5, section 2): our solver against what a user would write.

Scene: Fig 3, periodic, L = 2 λ_lin, noise 0.01, n = 128 (finite differences).

* ``numpy``: the same method-of-lines finite-difference right-hand side written
  here from the equations, independently of :mod:`simulate` (roll-based
  differences, the cyclic tridiagonal elliptic solve by ``solve_banded`` +
  Sherman-Morrison), on ``y = concatenate(A, g)``, handed to
  ``scipy.integrate.solve_ivp`` with RK45, LSODA and BDF;
* ``numba``: the same right-hand side compiled with numba (cyclic Thomas
  algorithm), with LSODA;
* ``ours``: :func:`simulate.runs.runner.run`, dopri5: spectral (default cut-off), fd with
  ``regularisation = "resolve"`` (the same semi-discrete system as the baselines:
  the default cut-off *is* active on the fd grid at n = 128, k_cut < k_Nyquist)
  and fd with the default cut-off (``fd-cutoff``).

The numpy right-hand side is first checked against ours on the scene's initial
state.  Accuracy: relative L2 error of eps at 10 periods against a reference
at rtol 1e-10 (ours fd, regularisation "resolve", for every plain fd method; each
of ours spectral and ours fd-cutoff against itself;
the fd reference is cross-checked against solve_ivp DOP853 rtol 1e-11 with the
numba right-hand side).  Then, per method, the cheapest rtol of the sweep that
reaches 1e-3, its 10-period wall time (median of 3) and its 60-period wall
time (median of 3), and every ratio.  atol = 1e-3 rtol everywhere (ours' default
ratio: rtol 1e-6, atol 1e-9).

Command::

    python tests/benchmarks/bench_baselines.py [--quick]

Not collected by pytest (the name does not start with ``test_``).
"""

from __future__ import annotations

import argparse
import datetime
import statistics
import time

import numpy as np
from baseline_rhs import make_numba_rhs, make_numpy_rhs
from scipy.integrate import solve_ivp

TARGET = 1e-3
SLOW_S = 2.0
#: half-decades, the same for every method (a decade sweep charged a method for up to 10x
#: too tight a tolerance)
RTOLS = tuple(float(f"{10 ** (-x / 2):.3g}") for x in range(6, 17))  # 1e-3 ... 1e-8

JACOBIAN_NOTE = """\
Jacobian: the semi-discrete system is y' = f(y) with y = (A, g), 2n = 256 unknowns.
The elliptic solve sigma = (c - d/dz m d/dz)^-1 c P couples every node to every
other node, so d(dA/dt)/dA and d(dA/dt)/dg are dense n x n blocks (the inverse
of a tridiagonal matrix is full), only the chemistry's own transport block is
banded.  An implicit baseline (BDF, LSODA in its stiff mode) therefore gets no
sparsity: each finite-difference Jacobian costs 2n = 256 RHS calls (no column
grouping is possible: jac_sparsity would be full) and each Newton matrix is a
dense 256 x 256 LU (O(n^3)); at n = 128 that is affordable but it grows as n^3.
The problem is not stiff enough for this to pay: the viscous stress saturates
the mechanical rate at high k (sigma is a bounded operator of P), so explicit
RK45 / dopri5 steps are limited by accuracy, not stability, and LSODA stays
(mostly) in its non-stiff Adams mode."""


# --- runs -------------------------------------------------------------------------------------
#: our solver's variants: name -> (method, regularisation)
OURS = {
    "spectral": ("spectral", "cutoff"),
    "fd": ("fd", "resolve"),
    "fd-cutoff": ("fd", "cutoff"),
}


def scene_for(variant: str, periods: int, rtol: float):
    from simulate.scenes.reading import load_scene

    method, reg = OURS[variant]
    return load_scene(
        "fig3",
        [
            f'numerics.method="{method}"',
            f'numerics.regularisation="{reg}"',
            "numerics.n=128",
            f"run.periods={periods}",
            f"numerics.rtol={rtol!r}",
            f"numerics.atol={rtol * 1e-3!r}",
        ],
    )


def run_ours(variant: str, periods: int, rtol: float):
    from simulate.runs.runner import run

    scene = scene_for(variant, periods, rtol)
    t0 = time.perf_counter()
    res = run(scene)
    wall = time.perf_counter() - t0
    return res.eps[-1], wall, res.work["nfev"]


def run_ivp(rhs, y0, t_end, save_dt, method, rtol):
    t_eval = np.arange(0.0, t_end + 0.5 * save_dt, save_dt)
    t_eval[-1] = min(t_eval[-1], t_end)
    rhs.counter["nfev"] = 0
    t0 = time.perf_counter()
    sol = solve_ivp(
        rhs, (0.0, t_end), y0, method=method, rtol=rtol, atol=rtol * 1e-3, t_eval=t_eval
    )
    wall = time.perf_counter() - t0
    if sol.status != 0:
        return None, wall, rhs.counter["nfev"]
    n = y0.size // 2
    return np.sqrt(sol.y[:n, -1]) - 1, wall, rhs.counter["nfev"]


def rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 repeat, fewer rtols")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    repeat = 1 if args.quick else args.repeat
    rtols = RTOLS[2:9:2] if args.quick else RTOLS

    from simulate.runs.provenance import machine
    from simulate.runs.runner import build_solver
    from simulate.scenes.initial import initial_state

    started = time.perf_counter()
    print(f"date: {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')}")
    print(f"machine: {machine()}")
    scene10 = scene_for("fd", 10, 1e-6)
    p, n, L = scene10.parameters, scene10.numerics.n, scene10.tube.length_m
    T10, save_dt = scene10.run.t_end_s, scene10.run.save_every_s

    # 1. the numpy RHS equals ours on the initial state
    grid, ours_rhs = build_solver(scene10)
    y_init = initial_state(scene10.initial, "periodic", grid, L)
    y0 = np.concatenate([y_init[0, 0], y_init[0, 1]])
    f_np = make_numpy_rhs(p, n, L)
    d_ours = ours_rhs(np.zeros(1), y_init, np.array([[L]]))[0].reshape(-1)
    d_np = f_np(0.0, y0)
    scale = np.abs(d_ours).max()
    print(
        f"numpy RHS vs ours (the engine's right-hand side, fd) on the initial state: "
        f"max|diff|/max|ours| = {np.abs(d_np - d_ours).max() / scale:.2e}"
    )
    gc, rc = build_solver(scene_for("fd-cutoff", 10, 1e-6))
    yc = initial_state(scene10.initial, "periodic", gc, L)
    dc = rc(np.zeros(1), yc, np.array([[L]]))[0].reshape(-1)
    dnc = f_np(0.0, np.concatenate([yc[0, 0], yc[0, 1]]))
    print(
        f'  (vs ours fd with the default regularisation "cutoff", k_cut = '
        f"{gc.k_cut:.0f}/m < k_Nyquist = {np.pi * n / L:.0f}/m, so the cut-off IS active "
        f"at n = {n}: max|diff|/max|ours| = {np.abs(dnc - dc).max() / np.abs(dc).max():.2e}; "
        f"the benchmark's 'ours fd' is regularisation=\"resolve\", the same system as the "
        f"baselines, and 'ours fd-cutoff' the default)"
    )
    f_nb = make_numba_rhs(p, n, L)
    if f_nb is None:
        print("NOTE: numba cannot be imported (pip install numba); numba rows skipped")
    else:
        print(
            f"numba RHS vs ours: max|diff|/max|ours| = "
            f"{np.abs(f_nb(0.0, y0) - d_ours).max() / scale:.2e}"
        )
    reps = 200
    for name, f in (("numpy", f_np), ("numba", f_nb)):
        if f is None:
            continue
        t0 = time.perf_counter()
        for _ in range(reps):
            f(0.0, y0)
        print(f"  {name} RHS: {1e6 * (time.perf_counter() - t0) / reps:.1f} us/call")
    # ours: one compiled right-hand side costs ~15 us (fd n = 128 with the cut-off's
    # transform pair, 5 us without) and ~70 us (spectral) inside the compiled loop;
    # a host call like the ones above measures the dispatch, not the arithmetic
    # (docs/engine.md)
    print()
    print(JACOBIAN_NOTE)
    print()

    # 2. references at 10 periods
    run_ours("fd", 1, 1e-6)
    run_ours("spectral", 1, 1e-6)  # warm-up
    ref_fd, w, _ = run_ours("fd", 10, 1e-10)
    ref_sp, w2, _ = run_ours("spectral", 10, 1e-10)
    ref_fc, _, _ = run_ours("fd-cutoff", 10, 1e-10)
    print(
        f"reference fd: ours fd dopri5 rtol 1e-10 ({w:.1f} s); "
        f"reference spectral: ours spectral rtol 1e-10 ({w2:.1f} s)"
    )
    if f_nb is not None:
        e853, w, _ = run_ivp(f_nb, y0, T10, save_dt, "DOP853", 1e-11)
        print(
            f"cross-check: solve_ivp DOP853 rtol 1e-11 (numba RHS, {w:.1f} s) vs ours fd "
            f"rtol 1e-10: rel L2 = {rel(e853, ref_fd):.2e}"
        )
    print(
        f"spectral vs fd reference (spatial discretisation difference): {rel(ref_sp, ref_fd):.2e}"
    )
    print()

    methods = [
        ("ours spectral dopri5", "ours", "spectral"),
        ("ours fd dopri5", "ours", "fd"),
        ("ours fd-cutoff dopri5", "ours", "fd-cutoff"),
        ("numpy RK45", f_np, "RK45"),
        ("numpy LSODA", f_np, "LSODA"),
        ("numpy BDF", f_np, "BDF"),
    ]
    if f_nb is not None:
        methods.append(("numba LSODA", f_nb, "LSODA"))
        methods.append(("numba RK45", f_nb, "RK45"))

    def once(kind, which, periods, rtol):
        if kind == "ours":
            return run_ours(which, periods, rtol)
        return run_ivp(kind, y0, T10 * periods / 10, save_dt, which, rtol)

    # 3. accuracy sweep at 10 periods
    print("accuracy at 10 periods: relative L2 error of eps (wall s, nfev)")
    print(f"{'method':23s}" + "".join(f"{'rtol ' + format(r, '.3g'):>26s}" for r in rtols))
    errs: dict[str, dict[float, float]] = {}
    for label, kind, which in methods:
        ref = {"spectral": ref_sp, "fd-cutoff": ref_fc}.get(which, ref_fd)
        errs[label] = {}
        cells = []
        for rtol in rtols:
            eps, wall, nfev = once(kind, which, 10, rtol)
            e = rel(eps, ref) if eps is not None else float("nan")
            errs[label][rtol] = e
            cells.append(f"{e:9.2e} ({wall:5.2f}s,{nfev:6d})")
        print(f"{label:23s}" + "".join(f"{c:>26s}" for c in cells), flush=True)
    print()

    # 4. time to 1e-3 at 10 periods and the 60-period time at that rtol
    print(
        f"time to reach {TARGET:g} relative L2 of eps at 10 periods "
        f"(cheapest rtol of the sweep), median of {repeat}; 60-period wall at that rtol"
    )
    # Repeats interleaved over the methods (round robin), so that a change of
    # the machine's load biases no method against another.  A method whose
    # 10-period run takes more than SLOW_S gets one 60-period run only.
    chosen = []
    for label, kind, which in methods:
        ok = [r for r in rtols if errs[label][r] <= TARGET]
        if not ok:
            print(f"{label:23s} never reaches {TARGET:g} in the sweep")
            continue
        chosen.append((label, kind, which, max(ok)))
    w10 = {c[0]: [] for c in chosen}
    w60 = {c[0]: [] for c in chosen}
    nf10, nf60, status = {}, {}, {}
    for _ in range(repeat):
        for label, kind, which, rtol in chosen:
            _, w, nf10[label] = once(kind, which, 10, rtol)
            w10[label].append(w)
    for rep in range(repeat):
        for label, kind, which, rtol in chosen:
            if rep and statistics.median(w10[label]) > SLOW_S:
                continue
            eps60, w, nf60[label] = once(kind, which, 60, rtol)
            w60[label].append(w)
            status[label] = "ok" if eps60 is not None else "FAILED"
    rows = [
        (
            label,
            rtol,
            errs[label][rtol],
            statistics.median(w10[label]),
            nf10[label],
            statistics.median(w60[label]),
            nf60[label],
            status[label] + ("" if len(w60[label]) == repeat else " (60 periods: 1 run)"),
        )
        for label, _, _, rtol in chosen
    ]
    hdr = (
        f"{'method':23s} {'rtol':>8s} {'err@10':>9s} {'wall10 s':>9s} {'nfev10':>7s} "
        f"{'wall60 s':>9s} {'nfev60':>7s}"
    )
    print(hdr)
    for label, rtol, e, w10, nf10, w60, nf60, status in rows:
        print(
            f"{label:23s} {rtol:8.3g} {e:9.2e} {w10:9.3f} {nf10:7d} {w60:9.3f} {nf60:7d}"
            + ("" if status == "ok" else f"  {status}")
        )
    print()
    print("ratios (baseline wall / ours wall; > 1: ours faster), 10 periods | 60 periods")
    by = {r[0]: r for r in rows}
    for ours in ("ours spectral dopri5", "ours fd dopri5", "ours fd-cutoff dopri5"):
        if ours not in by:
            continue
        for label, *_ in rows:
            if label.startswith("ours"):
                continue
            b, o = by[label], by[ours]
            print(f"  {label:14s} / {ours:21s}: {b[3] / o[3]:6.2f} | {b[5] / o[5]:6.2f}")
    base = [r for r in rows if r[0].startswith("numpy")]
    if base:
        best = min(base, key=lambda r: r[3])
        print(f"best numpy baseline at 10 periods: {best[0]} ({best[3]:.3f} s)")
    print(f"total benchmark wall: {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
