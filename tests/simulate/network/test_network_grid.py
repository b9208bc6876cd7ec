"""The finite-volume network grid against the tube grid, and its conservation.

A network of one edge is a tube: its right-hand side must be the tube grid's
to round-off (a ring the periodic tube, a path with sealed, closed or flow
ends the tube with those ends), and a degree-two node between two edges of
the same radius and cell size is an ordinary point.  On any network, with or
without cycles and with unequal radii, the volume and the chemical (reactions
aside) of the whole network are conserved to round-off.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from simulate.engine.grids import FDGrid
from simulate.engine.network_grid import network_grid, padded_lengths
from simulate.runs.network_analysis import point_volumes
from simulate.runs.solver import solver_for
from stability.model import EFFECTS
from stability.network import network_from_graph
from stability.parameters import Parameters

P = Parameters()
LAM = 7.11e-3
N = 64


def network_solver(G, cells, effects=EFFECTS, **problem):
    net = network_from_graph(G, default_radius_m=P.a)
    grid, layout = network_grid(net, cells, a=P.a)
    solver = solver_for(grid, P, effects, L0=padded_lengths(net, grid.n_edges), **problem)
    return net, grid, layout, solver


def rhs(solver, y, L):
    return solver(np.zeros(1), y[None], np.asarray(L)[None])[0]


def tube_state(n_nodes, rng, periodic=False):
    x = np.arange(n_nodes) / (n_nodes if periodic else n_nodes - 1)
    eps = 0.04 * np.sin(2 * np.pi * x) + 0.02 * np.cos(6 * np.pi * x + 0.3)
    eps = eps + 0.002 * rng.normal(size=n_nodes)
    c = 1 + 0.05 * np.cos(2 * np.pi * x + 0.7) + 0.002 * rng.normal(size=n_nodes)
    return np.stack([(1 + eps) ** 2, c * (1 + eps) ** 2])


def test_a_ring_of_one_edge_is_the_periodic_tube(rng):
    L = 2 * LAM
    tube = solver_for(FDGrid(N, boundary="periodic"), P, EFFECTS, L0=L)
    G = nx.MultiGraph()
    G.add_edge("r", "r", length_m=L)
    _, grid, layout, ring = network_solver(G, [N])
    y = tube_state(N, rng, periodic=True)
    expected = rhs(tube, y, L)
    got = rhs(ring, layout.join(y[:, 1:], y[:, :1], fill=1.0), padded_lengths_of(grid, [L]))
    cells, nodes = layout.split(got)
    scale = np.abs(expected).max()
    assert np.abs(cells - expected[:, 1:]).max() < 1e-12 * scale
    assert np.abs(nodes[:, 0] - expected[:, 0]).max() < 1e-12 * scale


def padded_lengths_of(grid, lengths):
    out = np.ones(grid.n_edges)
    out[: len(lengths)] = lengths
    return out


@pytest.mark.parametrize(
    ("boundary", "ends"),
    [
        ("sealed", ("sealed", "sealed")),
        ("closed", ("closed", "closed")),
        ("flow", ("flow", "closed")),
    ],
)
def test_a_path_of_one_edge_is_the_tube_with_those_ends(boundary, ends, rng):
    L = 1.5 * LAM
    inflow = dict(q_net=2e-6, q_osc=3e-6, omega=0.06) if boundary == "flow" else {}
    tube = solver_for(FDGrid(N, boundary=boundary), P, EFFECTS, L0=L, **inflow)
    G = nx.MultiGraph()
    G.add_node("a", end=ends[0])
    G.add_node("b", end=ends[1])
    G.add_edge("a", "b", length_m=L)
    _, grid, layout, path = network_solver(G, [N], **inflow)
    y = tube_state(N + 1, rng)
    if boundary in ("closed", "flow"):  # held ends sit at equilibrium
        y[:, -1] = 1.0
        if boundary == "closed":
            y[:, 0] = 1.0
    expected = rhs(tube, y, L)
    got = rhs(path, layout.join(y[:, 1:-1], y[:, [0, -1]], fill=1.0), padded_lengths_of(grid, [L]))
    cells, nodes = layout.split(got)
    scale = np.abs(expected).max()
    assert np.abs(cells - expected[:, 1:-1]).max() < 1e-12 * scale
    assert np.abs(nodes - expected[:, [0, -1]]).max() < 1e-12 * scale


def test_a_node_of_degree_two_between_equal_edges_is_invisible(rng):
    """Two edges of the same radius and cell size, end to end, are one tube."""
    L1, n1, n2 = 0.6 * LAM, 24, 40
    dz = L1 / n1
    tube = solver_for(FDGrid(n1 + n2, boundary="sealed"), P, EFFECTS, L0=(n1 + n2) * dz)
    G = nx.MultiGraph()
    G.add_edge("a", "m", length_m=n1 * dz)
    G.add_edge("m", "b", length_m=n2 * dz)
    _, grid, layout, path = network_solver(G, [n1, n2])
    y = tube_state(n1 + n2 + 1, rng)
    expected = rhs(tube, y, (n1 + n2) * dz)
    interior = np.concatenate([y[:, 1:n1], y[:, n1 + 1 : -1]], axis=1)
    nodes = y[:, [0, n1, -1]]  # a, m, b in the order the edges name them
    got = rhs(
        path, layout.join(interior, nodes, fill=1.0), padded_lengths_of(grid, [n1 * dz, n2 * dz])
    )
    cells, at_nodes = layout.split(got)
    scale = np.abs(expected).max()
    assert np.abs(at_nodes - expected[:, [0, n1, -1]]).max() < 1e-12 * scale
    assert np.abs(cells[:, : n1 - 1] - expected[:, 1:n1]).max() < 1e-12 * scale
    assert np.abs(cells[:, n1 - 1 :] - expected[:, n1 + 1 : -1]).max() < 1e-12 * scale


def networks():
    star = nx.MultiGraph()  # a tree with unequal radii and lengths
    star.add_edge("c", "x", length_m=0.9 * LAM)
    star.add_edge("c", "y", length_m=1.37 * LAM, radius=70e-6)
    star.add_edge("c", "z", length_m=0.61 * LAM, radius=130e-6)
    cyc = nx.MultiGraph()  # cycles, a self-loop, parallel edges, a leaf
    cyc.add_edge("a", "b", length_m=0.8 * LAM, radius=90e-6)
    cyc.add_edge("b", "c", length_m=0.5 * LAM, radius=120e-6)
    cyc.add_edge("c", "a", length_m=0.7 * LAM)
    cyc.add_edge("a", "b", length_m=1.1 * LAM, radius=60e-6)
    cyc.add_edge("c", "c", length_m=0.9 * LAM, radius=110e-6)
    cyc.add_edge("b", "d", length_m=0.4 * LAM)
    return {"tree": (star, [20, 33, 15]), "cycles": (cyc, [19, 12, 17, 26, 22, 10])}


@pytest.mark.parametrize("name", ["tree", "cycles"])
def test_the_network_conserves_volume_and_chemical_to_round_off(name, rng):
    G, cells = networks()[name]
    net, grid, layout, solver = network_solver(G, cells)
    L = padded_lengths(net, grid.n_edges)
    w_cells, w_nodes = point_volumes(net, cells, P.a)
    n_cells = layout.n_interior
    eps = 0.05 * rng.normal(size=(n_cells + net.n_nodes))
    c = 1 + 0.05 * rng.normal(size=eps.size)
    A = (1 + eps) ** 2
    y = layout.join(np.stack([A[:n_cells], c[:n_cells] * A[:n_cells]]),
                    np.stack([A[n_cells:], c[n_cells:] * A[n_cells:]]), fill=1.0)  # fmt: skip
    dy = rhs(solver, y, L)
    d_cells, d_nodes = layout.split(dy)

    def total(f_cells, f_nodes):
        return w_cells @ f_cells + w_nodes @ f_nodes, w_cells @ np.abs(f_cells) + w_nodes @ np.abs(
            f_nodes
        )

    rate, scale = total(d_cells[0], d_nodes[0])
    assert abs(rate) < 1e-13 * scale
    # the chemical: its tendency less the reactions (the solver's own) is a divergence
    R = np.asarray(solver.problem.terms("points").reaction(np.sqrt(y[0]) - 1, y[1]))
    flux_c, flux_n = layout.split(dy[1] - R)
    rate, scale = total(flux_c, flux_n)
    assert abs(rate) < 1e-13 * scale
    # padding moves nothing
    pad = np.ones(dy.shape[-1], bool)
    pad[: layout.n_interior] = False
    pad[layout.nodes] = False
    assert pad.any() and np.all(dy[:, pad] == 0.0)


@pytest.mark.full(reason="a nonlinear run of its own shape")
def test_a_nonlinear_run_on_cycles_keeps_its_volume_to_round_off(rng):
    G, cells = networks()["cycles"]
    net, grid, layout, solver = network_solver(G, cells)
    n_cells = layout.n_interior
    eps = 0.03 * rng.normal(size=n_cells + net.n_nodes)
    A = (1 + eps) ** 2
    y0 = layout.join(np.stack([A[:n_cells], A[:n_cells]]), np.stack([A[n_cells:], A[n_cells:]]),
                     fill=1.0)  # fmt: skip
    res = solver.integrate(y0[None], np.linspace(0.0, 2000.0, 41), rtol=1e-6)
    assert res.status == ["ok"]
    w_cells, w_nodes = point_volumes(net, cells, P.a)
    cells_A, nodes_A = layout.split(res.y[0, :, 0])
    volume = cells_A @ w_cells + nodes_A @ w_nodes
    assert np.abs(cells_A[-1] - 1).max() > 0.03  # a nonlinear wave, not the start
    assert np.abs(volume / volume[0] - 1).max() < 1e-13


def bagged(stiffness, viscosity, volume=2e-10, active=False, cells=None):
    """The tree of :func:`networks` with a bag at leaf x."""
    G, default = networks()["tree"]
    cells = cells or default
    G = G.copy()
    G.nodes["x"].update(end="bag", volume=volume, stiffness=stiffness, viscosity=viscosity,
                        active=active)  # fmt: skip
    return G, cells


def smooth_tree_state(net, layout):
    """A smooth strain on the tree (the chemical at equilibrium), the leaf x at rest."""

    def f(x):
        return 0.03 * np.sin(2 * np.pi * x / LAM) + 0.02 * np.cos(5 * x / LAM)

    eps_c = f(layout.z + 0.1 * layout.edge * LAM)
    eps_n = np.array([f(0.0) if n == "c" else 0.0 for n in net.nodes])
    for e, (_, v) in enumerate(net.edges):
        eps_n[v] = f(net.lengths_m[e] + 0.1 * e * LAM)
    eps_n[net.nodes.index("x")] = 0.0
    A_c, A_n = (1 + eps_c) ** 2, (1 + eps_n) ** 2
    return layout.join(np.stack([A_c, A_c]), np.stack([A_n, A_n]), fill=1.0)


@pytest.mark.full(reason="bags of their own shapes, a stiffness ladder")
def test_a_bag_keeps_the_volume_and_a_stiff_bag_is_a_sealed_end():
    """A bag's volume joins the network's; a stiff one takes no flux, so it is a
    sealed end but for its node's half cell, which a sealed end lets move: the
    difference falls as the cells, at first order."""
    gaps = []
    for scale in (1, 2, 4):
        G, cells = networks()["tree"]
        cells = [n * scale for n in cells]
        net, grid, layout, sealed = network_solver(G, cells)
        y = smooth_tree_state(net, layout)
        L = padded_lengths(net, grid.n_edges)
        expected = layout.split(rhs(sealed, y, L))[0]
        # the defaults' bag (stiffness E, ten times the tube's viscosity), and a stiff one
        for stiffness, viscosity in ((10.0, 2400.0), (1e5, 2.4e6)):
            bag_net = bagged(stiffness, viscosity, cells=cells)
            bnet, _, blayout, bag = network_solver(*bag_net)
            dy = rhs(bag, y, L)
            w_cells, w_nodes = point_volumes(bnet, cells, P.a)
            d_cells, d_nodes = blayout.split(dy)
            rate = w_cells @ d_cells[0] + w_nodes @ d_nodes[0]
            scale_ = w_cells @ np.abs(d_cells[0]) + w_nodes @ np.abs(d_nodes[0])
            assert abs(rate) < 1e-13 * scale_
            gaps.append(np.abs(d_cells - expected).max() / np.abs(expected).max())
    soft, stiff = gaps[0::2], gaps[1::2]
    assert min(soft) > 2 * max(stiff)  # a bag of the defaults takes flux; a stiff one none
    for coarse, fine in zip(stiff[:-1], stiff[1:], strict=True):  # the half cell: first order
        assert 1.8 < coarse / fine < 2.2
