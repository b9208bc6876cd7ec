r"""How the cost of one period grows with n and with the tube length (issue 5 §4).

What it shows
    The cost of one linear period, split into its two factors: right-hand-side
    (RHS) calls per period (accepted steps x stages + rejected ones) and the
    wall time of one RHS call, against

    * the number of points n at fixed physics (the Fig 3 tube, periodic,
      L = 2 λ_lin), for the spectral and finite-volume solvers, with the default
      regularisation (``cutoff``: the short-wave band is removed) and without it
      (``resolve``);
    * the tube length L = 1 to 16 λ_lin at the Fig 3 resolution, 64 points per
      λ_lin (n = 64 L / λ_lin), ``cutoff``;
    * without the cut-off, the implicit stepper ``kvaerno5`` beside dopri5
      (:mod:`simulate.engine.implicit`: a dense 2n x 2n Jacobian by autodiff and
      its LU per step), n = 32 to 1024 (finite volumes) and 256 (spectral), in
      the first pass only; ``implicit_gain`` in the JSON is its steps and wall
      time per period over dopri5's at each n.

    Each point is run at two tolerances, ``rtol`` = 1e-4 and 1e-6 (``atol`` =
    1e-3 ``rtol``).  Where the step is set by accuracy, dopri5 takes about
    100^(1/5) = 2.5 times more steps at the tighter one; where it is set by
    stability, the controller's step is the same at both (the ratio is near 1):
    the point is marked "stability-limited" when the ratio is below 1.3.

    Runs: 2 periods from noise of standard deviation 0.03 (about the saturated
    amplitude, so the step sizes are those of a saturated pattern; a check
    against 60 periods of the Fig 3 scene is in ``docs/work_precision.md``),
    6 noise modes per λ_lin (n = 32 holds 12), seed 0, one save at the end.  Median of
    ``--repeat`` (3) runs of :func:`simulate.runs.runner.run`, the repeats as whole
    passes over all points, each run's wall time without its compilation; the
    machine's load before and after each run is in its record.  Exponents are fitted
    (least squares in log-log) over the last three points of each sweep, where
    the fixed per-call overhead (0.01 ms finite volumes, 0.06 ms spectral: the
    compiled loop's kernels) matters least; with the cut-off n goes to 65536 to
    reach the arithmetic's own scaling.

Command
    ``python figures/cost_scaling.py`` writes ``cost_scaling.json`` and
    ``cost_scaling.png``/``.pdf`` beside this script and prints the fitted
    exponents; ``--plot-only`` redraws from the JSON; ``--quick`` (small n,
    1 repeat) checks the plumbing for the tests; ``--resolve-only`` runs the
    sweeps without the cut-off alone (with ``-o`` to keep the full run's files).

Runtime
    Full: ``total_wall_s`` in the JSON (3.5 min on the 2-core machine with
    its programs on disk, about 6 min compiling them); ``--quick``: about
    35 s from empty caches (compiling its nine programs is most of it), 5 s
    with the programs on disk.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from figure_cli import data_path, figure_parser, positive_int, require_data, write_data  # noqa: E402

RTOLS = (1e-4, 1e-6)
#: steps(rtol 1e-6) / steps(rtol 1e-4) below this: the step is set by stability
STABILITY_RATIO = 1.3


def protocol(quick: bool) -> dict:
    """The sweeps; ``quick`` for the tests."""
    if quick:
        return {
            "repeat": 1,
            "periods": 1,
            "n": {
                # two grids per sweep (n = 32 was a third: two more programs to
                # compile, 7 of the quick run's ~55 s, and below 32 points per λ_lin)
                ("spectral", "cutoff", "dopri5"): [64, 128],
                ("fd", "cutoff", "dopri5"): [64, 128],
                ("fd", "resolve", "dopri5"): [128, 512],
                ("fd", "resolve", "kvaerno5"): [64],
            },
            "lengths": {"spectral": [1, 2], "fd": [1, 2]},
            "fit_points": 2,
        }
    return {
        "repeat": 3,
        "periods": 2,
        "n": {
            ("spectral", "cutoff", "dopri5"): [2**k for k in range(5, 17)],
            ("fd", "cutoff", "dopri5"): [2**k for k in range(5, 17)],
            ("spectral", "resolve", "dopri5"): [32, 64, 128, 256, 512],
            ("fd", "resolve", "dopri5"): [32, 64, 128, 256, 512, 1024],
            # the implicit stepper: a dense 2n x 2n Jacobian and its LU per step
            ("spectral", "resolve", "kvaerno5"): [32, 64, 128, 256],
            ("fd", "resolve", "kvaerno5"): [32, 64, 128, 256, 512, 1024],
        },
        # the implicit points run in the first pass only (n = 1024: minutes per run)
        "implicit_repeat": 1,
        "lengths": {"spectral": [1, 2, 4, 8, 16], "fd": [1, 2, 4, 8, 16]},
        "fit_points": 3,
    }


def _scene(method: str, reg: str, n: int, length: float, rtol: float, stepper: str, proto: dict):
    """The Fig 3 tube of ``length`` λ_lin on ``n`` points, ``proto['periods']`` periods."""
    from simulate import load_scene

    t_end = proto["periods"] * load_scene("fig3").period_s
    return load_scene(
        "fig3",
        [
            f'numerics.method="{method}"',
            f'numerics.regularisation="{reg}"',
            f'numerics.stepper="{stepper}"',
            f"numerics.n={n}",
            f"numerics.rtol={rtol!r}",
            f"numerics.atol={1e-3 * rtol!r}",
            f"tube.length={length!r}",
            "initial.noise=0.03",
            f"initial.noise_modes={max(1, round(6 * length))}",
            "initial.seed=0",
            f"run.t_end_s={t_end!r}",
            f"run.save_every_s={t_end!r}",
        ],
    )


def _once(scene) -> tuple[float, dict, str]:
    import warnings

    import simulate

    start = time.perf_counter()
    with warnings.catch_warnings():  # a stopped run is recorded as failed, not warned about
        warnings.simplefilter("ignore", RuntimeWarning)
        result = simulate.run(scene)  # its summary, never read here, is not computed
    # without the compilation (the first pass's, or the disk cache's loading)
    wall = time.perf_counter() - start - result.work["compile_s"]
    status = "ok" if result.status == "ok" else f"failed: {result.message}"
    return wall, result.work, status


def _record(
    job: tuple, walls: list[float], work: dict, status: str, P: float, loads: tuple
) -> dict:
    sweep, method, reg, n, length, rtol, stepper = job
    wall = statistics.median(walls)
    return {
        "sweep": sweep,
        "method": method,
        "regularisation": reg,
        "stepper": stepper,
        "n": n,
        "length_over_lambda_lin": length,
        "rtol": rtol,
        "status": status,
        "wall_s": wall,
        "walls_s": walls,
        "steps": work["steps"],
        "rejected": work["rejected"],
        "nfev": work["nfev"],
        "wall_per_period_s": wall / P,
        "steps_per_period": work["steps"] / P,
        "rejected_per_period": work["rejected"] / P,
        "nfev_per_period": work["nfev"] / P,
        "wall_per_rhs_s": wall / work["nfev"],
        # the engine reports the stress solve's mean iterations per solve (counted
        # at the saved frames; 0 for the direct finite-volume solve)
        "solve_iterations": work.get("solve_iterations", 0.0),
        "load_start": loads[0],
        "load_end": loads[1],
    }


def simulate_all(proto: dict, progress: bool) -> dict:
    """Every point, the repeats as whole passes over all points: a change of the
    machine's load during the run then spreads over every point instead of
    biasing the ones that happened to run then."""
    from tqdm import tqdm

    from simulate import code_commit, machine

    jobs = [
        ("n", m, reg, n, 2.0, r, st)
        for (m, reg, st), ns in proto["n"].items()
        for n in ns
        for r in RTOLS
    ]
    jobs += [
        ("length", m, "cutoff", 64 * L, float(L), r, "dopri5")
        for m, Ls in proto["lengths"].items()
        for L in Ls
        for r in RTOLS
    ]
    start = time.perf_counter()
    data = {"machine_start": machine(), "simulate_commit": code_commit(), "records": []}
    data["protocol"] = {k: v for k, v in proto.items() if k != "n"} | {
        "n": {" ".join(key): ns for key, ns in proto["n"].items()},
        "rtols": RTOLS,
        "initial": "noise 0.03, 6 modes per lambda_lin, seed 0",
        "repeats": "whole passes over all points",
    }
    scenes = [_scene(*job[1:], proto) for job in jobs]
    walls: list[list[float]] = [[] for _ in jobs]
    works: list[tuple[dict, str]] = [({}, "")] * len(jobs)
    loads: list[tuple] = [()] * len(jobs)
    repeats = [
        min(proto["repeat"], proto.get("implicit_repeat", proto["repeat"]))
        if job[-1] != "dopri5"
        else proto["repeat"]
        for job in jobs
    ]
    bar = tqdm(total=sum(repeats), unit="run", disable=not progress)
    for p in range(proto["repeat"]):
        for i, sc in enumerate(scenes):
            if p >= repeats[i]:
                continue
            load = os.getloadavg()[0]
            wall, work, status = _once(sc)
            walls[i].append(wall)
            works[i] = (work, status)
            loads[i] = (load, os.getloadavg()[0])
            bar.update(1)
    bar.close()
    for job, w, (work, status), ld in zip(jobs, walls, works, loads, strict=True):
        data["records"].append(_record(job, w, work, status, proto["periods"], ld))
    data["total_wall_s"] = time.perf_counter() - start
    data["machine_end"] = machine()
    data["fits"] = fits(data)
    data["implicit_gain"] = implicit_gain(data)
    return data


def _series(
    data: dict, sweep: str, method: str, reg: str, rtol: float, stepper: str = "dopri5"
) -> list[dict]:
    rs = [
        r
        for r in data["records"]
        if r["sweep"] == sweep
        and r["method"] == method
        and r["regularisation"] == reg
        and r.get("stepper", "dopri5") == stepper
        and r["rtol"] == rtol
        and r["status"] == "ok"
    ]
    key = "n" if sweep == "n" else "length_over_lambda_lin"
    return sorted(rs, key=lambda r: r[key])


def _slope(x, y) -> float | None:
    if len(x) < 2:
        return None
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def fits(data: dict) -> list[dict]:
    """Fitted exponents of wall/period, RHS cost and RHS calls/period over the last
    ``fit_points`` points of each sweep (where the per-call overhead matters least)."""
    proto = data["protocol"]
    out = []
    for sweep, key in (("n", "n"), ("length", "length_over_lambda_lin")):
        combos = {
            (r["method"], r["regularisation"], r.get("stepper", "dopri5"))
            for r in data["records"]
            if r["sweep"] == sweep
        }
        for m, reg, st in sorted(combos):
            for rtol in RTOLS:
                rs = _series(data, sweep, m, reg, rtol, st)[-proto["fit_points"] :]
                x = [r[key] for r in rs]
                out.append(
                    {
                        "sweep": sweep,
                        "method": m,
                        "regularisation": reg,
                        "stepper": st,
                        "rtol": rtol,
                        "range": [min(x), max(x)] if x else None,
                        "wall_per_period": _slope(x, [r["wall_per_period_s"] for r in rs]),
                        "wall_per_rhs": _slope(x, [r["wall_per_rhs_s"] for r in rs]),
                        "nfev_per_period": _slope(x, [r["nfev_per_period"] for r in rs]),
                    }
                )
    return out


def stability_limited(data: dict) -> list[dict]:
    """Per point: steps at rtol 1e-6 over steps at 1e-4, and whether stability sets the step."""
    out = []
    for sweep in ("n", "length"):
        combos = {
            (r["method"], r["regularisation"], r.get("stepper", "dopri5"))
            for r in data["records"]
            if r["sweep"] == sweep
        }
        for m, reg, st in sorted(combos):
            loose = _series(data, sweep, m, reg, RTOLS[0], st)
            tight = {
                (r["n"], r["length_over_lambda_lin"]): r
                for r in _series(data, sweep, m, reg, RTOLS[1], st)
            }
            for r in loose:
                t = tight.get((r["n"], r["length_over_lambda_lin"]))
                if t is None:
                    continue
                ratio = t["steps"] / r["steps"]
                out.append(
                    {
                        "sweep": sweep,
                        "method": m,
                        "regularisation": reg,
                        "stepper": st,
                        "n": r["n"],
                        "length_over_lambda_lin": r["length_over_lambda_lin"],
                        "steps_per_period": [r["steps_per_period"], t["steps_per_period"]],
                        "rejected_per_period": [r["rejected_per_period"], t["rejected_per_period"]],
                        "ratio": ratio,
                        "stability_limited": ratio < STABILITY_RATIO,
                    }
                )
    return out


def implicit_gain(data: dict) -> list[dict]:
    """Per resolved point: kvaerno5's steps and wall time per period over dopri5's
    (below 1: the implicit stepper is cheaper), and the dense Jacobian's size."""
    out = []
    for m in ("spectral", "fd"):
        for rtol in RTOLS:
            explicit = {r["n"]: r for r in _series(data, "n", m, "resolve", rtol)}
            for r in _series(data, "n", m, "resolve", rtol, "kvaerno5"):
                e = explicit.get(r["n"])
                if e is None:
                    continue
                out.append(
                    {
                        "method": m,
                        "rtol": rtol,
                        "n": r["n"],
                        "steps_ratio": r["steps_per_period"] / e["steps_per_period"],
                        "wall_ratio": r["wall_per_period_s"] / e["wall_per_period_s"],
                        "jacobian_mb": 8 * (2 * r["n"]) ** 2 / 1e6,
                    }
                )
    return out


