r"""From a scene to the engine: the grid, the compiled right-hand side, the problem.

:func:`build_solver` gives ``(grid, solver)`` for a scene: ``grid`` is a
:class:`~simulate.engine.grids.SpectralGrid` or
:class:`~simulate.engine.grids.FDGrid` (by ``[numerics] method``, registered
in :data:`SOLVERS`), ``solver`` a :class:`Solver` holding the model's terms,
the engine's :class:`~simulate.engine.vector_field.Problem`, and host-side
(numpy in, numpy out) batched evaluations of the right-hand side and of the
stress and flux, for initial states, analysis and tests.  The time integration
itself is :func:`simulate.engine.integrate.integrate` of
:func:`simulate.engine.vector_field.tendencies`, driven by :mod:`simulate.runs.runner`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from simulate.engine.grids import FDGrid, SpectralGrid
from simulate.engine.integrate import Integration, integrate
from simulate.engine.jaxconfig import jax, jnp
from simulate.engine.network_grid import (
    NetworkGrid,
    NetworkLayout,
    network_grid,
    one_blas_thread,
    padded_lengths,
)
from simulate.engine.terms import Terms, assemble
from simulate.engine.vector_field import Problem, node_flux, stress_and_flux, tendencies, values
from stability.laws import PAPER_LAWS, Laws
from stability.model import EFFECTS, validate_effects
from stability.parameters import Parameters

__all__ = ["SOLVERS", "RADIUS_FLOOR", "Solver", "build_solver", "solver_for", "k_cut"]

#: A radius below this fraction of a* counts as zero: the error control would
#: otherwise shrink the step towards the singularity until it gives up.
RADIUS_FLOOR = 1e-3


def _spectral(scene, n: int, k_cut: float):
    # The stress solve's energy-norm error (of the deviation from the uniform
    # stress) at 1e-3 of the step tolerance: on the Fig 3 tube (n = 64 and 128, 10
    # periods) the solve then moves eps(10 T) by 0.02-0.06 % of the integration
    # error at rtol 1e-4 ... 1e-6, with 9.5 iterations per solve at rtol 1e-5 (11.1
    # at 1e-5 of it, 8.7 at 1e-2; tests/simulate/engine/test_elliptic.py).  The floor is
    # near the solve's round-off (about 1e-11 in the energy norm).
    return SpectralGrid(n, k_cut=k_cut, rtol=max(1e-3 * scene.numerics.rtol, 1e-13))


def _fd(scene, n: int, k_cut: float):
    L_max = scene.growth.final_length_m if scene.growth is not None else scene.tube.length_m
    grid = FDGrid(n, boundary=scene.tube.boundary, k_cut=k_cut)
    # the projection's two transforms only where the cut-off removes a mode
    return replace(grid, cutoff=math.isfinite(k_cut) and grid.removes_modes(L_max, k_cut))


#: Grid constructors of a tube by ``[numerics] method`` (a network's grid is always
#: :class:`~simulate.engine.network_grid.NetworkGrid`, finite volumes).
SOLVERS = {"spectral": _spectral, "fd": _fd}


def k_cut(scene) -> float:
    """The cut-off wavenumber of the scene's regularisation (``inf``: none)."""
    nu = scene.numerics
    if nu.regularisation == "resolve" or scene.band_edge_k_per_m is None:
        return math.inf
    return nu.cutoff_fraction * scene.band_edge_k_per_m


@jax.jit
def _batched_tendencies(problem, t, X, L):
    def one(ti, xi, li):
        return tendencies(ti, xi, replace(problem, L0=li, rate=None))

    return jax.vmap(one)(t, X, L)


@jax.jit
def _batched_flux(problem, t, X, L):
    def one(ti, xi, li):
        _, q, q_left, its = stress_and_flux(replace(problem, L0=li, rate=None), ti, xi)
        return q, (jnp.zeros(()) if q_left is None else q_left), its

    return jax.vmap(one)(t, X, L)


@jax.jit
def _node_fluxes(problem, t, X):
    return jax.vmap(lambda ti, xi: node_flux(ti, xi, problem)[0])(t, X)


@jax.jit
def _jacobian(problem, t, X):
    return jax.jacfwd(lambda x: tendencies(t, x, problem))(X)


