"""The network generators: shapes, seeds and the files they round-trip through."""

from __future__ import annotations

import collections
import math

import networkx as nx
import numpy as np
import pytest

from simulate.networks import (
    lattice,
    random_network,
    read_network_file,
    ring,
    ring_with_chords,
    star,
    write_network_file,
)
from stability.network import network_from_graph


def test_the_fixed_shapes():
    s = star(arms=4, arm_length=0.5)
    assert sorted(d for _, d in s.degree) == [1, 1, 1, 1, 4]
    r = ring(3.0, 1)
    assert list(r.edges(data="length")) == [("0", "0", 3.0)]
    r5 = ring(3.0, 5)
    assert nx.is_isomorphic(nx.Graph(r5), nx.cycle_graph(5))
    assert sum(L for *_, L in r5.edges(data="length")) == pytest.approx(3.0)
    lat = lattice(3, 4, spacing=2.0)
    assert lat.number_of_edges() == 3 * 3 + 2 * 4 and all(
        L == 2.0 for *_, L in lat.edges(data="length")
    )
    ch = ring_with_chords(4.0, 8, chords=3, seed=1)
    assert ch.number_of_edges() == 11 and nx.cycle_basis(nx.Graph(ch)).__len__() == 4


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_random_network_is_a_connected_physarum_like_mesh(seed):
    G = random_network(40, 5.0, seed=seed, radius_spread=0.3)
    degrees = collections.Counter(d for _, d in G.degree)
    assert nx.is_connected(G) and nx.check_planarity(nx.Graph(G))[0]
    assert 2 * G.number_of_edges() / G.number_of_nodes() == pytest.approx(3.0, abs=0.05)
    assert degrees[3] >= 0.8 * 40 and min(degrees) >= 2  # junctions mostly of degree 3
    # no edge shorter than half the minimum spacing of the points
    assert min(L for *_, L in G.edges(data="length")) >= 0.5 * 5.0 / math.sqrt(40) - 1e-12
    radii = [r for *_, r in G.edges(data="radius")]
    logs = [math.log(r / 100e-6) for r in radii]
    assert (
        abs(sum(logs) / len(logs)) < 0.15
        and 0.2 < (sum(x * x for x in logs) / len(logs)) ** 0.5 < 0.4
    )


def test_a_seed_is_a_network():
    a, b, c = (random_network(20, 3.0, seed=s, fronts=3) for s in (5, 5, 6))
    key = lambda G: sorted((u, v, round(d["length"], 12)) for u, v, d in G.edges(data=True))  # noqa: E731
    assert key(a) == key(b) != key(c)
    leaves = [n for n, d in a.degree if d == 1]
    assert len(leaves) == 3  # the fronts


@pytest.mark.parametrize("suffix", [".graphml", ".json"])
def test_a_network_file_round_trips(tmp_path, suffix):
    G = random_network(12, 2.0, seed=2, fronts=2, radius_spread=0.2)
    G.nodes["0"]["end"] = "flow" if G.degree["0"] == 1 else None
    if G.nodes["0"]["end"] is None:
        del G.nodes["0"]["end"]
    path = write_network_file(G, tmp_path / f"net{suffix}")
    H = read_network_file(path)
    a = network_from_graph(G, default_radius_m=1e-4)
    b = network_from_graph(H, default_radius_m=1e-4)
    assert a.n_edges == b.n_edges and a.n_nodes == b.n_nodes
    assert sorted(a.lengths_m) == pytest.approx(sorted(b.lengths_m))
    assert sorted(a.radii_m) == pytest.approx(sorted(b.radii_m))
    # positions as sorted rows (pytest.approx takes no nested sequences from pytest 9.2)
    np.testing.assert_allclose(np.array(sorted(map(tuple, a.xy))), sorted(map(tuple, b.xy)))
