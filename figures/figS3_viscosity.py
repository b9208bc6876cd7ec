r"""Fig S3 of Julien & Alim (PNAS 2018): the viscosity μ moves λ_lin, L_lim and n.

What it shows
    (A) λ_lin against μ from the exact dispersion relation (:mod:`stability`),
    with the paper's μ^(−1/4).  (B) L_lim against μ: where the single wave of a
    periodic tube grown at one slow rate (:data:`RATE` λ_lin per linear period,
    both of that μ; the protocol of ``fig4_growth.py``'s L_lim runs) splits,
    and the continuation's L_lim (``figures/travelling_waves.json``, or the
    table of ``docs/travelling_waves.md``), each with its fitted exponent
    against the paper's −0.51.  (C) n = L_lim/λ_lin against μ, and the number
    of waves the single wave split into.

Command
    ``python figures/figS3_viscosity.py [--workers 2]`` runs (or completes) the
    growing tubes into ``runs/fig4`` (shared with Fig 4: μ = 1.5 mPa s is Fig
    4's run at the same rate) and writes ``figS3_viscosity.json``, ``.png`` and
    ``.pdf`` beside this script; ``--plot-only`` redraws from the JSON;
    ``--quick`` (two μ, fast growth, no split) is what the test runs.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import growth_runs as fig4  # noqa: E402  (the run machinery of Fig 4, beside this script)
from figure_cli import data_path, figure_parser, require_data, write_data  # noqa: E402

#: Growth rate of the L_lim runs [λ_lin per linear period, of each μ].
RATE = 0.008
#: Viscosities of the growing tubes [Pa s].
MUS = [0.5e-3, 1.0e-3, 1.5e-3, 3.0e-3, 4.5e-3]
#: The continuation (docs/travelling_waves.md, 32 points per λ_lin): μ, L_lim/λ_lin, branch end.
CONTINUATION = [(0.5e-3, 8.193, 11.661), (0.75e-3, 7.413, 10.527), (1.0e-3, 6.906, 9.789),
                (1.5e-3, 6.254, 8.834), (2.25e-3, 5.663, 7.970), (3.0e-3, 5.282, 7.407),
                (4.5e-3, 4.787, 6.677)]  # fmt: skip
PAPER_EXPONENT = -0.51
#: cutoff_fraction by μ [mPa s] where 0.25 does not keep the wave's short-wave instability
#: out: at 1 mPa s the continuation's every-mode onset is 6.296 λ_lin (modes 47-48, at
#: the cut) below the long-wave 6.906 with 0.25 and 0.2, and equal to it (mode 6) with
#: 0.15.  At 0.5 mPa s no cut tried (0.25 to 0.1) removes it: the run is kept, flagged.
#: 0.15 also removes mode 1 of a 0.2 λ_lin tube, so that run starts at 0.4 λ_lin (n = 16).
CUTOFF = {"1": (0.15, 0.4, 16)}
#: A split into waves shorter than this (λ_lin) is the cut-off's ripples, not L_lim.
RIPPLE = 0.5


def continuation() -> list[dict]:
    """μ, λ_lin, L_lim/λ_lin and the branch end from the travelling-wave figure's JSON
    when it has them, else from :data:`CONTINUATION`."""
    try:
        rows = json.loads((HERE / "travelling_waves.json").read_text())["mu_dependence"]
        return [
            {
                "mu_Pa_s": r["mu_pa_s"],
                "lambda_lin_m": r["lambda_lin_m"],
                "L_lim_over_lambda_lin": r["L_lim_over_lambda_lin"],
                "branch_end_over_lambda_lin": r["branch_end_over_lambda_lin"],
            }
            for r in rows
        ]
    except (OSError, KeyError, ValueError, TypeError):
        return [
            {
                "mu_Pa_s": m,
                "lambda_lin_m": lambda_lin(m),
                "L_lim_over_lambda_lin": n,
                "branch_end_over_lambda_lin": e,
            }
            for m, n, e in CONTINUATION
        ]


def lambda_lin(mu: float) -> float:
    """λ_lin [m] at viscosity ``mu`` [Pa s], the other parameters the paper's."""
    import stability

    return stability.analyse(mu=mu).lambda_lin_m


def power_fit(x, y) -> dict:
    """Least squares of log y = a + b log x: exponent b with its standard error."""
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    A = np.stack([np.ones_like(lx), lx], axis=1)
    coef, *_ = np.linalg.lstsq(A, ly, rcond=None)
    dof = len(lx) - 2
    se = float("nan")
    if dof > 0:
        s2 = float(np.sum((ly - A @ coef) ** 2) / dof)
        se = float(np.sqrt(s2 * np.linalg.inv(A.T @ A)[1, 1]))
    return {
        "exponent": float(coef[1]),
        "exponent_se": se,
        "prefactor": float(np.exp(coef[0])),
        "points": len(lx),
    }