@dataclass(frozen=True)
class Solver:
    """A scene's model on one grid: terms (numpy), the engine's problem, host calls.

    ``problem.L0``/``rate``/``L_final`` carry the scene's length law; the host
    calls take explicit lengths.
    """

    terms: Terms
    grid: SpectralGrid | FDGrid | NetworkGrid
    problem: Problem
    #: Where a network's cells are in the state (None for a tube).
    layout: NetworkLayout | None = None

    def __call__(self, t, y, L) -> np.ndarray:
        """``dy/dt`` of absolute states ``y = (A, g)``, shape ``(M, 2, N)``, at times
        ``t`` ``(M,)`` and lengths ``L`` ``(M, 1)`` (a network's: ``(M, edges)``)."""
        y = np.asarray(y, dtype=float)
        M = y.shape[0]
        t = np.broadcast_to(np.asarray(t, dtype=float).reshape(-1), (M,))
        L = self._lengths(L, M)
        out = _batched_tendencies(
            self.problem, jnp.asarray(t), jnp.asarray(y - 1.0), jnp.asarray(L)
        )
        return np.asarray(out)

    def _lengths(self, L, M: int) -> np.ndarray:
        """``L`` per state: ``(M,)`` for a tube, ``(M, edges)`` (padded) for a network."""
        L = np.asarray(L, dtype=float)
        if isinstance(self.grid, NetworkGrid):
            return np.broadcast_to(L.reshape(-1, self.grid.n_edges), (M, self.grid.n_edges))
        return np.broadcast_to(L.reshape(-1), (M,))

    def with_grid(self, **changes) -> Solver:
        """This solver on its grid with ``changes`` (e.g. ``rtol=1e-14`` for the stress solve)."""
        grid = replace(self.grid, **changes)
        return replace(self, grid=grid, problem=replace(self.problem, grid=grid))

    def integrate(self, y0, t_save, *, L: float | None = None, **options) -> Integration:
        """Integrate absolute states ``y0`` ``(M, 2, N)`` over ``t_save`` on a tube of
        fixed length ``L`` (default: the scene's length law); ``options`` go to
        :func:`simulate.engine.integrate.integrate`.  The saved ``y`` are absolute.

        A member stops where its radius falls below :data:`RADIUS_FLOOR` a*, as in a
        run (``radius_floor=None`` integrates on).  The same floor also makes the
        same compiled program as a run's: a floor of ``None`` was a program of its
        own (five in three engine test files: 2026-12-21).
        """
        options.setdefault("radius_floor", RADIUS_FLOOR)
        problem = self.problem
        if L is not None:
            problem = replace(problem, L0=float(L), rate=None)
        with one_blas_thread(self.grid):
            res = integrate(
                tendencies, np.asarray(y0, dtype=float) - 1.0, t_save, problem, **options
            )
        res.y = res.y + 1.0
        res.stop = res.stop + 1.0
        return res

    def jacobian(self, y, L: float, t: float = 0.0) -> np.ndarray:
        """The Jacobian ``d(dy/dt)/dy`` at the absolute state ``y`` ``(2, N)``, shape
        ``(2N, 2N)`` (rows and columns ``A_0..A_{N-1}, g_0..g_{N-1}``), by forward-mode
        automatic differentiation of the compiled right-hand side."""
        problem = replace(self.problem, L0=float(L), rate=None)
        X = jnp.asarray(np.asarray(y, dtype=float) - 1.0)
        J = _jacobian(problem, jnp.asarray(float(t)), X)
        return np.asarray(J).reshape(X.size, X.size)

    def node_flux(self, t, y) -> np.ndarray:
        """The volume flux per reference area at the nodes, as a run saves it
        (:func:`~simulate.engine.vector_field.node_flux`), of absolute states
        ``y`` ``(F, 2, N)`` at times ``t`` ``(F,)`` on the problem's length law."""
        X = jnp.asarray(np.asarray(y, dtype=float) - 1.0)
        t = jnp.asarray(np.asarray(t, dtype=float).reshape(-1))
        return np.asarray(_node_fluxes(self.problem, t, X))

    def flux(self, t, y, L):
        """``(q, q_left, iterations)``: the volume flux per reference area (on the
        faces for finite volumes, at the nodes for Fourier), the imposed inflow
        (zeros without ``flow`` ends) and the stress solve's iterations, per state."""
        y = np.asarray(y, dtype=float)
        M = y.shape[0]
        t = np.broadcast_to(np.asarray(t, dtype=float).reshape(-1), (M,))
        L = self._lengths(L, M)
        q, q_left, its = _batched_flux(
            self.problem, jnp.asarray(t), jnp.asarray(y - 1.0), jnp.asarray(L)
        )
        return np.asarray(q), np.asarray(q_left), np.asarray(its)


def solver_for(
    grid: SpectralGrid | FDGrid,
    params: Parameters,
    effects=EFFECTS,
    coupling: str = "local",
    *,
    laws: Laws = PAPER_LAWS,
    **problem,
) -> Solver:
    """A :class:`Solver` for ``grid`` and a model, without a scene; ``problem``
    sets the length law or the inflow (:class:`~simulate.engine.vector_field.Problem`)."""
    effects = validate_effects(effects)
    defaults = dict(L0=1.0, rate=None, q_net=0.0, q_osc=0.0, omega=0.0)
    return Solver(
        assemble(params, effects, coupling, laws=laws),
        grid,
        Problem(
            grid=grid,
            params=values(params),
            effects=tuple(sorted(effects)),
            coupling=coupling,
            laws=laws,
            **(defaults | problem),
        ),
    )


def build_solver(
    scene, n: int | None = None, *, method: str | None = None
) -> tuple[SpectralGrid | FDGrid, Solver]:
    """``(grid, solver)`` for ``scene`` with ``n`` points and ``method`` (default:
    the scene's; the travelling-wave code asks for ``"spectral"``, its dense
    operators being Fourier ones)."""
    growth, flow = scene.growth, scene.flow
    area = math.pi * scene.parameters.a**2
    inflow = dict(
        q_net=flow.J_net / area if flow is not None else 0.0,
        q_osc=flow.J_osc / area if flow is not None else 0.0,
        omega=flow.omega_rad_per_s if flow is not None else 0.0,
    )
    if scene.tracer is not None:
        inflow |= dict(tracer=True, tracer_D=scene.tracer.D, tracer_inflow=scene.tracer.inflow)
    layout = None
    if scene.network is not None:
        grid, layout = network_grid(scene.network, scene.numerics.cells, a=scene.parameters.a)
        length = dict(L0=padded_lengths(scene.network, grid.n_edges))
    else:
        grid = SOLVERS[method or scene.numerics.method](scene, n or scene.numerics.n, k_cut(scene))
        length = dict(
            L0=scene.tube.length_m,
            rate=growth.rate_m_per_s if growth is not None else None,
            L_final=growth.final_length_m if growth is not None else math.inf,
        )
    solver = solver_for(
        grid,
        scene.parameters,
        scene.effects,
        scene.coupling,
        laws=scene.laws,
        **length,
        **inflow,
    )
    solver = replace(solver, layout=layout)
    return grid, solver
