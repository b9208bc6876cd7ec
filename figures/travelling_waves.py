"""The travelling-wave branch of a periodic tube, its k-wave states, against its length.

What it shows
    Left, the one-wave branch computed by ``simulate travelling-wave`` (the
    paper's parameters, scene ``fig3``, 64 points per λ_lin), followed from its
    short end to its long end: (a) the wave speed c, (b) the amplitude of the
    radius strain ε, (c) the leading growth rate of perturbations in the
    moving frame (neutral modes removed), for long waves (wavelength ≥ 10 a*,
    where lubrication theory holds) and for every kept mode, against L/λ_lin.
    Marked: the loss of stability to long waves (L_lim), the one to any kept
    mode, the paper's 6.6 λ_lin, and the linear neutral points of mode 1 where
    the branch ends.  Middle, the k-wave states (the wave of length L/k
    repeated, stability by Bloch blocks): (d) their leading long-wave growth
    rate against the tube length L for k = 1, 2, 3; (e) wave size against tube
    length, the stable k-wave states as segments ℓ = L/k, the band of wave
    sizes stable in any long tube (k = 24, every Bloch phase j/24) shaded,
    with Fig 4's growing-tube end states over them when
    ``figures/fig4_growth.json`` exists; (f) Fig 4's splitting length against
    the growth rate, with the continuation's L_lim (rate → 0), when that file
    has ``L_lim_vs_rate``.  Right, L_lim against the viscosity μ (log-log, with
    the fitted exponent and the paper's −0.51) and n = L_lim/λ_lin with the
    critical mode numbers.

Command
    ``OPENBLAS_NUM_THREADS=1 python figures/travelling_waves.py`` writes
    ``travelling_waves.png``, ``.pdf`` and the data ``.json`` beside this
    script (``-o PATH`` elsewhere).  ``--quick`` continues only from 0.5 to 3
    λ_lin on 32 points per λ_lin with k = 1, 2 (the plumbing, for the tests).

Runtime
    6 min of CPU on one core (25.5 min wall on the shared machine at load
    6-11): the branch from 0.158 to 8.83 λ_lin on 64 points per λ_lin with
    both bisections and the k = 1, 2, 3 bands, the long-tube band (k = 24, 32
    points per λ_lin) and the seven viscosities; ``--quick`` about 5 s of
    CPU; ``--replot`` redraws from the JSON (and re-reads Fig 4's).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small dense LAPACK: threads only contend

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from figure_cli import require_data, write_data  # noqa: E402  (beside this script)

MU = (0.5e-3, 0.75e-3, 1e-3, 1.5e-3, 2.25e-3, 3e-3, 4.5e-3)  # Pa s; the paper's is 1.5e-3


def compute(lengths: str, points_per_lambda: int, path: Path, *extra: str) -> dict:
    """Run the continuation (as ``simulate travelling-wave``) and write its JSON to ``path``."""
    import contextlib
    import io

    from simulate.commands.travelling import configure, main

    parser = argparse.ArgumentParser()
    configure(parser)
    argv = ["--lengths", lengths, "--points-per-lambda", str(points_per_lambda), "-o", str(path)]
    args = parser.parse_args([*argv, "--quiet", *extra])
    with contextlib.redirect_stdout(io.StringIO()):
        if main(args) != 0:
            raise SystemExit(1)
    return json.loads(path.read_text())


def compute_mu(path: Path) -> list[dict]:
    """L_lim for each viscosity in :data:`MU` (32 points per λ_lin, where it is converged)."""
    out = []
    for mu in MU:
        d = compute("1:14", 32, path, "--bisect-tol", "1e-5", "--set", f"parameters.mu={mu}")
        out.append(
            {
                "mu_pa_s": mu,
                "lambda_lin_m": d["lambda_lin_m"],
                "L_lim_over_lambda_lin": d["L_lim_over_lambda_lin"],
                "critical_modes": d["critical"]["modes"] if d["critical"] else None,
                "branch_end_over_lambda_lin": d["branch_end_over_lambda_lin"],
            }
        )
    path.unlink()
    return out


def read_fig4(path: Path = HERE / "fig4_growth.json") -> dict | None:
    """Fig 4's growing-tube results (``runs`` and optional ``L_lim_vs_rate``), if written."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("runs"), list) else None


