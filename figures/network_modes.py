r"""Which modes win on a network, and how well its flow spreads a tracer.

What it shows
    Random Physarum-like networks (the shipped scene ``physarum``: the seeded
    ``random`` generator at the shipped density of points, 64 cells per
    λ_lin, noise 0.01, 200 linear periods) of five sizes, each run carrying a
    passive tracer from node 0 (the scene's defaults: the chemical's
    diffusivity D, a Gaussian of 0.25 λ_lin).

    ``network_modes.png`` (which modes win): each saturated state (the last ten
    periods) split over the network's spatial modes, the Laplacian eigenmodes
    of its grid (:meth:`simulate.Result.mode_projection`; on a network of equal
    radii these are the linear modes' shapes, each growing at the tube's
    :math:`s_+(k_j)`).  Left: the mean share per band of :math:`k/k_{max}`
    (:math:`k_{max}=2\pi/\lambda_{lin}`) at each size; right: the share of the
    large-scale modes (wavelength over 2 λ_lin) and of the band around the
    fastest-growing mode (wavelength 0.75-1.33 λ_lin) per network, against the
    network's diameter (middle); and, for five networks of side 3 λ_lin stored
    whole, the same two shares in windows of ten periods from the linear phase
    to the end (right).

    ``network_transport.png`` (transport): the tracer's effective diffusivity
    over the run (until it has spread half way) over its own D
    (:meth:`simulate.Result.tracer_spreading`, the run summary's
    ``tracer_D_eff_run_over_D``) against the network's diameter over its
    pattern size (top left); the flow's Taylor dispersivity over D, its
    mean over the network and the last ten periods
    (:func:`simulate.runs.network_analysis.taylor_enhancement`; top right); the
    tracer's D_eff / D against the period-mean flux over the oscillating one
    (:func:`simulate.runs.network_analysis.network_flows`: flow circulating
    around cycles; bottom left) and against the quadrature of the two dominant
    modes (bottom right: 1 when they are a quarter period apart).

Command
    ``python figures/network_modes.py [--networks 20] [--sizes 1.5,2,3,4,6]
    [--radius-spread S] [--workers W | --scheduler ADDRESS]`` runs one sweep per
    size into ``runs/network_modes/size-<s>`` (:func:`simulate.sweep`,
    resumable, each run's file keeping its last ten periods), projects every
    run, writes ``network_modes.json`` and draws both figures beside this
    script.  ``--radius-spread 0`` runs networks of equal radii (where the modes
    are exact; into ``runs/network_modes_spread0``; give ``-o`` another name).
    The transport figure is named after ``-o``: ``network_modes_equal_radii.png``
    draws ``network_transport_equal_radii.png``.  ``--plot-only`` redraws from
    the JSON, ``--tables`` prints the tables of ``docs/network_waves.md`` from
    it; ``--quick`` (sizes 1.5 and 2.5, two networks each, 15 periods) checks
    the plumbing for the tests.

Runtime
    The full run: 35.0 min with ``--workers 1`` on one core (33.4 min with
    ``--radius-spread 0`` on the other, side by side; 2026-12-22): 15.5 min of
    runs and 19.5 min of projections, most of them the dense eigenproblems of
    the networks of side 6 (about 45 s each).  ``--quick``: 22 s on two quiet
    cores.  ``wall_s`` in the JSON; ``docs/network_waves.md``.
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

from figure_cli import data_path, require_data, write_data  # noqa: E402
from network_scaling import (  # noqa: E402
    describe,
    median_interval,
    overrides,
    run_sizes,
    size_parser,
    size_settings,
)

#: Sides of the square (λ_lin) of the full run.
SIZES = (1.5, 2.0, 3.0, 4.0, 6.0)
#: The make-up over time: networks of this side, stored whole, read in windows of
#: ten periods ending at these periods.
DYNAMICS_SIZE = 3.0
DYNAMICS_NETWORKS = 5
DYNAMICS_ENDS = (10, 20, 30, 50, 100, 150, 200)
#: Bands of k / k_max the share spectrum is drawn in (their left ends; 0 to 3.1).
K_BANDS = np.round(np.arange(0.0, 3.01, 0.1), 10)
#: k / k_max below which a mode is large-scale (wavelength over 2 λ_lin), and the
#: band around the fastest-growing mode (wavelength 0.75-1.33 λ_lin).
LARGE_SCALE = 0.5
FASTEST_BAND = (0.75, 4 / 3)


def network_row(result, entry, lam: float) -> dict:
    """One run's numbers: its pattern, its modes' shares, its tracer's spreading."""
    from simulate.runs.network_analysis import network_flows, taylor_enhancement

    s = entry["summary"]
    P = result.mode_projection()
    k_max = 2 * math.pi / lam
    x = P.k_per_m / k_max
    inside = x < K_BANDS[-1] + 0.1  # the bands' end; beyond it, "beyond_share"
    band = np.digitize(x[inside], K_BANDS) - 1
    growth = P.growth_per_s
    rec, sc = result.record, result.scene
    flowing = np.all(np.isfinite(rec.Q), axis=1)  # the frames that keep the flux
    taylor = taylor_enhancement(
        sc.network, sc.numerics.cells, sc.tracer.D, rec.eps[flowing], rec.Q[flowing]
    )
    net, osc = network_flows(sc.network, sc.numerics.cells, rec.Q[flowing])
    return {
        "wave_size_over_lambda_lin": s["wave_size_m"] / lam,
        "diameter_over_lambda_lin": s["largest_distance_m"] / lam,
        "diameter_over_wave_size": s["largest_distance_m"] / s["wave_size_m"],
        "period_s": s["period_s"],
        "max_abs_eps": s["max_abs_eps"],
        "dominant_k_over_k_max": float(x[P.dominant]),
        "dominant_growth_over_fastest": float(growth[P.dominant] / growth.max()),
        "dominant_growth_rank": P.growth_rank,
        "modes": len(x),
        "dominant_share": float(P.shares[P.dominant]),
        "large_scale_share": P.share_between(0.0, LARGE_SCALE * k_max),
        "fastest_band_share": P.share_between(FASTEST_BAND[0] * k_max, FASTEST_BAND[1] * k_max),
        "short_share": P.share_between(FASTEST_BAND[1] * k_max),
        "share_mean_k_over_k_max": float(P.shares @ x),
        "band_shares": np.bincount(band, P.shares[inside], len(K_BANDS)).tolist(),
        "beyond_share": float(P.shares[~inside].sum()),
        "quadrature": P.quadrature,
        "tracer_D_eff_over_D": s.get("tracer_D_eff_over_D"),
        "tracer_D_eff_run_over_D": s.get("tracer_D_eff_run_over_D"),
        "tracer_spread": s.get("tracer_spread"),
        "taylor_over_D": taylor,
        "net_over_osc_flow": net / osc if osc > 0 else None,
        "wall_s": entry.get("wall_s"),
    }


