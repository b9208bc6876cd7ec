"""The metric graph: every bad network refused in one line naming the culprit."""

from __future__ import annotations

import re

import networkx as nx
import pytest

from stability.network import Network, NetworkError, network_from_graph

A = 100e-6


def star(lengths=(0.9, 1.37, 0.61)) -> nx.MultiGraph:
    G = nx.MultiGraph()
    for name, L in zip("xyz", lengths, strict=False):
        G.add_edge("c", name, length=L)
    return G


def test_a_star_in_lambda_units_becomes_metres_with_sealed_leaves():
    net = network_from_graph(star(), length_unit_m=7e-3, default_radius_m=A)
    assert net.lengths_m == pytest.approx((0.9 * 7e-3, 1.37 * 7e-3, 0.61 * 7e-3))
    assert net.radii_m == (A, A, A)
    assert net.ends == ("junction", "sealed", "sealed", "sealed")
    assert list(net.degree) == [3, 1, 1, 1]


def test_a_self_loop_is_a_ring_of_degree_two():
    G = nx.MultiGraph()
    G.add_edge("r", "r", length=2.0)
    net = network_from_graph(G, default_radius_m=A)
    assert net.edges == ((0, 0),) and list(net.degree) == [2] and net.ends == ("junction",)


def test_lengths_default_to_the_distance_between_positions():
    G = nx.Graph()
    G.add_node("a", xy=(0.0, 0.0))
    G.add_node("b", xy=(3.0, 4.0))
    G.add_edge("a", "b")
    net = network_from_graph(G, length_unit_m=2.0, default_radius_m=A)
    assert net.lengths_m == (10.0,) and net.xy == ((0.0, 0.0), (6.0, 8.0))


def test_the_dict_and_graph_forms_give_the_network_back():
    G = star()
    G.nodes["x"]["end"] = "flow"
    G.edges["c", "y", 0]["radius"] = 70e-6
    net = network_from_graph(G, length_unit_m=7e-3, default_radius_m=A)
    assert Network.from_dict(net.to_dict()) == net
    assert network_from_graph(net.to_graph(length_unit_m=7e-3), length_unit_m=7e-3,
                              default_radius_m=1.0) == net  # fmt: skip


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda G: G.add_node("q"), "disconnected: 2 parts; node(s) q cannot be reached"),
        (lambda G: G.edges["c", "x", 0].update(length=0.0), "edge c-x: length must be > 0"),
        (lambda G: G.edges["c", "x", 0].update(length=-1), "edge c-x: length must be > 0"),
        (lambda G: G.edges["c", "y", 0].update(radius=-1e-6), "edge c-y: radius must be > 0"),
        (lambda G: G.edges["c", "y", 0].update(radius="big"), "edge c-y: radius must be a finite"),
        (lambda G: G.edges["c", "y", 0].update(length=float("nan")), "edge c-y: length must be a"),
        (
            lambda G: G.nodes["c"].update(end="flow"),
            'node c: end = "flow" needs a node of degree 1',
        ),
        (lambda G: G.nodes["x"].update(end="open"), "node x: end must be one of"),
        (lambda G: G.edges["c", "z", 0].pop("length"), "edge c-z: no length"),
        (lambda G: G.edges["c", "z", 0].update(length_m=1.0), "length and length_m are both"),
        (lambda G: G.nodes["x"].update(xy=(1.0,)), None),
    ],
)
def test_a_bad_network_is_refused_naming_the_culprit(change, message):
    G = star()
    change(G)
    if message is None:  # xy on one node only: positions are ignored, not an error
        assert network_from_graph(G, default_radius_m=A).xy is None
        return
    with pytest.raises(NetworkError, match=re.escape(message)) as info:
        network_from_graph(G, default_radius_m=A)
    assert "\n" not in str(info.value)


def test_an_empty_network_is_refused():
    with pytest.raises(NetworkError, match="no edges"):
        network_from_graph(nx.Graph(), default_radius_m=A)


def test_new_values_keep_the_structure_and_are_checked():
    net = network_from_graph(star(), default_radius_m=A)
    other = net.with_values(lengths_m=(1.0, 2.0, 3.0))
    assert other.structure == net.structure and other.lengths_m == (1.0, 2.0, 3.0)
    with pytest.raises(NetworkError, match="edge c-y: radius must be > 0"):
        net.with_values(radii_m=(A, 0.0, A))
