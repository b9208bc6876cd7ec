r"""The tube inside the network: a ring is Fig 3's periodic tube, a path with a flow end Fig 5's.

What it shows
    (Top) For rings of L = 2, 3, 4 λ_lin: the share of each Fig 3 pattern class
    (:func:`simulate.runs.analysis.classify_pattern`, last ten of 200 periods)
    over an ensemble of ring networks (generator ``ring``, one edge from a node
    to itself; the network engine at its default 64 cells per λ_lin, noise
    0.01 drawn on the network's basis) beside an ensemble of periodic tubes
    (scene ``fig3`` at that length, finite differences at the same 64 points per
    λ_lin, noise 0.01 on the tube's 32 Fourier modes per 2 λ_lin), each with
    Wilson 95 % intervals; the table in the JSON holds the difference of the
    shares with Newcombe's 95 % interval
    (:func:`simulate.runs.analysis.share_difference_interval`).  At L = 2 the
    JSON also compares the rings with the published Fig 3 ensemble
    (``fig3_patterns.json``: 300 seeds at 128 points per λ_lin).
    (Bottom) Fig 5's tube (L = 3 λ_lin, flux J_net + J_osc cos ωt imposed at
    z = 0, radius held at z = L, 80 periods) beside a path network of one edge
    with a ``flow`` end and a ``closed`` end, at four points of Fig 5's map: the
    mean wave size (the tube's definition, read on the path through
    :func:`simulate.runs.network_analysis.tube_frames`) with Welch's 95 %
    interval of the difference
    (:func:`simulate.runs.analysis.mean_difference_interval`).

Command
    ``python figures/network_tube_check.py [--seeds 200] [--flow-seeds 20] [--workers W]`` runs
    the ensembles into ``runs/network_tube_check`` (:func:`simulate.ensemble`:
    resumable; the rings' and tubes' summaries only, the paths' and Fig 5
    tubes' last ten periods), writes ``network_tube_check.json`` and draws
    ``network_tube_check.png``/``.pdf`` beside this script.  ``--plot-only``
    redraws from the JSON; ``--quick`` (L = 2 only, 4 seeds, 15 periods; two
    flow points, 2 seeds) checks the plumbing for the tests.

Runtime
    The full run (1360 runs) took 1049 s with ``--workers 1`` on one core
    shared throughout with another run (2026-12-22; the runs' own wall times sum
    to 961 s); ``--quick`` 21 s.  ``wall_s`` in the JSON,
    ``docs/network_waves.md``.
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

LENGTHS = (2.0, 3.0, 4.0)
SEEDS = 200
#: Fig 5's map points (J_net, J_osc) [m^3/s]: no flow, oscillating only, net only, both.
FLOW_POINTS = ((0.0, 0.0), (0.0, 6e-13), (2e-13, 0.0), (2e-13, 6e-13))
FLOW_SEEDS = 20
CELLS_PER_LAMBDA = 64  # the network's default; the tubes run at the same resolution
RTOL = 1e-4  # the fig3 scene's

RING = """# a ring of one edge: the periodic tube of L = {L} lambda_lin as a network
[network]
generator = "ring"
length = {L}
segments = 1
[initial]
noise = 0.01
seed = 0
[run]
periods = {periods}
[numerics]
rtol = {rtol}
"""

PATH = """# Fig 5's tube as a network: one edge of 3 lambda_lin, flux imposed at "in", "out" held
[network]
edges = [{{ from = "in", to = "out", length = 3.0 }}]
[network.nodes.in]
end = "flow"
[network.nodes.out]
end = "closed"
[flow]
J_net = 0.0
J_osc = 0.0
omega = "linear"
[initial]
noise = 0.01
seed = 0
[run]
periods = {periods}
"""


def scene_file(directory: Path, name: str, text: str) -> Path:
    """Write a scene the ensembles run (kept beside them, so the runs name it)."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}.toml"
    path.write_text(text)
    return path


def run_rings(lengths, seeds, periods, runs: Path, progress: bool, workers: int = 1) -> None:
    """For each length, an ensemble of rings and one of periodic tubes (summaries)."""
    import simulate

    for L in lengths:
        ring = scene_file(runs, f"ring-{L:g}", RING.format(L=L, periods=periods, rtol=RTOL))
        common = dict(seeds=range(seeds), workers=workers, store="summary", progress=progress)
        simulate.ensemble(ring, directory=runs / f"ring-{L:g}", **common)
        n = round(CELLS_PER_LAMBDA * L)
        tube = [f"tube.length={L}", 'numerics.method="fd"', f"numerics.n={n}",
                f"run.periods={periods}"]  # fmt: skip
        simulate.ensemble("fig3", directory=runs / f"tube-{L:g}", overrides=tube, **common)


