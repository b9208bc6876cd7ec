"""Eigenvalues of large moving-frame problems: dense, shift-invert, Bloch (issue 6 §3).

States: the k-wave state made of the one-wave wave of size ``l`` (default
4 λ_lin, 64 points per λ_lin), tiled to ``k l`` for ``k = 1, 2, 3, 4, 6``, so
the moving-frame matrix (two neutral modes removed) grows from ~340 to ~2050
unknowns.  Per k, wall times (median of ``--repeat``) of

* ``form``: the exact moving-frame Jacobian of the tiled state (dense, O(n^3));
* ``dense``: form it, remove the neutral modes, ``numpy.linalg.eig`` (everything);
* ``shift-invert``: the same with ``scipy.sparse.linalg.eigs(sigma=0, k=40)``
  (one LU, Arnoldi);
* ``bloch``: :func:`simulate.travelling.bloch.bloch_spectrum` from the one-wave wave
  (forming and dense eigenvalues of floor(k/2) + 1 blocks of the one-wave size);

and the leading long-wave growth rate from each, with its difference from the
dense one.  Command::

    OPENBLAS_NUM_THREADS=1 python tests/benchmarks/bench_eigen.py [--quick] [--size 4]

Not collected by pytest.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _timed(repeat, f, *args, **kw):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f(*args, **kw)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    from simulate.scenes.reading import load_scene
    from simulate.travelling.bloch import bloch_spectrum, tile
    from simulate.travelling.continuation import Options, continue_branch, grid_size
    from simulate.travelling.moving_frame import moving_frame_jacobian, spectrum
    from simulate.travelling.waves import start_from_simulation

    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--size", type=float, default=4.0, help="wave size l in lambda_lin (4)")
    p.add_argument("--ppl", type=int, default=64)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--quick", action="store_true", help="k = 1, 2 on 32 points/lambda_lin")
    a = p.parse_args()
    ks = (1, 2) if a.quick else (1, 2, 3, 4, 6)
    ppl = 32 if a.quick else a.ppl
    sc = load_scene("fig3", ["tube.length=1.0"])
    lam = sc.lambda_lin_m
    start = start_from_simulation(sc, lam, grid_size(lam, lam, ppl), periods=20)
    br = continue_branch(sc, start, a.size * lam, Options(points_per_lambda=ppl))
    w = br.points[-1].wave
    print(f"load average {os.getloadavg()}; wave l = {w.L / lam:.3f} lambda_lin, n = {w.disc.n}")
    print("totals include forming the matrix (form_s) and removing the neutral modes")
    print("k  unknowns  form_s  dense_s  shift_invert_s  bloch_s  growth_dense  d(si)  d(bloch)")
    for k in ks:
        tw = tile(w, k)
        args = (tw.disc, tw.coeffs, tw.c)
        t_form, Jm = _timed(a.repeat, moving_frame_jacobian, *args)
        rep = 1 if Jm.shape[0] > 1200 else a.repeat
        t_dense, st_d = _timed(rep, spectrum, *args, method="dense")
        t_si, st_s = _timed(a.repeat, spectrum, *args, method="shift-invert", nev=40)
        t_b, st_b = _timed(a.repeat, bloch_spectrum, w, k, method="dense")
        g = st_d.leading_long.real
        print(
            f"{k}  {Jm.shape[0] - 2:8d}  {t_form:6.2f}  {t_dense:7.2f}  "
            f"{t_si:14.2f}  {t_b:7.2f}  {g:+.6e}  "
            f"{abs(st_s.leading_long.real - g):.1e}  {abs(st_b.leading_long.real - g):.1e}"
            f"  (shift-invert radius {st_s.radius:.3g} /s)",
            flush=True,
        )


if __name__ == "__main__":
    main()
