r"""Do contraction waves scale with a network's size?  Random Physarum-like networks.

What it shows
    The size of the dominant contraction pattern on random Physarum-like
    networks (the shipped scene ``physarum``: the seeded ``random`` generator,
    junctions of degree 3, log-normal radii of spread 0.25, 64 cells per
    λ_lin, noise 0.01) of growing size, against (left) the network's diameter,
    its largest shortest-path distance, and (right) its total tube length, beside
    the tube's curve (Fig 2: wave size against tube length, periodic and sealed
    ends, 20 seeds per length, ``fig2_wave_size.json``).  The pattern size is
    :func:`simulate.runs.network_analysis.network_wave_size` over the last ten
    of 200 linear periods (the power spectrum of the strain over shortest-path
    distances; on a ring it is the tube's wave size, on a sealed path a
    half-cosine reads its wavelength 2L): each point one network, the line the
    median per size.

    Sizes: the square the points are thrown in has side ``size`` (λ_lin), with
    the shipped scene's density of points (30 in 4 x 4 λ_lin²), so that mesh
    spacing and tube lengths stay those of the shipped network while the
    network grows; each network is its own ``network.seed`` (noise seed 0).

Command
    ``python figures/network_scaling.py [--networks 20] [--sizes 1.5,2,3,4,6,8,11]
    [--workers W | --scheduler ADDRESS]``
    runs one sweep per size into ``runs/network_scaling/size-<s>``
    (:func:`simulate.sweep`: resumable, ``--store summary``, so only the index
    is kept), writes ``network_scaling.json`` (every network's wave size,
    diameter, total length, edges, nodes, cycles and the statistics per size)
    and draws ``network_scaling.png``/``.pdf`` beside this script.
    ``--radius-spread 0`` runs networks of equal radii instead (into
    ``runs/network_scaling_spread0``; give ``-o`` another name).  Rerunning the
    command resumes the sweeps and recollects (``runs_wall_s`` per size, the
    runs' own wall times from the index, survives resuming).
    ``--plot-only`` redraws from the JSON.  ``--quick`` (sizes 1.5 and 2.5, two
    networks each, 15 periods) checks the plumbing for the tests.

Runtime
    One run of 200 periods on one core: 7 s for 45 edges (side 4), 65 s for
    340 edges (side 11).  The full run (140 runs) took 4000 s with
    ``--workers 1`` on one core, shared with other runs for 24 min of it
    (2026-12-22; the runs' own wall times sum to 3841 s); ``--quick`` 15 s.
    ``wall_s`` (and per size) in the JSON, ``docs/network_waves.md``.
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

from figure_cli import data_path, figure_parser, read_data, require_data, write_data  # noqa: E402

#: Sides of the square (λ_lin) of the full run, smallest first.
SIZES = (1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 11.0)
#: Networks (``network.seed`` 0, 1, ...) per size of the full run.
NETWORKS = 20
#: Points per λ_lin² of the shipped ``physarum`` scene (30 points in a square of 4).
DENSITY = 30 / 16
PERIODS = 200


def points(size: float) -> int:
    """The points of a network of side ``size`` at the shipped scene's density."""
    return max(4, round(DENSITY * size * size))


def overrides(size: float, periods: int, spread: float | None = None) -> list[str]:
    """The overrides of scene ``physarum`` for one size (and radius spread, if given)."""
    out = [f"network.size={size}", f"network.points={points(size)}", f"run.periods={periods}"]
    return out + ([f"network.radius_spread={spread}"] if spread is not None else [])


def members(size: float) -> int:
    """Runs integrated together: the frames of a large network are 0.5 GB a run."""
    p = points(size)
    return 4 if p <= 30 else (2 if p <= 120 else 1)


def describe(size: float, seed: int, spread: float | None = None) -> dict:
    """The network of one size and seed: its edges, nodes, cycles, degrees, lengths."""
    import networkx as nx

    import simulate

    scene = simulate.load_scene("physarum", [*overrides(size, 1, spread), f"network.seed={seed}"])
    net, lam = scene.network, scene.lambda_lin_m
    G = nx.MultiGraph()
    G.add_nodes_from(range(net.n_nodes))
    for e, (u, v) in enumerate(net.edges):
        G.add_edge(u, v, length=net.lengths_m[e])
    deg = np.array([d for _, d in G.degree()])
    return {
        "edges": net.n_edges,
        "nodes": net.n_nodes,
        "cycles": net.n_edges - net.n_nodes + 1,
        "leaves": int(np.sum(deg == 1)),
        "mean_degree": float(deg.mean()),
        "total_length_over_lambda_lin": float(np.sum(net.lengths_m) / lam),
        "mean_edge_over_lambda_lin": float(np.mean(net.lengths_m) / lam),
    }


