r"""Fig 2 of Julien & Alim (PNAS 2018): wave size λ against tube length L.

What it shows
    (A-C) One point per run: the wave size λ (the inverse of the dominant spatial
    frequency of the radius, over the last ten periods; :mod:`simulate.runs.analysis`)
    against the tube length L, both in units of λ_lin, for three ends:
    (A) ``closed`` (the Methods: radius and concentration held at both ends,
    fluid free to cross them), (B) ``periodic``, and (C) ``sealed`` (no flux of
    fluid or chemical through the ends, what "closed" suggests physically).
    Drawn for reference: λ = λ_lin (dotted, with the ±25 % band), λ = L and
    λ = L/2.  (D) Per boundary and length the share of runs within 25 % of
    λ_lin, with Wilson 95 % intervals.  Each run starts from Gaussian noise of
    standard deviation 0.01 on the radius and runs :data:`PERIODS` linear
    periods with finite differences (``numerics.method = "fd"``, the paper's
    parameters otherwise) on ``numerics.n`` = 64 points per λ_lin (rounded,
    even), so the grid spacing is the same for every length; the noise is drawn
    on the first n/4 modes of the tube (``initial.noise_modes``; 32 at L = 2
    λ_lin as in the shipped scenes), so its shortest wavelength, 4 grid
    spacings, is the same for every length too.

    The JSON records every run and, per boundary, how many runs sit within
    25 % of λ_lin, how many have λ within 25 % of L or else of L/2 (the wave
    scales with the tube) and the rest, per length, over all lengths and over
    L ≥ 1.5 λ_lin (where λ_lin and L are told apart), with the share at λ_lin
    and its Wilson interval; and ``comparisons``: closed and periodic each
    against sealed over L ≥ 1.5 λ_lin (:func:`compare`: Fisher's exact test,
    Newcombe's interval of the difference, Cochran-Mantel-Haenszel by length,
    the medians and a Mann-Whitney test of the wave sizes).

Command
    ``python figures/fig2_wave_size.py [--workers 2] [--seeds 20] [--periods 200]``
    runs 12 lengths (0.5 to 4 λ_lin) x :data:`SEEDS` seeds x 3 boundaries into
    ``runs/fig2/{closed,periodic,sealed}`` (the ensemble machinery of
    :mod:`simulate.runs.ensemble`: resumable, one ``.npz`` per run holding its
    last ten periods, and an ``index.json``; the seeds of a length are
    integrated together), then draws ``fig2_wave_size.png``/``.pdf`` and
    writes ``fig2_wave_size.json`` beside this script (``-o PATH`` elsewhere).
    ``--plot-only`` redraws from the indices; ``--quick`` (2 lengths, 1 seed,
    12 periods, 32 points per λ_lin) checks the plumbing for the tests.

Runtime
    Full: 720 runs of 200 periods, 2146 s with ``--workers 2`` at ``nice 10``
    on two cores shared with other jobs (load 8-12, 2026-12-16, JAX engine);
    the time is in the JSON.  ``--quick`` about 10 s quiet (3 min under that
    load: compilation); ``--plot-only`` about 4 s.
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

from figure_cli import (  # noqa: E402  (beside this script)
    data_path,
    figure_parser,
    positive_int,
    read_data,
    require_data,
    write_data,
)

#: Boundary -> (shipped scene, extra overrides).
BOUNDARIES = {
    "closed": ("fig2_closed", ()),
    "periodic": ("fig2_periodic", ('numerics.method="fd"',)),
    "sealed": ("fig2_closed", ('tube.boundary="sealed"',)),
}

#: A wave size within this relative distance of a reference counts as it.
TOLERANCE = 0.25


#: The full figure's seeds per length and linear periods per run (issue 14 §4).
SEEDS, PERIODS = 20, 200


def protocol(quick: bool, *, seeds: int | None = None, periods: int | None = None) -> dict:
    """Lengths (λ_lin), seeds, periods and points per λ_lin of the full or quick figure;
    ``seeds`` (seeds 0 .. seeds-1) and ``periods`` replace the defaults."""
    if quick:
        proto = {"lengths": [1.0, 2.0], "seeds": 1, "periods": 12, "points_per_lambda": 32}
    else:
        lengths = [round(float(x), 4) for x in np.linspace(0.5, 4.0, 12)]
        proto = {"lengths": lengths, "seeds": SEEDS, "periods": PERIODS, "points_per_lambda": 64}
    proto["seeds"] = list(range(seeds or proto["seeds"]))
    proto["periods"] = periods or proto["periods"]
    return proto


def grid_points(length: float, per_lambda: int) -> int:
    """``numerics.n`` for a tube of ``length`` λ_lin: ``per_lambda`` per λ_lin, even, >= 16."""
    return max(16, 2 * int(round(per_lambda * length / 2)))


def batch(boundary: str, proto: dict):
    """The :class:`simulate.runs.ensemble.Batch` of one boundary: every length and seed."""
    from simulate.runs.ensemble import Batch, Job, scene_base

    name, extra = BOUNDARIES[boundary]
    overrides = (*extra, "initial.noise=0.01", f"run.periods={proto['periods']}")
    base, source = scene_base(name, overrides)
    jobs = []
    for i, length in enumerate(proto["lengths"]):
        n = grid_points(length, proto["points_per_lambda"])
        sets = (f"tube.length={length!r}", f"numerics.n={n}", f"initial.noise_modes={n // 4}")
        values = (("tube.length", length), ("numerics.n", n))
        jobs += [Job(f"point-{i:04d}-seed-{s:05d}", s, sets, values) for s in proto["seeds"]]
    vary = {"tube.length": list(proto["lengths"])}
    return Batch("sweep", base, source, tuple(jobs), overrides, vary)


def simulate(runs: Path, proto: dict, *, workers: int | None, progress: bool) -> float:
    """Run (or complete) the three sweeps into ``runs/BOUNDARY``; the wall time [s]."""
    from simulate.runs.ensemble import run_batch

    start = time.perf_counter()
    for boundary in BOUNDARIES:
        # the last ten periods (the summary's window) are enough to redraw and
        # re-analyse: 720 runs of 200 periods with every frame would be 3.5 GB
        run_batch(
            batch(boundary, proto),
            runs / boundary,
            workers=workers,
            store="last:10",
            progress=progress,
        )
    return time.perf_counter() - start


def classify(size: float, length: float) -> str:
    """``"lambda_lin"``, ``"L"``, ``"L/2"`` or ``"other"``: the reference ``size`` matches.

    Both in units of λ_lin; tried in that order, each within :data:`TOLERANCE`.
    """
    if abs(size - 1.0) <= TOLERANCE:
        return "lambda_lin"
    if abs(size / length - 1.0) <= TOLERANCE:
        return "L"
    if abs(2 * size / length - 1.0) <= TOLERANCE:
        return "L/2"
    return "other"


def collect(runs: Path) -> dict:
    """Per boundary: the runs of its index and the counts of :func:`classify`."""
    out = {}
    for boundary in BOUNDARIES:
        index = require_data(runs / boundary / "index.json")
        points, failed = [], []
        for e in index["runs"]:
            s = e.get("summary") or {}
            length = e["values"]["tube.length"]
            if e["status"] != "ok" or s.get("wave_size_over_lambda_lin") is None:
                failed.append({"run": e["run"], "message": e.get("message", "")})
                continue
            size = s["wave_size_over_lambda_lin"]
            points.append(
                {
                    "run": e["run"],
                    "seed": e["seed"],
                    "length_over_lambda_lin": length,
                    "n": e["values"]["numerics.n"],
                    "wave_size_over_lambda_lin": size,
                    "matches": classify(size, length),
                    "pattern": s.get("pattern"),
                    "max_abs_eps": s.get("max_abs_eps"),
                    "wall_s": e.get("wall_s"),
                }
            )

        long = [p for p in points if p["length_over_lambda_lin"] >= 1.5]
        lengths = sorted({p["length_over_lambda_lin"] for p in points})
        by_length = []
        for L in lengths:
            pts = [p for p in points if p["length_over_lambda_lin"] == L]
            by_length.append(
                {"length_over_lambda_lin": L, **counts(pts), "at_lambda_lin": share(pts)}
            )
        out[boundary] = {
            "scene": index["source"],
            "overrides": index["overrides"],
            "counts_all": counts(points),
            "counts_L_ge_1.5": counts(long),
            "at_lambda_lin_L_ge_1.5": share(long),
            "by_length": by_length,
            "failed": failed,
            "runs": points,
        }
    return out


def counts(pts: list[dict]) -> dict:
    """How many of ``pts`` each reference of :func:`classify` matched, and ``runs``."""
    c = {"lambda_lin": 0, "L": 0, "L/2": 0, "other": 0}
    for p in pts:
        c[p["matches"]] += 1
    return c | {"runs": len(pts)}


def share(pts: list[dict]) -> dict:
    """The runs of ``pts`` within :data:`TOLERANCE` of λ_lin: count, share, Wilson 95 %."""
    from simulate import wilson_interval

    k, n = sum(p["matches"] == "lambda_lin" for p in pts), len(pts)
    return {
        "at": k,
        "runs": n,
        "share": k / n if n else None,
        "wilson95": list(wilson_interval(k, n)),
    }


def compare(a: list[dict], b: list[dict]) -> dict:
    """Is the share at λ_lin of the runs ``a`` different from that of ``b``?

    ``fisher_p``: Fisher's exact test (two-sided) on the pooled 2 x 2 table;
    ``difference`` of the shares with Newcombe's interval (his method 10, from the
    two Wilson intervals); ``cmh_p``: the Cochran-Mantel-Haenszel test stratified by
    tube length (no continuity correction), which does not assume that the share is
    the same at every length.  Both groups must hold runs at the same lengths.
    The share depends on the :data:`TOLERANCE`; the wave sizes themselves do not:
    their medians and the Mann-Whitney U test (two-sided, ``mannwhitney_p``) of
    one group's sizes against the other's.
    """
    from scipy.stats import chi2, fisher_exact, mannwhitneyu

    sa, sb = share(a), share(b)
    (k1, n1), (k2, n2) = (sa["at"], sa["runs"]), (sb["at"], sb["runs"])
    fisher = fisher_exact([[k1, n1 - k1], [k2, n2 - k2]]).pvalue if n1 and n2 else None
    out = {"a": sa, "b": sb, "fisher_p": fisher, "difference": None, "newcombe95": None}
    if n1 and n2:
        (p1, (l1, u1)), (p2, (l2, u2)) = (
            (sa["share"], sa["wilson95"]),
            (sb["share"], sb["wilson95"]),
        )
        d = p1 - p2
        out["difference"] = d
        out["newcombe95"] = [
            d - ((p1 - l1) ** 2 + (u2 - p2) ** 2) ** 0.5,
            d + ((u1 - p1) ** 2 + (p2 - l2) ** 2) ** 0.5,
        ]
    # Cochran-Mantel-Haenszel over the lengths (strata)
    top = expected = variance = 0.0
    for L in sorted({p["length_over_lambda_lin"] for p in a + b}):
        x = [p["matches"] == "lambda_lin" for p in a if p["length_over_lambda_lin"] == L]
        y = [p["matches"] == "lambda_lin" for p in b if p["length_over_lambda_lin"] == L]
        n_a, n_b, m = len(x), len(y), sum(x) + sum(y)
        N = n_a + n_b
        if N < 2 or not n_a or not n_b:
            continue
        top += sum(x)
        expected += n_a * m / N
        variance += n_a * n_b * m * (N - m) / (N**2 * (N - 1))
    stat = (top - expected) ** 2 / variance if variance > 0 else None
    out["cmh_chi2"] = stat
    out["cmh_p"] = float(chi2.sf(stat, 1)) if stat is not None else None
    x, y = ([p["wave_size_over_lambda_lin"] for p in g] for g in (a, b))
    out["median_wave_size"] = [float(np.median(x)), float(np.median(y))] if x and y else None
    out["mannwhitney_p"] = float(mannwhitneyu(x, y).pvalue) if x and y else None
    return out


def comparisons(boundaries: dict) -> dict:
    """The share at λ_lin over L >= 1.5 λ_lin, closed and periodic each against sealed."""
    long = {
        b: [p for p in d["runs"] if p["length_over_lambda_lin"] >= 1.5]
        for b, d in boundaries.items()
    }
    return {
        f"{x}_vs_sealed": compare(long[x], long["sealed"])
        for x in ("closed", "periodic")
        if x in long and "sealed" in long
    }


def plot(data: dict, out: Path) -> list[Path]:
    """Three panels of runs, one per boundary, over the share at λ_lin against L;
    returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    titles = {
        "closed": "A  closed (a, c held; flux free)",
        "periodic": "B  periodic",
        "sealed": "C  sealed (no flux)",
    }
    fig = plt.figure(figsize=(13, 8), constrained_layout=True)
    grid = fig.add_gridspec(2, 3, height_ratios=[1.25, 1])
    axes = [fig.add_subplot(grid[0, i]) for i in range(3)]
    for ax in axes[1:]:
        ax.sharey(axes[0])
    lengths = data["protocol"]["lengths"]
    x = np.linspace(0, max(lengths) * 1.05, 50)
    seeds = data["protocol"]["seeds"]
    for ax, (boundary, d) in zip(axes, data["boundaries"].items(), strict=True):
        L = np.array([p["length_over_lambda_lin"] for p in d["runs"]])
        lam = np.array([p["wave_size_over_lambda_lin"] for p in d["runs"]])
        seed = np.array([p["seed"] for p in d["runs"]])
        # the seeds of one length side by side over ± 0.08 λ_lin
        jitter = 0.16 * ((seed - min(seeds)) / (len(seeds) - 1) - 0.5) if len(seeds) > 1 else 0
        ax.plot(L + jitter, lam, "o", ms=2.5, alpha=0.6, label="one run")
        ax.axhline(1.0, color="k", ls=":", lw=1, label="λ_lin")
        ax.fill_between(x, 1 - TOLERANCE, 1 + TOLERANCE, color="0.85", lw=0, zorder=0)
        ax.plot(x, x, color="C3", lw=0.8, label="λ = L")
        ax.plot(x, x / 2, color="C2", lw=0.8, ls="--", label="λ = L/2")
        c = d["counts_L_ge_1.5"]
        ax.set_title(
            f"{titles[boundary]}\nL ≥ 1.5 λ_lin, of {c['runs']}: {c['lambda_lin']} at λ_lin, "
            f"{c['L']} at L, {c['L/2']} at L/2",
            fontsize=9,
        )
        ax.set_xlabel("tube length L / λ_lin")
        ax.set_xlim(0, x[-1])
        ax.set_ylim(0, max(4.2, 1.05 * lam.max() if lam.size else 0))
    axes[0].set_ylabel("wave size λ / λ_lin")
    axes[0].legend(fontsize=8, loc="upper left")

    ax = fig.add_subplot(grid[1, :])
    offsets = {"closed": -0.03, "periodic": 0.0, "sealed": 0.03}
    for boundary, d in data["boundaries"].items():
        rows = d["by_length"]
        Ls = np.array([r["length_over_lambda_lin"] for r in rows]) + offsets.get(boundary, 0)
        share_ = np.array([r["at_lambda_lin"]["share"] for r in rows], dtype=float)
        lo, hi = np.array([r["at_lambda_lin"]["wilson95"] for r in rows]).T
        tot = d["at_lambda_lin_L_ge_1.5"]
        ax.errorbar(
            Ls,
            share_,
            yerr=[share_ - lo, hi - share_],
            fmt="o-",
            ms=4,
            capsize=2,
            lw=1,
            label=f"{boundary}: L ≥ 1.5 λ_lin {100 * tot['share']:.0f} % "
            f"[{100 * tot['wilson95'][0]:.0f}, {100 * tot['wilson95'][1]:.0f}]",
        )
    cmp_ = data.get("comparisons", {}).get("closed_vs_sealed")
    note = ""
    if cmp_ and cmp_["fisher_p"] is not None:
        note = (
            f"; closed − sealed (L ≥ 1.5): {100 * cmp_['difference']:+.0f} points "
            f"[{100 * cmp_['newcombe95'][0]:+.0f}, {100 * cmp_['newcombe95'][1]:+.0f}], "
            f"Fisher p = {cmp_['fisher_p']:.1e}"
        )
    ax.axvline(1.5, color="0.6", lw=0.8, ls=":")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlim(0, x[-1])
    ax.set_xlabel("tube length L / λ_lin")
    ax.set_ylabel(f"share within {TOLERANCE:.0%} of λ_lin")
    ax.set_title(f"D  runs at λ_lin, Wilson 95 % intervals{note}", fontsize=9)
    ax.legend(fontsize=8)
    p = data["protocol"]
    fig.suptitle(
        f"Fig 2: {len(p['seeds'])} seeds per length, noise 0.01, {p['periods']} periods, "
        f"finite differences, {p['points_per_lambda']} points per λ_lin",
        fontsize=10,
    )
    from stability.figure_io import save_png_and_pdf

    return save_png_and_pdf(fig, out.with_suffix(".png"), dpi=150)


