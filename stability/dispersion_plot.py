r"""The picture of ``stability dispersion --plot FILE``: :math:`s_\pm(k)` against :math:`k`.

Two panels sharing a logarithmic wavenumber axis (wavelength on top): the
growth rates :math:`\operatorname{Re}s_\pm` and the angular frequency
:math:`\operatorname{Im}s_+` (non-negative by the ordering of
:func:`stability.dispersion`).  The most unstable wavelength
:math:`\lambda_{lin}` is a dashed line at :math:`k=2\pi/\lambda_{lin}` and each
stationary band (a positive real eigenvalue) is shaded.  matplotlib is
imported only when a picture is drawn.
"""

from __future__ import annotations

import math

import numpy as np

from .api import Analysis

__all__ = ["DEFAULT_KA", "draw_dispersion"]

#: The wavenumbers (times a*) the picture spans when none are given: those of
#: ``stability dispersion``'s table, finer.
DEFAULT_KA = np.geomspace(1e-3, 10, 400)


def _mm_of_k(q):
    """Wavelength in mm of wavenumbers ``q`` in 1/m (its own inverse, up to units)."""
    with np.errstate(divide="ignore"):  # matplotlib probes the axis limits, 0 included
        return 2e3 * math.pi / np.asarray(q, dtype=float)


def draw_dispersion(k: np.ndarray, s: np.ndarray, analysis: Analysis):
    """A matplotlib Figure of the eigenvalues ``s`` (``(len(k), 2)``) at wavenumbers ``k`` [1/m].

    The growth-rate lines hold ``s.real`` and the frequency line ``s[:, 0].imag``
    unchanged, so a test can read the data back from the artists.
    """
    import matplotlib.pyplot as plt

    k = np.asarray(k, dtype=float)
    fig, (top, bottom) = plt.subplots(
        2, 1, sharex=True, figsize=(7.0, 6.0), constrained_layout=True
    )
    marker = "o" if len(k) <= 30 else None  # a few given wavenumbers: show where they are
    top.plot(k, s[:, 0].real, "-", marker=marker, color="C0", label=r"Re $s_+$")
    top.plot(k, s[:, 1].real, "--", marker=marker, color="C1", label=r"Re $s_-$")
    top.axhline(0.0, color="k", lw=0.6)
    # Re s_- falls like -k^2: limit the axis to the interesting range around the growth.
    positive = np.max(s.real[:, 0])
    scale = max(abs(positive), 1e-12)
    top.set_ylim(-3 * scale, 1.5 * scale if positive > 0 else scale)
    top.set_ylabel("growth rate Re s [1/s]")
    bottom.plot(k, s[:, 0].imag, "-", marker=marker, color="C2", label=r"Im $s_+$")
    bottom.set_ylabel(r"frequency Im $s_+$ [rad/s]")
    bottom.set_xlabel("wavenumber k [1/m]")
    bottom.set_xscale("log")

    lo, hi = float(k.min()), float(k.max())
    for ax in (top, bottom):
        for j, (lam_lo, lam_hi) in enumerate(analysis.stationary_bands_m):
            k_lo = 2 * math.pi / lam_hi
            k_hi = hi * 10 if lam_lo == 0 else 2 * math.pi / lam_lo  # reaches k -> oo
            ax.axvspan(
                k_lo,
                k_hi,
                color="0.85",
                zorder=0,
                label="stationary band" if j == 0 and ax is top else None,
            )
        if analysis.lambda_lin_m is not None:
            ax.axvline(
                2 * math.pi / analysis.lambda_lin_m,
                color="k",
                ls=":",
                label=rf"$\lambda_{{lin}}$ = {analysis.lambda_lin_m * 1e3:.4g} mm"
                if ax is top
                else None,
            )
    bottom.set_xlim(lo, hi)
    top.legend(loc="lower left", fontsize=8)
    wavelength = top.secondary_xaxis("top", functions=(_mm_of_k, _mm_of_k))
    wavelength.set_xlabel("wavelength [mm]")
    verdict = (
        f"fastest oscillatory mode: growth {analysis.growth_rate_per_s:.3g} 1/s,"
        f" period {analysis.period_s:.4g} s"
        if analysis.oscillatory
        else f"no oscillatory mode grows: {analysis.reason}"
    )
    fig.suptitle(f"Dispersion relation ({analysis.coupling} coupling)\n{verdict}", fontsize=10)
    return fig