def protocol(quick: bool) -> dict:
    """Viscosities, rate and tails of the full or quick figure."""
    if quick:
        return {"mus": [1.0e-3, 2.0e-3], "rate": 0.4, "final": 1.2, "tail": 2, "cutoff": {}}
    return {"mus": MUS, "rate": RATE, "final": None, "tail": 20, "cutoff": CUTOFF}


def specs(proto: dict, cont: list[dict]) -> list[dict]:
    """One growing periodic tube per μ, grown past that μ's continuation L_lim."""
    out = []
    for mu in proto["mus"]:
        c = min(cont, key=lambda r: abs(np.log(r["mu_Pa_s"] / mu)))
        paper_mu = abs(mu - 1.5e-3) < 1e-12  # then Fig 4's run at this rate, shared
        bounds = () if paper_mu else (c["L_lim_over_lambda_lin"], c["branch_end_over_lambda_lin"])
        final = proto["final"] or fig4.rate_final_length(proto["rate"], *bounds)
        extra = () if paper_mu else (f"parameters.mu={mu!r}",)
        tag = "" if not extra else f"mu{mu * 1e3:g}"
        cut, l0, n0 = proto["cutoff"].get(f"{mu * 1e3:g}", (None, fig4.L0, fig4.N0))
        if cut is not None:
            extra, tag = extra + (f"numerics.cutoff_fraction={cut!r}",), f"{tag}-cut{cut:g}"
        out.append(
            fig4.spec(
                "rate",
                "periodic",
                final,
                proto["rate"],
                proto["tail"],
                0,
                fig4.TRAVELLING + extra,
                tag,
                l0=l0,
                n0=n0,
            )
        )
    return out


