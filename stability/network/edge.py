r"""The linearised tube on one edge, in the variables that are continuous at a node.

:mod:`stability.linear` gives, for a Fourier mode :math:`e^{ikz+st}`, the system
:math:`L(s,x)\,v=0` with :math:`x=k^2` and :math:`v=(\hat\epsilon,\hat g)`.  It
is affine in :math:`x`, :math:`L=L_0(s)+x\,L_1(s)`, because every residual is a
conservation law whose flux is linear in the gradients.  On an edge the
perturbation is any solution of the ODE system :math:`L_0v-L_1v''=0`.  In the
*junction variables* :math:`u=(\hat\sigma,\hat c)=S(s)\,v`, the stress (the
lubrication pressure) and the local concentration :math:`c/c^*`, that system
reads

.. math::

    u'' = -X(s)\,u, \qquad X = -F^{-1}G,\quad F=L_1S^{-1},\quad G=L_0S^{-1},

and the residuals' fluxes (per reference area, in the residuals'
normalisation) are :math:`\Phi=-F\,u'`.  Here :math:`F` does not depend on
:math:`s` and :math:`S` does not depend on the radius: the derivation checks
both.  For the paper's model

.. math::

    F=\begin{pmatrix}a^2/8\mu&0\\a^2/8\mu&D\end{pmatrix},

the volume flux :math:`q=-(a^2/8\mu)\hat\sigma'` and the chemical flux
:math:`q-D\hat c'` (advection of the uniform concentration plus diffusion).

On edge :math:`e` the same expressions hold with the parameter ``a`` set to the
edge's radius :math:`a_e` (its own normalisation: :math:`\epsilon=(a-a_e)/a_e`,
:math:`g=\mathcal C/\pi a_e^2c^*`); the eigenvalues of :math:`X_e(s)` are the
squared wavenumbers :math:`x_{1,2}(s)` of the edge's two characteristic roots.
:math:`X` has a pole where :math:`\det S=0`, :math:`s=(\sigma_0/\epsilon_\sigma-E)/\eta`
for the paper's laws: the :math:`k\to\infty` limit of the tube's growth rate,
where the short-wave band accumulates.

Everything is derived by sympy from :class:`stability.model.Model`; the
finite-volume coefficients (:class:`PointCoefficients`) come from the same
model's pointwise pieces, the ones the engine generates its terms from.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cache, cached_property
from pathlib import Path

import numpy as np
import sympy as sp

from ..cache import cached_expressions
from ..derivations import cache_key
from ..laws import EPS, G
from ..linear import k, linearise, s, x
from ..model import SYMBOLS, V2, Model
from ..parameters import Parameters

__all__ = ["EdgeOperator", "PointCoefficients", "edge_operator"]

_A = SYMBOLS["a"]
_ARGS = [s, *SYMBOLS.values()]


@dataclass(frozen=True)
class EdgeOperator:
    """The linearised tube in junction variables (sympy), and its numeric form.

    Attributes
    ----------
    S
        :math:`u=S(s)v`: ``(sigma_hat [Pa], c_hat)`` from ``(eps_hat, g_hat)``.
    F
        The flux matrix, :math:`\\Phi=-F u'` [m^2/(Pa s), m^2/s].
    X
        :math:`u''=-X(s)u`; its eigenvalues are the squared wavenumbers.
    pole
        The growth rate where :math:`\\det S=0` (a pole of ``X``) [1/s].
    """

    model: Model
    S: sp.Matrix
    F: sp.Matrix
    X: sp.Matrix
    pole: sp.Expr

    @cached_property
    def _functions(self):
        # nested lists, not one array: an entry that is a constant stays a scalar
        lam = lambda e: sp.lambdify(_ARGS, e.tolist(), "numpy")  # noqa: E731
        return lam(self.X), lam(self.F), lam(self.S.inv()), sp.lambdify(_ARGS, self.pole, "numpy")

    @staticmethod
    def _values(params: Parameters, a, values=None) -> list:
        values = {"a": a} | dict(values or {})
        return [values.get(name, getattr(params, name)) for name in SYMBOLS]

    def X_at(self, s_value, params: Parameters, radii) -> np.ndarray:
        """:math:`X` at growth rate(s) ``s_value`` for each radius: shape
        ``broadcast(s, radii) + (2, 2)``, complex."""
        s_value, radii = np.broadcast_arrays(np.asarray(s_value, complex), np.asarray(radii, float))
        return _stack(self._functions[0](s_value, *self._values(params, radii)), s_value.shape)

    def F_at(self, params: Parameters, radii) -> np.ndarray:
        """:math:`F` for each radius, shape ``radii.shape + (2, 2)``."""
        radii = np.asarray(radii, float)
        return _stack(self._functions[1](0.0, *self._values(params, radii)), radii.shape).real

    def S_inv_at(self, s_value, params: Parameters, values=None) -> np.ndarray:
        """:math:`S^{-1}(s)` (``(eps_hat, g_hat)`` from ``(sigma_hat, c_hat)``), ``(2, 2)``;
        ``values`` replace parameters (a bag's wall, :meth:`~stability.network.Bag.wall_values`)."""
        values = self._values(params, params.a, values)
        return _stack(self._functions[2](complex(s_value), *values), ())

    def pole_at(self, params: Parameters) -> float:
        return float(self._functions[3](0.0, *self._values(params, params.a)))


def _stack(entries, shape) -> np.ndarray:
    """A lambdified matrix (nested lists of arrays or scalars) as ``shape + (2, 2)``."""
    out = np.empty(tuple(shape) + (2, 2), complex)
    for i in range(2):
        for j in range(2):
            out[..., i, j] = entries[i][j]
    return out


@cache
def edge_operator(model: Model) -> EdgeOperator:
    """The :class:`EdgeOperator` of ``model``, cached per model in memory and on disk.

    The derivation takes a few seconds of sympy; its result is kept by
    :func:`stability.cache.cached_expressions` under a key holding this module's
    source, so an edit here derives afresh.

    Raises
    ------
    ValueError
        If diffusion is switched off: the chemical then has no gradient flux, the
        edge problem is of lower order and the junction conditions of
        ``docs/networks.md`` do not apply.
    """
    if not model.has("diffusion"):
        raise ValueError(
            "the network spectrum needs the diffusion effect: without it the chemical has no"
            " gradient flux and the concentration need not be continuous at a node"
        )
    here = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:12]
    ex = cached_expressions(f"network-edge-{cache_key(model)}-{here}", lambda: _derive(model))
    matrix = lambda name: sp.Matrix(2, 2, [ex[f"{name}{i}"] for i in range(4)])  # noqa: E731
    return EdgeOperator(model=model, S=matrix("S"), F=matrix("F"), X=matrix("X"), pole=ex["pole"])


