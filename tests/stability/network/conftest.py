"""Small networks for the spectrum's tests, built through the public reader."""

from __future__ import annotations

import networkx as nx
import pytest

from stability.network import network_from_graph

#: lambda_lin at the paper's parameters [m], the unit of the lengths below.
LAM = 7.1099e-3
A = 100e-6


def make(edges, ends=None, *, unit=LAM, bags=None):
    """A network from ``[(u, v, length[, radius]), ...]`` (lengths in ``unit``),
    ``{node: end}`` and ``{node: {bag attributes}}``."""
    G = nx.MultiGraph()
    for item in edges:
        u, v, L = item[:3]
        attrs = {"length": L}
        if len(item) > 3:
            attrs["radius"] = item[3]
        G.add_edge(u, v, **attrs)
    for node, end in (ends or {}).items():
        G.nodes[node]["end"] = end
    for node, attrs in (bags or {}).items():
        G.nodes[node].update(attrs)
    return network_from_graph(G, length_unit_m=unit, default_radius_m=A)


@pytest.fixture(scope="session")
def star_net():
    """Three sealed leaves of unequal lengths."""
    return make([("c", "x", 0.9), ("c", "y", 1.37), ("c", "z", 0.61)])


@pytest.fixture(scope="session")
def cyclic_net():
    """A triangle with a pendant edge ending closed and another sealed: a cycle,
    both end kinds, unequal lengths."""
    return make(
        [("a", "b", 0.8), ("b", "c", 1.1), ("c", "a", 0.65), ("a", "p", 0.7), ("b", "q", 0.45)],
        {"p": "closed"},
    )
