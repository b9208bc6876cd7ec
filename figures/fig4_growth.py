r"""Fig 4 of Julien & Alim (PNAS 2018): growing tubes, and L_lim against the growth rate.

What it shows
    (A) Fig 4: the wave size λ/λ_lin (the paper's definition, the dominant
    spatial frequency of the radius over the last ten periods,
    :mod:`simulate.runs.analysis`) of tubes grown linearly from 0.2 λ_lin to a final
    length L and run on 200 periods there, periodic (scene ``fig4_growth``) and
    closed (``fig4_growth_closed``), one point per run; λ_lin, λ = L and the
    continuation's scaling limit L_lim = 6.254 λ_lin (``docs/travelling_waves.md``)
    drawn.  (B) L_lim from growth: a periodic tube grown without stopping at
    several rates; the length at which the single wave splits (its dominant
    mode leaves 1) against the rate, with the delayed-bifurcation law
    L_split − L_lim ∝ rate^(1/2).  (C) For those runs, the deviation from a
    travelling wave (:func:`tw_residual`) against L: it decays while the wave
    is stable and grows past L_lim.

Protocol (``docs/fig4.md`` gives the measurements behind each choice)
    One growth rate for every final length, :data:`RATE` λ_lin per linear
    period (0.2 → 8 λ_lin in 390 periods), then :data:`TAIL` periods at the
    final length.  n = 8 points at 0.2 λ_lin, doubled with the length (20 to
    40 points per λ_lin); ``cutoff_fraction = 0.25``.  Periodic tubes start
    from the linear travelling mode 1 (amplitude 0.01): a radius-only noise
    start keeps only mode 1 under the cut-off at 0.2 λ_lin, a mirror-symmetric
    standing wave that the dynamics never leave (up to discretisation
    round-off), so the seed is recorded but changes nothing.  Closed tubes
    start from noise 0.01 (modes 1 and 2 pass the cut-off: not symmetric),
    seed = the run's index.

Command
    ``python figures/fig4_growth.py [--workers 2]`` runs (or completes: one JSON
    per run in ``runs/fig4``, a rerun skips finished runs) and writes
    ``fig4_growth.json``, ``.png`` and ``.pdf`` beside this script;
    ``--plot-only`` redraws from the JSON; ``--quick`` (short, fast growth) is
    what the test runs.  Wall times: ``docs/fig4.md``.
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
from growth_runs import (  # noqa: E402  (beside this script)
    BRANCH_END,
    L0,
    L_LIM_CONTINUATION,
    N0,
    TRAVELLING,
    delay_fit,
    rate_final_length,
    rate_row,
    run_all,
    spec,
)

#: Growth rate of Fig 4, in λ_lin per linear period.
RATE = 0.02
#: Periods at the final length (the paper: "roughly 200").
TAIL = 200


def protocol(quick: bool) -> dict:
    """Final lengths, rates and run lengths of the full or quick figure."""
    if quick:
        return {
            "rate": 0.2,
            "tail": 5,
            "periodic": [0.6, 1.0],
            "closed": [0.6, 1.0],
            "closed_seeds": [0],
            "rates": [0.4, 0.2],
            "rate_final": 1.2,
            "rate_tail": 2,
        }
    return {
        "rate": RATE,
        "tail": TAIL,
        "periodic": [0.5, 1, 2, 3, 4, 5, 6, 6.25, 6.5, 6.75, 7, 7.5, 8, 9],
        "closed": [0.5, 1, 1.5, 2, 3, 4, 5, 6, 7, 8, 9],
        "closed_seeds": [0, 1],
        "rates": [0.016, 0.008, 0.004, 0.002],
        "rate_final": None,  # per rate: growth_runs.rate_final_length
        "rate_tail": 20,
    }


def fig4_specs(proto: dict) -> list[dict]:
    """The Fig 4 runs: periodic (travelling start) and closed (noise) final lengths."""
    out = [
        spec("fig4", "periodic", L, proto["rate"], proto["tail"], 0, TRAVELLING)
        for L in proto["periodic"]
    ]
    for s in proto["closed_seeds"]:
        out += [
            spec("fig4", "closed", L, proto["rate"], proto["tail"], i + 100 * s)
            for i, L in enumerate(proto["closed"])
        ]
    return out


def rate_specs(proto: dict) -> list[dict]:
    """Periodic tubes grown past L_lim at each rate of the protocol."""
    return [spec("rate", "periodic", proto["rate_final"] or rate_final_length(r), r,
                 proto["rate_tail"], 0, TRAVELLING) for r in proto["rates"]]  # fmt: skip


def row(rec: dict) -> dict:
    """The figure JSON's entry of one Fig 4 run (the keys other scripts read)."""
    s = rec["spec"]
    keep = (
        "status",
        "message",
        "wave_size_over_lambda_lin",
        "n_waves",
        "pattern",
        "max_abs_eps",
        "osc_speed_um_per_s",
        "net_speed_um_per_s",
        "max_speed_um_per_s",
        "p99_speed_um_per_s",
        "period_s_measured",
        "split",
        "wall_s",
    )
    return {
        "name": s["name"],
        "boundary": s["boundary"],
        "final_length_over_lambda_lin": s["final"],
        "growth_rate_lambda_per_period": s["rate"],
        "seed": s["seed"],
        "initial": "travelling mode 1" if s["boundary"] == "periodic" else "noise 0.01",
        "tail_periods": s["cost"] - (s["final"] - L0) / s["rate"],
        **{k: rec.get(k) for k in keep},
    }


