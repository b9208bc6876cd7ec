"""The one-wave travelling-wave branch of a periodic tube against its length.

What it shows
    The branch computed by ``simulate travelling-wave`` (the paper's
    parameters, scene ``fig3``): (a) the wave speed c, (b) the amplitude of the
    radius strain ε, (c) the leading growth rate of perturbations in the
    moving frame (neutral modes removed), for long waves (wavelength ≥ 10 a*,
    where lubrication theory holds) and for every kept mode, against
    L/λ_lin.  Marked: the loss of stability to long waves (L_lim), the one
    to any kept mode, the paper's 6.6 λ_lin, and the branch end beside the
    linear neutral point of mode 1.

Command
    ``OPENBLAS_NUM_THREADS=1 python figures/travelling_waves.py`` writes
    ``travelling_waves.png``, ``.pdf`` and the data ``.json`` beside this
    script (``-o PATH`` elsewhere).  ``--quick`` continues only from 1 to 3
    λ_lin on 32 points per λ_lin (the plumbing, for the tests).

Runtime
    About 70 s for the full branch (64 points per λ_lin, 1 to 8.83 λ_lin and
    both bisections) on one core; ``--quick`` about 5 s.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small dense LAPACK: threads only contend

HERE = Path(__file__).resolve().parent


def compute(lengths: str, points_per_lambda: int, path: Path) -> dict:
    """Run the continuation (as ``simulate travelling-wave``) and write its JSON to ``path``."""
    from simulate.travelling import configure, main

    parser = argparse.ArgumentParser()
    configure(parser)
    args = parser.parse_args(
        [
            "--lengths",
            lengths,
            "--points-per-lambda",
            str(points_per_lambda),
            "-o",
            str(path),
            "--quiet",
        ]
    )
    if main(args) != 0:
        raise SystemExit(1)
    return json.loads(path.read_text())


def plot(data: dict, out: Path) -> list[Path]:
    """Draw the three panels from the JSON of :func:`compute`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    pts = [p for p in data["branch"]]
    x = np.array([p["length_over_lambda_lin"] for p in pts])
    fig, ax = plt.subplots(3, 1, figsize=(6, 8), sharex=True, constrained_layout=True)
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
    ]
    for value, color, label in marks:
        if value is not None and x.min() <= value <= x.max() + 0.5:
            for a in ax:
                a.axvline(value, color=color, lw=0.8, ls=":")
            ax[2].plot([], [], color=color, ls=":", label=label)
    ax[2].legend(fontsize=7)
    end = data["branch_end_over_lambda_lin"]
    ax[0].set_title(
        f"one-wave branch, {data['points_per_lambda_lin']} points/λ_lin; end {end:.6f}"
        if end
        else f"one-wave branch, {data['points_per_lambda_lin']} points/λ_lin",
        fontsize=9,
    )
    paths = [out, out.with_suffix(".pdf")]
    for p in paths:
        fig.savefig(p, dpi=150)
    plt.close(fig)
    return paths


def main(argv: list[str] | None = None) -> int:
    """Compute the branch, write its JSON, draw the figure."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("-o", "--output", type=Path, default=HERE / "travelling_waves.png")
    parser.add_argument("--quick", action="store_true", help="1 to 3 lambda_lin on a coarse grid")
    parser.add_argument("--replot", action="store_true", help="redraw from the existing JSON")
    args = parser.parse_args(argv)
    data_path = args.output.with_suffix(".json")
    if args.replot:
        data = json.loads(data_path.read_text())
    elif args.quick:
        data = compute("1:3", 32, data_path)
    else:
        data = compute("1:10", 64, data_path)
    paths = plot(data, args.output)
    print(f"wrote {', '.join(map(str, paths))} and {data_path}; wall {data['wall_s']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