def run_flows(points, seeds, periods, runs: Path, progress: bool, workers: int = 1) -> None:
    """At each (J_net, J_osc), the flow path and Fig 5's tube (last ten periods kept)."""
    import simulate

    path = scene_file(runs, "flow-path", PATH.format(periods=periods))
    n = round(3 * CELLS_PER_LAMBDA)
    common = dict(seeds=range(seeds), workers=workers, store="last:10", progress=progress)
    for i, (jn, jo) in enumerate(points):
        flow = [f"flow.J_net={jn}", f"flow.J_osc={jo}"]
        simulate.ensemble(path, directory=runs / f"path-{i}", overrides=flow, **common)
        tube = [*flow, f"numerics.n={n}", f"run.periods={periods}"]
        simulate.ensemble("fig5_flow", directory=runs / f"fig5-{i}", overrides=tube, **common)


def class_table(ring: list, tube: list) -> list[dict]:
    """Per class: both ensembles' counts, shares and Wilson intervals, the difference
    of the shares (ring - tube) with Newcombe's interval, and whether it holds 0."""
    from simulate import PATTERNS
    from simulate.runs.analysis import share_difference_interval, wilson_interval

    rows = []
    for name in PATTERNS:
        k1, k2 = ring.count(name), tube.count(name)
        d, lo, hi = share_difference_interval(k1, len(ring), k2, len(tube))
        rows.append(
            {
                "class": name,
                "ring": [k1, len(ring), k1 / len(ring), *wilson_interval(k1, len(ring))],
                "tube": [k2, len(tube), k2 / len(tube), *wilson_interval(k2, len(tube))],
                "difference": d,
                "newcombe95": [lo, hi],
                "agrees": bool(lo <= 0.0 <= hi),
            }
        )
    return rows


def homogeneity(ring: list, tube: list) -> dict:
    """One test over all classes: Fisher-free chi-square of the 2 x classes table
    (classes empty in both dropped), its p-value."""
    from scipy.stats import chi2_contingency

    from simulate import PATTERNS

    table = np.array([[x.count(p) for p in PATTERNS] for x in (ring, tube)])
    table = table[:, table.sum(axis=0) > 0]
    if table.shape[1] < 2:
        return {"chi2": 0.0, "dof": 0, "p": 1.0}
    res = chi2_contingency(table)
    return {"chi2": float(res.statistic), "dof": int(res.dof), "p": float(res.pvalue)}


def collect_rings(lengths, runs: Path) -> list[dict]:
    import simulate

    out = []
    for L in lengths:
        ring = simulate.load_runs(runs / f"ring-{L:g}").summaries()
        tube = simulate.load_runs(runs / f"tube-{L:g}").summaries()
        rc = [r["pattern"] for r in ring if r["status"] == "ok"]
        tc = [r["pattern"] for r in tube if r["status"] == "ok"]
        rw = [r["wave_size_over_lambda_lin"] for r in ring if r["status"] == "ok"]
        tw = [r["wave_size_over_lambda_lin"] for r in tube if r["status"] == "ok"]
        from simulate.runs.analysis import mean_difference_interval

        d, lo, hi = mean_difference_interval(rw, tw)
        entry = {
            "length_over_lambda_lin": L,
            "runs": {"ring": len(rc), "tube": len(tc)},
            "failed": {"ring": len(ring) - len(rc), "tube": len(tube) - len(tc)},
            "classes": class_table(rc, tc),
            "homogeneity": homogeneity(rc, tc),
            "wave_size_mean": {
                "ring": float(np.mean(rw)),
                "tube": float(np.mean(tw)),
                "difference": d,
                "welch95": [lo, hi],
            },  # fmt: skip
        }
        if L == 2.0:
            entry["against_fig3"] = against_fig3(rc)
        out.append(entry)
    return out


def against_fig3(ring: list) -> dict | None:
    """The rings of L = 2 against the published Fig 3 ensemble (128 points per lambda_lin)."""
    from simulate import PATTERNS
    from simulate.runs.analysis import share_difference_interval

    fig3 = read_data(HERE / "fig3_patterns.json")
    if not fig3.get("probabilities"):
        return None
    n = sum(v["count"] for v in fig3["probabilities"].values())
    rows = []
    for name in PATTERNS:
        k = fig3["probabilities"][name]["count"]
        d, lo, hi = share_difference_interval(ring.count(name), len(ring), k, n)
        rows.append({"class": name, "fig3": [k, n], "difference": d, "newcombe95": [lo, hi],
                     "agrees": bool(lo <= 0.0 <= hi)})  # fmt: skip
    fig3_classes = [name for name in PATTERNS for _ in range(fig3["probabilities"][name]["count"])]
    return {"numerics": fig3.get("numerics"), "classes": rows,
            "homogeneity": homogeneity(ring, fig3_classes)}  # fmt: skip


