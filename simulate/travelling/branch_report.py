r"""What goes unstable, where the branch ends, and the JSON report of a branch.

A component :math:`e^{ik_mz}` of an eigenvector with eigenvalue :math:`s` in
the moving frame has the lab-frame time dependence :math:`e^{(s-ik_mc)t}`,
so its lab frequency is :math:`\operatorname{Im}s-k_mc` and its phase
velocity :math:`c-\operatorname{Im}s/k_m`.
"""

from __future__ import annotations

import math

import numpy as np

from simulate.travelling.moving_frame import Stability, mode_content

__all__ = ["critical", "critical_of", "linear_neutral_length", "report"]


def critical(point, *, long_wave: bool = True, threshold: float = 0.1) -> dict:
    """What goes unstable at ``point`` (a :class:`simulate.travelling.continuation.Point`):
    :func:`critical_of` its spectrum."""
    w = point.wave
    return critical_of(point.stab, w.L, w.c, long_wave=long_wave, threshold=threshold)


def critical_of(
    st: Stability, L: float, c: float, *, long_wave: bool = True, threshold: float = 0.1
) -> dict:
    """Kind, mode numbers and lab-frame frequencies of the leading eigenvalue of ``st``.

    The leading long-wave eigenvalue (``long_wave``) or the leading one overall,
    of a wave of speed ``c`` in a tube of length ``L`` (the eigenvectors' grid).
    ``modes`` are the mode numbers (of ``L``) of the Fourier components that
    carry at least ``threshold`` of the eigenvector's power, strongest first;
    for each, the lab-frame angular frequency ``Im s - k c``, the phase
    velocity ``c - Im s / k`` and whether it travels with or against the wave.
    With a multi-wave spectrum, ``block`` is its Bloch index ``j``.
    """
    i = int(np.flatnonzero(st.long_wave)[0]) if long_wave else 0
    s, vec = complex(st.eigenvalues[i]), st.vector(i)
    if s.imag < 0:  # the conjugate pair member with Im s >= 0 (same physics)
        s, vec = s.conjugate(), vec.conjugate()
    m, frac = mode_content(vec)
    comps = []
    for mi, fi in zip(m, frac, strict=True):
        if fi < threshold or mi == 0:
            continue
        k = 2 * math.pi * mi / L
        omega = s.imag - k * c
        v = c - s.imag / k
        comps.append(
            {
                "mode": int(mi),
                "power_fraction": float(fi),
                "omega_lab_rad_per_s": float(omega),
                "phase_velocity_m_per_s": float(v),
                "direction": "with" if v * c > 0 else "against",
            }
        )
    oscillatory = abs(s.imag) > 1e-6 * max(abs(s), 1e-300) and abs(s.imag) > 1e-9
    out = {
        "eigenvalue_per_s": [float(s.real), float(s.imag)],
        "kind": "oscillatory" if oscillatory else "real",
        "modes": [abs(c["mode"]) for c in comps],
        "omega_rad_per_s": abs(comps[0]["omega_lab_rad_per_s"]) if comps else None,
        "components": comps,
    }
    if st.block is not None:
        out["block"] = int(st.block[i])
    return out


def linear_neutral_length(
    scene, *, mode: int = 1, upto: float = 100.0, side: str = "long"
) -> float | None:
    """The length [m] where mode ``mode`` of the uniform state turns neutral,
    ``Re s(2π mode / L) = 0`` (:func:`stability.spectrum.eigenvalues`): the first
    above ``λ_lin`` (``side = "long"``, up to ``upto`` λ_lin) or below it
    (``"short"``, down to ``1/upto``)."""
    from scipy.optimize import brentq

    from stability.spectrum import eigenvalues

    lam = scene.lambda_lin_m

    def growth(r):
        k = np.array([2 * math.pi * mode / (r * lam)])
        return float(eigenvalues(scene.parameters, k, scene.model)[:, 0].real.max())

    r = np.geomspace(1.0, upto if side == "long" else 1 / upto, 400)
    g = np.array([growth(x) for x in r])
    i = np.flatnonzero((g[:-1] > 0) & (g[1:] <= 0))
    if not i.size:
        return None
    lo, hi = sorted((r[i[0]], r[i[0] + 1]))
    return brentq(growth, lo, hi, xtol=1e-14, rtol=1e-14) * lam


def report(branch, scene, opts) -> dict:
    """The JSON summary of a :class:`simulate.travelling.continuation.Branch`
    (see ``simulate travelling-wave --help``)."""
    lam = branch.lam
    neutral = linear_neutral_length(scene)

    def ratio(x):
        return None if x is None else x / lam

    def loss(point, bracket, long_wave):
        if point is None:
            return None, None, None
        crit = critical(point, long_wave=long_wave)
        return 0.5 * (bracket[0] + bracket[1]) / lam, [b / lam for b in bracket], crit

    L_lim, bracket, crit = loss(branch.loss, branch.loss_bracket, True)
    L_all, bracket_all, crit_all = loss(branch.loss_all, branch.loss_all_bracket, False)
    out = {
        "scene": scene.name,
        "lambda_lin_m": lam,
        "points_per_lambda_lin": opts.points_per_lambda,
        "long_wavelength_m": branch.points[0].stab.long_wavelength_m,
        "L_lim_over_lambda_lin": L_lim,
        "L_lim_bracket_over_lambda_lin": bracket,
        "critical": crit,
        "L_lim_all_modes_over_lambda_lin": L_all,
        "L_lim_all_modes_bracket_over_lambda_lin": bracket_all,
        "critical_all_modes": crit_all,
        "paper_L_lim_over_lambda_lin": 6.6,
        "branch_end_over_lambda_lin": ratio(branch.end_L),
        "branch_end_error_over_lambda_lin": ratio(branch.end_error),
        "linear_neutral_point_mode_1_over_lambda_lin": ratio(neutral),
        "folds_over_lambda_lin": [f / lam for f in branch.folds],
    }
    if branch.low_end_L is not None or branch.points[0].L < lam * (1 - 1e-9):
        out["short_branch_end_over_lambda_lin"] = ratio(branch.low_end_L)
        out["short_branch_end_error_over_lambda_lin"] = ratio(branch.low_end_error)
        out["linear_short_neutral_point_mode_1_over_lambda_lin"] = ratio(
            linear_neutral_length(scene, side="short")
        )
    if branch.bands:
        out["waves"] = [band.as_dict(lam) for band in branch.bands]
    out["wall_s"] = branch.wall_s
    out["note"] = branch.note
    out["branch"] = [p.as_dict(lam) for p in branch.points if p.stage != "bisection"]
    return out
