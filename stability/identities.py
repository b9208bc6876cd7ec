"""The derived expressions behind ``--symbolic``, and the identities that link
the paper's printed criteria to them (proved by sympy simplification to zero)."""

from __future__ import annotations

from typing import Any


def lambda_lin_expressions(model) -> dict[str, Any]:
    """Derived and printed λ_lin (sympy), for ``--symbolic``."""
    from .closed_forms import derive, printed

    d, p = derive(model), printed()
    return {
        "x_star = k*^2, derived (d tr M / d k^2 = 0)": d.x_star,
        "lambda_lin, derived = 2 pi / sqrt(x_star)": d.lambda_lin,
        "lambda_lin, printed": p.lambda_lin,
        "lambda_lin, printed approximation": p.lambda_lin_approx,
    }


def criteria_expressions(model) -> dict[str, Any]:
    """Printed criteria and their derived counterparts (sympy), for ``--symbolic``.

    The derived ones are written with :math:`A=\\sigma_0/\\epsilon_\\sigma-E>0`
    (substituting :math:`\\sigma_0=\\epsilon_\\sigma(E+A)`), which lets sympy
    take the square roots.
    """
    import sympy as sp

    from .closed_forms import derive, printed
    from .model import SYMBOLS as S

    d, p = derive(model), printed()
    A = sp.Symbol("A", positive=True)
    sub = {S["sigma0"]: S["eps_sigma"] * (S["E"] + A)}
    out: dict[str, Any] = {
        "alpha, printed (unstable if > 1)": p.alpha,
        "beta, printed (oscillatory if > 1 + alpha^2)": p.beta,
    }
    if d.trace_max is None:
        out["eta tr M(x_star), derived"] = None
        return out
    tr = sp.simplify((S["eta"] * d.trace_max).subs(sub))
    identity = (sp.sqrt(A) - sp.sqrt(16 * S["mu"] * S["D"] / S["a"] ** 2)) ** 2 - 2 * S["d_c"] * S[
        "eta"
    ] / S["a"]
    out["eta tr M(x_star), derived (unstable if > 0)"] = tr
    out["eta tr M(x_star) - [(sqrt(A) - sqrt(16 mu D/a^2))^2 - 2 d_c eta/a], simplified"] = (
        sp.simplify(tr - identity)
    )
    w2 = sp.simplify((d.omega**2).subs(sub))
    out["omega^2 = det M - tr M^2/4 at x_star, derived (complex pair if > 0)"] = w2
    out["omega^2 at D = 0 minus (d_c/a)^2 (beta^2 - (1 + alpha^2)^2), simplified"] = sp.simplify(
        w2.subs(S["D"], 0)
        - ((S["d_c"] / S["a"]) ** 2 * (p.beta**2 - (1 + p.alpha**2) ** 2)).subs(sub).subs(S["D"], 0)
    )
    return out
