r"""Fig 5 of Julien & Alim (PNAS 2018): wave size under an imposed boundary flow.

What it shows
    (A) A phase map of the wave size λ/λ_lin (mean over seeds; the paper's
    definition, the dominant spatial frequency of the radius over the last ten
    periods, :mod:`simulate.runs.analysis`) over the imposed net flow J_net and
    oscillating flow amplitude J_osc.  (B) The same numbers as curves against
    J_osc, one per J_net.  (C) The time to a stable pattern against the wave
    size, one point per run.

    Each run: the shipped scene ``fig5_flow`` (tube of L = 3 λ_lin, boundary
    ``"flow"``: Q(0, t) = J_net + J_osc cos(ω t) imposed at z = 0 with inflowing
    fluid at the equilibrium concentration, radius and concentration held at
    z = L; ω the linear-theory angular frequency; finite differences on 128
    points; noise 0.01), 80 linear periods.  The flows are in the range of the
    spontaneous ones of periodic tubes (Fig 3: oscillating amplitude about
    2e-13 m^3/s, net up to about 1e-13 m^3/s for a single wave).

    Time to a stable pattern (our rule; the paper does not state one): the wave
    size of sliding windows of ten periods, one period apart, computed from the
    saved ε frames as the summary does; the pattern is stable from the end of
    the first window after which every window's wave size stays within
    :data:`STABLE_TOL` (10 %) of the last window's.  A run whose last two
    windows already differ counts as not settled (``settled_periods`` null).

Command
    ``python figures/fig5_imposed_flow.py [--workers 2] [--seeds 5]`` runs 9 J_net
    x 11 J_osc (:data:`J_NET`, :data:`J_OSC`) x :data:`SEEDS` seeds into
    ``runs/fig5`` (:mod:`simulate.runs.ensemble`: resumable, one ``.npz`` per
    run and an ``index.json`` with the varied values), then draws
    ``fig5_imposed_flow.png``/``.pdf`` and writes ``fig5_imposed_flow.json``
    (every run, the map with the seeds' spread, the settling, Spearman's rank
    correlations) beside this script (``-o PATH`` elsewhere).  ``--plot-only``
    redraws from the index; ``--quick`` (2 x 2 grid, 1 seed, 15 periods, 64
    points) checks the plumbing for the tests (into ``runs/fig5_quick`` unless
    ``--runs``).

Runtime
    Full: 495 runs of 80 periods, 151 s of simulation with ``--workers 2`` at
    ``nice 10`` on two cores shared with other jobs (load 1-3, 2026-12-16, JAX
    engine), ``wall_s`` in the JSON; ``docs/fig5.md``.  ``--quick``: about 11 s
    quiet (its test 8 s).  ``--plot-only`` (settling of 495 runs, every frame
    read): 2-3 min under load.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from figure_cli import data_path, figure_parser, read_data, require_data, write_data  # noqa: E402  (beside this script)

SCENE = "fig5_flow"

#: Window (periods) of the wave size, as the paper's.
WINDOW = 10

#: Windows within this relative distance of the last one's wave size count as settled.
STABLE_TOL = 0.10


#: The full grid (issue 14 §4: twice as fine in both axes as the first 5 x 6):
#: J_net from 0 to 2e-13 m^3/s in 9 steps of 0.25e-13, J_osc from 0 to 6e-13 in 11
#: of 0.6e-13 (from their decimal spelling, so each value is the float it reads as).
J_NET = [float(f"{x:g}e-13") for x in np.linspace(0.0, 2.0, 9)]
J_OSC = [float(f"{x:g}e-13") for x in np.linspace(0.0, 6.0, 11)]
#: Seeds per point of the full figure.
SEEDS = 5


def protocol(quick: bool, *, seeds: int | None = None) -> dict:
    """The grid of flows [m^3/s], seeds, periods and grid points of the full or quick
    figure; ``seeds`` (seeds 0 .. seeds-1) replaces the default."""
    if quick:
        proto = {"J_net": [0.0, 2e-13], "J_osc": [0.0, 6e-13], "seeds": 1, "periods": 15, "n": 64}
    else:
        proto = {"J_net": J_NET, "J_osc": J_OSC, "seeds": SEEDS, "periods": 80, "n": 128}
    proto["seeds"] = list(range(seeds or proto["seeds"]))
    return proto


def sweep(runs: Path, proto: dict, *, workers: int | None, progress: bool):
    """The grid, every (J_net, J_osc) and seed, run (or completed) into ``runs`` as a sweep."""
    from simulate import sweep as run_sweep

    overrides = (
        f"run.periods={proto['periods']}",
        f"numerics.n={proto['n']}",
        f"initial.noise_modes={proto['n'] // 4}",
    )
    vary = {"flow.J_net": list(proto["J_net"]), "flow.J_osc": list(proto["J_osc"])}
    return run_sweep(
        SCENE,
        vary,
        runs,
        seeds=proto["seeds"],
        overrides=overrides,
        workers=workers,
        progress=progress,
    )


def simulate(runs: Path, proto: dict, *, workers: int | None, progress: bool) -> float:
    """Run (or complete) the grid into ``runs``; the wall time [s]."""
    start = time.perf_counter()
    sweep(runs, proto, workers=workers, progress=progress)
    return time.perf_counter() - start


def settling(eps: np.ndarray, t: np.ndarray, period: float, L: float, lam: float) -> dict:
    """Wave size of sliding ten-period windows one period apart, and when it settled.

    ``eps`` the frames ``(n_t, N)`` at times ``t`` [s] of a tube of length ``L``
    [m] (not periodic), ``lam`` = λ_lin [m].  Returns ``sizes`` (λ/λ_lin of each
    window), ``window_end_periods`` and ``settled_periods``: the end of the first
    window from which every window is within :data:`STABLE_TOL` of the last
    one (``None`` if the last two windows already differ).
    """
    from simulate import wave_size

    n_ok = int(np.sum(np.all(np.isfinite(eps), axis=1)))
    eps, t = eps[:n_ok], t[:n_ok]
    dt = t[1] - t[0]
    per = int(round(period / dt))
    w = WINDOW * per + 1
    ends = list(range(w, len(t) + 1, per))
    if not ends or ends[-1] != len(t):
        ends.append(len(t))
    sizes = [wave_size(1 + eps[max(0, e - w) : e], L, False) / lam for e in ends]
    end_periods = [float(t[e - 1] / period) for e in ends]
    final = sizes[-1]
    ok = [abs(s / final - 1) <= STABLE_TOL for s in sizes]
    last = len(sizes) - 1
    while last > 0 and ok[last - 1]:
        last -= 1
    settled = end_periods[last] if len(sizes) < 2 or ok[-2] else None
    return {"sizes": sizes, "window_end_periods": end_periods, "settled_periods": settled}


def collect(runs: Path, proto: dict) -> dict:
    """Every run of the index (with its settling), the map of mean wave sizes and failures."""
    from simulate import Runs

    index = require_data(runs / "index.json")
    scene = Runs(runs, index).scene
    period, lam = scene.period_s, scene.lambda_lin_m
    points, failed = [], []
    for e in index["runs"]:
        s = e.get("summary") or {}
        if e["status"] != "ok" or s.get("wave_size_over_lambda_lin") is None:
            failed.append({"run": e["run"], "values": e["values"], "message": e.get("message", "")})
            continue
        with np.load(runs / e["file"]) as z:
            eps, t = z["eps"], z["t"]
        st = settling(eps, t, period, s["length_m"], lam)
        points.append(
            {
                "run": e["run"],
                "seed": e["seed"],
                "J_net_m3_per_s": e["values"]["flow.J_net"],
                "J_osc_m3_per_s": e["values"]["flow.J_osc"],
                "wave_size_over_lambda_lin": s["wave_size_over_lambda_lin"],
                "measured_net_flow_m3_per_s": s["net_flow_m3_per_s"],
                "measured_osc_flow_m3_per_s": s["osc_flow_m3_per_s"],
                "max_abs_eps": s["max_abs_eps"],
                "period_s": s["period_s"],
                "settled_periods": st["settled_periods"],
                "window_sizes": [round(x, 4) for x in st["sizes"]],
                "wall_s": e.get("wall_s"),
            }
        )
    grid = []
    for jn in proto["J_net"]:
        for jo in proto["J_osc"]:
            pts = [p for p in points if p["J_net_m3_per_s"] == jn and p["J_osc_m3_per_s"] == jo]
            sizes = [p["wave_size_over_lambda_lin"] for p in pts]
            settled = [p["settled_periods"] for p in pts if p["settled_periods"] is not None]
            grid.append(
                {
                    "J_net_m3_per_s": jn,
                    "J_osc_m3_per_s": jo,
                    "runs": len(pts),
                    "wave_size_mean": float(np.mean(sizes)) if sizes else None,
                    "wave_size_median": float(np.median(sizes)) if sizes else None,
                    # the spread over seeds (ddof 1: the seeds are a sample of starts)
                    "wave_size_std": float(np.std(sizes, ddof=1)) if len(sizes) > 1 else None,
                    "wave_size_min": float(np.min(sizes)) if sizes else None,
                    "wave_size_max": float(np.max(sizes)) if sizes else None,
                    "settled_periods_mean": float(np.mean(settled)) if settled else None,
                    "not_settled": len(pts) - len(settled),
                }
            )
    return {
        "scene": index["source"],
        "overrides": index["overrides"],
        "period_s": period,
        "lambda_lin_m": lam,
        "map": grid,
        "correlations": correlations(points),
        "failed": failed,
        "runs": points,
    }


def correlations(points: list[dict]) -> dict:
    """Spearman's rank correlations over the runs (coefficient, two-sided p): the wave
    size against J_osc and against J_net, and the settling time against the wave
    size (over the settled runs); with the median settling of the small (< 1.1
    λ_lin), middle and large (>= 1.6 λ_lin) waves."""
    from scipy.stats import spearmanr

    def rho(x, y) -> dict:
        if len(x) < 3 or len(set(x)) < 2 or len(set(y)) < 2:
            return {"rho": None, "p": None, "runs": len(x)}
        r = spearmanr(x, y)
        return {"rho": float(r.statistic), "p": float(r.pvalue), "runs": len(x)}

    size = [p["wave_size_over_lambda_lin"] for p in points]
    settled = [p for p in points if p["settled_periods"] is not None]
    bands = {"below_1.1": (0.0, 1.1), "1.1_to_1.6": (1.1, 1.6), "from_1.6": (1.6, np.inf)}
    median = {}
    for name, (lo, hi) in bands.items():
        t = [p["settled_periods"] for p in settled if lo <= p["wave_size_over_lambda_lin"] < hi]
        median[name] = {"runs": len(t), "median_periods": float(np.median(t)) if t else None}
    return {
        "wave_size_vs_J_osc": rho([p["J_osc_m3_per_s"] for p in points], size),
        "wave_size_vs_J_net": rho([p["J_net_m3_per_s"] for p in points], size),
        "settling_vs_wave_size": rho(
            [p["wave_size_over_lambda_lin"] for p in settled],
            [p["settled_periods"] for p in settled],
        ),
        "settling_median_by_wave_size": median,
    }


def size_table(data: dict) -> np.ndarray:
    """Mean wave size, shape (len(J_net), len(J_osc)); NaN where no run succeeded."""
    p = data["protocol"]
    table = np.full((len(p["J_net"]), len(p["J_osc"])), np.nan)
    for cell in data["map"]:
        i = p["J_net"].index(cell["J_net_m3_per_s"])
        j = p["J_osc"].index(cell["J_osc_m3_per_s"])
        if cell["wave_size_mean"] is not None:
            table[i, j] = cell["wave_size_mean"]
    return table


def plot(data: dict, out: Path) -> list[Path]:
    """Phase map, curves against J_osc and settling against wave size; the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = data["protocol"]
    jn = np.array(p["J_net"]) * 1e13
    jo = np.array(p["J_osc"]) * 1e13
    table = size_table(data)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4), constrained_layout=True)

    ax = axes[0]

    def edges(x):
        if len(x) < 2:
            return np.array([x[0] - 0.5, x[0] + 0.5])
        mid = (x[1:] + x[:-1]) / 2
        return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])

    mesh = ax.pcolormesh(edges(jo), edges(jn), table, cmap="viridis", shading="flat")
    for i in range(len(jn)):
        for j in range(len(jo)):
            if np.isfinite(table[i, j]):
                ax.text(
                    jo[j],
                    jn[i],
                    f"{table[i, j]:.2f}",
                    ha="center",
                    va="center",
                    fontsize=8 if table.size <= 30 else 5.5,
                    color="w" if table[i, j] < np.nanmean(table) else "k",
                )
    fig.colorbar(mesh, ax=ax, label="wave size λ / λ_lin (mean over seeds)")
    ax.set_xlabel("J_osc [1e-13 m³/s]")
    ax.set_ylabel("J_net [1e-13 m³/s]")
    ax.set_title("A  wave size over the imposed flow", fontsize=10)

    ax = axes[1]
    for i, v in enumerate(jn):
        ax.plot(
            jo,
            table[i],
            "o-",
            ms=4,
            color=plt.cm.plasma(i / max(1, len(jn) - 1)),
            label=f"J_net = {v:g}e-13",
        )
    for r in data["runs"]:
        ax.plot(
            r["J_osc_m3_per_s"] * 1e13,
            r["wave_size_over_lambda_lin"],
            ".",
            color="0.6",
            ms=3,
            zorder=0,
        )
    ax.axhline(1.0, color="k", ls=":", lw=1, label="λ_lin")
    ax.set_xlabel("J_osc [1e-13 m³/s]")
    ax.set_ylabel("wave size λ / λ_lin")
    ax.set_title("B  wave size against J_osc (grey: single runs)", fontsize=10)
    ax.legend(fontsize=7)

    ax = axes[2]
    runs = [r for r in data["runs"] if r["settled_periods"] is not None]
    if runs:
        sc = ax.scatter(
            [r["wave_size_over_lambda_lin"] for r in runs],
            [r["settled_periods"] for r in runs],
            c=[r["J_osc_m3_per_s"] * 1e13 for r in runs],
            cmap="viridis",
            s=18,
        )
        fig.colorbar(sc, ax=ax, label="J_osc [1e-13 m³/s]")
    nots = [r for r in data["runs"] if r["settled_periods"] is None]
    if nots:
        ax.plot(
            [r["wave_size_over_lambda_lin"] for r in nots],
            [p["periods"]] * len(nots),
            "x",
            color="C3",
            label="not settled",
        )
        ax.legend(fontsize=7)
    ax.set_xlabel("wave size λ / λ_lin")
    ax.set_ylabel("time to a stable pattern [periods]")
    ax.set_title(
        f"C  settling: windowed wave size within {STABLE_TOL:.0%} of the last", fontsize=10
    )
    fig.suptitle(
        f"Fig 5: imposed flow Q(0,t) = J_net + J_osc cos(ωt), L = 3 λ_lin, {len(p['seeds'])} "
        f"seed(s), {p['periods']} periods, fd n = {p['n']}",
        fontsize=10,
    )
    from stability.figure_io import save_png_and_pdf

    return save_png_and_pdf(fig, out.with_suffix(".png"), dpi=150)