def _derive(model: Model) -> dict[str, sp.Expr]:
    """The entries of ``S``, ``F``, ``X`` (row by row) and the pole, derived afresh."""
    lin = linearise(model)
    if any(sp.simplify(r) != 0 for r in lin.uniform_residual):  # pragma: no cover - guard
        raise RuntimeError("the uniform state is not a steady state")
    L = (lin.A - s * lin.B).applyfunc(lambda e: sp.cancel(e.subs(k, sp.sqrt(x))))
    L1 = L.diff(x).applyfunc(sp.cancel)
    L0 = L.subs(x, 0).applyfunc(sp.cancel)
    if (L - L0 - x * L1).applyfunc(sp.cancel) != sp.zeros(2, 2):  # pragma: no cover - guard
        raise RuntimeError("the linearised model is not affine in k^2")
    # The junction variables: the total stress P + eta d(eps)/dt and c/c* = g/(1+eps)^2,
    # linearised at the uniform state (eps, g) = (0, 1).
    at = {EPS: 0, G: 1}
    P = model.pointwise["stress"]
    c_tilde = G / (1 + EPS) ** 2
    S = sp.Matrix(
        [
            [sp.diff(P, EPS).subs(at) + SYMBOLS["eta"] * s, sp.diff(P, G).subs(at)],
            [sp.diff(c_tilde, EPS).subs(at), sp.diff(c_tilde, G).subs(at)],
        ]
    ).applyfunc(sp.cancel)
    if S.has(_A):  # pragma: no cover - guard: the variables must not depend on the radius
        raise RuntimeError("the junction variables depend on the radius")
    S_inv = S.inv().applyfunc(sp.cancel)
    F = (L1 * S_inv).applyfunc(sp.cancel)
    if F.has(s):  # pragma: no cover - guard
        raise RuntimeError("the flux matrix depends on s")
    X = (-F.inv() * (L0 * S_inv)).applyfunc(sp.cancel)
    pole = sp.solve(sp.cancel(S.det()), s)
    if len(pole) != 1:  # pragma: no cover - guard
        raise RuntimeError(f"det S has {len(pole)} roots in s")
    out = {"pole": pole[0]}
    for name, M in (("S", S), ("F", F), ("X", X)):
        out |= {f"{name}{i}": e for i, e in enumerate(M)}
    return out


@dataclass(frozen=True)
class PointCoefficients:
    r"""The linearised pointwise pieces of the finite-volume scheme, SI.

    At the uniform state: :math:`\hat P=P_\epsilon\hat\epsilon+P_g\hat g`, the
    viscous factor :math:`c_0=2/\eta`, the reaction
    :math:`\hat R=R_\epsilon(a)\hat\epsilon+R_g(a)\hat g`, the mobility
    :math:`m_0(a)`, the diffusivity ``D0`` (the dispersivity at zero flow) and
    whether the chemical is advected.  ``R_eps``, ``R_g`` and ``mobility`` are
    functions of the radius.
    """

    P_eps: float
    P_g: float
    c0: float
    D0: float
    advects: bool
    _reaction: tuple
    _mobility: object

    def reaction(self, radii) -> tuple[np.ndarray, np.ndarray]:
        radii = np.asarray(radii, float)
        return tuple(np.broadcast_to(f(radii), radii.shape) * 1.0 for f in self._reaction)

    def mobility(self, radii) -> np.ndarray:
        radii = np.asarray(radii, float)
        return np.broadcast_to(self._mobility(radii), radii.shape) * 1.0


def point_coefficients(model: Model, params: Parameters, values=None) -> PointCoefficients:
    """:class:`PointCoefficients` of ``model`` at ``params`` (radius-dependent pieces
    as functions of the radius); ``values`` replace parameters (a bag's wall)."""
    pieces = model.pointwise
    at = {EPS: 0, G: 1, V2: 0}
    given = {name: getattr(params, name) for name in SYMBOLS} | dict(values or {})
    values = {sym: given[name] for name, sym in SYMBOLS.items() if name != "a"}

    def number(expr) -> float:
        return float(expr.subs(at).subs(values).subs(_A, params.a))

    def of_radius(expr):
        return sp.lambdify(_A, expr.subs(at).subs(values), "numpy")

    P, R = pieces["stress"], pieces["reaction"]
    dispersivity = pieces["dispersivity"]
    return PointCoefficients(
        P_eps=number(sp.diff(P, EPS)),
        P_g=number(sp.diff(P, G)),
        c0=number(pieces["viscous"]),
        D0=0.0 if dispersivity is None else number(dispersivity),
        advects=model.has("advection"),
        _reaction=(of_radius(sp.diff(R, EPS)), of_radius(sp.diff(R, G))),
        _mobility=of_radius(pieces["mobility"]),
    )
