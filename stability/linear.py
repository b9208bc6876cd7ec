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
from functools import cache

import sympy as sp

from .model import SYMBOLS, Model

__all__ = ["LinearSystem", "linearise", "k", "s", "x"]

k = sp.Symbol("k", positive=True)
#: The squared wavenumber, the natural variable of the dispersion relation.
x = sp.Symbol("x", positive=True)
s = sp.Symbol("s")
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
        The two roots :math:`s_\\pm(k)=\\tfrac12\\operatorname{tr}M
        \\pm\\sqrt{\\tfrac14(\\operatorname{tr}M)^2-\\det M}`.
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


@cache
def linearise(model: Model) -> LinearSystem:
    r"""Derive the :class:`LinearSystem` of ``model`` (cached per model).

    The residuals in jet form are differentiated with respect to each jet
    variable at the uniform state; a Fourier mode turns the j-th z-derivative
    into a factor :math:`(ik)^j` and the time derivative into :math:`s`.  This
    is the substitution :math:`\epsilon=\delta\hat\epsilon e^{ikz+st}` to first
    order in :math:`\delta`, without differentiating the exponentials.
    """
    J = model.jet_symbols
    uniform_state = {sym: 0 for sym in J.values()}
    uniform_state[J["g0"]] = 1
    # the perturbation each jet variable carries, per unit amplitude of (ehat, ghat)
    carried = {}
    for j in range(6):
        carried[f"e{j}"] = (sp.I * k) ** j * _e_hat
    for j in range(4):
        carried[f"g{j}"] = (sp.I * k) ** j * _g_hat
    for j in range(3):
        carried[f"w{j}"] = s * (sp.I * k) ** j * _e_hat
    carried["gt"] = s * _g_hat
    rows = []
    uniform = []
    for res in model.jet_residuals:
        uniform.append(sp.simplify(res.xreplace(uniform_state)))
        first = sum(
            sp.diff(res, J[name]).xreplace(uniform_state) * carried[name]
            for name in J
            if res.has(J[name])
        )
        first = sp.expand(first)
        rows.append([first.coeff(_e_hat), first.coeff(_g_hat)])
    L = sp.Matrix(rows)  # L(s) = A - s B, linear in s
    A = L.subs(s, 0).applyfunc(sp.cancel)
    B = (-L.diff(s)).applyfunc(sp.cancel)
    if (L - (A - s * B)).applyfunc(sp.cancel) != sp.zeros(2, 2):  # pragma: no cover
        raise RuntimeError("the linearised model is not linear in s")
    # Every entry is a rational function of k and the parameters: cancel() is
    # a complete simplification for those, and an order of magnitude faster.
    M = (B.inv() * A).applyfunc(sp.cancel)
    tr = sp.factor(sp.cancel(M.trace()))
    det = sp.factor(sp.cancel(M.det()))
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
