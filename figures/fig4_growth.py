r"""Fig 4 of Julien & Alim (PNAS 2018): growing tubes, L_lim against the growth rate,
and the number of waves after the split against the noise.

What it shows
    (A) Fig 4: the wave size λ/λ_lin (the paper's definition, the dominant
    spatial frequency of the radius over the last ten periods,
    :mod:`simulate.runs.analysis`) of tubes grown linearly from 0.2 λ_lin to a final
    length L and run on 200 periods there, periodic (scene ``fig4_growth``,
    :data:`SEEDS` seeds per length) and closed (``fig4_growth_closed``), one
    point per run; λ_lin, λ = L and the continuation's scaling limit
    L_lim = 6.254 λ_lin (``docs/travelling_waves.md``) drawn.  (B) L_lim from
    growth: a periodic tube grown without stopping at several rates; the length
    at which the single wave splits (its dominant mode leaves 1) against the
    rate, with the delayed-bifurcation law L_split − L_lim ∝ rate^(1/2).  (C)
    For those runs, the deviation from a travelling wave (:func:`tw_residual`)
    against L: it decays while the wave is stable and grows past L_lim.  (D) The
    number of waves after the split: the wave grown to 6 λ_lin (stable, below
    L_lim) is saved and grown on to 9 λ_lin from that state plus noise of
    standard deviation 1e-5 to 1e-2 on both fields (:data:`STUDY`), against that
    amplitude; beside it the splits of the Fig 4 runs of (A).

Protocol (``docs/fig4.md`` gives the measurements behind each choice)
    One growth rate for every final length, :data:`RATE` λ_lin per linear
    period (0.2 → 8 λ_lin in 390 periods), then :data:`TAIL` periods at the
    final length.  n = 8 points at 0.2 λ_lin, doubled with the length (20 to
    40 points per λ_lin); ``cutoff_fraction = 0.25``.  Periodic tubes start
    from the linear travelling mode 1 (amplitude 0.01) plus noise of standard
    deviation :data:`NOISE` on ε *and* c (``[initial] added_noise``), seeds 0 to
    7: a radius-only noise start keeps only mode 1 under the cut-off at
    0.2 λ_lin, a mirror-symmetric standing wave that the dynamics never leave
    (up to discretisation round-off); the added noise on both fields is not
    symmetric, but under the cut-off it too lives on mode 1 alone at 0.2 λ_lin.
    Closed tubes start from noise 0.01 (modes 1 and 2 pass the cut-off: not
    symmetric), seed = the run's index (+ 100 for the second seed).  The noise
    study (D) starts from the saved state (``[initial] state``) of the
    noise-free travelling start grown to 6 λ_lin, with noise on its first 32
    modes (all kept by the cut-off there) and 256 points.

Command
    ``python figures/fig4_growth.py [--workers 2] [--seeds 8]`` runs (or
    completes: one JSON per run in ``runs/fig4``, a rerun skips finished runs;
    the seeds of one length run as one batch) and writes ``fig4_growth.json``,
    ``.png`` and ``.pdf`` beside this script; ``--only fig4|rate|noise`` runs
    one part; ``--plot-only`` redraws from the JSON; ``--quick`` (short, fast
    growth, 2 seeds) is what the test runs.  Wall times: ``docs/fig4.md``.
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

from fig4_noise import (  # noqa: E402  (beside this script)
    added_noise_of,
    base_spec,
    delay_vs_noise,
    distributions,
    plot_noise_study,
    study_row,
    study_specs,
)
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
#: Seeds per periodic final length, and the noise added on both fields on top of
#: the travelling start (``[initial] added_noise``), its standard deviation.
SEEDS, NOISE = 8, 0.01
#: The noise study: the wave grown to ``start`` λ_lin (stable, below L_lim) is saved,
#: then grown on to ``final`` from that state plus noise of each amplitude on both
#: fields (``[initial] state`` with ``added_noise``), ``seeds`` seeds per amplitude
#: (one run without noise: the integration error alone seeds the split).
STUDY = {
    "start": 6.0,
    "final": 9.0,
    "tail": 20,
    "n": 256,
    "noise_modes": 32,
    "amplitudes": [1e-5, 1e-4, 1e-3, 1e-2],
    "seeds": 8,
}


def protocol(quick: bool, *, seeds: int | None = None) -> dict:
    """Final lengths, rates, seeds and run lengths of the full or quick figure;
    ``seeds`` replaces the number of seeds per periodic length and per amplitude."""
    if quick:
        proto = {
            "rate": 0.2,
            "tail": 5,
            "periodic": [0.6, 1.0],
            # one seed: a length's seeds, the study's base run (it joins the
            # 0.6 lambda_lin seeds) and the study's runs are then batches of two
            # on every grid, not of two and three (two batched programs fewer
            # to compile, ~20 of the quick run's ~55 s)
            "seeds": 1,
            "noise": NOISE,
            "closed": [0.6, 1.0],
            "closed_seeds": [0],
            "rates": [0.4, 0.2],
            "rate_final": 1.2,
            "rate_tail": 2,
            "study": STUDY | {"start": 0.6, "final": 1.0, "tail": 2, "n": 16,
                              "noise_modes": 4, "amplitudes": [1e-3], "seeds": 1},
        }  # fmt: skip
    else:
        proto = {
            "rate": RATE,
            "tail": TAIL,
            "periodic": [0.5, 1, 2, 3, 4, 5, 6, 6.25, 6.5, 6.75, 7, 7.5, 8, 9],
            "seeds": SEEDS,
            "noise": NOISE,
            "closed": [0.5, 1, 1.5, 2, 3, 4, 5, 6, 7, 8, 9],
            "closed_seeds": [0, 1],
            "rates": [0.016, 0.008, 0.004, 0.002],
            "rate_final": None,  # per rate: growth_runs.rate_final_length
            "rate_tail": 20,
            "study": dict(STUDY),
        }
    if seeds:
        proto["seeds"] = seeds
        proto["study"]["seeds"] = seeds
    return proto


def noisy_start(noise: float) -> tuple[str, ...]:
    """The travelling mode 1 with ``noise`` on ε and c on top (three noise modes: what
    the 8-point first grid resolves; under the cut-off only mode 1 is kept)."""
    return (*TRAVELLING, f"initial.added_noise={noise!r}", "initial.noise_modes=3")


def fig4_specs(proto: dict) -> list[dict]:
    """The Fig 4 runs: periodic (travelling start plus noise, ``seeds`` seeds per
    final length) and closed (noise) final lengths."""
    noise = proto["noise"]
    out = [
        spec("fig4", "periodic", L, proto["rate"], proto["tail"], seed, noisy_start(noise),
             f"an{noise:g}")
        for L in proto["periodic"]
        for seed in range(proto["seeds"])
    ]  # fmt: skip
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
        "initial": (
            f"travelling mode 1 + noise {added_noise_of(s):g} on eps and c"
            if s["boundary"] == "periodic"
            else "noise 0.01"
        ),
        "added_noise": added_noise_of(s),
        "tail_periods": s["cost"] - (s["final"] - L0) / s["rate"],
        **{k: rec.get(k) for k in keep},
    }


def plot(data: dict, out: Path) -> list[Path]:
    """The four panels; the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, grid = plt.subplots(2, 2, figsize=(13, 9), constrained_layout=True)
    axes = grid.ravel()
    ax = axes[0]
    p = data["protocol"]
    seeds = max(1, p.get("seeds", 1))
    for b, mk, col, lab in (("periodic", "o", "C0", "periodic"), ("closed", "D", "C3", "closed")):
        pts = [r for r in data["runs"] if r["boundary"] == b and r["status"] == "ok"]
        # seeds side by side (± 0.12 λ_lin), so that equal outcomes stay countable; a
        # closed run's seed is its length's index + 100 x its seed set
        rank = [r["seed"] if b == "periodic" else r["seed"] // 100 for r in pts]
        count = seeds if b == "periodic" else len(p["closed_seeds"])
        jitter = [0.24 * (k / (count - 1) - 0.5) if count > 1 else 0 for k in rank]
        ax.plot(
            [r["final_length_over_lambda_lin"] + j for r, j in zip(pts, jitter, strict=True)],
            [r["wave_size_over_lambda_lin"] for r in pts],
            mk,
            color=col,
            mfc="none",
            ms=4,
            label=lab,
        )
    top = max([r["final_length_over_lambda_lin"] for r in data["runs"]] + [1])
    ax.plot([0, top], [0, top], color="0.7", lw=0.8, label="λ = L")
    ax.axhline(1, color="k", ls=":", lw=1, label="λ_lin")
    ax.axvline(L_LIM_CONTINUATION, color="C0", lw=1, label="L_lim (continuation)")
    ax.set_xlabel("final length L / λ_lin")
    ax.set_ylabel("wave size λ / λ_lin")
    ax.set_title(
        f"A  grown from {L0} λ_lin at {p['rate']:g} λ_lin/period, {p['tail']:g} periods at L; "
        f"periodic: {seeds} seeds, noise {p.get('noise', 0):g} on ε and c",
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

    plot_noise_study(axes[3], data)
    fig.suptitle(
        "Fig 4: growing tubes (periodic: spectral, closed: finite volumes; n = 8 at "
        "0.2 λ_lin, doubling), L_lim against the growth rate, and the split against the noise",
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
        seeds=f"seeds per periodic length and per noise amplitude ({SEEDS}; quick: 1)",
    )
    parser.add_argument("--only", choices=("fig4", "rate", "noise"), help="run one part only")
    args = parser.parse_args(argv)
    path = data_path(args.output)
    if args.plot_only:
        data = require_data(path)
    else:
        proto = protocol(args.quick, seeds=args.seeds)
        runs = args.runs or ROOT / "runs" / ("fig4_quick" if args.quick else "fig4")
        base = base_spec(proto, runs)
        parts = {"fig4": fig4_specs(proto), "rate": rate_specs(proto), "noise": [base]}
        specs = [s for k, v in parts.items() if args.only in (None, k) for s in v]
        start = time.perf_counter()
        progress = not args.quiet

        def records(todo: list[dict]) -> dict:
            done = run_all(todo, runs, workers=args.workers, progress=progress)
            return {r["spec"]["name"]: r for r in done}

        recs = records(specs)
        parts["noise"] = study_specs(proto, base)
        if args.only in (None, "noise") and recs.get(base["name"], {}).get("status") == "ok":
            recs |= records(parts["noise"])  # from the base run's saved state: a second round
        from simulate import machine

        def got(s):
            return recs.get(s["name"]) or {"spec": s, "status": "missing"}

        rates = [rate_row(got(s)) for s in parts["rate"]]
        runs_rows = [row(got(s)) for s in parts["fig4"]]
        study = [study_row(got(s)) for s in parts["noise"]]
        data = {
            "figure": "Fig 4: wave size of growing tubes; L_lim against the growth rate; "
            "the waves after the split against the noise",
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
            "runs": runs_rows,
            "L_lim_vs_rate": rates,
            "noise_study": study,
            "statistics": distributions(runs_rows, study),
        }
        period = next((r["period_s"] for r in recs.values() if r.get("period_s")), None)
        data["noise_delay_fit"] = delay_vs_noise(study, proto["rate"], period) if period else None
        data["delay_fit"] = delay_fit(rates)
        write_data(path, data)
    paths = plot(data, args.output)
    for d in data["statistics"]["periodic_by_length"]:
        lo, hi = d["one_wave_wilson95"]
        print(
            f"periodic L = {d['final_length_over_lambda_lin']:5.2f}: {d['one_wave']}/{d['runs']}"
            f" one wave [{lo:.2f}, {hi:.2f}], waves {d['n_waves']}, after split "
            f"{d['n_waves_after_split']}"
        )
    for r in (r for r in data["runs"] if r["boundary"] == "closed"):
        print(
            f"closed   L = {r['final_length_over_lambda_lin']:5.2f}  "
            f"λ/λ_lin = {r.get('wave_size_over_lambda_lin') or float('nan'):.3f}  "
            f"n = {r.get('n_waves')}  {r['status']}"
        )
    for r in data["L_lim_vs_rate"]:
        print(
            f"rate {r['growth_rate_lambda_per_period']:g}: split at {r['L_split_over_lambda_lin']}"
            f" into {r['n_waves_after']}"
        )
    for d in data["statistics"]["study_by_amplitude"]:
        print(
            f"noise {d['added_noise']:g}: {d['split']}/{d['runs']} split, median at "
            f"{d['L_split_median']}, waves after {d['n_waves_after_split']}"
        )
    print(f"split delay against the noise: {data.get('noise_delay_fit')}")
    print(f"wrote {', '.join(map(str, paths))} and {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
