r"""The semi-discrete right-hand side of one tube, compiled.

The engine integrates the *deviation* from the uniform state,
:math:`X=(A-1,\,g-1)` with :math:`A=(a/a^*)^2` and :math:`g=\mathcal C/\mathcal C^*`
(equations in :mod:`simulate.engine.terms`), and with a tracer a third row,
:math:`h=A\theta` (its uniform state 0; an absolute state holds :math:`1+h`, so
that every row's uniform value is 1).  Everything below is computed from the
deviation without first forming an O(1) quantity and subtracting it again, so a
linear mode of amplitude :math:`10^{-9}` keeps its digits: the strain is
:math:`\epsilon=u/(1+\sqrt{1+u})`, the stress solve is for
:math:`\sigma-\sigma^*` (the uniform stress is a constant, which the operator
maps to :math:`c\,\sigma^*`), the concentration gradient is that of
:math:`(v-u)/A`.

One evaluation:

1. pointwise stress :math:`P-P^*`, mobility :math:`m`, :math:`c=2(1+\epsilon)/\eta`;
2. the grid's stress solve and the volume flux :math:`q=-m\,\partial_z\sigma`;
3. the chemical flux :math:`F=\tilde c\,q-\mathcal D A\,\partial_z\tilde c`;
4. the grid's tendencies: :math:`-\partial_zq`, :math:`R-\partial_zF`,
   projected and with fixed ends held.

A state with :math:`A\le0` somewhere (a stage of a too-long step through a
radius of zero) or a non-finite chemical gets NaN tendencies: the controller
rejects the step, instead of the stress solve failing.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

from simulate.engine.grids import FDGrid, SpectralGrid
from simulate.engine.jaxconfig import jax, jnp
from simulate.engine.network_grid import NetworkGrid
from simulate.engine.terms import assemble
from stability.laws import PAPER_LAWS, Laws
from stability.parameters import PARAMETER_NAMES, Parameters

__all__ = ["Values", "Problem", "tendencies", "stress_and_flux", "node_flux"]

#: The model's parameters as a pytree of (traced) scalars, named as in Parameters.
Values = namedtuple("Values", PARAMETER_NAMES)


def values(params: Parameters) -> Values:
    """The parameters of a :class:`~stability.parameters.Parameters` as :class:`Values`."""
    return Values(*(float(getattr(params, name)) for name in PARAMETER_NAMES))


@dataclass(frozen=True)
class Problem:
    """What the right-hand side of one tube needs: a JAX pytree.

    Static (they select the compiled program): the grid's sizes and kinds,
    ``effects``, ``coupling`` and ``laws`` (the model's constitutive laws,
    :class:`stability.laws.Laws`: a variant is a new program).  Traced (new values reuse it): the
    parameters, the length law :math:`L(t)=\\min(L_0+vt,L_f)`, the inflow
    :math:`q(0,t)=q_{net}+q_{osc}\\cos\\omega t` (volume flux per reference
    area, m/s; used by ``flow`` ends only) and the grid's ``k_cut``.  ``rate=None``
    (a tube of fixed length ``L0``, an empty pytree leaf, so a structural choice)
    is a different program from any traced rate, also 0.
    """

    grid: SpectralGrid | FDGrid | NetworkGrid
    params: Values
    L0: float
    rate: float | None = None
    L_final: float = float("inf")
    q_net: float = 0.0
    q_osc: float = 0.0
    omega: float = 0.0
    effects: tuple[str, ...] = ()
    coupling: str = "local"
    laws: Laws = PAPER_LAWS
    tracer: bool = False
    tracer_D: float = 0.0
    tracer_inflow: float = 0.0

    def length(self, t):
        if self.rate is None:
            # A tube of fixed length: L does not depend on t, so XLA computes it and
            # what follows from it (dz, the cut-off's mask) once per chunk, outside
            # the time loop, not once per right-hand side (three scalar kernels).
            return self.L0
        return jnp.minimum(self.L0 + self.rate * t, self.L_final)

    def inflow(self, t):
        if not self.grid.has_inflow:
            return None
        return self.q_net + self.q_osc * jnp.cos(self.omega * t)

    def terms(self, where: str | None = None):
        """The model's pointwise terms; ``where`` (``"points"`` or ``"faces"``) binds
        the parameters the grid has there (the grid's ``parameters``: the scene's
        on a tube; on a network each edge's radius, and a bag's wall)."""
        params = self.params
        if where is not None:
            params = self.grid.parameters(where, params)
        return assemble(params, frozenset(self.effects), self.coupling, laws=self.laws)

    def tracer_terms(self):
        """The terms at the faces with the tracer's diffusivity for ``D``: its
        dispersion is the chemical's law (:mod:`stability.tracer`)."""
        params = self.grid.parameters("faces", self.params)._replace(D=self.tracer_D)
        return assemble(params, frozenset(self.effects), self.coupling, laws=self.laws)


Problem = jax.tree_util.register_dataclass(
    Problem,
    data_fields=[
        "grid", "params", "L0", "rate", "L_final", "q_net", "q_osc", "omega", "tracer_D",
        "tracer_inflow",
    ],
    meta_fields=["effects", "coupling", "laws", "tracer"],
)  # fmt: skip