def main(argv: list[str] | None = None) -> int:
    """Run the sweeps (unless ``--plot-only``), write the JSON, draw the figure."""
    parser = figure_parser(
        __doc__,
        HERE / "fig2_wave_size.png",
        quick="2 lengths, 1 seed, 12 periods",
        plot_only="redraw from the run indices",
        runs="run directory (runs/fig2, quick: runs/fig2_quick)",
        workers=True,
        seeds=f"seeds per length and boundary ({SEEDS}; quick: 1)",
    )
    parser.add_argument(
        "--periods", type=positive_int, default=None, help=f"linear periods per run ({PERIODS})"
    )
    args = parser.parse_args(argv)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    proto = protocol(args.quick, seeds=args.seeds, periods=args.periods)
    runs = args.runs or ROOT / "runs" / ("fig2_quick" if args.quick else "fig2")
    wall = None
    if not args.plot_only:
        wall = simulate(runs, proto, workers=args.workers, progress=not args.quiet)
    path = data_path(args.output)
    previous = read_data(path)
    from simulate import machine

    data = {
        "figure": "Fig 2: wave size against tube length",
        "protocol": proto | {"noise": 0.01, "method": "fd", "tolerance": TOLERANCE},
        "runs_dir": str(runs),
        "wall_s": wall if wall is not None else previous.get("wall_s"),
        "machine": machine(),
        "boundaries": collect(runs),
    }
    data["comparisons"] = comparisons(data["boundaries"])
    write_data(path, data)
    paths = plot(data, args.output)
    for boundary, d in data["boundaries"].items():
        print(f"{boundary}: all {d['counts_all']}, L >= 1.5 lambda_lin {d['counts_L_ge_1.5']}")
        a = d["at_lambda_lin_L_ge_1.5"]
        lo, hi = a["wilson95"]
        print(f"  at lambda_lin, L >= 1.5: {a['at']}/{a['runs']} [{lo:.3f}, {hi:.3f}]")
    for name, c in data["comparisons"].items():
        print(
            f"{name}: difference {c['difference']}, Newcombe {c['newcombe95']}, "
            f"Fisher p {c['fisher_p']}, CMH p {c['cmh_p']}"
        )
    print(f"wrote {', '.join(map(str, paths))} and {path}; simulations {wall} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
