r"""Fig 3 of Julien & Alim (PNAS 2018): the wave patterns of a periodic tube at L = 2 λ_lin.

What it shows
    Top rows: kymographs of the radius a(z, t) and the flux Q(z, t) over the
    last ten periods of one example run of each pattern class found
    (:func:`simulate.runs.analysis.classify_pattern`; the first seed of each class).
    Bottom row: (left) the probability of each class over the ensemble, with
    Wilson 95 % intervals and the paper's "almost 50 %" antisymmetric and 12 %
    single wave; (middle) the Fig S2-style scatter of wave size against the
    period-averaged net flux (its modulus, as a mean speed Q/(π a*²)) over the
    last ten periods, coloured by class; (right) when each run's class settled:
    the class of sliding windows of ten periods (one period apart) along the
    run, and the end of the first window from which every later window has the
    run's final class.

    Each run: scene ``fig3`` (the paper's parameters, noise 0.01 on the first
    32 modes) with finite differences (``numerics.method = "fd"``, 128 points),
    200 linear periods by default (``--periods``).  The JSON also holds the
    classifier's sensitivity to its two thresholds and the net flow by class.

Command
    ``python figures/fig3_patterns.py [--seeds 300] [--periods 200]`` runs the
    ensemble into ``runs/fig3_200p`` (:mod:`simulate.runs.ensemble`: resumable,
    batched 32 runs at a time, one ``.npz`` per run and an ``index.json``) and
    draws ``fig3_patterns.png``/``.pdf`` and ``fig3_patterns.json`` beside this
    script (``-o PATH`` elsewhere).  ``--data DIR`` plots an existing ensemble
    directory without running anything; ``--plot-only`` redraws from
    ``--runs DIR``.  ``--quick`` (4 seeds, 15 periods, 32 points) checks the
    plumbing for the tests.

Runtime
    300 seeds of 200 periods: 117 s wall on the two quiet cores (the
    ensemble alone, 2026-12-13, load 1.1; 640 s at ``nice 10`` beside other
    jobs at load 8-10, before the flux of the saved frames was batched).
    Plotting with the settling analysis of 300 runs: 34 s.
    ``--quick``: about 10 s.
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from figure_cli import data_path, figure_parser, require_data, write_data  # noqa: E402  (beside this script)

#: The paper's probabilities (main text: "almost 50 %" antisymmetric, 12 % single wave).
PAPER = {"two-antisymmetric": 0.5, "one-wave": 0.12}

#: Window (periods) of the classification, as the paper's wave size.
WINDOW = 10


def overrides(periods: int, quick: bool) -> list[str]:
    """The overrides of scene ``fig3`` for the ensemble."""
    out = ['numerics.method="fd"', f"run.periods={periods}"]
    if quick:
        out += ["numerics.n=32", "initial.noise_modes=8"]
    return out


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval (95 % by default) for ``k`` successes in ``n`` trials."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def settling(eps: np.ndarray, t: np.ndarray, period: float) -> dict:
    """Classes of sliding ten-period windows one period apart, and when the class settled.

    Returns ``classes`` (one per window), ``window_end_periods`` and
    ``settled_periods``: the end of the first window from which every window
    has the final class; ``changes``: how often the class changed.
    """
    from simulate import classify_pattern

    dt = t[1] - t[0]
    per = int(round(period / dt))
    w = WINDOW * per + 1
    ends = list(range(w, len(t) + 1, per))
    if not ends or ends[-1] != len(t):
        ends.append(len(t))
    classes = [classify_pattern(eps[e - w : e]) for e in ends]
    end_periods = [float(t[e - 1] / period) for e in ends]
    last = len(classes) - 1
    while last > 0 and classes[last - 1] == classes[-1]:
        last -= 1
    changes = sum(a != b for a, b in zip(classes, classes[1:], strict=False))
    return {
        "classes": classes,
        "window_end_periods": end_periods,
        "settled_periods": end_periods[last],
        "changes": changes,
    }


def collect(runs: Path) -> dict:
    """Read the index and the runs of ``runs``: summaries, settling, class counts."""
    from simulate import PATTERNS, Runs
    from simulate.runs.analysis import pattern_features  # the classifier's inputs, as data

    index = require_data(runs / "index.json")
    scene = Runs(runs, index).scene
    period, area = scene.period_s, math.pi * scene.parameters.a**2
    out_runs, failed = [], []
    for e in index["runs"]:
        s = e.get("summary")
        if e["status"] != "ok" or not s:
            failed.append({"run": e["run"], "message": e.get("message", "")})
            continue
        with np.load(runs / e["file"]) as z:
            eps, t = z["eps"], z["t"]
        st = settling(eps, t, period)
        last = t >= t[-1] - WINDOW * period - 1e-9 * period
        features = pattern_features(eps[last])
        out_runs.append(
            {
                "run": e["run"],
                "file": e["file"],
                "seed": e["seed"],
                "pattern": s["pattern"],
                "wave_size_over_lambda_lin": s["wave_size_over_lambda_lin"],
                "net_flow_m3_per_s": s["net_flow_m3_per_s"],
                "net_speed_um_per_s": 1e6 * s["net_flow_m3_per_s"] / area,
                "osc_speed_um_per_s": 1e6 * s["osc_flow_m3_per_s"] / area,
                "max_abs_eps": s["max_abs_eps"],
                "period_s": s["period_s"],
                "wall_s": e.get("wall_s"),
                "settled_periods": st["settled_periods"],
                "class_changes": st["changes"],
                "class_at_50_periods": _class_at(st, 50.0),
                "class_at_60_periods": _class_at(st, 60.0),
                "features": features,
            }
        )
    n = len(out_runs)
    probabilities = {}
    for name in PATTERNS:
        k = sum(r["pattern"] == name for r in out_runs)
        lo, hi = wilson(k, n)
        probabilities[name] = {"count": k, "p": k / n if n else None, "wilson95": [lo, hi]}
    t_end = scene.run.t_end_s / period
    settled = np.array([r["settled_periods"] for r in out_runs])
    report = {
        "runs": n,
        "t_end_periods": t_end,
        "quantiles_periods": {
            q: float(np.quantile(settled, float(q))) for q in ("0.5", "0.75", "0.9")
        }
        if n
        else {},
        "settled_by": {
            str(p): int(np.sum(settled <= p)) for p in (20, 30, 40, 50, 60, 80) if p <= t_end
        },
        "changed_after_50": int(np.sum(settled > 50)),
    }
    for at in (50, 60):
        same = [r[f"class_at_{at}_periods"] == r["pattern"] for r in out_runs]
        if at < t_end and all(r[f"class_at_{at}_periods"] is not None for r in out_runs):
            report[f"class_at_{at}_differs_from_final"] = int(n - sum(same))
    return {
        "classifier": sensitivity(out_runs),
        "runs_dir": str(runs),
        "source": index["source"],
        "overrides": index["overrides"],
        "period_s": period,
        "length_m": scene.tube.length_m,
        "lambda_lin_m": scene.lambda_lin_m,
        "numerics": {"method": scene.numerics.method, "n": scene.numerics.n},
        "probabilities": probabilities,
        "settling": report,
        "failed": failed,
        "runs": out_runs,
    }


def sensitivity(runs: list[dict]) -> dict:
    """What the classifier's thresholds change: class counts on a grid of them,
    and how the classes sit against the net flow (the paper's Fig S2 reads the
    classes from wave size and period-averaged flow)."""
    from simulate.runs.analysis import ASYMMETRY, DIRECTIONALITY, PATTERNS, classify_features

    grid = []
    for d in (0.4, 0.5, 0.6, 0.7, 0.8):
        for asym in (0.02, 0.05, 0.1):
            names = [
                classify_features(r["features"], directionality=d, asymmetry=asym) for r in runs
            ]
            grid.append(
                {"directionality": d, "asymmetry": asym} | {p: names.count(p) for p in PATTERNS}
            )
    flow = {}
    for name in PATTERNS:
        ratio = [
            abs(r["net_speed_um_per_s"]) / r["osc_speed_um_per_s"]
            for r in runs
            if r["pattern"] == name and r["osc_speed_um_per_s"]
        ]
        if ratio:
            flow[name] = {
                "runs": len(ratio),
                "net_over_osc_median": float(np.median(ratio)),
                "net_over_osc_range": [float(min(ratio)), float(max(ratio))],
            }
    d_values = [abs(r["features"]["directionality"]) for r in runs if r["features"]["mode"] == 2]
    near = sum(abs(d - DIRECTIONALITY) < 0.1 for d in d_values)
    return {
        "thresholds": {"directionality": DIRECTIONALITY, "asymmetry": ASYMMETRY},
        "grid": grid,
        "net_over_osc_by_class": flow,
        "mode2_runs_within_0.1_of_the_directionality_threshold": int(near),
    }


def _class_at(st: dict, periods: float) -> str | None:
    """The class of the window ending at ``periods`` (None if the run is shorter)."""
    ends = np.array(st["window_end_periods"])
    i = np.flatnonzero(np.abs(ends - periods) < 0.5)
    return st["classes"][int(i[0])] if i.size else None


def plot(data: dict, runs: Path, out: Path) -> list[Path]:
    """Kymographs of one run per class found, the probabilities, the scatter, the settling."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from simulate import PATTERNS

    found = [p for p in PATTERNS if data["probabilities"][p]["count"]]
    colours = {p: f"C{i}" for i, p in enumerate(PATTERNS)}
    ncol = max(len(found), 3)
    fig = plt.figure(figsize=(3 * ncol, 10), constrained_layout=True)
    grid = fig.add_gridspec(3, ncol)
    period, lam = data["period_s"], data["lambda_lin_m"]
    for j, name in enumerate(found):
        example = next(r for r in data["runs"] if r["pattern"] == name)
        with np.load(runs / example["file"]) as z:
            t, eps, Q = z["t"], z["eps"], z["Q"]
        keep = t >= t[-1] - WINDOW * period
        tt = (t[keep] - t[keep][0]) / period
        extent = (0, data["length_m"] / lam, tt[0], tt[-1])
        prob = data["probabilities"][name]
        lo, hi = prob["wilson95"]
        ax = fig.add_subplot(grid[0, j])
        im = ax.imshow(eps[keep], aspect="auto", origin="lower", extent=extent, cmap="RdBu_r")
        fig.colorbar(im, ax=ax, label="ε = a/a* − 1", shrink=0.8)
        ax.set_title(
            f"{name}: {100 * prob['p']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]\n"
            f"(seed {example['seed']})",
            fontsize=9,
        )
        ax.set_ylabel("t / T (last 10 periods)")
        ax = fig.add_subplot(grid[1, j])
        qmax = np.abs(Q[keep]).max() * 1e12 or 1.0
        im = ax.imshow(
            Q[keep] * 1e12, aspect="auto", origin="lower", extent=extent, cmap="PuOr",
            vmin=-qmax, vmax=qmax,
        )  # fmt: skip
        fig.colorbar(im, ax=ax, label="Q [10⁻¹² m³/s]", shrink=0.8)
        ax.set_xlabel("z / λ_lin")
        ax.set_ylabel("t / T")

    ax = fig.add_subplot(grid[2, 0])
    names = list(PATTERNS)
    p = np.array([data["probabilities"][k]["p"] or 0 for k in names])
    ci = np.array([data["probabilities"][k]["wilson95"] for k in names])
    # clipped at 0: for a count of 0 the Wilson bound is 0 only up to round-off
    yerr = np.maximum([p - ci[:, 0], ci[:, 1] - p], 0.0)
    ax.bar(range(len(names)), p, color=[colours[k] for k in names], yerr=yerr)
    for i, k in enumerate(names):
        if k in PAPER:
            ax.plot([i - 0.4, i + 0.4], [PAPER[k]] * 2, "k--", lw=1.2)
    ax.plot([], [], "k--", label="paper")
    short = {"one-wave": "1", "two-waves": "2", "three-waves": "3", "two-antisymmetric": "2 anti"}
    short |= {"two-asymmetric": "2 asym", "other": "other"}
    ax.set_xticks(range(len(names)), [short.get(k, k) for k in names], fontsize=8, rotation=35)
    ax.set_ylabel("probability (Wilson 95 %)")
    ax.set_title(f"{data['settling']['runs']} runs", fontsize=9)
    ax.legend(fontsize=8)

    ax = fig.add_subplot(grid[2, 1])
    rng = np.random.default_rng(0)
    for k in found:
        rs = [r for r in data["runs"] if r["pattern"] == k]
        x = [abs(r["net_speed_um_per_s"]) for r in rs]
        y = np.array([r["wave_size_over_lambda_lin"] for r in rs])
        ax.plot(x, y + 0.03 * rng.standard_normal(len(y)), "o", ms=4, color=colours[k], label=k)
    ax.set_xlabel("|net flux| / (π a*²) [µm/s]\n(period-averaged)", fontsize=9)
    ax.set_ylabel("wave size λ / λ_lin (jittered)")
    ax.set_title("Fig S2: wave size against net flux", fontsize=9)
    ax.legend(fontsize=7)

    ax = fig.add_subplot(grid[2, 2])
    settled = [r["settled_periods"] for r in data["runs"]]
    t_end = data["settling"]["t_end_periods"]
    ax.hist(settled, bins=np.arange(WINDOW, t_end + 5, 5), color="0.5")
    ax.axvline(50, color="C3", ls=":", label="paper: within 50 periods")
    ax.set_xlabel("class settled at [periods] (10-period windows)")
    ax.set_ylabel("runs")
    ax.set_title(
        f"{data['settling']['changed_after_50']} of {len(settled)} changed class after 50 periods",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    nu = data["numerics"]
    fig.suptitle(
        f"Fig 3: periodic tube, L = {data['length_m'] / lam:.2g} λ_lin, noise 0.01, "
        f"{t_end:.0f} periods, {nu['method']} n = {nu['n']}",
        fontsize=11,
    )
    from stability.figure_io import save_png_and_pdf

    return save_png_and_pdf(fig, out.with_suffix(".png"), dpi=120)


def main(argv: list[str] | None = None) -> int:
    """Run the ensemble (unless ``--plot-only`` or ``--data``), write the JSON, draw."""
    parser = figure_parser(
        __doc__,
        HERE / "fig3_patterns.png",
        quick="4 seeds, 15 periods, 32 points",
        plot_only="redraw from --runs DIR",
        runs="run directory (runs/fig3_<periods>p)",
        workers=True,
    )
    parser.add_argument("--seeds", type=int, default=None, help="runs (300; quick: 4)")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--periods", type=int, default=None, help="periods per run (200)")
    parser.add_argument("--data", type=Path, default=None, help="plot this ensemble directory")
    args = parser.parse_args(argv)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    seeds = args.seeds or (4 if args.quick else 300)
    periods = args.periods or (15 if args.quick else 200)
    default_runs = "fig3_quick" if args.quick else f"fig3_{periods}p"
    runs = args.data or args.runs or ROOT / "runs" / default_runs
    wall = None
    if args.data is None and not args.plot_only:
        from simulate import ensemble

        start = time.perf_counter()
        ensemble(
            "fig3",
            range(args.first_seed, args.first_seed + seeds),
            runs,
            overrides=overrides(periods, args.quick),
            workers=args.workers,
            progress=not args.quiet,
        )
        wall = time.perf_counter() - start
    from simulate import machine

    data = {
        "figure": "Fig 3: patterns of a periodic tube at L = 2 lambda_lin",
        "paper": PAPER,
        "wall_s": wall,
        "machine": machine(),
    } | collect(runs)
    path = write_data(data_path(args.output), data)
    paths = plot(data, runs, args.output)
    for name, v in data["probabilities"].items():
        lo, hi = v["wilson95"]
        pct = 100 * (v["p"] or 0)
        print(f"{name:18s} {v['count']:4d}  {pct:5.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]")
    print(f"settling: {data['settling']}")
    cl = data["classifier"]
    ratios = {k: round(v["net_over_osc_median"], 3) for k, v in cl["net_over_osc_by_class"].items()}
    near = cl["mode2_runs_within_0.1_of_the_directionality_threshold"]
    print(f"classifier: {near} mode-2 runs within 0.1 of the directionality threshold")
    print(f"median |net flow| / oscillating flow by class: {ratios}")
    print(f"wrote {', '.join(map(str, paths))} and {path}; simulations {wall} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