def _fields(X):
    """``(u, eps, v, A, bad)`` of a deviation ``X`` of shape ``(2, N)``, with a bad
    state replaced by the uniform one (so the arithmetic stays finite)."""
    u, v = X[0], X[1]
    # One reduction, not two (each is two kernels on the CPU): the least u, NaN
    # where v is not finite, so a NaN or an A <= 0 anywhere makes it fail "> -1".
    bad = ~(jnp.min(jnp.where(jnp.isfinite(v), u, jnp.nan)) > -1.0)
    u = jnp.where(bad, 0.0, u)
    v = jnp.where(bad, 0.0, v)
    A = 1.0 + u
    eps = u / (1.0 + jnp.sqrt(A))
    return u, eps, v, A, bad


def stress_and_flux(problem: Problem, t, X):
    """``(sigma - sigma*, q, q_left, iterations)`` for the deviation ``X`` at time ``t``."""
    _, eps, v, _, _ = _fields(X)
    return _mechanics(problem, problem.terms("points"), problem.terms("faces"), t, eps, 1.0 + v)


def _mechanics(problem, Tp, Tf, t, eps, g):
    grid = problem.grid
    L = problem.length(t)
    q_left = problem.inflow(t)
    P = Tp.stress(eps, g) - Tp.stress(0.0, 1.0)
    m = grid.face_mean(Tf.mobility, eps)
    sigma, q, its = grid.stress_flux(Tp.viscous(eps), m, P, L, q_left)
    return sigma, q, q_left, its


def node_flux(t, X, problem: Problem):
    """``(q, iterations)``: the volume flux per reference area at the grid's points
    [m/s] (:meth:`point_flux` of the grid: on finite volumes the faces averaged,
    the imposed inflow at a ``flow`` end, the end face's flux at a held end, zero
    at a sealed one) and the stress solve's iterations.  Saved with every frame of
    a run."""
    _, q, q_left, its = stress_and_flux(problem, t, X)
    its = jnp.asarray(its, float)  # diffrax fills unreached saves with inf
    return problem.grid.point_flux(q, q_left), its


def tendencies(t, X, problem: Problem):
    """``dX/dt`` of one tube (the signature of a diffrax vector field)."""
    return _traced_once(t, X, problem)


@jax.jit
def _traced_once(t, X, problem: Problem):
    # A jit of its own, so that JAX traces the right-hand side once per argument
    # structure and reuses that for every call in a program: a chunk asks for it
    # seven times (diffrax's checks and stage loop, the first step), and each
    # trace of the generated terms cost ~0.1 s (a Fig 3 chunk's tracing 0.67
    # against 0.81 s).  XLA inlines the call: the results are bitwise the same.
    grid = problem.grid
    # the terms with the radius of the points (reaction) and of the faces (mobility,
    # dispersion): the parameter a on a tube, each edge's own on a network
    Tp, Tf = problem.terms("points"), problem.terms("faces")
    u, eps, v, A, bad = _fields(X)
    g = 1.0 + v
    L = problem.length(t)
    _, q, q_left, _ = _mechanics(problem, Tp, Tf, t, eps, g)
    ct_dev = (v - u) / A  # c/c* - 1
    # inflowing fluid carries the equilibrium concentration; outflow the local one
    F, chem_left = _transport(grid, Tf, 1.0, ct_dev, A, q, q_left, 1.0, L)
    dX = grid.tendencies(q, Tp.reaction(eps, g), F, L, q_left, chem_left)
    if problem.tracer:
        dX = jnp.concatenate([dX, _tracer(problem, X[2] / A, A, q, q_left, L)[None]])
    return jnp.where(bad, jnp.nan, dX)


def _tracer(problem: Problem, theta, A, q, q_left, L):
    r"""The tracer's tendency :math:`\partial_th=-\partial_zF_\theta`, with
    :math:`F_\theta=\theta q-\mathcal D_\theta A\,\partial_z\theta` (per reference
    area; inflowing fluid at ``tracer_inflow``): the chemical's transport without
    its reactions (:mod:`stability.tracer`)."""
    grid = problem.grid
    F, left = _transport(grid, problem.tracer_terms(), 0.0, theta, A, q, q_left,
                         problem.tracer_inflow, L)  # fmt: skip
    if F is None:
        return jnp.zeros_like(theta)
    return grid.tendencies(q, jnp.zeros_like(theta), F, L, q_left, left)[1]


def _transport(grid, T, base, dev, A, q, q_left, upstream, L):
    r"""``(F, F_left)``: the flux of a transported concentration :math:`base + dev`
    at the faces, :math:`F=c\,q-\mathcal D(q)A\,\partial_zc` (``None`` with neither
    advection nor dispersion), and at the inflow end, where inflowing fluid brings
    ``upstream`` and outflowing fluid the local value (``None`` without an inflow).
    The gradient is taken of ``dev`` alone, so a small deviation keeps its digits.
    The chemical's (base 1) and the tracer's (base 0) transport."""
    F, left = None, None
    if T.advects:
        F = (base + grid.to_faces(dev)) * q
        if q_left is not None:
            left = jnp.where(q_left > 0, q_left * upstream, q_left * (base + grid.at_inflow(dev)))
    if T.dispersivity is not None:
        Af = grid.to_faces(A)
        diffusive = T.dispersivity(q * q / Af) * Af * grid.grad(dev, L)
        F = -diffusive if F is None else F - diffusive
    return F, left
