"""The derived closed forms against the paper's printed ones and the exact spectrum."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from stability.closed_forms import derive, printed
from stability.linear import k, linearise, x
from stability.model import SYMBOLS as S
from stability.model import Model
from stability.parameters import Parameters
from stability.spectrum import analyse, model_functions

from .strategies import random_parameters

LOCAL = Model()
#: A = sigma0/eps_sigma - E > 0, substituted as sigma0 = eps_sigma (E + A) so sympy can
#: take the square roots.
A = sp.Symbol("A", positive=True)
SUB_A = {S["sigma0"]: S["eps_sigma"] * (S["E"] + A)}


@pytest.fixture(scope="module")
def forms():
    return derive(LOCAL), printed()


def _values(p: Parameters) -> dict:
    return {sym: getattr(p, name) for name, sym in S.items()}


# ----------------------------------------------------------------------
# lambda_lin: derived == printed
# ----------------------------------------------------------------------
def test_derived_lambda_lin_is_the_printed_formula_symbolically(forms):
    d, p = forms
    # Both are positive where real, so a fourth power of one is enough ...
    assert sp.simplify((d.lambda_lin / p.lambda_lin) ** 4) == 1
    # ... and on the domain of the derivation, x* > 0 <=> sqrt(A) a > 4 sqrt(D mu), the
    # ratio itself simplifies to 1 with sqrt(A) = 4 sqrt(D mu)/a + B, B > 0.
    B = sp.Symbol("B", positive=True)
    on_domain = {A: (4 * sp.sqrt(S["D"] * S["mu"]) / S["a"] + B) ** 2}
    ratio = (d.lambda_lin / p.lambda_lin).subs(SUB_A).subs(on_domain)
    assert sp.simplify(ratio) == 1


def test_derived_lambda_lin_equals_printed_numerically(forms, rng):
    d, p = forms
    args = list(S.values())
    derived = sp.lambdify(args, d.lambda_lin, "math")
    paper = sp.lambdify(args, p.lambda_lin, "math")
    checked = 0
    for params in random_parameters(rng, 400):
        v = [getattr(params, name) for name in S]
        try:
            a, b = derived(*v), paper(*v)
        except ValueError:  # sqrt of a negative number: outside the domain of both
            continue
        assert abs(a / b - 1) <= 1e-12
        checked += 1
    assert checked >= 200


# ----------------------------------------------------------------------
# The instability criterion: tr M(x*) > 0 <=> alpha > 1
# ----------------------------------------------------------------------
def test_trace_maximum_identity(forms):
    d, _ = forms
    mu, D, a, d_c, eta = S["mu"], S["D"], S["a"], S["d_c"], S["eta"]
    rhs = (sp.sqrt(A) - sp.sqrt(16 * mu * D / a**2)) ** 2 - 2 * d_c * eta / a
    assert sp.simplify((eta * d.trace_max).subs(SUB_A) - rhs) == 0


def test_trace_maximum_sign_is_alpha_above_one(forms, rng):
    """Where x* > 0: tr M(x*) > 0 exactly when the paper's alpha > 1."""
    d, p = forms
    args = list(S.values())
    tr_max, x_star, alpha = (sp.lambdify(args, e, "math") for e in (d.trace_max, d.x_star, p.alpha))
    n = both = 0
    for params in random_parameters(rng, 400):
        if params.sigma0 / params.eps_sigma <= params.E:
            continue
        v = [getattr(params, name) for name in S]
        if x_star(*v) <= 0:
            continue
        assert (tr_max(*v) > 0) == (alpha(*v) > 1)
        n += 1
        both += tr_max(*v) > 0
    assert n > 100 and 0 < both < n


def test_oscillation_criterion_is_the_small_D_limit_of_a_complex_pair_at_x_star(forms):
    """omega^2(x*) at D = 0 is (d_c/a)^2 (beta^2 - (1 + alpha^2)^2): the printed onset of
    oscillations is exact in the limit D -> 0, and only there."""
    d, p = forms
    w2 = sp.simplify((d.omega**2).subs(SUB_A))
    target = ((S["d_c"] / S["a"]) ** 2 * (p.beta**2 - (1 + p.alpha**2) ** 2)).subs(SUB_A)
    assert sp.simplify(w2.subs(S["D"], 0) - target.subs(S["D"], 0)) == 0
    # At D > 0 they differ (here at the paper's parameters, A = 5 Pa).
    at_paper = {**_values(Parameters()), A: 5.0}
    assert abs(float((w2 - target).subs(at_paper))) > 1e-3 * abs(float(w2.subs(at_paper)))


# ----------------------------------------------------------------------
# Closed form == the numerically found maximiser
# ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def trace_term_scale():
    """sum |terms| of tr M, the scale of its round-off error."""
    tr = linearise(LOCAL).trace.subs(k, sp.sqrt(x))
    num, den = sp.fraction(sp.together(tr))
    scale = sum(sp.Abs(t) for t in sp.Add.make_args(sp.expand(num))) / sp.Abs(den)
    return sp.lambdify([x, *S.values()], scale, "math")


