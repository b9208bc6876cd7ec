"""The readable text of ``stability report`` and its siblings: one function per block.

The command line (:mod:`stability.cli`) decides what to show; these build the
lines from a :class:`~stability.spectrum.Spectrum` and the parameters.
"""

from __future__ import annotations

import math
from functools import cache

from .model import Model
from .parameters import PARAMETER_NAMES, Parameters


def fmt(value: float | None, unit: str = "", scale: float = 1.0, digits: int = 4) -> str:
    if value is None:
        return "none"
    return f"{value * scale:.{digits}g}{' ' + unit if unit else ''}"


def mm(value: float | None) -> str:
    return fmt(value, "mm", 1e3, digits=5)


def verdict(sp_, params: Parameters) -> str:
    """One sentence on what the dispersion relation predicts."""
    stiff = -params.eta * sp_.growth_rate_limit_per_s
    if not sp_.unstable:
        return (
            f"the uniform state is linearly stable: sup Re s = {sp_.sup_growth_rate_per_s:.3g} 1/s,"
            f" Re s -> {sp_.growth_rate_limit_per_s:.3g} 1/s as k -> oo (effective stiffness"
            f" -eta*lim s = {stiff:.3g} Pa > 0); no lambda_lin, no oscillation"
        )
    if sp_.oscillatory:
        return (
            f"oscillatory instability at lambda = {mm(sp_.lambda_max_m)}, growth rate"
            f" {sp_.growth_rate_per_s:.4g} 1/s, period {sp_.period_s:.4g} s"
        )
    sup = sp_.sup_growth_rate_per_s
    return f"stationary instability only ({sp_.reason}); sup Re s = {sup:.3g} 1/s"


def lambda_lines(sp_) -> list[str]:
    if sp_.oscillatory:
        approx = sp_.lambda_lin_approx_m
        rel = "" if approx is None else f"  ({(approx / sp_.lambda_lin_m - 1) * 100:+.1f} %)"
        derived = mm(sp_.lambda_lin_m) if sp_.lambda_lin_m else "none (no interior maximum)"
        return [
            f"  derived closed form      {derived}",
            f"  paper's formula          {mm(sp_.lambda_lin_paper_m)}",
            f"  paper's approximation    {mm(approx)}{rel if sp_.lambda_lin_m else ''}",
            f"  exact argmax of Re s     {mm(sp_.lambda_max_m)}  (over the oscillatory modes)",
        ]
    lines = [f"  none: {sp_.reason}"]
    if sp_.lambda_lin_paper_m is not None:
        lines.append(
            f"  (the paper's formula evaluates to {mm(sp_.lambda_lin_paper_m)} here,"
            " but that mode does not grow)"
        )
    return lines


def _at_x_star(params: Parameters, sp_, model: Model) -> tuple[float, float] | None:
    """tr M and det M - (tr M)^2/4 at the derived trace maximum x*, if it exists."""
    if sp_.lambda_lin_m is None:
        return None
    from .spectrum import model_functions

    f = model_functions(model)
    v = [getattr(params, name) for name in PARAMETER_NAMES]
    xs = (2 * math.pi / sp_.lambda_lin_m) ** 2
    tr, det = float(f.trace(xs, *v)), float(f.det(xs, *v))
    return tr, det - tr**2 / 4


def criteria_lines(sp_, params: Parameters, model: Model) -> list[str]:
    from .phase_diagram import REGIONS, classify

    A = params.sigma0 / params.eps_sigma - params.E
    if A > 0:
        alpha = f"alpha = {sp_.alpha:.4g} {'>' if sp_.alpha > 1 else '<='} 1"
    else:
        alpha = f"alpha not real: sigma0/eps_sigma - E = {A:.4g} Pa"
    bound = 1 + sp_.alpha**2
    beta = f"beta = {sp_.beta:.4g} {'>' if sp_.beta > bound else '<='} 1 + alpha^2 = {bound:.4g}"
    if A <= 0:
        beta = f"beta = {sp_.beta:.4g}; 1 + alpha^2 needs a real alpha"
    yes = {True: "yes", False: "no"}
    star = _at_x_star(params, sp_, model)
    same_trace, same_det = printed_applies(model)
    if star is None:
        tr_line = ("tr M has no interior maximum x*", "no", "")
        w_line = ("no x*", "no", "")
    else:
        tr_line = (
            f"trace maximum tr M(x*) = {star[0]:.4g} 1/s",
            yes[star[0] > 0],
            "<=> alpha > 1, an identity" if same_trace else "(alpha is the paper's laws')",
        )
        w_line = (
            f"complex pair at x*: omega^2 = {star[1]:.3g} 1/s^2",
            yes[star[1] > 0],
            "its D -> 0 limit is beta > 1 + alpha^2"
            if same_trace and same_det
            else "(beta is the paper's laws')",
        )
    grows = (
        f"an oscillatory mode grows: max Re s = {sp_.growth_rate_per_s:.4g} 1/s"
        if sp_.oscillatory
        else "an oscillatory mode grows"
    )
    region, _ = classify(params.as_dict(), model)
    rows = [
        ("instability", "paper", alpha, yes[sp_.paper_unstable], ""),
        (
            "",
            "exact",
            f"some k has Re s > 0: sup Re s = {sp_.sup_growth_rate_per_s:.4g} 1/s",
            yes[sp_.unstable],
            "",
        ),
        ("", "exact", *tr_line),
        ("oscillations", "paper", beta, yes[sp_.paper_oscillatory and sp_.paper_unstable], ""),
        ("", "exact", *w_line),
        ("", "exact", grows, yes[sp_.oscillatory], ""),
        ("Fig 1B", "exact", "fastest mode with lambda >= 10 a*", REGIONS[int(region)], ""),
    ]
    return [f"  {a:<13}{b:<7}{c:<52}{d:<5}{e}".rstrip() for a, b, c, d, e in rows]