def collect(sizes, runs: Path, spread: float | None, progress: bool) -> dict:
    """Every network's row (its run projected), and :func:`statistics` of them."""
    import simulate

    lam = simulate.load_scene("physarum").lambda_lin_m
    rows, failed = [], []
    for size in sizes:
        directory = runs / f"size-{size:g}"
        if not (directory / "index.json").is_file():
            continue
        batch = simulate.load_runs(directory)
        done = len(rows)
        for i, e in enumerate(batch.entries):
            seed = int(e["values"]["network.seed"])
            if e["status"] != "ok" or (e.get("summary") or {}).get("wave_size_m") is None:
                failed.append({"size": size, "network_seed": seed, "message": e.get("message", "")})
                continue
            row = {"size": size, "network_seed": seed, "noise_seed": e["seed"]}
            rows.append(row | network_row(batch[i], e, lam) | describe(size, seed, spread))
        if progress:
            print(f"size {size:g}: {len(rows) - done} networks projected", flush=True)
    return {"networks": rows, "failed": failed} | statistics(rows)


#: The rows' numbers whose median (and its 95 % interval) each size reports.
PER_SIZE = (
    "large_scale_share",
    "fastest_band_share",
    "short_share",
    "dominant_k_over_k_max",
    "share_mean_k_over_k_max",
    "dominant_share",
    "quadrature",
    "tracer_D_eff_over_D",
    "tracer_D_eff_run_over_D",
    "taylor_over_D",
    "tracer_spread",
    "net_over_osc_flow",
)