def test_closed_form_lambda_lin_is_the_exact_maximiser(rng, trace_term_scale):
    """lambda_max (bounded Brent, xatol=1e-12 in ln k) equals the closed form.

    Brent stops within 2 tol1 of the maximum, tol1 = sqrt(eps) |ln k*| + xatol/3, and a
    quadratic maximum can be located only to sqrt(2 dT / |T''|) where dT is the round-off
    of the trace (a few eps times the sum of the magnitudes of its terms).
    """
    f = model_functions(LOCAL)
    eps = np.finfo(float).eps
    checked = 0
    worst = 0.0
    for params in random_parameters(rng, 1500):
        s = analyse(params)
        if not s.oscillatory or s.lambda_lin_m is None or s.omega_closed_form_rad_per_s is None:
            continue  # the derivation applies where x* exists and is a growing complex pair
        v = [getattr(params, name) for name in S]
        ks = 2 * math.pi / s.lambda_lin_m
        h = 1e-3
        T = [f.trace((ks * math.exp(j * h)) ** 2, *v) for j in (-1, 0, 1)]
        curvature = abs(T[0] - 2 * T[1] + T[2]) / h**2  # d^2 tr / d(ln k)^2
        tol1 = math.sqrt(eps) * abs(math.log(ks)) + 1e-12 / 3
        flat = math.sqrt(2 * 8 * eps * trace_term_scale(ks**2, *v) / curvature)
        err = abs(math.log(s.lambda_max_m / s.lambda_lin_m))
        assert err <= 2 * tol1 + flat, params
        worst = max(worst, err / (2 * tol1 + flat))
        checked += 1
    assert checked >= 200
    print(f"closed form vs argmax: {checked} sets, worst error / tolerance = {worst:.2f}")


# ----------------------------------------------------------------------
# The paper's numbers
# ----------------------------------------------------------------------
def test_paper_values():
    p = Parameters()
    s = analyse(p)
    assert round(s.lambda_lin_m * 1e3, 1) == 7.1 and round(s.lambda_max_m * 1e3, 1) == 7.1
    assert s.lambda_lin_paper_m == pytest.approx(s.lambda_lin_m, rel=1e-12)
    assert s.unstable and s.oscillatory and s.paper_unstable and s.paper_oscillatory
    den = math.sqrt(16 * p.mu * p.D / p.a**2) + math.sqrt(2 * p.d_c * p.eta / p.a)
    assert s.alpha == pytest.approx(math.sqrt(p.sigma0 / p.eps_sigma - p.E) / den, rel=1e-14)
    assert s.alpha == pytest.approx(1.38937, abs=1e-5)
    assert s.beta == pytest.approx(math.sqrt(160), rel=1e-14)
    assert s.omega_rad_per_s == pytest.approx(0.063571, rel=1e-4)
    assert s.omega_closed_form_rad_per_s == pytest.approx(s.omega_rad_per_s, rel=1e-8)
    assert s.period_s == pytest.approx(98.84, abs=0.01)
    assert s.growth_rate_per_s == pytest.approx(0.0049466, rel=1e-4)
    # The short-wave band: Re s -> (sigma0/eps_sigma - E)/eta, edge at 0.258 mm = 2.58 a*.
    assert s.growth_rate_limit_per_s == pytest.approx(5 / 240, rel=1e-12)
    assert s.stationary_band_m[0] == 0 and s.stationary_band_m[1] == pytest.approx(
        2.577e-4, rel=1e-3
    )
    # The approximation is 16 % low because sigma0/eps_sigma - E = E/2, not E.
    assert s.lambda_lin_approx_m / s.lambda_lin_m == pytest.approx(0.8356, abs=1e-4)


def test_integrated_coupling_is_stable_at_the_paper_point(rng):
    s = analyse(Parameters(), Model(coupling="integrated"))
    assert not s.unstable and not s.oscillatory and s.lambda_max_m is None
    assert s.reason and "stable" in s.reason
    assert derive(Model(coupling="integrated")).lambda_lin is None
    # Its k -> oo rate is -(E + 2 sigma0 - sigma0/eps_sigma)/eta: C = pi a^2 c adds 2 sigma0
    # of stiffness; 55 Pa at the paper's values.
    for p in [Parameters(), *random_parameters(rng, 20)]:
        s = analyse(p, Model(coupling="integrated"))
        stiffness = p.E + 2 * p.sigma0 - p.sigma0 / p.eps_sigma
        assert -p.eta * s.growth_rate_limit_per_s == pytest.approx(stiffness, rel=1e-12)
    assert -240 * analyse(
        Parameters(), Model("integrated")
    ).growth_rate_limit_per_s == pytest.approx(55)


# ----------------------------------------------------------------------
# Scaling with the cytoplasm viscosity
# ----------------------------------------------------------------------
def test_lambda_lin_scaling_with_mu():
    """The approximation goes as mu^(-1/4) exactly; the exact lambda_max nearly so, with the
    local exponent -1/4 + 1/(S - 4), S = sqrt(a^2 (sigma0/eps_sigma - E)/(D mu)) (from the
    printed formula)."""
    p0 = Parameters()
    mus = p0.mu * np.geomspace(0.8, 1.25, 9)
    spectra = [analyse(p0.replace(mu=float(m))) for m in mus]
    slope_approx = np.polyfit(np.log(mus), np.log([s.lambda_lin_approx_m for s in spectra]), 1)[0]
    slope_exact = np.polyfit(np.log(mus), np.log([s.lambda_max_m for s in spectra]), 1)[0]
    S_ = math.sqrt(p0.a**2 * (p0.sigma0 / p0.eps_sigma - p0.E) / (p0.D * p0.mu))
    assert slope_approx == pytest.approx(-0.25, abs=1e-12)
    assert slope_exact == pytest.approx(-0.25 + 1 / (S_ - 4), abs=2e-4)
    # Over two decades the exact exponent stays within 0.01 of -1/4.
    mus = p0.mu * np.geomspace(0.1, 10, 21)
    lam = [analyse(p0.replace(mu=float(m))).lambda_max_m for m in mus]
    wide = np.polyfit(np.log(mus), np.log(lam), 1)[0]
    assert abs(wide + 0.25) < 0.01
    print(
        f"lambda_max ~ mu^{slope_exact:.4f} at the paper point, mu^{wide:.4f} over mu0 x [0.1, 10]"
    )