def main(argv: list[str] | None = None) -> int:
    """Run the grid (unless ``--plot-only``), write the JSON, draw the figure."""
    parser = figure_parser(
        __doc__,
        HERE / "fig5_imposed_flow.png",
        quick="2 x 2 grid, 1 seed, 15 periods",
        plot_only="redraw from the run index",
        runs="run directory (runs/fig5, quick: runs/fig5_quick)",
        workers=True,
        seeds=f"seeds per point ({SEEDS}; quick: 1)",
    )
    args = parser.parse_args(argv)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    proto = protocol(args.quick, seeds=args.seeds)
    runs = args.runs or ROOT / "runs" / ("fig5_quick" if args.quick else "fig5")
    wall = None
    if not args.plot_only:
        wall = simulate(runs, proto, workers=args.workers, progress=not args.quiet)
    path = data_path(args.output)
    previous = read_data(path)
    from simulate import machine

    data = {
        "figure": "Fig 5: wave size over an imposed flow (J_net, J_osc)",
        "protocol": proto
        | {
            "length_over_lambda_lin": 3.0,
            "noise": 0.01,
            "method": "fd",
            "omega": "linear",
            "window_periods": WINDOW,
            "stable_tolerance": STABLE_TOL,
        },
        "stable_rule": (
            "wave size of sliding 10-period windows, one period apart, from the saved eps "
            "frames; settled at the end of the first window after which every window is "
            f"within {STABLE_TOL:.0%} of the last window's; null if the last two differ"
        ),
        "runs_dir": str(runs),
        "wall_s": wall if wall is not None else previous.get("wall_s"),
        "machine": machine(),
        **collect(runs, proto),
    }
    write_data(path, data)
    paths = plot(data, args.output)
    table = size_table(data)
    print("wave size / lambda_lin, rows J_net, columns J_osc", proto["J_osc"])
    for jn, row in zip(proto["J_net"], table, strict=True):
        print(f"  J_net={jn:.3g}: " + " ".join(f"{v:5.2f}" for v in row))
    for name, c in data["correlations"].items():
        print(f"{name}: {c}")
    print(f"failed: {len(data['failed'])}")
    print(f"wrote {', '.join(map(str, paths))} and {path}; simulations {wall} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