def band_lines(sp_, params: Parameters) -> str:
    if not sp_.stationary_bands_m:
        return "  none: no real eigenvalue is positive"
    return "\n".join(_one_band(band, sp_, params) for band in sp_.stationary_bands_m)


def _one_band(band, sp_, params: Parameters) -> str:
    lo, hi = band
    longest = 2 * math.pi * params.a / 1e-4  # the longest wavelength analyse() examines
    if hi >= 0.999 * longest:
        where = f"every lambda > {mm(lo)}" if lo > 0 else "every wavelength"
        where += f" (up to the longest examined, {mm(longest)})"
    elif lo == 0.0:
        where = f"lambda < {mm(hi)} (= {hi / params.a:.3g} a*)"
    else:
        where = f"{mm(lo)} < lambda < {mm(hi)}"
    out = f"  {where}: a real eigenvalue > 0"
    if lo == 0.0:
        out += f"; Re s -> {sp_.growth_rate_limit_per_s:.4g} 1/s as k -> oo"
        if hi < 10 * params.a:
            out += "\n  (wavelengths below 10 a*, where lubrication theory does not hold)"
    return out


def variant_lines(model: Model, sp_) -> list[str]:
    """What a model variant changes: its laws, their values at the uniform state,
    and which of the paper's printed formulas still apply (decided by sympy)."""
    import sympy as sp

    from .laws import law_variable

    paper = Model(coupling=model.coupling, effects=model.effects)
    lines = []
    for law in model.laws.differs():
        var = law_variable(law, model.coupling)
        mine, theirs = model.law_expressions[law], paper.law_expressions[law]
        at = 0 if str(var) == "eps" else 1
        value = sp.N(mine.subs(var, at))
        slope = sp.N(sp.diff(mine, var).subs(var, at))
        lines.append(f"  {law}({var}) = {sp.sstr(mine)}   (paper: {sp.sstr(theirs)})")
        lines.append(
            f"    at the uniform state {var} = {at}: {law} = {_num(value)},"
            f" d{law}/d{var} = {_num(slope)}"
        )
    if model.laws.constants:
        lines.append("  constants: " + ", ".join(f"{n} = {v:g}" for n, v in model.laws.constants))
    same_trace, same_det = printed_applies(model)
    if same_trace:
        lines.append("  tr M(k) is the paper's (sympy): the printed lambda_lin, its")
        lines.append("    approximation and alpha > 1 apply")
    else:
        lines.append(
            "  tr M(k) differs from the paper's: the printed lambda_lin, its approximation"
        )
        lines.append(
            "    and alpha do not apply; lambda_lin below is this variant's trace maximiser"
        )
    if same_det and same_trace:
        lines.append("  det M(k) is the paper's too: the printed omega and beta apply")
    else:
        lines.append("  det M(k) differs from the paper's: the printed omega and beta do not")
        lines.append("    apply; omega below is derived for this variant")
    return lines


@cache
def printed_applies(model: Model) -> tuple[bool, bool]:
    """Whether ``model``'s tr M(k) and det M(k) are those of the paper's laws (sympy:
    the difference of the two rational functions cancels to zero)."""
    if model.laws.is_paper:
        return True, True
    import sympy as sp

    from .linear import linearise

    mine = linearise(model)
    theirs = linearise(Model(coupling=model.coupling, effects=model.effects))
    return sp.cancel(mine.trace - theirs.trace) == 0, sp.cancel(mine.det - theirs.det) == 0


def _num(value) -> str:
    try:
        return f"{float(value):.6g}"
    except TypeError:
        return str(value)