def plot(data: dict, out: Path) -> list[Path]:
    """The three panels; the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6), constrained_layout=True)
    ax = axes[0]
    for b, mk, col, lab in (("periodic", "o", "C0", "periodic"), ("closed", "D", "C3", "closed")):
        pts = [r for r in data["runs"] if r["boundary"] == b and r["status"] == "ok"]
        ax.plot(
            [r["final_length_over_lambda_lin"] for r in pts],
            [r["wave_size_over_lambda_lin"] for r in pts],
            mk,
            color=col,
            mfc="none",
            label=lab,
        )
    top = max([r["final_length_over_lambda_lin"] for r in data["runs"]] + [1])
    ax.plot([0, top], [0, top], color="0.7", lw=0.8, label="λ = L")
    ax.axhline(1, color="k", ls=":", lw=1, label="λ_lin")
    ax.axvline(L_LIM_CONTINUATION, color="C0", lw=1, label="L_lim (continuation)")
    ax.set_xlabel("final length L / λ_lin")
    ax.set_ylabel("wave size λ / λ_lin")
    p = data["protocol"]
    ax.set_title(
        f"A  grown from {L0} λ_lin at {p['rate']:g} λ_lin/period, {p['tail']:g} periods at L",
        fontsize=9,
    )
    ax.legend(fontsize=7)

    rows = [r for r in data["L_lim_vs_rate"] if r["status"] == "ok"]
    ax = axes[1]
    for r in rows:
        if r["L_split_over_lambda_lin"] is None:
            continue
        x, y = r["growth_rate_lambda_per_period"], r["L_split_over_lambda_lin"] - L_LIM_CONTINUATION
        ax.loglog(x, y, "o" if r["split_during_growth"] else "^", color="C0")
        ax.annotate(
            f"{r['n_waves_after']} waves",
            (x, y),
            fontsize=7,
            xytext=(4, -10),
            textcoords="offset points",
        )
    fit = data.get("delay_fit")
    if fit:
        v = np.geomspace(
            min(r["growth_rate_lambda_per_period"] for r in rows),
            max(r["growth_rate_lambda_per_period"] for r in rows),
            20,
        )
        ax.loglog(
            v,
            fit["C_per_sqrt_rate"] * np.sqrt(v) + fit["L_lim_intercept"] - L_LIM_CONTINUATION,
            "k--",
            lw=1,
            label=f"fit L_lim + C√v: L_lim = {fit['L_lim_intercept']:.2f}"
            f" ± {fit['L_lim_intercept_se']:.2f}",
        )
        ax.legend(fontsize=7)
    ax.axhline(BRANCH_END - L_LIM_CONTINUATION, color="0.6", ls=":", lw=1)
    ax.set_xlabel("growth rate v [λ_lin / period]")
    ax.set_ylabel("L_split − 6.254 [λ_lin]")
    ax.set_title("B  where the single wave splits (dotted: branch end)", fontsize=9)

    ax = axes[2]
    for i, r in enumerate(rows):
        h = r["history"]
        L, res = np.array(h["L_over_lambda_lin"]), np.array(h["tw_residual"], dtype=float)
        ax.semilogy(
            L,
            res,
            color=plt.cm.viridis(i / max(1, len(rows) - 1)),
            lw=0.8,
            label=f"v = {r['growth_rate_lambda_per_period']:g}",
        )
    ax.axvline(L_LIM_CONTINUATION, color="C0", lw=1)
    ax.axvline(BRANCH_END, color="0.6", ls=":", lw=1)
    ax.set_xlabel("L / λ_lin (growing)")
    ax.set_ylabel("deviation from a travelling wave")
    ax.set_title("C  travelling-wave residual per period", fontsize=9)
    ax.legend(fontsize=7)
    fig.suptitle(
        "Fig 4: growing tubes (periodic: spectral, closed: finite volumes; n = 8 at "
        "0.2 λ_lin, doubling), and L_lim against the growth rate",
        fontsize=10,
    )
    from stability.figure_io import save_png_and_pdf

    return save_png_and_pdf(fig, out.with_suffix(".png"), dpi=150)


def main(argv: list[str] | None = None) -> int:
    """Run (unless ``--plot-only``), write the JSON, draw the figure."""
    parser = figure_parser(
        __doc__,
        HERE / "fig4_growth.png",
        quick="short runs, fast growth",
        runs="run cache (runs/fig4[_quick])",
        workers=True,
    )
    parser.add_argument("--only", choices=("fig4", "rate"), help="run one part only")
    args = parser.parse_args(argv)
    path = data_path(args.output)
    if args.plot_only:
        data = require_data(path)
    else:
        proto = protocol(args.quick)
        runs = args.runs or ROOT / "runs" / ("fig4_quick" if args.quick else "fig4")
        parts = {"fig4": fig4_specs(proto), "rate": rate_specs(proto)}
        specs = [s for k, v in parts.items() if args.only in (None, k) for s in v]
        start = time.perf_counter()
        recs = {
            r["spec"]["name"]: r
            for r in run_all(specs, runs, workers=args.workers, progress=not args.quiet)
        }
        from simulate import machine

        get = [recs.get(s["name"]) or {"spec": s, "status": "missing"} for s in parts["fig4"]]
        rates = [
            rate_row(recs.get(s["name"]) or {"spec": s, "status": "missing"}) for s in parts["rate"]
        ]
        data = {
            "figure": "Fig 4: wave size of growing tubes; L_lim against the growth rate",
            "protocol": proto
            | {
                "initial_length_over_lambda_lin": L0,
                "n_initial": N0,
                "cutoff_fraction": 0.25,
                "window_periods": 10,
            },
            "L_lim_continuation_over_lambda_lin": L_LIM_CONTINUATION,
            "branch_end_over_lambda_lin": BRANCH_END,
            "runs_dir": str(runs),
            "wall_s_this_call": round(time.perf_counter() - start, 1),
            "run_wall_s_sum": round(sum(r.get("wall_s") or 0 for r in recs.values()), 1),
            "machine": machine(),
            "runs": [row(r) for r in get],
            "L_lim_vs_rate": rates,
        }
        data["delay_fit"] = delay_fit(rates)
        write_data(path, data)
    paths = plot(data, args.output)
    for r in data["runs"]:
        print(
            f"{r['boundary']:8s} L = {r['final_length_over_lambda_lin']:5.2f}  "
            f"λ/λ_lin = {r.get('wave_size_over_lambda_lin') or float('nan'):.3f}  "
            f"n = {r.get('n_waves')}  {r['status']}"
        )
    for r in data["L_lim_vs_rate"]:
        print(
            f"rate {r['growth_rate_lambda_per_period']:g}: split at {r['L_split_over_lambda_lin']}"
            f" into {r['n_waves_after']}"
        )
    print(f"wrote {', '.join(map(str, paths))} and {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