def plot(data: dict, out: Path) -> list[Path]:
    """The three panels; the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4), constrained_layout=True)
    th = data["theory"]
    mu = np.array([r["mu_Pa_s"] for r in th]) * 1e3
    lam = np.array([r["lambda_lin_m"] for r in th]) * 1e3
    ax = axes[0]
    ax.loglog(
        mu, lam, "-", color="C0", label=f"exact, slope {data['fits']['lambda_lin']['exponent']:.3f}"
    )
    ref = lam[np.argmin(abs(mu - 1.5))] * (mu / 1.5) ** -0.25
    ax.loglog(mu, ref, "k--", lw=0.8, label="μ^(−1/4) (paper)")
    ax.set_xlabel("μ [mPa s]")
    ax.set_ylabel("λ_lin [mm]")
    ax.set_title("A  λ_lin from the dispersion relation", fontsize=9)
    ax.legend(fontsize=7)
    grow = [r for r in data["growth"] if r.get("split_kind") == "long-wave"]
    ripples = [r for r in data["growth"] if r.get("split_kind") == "ripples"]
    cont = data["continuation"]
    ax = axes[1]
    for rows, key, mk, lab in (
        (grow, "growth", "o", f"growth, v = {data['protocol']['rate']:g}"),
        (ripples, "", "x", "growth, split by ripples at the cut-off"),
        (cont, "continuation", "s", "continuation"),
    ):
        if not rows:
            continue
        x = np.array([r["mu_Pa_s"] for r in rows]) * 1e3
        y = np.array([r["L_lim_mm"] for r in rows])
        f = data["fits"].get(key)
        extra = f", μ^{f['exponent']:.3f} ± {f['exponent_se']:.3f}" if f else ""
        ax.loglog(x, y, mk, mfc="none", label=lab + extra)
    if cont:
        m0 = np.array([r["mu_Pa_s"] for r in cont]) * 1e3
        y0 = next(r["L_lim_mm"] for r in cont if abs(r["mu_Pa_s"] - 1.5e-3) < 1e-9)
        ax.loglog(m0, y0 * (m0 / 1.5) ** PAPER_EXPONENT, "k--", lw=0.8, label="μ^(−0.51) (paper)")
    ax.set_xlabel("μ [mPa s]")
    ax.set_ylabel("L_lim [mm]")
    ax.set_title("B  scaling limit", fontsize=9)
    ax.legend(fontsize=7)
    # a decade or less on each axis: plain numbers at chosen ticks
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    for a, yticks in ((axes[0], [5, 6, 7, 8, 9, 10]), (axes[1], [20, 30, 40, 50, 60, 80])):
        for axis, ticks in ((a.xaxis, [0.5, 1, 2, 3, 4.5]), (a.yaxis, yticks)):
            axis.set_major_locator(FixedLocator(ticks))
            axis.set_major_formatter(ScalarFormatter())
            axis.set_minor_formatter(NullFormatter())
    ax = axes[2]
    for rows, key, mk, lab in (
        (grow, "L_split_over_lambda_lin", "o", "growth: L_split / λ_lin"),
        (ripples, "L_split_over_lambda_lin", "x", "growth: split by cut-off ripples"),
        (cont, "L_lim_over_lambda_lin", "s", "continuation: L_lim / λ_lin"),
        (grow, "n_waves_after", "^", "growth: waves after the split"),
    ):
        if rows:
            ax.plot(
                [r["mu_Pa_s"] * 1e3 for r in rows],
                [r[key] for r in rows],
                mk,
                mfc="none",
                label=lab,
            )
    ax.axhspan(5, 8, color="0.9", label="paper: n from 5 to 8")
    ax.set_xlabel("μ [mPa s]")
    ax.set_ylabel("n")
    ax.set_title("C  mode-multiplication factor", fontsize=9)
    ax.legend(fontsize=7)
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    for ax in axes[:2]:  # plain numbers on the log axes
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(ScalarFormatter())
            axis.set_minor_formatter(NullFormatter())
    fig.suptitle(
        "Fig S3: the viscosity varied (growing periodic tubes: spectral, n = 8 at "
        "0.2 λ_lin, travelling start)",
        fontsize=10,
    )
    from stability.figure_io import save_png_and_pdf

    return save_png_and_pdf(fig, out.with_suffix(".png"), dpi=150)


def main(argv: list[str] | None = None) -> int:
    """Run (unless ``--plot-only``), write the JSON, draw the figure."""
    parser = figure_parser(
        __doc__,
        HERE / "figS3_viscosity.png",
        quick="two viscosities, fast growth",
        runs="run cache (runs/fig4)",
        workers=True,
    )
    args = parser.parse_args(argv)
    path = data_path(args.output)
    if args.plot_only:
        data = require_data(path)
    else:
        proto = protocol(args.quick)
        runs = args.runs or ROOT / "runs" / ("figS3_quick" if args.quick else "fig4")
        cont = continuation()
        todo = specs(proto, cont)
        start = time.perf_counter()
        recs = fig4.run_all(todo, runs, workers=args.workers, progress=not args.quiet)
        growth = []
        for rec in recs:
            r = fig4.rate_row(rec)
            lam = rec.get("lambda_lin_m")
            split, first = r["L_split_over_lambda_lin"], r["first_mode_after"]
            kind = None if not split else "long-wave" if split / first >= RIPPLE else "ripples"
            mm = split * lam * 1e3 if split else None
            growth.append(r | {"lambda_lin_m": lam, "L_lim_mm": mm, "split_kind": kind})
        for c in cont:
            c["L_lim_mm"] = c["L_lim_over_lambda_lin"] * c["lambda_lin_m"] * 1e3
        mus = np.unique(np.append(np.geomspace(0.4e-3, 5e-3, 24), 1.5e-3))
        theory = [{"mu_Pa_s": float(m), "lambda_lin_m": lambda_lin(float(m))} for m in mus]
        ok = [g for g in growth if g["split_kind"] == "long-wave"]
        fits = {
            "lambda_lin": power_fit(mus, [t["lambda_lin_m"] for t in theory]),
            "continuation": power_fit([c["mu_Pa_s"] for c in cont], [c["L_lim_mm"] for c in cont]),
            "growth": power_fit([g["mu_Pa_s"] for g in ok], [g["L_lim_mm"] for g in ok])
            if len(ok) >= 3
            else None,
        }
        from simulate import machine

        start_as = {"initial_length_over_lambda_lin": fig4.L0, "n_initial": fig4.N0,
                    "start": "travelling mode 1, amplitude 0.01"}  # fmt: skip
        data = {"figure": "Fig S3: lambda_lin, L_lim and n against the viscosity",
                "protocol": proto | start_as,
                "paper_exponent": PAPER_EXPONENT, "runs_dir": str(runs),
                "wall_s_this_call": round(time.perf_counter() - start, 1),
                "run_wall_s_sum": round(sum(r.get("wall_s") or 0 for r in recs), 1),
                "machine": machine(), "theory": theory, "continuation": cont, "growth": growth,
                "fits": fits}  # fmt: skip
        write_data(path, data)
    paths = plot(data, args.output)
    for g in data["growth"]:
        print(
            f"mu = {g['mu_Pa_s'] * 1e3:.2f} mPa s: split at {g['L_split_over_lambda_lin']} "
            f"lambda_lin into {g['n_waves_after']}"
        )
    for k, f in data["fits"].items():
        if f:
            print(
                f"{k}: exponent {f['exponent']:.3f} +- {f['exponent_se']:.3f} ({f['points']} pts)"
            )
    print(f"wrote {', '.join(map(str, paths))} and {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
