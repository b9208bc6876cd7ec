r"""The picture of a travelling-wave branch (``simulate travelling-wave``'s JSON).

Three panels sharing the tube length :math:`L/\lambda_{lin}`: the wave speed
:math:`c`, the amplitude of the radius strain :math:`\epsilon`, and the
leading growth rate of perturbations in the moving frame (neutral modes
removed), for long waves (wavelength at least ten radii, where lubrication
theory holds) and for every kept mode.  Marked where they fall on the branch:
the loss of stability to long waves (:math:`L_{lim}`), the one to any kept
mode, the paper's :math:`6.6\,\lambda_{lin}`, and the linear neutral points of
mode 1 where the branch ends.

Only the report's keys are read (:func:`simulate.travelling.branch_report.report`),
so a branch written to JSON long ago draws the same.
"""

from __future__ import annotations

import numpy as np

__all__ = ["branch_panels", "draw_branch"]


def branch_panels(axes, data: dict) -> None:
    """Draw the three panels of a branch report ``data`` on ``axes`` (three Axes, top down).

    The lines hold the report's values unchanged, scaled to mm/s and 1/ks:
    ``speed_m_per_s``, ``amplitude``, ``leading_growth_rate_per_s`` and
    ``leading_growth_rate_all_modes_per_s`` of each point of ``data["branch"]``.
    """
    pts = data["branch"]
    x = np.array([p["length_over_lambda_lin"] for p in pts])
    ax = list(axes)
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


def draw_branch(data: dict):
    """A matplotlib Figure of the branch report ``data``: :func:`branch_panels` alone."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(6.0, 8.0), constrained_layout=True)
    branch_panels(axes, data)
    fig.suptitle(f"travelling waves of {data['scene']}", fontsize=10)
    return fig
