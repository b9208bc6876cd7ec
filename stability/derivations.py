"""What the derivation cache holds for a model: the expressions and their key.

:func:`derived_expressions` is what :func:`stability.spectrum.model_functions`
lambdifies; :mod:`stability.cache` keeps it on disk under :func:`cache_key` and a
hash of the sources it depends on (this module among them, not
:mod:`stability.spectrum`, whose numerical searches do not change an expression:
editing them leaves the shipped files in ``stability/derived`` valid).
"""

from __future__ import annotations

import hashlib

import sympy as sp

from .closed_forms import derive
from .linear import k, linearise, x
from .model import Model

__all__ = ["cache_key", "derived_expressions"]


def derived_expressions(model: Model) -> dict[str, sp.Expr | None]:
    """The expressions :func:`model_functions` lambdifies, derived afresh."""
    lin = linearise(model)
    tr = lin.trace.subs(k, sp.sqrt(x))
    det = lin.det.subs(k, sp.sqrt(x))
    if sp.limit(tr, x, sp.oo) != -sp.oo:  # pragma: no cover - guard on the model
        raise RuntimeError("trace does not diverge to -oo; the k->oo limit needs another branch")
    forms = derive(model)
    return {
        "trace": tr,
        "det": det,
        "limit": sp.limit(det / tr, x, sp.oo),
        "lambda_lin": forms.lambda_lin,
        "omega": forms.omega,
    }


def cache_key(model: Model) -> str:
    """File-name key of ``model`` in the derivation cache (its laws too, if not the paper's)."""
    key = (
        model.coupling
        + "-"
        + hashlib.sha256(" ".join(sorted(model.effects)).encode()).hexdigest()[:8]
    )
    if not model.laws.is_paper:
        key += "-laws-" + hashlib.sha256(repr(model.laws).encode()).hexdigest()[:12]
    return key
