"""The tracer's tendencies against its sympy equation, its conservation, and that it
leaves the wall alone."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from simulate.engine.grids import FDGrid, SpectralGrid
from simulate.engine.network_grid import network_grid, padded_lengths
from simulate.runs.network_analysis import point_volumes
from simulate.runs.solver import solver_for
from stability.model import EFFECTS, Model
from stability.network import network_from_graph
from stability.parameters import Parameters
from stability.tracer import lambdify_tracer_residual
from tests.simulate.engine.test_terms import PARAMS, L, smooth_state, spectral_jets
from tests.tiers import fast_first

D_THETA = 1e-9


def with_tracer(y, theta):
    """Absolute states with the tracer's row, 1 + A theta."""
    return np.concatenate([y, (1 + y[:, :1] * theta)], axis=1)


EFFECT_SETS = [frozenset(EFFECTS), frozenset(EFFECTS) - {"advection"},
               frozenset(EFFECTS) - {"taylor_dispersion"}, frozenset({"advection"})]  # fmt: skip


@pytest.mark.parametrize(
    "effects",
    fast_first(EFFECT_SETS, 1, "a program per effect set"),
    ids=lambda e: "+".join(sorted(e)),
)
def test_the_spectral_tracer_tendency_satisfies_its_sympy_equation(effects):
    grid = SpectralGrid(64, rtol=1e-14)
    solver = solver_for(grid, PARAMS, effects, L0=L, tracer=True, tracer_D=D_THETA)
    y = smooth_state(grid)
    x = 2 * np.pi * grid.nodes(np.array([L]))[0] / L
    theta = 0.5 + 0.3 * np.cos(x + 0.2) + 0.1 * np.sin(2 * x)
    dy = solver(np.zeros(1), with_tracer(y, theta), np.array([[L]]))[0]
    eps = np.sqrt(y[0, 0]) - 1
    h = y[0, 0] * theta
    jets = {}
    for name, f, order in (("e", eps, 3), ("g", y[0, 1], 3), ("h", h, 2)):
        for j, d in enumerate(spectral_jets(f, L, order)):
            jets[f"{name}{j}"] = d
    for j, d in enumerate(spectral_jets(dy[0] / (2 * (1 + eps)), L, 2)):
        jets[f"w{j}"] = d
    jets["gt"], jets["ht"] = dy[1], dy[2]
    scale = np.abs(dy[2]).max()
    res = lambdify_tracer_residual(Model(effects=effects))(PARAMS, D_THETA, jets)
    # measured: 1-4e-9 (the elliptic solve's tails beyond the jets' modes, as for the
    # model's own equations in test_terms.py)
    assert np.abs(res).max() < 1e-7 * scale
    # each term shows far above that: the equation without one of them is violated
    for missing in sorted(effects & {"advection", "diffusion", "taylor_dispersion"}):
        wrong = lambdify_tracer_residual(Model(effects=effects - {missing}))(PARAMS, D_THETA, jets)
        assert np.abs(wrong).max() > 1e-5 * scale, missing


def test_the_tracer_leaves_the_wall_alone_and_is_conserved(rng):
    grid = FDGrid(96, boundary="sealed")
    plain = solver_for(grid, PARAMS, EFFECTS, L0=L)
    traced = solver_for(grid, PARAMS, EFFECTS, L0=L, tracer=True, tracer_D=D_THETA)
    n = grid.size
    eps = 0.04 * rng.normal(size=n)
    y = np.stack([(1 + eps) ** 2, (1 + eps) ** 2 * (1 + 0.03 * rng.normal(size=n))])[None]
    theta = np.exp(-(((np.arange(n) - 30) / 6.0) ** 2))
    dy = traced(np.zeros(1), with_tracer(y, theta), np.array([[L]]))[0]
    np.testing.assert_array_equal(dy[:2], plain(np.zeros(1), y, np.array([[L]]))[0])
    w = np.ones(n)
    w[[0, -1]] = 0.5  # the sealed ends' half cells
    assert abs(w @ dy[2]) < 1e-13 * (w @ np.abs(dy[2]))


def test_the_tracer_is_conserved_on_a_network_with_cycles(rng):
    G = nx.MultiGraph()
    G.add_edge("a", "b", length_m=5e-3, radius=90e-6)
    G.add_edge("b", "c", length_m=4e-3, radius=120e-6)
    G.add_edge("c", "a", length_m=6e-3)
    G.add_edge("c", "d", length_m=3e-3)
    net = network_from_graph(G, default_radius_m=PARAMS.a)
    cells = [30, 24, 36, 18]
    grid, layout = network_grid(net, cells, a=PARAMS.a)
    solver = solver_for(grid, Parameters(), EFFECTS, L0=padded_lengths(net, grid.n_edges),
                        tracer=True, tracer_D=D_THETA)  # fmt: skip
    n = layout.n_interior + net.n_nodes
    eps = 0.04 * rng.normal(size=n)
    A = (1 + eps) ** 2
    rows = np.stack([A, A * (1 + 0.03 * rng.normal(size=n)), 1 + A * rng.random(n)])
    y = layout.join(rows[:, : layout.n_interior], rows[:, layout.n_interior :], fill=1.0)
    L_e = padded_lengths(net, grid.n_edges)
    dh_c, dh_n = layout.split(solver(np.zeros(1), y[None], L_e[None])[0, 2])
    w_c, w_n = point_volumes(net, cells, PARAMS.a)
    assert abs(w_c @ dh_c + w_n @ dh_n) < 1e-13 * (w_c @ np.abs(dh_c) + w_n @ np.abs(dh_n))
