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


# ----------------------------------------------------------------------
# The branch in a parameter at fixed length
# ----------------------------------------------------------------------
def mode_growth(scene, L: float, modes) -> np.ndarray:
    """The growth rate [1/s] of each mode number in ``modes`` of a tube of length
    ``L`` in the uniform state of ``scene`` (the larger Re s of the two branches)."""
    from stability.spectrum import eigenvalues

    k = 2 * math.pi * np.asarray(modes, dtype=float) / L
    return eigenvalues(scene.parameters, k, scene.model).real.max(axis=0)


def lubrication_modes(scene, L: float) -> np.ndarray:
    """The mode numbers of a tube of length ``L`` with λ ≥ 10 a* (the lubrication
    limit: the modes Fig 1B's criterion and the paper's α = 1 are about)."""
    from stability.phase_diagram import LUBRICATION_MIN_WAVELENGTH

    top = int(L / (LUBRICATION_MIN_WAVELENGTH * scene.parameters.a) * (1 + 1e-12))
    return np.arange(1, max(top, 1) + 1)


def _roots(f, lo: float, hi: float, samples: int = 400) -> list[float]:
    """Every sign change of ``f`` on ``[lo, hi]`` (a uniform scan), refined by Brent."""
    from scipy.optimize import brentq

    x = np.linspace(lo, hi, samples)
    y = np.array([f(v) for v in x])
    return [
        float(brentq(f, x[i], x[i + 1], xtol=1e-14, rtol=1e-13))
        for i in np.flatnonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)
    ]


def linear_onsets(scene, name: str, L: float, lo: float, hi: float) -> dict:
    """Where the uniform state of a tube of length ``L`` changes stability as
    parameter ``name`` runs over ``[lo, hi]`` (each value rebuilt by
    :func:`simulate.travelling.parameter_continuation.scene_at`).

    Returns ``mode_1`` (the values where mode 1 turns neutral: the one-wave
    branch's Hopf points), ``modes`` (per mode number of λ ≥ 10 a*, its neutral
    values), ``tube`` (the values where the fastest of those modes turns
    neutral: the finite tube's onset) and ``paper_alpha_1`` (the values where the
    paper's α is 1, its criterion for an infinite tube).
    """
    from simulate.travelling.parameter_continuation import scene_at
    from stability.phase_diagram import alpha_beta

    lo, hi = sorted((lo, hi))
    modes = lubrication_modes(scene, L)

    def growth(v, m=None):
        sc = scene_at(scene, name, v)
        g = mode_growth(sc, L, modes if m is None else [m])
        return float(g.max())

    per_mode = {int(m): _roots(lambda v, m=m: growth(v, m), lo, hi) for m in modes}
    return {
        "mode_1": per_mode.get(1, []),
        "modes": {m: v for m, v in per_mode.items() if v},
        "tube": _roots(growth, lo, hi),
        "paper_alpha_1": _roots(
            lambda v: alpha_beta(scene_at(scene, name, v).parameters)[0] - 1.0, lo, hi
        ),
    }


def character(branch, scene) -> str | None:
    """``"supercritical"``, ``"subcritical"`` or None (no fitted end): the side of
    its Hopf point the branch lies on, against mode 1's growth (the module docstring
    of :mod:`simulate.travelling.parameter_continuation`)."""
    from simulate.travelling.parameter_continuation import scene_at

    if branch.end_value is None or branch.end_curvature is None:
        return None
    v, h = branch.end_value, 1e-6 * max(abs(branch.end_value), 1e-12)

    def s1(x):
        return float(mode_growth(scene_at(scene, branch.name, x), branch.L, [1])[0])

    slope = (s1(v + h) - s1(v - h)) / (2 * h)
    return "supercritical" if branch.end_curvature * slope > 0 else "subcritical"


def parameter_report(branch, scene, target: float) -> dict:
    """The JSON summary of a :class:`~simulate.travelling.parameter_continuation.ParameterBranch`
    (see ``simulate travelling-wave --help``): the branch, its end against the linear
    onsets of the tube, and the paper's α along it."""
    from simulate.travelling.parameter_continuation import scene_at
    from stability.phase_diagram import alpha_beta

    name, L, lam = branch.name, branch.L, scene.lambda_lin_m
    start = branch.values[0]
    onsets = linear_onsets(scene, name, L, start, target)
    modes = lubrication_modes(scene, L)
    rows = []
    for value, point in zip(branch.values, branch.points, strict=True):
        sc = scene_at(scene, name, value)
        growth = mode_growth(sc, L, modes)
        rows.append(
            {
                name: value,
                "alpha": alpha_beta(sc.parameters)[0],
                "stage": point.stage,
                "amplitude": point.wave.amplitude,
                "mode_1_amplitude": point.alpha,
                "speed_m_per_s": point.wave.c,
                "period_s": point.wave.period_s,
                "leading_growth_rate_per_s": point.growth,
                "leading_growth_rate_all_modes_per_s": point.growth_all,
                "uniform_mode_1_growth_per_s": float(growth[0]),
                "uniform_stable": bool(growth.max() < 0),
            }
        )
    end = branch.end_value
    return {
        "scene": scene.name,
        "parameter": name,
        "start": start,
        "target": target,
        "length_m": L,
        "length_over_lambda_lin": L / lam if lam else None,
        "n": branch.n,
        "reached_target": branch.reached,
        "branch_end": end,
        "branch_end_error": branch.end_error,
        "branch_end_alpha": None
        if end is None
        else alpha_beta(scene_at(scene, name, end).parameters)[0],
        "end_curvature": branch.end_curvature,
        "character": character(branch, scene),
        "folds": branch.folds,
        "linear_neutral_mode_1": onsets["mode_1"],
        "linear_neutral_modes": onsets["modes"],
        "linear_onset_tube": onsets["tube"],
        "paper_alpha_1": onsets["paper_alpha_1"],
        "exists_where_uniform_is_stable": any(r["uniform_stable"] for r in rows),
        "wall_s": branch.wall_s,
        "note": branch.note,
        "branch": rows,
    }