def plot_waves(fig, grid, data: dict, fig4: dict | None) -> None:
    """Panels (d)-(f): the k-wave states, with Fig 4's growing tubes over them."""
    import numpy as np

    bands = {b["waves"]: b for b in data.get("waves", [])}
    d = fig.add_subplot(grid[0, 1])
    for k, b in sorted(bands.items()):
        if k > 3:
            continue
        x = [k * r["wave_size_over_lambda_lin"] for r in b["along_branch"]]
        d.plot(
            x,
            [1e3 * r["growth_rate_per_s"] for r in b["along_branch"]],
            ".-",
            ms=3,
            label=f"k = {k}",
        )
    d.axhline(0, color="k", lw=0.5)
    d.set_xlabel("tube length L / λ_lin")
    d.set_ylabel("k-wave long-wave growth [1/ks]")
    d.set_ylim(-3, 3)
    d.legend(fontsize=7)
    d.set_title("k waves of size L/k (Bloch blocks)", fontsize=9)
    e = fig.add_subplot(grid[1, 1])
    if 24 in bands and bands[24]["stable_wave_size_over_lambda_lin"]:
        for lo, hi in bands[24]["stable_wave_size_over_lambda_lin"]:
            e.axhspan(lo, hi, color="0.85", label="stable in a long tube (k = 24)")
    for k, b in sorted(bands.items()):
        if k > 3:
            continue
        for i, (lo, hi) in enumerate(b["stable_wave_size_over_lambda_lin"]):
            e.plot(
                [k * lo, k * hi],
                [lo, hi],
                "-",
                lw=3,
                color=f"C{k - 1}",
                label=f"{k} wave{'s' * (k > 1)} stable" if i == 0 else None,
            )
    if fig4:
        for boundary, marker in (("periodic", "o"), ("closed", "s")):
            rs = [
                r
                for r in fig4["runs"]
                if r.get("boundary") == boundary and r.get("wave_size_over_lambda_lin") is not None
            ]
            if rs:
                e.plot(
                    [r["final_length_over_lambda_lin"] for r in rs],
                    [r["wave_size_over_lambda_lin"] for r in rs],
                    marker,
                    mfc="none",
                    color="k",
                    ms=4,
                    label=f"Fig 4, {boundary}",
                )
    ends = [b["waves"] * x for b in bands.values() if b["waves"] <= 3
            for seg in b["stable_wave_size_over_lambda_lin"] for x in seg]  # fmt: skip
    top = max(ends + [1.0])
    L = np.linspace(0, top, 2)
    e.plot(L, L, ":", color="0.6", lw=0.7)
    e.set_xlim(0, 1.05 * top)
    e.set_ylim(0, 7)
    e.set_xlabel("tube length L / λ_lin")
    e.set_ylabel("wave size / λ_lin")
    e.legend(fontsize=6)
    f = fig.add_subplot(grid[2, 1])
    rates = (fig4 or {}).get("L_lim_vs_rate") or []
    rates = [r for r in rates if isinstance(r, dict) and r.get("L_split_over_lambda_lin")]
    if rates:
        f.semilogx(
            [r["growth_rate_lambda_per_period"] for r in rates],
            [r["L_split_over_lambda_lin"] for r in rates],
            "o",
            label="Fig 4: split",
        )
    if data.get("L_lim_over_lambda_lin"):
        f.axhline(data["L_lim_over_lambda_lin"], color="C3", ls=":", label="continuation L_lim")
    f.axhline(data["paper_L_lim_over_lambda_lin"], color="0.5", ls=":", label="paper: 6.6")
    f.set_xlabel("growth rate [λ_lin per period]")
    f.set_ylabel("L at splitting / λ_lin")
    if not rates:
        f.text(0.5, 0.25, "no Fig 4 rate data", transform=f.transAxes, ha="center", fontsize=8)
    f.legend(fontsize=7)


