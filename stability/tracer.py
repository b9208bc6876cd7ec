r"""A passive tracer carried by the tube's flow: its equation, stated in sympy.

A dye (or any solute that does not act on the wall) of concentration
:math:`\theta(z,t)` is advected by the lubrication flow :math:`\bar u` of the
model (:attr:`stability.model.Model.mean_velocity`) and spreads by Taylor
dispersion, exactly as the contraction-triggering chemical does but without its
reactions and with a diffusivity :math:`D_\theta` of its own:

.. math::

    \partial_t(\pi a^2\theta)=\partial_z\Big[-\pi a^2\theta\bar u
        +\Big(D_\theta+\frac{a^2\bar u^2}{48D_\theta}\Big)\pi a^2\partial_z\theta\Big].

The effect switches of the model apply: without ``advection`` the tracer is
not carried, without ``diffusion`` or ``taylor_dispersion`` the corresponding
term is absent.  The solvers evolve :math:`h=(a/a^*)^2\theta`, the amount per
reference cross-section, in conservation form; :func:`tracer_residual` is the
equation in those variables (divided by :math:`\pi a^{*2}`), and
``tests/simulate/engine/test_tracer.py`` checks the solvers' tendencies against
it.  It has no feedback on the wall: the model's two equations do not contain
:math:`\theta`.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from .model import SYMBOLS, Model, field_symbols, t, z

__all__ = ["D_TRACER", "tracer_equation", "tracer_residual", "lambdify_tracer_residual"]

#: The tracer's diffusivity :math:`D_\theta` [m^2/s].
D_TRACER = sp.Symbol("D_theta", positive=True)

_theta = sp.Function("theta")(z, t)
_h = sp.Function("h")(z, t)


def tracer_equation(model: Model) -> sp.Expr:
    """The residual of the tracer's equation in the paper's variables ``a``, ``C``, ``theta``."""
    a = field_symbols()["a"]
    u = model.mean_velocity
    flux = sp.Integer(0)
    if model.has("advection"):
        flux += -sp.pi * a**2 * _theta * u
    dispersivity = sp.Integer(0)
    if model.has("diffusion"):
        dispersivity += D_TRACER
    if model.has("taylor_dispersion"):
        dispersivity += a**2 * u**2 / (48 * D_TRACER)
    flux += dispersivity * sp.pi * a**2 * sp.diff(_theta, z)
    return sp.diff(sp.pi * a**2 * _theta, t) - sp.diff(flux, z)


@cache
def tracer_residual(model: Model) -> sp.Expr:
    r"""The tracer's residual in the solvers' variables :math:`\epsilon`, :math:`g`,
    :math:`h=(1+\epsilon)^2\theta`, divided by :math:`\pi a^{*2}`, with every
    derivative a jet symbol (:func:`jet_symbols`)."""
    f = field_symbols()
    a_s = SYMBOLS["a"]
    C_s = sp.pi * a_s**2 * sp.Symbol("p_c", positive=True) / SYMBOLS["d_c"]
    one = 1 + f["epsilon"]
    subs = {f["a"]: a_s * one, f["C"]: C_s * f["g"], _theta: _h / one**2}
    res = (tracer_equation(model).subs(subs).doit() / (sp.pi * a_s**2)).subs(
        sp.Symbol("p_c", positive=True), 1
    )
    J = jet_symbols(model)
    rules: dict[sp.Expr, sp.Expr] = {}
    for d in res.atoms(sp.Derivative):
        counts = dict(d.variable_count)
        nz, nt = counts.get(z, 0), counts.get(t, 0)
        base = {f["epsilon"]: ("e", "w"), f["g"]: ("g", "gt"), _h: ("h", "ht")}[d.expr]
        if nt == 0:
            rules[d] = J[f"{base[0]}{nz}"]
        elif nt == 1 and base[0] == "e":
            rules[d] = J[f"w{nz}"]
        elif (nt, nz) == (1, 0):
            rules[d] = J[base[1]]
        else:  # pragma: no cover - a guard on the derivation
            raise RuntimeError(f"no jet symbol for {d}")
    return res.xreplace(rules).xreplace({f["epsilon"]: J["e0"], f["g"]: J["g0"], _h: J["h0"]})


def jet_symbols(model: Model) -> dict[str, sp.Symbol]:
    """The model's jet symbols (:attr:`Model.jet_symbols`) and ``h0..h2``, ``ht``."""
    J = dict(model.jet_symbols)
    J |= {f"h{j}": sp.Symbol(f"h{j}", real=True) for j in range(3)}
    J["ht"] = sp.Symbol("ht", real=True)
    return J


def lambdify_tracer_residual(model: Model):
    """A numpy function ``(params, D_theta, jets) -> residual`` of the tracer's equation
    (``jets`` as for :meth:`Model.lambdify_residuals`, with ``h0..h2``, ``ht``)."""
    J = jet_symbols(model)
    args = [*SYMBOLS.values(), D_TRACER, *J.values()]
    fn = sp.lambdify(args, tracer_residual(model), "numpy")

    def evaluate(params, D_theta, jets):
        values = [getattr(params, name) for name in SYMBOLS] + [D_theta]
        return fn(*values, *[jets.get(name, 0.0) for name in J])

    return evaluate