def statistics(rows: list[dict]) -> dict:
    """Per size: the medians of :data:`PER_SIZE` with their 95 % intervals, the mean
    band shares, how often the dominant mode is the fastest-growing or large-scale
    (Wilson 95 %); and the :func:`correlations`."""
    from simulate.runs.analysis import wilson_interval

    per_size = []
    for size in sorted({r["size"] for r in rows}):
        here = [r for r in rows if r["size"] == size]

        def col(key, here=here):  # a run whose tracer could not be fitted: left out
            return np.array([r[key] for r in here if r[key] is not None], float)

        counts = {
            "dominant_is_fastest": int(np.sum(col("dominant_growth_rank") == 0)),
            "dominant_is_large_scale": int(np.sum(col("dominant_k_over_k_max") < LARGE_SCALE)),
        }
        per_size.append(
            {
                "size": size,
                "networks": len(here),
                "runs_wall_s": float(sum(r["wall_s"] or 0.0 for r in here)),
                "diameter_median": float(np.median(col("diameter_over_lambda_lin"))),
                "band_shares_mean": np.mean([r["band_shares"] for r in here], axis=0).tolist(),
                **{f"{key}_median": float(np.median(col(key))) for key in PER_SIZE},
                **{f"{key}_ci95": median_interval(col(key)) for key in PER_SIZE},
                **{
                    key: {"count": n, "wilson95": list(wilson_interval(n, len(here)))}
                    for key, n in counts.items()
                },
            }
        )
    return {"per_size": per_size, "correlations": correlations(rows)}


def run_dynamics(runs: Path, networks: int, periods: int, spread, workers: int,
                 scheduler: str | None, progress: bool) -> float:  # fmt: skip
    """The networks of side :data:`DYNAMICS_SIZE` stored whole; returns the wall time."""
    import simulate

    start = time.perf_counter()
    simulate.sweep(
        "physarum",
        {"network.seed": list(range(networks))},
        runs / f"dynamics-size-{DYNAMICS_SIZE:g}",
        overrides=overrides(DYNAMICS_SIZE, periods, spread),
        workers=None if scheduler else workers,
        scheduler=scheduler,
        store="all",
        progress=progress,
    )
    return time.perf_counter() - start


def collect_dynamics(runs: Path, ends) -> dict:
    """Each stored network's make-up in windows of ten periods ending at ``ends``."""
    import simulate

    batch = simulate.load_runs(runs / f"dynamics-size-{DYNAMICS_SIZE:g}")
    lam = batch.scene.lambda_lin_m
    k_max = 2 * math.pi / lam
    rows = []
    for i, e in enumerate(batch.entries):
        if e["status"] != "ok":
            continue
        r = batch[i]
        period = r.scene.period_s
        windows = []
        for end in ends:
            P = r.mode_projection(periods=min(10, end), end_s=end * period)
            windows.append(
                {
                    "end_periods": end,
                    "fastest_band_share": P.share_between(
                        FASTEST_BAND[0] * k_max, FASTEST_BAND[1] * k_max
                    ),
                    "large_scale_share": P.share_between(0.0, LARGE_SCALE * k_max),
                    "dominant_k_over_k_max": float(P.k_per_m[P.dominant] / k_max),
                }
            )
        rows.append({"network_seed": int(e["values"]["network.seed"]), "windows": windows})
    median = {
        key: [float(np.median([r["windows"][j][key] for r in rows])) for j in range(len(ends))]
        for key in ("fastest_band_share", "large_scale_share", "dominant_k_over_k_max")
    }
    return {"size": DYNAMICS_SIZE, "ends_periods": list(ends), "networks": rows,
            "median": median}  # fmt: skip


def correlations(rows: list[dict]) -> dict:
    """Spearman's rank correlations of the tracer's enhancement and the flow's Taylor
    enhancement with the network's size, its size over the pattern's and the
    quadrature: over all networks and within each size."""
    from scipy.stats import spearmanr

    def one(rs, y_key, key):
        rs = [r for r in rs if r[y_key] is not None]
        y = [r[y_key] for r in rs]
        x = [r[key] for r in rs]
        if len(rs) < 3 or len(set(x)) < 2 or len(set(y)) < 2:
            return None
        res = spearmanr(x, y)
        return {"rho": float(res.statistic), "p": float(res.pvalue), "n": len(rs)}

    keys = ("diameter_over_lambda_lin", "diameter_over_wave_size", "wave_size_over_lambda_lin",
            "quadrature", "fastest_band_share", "net_over_osc_flow")  # fmt: skip
    sizes = sorted({r["size"] for r in rows})
    out = {}
    for y_key in ("tracer_D_eff_run_over_D", "tracer_D_eff_over_D", "taylor_over_D"):
        out[y_key] = {
            "all": {key: one(rows, y_key, key) for key in keys},
            "within_size": {
                f"{s:g}": {
                    key: one([r for r in rows if r["size"] == s], y_key, key) for key in keys
                }  # fmt: skip
                for s in sizes
            },
        }
    return out