def plot(data: dict, out: Path, fig4: dict | None = None) -> list[Path]:
    """Draw the panels from the JSON of :func:`compute` (and Fig 4's, if given)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    pts = data["branch"]
    x = np.array([p["length_over_lambda_lin"] for p in pts])
    mu = data.get("mu_dependence")
    cols = 2 + bool(mu)
    fig = plt.figure(figsize=(5.5 * cols, 8), constrained_layout=True)
    grid = fig.add_gridspec(3, cols)
    plot_waves(fig, grid, data, fig4)
    ax = [fig.add_subplot(grid[0, 0])]
    ax += [fig.add_subplot(grid[i, 0], sharex=ax[0]) for i in (1, 2)]
    ax[0].plot(x, [1e3 * p["speed_m_per_s"] for p in pts], ".-")
    ax[0].set_ylabel("speed c [mm/s]")
    ax[1].plot(x, [p["amplitude"] for p in pts], ".-")
    ax[1].set_ylabel("amplitude of ε")
    ax[2].plot(
        x, [1e3 * p["leading_growth_rate_per_s"] for p in pts], ".-", label="long waves (λ ≥ 10 a*)"
    )
    ax[2].plot(
        x,
        [1e3 * p["leading_growth_rate_all_modes_per_s"] for p in pts],
        "--",
        label="every kept mode",
    )
    ax[2].axhline(0, color="k", lw=0.5)
    ax[2].set_ylabel("leading growth rate [1/ks]")
    ax[2].set_xlabel("L / λ_lin")
    marks = [
        (data["L_lim_over_lambda_lin"], "C3", "L_lim (long waves)"),
        (data["L_lim_all_modes_over_lambda_lin"], "C4", "L_lim (every mode)"),
        (data["paper_L_lim_over_lambda_lin"], "0.5", "paper: 6.6"),
        (data["linear_neutral_point_mode_1_over_lambda_lin"], "C2", "mode 1 neutral (linear)"),
        (data.get("linear_short_neutral_point_mode_1_over_lambda_lin"), "C2", None),
    ]
    for value, color, label in marks:
        if value is not None and x.min() <= value <= x.max() + 0.5:
            for a in ax:
                a.axvline(value, color=color, lw=0.8, ls=":")
            if label:
                ax[2].plot([], [], color=color, ls=":", label=label)
    ax[2].legend(fontsize=7)
    end = data["branch_end_over_lambda_lin"]
    ax[0].set_title(
        f"one-wave branch, {data['points_per_lambda_lin']} points/λ_lin; end {end:.6f}"
        if end
        else f"one-wave branch, {data['points_per_lambda_lin']} points/λ_lin",
        fontsize=9,
    )
    if mu:
        m = np.array([r["mu_pa_s"] for r in mu])
        L_lim = np.array([r["L_lim_over_lambda_lin"] * r["lambda_lin_m"] for r in mu])
        ratio = np.array([r["L_lim_over_lambda_lin"] for r in mu])
        slope, icpt = np.polyfit(np.log(m), np.log(L_lim), 1)
        a = fig.add_subplot(grid[0:2, 2])
        a.loglog(1e3 * m, 1e3 * L_lim, "o", label="continuation")
        a.loglog(1e3 * m, 1e3 * np.exp(icpt) * m**slope, "-", label=f"fit: L_lim ∝ μ^{slope:.3f}")
        a.loglog(
            1e3 * m, 1e3 * L_lim[m == 1.5e-3] * (m / 1.5e-3) ** -0.51, ":", label="paper: μ^-0.51"
        )
        a.set_xlabel("μ [mPa s]")
        a.set_ylabel("L_lim [mm]")
        a.legend(fontsize=7)
        b = fig.add_subplot(grid[2, 2])
        b.semilogx(1e3 * m, ratio, "o-")
        for mi, r, rec in zip(m, ratio, mu, strict=True):
            b.annotate(str(rec["critical_modes"]), (1e3 * mi, r), fontsize=7)
        b.set_xlabel("μ [mPa s]")
        b.set_ylabel("n = L_lim / λ_lin (critical modes)")
    from stability.figure_io import save_png_and_pdf

    return save_png_and_pdf(fig, out)


def main(argv: list[str] | None = None) -> int:
    """Compute the branch, write its JSON, draw the figure."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("-o", "--output", type=Path, default=HERE / "travelling_waves.png")
    parser.add_argument("--quick", action="store_true", help="1 to 3 lambda_lin on a coarse grid")
    parser.add_argument("--replot", action="store_true", help="redraw from the existing JSON")
    args = parser.parse_args(argv)
    data_path = args.output.with_suffix(".json")
    if args.replot:
        data = require_data(data_path, flag="--replot")
    elif args.quick:
        data = compute("0.5:3", 32, data_path, "--waves", "1,2")
    else:
        data = compute("0.1:10", 64, data_path, "--waves", "1,2,3")
        long_tube = compute("0.1:10", 32, data_path.with_name("long.json"), "--waves", "24")
        data_path.with_name("long.json").unlink()
        data["waves"] += long_tube["waves"]
        data["wall_s"]["waves_24_at_32_points_per_lambda_lin"] = long_tube["wall_s"]["waves_24"]
        data["mu_dependence"] = compute_mu(data_path.with_name("mu.json"))
        write_data(data_path, data, indent=2)
    paths = plot(data, args.output, read_fig4())
    print(f"wrote {', '.join(map(str, paths))} and {data_path}; wall {data['wall_s']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