STYLE = {
    ("spectral", "cutoff", "dopri5"): ("C0", "-"),
    ("fd", "cutoff", "dopri5"): ("C1", "-"),
    ("spectral", "resolve", "dopri5"): ("C0", "--"),
    ("fd", "resolve", "dopri5"): ("C1", "--"),
    ("spectral", "resolve", "kvaerno5"): ("C2", ":"),
    ("fd", "resolve", "kvaerno5"): ("C3", ":"),
}


def plot(data: dict, out: Path) -> list[Path]:
    """Six panels: wall/period, RHS calls/period and wall/RHS against n and against L."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from stability.figure_io import save_png_and_pdf

    fig, axes = plt.subplots(2, 3, figsize=(16, 9), constrained_layout=True)
    quantities = (
        ("wall_per_period_s", "wall time per period [s]"),
        ("nfev_per_period", "RHS calls per period"),
        ("wall_per_rhs_s", "wall time per RHS call [s]"),
    )
    limited = {
        (s["sweep"], s["method"], s["regularisation"], s["stepper"], s["n"])
        for s in stability_limited(data)
        if s["stability_limited"]
    }
    for row, (sweep, key, xlabel) in enumerate(
        (
            ("n", "n", "n (L = 2 λ_lin)"),
            ("length", "length_over_lambda_lin", "L / λ_lin (64 points per λ_lin)"),
        )
    ):
        for col, (q, ylabel) in enumerate(quantities):
            ax = axes[row, col]
            for (m, reg, st), (colour, ls) in STYLE.items():
                for rtol, marker in zip(RTOLS, ("o", "s"), strict=True):
                    rs = _series(data, sweep, m, reg, rtol, st)
                    if not rs:
                        continue
                    x = [r[key] for r in rs]
                    ax.loglog(
                        x,
                        [r[q] for r in rs],
                        marker=marker,
                        ls=ls,
                        color=colour,
                        ms=4,
                        mfc="none" if rtol == RTOLS[0] else colour,
                        label=f"{m} {reg} {st}, rtol {rtol:g}",
                    )
                    if q == "nfev_per_period":
                        hit = [r for r in rs if (sweep, m, reg, st, r["n"]) in limited]
                        ax.plot([r[key] for r in hit], [r[q] for r in hit], "x", color="k", ms=9)
            ax.set_xscale("log", base=2)
            ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.grid(True, which="major", alpha=0.3)
            if row == 0 and col == 1:
                ax.plot(
                    [],
                    [],
                    "x",
                    color="k",
                    label="stability-limited (steps(1e-6)/steps(1e-4) < 1.3)",
                )
                ax.legend(fontsize=7)
    m = data.get("machine_start", {})
    fig.suptitle(
        f"Cost of one period ({data['protocol']['periods']} periods from noise 0.03, median of "
        f"{data['protocol']['repeat']}), "
        f"commit {data.get('simulate_commit', {}).get('commit')} of simulate/, {m.get('cpu')}, "
        f"load {m.get('loadavg')}",
        fontsize=10,
    )
    return save_png_and_pdf(fig, out.with_suffix(".png"), dpi=110)


def report(data: dict) -> str:
    """The fitted exponents and the stability-limited points, as text."""
    lines = [f"fitted exponents (d log y / d log x, last {data['protocol']['fit_points']} points):"]
    for f in data["fits"]:

        def fmt(v):
            return "  -  " if v is None else f"{v:5.2f}"

        lines.append(
            f"  {f['sweep']:6s} {f['method']:8s} {f['regularisation']:7s} "
            f"{f.get('stepper', 'dopri5'):8s} rtol {f['rtol']:g}: "
            f"wall/period {fmt(f['wall_per_period'])}  wall/RHS {fmt(f['wall_per_rhs'])}  "
            f"RHS/period {fmt(f['nfev_per_period'])}  over {f['range']}"
        )
    lines.append("wall per RHS call [ms] (spectral solve iterations per solve) at rtol 1e-6:")
    for sweep in ("n", "length"):
        for m, reg, st in STYLE:
            rs = _series(data, sweep, m, reg, RTOLS[1], st)
            if rs:
                cells = [
                    f"{r['n']}: {1e3 * r['wall_per_rhs_s']:.2f} ({r['solve_iterations']:.1f})"
                    for r in rs
                ]
                lines.append(f"  {sweep:6s} {m:8s} {reg:7s} {st:8s} " + ", ".join(cells))
    lines.append("steps per period at rtol 1e-4 | 1e-6 (rejected), ratio:")
    for s in stability_limited(data):
        x = s["n"] if s["sweep"] == "n" else f"L={s['length_over_lambda_lin']:g}"
        tag = "  stability-limited" if s["stability_limited"] else ""
        lines.append(
            f"  {s['method']:8s} {s['regularisation']:7s} {s['stepper']:8s} {x!s:>6}: "
            f"{s['steps_per_period'][0]:7.1f} ({s['rejected_per_period'][0]:.1f}) | "
            f"{s['steps_per_period'][1]:7.1f} ({s['rejected_per_period'][1]:.1f})  "
            f"{s['ratio']:.2f}{tag}"
        )
    lines.append("kvaerno5 / dopri5 without the cut-off (steps, wall per period; < 1: cheaper):")
    for g in implicit_gain(data):
        lines.append(
            f"  {g['method']:8s} rtol {g['rtol']:g} n {g['n']:5d}: steps {g['steps_ratio']:6.3f}"
            f"  wall {g['wall_ratio']:8.2f}  (Jacobian {g['jacobian_mb']:.1f} MB)"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Measure (unless ``--plot-only``), write the JSON, draw, print the exponents."""
    parser = figure_parser(__doc__, HERE / "cost_scaling.png", quick="small n, 1 repeat")
    parser.add_argument("--repeat", type=positive_int, default=None, help="runs per point (3)")
    parser.add_argument(
        "--resolve-only",
        action="store_true",
        help="only the sweeps without the cut-off (dopri5 and kvaerno5 against n)",
    )
    args = parser.parse_args(argv)
    path = data_path(args.output)
    if args.plot_only:
        data = require_data(path)
    else:
        proto = protocol(args.quick)
        if args.repeat:
            proto["repeat"] = args.repeat
        if args.resolve_only:
            proto["n"] = {k: v for k, v in proto["n"].items() if k[1] == "resolve"}
            proto["lengths"] = {}
        data = simulate_all(proto, not args.quiet)
        write_data(path, data)
    paths = plot(data, args.output)
    print(report(data))
    print(f"wrote {', '.join(map(str, paths))} and {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