def _median(p: dict, key: str, digits: int = 2) -> str:
    low, high = p[f"{key}_ci95"]
    return f"{p[f'{key}_median']:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def modes_table(data: dict, label: str) -> list[str]:
    """The make-up table of ``docs/network_waves.md`` (section 4): a heading row
    ``label``, then a row per size (medians over the networks, 95 % intervals)."""
    rows = [f"| **{label}** | | | | | | | |"]
    for p in data["per_size"]:
        here = [r for r in data["networks"] if r["size"] == p["size"]]
        modes = int(np.median([r["modes"] for r in here]))
        wavelength = float(np.median([1 / r["dominant_k_over_k_max"] for r in here]))
        rows.append(
            f"| {p['size']:g} | {p['diameter_median']:.1f} | {modes} | "
            f"{_median(p, 'fastest_band_share')} | {_median(p, 'large_scale_share', 3)} | "
            f"{_median(p, 'short_share')} | {wavelength:.2f} | {_median(p, 'dominant_share', 3)} |"
        )
    return rows


def dynamics_table(data: dict, label: str) -> list[str]:
    """The make-up over time (section 4): the medians of the two shares per window."""
    median = data["dynamics"]["median"]
    fast = " | ".join(f"{v:.2f}" for v in median["fastest_band_share"])
    large = " | ".join(f"{v:.3f}" for v in median["large_scale_share"])
    return [f"| {label}: fastest band | {fast} |", f"| {label}: large-scale | {large} |"]


def transport_table(data: dict, label: str) -> list[str]:
    """The transport table of ``docs/network_waves.md`` (section 5), as
    :func:`modes_table`."""
    rows = [f"| **{label}** | | | | | | | |"]
    for p in data["per_size"]:
        here = [r for r in data["networks"] if r["size"] == p["size"]]
        fitted = sum(r["tracer_D_eff_run_over_D"] is not None for r in here)
        rows.append(
            f"| {p['size']:g} | {p['diameter_median']:.1f} | {fitted} of {len(here)} | "
            f"{_median(p, 'tracer_D_eff_run_over_D')} | {_median(p, 'tracer_D_eff_over_D')} | "
            f"{_median(p, 'taylor_over_D', 3)} | {_median(p, 'net_over_osc_flow', 3)} | "
            f"{_median(p, 'quadrature')} |"
        )
    return rows


def transport_path(out: Path) -> Path:
    """The transport figure beside ``out``: ``network_modes*.png`` ->
    ``network_transport*.png``, any other name ``<name>_transport.png``."""
    stem = out.stem
    stem = (
        stem.replace("network_modes", "network_transport", 1)
        if "network_modes" in stem
        else (f"{stem}_transport")
    )
    return out.with_name(f"{stem}.png")


def plain_log_ticks(ax) -> None:
    """Tick labels of a logarithmic axis as plain numbers (2, 3, 5), not 2 x 10^0;
    minor ticks labelled at 2, 3 and 5 of each decade only, so that none collide."""
    from matplotlib.ticker import FormatStrFormatter, FuncFormatter

    def minor(x, _):
        lead = x / 10 ** math.floor(math.log10(x) + 1e-9)
        return f"{x:g}" if round(lead, 6) in (2.0, 3.0, 5.0) else ""

    ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.xaxis.set_minor_formatter(FuncFormatter(minor))


