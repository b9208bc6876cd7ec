"""The network's wave size (the power spectrum over distances along the graph)
against the tube's, on rings where both must agree."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

import simulate
from simulate.runs.analysis import wave_size
from simulate.runs.network_analysis import graph_distances, network_wave_size, point_positions
from stability.network import network_from_graph

L = 0.014
T = np.arange(0.0, 1000.0, 10.0)
OMEGA = 2 * np.pi / 100.0


def ring(segments: int, cells_per_segment: int):
    """A ring of ``segments`` equal edges and each point's position along it."""
    G = nx.MultiGraph()
    for i in range(segments):
        G.add_edge(str(i), str((i + 1) % segments), length_m=L / segments)
    net = network_from_graph(G, default_radius_m=1e-4)
    cells = [cells_per_segment] * segments
    edge, z, _ = point_positions(net, cells)
    start = {net.nodes.index(str(i)): i * L / segments for i in range(segments)}
    x = np.empty(len(edge))
    for p, e in enumerate(edge):
        if e < 0:
            x[p] = start[-1 - e]
            continue
        u, v = net.edges[e]
        forward = segments == 1 or (int(net.nodes[v]) - int(net.nodes[u])) % segments == 1
        x[p] = (start[u] + (z[p] if forward else -z[p])) % L
    return net, cells, x


def size_of(net, cells, eps):
    n_cells = eps.shape[1] - net.n_nodes
    return network_wave_size(net, cells, eps[:, :n_cells], eps[:, n_cells:], T)


