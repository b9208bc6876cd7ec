r"""The mechanochemical tube model of Julien & Alim (PNAS 2018), stated once, in sympy.

The paper's equations, with radius :math:`a(z,t)`, integrated chemical
:math:`\mathcal C(z,t)=\pi a^2 c`, strain :math:`\epsilon=(a-a^*)/a^*`:

.. math::

    \partial_t a^2 &= -\partial_z (a^2 \bar u), \qquad
    \bar u = -\frac{a^2}{8\mu}\partial_z(\sigma_c+\sigma_e), \\
    \sigma_e &= E\epsilon + \kappa\epsilon^3 + \eta\,\partial_t\epsilon
               ,\qquad
    \sigma_c = \sigma_0 \frac{X}{X^*}\Big(1-\frac{\epsilon}{\epsilon_\sigma}\Big), \\
    \partial_t\mathcal C &= 2\pi a\Big[p_c\Big(1+\frac{\epsilon}{\epsilon_c}\Big)
        - d_c\frac{\mathcal C}{\pi a^2}\Big]
        + \partial_z\Big[-\mathcal C\bar u + \Big(D+\frac{a^2\bar u^2}{48D}\Big)
          \pi a^2\,\partial_z\frac{\mathcal C}{\pi a^2}\Big].

``X`` is the coupling variable of the contractile stress: the integrated
amount :math:`\mathcal C` as printed (``coupling="integrated"``), or the local
concentration :math:`c=\mathcal C/\pi a^2` (``coupling="local"``).  Only the
local coupling reproduces the paper's closed forms (see ``stability.closed_forms``),
so it is the default.

The model has a band of short wavelengths (a few radii) with a positive real
eigenvalue whose growth rate tends to :math:`(\sigma_0/\epsilon_\sigma-E)/\eta`
as :math:`k\to\infty`, at scales where lubrication theory does not hold;
``stability.spectrum`` locates its edge and ``simulate`` projects it out.

The unknowns used downstream are :math:`\epsilon` and the normalised amount
:math:`g=\mathcal C/\mathcal C^*`, :math:`\mathcal C^*=\pi a^{*2}p_c/d_c`;
:math:`p_c` drops out.  Time derivatives enter only as :math:`w=\partial_t\epsilon`
and :math:`\partial_t g`, so each equation is a *residual* that is linear in
them: the volume equation is an elliptic problem for :math:`w` (from the
:math:`\eta\,\partial_t\epsilon` term), the chemical equation then gives
:math:`\partial_t g` explicitly.  The solvers in ``simulate`` implement the
same residuals in numpy and ``tests`` check both agree.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property

import sympy as sp

__all__ = [
    "EFFECTS",
    "PAPER_EFFECTS",
    "COUPLINGS",
    "Model",
    "SYMBOLS",
    "z",
    "t",
    "validate_effects",
]

#: Every physical term that can be switched.
EFFECTS: tuple[str, ...] = (
    "advection",
    "diffusion",
    "taylor_dispersion",
    "stretch_release",
    "strain_softening",
    "nonlinear_elasticity",
)
#: The model as the paper prints it.
PAPER_EFFECTS: frozenset[str] = frozenset(EFFECTS)
COUPLINGS: tuple[str, ...] = ("local", "integrated")

z, t = sp.symbols("z t", real=True)

#: Parameter symbols, keyed by the public parameter names.
SYMBOLS: dict[str, sp.Symbol] = {
    "mu": sp.Symbol("mu", positive=True),
    "a": sp.Symbol("a_s", positive=True),  # a*
    "E": sp.Symbol("E", positive=True),
    "eta": sp.Symbol("eta", positive=True),
    "kappa": sp.Symbol("kappa", nonnegative=True),
    "sigma0": sp.Symbol("sigma_0", positive=True),
    "D": sp.Symbol("D", positive=True),
    "d_c": sp.Symbol("d_c", positive=True),
    "eps_c": sp.Symbol("epsilon_c", positive=True),
    "eps_sigma": sp.Symbol("epsilon_sigma", positive=True),
}

# Fields in the paper's variables and in the solvers' variables.
_a = sp.Function("a")(z, t)
_C = sp.Function("C")(z, t)
_eps = sp.Function("epsilon")(z, t)
_g = sp.Function("g")(z, t)
_p_c = sp.Symbol("p_c", positive=True)


def validate_effects(effects: Iterable[str]) -> frozenset[str]:
    """Return ``effects`` as a frozenset, rejecting unknown names."""
    out = frozenset(effects)
    unknown = out - set(EFFECTS)
    if unknown:
        raise ValueError(f"unknown effect {sorted(unknown)[0]!r}; known: {', '.join(EFFECTS)}")
    return out


@dataclass(frozen=True)
class Model:
    """The nonlinear model with a choice of stress coupling and of effects.

    Parameters
    ----------
    coupling
        ``"local"`` (contractile stress proportional to c, the default) or
        ``"integrated"`` (proportional to :math:`\\mathcal C` as printed).
    effects
        The physical terms that are switched on; default: the paper's model.
    """

    coupling: str = "local"
    effects: frozenset[str] = PAPER_EFFECTS

    def __post_init__(self) -> None:
        if self.coupling not in COUPLINGS:
            raise ValueError(f"unknown coupling {self.coupling!r}; known: {', '.join(COUPLINGS)}")
        object.__setattr__(self, "effects", validate_effects(self.effects))

    def has(self, effect: str) -> bool:
        return effect in self.effects

    # ------------------------------------------------------------------
    # The paper's statement, in a(z, t) and C(z, t).
    # ------------------------------------------------------------------
    @cached_property
    def paper_equations(self) -> tuple[sp.Expr, sp.Expr]:
        """Residuals (volume, chemical) of the model in the paper's variables.

        Each residual is ``lhs - rhs`` of the printed equation, so a solution
        makes both vanish.
        """
        S = SYMBOLS
        a_s, mu, D = S["a"], S["mu"], S["D"]
        C_s = sp.pi * a_s**2 * _p_c / S["d_c"]  # uniform state
        eps = (_a - a_s) / a_s
        sigma_e = S["E"] * eps + S["eta"] * sp.diff(eps, t)
        if self.has("nonlinear_elasticity"):
            sigma_e += S["kappa"] * eps**3
        if self.coupling == "integrated":
            activation = _C / C_s
        else:
            activation = (_C / (sp.pi * _a**2)) / (C_s / (sp.pi * a_s**2))
        sigma_c = S["sigma0"] * activation
        if self.has("strain_softening"):
            sigma_c *= 1 - eps / S["eps_sigma"]
        u = -(_a**2) / (8 * mu) * sp.diff(sigma_c + sigma_e, z)
        volume = sp.diff(_a**2, t) + sp.diff(_a**2 * u, z)

        release = _p_c * (1 + eps / S["eps_c"]) if self.has("stretch_release") else _p_c
        reaction = 2 * sp.pi * _a * (release - S["d_c"] * _C / (sp.pi * _a**2))
        flux = sp.Integer(0)
        if self.has("advection"):
            flux += -_C * u
        dispersivity = sp.Integer(0)
        if self.has("diffusion"):
            dispersivity += D
        if self.has("taylor_dispersion"):
            dispersivity += _a**2 * u**2 / (48 * D)
        flux += dispersivity * sp.pi * _a**2 * sp.diff(_C / (sp.pi * _a**2), z)
        chemical = sp.diff(_C, t) - (reaction + sp.diff(flux, z))
        return volume, chemical

    # ------------------------------------------------------------------
    # The same equations in the solvers' variables eps(z, t), g(z, t).
    # ------------------------------------------------------------------
    @cached_property
    def residuals(self) -> tuple[sp.Expr, sp.Expr]:
        """Residuals in :math:`\\epsilon(z,t)` and :math:`g=\\mathcal C/\\mathcal C^*`.

        The volume residual is divided by :math:`a^{*2}` and the chemical one
        by :math:`\\mathcal C^*`, so both are rates of O(1) quantities;
        :math:`p_c` drops out.
        """
        S = SYMBOLS
        a_s = S["a"]
        C_s = sp.pi * a_s**2 * _p_c / S["d_c"]
        subs = {_a: a_s * (1 + _eps), _C: C_s * _g}
        volume, chemical = self.paper_equations
        volume = volume.subs(subs).doit() / a_s**2
        chemical = chemical.subs(subs).doit() / C_s
        # p_c cancels between the reaction and C*; sympy leaves it as p_c/p_c.
        chemical = chemical.subs(_p_c, 1)
        return volume, chemical

    # ------------------------------------------------------------------
    # Jet form: derivatives replaced by plain symbols, for lambdify.
    # ------------------------------------------------------------------
    @cached_property
    def jet_symbols(self) -> dict[str, sp.Symbol]:
        """Symbols standing for the fields and their derivatives.

        ``e0..e5`` are :math:`\\partial_z^j\\epsilon`, ``g0..g3`` are
        :math:`\\partial_z^j g`, ``w0..w2`` are :math:`\\partial_z^j\\partial_t\\epsilon`,
        ``gt`` is :math:`\\partial_t g`.
        """
        names = [f"e{j}" for j in range(6)] + [f"g{j}" for j in range(4)]
        names += [f"w{j}" for j in range(3)] + ["gt"]
        return {n: sp.Symbol(n, real=True) for n in names}

    @cached_property
    def jet_residuals(self) -> tuple[sp.Expr, sp.Expr]:
        """:attr:`residuals` with every derivative replaced by a jet symbol."""
        J = self.jet_symbols
        out = []
        for res in self.residuals:
            rules: dict[sp.Expr, sp.Expr] = {}
            for d in res.atoms(sp.Derivative):
                counts = dict(d.variable_count)
                nz, nt = counts.get(z, 0), counts.get(t, 0)
                if d.expr == _eps and nt == 0:
                    rules[d] = J[f"e{nz}"]
                elif d.expr == _eps and nt == 1:
                    rules[d] = J[f"w{nz}"]
                elif d.expr == _g and nt == 0:
                    rules[d] = J[f"g{nz}"]
                elif d.expr == _g and (nt, nz) == (1, 0):
                    rules[d] = J["gt"]
                else:  # pragma: no cover - a guard on the derivation itself
                    raise RuntimeError(f"no jet symbol for {d}")
            res = res.xreplace(rules).xreplace({_eps: J["e0"], _g: J["g0"]})
            out.append(res)
        return tuple(out)  # type: ignore[return-value]

    def lambdify_residuals(self):
        """Numpy functions ``(params, jets) -> residual`` for both equations.

        ``params`` is a :class:`~stability.parameters.Parameters`, ``jets`` a
        mapping from jet names (see :attr:`jet_symbols`) to arrays.
        """
        J = self.jet_symbols
        par = list(SYMBOLS.values())
        args = par + list(J.values())
        fns = [sp.lambdify(args, r, "numpy") for r in self.jet_residuals]

        def evaluate(params, jets):
            values = [getattr(params, name) for name in SYMBOLS]
            values += [jets.get(name, 0.0) for name in J]
            return tuple(f(*values) for f in fns)

        return evaluate