def plot(data: dict, out: Path) -> list[Path]:
    """Both figures: the modes' shares, and the tracer's spreading."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from stability.figure_io import save_png_and_pdf

    p = data["protocol"]
    title = (f"random Physarum-like networks (radius spread {p['radius_spread']:g}), "
             f"{p['networks']} per size, {p['periods']} periods, noise 0.01")  # fmt: skip
    rows, per_size = data["networks"], data["per_size"]
    paths = []

    fig, axes = plt.subplots(1, 3, figsize=(16, 4.4), constrained_layout=True)
    centres = np.asarray(p["k_bands"]) + 0.05
    for j, ps in enumerate(per_size):
        axes[0].plot(
            centres,
            ps["band_shares_mean"],
            "o-",
            ms=3,
            color=f"C{j}",
            label=f"side {ps['size']:g} λ_lin (diameter ~{ps['diameter_median']:.0f})",
        )
    axes[0].axvspan(*FASTEST_BAND, color="0.85", zorder=0, label="wavelength 0.75-1.33 λ_lin")
    axes[0].axvline(LARGE_SCALE, color="0.4", ls=":", lw=1, label="wavelength 2 λ_lin")
    axes[0].set_xlabel("mode wavenumber k / k_max  (k_max = 2π / λ_lin)")
    axes[0].set_ylabel("mean share of the saturated state per band of 0.1")
    axes[0].legend(fontsize=7)
    d = np.array([r["diameter_over_lambda_lin"] for r in rows])
    for key, colour, label in (
        ("fastest_band_share", "C3", "modes of wavelength 0.75-1.33 λ_lin (fastest-growing)"),
        ("large_scale_share", "C0", "large-scale modes (wavelength > 2 λ_lin)"),
    ):
        axes[1].plot(d, [r[key] for r in rows], "o", ms=3.5, alpha=0.6, color=colour, label=label)
    axes[1].set_xscale("log")
    plain_log_ticks(axes[1])
    axes[1].set_ylim(0, 1)
    axes[1].set_xlabel("network diameter (largest shortest path) / λ_lin")
    axes[1].set_ylabel("share of the saturated state")
    axes[1].legend(fontsize=7)
    dyn = data.get("dynamics")
    if dyn:
        ends = dyn["ends_periods"]
        for key, colour, label in (
            ("fastest_band_share", "C3", "wavelength 0.75-1.33 λ_lin"),
            ("large_scale_share", "C0", "wavelength > 2 λ_lin"),
        ):
            for r in dyn["networks"]:
                axes[2].plot(ends, [w[key] for w in r["windows"]], "-", color=colour,
                             alpha=0.25, lw=0.8)  # fmt: skip
            axes[2].plot(ends, dyn["median"][key], "o-", color=colour, label=f"{label}: median")
        axes[2].set_xscale("log")
        plain_log_ticks(axes[2])
        axes[2].set_ylim(0, 1)
        axes[2].set_xlabel("end of the ten-period window (linear periods)")
        axes[2].set_ylabel("share of the state in the window")
        axes[2].set_title(f"over time: {len(dyn['networks'])} networks of side "
                          f"{dyn['size']:g} λ_lin", fontsize=9)  # fmt: skip
        axes[2].legend(fontsize=7)
    fig.suptitle(f"Which modes win: {title}", fontsize=10)
    paths += save_png_and_pdf(fig, out.with_suffix(".png"), dpi=120)
    plt.close(fig)

    fig, grid = plt.subplots(2, 2, figsize=(12, 8.2), constrained_layout=True)
    axes = grid.ravel()
    sizes = sorted({r["size"] for r in rows})
    for j, s in enumerate(sizes):
        every = [r for r in rows if r["size"] == s]
        # a tracer spread half way before a rate could be fitted (small networks): left out
        here = [r for r in every if r.get("tracer_D_eff_run_over_D") is not None]
        y = [r["tracer_D_eff_run_over_D"] for r in here]
        style = {"ms": 3.5, "alpha": 0.7, "color": f"C{j}"}
        axes[0].plot(
            [r["diameter_over_wave_size"] for r in here],
            y,
            "o",
            label=f"side {s:g} λ_lin: {len(here)} of {len(every)} fitted",
            **style,
        )
        axes[1].plot([r["diameter_over_wave_size"] for r in every],
                     [r["taylor_over_D"] for r in every], "o", **style)  # fmt: skip
        axes[2].plot([r.get("net_over_osc_flow") for r in here], y, "o", **style)
        axes[3].plot([r["quadrature"] for r in here], y, "o", **style)
    for ax in axes[:2]:
        ax.axvline(1.0, color="0.4", ls=":", lw=1)
        ax.set_xscale("log")
        plain_log_ticks(ax)
        ax.set_xlabel("network diameter / its pattern size (1: the wave spans it)")
    for ax in (axes[0], axes[2], axes[3]):
        ax.axhline(1.0, color="0.4", lw=0.8)  # diffusion alone
        ax.set_ylabel("tracer D_eff / D (its spreading over the run)")
    axes[0].legend(fontsize=7)
    axes[1].set_ylabel("flow's Taylor dispersivity / D (mean over the network)")
    axes[2].set_xlabel("period-mean flux / oscillating flux (per cell: circulation)")
    axes[3].set_xlabel("quadrature |sin Δ| of the two dominant modes (1: a quarter period)")
    axes[3].set_xlim(0, 1)
    fig.suptitle(f"Transport: {title}", fontsize=10)
    paths += save_png_and_pdf(fig, transport_path(out), dpi=120)
    plt.close(fig)
    return paths


def main(argv: list[str] | None = None) -> int:
    """Run the sweeps (unless ``--plot-only``), project, write the JSON, draw."""
    parser = size_parser(__doc__, HERE / "network_modes.png", "run directory (runs/network_modes)")
    parser.add_argument(
        "--tables", action="store_true", help="print the docs' tables from the JSON, run nothing"
    )
    args = parser.parse_args(argv)
    if args.plot_only:
        data = require_data(data_path(args.output))
        print(f"wrote {', '.join(map(str, plot(data, args.output)))}")
        return 0
    if args.tables:
        data = require_data(data_path(args.output), flag="--tables")
        label = f"radius spread {data['protocol']['radius_spread']:g}"
        tables = (modes_table, dynamics_table, transport_table)
        print("\n\n".join("\n".join(table(data, label)) for table in tables))
        return 0
    sizes, networks, periods, runs = size_settings(args, parser, SIZES, "network_modes")
    start = time.perf_counter()
    walls = run_sizes(
        sizes, networks, periods, runs, not args.quiet, args.radius_spread, args.workers,
        scheduler=args.scheduler, store="last:10", tracer=True,
    )  # fmt: skip
    dyn_networks = 1 if args.quick else DYNAMICS_NETWORKS
    dyn_wall = run_dynamics(runs, dyn_networks, periods, args.radius_spread, args.workers,
                            args.scheduler, not args.quiet)  # fmt: skip
    runs_wall = time.perf_counter() - start
    collected = collect(sizes, runs, args.radius_spread, not args.quiet)
    collected["dynamics"] = collect_dynamics(runs, [e for e in DYNAMICS_ENDS if e <= periods])
    collected["dynamics"]["wall_s"] = dyn_wall
    wall = time.perf_counter() - start
    from simulate import machine

    data = {
        "figure": "Which modes win, and transport, on random Physarum-like networks",
        "protocol": {
            "scene": "physarum",
            "sizes": sizes,
            "networks": networks,
            "noise_seed": 0,
            "periods": periods,
            "radius_spread": 0.25 if args.radius_spread is None else args.radius_spread,
            "tracer": "node 0, the scene's defaults (D = the chemical's, width 0.25 lambda_lin)",
            "window": "the last 10 periods",
            "k_bands": K_BANDS.tolist(),
            "large_scale_below_k_over_k_max": LARGE_SCALE,
            "fastest_band_k_over_k_max": list(FASTEST_BAND),
        },
        "runs_dir": str(runs),
        "wall_s": wall,
        "runs_wall_s": runs_wall,
        "projection_wall_s": wall - runs_wall,
        "wall_s_per_size": walls,
        "machine": machine(),
    } | collected
    path = write_data(data_path(args.output), data)
    paths = plot(data, args.output)
    for p in data["per_size"]:
        print(
            f"size {p['size']:4g}: diameter {p['diameter_median']:5.1f}; shares: fastest band "
            f"{p['fastest_band_share_median']:.2f}, large-scale {p['large_scale_share_median']:.3f}"
            f"; dominant k/k_max {p['dominant_k_over_k_max_median']:.2f}; tracer D_eff/D "
            f"{p['tracer_D_eff_run_over_D_median']:.2f} {p['tracer_D_eff_run_over_D_ci95']} "
            f"(n = {p['networks']})"
        )
    print(f"wrote {', '.join(map(str, paths))} and {path}; {wall:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