def _sample(values: list[float]) -> dict:
    """A sample of wave sizes as the JSON holds it."""
    std = float(np.std(values, ddof=1)) if len(values) > 1 else None
    return {"runs": len(values), "mean": float(np.mean(values)), "std": std, "values": values}


def collect_flows(points, runs: Path) -> list[dict]:
    """Each point's wave sizes (the tube's definition) on the path and on the tube."""
    import simulate
    from simulate.runs.analysis import mean_difference_interval
    from simulate.runs.network_analysis import tube_frames

    out = []
    for i, (jn, jo) in enumerate(points):
        summaries = simulate.load_runs(runs / f"fig5-{i}").summaries()
        tube = [s["wave_size_over_lambda_lin"] for s in summaries if s["status"] == "ok"]
        path = []
        for r in simulate.load_runs(runs / f"path-{i}"):
            if r.status != "ok":
                continue
            sc = r.scene
            keep = r.t >= r.t[-1] - 10 * sc.period_s * (1 + 1e-9)
            frames, _ = tube_frames(sc.network, sc.numerics.cells, r.eps[keep], r.node_eps[keep])
            a = sc.parameters.a * (1 + frames)
            path.append(simulate.wave_size(a, sc.network.lengths_m[0], False) / sc.lambda_lin_m)
        d, lo, hi = mean_difference_interval(path, tube)
        out.append(
            {
                "J_net_m3_per_s": jn,
                "J_osc_m3_per_s": jo,
                "path": _sample(path),
                "tube": _sample(tube),
                "difference": d,
                "welch95": [lo, hi],
                "agrees": bool(lo <= 0.0 <= hi) if np.isfinite(lo) else None,
            }
        )
    return out