@pytest.mark.parametrize("segments", [1, 3, 5])
@pytest.mark.parametrize("m", [1, 2, 3])
@pytest.mark.parametrize("kind", ["travelling", "standing"])
def test_on_a_ring_m_waves_have_the_tubes_wave_size(segments, m, kind):
    net, cells, x = ring(segments, 120 // segments)
    if kind == "travelling":
        eps = 0.05 * np.cos(2 * np.pi * m * x[None] / L - OMEGA * T[:, None])
    else:
        eps = 0.05 * np.cos(2 * np.pi * m * x[None] / L) * np.cos(OMEGA * T[:, None])
    r = size_of(net, cells, eps)
    assert r["wave_size_m"] == pytest.approx(L / m, rel=1e-12)
    # the tube's own reading of the same field, ordered along the ring
    order = np.argsort(x)
    assert wave_size(1e-4 * (1 + eps[:, order]), L, periodic=True) == pytest.approx(L / m)


def test_on_a_sealed_path_a_half_cosine_reads_its_wavelength():
    G = nx.MultiGraph()
    G.add_edge("a", "m", length_m=0.4 * L)
    G.add_edge("m", "b", length_m=0.6 * L)
    net = network_from_graph(G, default_radius_m=1e-4)
    cells = [40, 60]
    edge, z, _ = point_positions(net, cells)
    start = {"a": 0.0, "m": 0.4 * L}
    x = np.array([start[net.nodes[net.edges[e][0]]] + zz if e >= 0 else 0.0
                  for e, zz in zip(edge, z, strict=True)])  # fmt: skip
    x[edge < 0] = [{"a": 0.0, "m": 0.4 * L, "b": L}[n] for n in net.nodes]
    eps = 0.05 * np.cos(np.pi * x[None] / L) * np.cos(OMEGA * T[:, None])
    assert size_of(net, cells, eps)["wave_size_m"] == pytest.approx(2 * L)
    assert size_of(net, cells, 0.0 * eps)["wave_size_m"] is None  # a uniform state


def test_distances_are_along_the_edges():
    G = nx.MultiGraph()
    G.add_edge("a", "b", length_m=1.0)
    G.add_edge("b", "c", length_m=2.0)
    G.add_edge("a", "c", length_m=4.0)  # longer than a-b-c
    G.add_edge("a", "b", length_m=0.5)  # a shorter parallel edge
    net = network_from_graph(G, default_radius_m=1e-4)
    edge, z, _ = point_positions(net, [2, 2, 4, 2])
    D = graph_distances(net, edge, z)
    by = {(int(e), round(float(zz), 6)): i for i, (e, zz) in enumerate(zip(edge, z, strict=True))}
    node = {n: by[(-1 - i, 0.0)] for i, n in enumerate(net.nodes)}
    assert D[node["a"], node["c"]] == pytest.approx(2.5)  # the short a-b, then b-c
    mid_ac = by[(net.edges.index((0, 2)), 2.0)]  # the middle of a-c
    assert D[node["a"], mid_ac] == pytest.approx(2.0)
    assert D[mid_ac, node["b"]] == pytest.approx(min(2.0 + 0.5, 2.0 + 2.0))


@pytest.mark.full(reason="a ring and a tube run of their own shapes")
def test_a_simulated_ring_reads_as_the_tube_reads_it(tmp_path):
    path = tmp_path / "ring.toml"
    path.write_text('[network]\ngenerator = "ring"\nlength = 2.0\n[run]\nperiods = 40\n')
    for seed in (0, 1, 2):  # at 40 periods: transients mixing modes 1 to 3
        r = simulate.run(path, {"initial.seed": seed})
        rec = r.record
        window = slice(len(rec.t) - 101, None)  # the summary's last ten periods
        tube = np.concatenate([rec.node_eps[window], rec.eps[window]], axis=1)  # z from 0
        expected = wave_size(1e-4 * (1 + tube), rec.scene.network.lengths_m[0], periodic=True)
        assert r.summary["wave_size_m"] == pytest.approx(expected, rel=1e-12)


def test_a_thinned_network_reads_its_wave_without_aliasing():
    """A mesh of many cells is thinned for the pair sums: a wave of lambda_lin
    radiating from one node still reads lambda_lin (to the k grid's step), not a
    short alias."""
    from simulate.networks import random_network

    net = network_from_graph(random_network(60, 11.0, seed=3), length_unit_m=7.11e-3,
                             default_radius_m=1e-4)  # fmt: skip
    cells = [max(2, int(np.ceil(64 * L / 7.11e-3))) for L in net.lengths_m]
    edge, z, _ = point_positions(net, cells)
    assert len(edge) > 2000  # so the analysis thins it
    d = graph_distances(net, edge, z, sources=len(edge) - net.n_nodes)[0]  # from node 0
    eps = 0.05 * np.cos(2 * np.pi * d[None] / 7.11e-3 - OMEGA * T[:, None])
    r = size_of(net, cells, eps)
    step = 2 * r["largest_distance_m"] / 7.11e-3  # wave sizes are 2 d_max / m
    assert r["wave_size_m"] / 7.11e-3 == pytest.approx(1.0, abs=1.5 / step + 0.05)
    # no wavenumber beyond what the thinned points resolve (two points a wavelength)
    thinned = np.ceil((len(edge) - net.n_nodes) / (2000 - net.n_nodes))
    coarsest = max(L / n for L, n in zip(net.lengths_m, cells, strict=True))
    assert max(r["k_per_m"]) <= np.pi / (thinned * coarsest) * (1 + 1e-12)


def test_the_taylor_enhancement_is_the_volume_mean_of_a2u2_over_48D2():
    from simulate.runs.network_analysis import taylor_enhancement

    G = nx.MultiGraph()
    G.add_edge("a", "b", length_m=4e-3, radius_m=1e-4)
    G.add_edge("b", "c", length_m=6e-3, radius_m=2e-4)
    net = network_from_graph(G, default_radius_m=1e-4)
    cells, D = [8, 12], 3e-10
    n = [7, 11]
    Q = np.concatenate([np.full(n[0], 2e-13), np.full(n[1], -1e-13)])
    eps = np.concatenate([np.full(n[0], 0.1), np.full(n[1], -0.05)])
    frames = np.stack([Q, -Q])  # the sign of the flow does not matter
    a = np.array([1.1e-4, 1.9e-4])  # each edge's radius, strained
    u = np.array([2e-13, 1e-13]) / (np.pi * a**2)
    volume = a**2 * np.array([n[0] * 4e-3 / 8, n[1] * 6e-3 / 12])
    expected = np.sum(volume * a**2 * u**2 / (48 * D**2)) / volume.sum()
    got = taylor_enhancement(net, cells, D, np.stack([eps, eps]), frames)
    assert got == pytest.approx(expected, rel=1e-12)
    assert taylor_enhancement(net, cells, D, np.stack([eps, eps]), 0 * frames) == 0.0


def test_a_networks_flows_are_per_cell_and_signless():
    from simulate.runs.network_analysis import network_flows

    G = nx.MultiGraph()
    G.add_edge("a", "b", length_m=4e-3)
    G.add_edge("b", "c", length_m=6e-3)
    net = network_from_graph(G, default_radius_m=1e-4)
    t = np.arange(0.0, 1000.0, 10.0)[:, None]
    wave = 3e-13 * np.cos(2 * np.pi * t / 100.0)
    # a mean flow of 1e-13 one way on the first edge, 2e-13 the other way on the second
    Q = np.concatenate([1e-13 + wave * np.ones(3), -2e-13 + wave * np.ones(5)], axis=1)
    net_flow, osc = network_flows(net, [4, 6], Q)
    expected = (3 * 1e-3 * 1e-13 + 5 * 1e-3 * 2e-13) / (8 * 1e-3)  # dz = 1 mm on both
    assert net_flow == pytest.approx(expected, rel=1e-9)
    assert osc == pytest.approx(3e-13, rel=1e-9)  # sqrt(2) std of a cosine: its amplitude
