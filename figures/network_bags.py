r"""Bags as pumps: does a compliant bag at a tube's front restore waves longer than λ_lin?

What it shows
    The paper speculates that the bags at Physarum's growing fronts act as pumps, like
    the imposed-flow ends of its Fig 5, which let a tube carry waves longer than λ_lin.
    Here a tube of length L (a path network of one edge) has a sealed far end and, at
    its front, one of: a sealed end (the control); an imposed oscillating flow (Fig 5's
    end, J_osc = 2e-13 m^3/s at the linear frequency, no net flow); a passive bag at the
    defaults (the volume of one λ_lin of tube, the wall's stiffness E, ten times the
    wall's viscosity); an active bag (three times that volume, 5 Pa, the same
    viscosity, the chemical's active stress); an active fluid bag (the same with the
    wall's own viscosity, ten times less).  Per end and length: the network wave
    size (:func:`simulate.runs.network_analysis.network_wave_size`, the tube's wave
    size on a path) after 200 periods from the default noise, over seeds, and the
    share of runs whose wave is longer than 1.5 λ_lin (Wilson 95 %).  (A) wave size
    against L per end, seeds as dots and the median as a line; (B) the shares.

Command
    ``python figures/network_bags.py [--workers 1] [--seeds 20]`` runs every (end, L)
    as an ensemble into ``runs/network_bags`` (resumable, summaries only), then draws
    ``network_bags.png``/``.pdf`` and writes ``network_bags.json`` beside this script
    (``-o PATH`` elsewhere).  ``--plot-only`` redraws from the JSON; ``--quick`` (two
    seeds, 10 periods, one length) checks the plumbing for the tests.

Runtime
    Full (5 ends x 3 lengths x 20 seeds, 200 periods): 338 s for the first four
    ends with ``--workers 1`` on one core while the other was busy, then 49 s for
    the fifth on two quiet cores (2026-12-22; docs/network_waves.md).  The JSON's
    ``wall_s`` is the last command's only: a resumed run counts what it ran.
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

from figure_cli import data_path, figure_parser, require_data, write_data  # noqa: E402

#: the front's end kinds: name -> the node table of the front (TOML)
ENDS = {
    "sealed": 'end = "sealed"\n',
    "flow": 'end = "flow"\n',
    "passive bag": 'end = "bag"\n',
    "active bag": 'end = "bag"\nvolume = {volume}\nstiffness = 5.0\nactive = true\n',
    "active fluid bag": (
        'end = "bag"\nvolume = {volume}\nstiffness = 5.0\nviscosity = {eta}\nactive = true\n'
    ),
}
LENGTHS = (2.0, 4.0, 6.0)  # lambda_lin
LONG = 1.5  # a wave longer than this (lambda_lin) counts as long
SEEDS, PERIODS = 20, 200


def scene_text(end: str, length: float, volume_m3: float, eta: float = 240.0) -> str:
    """The scene of a tube of ``length`` (lambda_lin) with ``end`` at its front
    (``volume_m3`` and ``eta``, the wall's viscosity, for the active bags)."""
    text = (
        "[network]\n"
        f'edges = [{{ from = "front", to = "back", length = {length} }}]\n'
        "[network.nodes.front]\n" + ENDS[end].format(volume=volume_m3, eta=eta)
    )
    if end == "flow":
        text += '[flow]\nJ_net = 0.0\nJ_osc = 2e-13\nomega = "linear"\n'
    return text


def run_all(runs: Path, seeds: int, periods: int, lengths, workers: int, progress: bool):
    import simulate
    from simulate.runs.analysis import wilson_interval
    from stability import analyse

    spec = analyse()
    volume = 3 * np.pi * spec.parameters.a**2 * spec.lambda_lin_m  # three default bags
    rows = []
    for end in ENDS:
        for L in lengths:
            folder = runs / f"{end.replace(' ', '_')}-L{L:g}"
            folder.mkdir(parents=True, exist_ok=True)
            scene = folder / f"{folder.name}.toml"  # its name labels the progress bar
            scene.write_text(scene_text(end, L, volume, spec.parameters.eta))
            t0 = time.perf_counter()
            done = simulate.ensemble(
                scene, seeds, folder / "runs", overrides={"run.periods": periods},
                workers=workers, store="summary", progress=progress,
            )  # fmt: skip
            sizes = [s["wave_size_over_lambda_lin"] for s in done.summaries()]
            sizes = [float(x) for x in sizes if x is not None]
            long = sum(x > LONG for x in sizes)
            low, high = wilson_interval(long, len(sizes))
            rows.append({
                "end": end, "length_over_lambda_lin": L, "wave_sizes": sizes,
                "median": float(np.median(sizes)) if sizes else None,
                "long_share": long / len(sizes) if sizes else None,
                "long_interval": [low, high], "runs": len(done),
                "wall_s": time.perf_counter() - t0,
            })  # fmt: skip
            if progress:
                r = rows[-1]
                print(f"{end:12s} L = {L:g}: median {r['median']:.2f} lambda_lin, "
                      f"{long}/{len(sizes)} longer than {LONG}")  # fmt: skip
    return rows


def draw(data: dict, output: Path) -> None:
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for i, end in enumerate(ENDS):
        shift = 0.07 * (i - (len(ENDS) - 1) / 2)
        rows = [r for r in data["rows"] if r["end"] == end]
        L = [r["length_over_lambda_lin"] for r in rows]
        for r in rows:
            x = r["length_over_lambda_lin"] + shift
            a.plot([x] * len(r["wave_sizes"]), r["wave_sizes"], ".", color=f"C{i}", alpha=0.4)
        a.plot(L, [r["median"] for r in rows], "-o", color=f"C{i}", label=end)
        share = np.array([r["long_share"] for r in rows])
        lo, hi = np.array([r["long_interval"] for r in rows]).T
        x = np.array(L) + shift
        b.errorbar(x, share, yerr=[share - lo, hi - share], fmt="o", color=f"C{i}", label=end)
    a.plot([0, max(LENGTHS)], [0, max(LENGTHS)], ":", color="grey", label="λ = L")
    # the longest pattern a path's wave size reads: half a wave over the tube
    a.plot([0, max(LENGTHS)], [0, 2 * max(LENGTHS)], "--", color="grey", lw=0.8, label="λ = 2L")
    a.set(xlabel="tube length L / λ_lin", ylabel="wave size / λ_lin",
          title=f"after {data['periods']} periods, {data['seeds']} seeds")  # fmt: skip
    a.legend(fontsize=8)
    b.set(xlabel="tube length L / λ_lin", ylabel=f"share of waves > {LONG} λ_lin",
          ylim=(-0.05, 1.05), title="Wilson 95 % intervals")  # fmt: skip
    for suffix in (".png", ".pdf"):
        fig.savefig(Path(output).with_suffix(suffix), dpi=130)


def main(argv: list[str] | None = None) -> int:
    parser = figure_parser(
        __doc__, HERE / "network_bags.png",
        quick="two seeds, 10 periods, L = 2 lambda_lin (the tests)",
        runs="where the runs go (default runs/network_bags[_quick])",
        workers=True, seeds=f"seeds per end and length (default {SEEDS})",
    )  # fmt: skip
    args = parser.parse_args(argv)
    out = data_path(args.output)
    if args.plot_only:
        draw(require_data(out), args.output)
        return 0
    seeds, periods, lengths = (2, 10, (2.0,)) if args.quick else (SEEDS, PERIODS, LENGTHS)
    seeds = args.seeds or seeds
    runs = args.runs or ROOT / "runs" / ("network_bags_quick" if args.quick else "network_bags")
    t0 = time.perf_counter()
    rows = run_all(runs, seeds, periods, lengths, args.workers, not args.quiet)
    data = {"seeds": seeds, "periods": periods, "rows": rows,
            "wall_s": time.perf_counter() - t0, "command": " ".join(sys.argv)}  # fmt: skip
    write_data(out, data)
    draw(data, args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