def run_sizes(
    sizes, networks: int, periods: int, runs: Path, progress: bool, spread=None, workers: int = 1,
    *, scheduler: str | None = None, store: str = "summary", tracer: bool = False,
) -> dict:  # fmt: skip
    """One sweep over ``network.seed`` per size (on ``scheduler``, a dask scheduler's
    address, if given; each run's file as ``store`` keeps it; with ``tracer``, a
    tracer from node 0 at the scene's defaults); returns the wall time of each."""
    import simulate

    walls = {}
    for s in sizes:
        start = time.perf_counter()
        simulate.sweep(
            "physarum",
            {"network.seed": list(range(networks))},
            runs / f"size-{s:g}",
            overrides=overrides(s, periods, spread) + (['tracer.node="0"'] if tracer else []),
            workers=None if scheduler else workers,
            scheduler=scheduler,
            members=members(s),
            store=store,
            progress=progress,
        )
        walls[f"{s:g}"] = time.perf_counter() - start
        print(f"size {s:g}: {networks} networks in {walls[f'{s:g}']:.0f} s", flush=True)
    return walls


def collect(sizes, runs: Path, spread: float | None = None) -> dict:
    """Every network's pattern size and shape, and the statistics per size."""
    import simulate
    from simulate.runs.analysis import wilson_interval

    lam = simulate.load_scene("physarum").lambda_lin_m
    rows, failed, per_size = [], [], []
    for s in sizes:
        directory = runs / f"size-{s:g}"
        if not (directory / "index.json").is_file():
            continue
        here = []
        for e in simulate.load_runs(directory).entries:
            seed = int(e["values"]["network.seed"])
            summ = e.get("summary") or {}
            if e["status"] != "ok" or summ.get("wave_size_m") is None:
                failed.append({"size": s, "network_seed": seed, "message": e.get("message", "")})
                continue
            row = {
                "size": s,
                "network_seed": seed,
                "noise_seed": e["seed"],
                "wave_size_over_lambda_lin": summ["wave_size_m"] / lam,
                "diameter_over_lambda_lin": summ["largest_distance_m"] / lam,
                "period_s": summ["period_s"],
                "max_abs_eps": summ["max_abs_eps"],
                "wall_s": e.get("wall_s"),
            } | describe(s, seed, spread)
            here.append(row)
        rows += here
        if not here:
            continue
        w = np.array([r["wave_size_over_lambda_lin"] for r in here])
        d = np.array([r["diameter_over_lambda_lin"] for r in here])
        tot = np.array([r["total_length_over_lambda_lin"] for r in here])
        near = int(np.sum(np.abs(w - 1) <= 0.25))  # within 25 % of lambda_lin, as Fig 2
        big = int(np.sum(w >= 0.5 * d))  # a pattern spanning at least half the network
        per_size.append(
            {
                "size": s,
                "points": points(s),
                "networks": len(here),
                "runs_wall_s": float(sum(r["wall_s"] or 0.0 for r in here)),  # survives resumes
                "diameter_median": float(np.median(d)),
                "total_length_median": float(np.median(tot)),
                "wave_size_median": float(np.median(w)),
                "wave_size_quartiles": [float(np.quantile(w, 0.25)), float(np.quantile(w, 0.75))],
                "wave_size_range": [float(w.min()), float(w.max())],
                "median_ci95": median_interval(w),
                "at_lambda_lin": {
                    "count": near,
                    "share": near / len(w),
                    "wilson95": list(wilson_interval(near, len(w))),
                },  # fmt: skip
                "spanning_half_diameter": {
                    "count": big,
                    "share": big / len(w),
                    "wilson95": list(wilson_interval(big, len(w))),
                },  # fmt: skip
            }
        )
    within = {f"{p['size']:g}": correlations([r for r in rows if r["size"] == p["size"]])
              for p in per_size}  # fmt: skip
    return {"networks": rows, "per_size": per_size, "failed": failed,
            "correlations": correlations(rows), "correlations_within_size": within}  # fmt: skip


