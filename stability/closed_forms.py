r"""Closed forms: the paper's printed formulas, and their counterparts derived by sympy.

Printed (transcribed from the paper, as the *targets* to check against):

.. math::

    \alpha = \frac{\sqrt{\sigma_0/\epsilon_\sigma - E}}
                  {\sqrt{16\mu D/a^{*2}} + \sqrt{2 d_c\eta/a^*}} > 1, \qquad
    \beta = \sqrt{\frac{2\sigma_0 a^*}{\epsilon_c\eta d_c}} > 1+\alpha^2, \\
    \lambda_\mathrm{lin} = \pi a^*\sqrt{\eta/\mu}
        \Big(\sqrt{a^{*2}(\sigma_0/\epsilon_\sigma-E)/(D\mu)}-4\Big)^{-1/2}
        \simeq \pi\sqrt{a^*\eta}\,\big(D/(\mu E)\big)^{1/4}.

Derived (from :func:`stability.linear.linearise`): for a complex pair,
:math:`\operatorname{Re}s=\tfrac12\operatorname{tr}M(k)`, so the most unstable
oscillatory mode maximises the trace over :math:`x=k^2`.  sympy solves
:math:`\partial_x\operatorname{tr}M=0`; at that :math:`x^*`

.. math::

    \lambda_\mathrm{lin}=2\pi/\sqrt{x^*},\quad
    s_\mathrm{max}=\tfrac12\operatorname{tr}M(x^*),\quad
    \omega=\sqrt{\det M(x^*)-\tfrac14\operatorname{tr}M(x^*)^2},

the last being our version of the paper's Eq. S1 (not in our copy).  The
instability criterion is :math:`\operatorname{tr}M(x^*)>0`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from .linear import k, linearise, parameter_values, x
from .model import SYMBOLS, Model
from .parameters import Parameters

__all__ = ["PrintedForms", "DerivedForms", "printed", "derive"]

_S = SYMBOLS


@dataclass(frozen=True)
class PrintedForms:
    """The paper's formulas as sympy expressions."""

    alpha: sp.Expr
    beta: sp.Expr
    lambda_lin: sp.Expr
    lambda_lin_approx: sp.Expr


@cache
def printed() -> PrintedForms:
    """The paper's printed closed forms (Eqs. instability condition, most
    unstable wave number, oscillation condition, and the approximation)."""
    mu, a, E, eta = _S["mu"], _S["a"], _S["E"], _S["eta"]
    sigma0, D, d_c = _S["sigma0"], _S["D"], _S["d_c"]
    eps_c, eps_sigma = _S["eps_c"], _S["eps_sigma"]
    A = sigma0 / eps_sigma - E
    alpha = sp.sqrt(A) / (sp.sqrt(16 * mu * D / a**2) + sp.sqrt(2 * d_c * eta / a))
    beta = sp.sqrt(2 * sigma0 / eps_c * a / (eta * d_c))
    lam = sp.pi * a * sp.sqrt(eta / mu) * (sp.sqrt(a**2 * A / (D * mu)) - 4) ** sp.Rational(-1, 2)
    lam_approx = sp.pi * sp.sqrt(a * eta) * (D / (mu * E)) ** sp.Rational(1, 4)
    return PrintedForms(alpha=alpha, beta=beta, lambda_lin=lam, lambda_lin_approx=lam_approx)


@dataclass(frozen=True)
class DerivedForms:
    """Closed forms derived from the dispersion relation of one model.

    ``x_star`` is the stationary point of :math:`\\operatorname{tr}M` in
    :math:`x=k^2` that is a maximum at the paper's parameters; the other
    attributes are evaluated there.  ``None`` where the model has no such point
    (for example the integrated coupling, whose trace decreases monotonically).
    """

    x_star: sp.Expr | None
    lambda_lin: sp.Expr | None
    growth_rate: sp.Expr | None
    omega: sp.Expr | None
    trace_max: sp.Expr | None


@cache
def derive(model: Model) -> DerivedForms:
    """Derive λ_lin, the growth rate, ω and the trace maximum for ``model``."""
    lin = linearise(model)
    tr = sp.simplify(lin.trace.subs(k, sp.sqrt(x)))
    det = sp.simplify(lin.det.subs(k, sp.sqrt(x)))
    numerator = sp.numer(sp.together(sp.diff(tr, x)))
    roots = sp.solve(numerator, x)
    ref = parameter_values(Parameters())
    x_star = None
    for root in roots:
        value = complex(root.subs(ref).evalf())
        curvature = complex(sp.diff(tr, x, 2).subs(x, root).subs(ref).evalf())
        if abs(value.imag) < 1e-12 * abs(value) and value.real > 0 and curvature.real < 0:
            x_star = root
            break
    if x_star is None:
        return DerivedForms(None, None, None, None, None)
    tr_star = tr.subs(x, x_star)
    det_star = det.subs(x, x_star)
    return DerivedForms(
        x_star=x_star,
        lambda_lin=2 * sp.pi / sp.sqrt(x_star),
        growth_rate=tr_star / 2,
        omega=sp.sqrt(det_star - tr_star**2 / 4),
        trace_max=tr_star,
    )
