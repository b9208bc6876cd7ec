r"""Linearisation of the model about its uniform state, and the dispersion relation.

The uniform state is :math:`\epsilon=0`, :math:`g=\mathcal C/\mathcal C^*=1`.
Inserting :math:`\epsilon=\delta\,\hat\epsilon\,e^{ikz+st}`,
:math:`g=1+\delta\,\hat g\,e^{ikz+st}` into the residuals of
:class:`stability.model.Model` and keeping the order :math:`\delta` gives
:math:`(A(k)-sB(k))\,v=0`, :math:`v=(\hat\epsilon,\hat g)`.  The
:math:`\eta\,\partial_t\epsilon` term makes :math:`B` non-diagonal, so the
matrix of the linear dynamics is :math:`M(k)=B^{-1}A` and the dispersion
relation is :math:`\det(sI-M)=s^2-\operatorname{tr}M\,s+\det M=0`.

Everything here is derived by sympy from the model; nothing is typed in.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from .model import SYMBOLS, Model, _eps, _g, t, z

__all__ = ["LinearSystem", "linearise", "k", "s", "x"]

k = sp.Symbol("k", positive=True)
#: The squared wavenumber, the natural variable of the dispersion relation.
x = sp.Symbol("x", positive=True)
s = sp.Symbol("s")
_delta = sp.Symbol("delta")
_e_hat, _g_hat = sp.symbols("ehat ghat")


@dataclass(frozen=True)
class LinearSystem:
    """The linearised model of one :class:`Model`.

    Attributes
    ----------
    A, B
        2x2 sympy matrices with :math:`(A - sB)v = 0`.
    M
        :math:`B^{-1}A`, the matrix of :math:`\\dot v = Mv`.
    trace, det
        :math:`\\operatorname{tr}M` and :math:`\\det M` as functions of ``k``.
    eigenvalues
        The two roots :math:`s_\\pm(k)=\\tfrac12\\operatorname{tr}M\\pm\\sqrt{\\tfrac14(\\operatorname{tr}M)^2-\\det M}`.
    uniform_residual
        The residuals at the uniform state; zero if it is a steady state.
    """

    model: Model
    A: sp.Matrix
    B: sp.Matrix
    M: sp.Matrix
    trace: sp.Expr
    det: sp.Expr
    eigenvalues: tuple[sp.Expr, sp.Expr]
    uniform_residual: tuple[sp.Expr, sp.Expr]

    def in_x(self, expr: sp.Expr) -> sp.Expr:
        """``expr`` with :math:`k^2` replaced by ``x`` (all our k-dependence is in k^2)."""
        return sp.simplify(expr.subs(k, sp.sqrt(x)))


@lru_cache(maxsize=None)
def linearise(model: Model) -> LinearSystem:
    """Derive the :class:`LinearSystem` of ``model`` (cached per model)."""
    mode = sp.exp(sp.I * k * z + s * t)
    subs = {_eps: _delta * _e_hat * mode, _g: 1 + _delta * _g_hat * mode}
    rows = []
    uniform = []
    for res in model.residuals:
        expr = res.subs(subs).doit()
        uniform.append(sp.simplify(expr.subs(_delta, 0)))
        first = sp.diff(expr, _delta).subs(_delta, 0)
        first = sp.expand(sp.simplify(first / mode))
        rows.append([first.coeff(_e_hat), first.coeff(_g_hat)])
    L = sp.Matrix(rows)  # L(s) = A - s B, linear in s
    A = L.subs(s, 0).applyfunc(sp.simplify)
    B = (-L.diff(s)).applyfunc(sp.simplify)
    if (L - (A - s * B)).applyfunc(sp.simplify) != sp.zeros(2, 2):  # pragma: no cover
        raise RuntimeError("the linearised model is not linear in s")
    M = (B.inv() * A).applyfunc(sp.simplify)
    tr = sp.simplify(M.trace())
    det = sp.simplify(M.det())
    disc = sp.sqrt(tr**2 / 4 - det)
    return LinearSystem(
        model=model,
        A=A,
        B=B,
        M=M,
        trace=tr,
        det=det,
        eigenvalues=(tr / 2 + disc, tr / 2 - disc),
        uniform_residual=tuple(uniform),  # type: ignore[arg-type]
    )


def parameter_values(params) -> dict[sp.Symbol, float]:
    """``{symbol: value}`` for a :class:`~stability.parameters.Parameters`."""
    return {sym: getattr(params, name) for name, sym in SYMBOLS.items()}