def median_interval(x: np.ndarray) -> list[float]:
    """The distribution-free 95 % interval of the median: the order statistics whose
    ranks the binomial(n, 1/2) brackets (the sample's range for n < 6)."""
    from scipy.stats import binom

    x = np.sort(np.asarray(x, float))
    n = len(x)
    j = 0  # ranks 1..j lie below the median with probability <= 2.5 % (each side)
    while j < n and binom.cdf(j, n, 0.5) <= 0.025:
        j += 1
    lo, hi = (x[0], x[-1]) if j == 0 else (x[j - 1], x[n - j])
    return [float(lo), float(hi)]


def correlations(rows: list[dict]) -> dict:
    """Spearman's rank correlation of the wave size with each measure of size, over
    all networks, and within sizes of equal points (where the two measures differ)."""
    from scipy.stats import spearmanr

    if len(rows) < 3:
        return {}
    w = [r["wave_size_over_lambda_lin"] for r in rows]
    out = {}
    for key in ("diameter_over_lambda_lin", "total_length_over_lambda_lin", "cycles"):
        x = [r[key] for r in rows]
        if len(set(x)) < 2:  # the same for every network (cycles, at one size)
            continue
        res = spearmanr(w, x)
        out[key] = {"rho": float(res.statistic), "p": float(res.pvalue), "n": len(rows)}
    return out


def tube_curve() -> dict:
    """The tube's wave size against its length (Fig 2's JSON): median and quartiles
    per length, periodic and sealed ends."""
    fig2 = read_data(HERE / "fig2_wave_size.json")
    out = {}
    for kind in ("periodic", "sealed"):
        runs = fig2.get("boundaries", {}).get(kind, {}).get("runs", [])
        by = {}
        for r in runs:
            if r.get("wave_size_over_lambda_lin") is not None:
                by.setdefault(r["length_over_lambda_lin"], []).append(
                    r["wave_size_over_lambda_lin"]
                )
        out[kind] = [
            {
                "length": L,
                "median": float(np.median(v)),
                "q25": float(np.quantile(v, 0.25)),
                "q75": float(np.quantile(v, 0.75)),
                "runs": len(v),
            }  # fmt: skip
            for L, v in sorted(by.items())
        ]
    return out