def plot(data: dict, out: Path) -> list[Path]:
    """Class shares of rings and tubes per length; Fig 5 points, path against tube."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rings = data["rings"]
    ncol = max(len(rings), 1)
    fig = plt.figure(figsize=(4.2 * ncol + 0.5, 8), constrained_layout=True)
    grid = fig.add_gridspec(2, ncol)
    short = {"one-wave": "1", "two-waves": "2", "three-waves": "3", "two-antisymmetric": "2 anti",
             "two-asymmetric": "2 asym", "other": "other"}  # fmt: skip
    for j, entry in enumerate(rings):
        ax = fig.add_subplot(grid[0, j])
        rows = entry["classes"]
        x = np.arange(len(rows))
        for off, kind, colour in ((-0.2, "ring", "C0"), (0.2, "tube", "C1")):
            p = np.array([r[kind][2] for r in rows])
            lo = np.array([r[kind][3] for r in rows])
            hi = np.array([r[kind][4] for r in rows])
            err = np.maximum([p - lo, hi - p], 0.0)
            n = entry["runs"][kind]
            label = f"{kind} network ({n})" if kind == "ring" else f"periodic tube ({n})"
            ax.bar(x + off, p, 0.4, yerr=err, color=colour, label=label, capsize=2)
        for r, xi in zip(rows, x, strict=True):
            if not r["agrees"]:
                ax.text(xi, max(r["ring"][4], r["tube"][4]) + 0.02, "*", ha="center", color="C3")
        ax.set_xticks(x, [short.get(r["class"], r["class"]) for r in rows], rotation=35, fontsize=8)
        h = entry["homogeneity"]
        ax.set_title(f"L = {entry['length_over_lambda_lin']:g} λ_lin: χ² p = {h['p']:.2f}",
                     fontsize=9)  # fmt: skip
        ax.set_ylabel("share of runs (Wilson 95 %)")
        ax.set_ylim(0, 1)
        ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[1, : max(1, ncol - 1)] if ncol > 1 else grid[1, 0])
    flows = data["flows"]
    for off, kind, colour, label in ((-0.1, "path", "C0", "path network, flow end"),
                                     (0.1, "tube", "C1", "Fig 5 tube")):  # fmt: skip
        for i, f in enumerate(flows):
            v = f[kind]["values"]
            ax.plot(np.full(len(v), i + off), v, ".", color=colour, alpha=0.4)
        means = [f[kind]["mean"] for f in flows]
        ax.plot(np.arange(len(flows)) + off, means, "s", color=colour, ms=7, label=label)
    ticks = [f"{i + 1}: J_net {f['J_net_m3_per_s']:.0e}\nJ_osc {f['J_osc_m3_per_s']:.0e}"
             for i, f in enumerate(flows)]  # fmt: skip
    ax.set_xticks(range(len(flows)), ticks, fontsize=8)
    ax.set_ylabel("wave size / λ_lin (tube's definition)")
    ax.set_title("Fig 5's tube (L = 3 λ_lin) and the path network: runs and means", fontsize=9)
    ax.legend(fontsize=8)
    if ncol > 1:
        ax = fig.add_subplot(grid[1, ncol - 1])
        d = [f["difference"] for f in flows]
        lo = [f["welch95"][0] for f in flows]
        hi = [f["welch95"][1] for f in flows]
        ax.errorbar(range(len(flows)), d, yerr=[np.subtract(d, lo), np.subtract(hi, d)],
                    fmt="o", capsize=3)  # fmt: skip
        ax.axhline(0, color="0.4", lw=0.8)
        ax.set_xticks(range(len(flows)), [str(i + 1) for i in range(len(flows))])
        ax.set_xlabel("flow point")
        ax.set_ylabel("path − tube mean wave size (Welch 95 %)")
    p = data["protocol"]
    fig.suptitle(
        f"The tube inside the network: {p['seeds']} seeds per ring/tube ensemble, "
        f"{p['periods']} periods;\n{p['flow_seeds']} seeds per flow point, "
        f"{p['flow_periods']} periods (* : Newcombe 95 % excludes 0)",
        fontsize=10,
    )
    from stability.figure_io import save_png_and_pdf

    return save_png_and_pdf(fig, out.with_suffix(".png"), dpi=120)


def main(argv: list[str] | None = None) -> int:
    """Run the ensembles (unless ``--plot-only``), write the JSON, draw."""
    parser = figure_parser(
        __doc__,
        HERE / "network_tube_check.png",
        quick="L = 2 only, 4 seeds, 15 periods; two flow points, 2 seeds",
        runs="run directory (runs/network_tube_check)",
        workers=True,
    )
    parser.add_argument("--seeds", type=int, default=None, help=f"per ring/tube ensemble ({SEEDS})")
    parser.add_argument(
        "--flow-seeds", type=int, default=None, help=f"per flow point ({FLOW_SEEDS})"
    )
    args = parser.parse_args(argv)
    if args.plot_only:
        data = require_data(data_path(args.output))
        print(f"wrote {', '.join(map(str, plot(data, args.output)))}")
        return 0
    lengths = [2.0] if args.quick else list(LENGTHS)
    points = [FLOW_POINTS[0], FLOW_POINTS[3]] if args.quick else list(FLOW_POINTS)
    seeds = args.seeds or (4 if args.quick else SEEDS)
    flow_seeds = args.flow_seeds or (2 if args.quick else FLOW_SEEDS)
    periods, flow_periods = (15, 15) if args.quick else (200, 80)
    runs = args.runs or ROOT / "runs" / (
        "network_tube_check_quick" if args.quick else "network_tube_check"
    )
    start = time.perf_counter()
    run_rings(lengths, seeds, periods, runs, not args.quiet, args.workers)
    wall_rings = time.perf_counter() - start
    run_flows(points, flow_seeds, flow_periods, runs, not args.quiet, args.workers)
    wall = time.perf_counter() - start
    from simulate import machine

    data = {
        "figure": "The tube inside the network: rings against Fig 3, a flow path against Fig 5",
        "protocol": {
            "lengths": lengths,
            "seeds": seeds,
            "periods": periods,
            "cells_per_lambda": CELLS_PER_LAMBDA,
            "rtol": RTOL,
            "flow_points": points,
            "flow_seeds": flow_seeds,
            "flow_periods": flow_periods,
        },  # fmt: skip
        "runs_dir": str(runs),
        "wall_s": wall,
        "wall_s_rings": wall_rings,
        "machine": machine(),
        "rings": collect_rings(lengths, runs),
        "flows": collect_flows(points, runs),
    }
    path = write_data(data_path(args.output), data)
    paths = plot(data, args.output)
    for e in data["rings"]:
        bad = [r["class"] for r in e["classes"] if not r["agrees"]]
        h = e["homogeneity"]["p"]
        L = e["length_over_lambda_lin"]
        print(f"L = {L:g}: runs {e['runs']}, chi2 p = {h:.3f}, shares differ: {bad or 'none'}")
        for r in e["classes"]:
            lo, hi = r["newcombe95"]
            ring, tube = r["ring"][2], r["tube"][2]
            print(f"   {r['class']:18s} ring {ring:.3f} tube {tube:.3f} [{lo:+.3f}, {hi:+.3f}]")
    for f in data["flows"]:
        lo, hi = f["welch95"]
        jn, jo = f["J_net_m3_per_s"], f["J_osc_m3_per_s"]
        pm, tm = f["path"]["mean"], f["tube"]["mean"]
        print(f"flow {jn:.0e}/{jo:.0e}: path {pm:.3f} tube {tm:.3f} [{lo:+.3f}, {hi:+.3f}]")
    print(f"wrote {', '.join(map(str, paths))} and {path}; {wall:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
