"""Newton solves and a continuation: this tree against another commit (issue 12 §1).

The travelling-wave Jacobians come from automatic differentiation of a
compiled tendency since issue 12; before, from a hand-derived chain rule in
numpy.  This script times both in one run, alternating the two code trees so
that they share the machine's load:

* ``newton``: one Newton solve of the one-wave wave at L = λ_lin from the
  end state of a 20-period start-up run (the run is not timed), on 64 and on
  192 points; ``first`` is the first solve of a fresh process (with the
  compilation of the new code's programs), ``again`` the median of three
  more solves in the same process;
* ``spectrum``: the moving-frame spectrum of that wave (a Jacobian and dense
  eigenvalues), median of three;
* ``continuation``: ``continue_branch`` from λ_lin to 3 λ_lin at 64 points per
  λ_lin (a new grid size at almost every point), in a fresh process;
  ``long``: the same to 7 λ_lin (up to 448 points, through the loss of
  stability at 6.25 λ_lin and its two bisections);
* ``bloch``: at the wave of 4 λ_lin on 256 points (the state of
  ``bench_eigen.py``), one Bloch block (``j = 1``) of the k-wave state formed
  (``moving_frame_jacobian`` with a ``BlochSpace``), and the whole k-wave
  spectrum by Bloch blocks (``bloch_spectrum``, dense), for k = 2, 3, 6;
  first call and median of three more.

Each is repeated ``--repeat`` times (fresh processes) and the medians are
printed, with the compilation cache on (``warm``: one untimed process first,
so the new code loads its compiled programs from disk) and, with ``--cold``,
off (``ACTIVE_TUBE_XLA_CACHE=off``: every program compiled in each process).
Command::

    OPENBLAS_NUM_THREADS=1 nice -n 10 python tests/benchmarks/bench_travelling.py \
        [--cold] [--before 4639261] [--tasks newton,continuation,long,bloch]

``--before`` is a commit of this repository (default: the one before the
autodiff Jacobians), unpacked by ``git archive`` into a temporary directory.
Not collected by pytest.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def child(task: str) -> dict:
    """Run one task in this process (the code tree is the one on ``sys.path``)."""
    from simulate.scenes.reading import load_scene
    from simulate.travelling.bloch import bloch_space, bloch_spectrum
    from simulate.travelling.continuation import Options, continue_branch
    from simulate.travelling.moving_frame import moving_frame_jacobian
    from simulate.travelling.waves import newton, stability, start_from_simulation

    scene = load_scene("fig3", ["tube.length=1.0", 'numerics.method="spectral"'])
    lam = scene.lambda_lin_m
    out: dict = {}
    if task == "newton":
        for n in (64, 192):
            start = start_from_simulation(scene, lam, n, periods=20)
            t0 = time.perf_counter()
            w = newton(start.disc, start.coeffs, start.c)
            first = time.perf_counter() - t0
            again = []
            for _ in range(3):
                t0 = time.perf_counter()
                newton(start.disc, start.coeffs, start.c)
                again.append(time.perf_counter() - t0)
            spec = []
            for _ in range(3):
                t0 = time.perf_counter()
                st = stability(w)
                spec.append(time.perf_counter() - t0)
            out[f"newton_{n}"] = {
                "first_s": first,
                "again_s": statistics.median(again),
                "iterations": len(w.history) - 1,
                "speed_m_per_s": w.c,
                "spectrum_s": statistics.median(spec),
                "growth_per_s": st.leading_long.real,
            }
    elif task in ("continuation", "long"):
        start = start_from_simulation(scene, lam, 64, periods=20)
        t0 = time.perf_counter()
        L_max = (3 if task == "continuation" else 7) * lam
        br = continue_branch(scene, start, L_max, Options(points_per_lambda=64))
        out[task] = {
            "s": time.perf_counter() - t0,
            "points": len(br.points),
            "grid_sizes": len({p.wave.disc.n for p in br.points}),
            "last_speed_m_per_s": br.points[-1].wave.c,
            "L_lim_over_lambda_lin": br.loss.L / lam if br.loss else float("nan"),
        }
    elif task == "bloch":
        start = start_from_simulation(scene, lam, 64, periods=20)
        w = continue_branch(scene, start, 4 * lam, Options(points_per_lambda=64)).points[-1].wave
        for k in (2, 3, 6):
            sp = bloch_space(w.disc, k, 1)
            form = _times(lambda sp=sp: moving_frame_jacobian(w.disc, w.coeffs, w.c, sp))
            spec = _times(lambda k=k: bloch_spectrum(w, k, method="dense"))
            out[f"bloch_k{k}"] = {
                "form_first_s": form[0],
                "form_s": form[1],
                "spectrum_first_s": spec[0],
                "spectrum_s": spec[1],
                "growth_per_s": bloch_spectrum(w, k, method="dense").leading_long.real,
            }
    return out


def _times(f) -> tuple[float, float]:
    """The first call's time and the median of three more."""
    t = []
    for _ in range(4):
        t0 = time.perf_counter()
        f()
        t.append(time.perf_counter() - t0)
    return t[0], statistics.median(t[1:])


def run(tree: Path, task: str, cache: bool) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS="1")
    if not cache:
        env["ACTIVE_TUBE_XLA_CACHE"] = "off"
    r = subprocess.run(
        [sys.executable, __file__, "--child", task],
        env=env,
        capture_output=True,
        text=True,
        cwd=tree,
    )
    if r.returncode:
        raise SystemExit(f"{tree} {task}: {r.stderr.strip().splitlines()[-1]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--before", default="4639261", help="the commit to compare with (4639261)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--cold", action="store_true", help="also with the compilation cache off")
    p.add_argument("--tasks", default="newton,continuation,long,bloch")
    p.add_argument("--child", help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.child:
        print(json.dumps(child(a.child)))
        return
    with tempfile.TemporaryDirectory() as tmp:
        before = Path(tmp)
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", a.before], capture_output=True, check=True
        ).stdout
        subprocess.run(["tar", "-x", "-C", str(before)], input=archive, check=True)
        trees = {"before": before, "after": ROOT}
        print(f"before = {a.before}, after = {ROOT}; load average {os.getloadavg()}")
        results: dict = {}
        for cache in (True, False) if a.cold else (True,):
            for task in a.tasks.split(","):
                if cache:
                    for tree in trees.values():
                        run(tree, task, cache)  # fills the compilation cache: not timed
                for _ in range(a.repeat):
                    for name, tree in trees.items():  # alternate: the same load for both
                        for key, val in run(tree, task, cache).items():
                            results.setdefault((name, "warm" if cache else "cold", key), []).append(
                                val
                            )
        print(f"load average {os.getloadavg()}; medians of {a.repeat} processes")
        for (name, cache, key), vals in sorted(results.items()):
            med = {k: statistics.median(v[k] for v in vals) for k in vals[0]}
            text = "  ".join(f"{k} {v:.4g}" for k, v in med.items())
            print(f"{name:6s} {cache}  {key:14s} {text}")


if __name__ == "__main__":
    main()