def plot(data: dict, out: Path) -> list[Path]:
    """Wave size against diameter and against total length, with the tube's curves."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), constrained_layout=True)
    rows = data["networks"]
    for ax, key, label in (
        (axes[0], "diameter_over_lambda_lin", "network diameter (largest shortest path) / λ_lin"),
        (axes[1], "total_length_over_lambda_lin", "network total tube length / λ_lin"),
    ):
        x = np.array([r[key] for r in rows])
        y = np.array([r["wave_size_over_lambda_lin"] for r in rows])
        ax.plot(x, y, "o", ms=3.5, alpha=0.6, color="C0", label="one network")
        med_x = [np.median([r[key] for r in rows if r["size"] == p["size"]])
                 for p in data["per_size"]]  # fmt: skip
        med_y = [p["wave_size_median"] for p in data["per_size"]]
        lo = [p["median_ci95"][0] for p in data["per_size"]]
        hi = [p["median_ci95"][1] for p in data["per_size"]]
        ax.errorbar(med_x, med_y, yerr=[np.subtract(med_y, lo), np.subtract(hi, med_y)],
                    fmt="s-", color="C3", ms=5, capsize=3,
                    label="networks: median per size (95 %)")  # fmt: skip
        for kind, colour in (("periodic", "C2"), ("sealed", "C1")):
            c = data["tube"].get(kind) or []
            if c:
                L = [p["length"] for p in c]
                ax.plot(L, [p["median"] for p in c], "^--", color=colour, ms=4,
                        label=f"tube, {kind} ends (Fig 2): x = tube length")  # fmt: skip
                ax.fill_between(L, [p["q25"] for p in c], [p["q75"] for p in c],
                                color=colour, alpha=0.15)  # fmt: skip
        top = max(x.max() if x.size else 1.0, 4.0)
        line = np.geomspace(0.3, top, 50)  # many points: the x axis is logarithmic
        ax.plot(line, line, ":", color="0.5", lw=1, label="wave size = x")
        ax.axhline(1.0, color="0.3", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("dominant pattern size / λ_lin")
        ax.set_ylim(0, max(4.5, float(np.max(y)) * 1.1 if y.size else 4.5))
        ax.legend(fontsize=7)
    p = data["protocol"]
    spread = p.get("radius_spread", 0.25)
    fig.suptitle(
        f"Pattern size on random Physarum-like networks (radius spread {spread:g}): "
        f"{p['networks']} networks per size, {p['periods']} periods, noise 0.01 "
        "(network_wave_size, last 10 periods)",
        fontsize=10,
    )
    from stability.figure_io import save_png_and_pdf

    return save_png_and_pdf(fig, out.with_suffix(".png"), dpi=120)


def size_parser(doc: str, output: Path, runs: str):
    """The command line of a sweep over network sizes (this script's and
    ``network_modes.py``'s): the figure options, ``--workers``/``--scheduler``,
    ``--networks``, ``--sizes``, ``--periods`` and ``--radius-spread``."""
    parser = figure_parser(
        doc,
        output,
        quick="sizes 1.5 and 2.5, 2 networks, 15 periods",
        runs=runs,
        workers=True,
        scheduler=True,
    )
    parser.add_argument("--networks", type=int, default=None, help=f"per size ({NETWORKS})")
    parser.add_argument("--sizes", default=None, help="comma-separated sides in lambda_lin")
    parser.add_argument("--periods", type=int, default=None, help=f"per run ({PERIODS})")
    parser.add_argument(
        "--radius-spread", type=float, default=None, help="network.radius_spread (the scene's 0.25)"
    )
    return parser


def size_settings(args, parser, sizes, name: str) -> tuple[list[float], int, int, Path]:
    """``(sizes, networks, periods, runs)`` from the parsed ``args``: the full run's
    ``sizes`` by default, the quick run's with ``--quick``, the run directory
    ``runs/<name>[_quick][_spread<s>]`` unless ``--runs``."""
    try:
        chosen = (
            [float(s) for s in args.sizes.split(",")]
            if args.sizes
            else ([1.5, 2.5] if args.quick else list(sizes))
        )
    except ValueError:
        parser.error(f"--sizes: expected numbers separated by commas, got {args.sizes!r}")
    networks = args.networks or (2 if args.quick else NETWORKS)
    periods = args.periods or (15 if args.quick else PERIODS)
    if args.quick:
        name += "_quick"
    if args.radius_spread is not None:
        name += f"_spread{args.radius_spread:g}"
    return chosen, networks, periods, args.runs or ROOT / "runs" / name


def main(argv: list[str] | None = None) -> int:
    """Run the sweeps (unless ``--plot-only``), write the JSON, draw."""
    parser = size_parser(
        __doc__, HERE / "network_scaling.png", "run directory (runs/network_scaling)"
    )
    args = parser.parse_args(argv)
    if args.plot_only:
        data = require_data(data_path(args.output))
        print(f"wrote {', '.join(map(str, plot(data, args.output)))}")
        return 0
    sizes, networks, periods, runs = size_settings(args, parser, SIZES, "network_scaling")
    start = time.perf_counter()
    walls = run_sizes(
        sizes, networks, periods, runs, not args.quiet, args.radius_spread, args.workers,
        scheduler=args.scheduler,
    )  # fmt: skip
    wall = time.perf_counter() - start
    from simulate import machine

    data = {
        "figure": "Pattern size against network size, random Physarum-like networks",
        "protocol": {
            "scene": "physarum",
            "sizes": sizes,
            "points": [points(s) for s in sizes],
            "networks": networks,
            "noise_seed": 0,
            "periods": periods,
            "radius_spread": 0.25 if args.radius_spread is None else args.radius_spread,
            "observable": "network_wave_size, last 10 periods",
        },  # fmt: skip
        "runs_dir": str(runs),
        "wall_s": wall,
        "wall_s_per_size": walls,
        "machine": machine(),
        "tube": tube_curve(),
    } | collect(sizes, runs, args.radius_spread)
    path = write_data(data_path(args.output), data)
    paths = plot(data, args.output)
    for p in data["per_size"]:
        print(
            f"size {p['size']:5g}: diameter {p['diameter_median']:5.1f}, total "
            f"{p['total_length_median']:6.1f}, wave size median {p['wave_size_median']:.2f} "
            f"{p['median_ci95']} (n = {p['networks']})"
        )
    print(f"correlations: {data['correlations']}")
    print(f"wrote {', '.join(map(str, paths))} and {path}; {wall:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
