r"""The model's physical terms in numpy: pointwise pieces the solvers assemble.

The solvers evolve the normalised cross-section :math:`A=(a/a^*)^2=(1+\epsilon)^2`
and the normalised amount :math:`g=\mathcal C/\mathcal C^*`, both in
conservation form, so that volume and chemical balance hold to round-off:

.. math::

    \partial_t A = -\partial_z q, \qquad
    \partial_t g = R - \partial_z F,

with the volume flux :math:`q=Q/\pi a^{*2}=-m\,\partial_z\sigma`, the mobility
:math:`m=a^{*2}(1+\epsilon)^4/8\mu`, and the total stress
:math:`\sigma=P+\eta\,\partial_t\epsilon` where :math:`P` is everything in
:math:`\sigma_e+\sigma_c` but the viscous term.  Since
:math:`\partial_tA=2(1+\epsilon)\partial_t\epsilon`, :math:`\sigma` solves the
elliptic problem

.. math::

    c\,\sigma-\partial_z(m\,\partial_z\sigma)=c\,P,\qquad c=2(1+\epsilon)/\eta.

The chemical flux is :math:`F=\tilde c\,q-\mathcal D\,(1+\epsilon)^2\partial_z\tilde c`
with :math:`\tilde c=c/c^*=g/(1+\epsilon)^2` and the dispersivity
:math:`\mathcal D=D+a^2\bar u^2/48D`, :math:`\bar u=q/(1+\epsilon)^2`; the
reaction is :math:`R=r[(1+\epsilon)(1+\epsilon/\epsilon_c)-g/(1+\epsilon)]`,
:math:`r=2d_c/a^*`.  These are the residuals of :class:`stability.model.Model`
rewritten; ``tests/simulate/engine/test_terms.py`` checks they agree.

Nothing here is written by hand: :func:`assemble` generates each function from
the sympy expression :attr:`stability.model.Model.pointwise` (built from the
model's constitutive laws, :mod:`stability.laws`, the paper's or a scene's
variant) by :func:`sympy.lambdify` with common subexpressions eliminated.  A
switched-off effect is absent from those expressions, so it costs nothing.
The generated code is plain arithmetic and ``exp log sqrt tanh``, which call
numpy or ``jax.numpy`` by the type of their argument: the same functions serve
the compiled engine (traced JAX values) and the travelling-wave code (numpy,
real or complex).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from simulate.engine.jaxconfig import jax, jnp
from stability.laws import EPS, PAPER_LAWS, G, Laws
from stability.model import EFFECTS, SYMBOLS, V2, Model
from stability.parameters import Parameters

__all__ = ["Terms", "assemble", "generated"]

Array = np.ndarray


@dataclass(frozen=True)
class Terms:
    """The pointwise pieces of the model for one parameter set and effect set.

    Attributes
    ----------
    stress
        ``P(eps, g)``: elastic and active stress without the viscous part [Pa].
    mobility
        ``m(eps) = a*^2 (1 + eps)^4 / (8 mu)`` [m^2/(Pa s)], so that the volume
        flux per reference area is ``q = Q / (π a*^2) = -m dσ/dz`` [m/s].
    viscous
        ``c(eps) = 2 (1 + eps) / η`` [1/(Pa s)].
    reaction
        ``R(eps, g)`` [1/s].
    advects
        Whether the chemical is advected with the flow.
    dispersivity
        ``D(v2)`` [m^2/s] from diffusion and Taylor dispersion as a function of
        ``v2 = (a/a*)^2 u^2 = q^2/(1+eps)^2``, or ``None`` if both are off.
    """

    params: Parameters
    effects: frozenset[str]
    coupling: str
    stress: Callable[[Array, Array], Array]
    mobility: Callable[[Array], Array]
    viscous: Callable[[Array], Array]
    reaction: Callable[[Array, Array], Array]
    advects: bool
    dispersivity: Callable[[Array], Array] | None
    laws: Laws = PAPER_LAWS


def _by_type(numpy_fn, jax_fn):
    """A function that calls ``jax_fn`` on JAX values (traced or not) and ``numpy_fn`` otherwise."""

    def fn(x):
        return jax_fn(x) if isinstance(x, jax.Array) else numpy_fn(x)

    return fn


_NAMESPACE = {
    name: _by_type(getattr(np, name), getattr(jnp, name)) for name in ("exp", "log", "sqrt", "tanh")
}
# Each piece's variables, in the order of its generated function's arguments.
_VARIABLES = {
    "stress": (EPS, G),
    "mobility": (EPS,),
    "viscous": (EPS,),
    "reaction": (EPS, G),
    "dispersivity": (V2,),
}
_NAMES = {sym: name for name, sym in SYMBOLS.items()}


@cache
def generated(model: Model) -> dict[str, tuple[Callable, tuple[str, ...]] | None]:
    """The generated functions of ``model``'s pieces, with the parameters each takes.

    Each entry is ``(f, names)``: ``f(*variables, *parameter_values)`` with the
    variables of the piece (``eps``, ``g`` or ``v2``) and the parameters
    ``names`` in that order; ``None`` for an absent piece.  Cached per model:
    generating the code takes milliseconds, the model's sympy a little more.
    """
    out: dict[str, tuple[Callable, tuple[str, ...]] | None] = {}
    for piece, expr in model.pointwise.items():
        if expr is None:
            out[piece] = None
            continue
        variables = _VARIABLES[piece]
        extra = expr.free_symbols - set(variables) - set(_NAMES)
        if extra:  # pragma: no cover - a guard on stability.model
            raise RuntimeError(f"piece {piece} has unknown symbols {sorted(map(str, extra))}")
        used = tuple(sorted((s for s in expr.free_symbols if s in _NAMES), key=str))
        if not set(variables) & expr.free_symbols:
            # A constant piece must still return an array like its argument.
            expr = expr + 0 * variables[0]
        f = sp.lambdify([*variables, *used], expr, modules=[_NAMESPACE], cse=True)
        out[piece] = (f, tuple(_NAMES[s] for s in used))
    return out


def _bind(entry, params):
    f, names = entry
    values = [getattr(params, n) for n in names]
    return lambda *variables: f(*variables, *values)


def assemble(
    params: Parameters,
    effects=EFFECTS,
    coupling: str = "local",
    *,
    laws: Laws = PAPER_LAWS,
) -> Terms:
    """Build the :class:`Terms` of a scene from its model (effects, coupling, laws).

    ``params`` is a :class:`~stability.parameters.Parameters` or anything with
    its attributes: the compiled engine passes traced JAX scalars
    (:class:`simulate.engine.vector_field.Values`), the travelling-wave code
    plain floats.  Only ``effects``, ``coupling`` and ``laws`` decide the code
    (never a parameter's value, which the engine traces: a new value must run
    the same compiled program).
    """
    model = Model(coupling=coupling, effects=frozenset(effects), laws=laws)
    gen = generated(model)
    dispersivity = gen["dispersivity"]
    return Terms(
        params=params,
        effects=model.effects,
        coupling=coupling,
        stress=_bind(gen["stress"], params),
        mobility=_bind(gen["mobility"], params),
        viscous=_bind(gen["viscous"], params),
        reaction=_bind(gen["reaction"], params),
        advects="advection" in model.effects,
        dispersivity=None if dispersivity is None else _bind(dispersivity, params),
        laws=laws,
    )
