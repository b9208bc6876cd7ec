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
same residuals (their pointwise pieces are generated from :attr:`Model.pointwise`)
and ``tests`` check both agree.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property

import sympy as sp

from .laws import EPS, PAPER_LAWS, LawError, Laws, law_variable

__all__ = [
    "EFFECTS",
    "PAPER_EFFECTS",
    "COUPLINGS",
    "Model",
    "SYMBOLS",
    "z",
    "t",
    "validate_effects",
    "model_from_table",
    "field_symbols",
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
#: The squared flow speed scaled by the cross-section, the dispersivity's variable.
V2 = sp.Symbol("v2", nonnegative=True)


def field_symbols() -> dict[str, sp.Expr]:
    """The model's fields as sympy functions of ``(z, t)``: ``a``, ``C`` (the paper's
    variables) and ``epsilon``, ``g`` (the solvers'), for equations built on the
    model (:mod:`stability.tracer`)."""
    return {"a": _a, "C": _C, "epsilon": _eps, "g": _g}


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
    laws: Laws = PAPER_LAWS

    def __post_init__(self) -> None:
        if self.coupling not in COUPLINGS:
            raise ValueError(f"unknown coupling {self.coupling!r}; known: {', '.join(COUPLINGS)}")
        object.__setattr__(self, "effects", validate_effects(self.effects))
        self.laws.validate(self.coupling)
        self.law_expressions  # noqa: B018  (refuses a law for a switched-off effect now)

    @cached_property
    def law_expressions(self) -> dict[str, sp.Expr]:
        """Each constitutive law (:mod:`stability.laws`) as a sympy expression of its variable."""
        return {
            law: self.laws.expression(law, self.coupling, self.effects)
            for law in ("elastic", "activation", "softening", "release")
        }

    def law(self, name: str, argument: sp.Expr) -> sp.Expr:
        """Law ``name`` with its variable replaced by ``argument``."""
        var = law_variable(name, self.coupling)
        return self.law_expressions[name].xreplace({var: argument})

    def has(self, effect: str) -> bool:
        return effect in self.effects

    # ------------------------------------------------------------------
    # The paper's statement, in a(z, t) and C(z, t).
    # ------------------------------------------------------------------
    @cached_property
    def mean_velocity(self) -> sp.Expr:
        r"""The cross-section's mean flow speed :math:`\bar u=-\frac{a^2}{8\mu}
        \partial_z(\sigma_c+\sigma_e)` in the paper's variables :math:`a(z,t)`,
        :math:`\mathcal C(z,t)` (lubrication)."""
        S = SYMBOLS
        a_s, mu = S["a"], S["mu"]
        C_s = sp.pi * a_s**2 * _p_c / S["d_c"]  # uniform state
        eps = (_a - a_s) / a_s
        sigma_e = self.law("elastic", eps) + S["eta"] * sp.diff(eps, t)
        if self.coupling == "integrated":
            activation = _C / C_s
        else:
            activation = (_C / (sp.pi * _a**2)) / (C_s / (sp.pi * a_s**2))
        sigma_c = S["sigma0"] * self.law("activation", activation) * self.law("softening", eps)
        return -(_a**2) / (8 * mu) * sp.diff(sigma_c + sigma_e, z)

    @cached_property
    def paper_equations(self) -> tuple[sp.Expr, sp.Expr]:
        """Residuals (volume, chemical) of the model in the paper's variables.

        Each residual is ``lhs - rhs`` of the printed equation, so a solution
        makes both vanish.
        """
        S = SYMBOLS
        a_s, D = S["a"], S["D"]
        eps = (_a - a_s) / a_s
        u = self.mean_velocity
        volume = sp.diff(_a**2, t) + sp.diff(_a**2 * u, z)

        release = _p_c * self.law("release", eps)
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
    # The solvers' pointwise pieces, from the same laws.
    # ------------------------------------------------------------------
    @cached_property
    def pointwise(self) -> dict[str, sp.Expr | None]:
        r"""The pointwise pieces the solvers assemble, in ``eps``, ``g`` and ``v2``.

        ``simulate.engine.terms`` generates its functions from these (see its
        docstring for how they make the conservation form):

        * ``stress`` :math:`P(\epsilon,g)`, the stress without its viscous part;
        * ``mobility`` :math:`m(\epsilon)=a^{*2}(1+\epsilon)^4/8\mu`;
        * ``viscous`` :math:`c(\epsilon)=2(1+\epsilon)/\eta`;
        * ``reaction`` :math:`R(\epsilon,g)=\frac{2d_c}{a^*}[(1+\epsilon)\,
          \mathrm{release}(\epsilon)-g/(1+\epsilon)]`;
        * ``dispersivity`` :math:`\mathcal D(v_2)` with :math:`v_2=q^2/(1+\epsilon)^2`,
          or ``None`` when diffusion and Taylor dispersion are both off.

        ``g`` is :math:`\mathcal C/\mathcal C^*`; the activation's argument is
        :math:`c/c^*=g/(1+\epsilon)^2` (local coupling) or :math:`g`.
        """
        S = SYMBOLS
        one = 1 + EPS
        g = law_variable("activation", "integrated")
        argument = g / one**2 if self.coupling == "local" else g
        active = S["sigma0"] * self.law("activation", argument) * self.law("softening", EPS)
        dispersivity = sp.Integer(0)
        if self.has("diffusion"):
            dispersivity += S["D"]
        if self.has("taylor_dispersion"):
            dispersivity += S["a"] ** 2 * V2 / (48 * S["D"])
        return {
            "stress": self.law("elastic", EPS) + active,
            "mobility": S["a"] ** 2 * one**4 / (8 * S["mu"]),
            "viscous": 2 * one / S["eta"],
            "reaction": 2 * S["d_c"] / S["a"] * (one * self.law("release", EPS) - g / one),
            "dispersivity": dispersivity if dispersivity != 0 else None,
        }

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


def model_from_table(
    table: Mapping, coupling: str, effects: Iterable[str], values: Mapping[str, float]
) -> Model:
    """The :class:`Model` of a scene's ``[model]`` table: its ``laws`` and ``constants``.

    ``values`` are the scene's parameter values, at which the laws are checked
    (:meth:`stability.laws.Laws.check_at`).

    Raises
    ------
    LawError
        One line starting with the key at fault (``model.laws.activation: ...``).
    """
    tables = {}
    for key in ("laws", "constants"):
        value = table.get(key, {})
        if not isinstance(value, Mapping):
            raise LawError(f"model.{key}: must be a table ([model.{key}]), got {value!r}")
        tables[key] = dict(value)
    for law, text in tables["laws"].items():
        if not isinstance(text, str):
            raise LawError(f"model.laws.{law}: must be a string, got {text!r}")
    try:
        laws = Laws.from_tables(tables["laws"], tables["constants"], coupling)
        model = Model(coupling=coupling, effects=frozenset(effects), laws=laws)
        laws.check_at(values, coupling, model.effects)
    except LawError as exc:
        raise LawError(f"model.{exc}") from None
    return model
