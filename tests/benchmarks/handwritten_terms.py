r"""Baseline for ``bench_generated_terms.py``: the model's pointwise terms as they were
written by hand before ``simulate/engine/terms.py`` generated them from sympy
(commit 4639261), the paper's laws only.  Not used by the toolkit.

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

Each effect of a scene is one term below; :func:`assemble` keeps only the
enabled ones, so a switched-off effect costs nothing.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from simulate.engine.terms import Terms
from stability.model import EFFECTS, validate_effects
from stability.parameters import Parameters

__all__ = ["Terms", "assemble"]

Array = np.ndarray


def assemble(params: Parameters, effects=EFFECTS, coupling: str = "local") -> Terms:
    """Build the :class:`Terms` of a scene from the enabled ``effects`` only.

    ``params`` is a :class:`~stability.parameters.Parameters` or anything with
    its attributes: the compiled engine passes traced JAX scalars
    (:class:`simulate.engine.problem.Values`), the travelling-wave code plain
    floats; the terms are plain arithmetic, so both get the same functions.
    """
    effects = validate_effects(effects)
    p = params
    r = 2 * p.d_c / p.a

    # Contractile stress: sigma0 * activation * (1 - eps/eps_sigma).
    if coupling == "local":

        def activation(eps, g):
            return g / (1 + eps) ** 2
    elif coupling == "integrated":

        def activation(eps, g):
            return g
    else:
        raise ValueError(f"unknown coupling {coupling!r}")

    pieces: list[Callable[[Array, Array], Array]] = [lambda eps, g: p.E * eps]
    # Only the effect switches decide which terms exist (never a parameter's value,
    # which the engine traces: a new value must run the same compiled program).
    if "nonlinear_elasticity" in effects:
        pieces.append(lambda eps, g: p.kappa * (eps * eps * eps))  # not eps**3: pow is slow
    if "strain_softening" in effects:
        pieces.append(lambda eps, g: p.sigma0 * activation(eps, g) * (1 - eps / p.eps_sigma))
    else:
        pieces.append(lambda eps, g: p.sigma0 * activation(eps, g))

    def stress(eps, g):
        total = pieces[0](eps, g)
        for piece in pieces[1:]:
            total = total + piece(eps, g)
        return total

    m0 = p.a**2 / (8 * p.mu)

    def mobility(eps):
        s = (1 + eps) ** 2  # squared twice: ** 4 would call the slow general pow
        s *= s
        return m0 * s

    def viscous(eps):
        return (2 / p.eta) * (1 + eps)

    if "stretch_release" in effects:

        def reaction(eps, g):
            return r * ((1 + eps) * (1 + eps / p.eps_c) - g / (1 + eps))
    else:

        def reaction(eps, g):
            return r * ((1 + eps) - g / (1 + eps))

    diffusion = "diffusion" in effects
    taylor = "taylor_dispersion" in effects
    dispersivity: Callable[[Array], Array] | None
    if diffusion and taylor:

        def dispersivity(v2):
            return p.D + p.a**2 * v2 / (48 * p.D)
    elif taylor:

        def dispersivity(v2):
            return p.a**2 * v2 / (48 * p.D)
    elif diffusion:

        def dispersivity(v2):
            return 0.0 * v2 + p.D  # an array like v2, numpy or JAX
    else:
        dispersivity = None

    return Terms(
        params=p,
        effects=effects,
        coupling=coupling,
        stress=stress,
        mobility=mobility,
        viscous=viscous,
        reaction=reaction,
        advects="advection" in effects,
        dispersivity=dispersivity,
    )
