"""Network scenes: the three ways to give a network, and every bad one refused in
one line naming the culprit, before any computing."""

from __future__ import annotations

import json

import networkx as nx
import pytest

from simulate.networks import random_network, write_network_file
from simulate.scenes.reading import SceneError, load_scene, scene_from_dict

STAR = """
[network]
edges = [
  { from = "c", to = "x", length = 0.9 },
  { from = "c", to = "y", length = 1.37, radius = 70e-6 },
  { from = "c", to = "z", length = 0.61, radius = 130e-6 },
]
[network.nodes.x]
xy = [1.0, 0.0]
"""


def scene(tmp_path, text, name="net.toml", overrides=()):
    path = tmp_path / name
    path.write_text(text)
    return load_scene(path, overrides)


def test_an_edge_list_keeps_its_order_orientation_and_units(tmp_path):
    sc = scene(tmp_path, STAR)
    net = sc.network
    assert sc.tube is None and sc.is_network
    assert [(net.nodes[u], net.nodes[v]) for u, v in net.edges] == [
        ("c", "x"),
        ("c", "y"),
        ("c", "z"),
    ]
    lam = sc.lambda_lin_m
    assert net.lengths_m == pytest.approx((0.9 * lam, 1.37 * lam, 0.61 * lam))
    assert net.radii_m == (100e-6, 70e-6, 130e-6)
    ends = dict(zip(net.nodes, net.ends, strict=True))
    assert ends == {"c": "junction", "x": "sealed", "y": "sealed", "z": "sealed"}
    assert net.nodes[0] == "x"  # the node tables' order first, then the edges'
    # 64 cells per lambda_lin at radius a; a thinner edge's band is further out, so finer
    n = sc.numerics.cells
    assert n[0] == 58 and n[1] > 1.37 * 64 and n[2] < 0.61 * 64


def test_a_scene_and_its_record_are_the_same_scene(tmp_path):
    for text in (
        STAR,
        '[network]\ngenerator = "random"\npoints = 12\nseed = 4\nradius_spread = 0.3\n',
    ):
        sc = scene(tmp_path, text)
        again = scene_from_dict(json.loads(json.dumps(sc.to_dict())), sc.source)
        assert again == sc


def test_a_generator_with_a_seed_gives_the_same_network_and_another_seed_another(tmp_path):
    text = '[network]\ngenerator = "random"\npoints = 16\nsize = 3.0\nseed = {}\n'
    scenes = [scene(tmp_path, text.format(s)) for s in (1, 1, 2)]
    a, b, c = (sc.network for sc in scenes)
    assert a == b and a.lengths_m != c.lengths_m
    # the mesh lies in its square of side 3 lambda_lin
    assert max(a.lengths_m) < 2**0.5 * 3.0 * scenes[0].lambda_lin_m


def test_a_file_is_read_relative_to_the_scene(tmp_path):
    G = random_network(10, 2.0, seed=3)
    (tmp_path / "nets").mkdir()
    write_network_file(G, tmp_path / "nets" / "g.graphml")
    write_network_file(G, tmp_path / "nets" / "g.json")
    a = scene(tmp_path, '[network]\nfile = "nets/g.graphml"\n')
    b = scene(tmp_path, '[network]\nfile = "nets/g.json"\n')
    assert a.network.n_edges == b.network.n_edges == G.number_of_edges()
    assert sorted(a.network.lengths_m) == pytest.approx(sorted(b.network.lengths_m))


def test_overrides_vary_a_generator(tmp_path):
    sc = scene(tmp_path, '[network]\ngenerator = "ring"\n', overrides=["network.length=3.0"])
    assert sc.network.edges == ((0, 0),)
    assert sc.network.lengths_m[0] == pytest.approx(3.0 * sc.lambda_lin_m)


ONE = '[network]\nedges = [{ from = "a", to = "b", length = 1.0 }]\n'
TWO = ONE.replace("}]", '}, { from = "b", to = "c", length = 1.0 }]')
RING = '[network]\ngenerator = "ring"\n'
BAD = [
    ("[network]\n", "needs exactly one of edges, file or generator, got none"),
    ('[network]\nedges = []\ngenerator = "star"\n', "got edges and generator"),
    ('[network]\ngenerator = "tree"\n', 'generator must be one of "star"'),
    (
        '[network]\ngenerator = "star"\npoints = 3\n',
        'points is not a parameter of generator "star"',
    ),
    ('[network]\ngenerator = "star"\narms = -1\n', "arms must be an integer >= 0"),
    (ONE.replace("length", "lenght"), "edges[0]: unknown key lenght"),
    (ONE.replace('to = "b", ', ""), "edges[0]: to must name a node"),
    (ONE.replace("1.0", "-1.0"), "edge a-b: length must be > 0"),
    (ONE.replace("1.0", "1.0, radius = 0"), "edge a-b: radius must be > 0"),
    (TWO.replace('"b", to = "c"', '"c", to = "d"'), "the network is disconnected: 2 parts"),
    (ONE + '[network.nodes.q]\nend = "flow"\n', "[network.nodes.q] no edge meets node q"),
    (ONE + '[network.nodes.a]\nend = "open"\n', "node a: end must be one of"),
    (
        TWO + '[network.nodes.b]\nend = "flow"\n[flow]\nJ_osc = 1e-13\n',
        'node b: end = "flow" needs',
    ),
    (ONE + '[network.nodes.a]\nend = "flow"\n', 'node a: end = "flow" needs a [flow] section'),
    (ONE + "[flow]\nJ_osc = 1e-13\n", '[flow] needs a node with end = "flow"'),
    (ONE.replace("1.0", "0.01"), "edge a-b (0.01 lambda_lin) is too short for the grid"),
    (
        ONE + "[numerics]\ncells_per_lambda = 128\n",
        "cells_per_lambda = 128 resolves the short-wave",
    ),
    (ONE + "[numerics]\nn = 128\n", "n is a tube's number of cells; a network takes cells_per"),
    (ONE + '[numerics]\nmethod = "spectral"\n', 'method = "spectral" is a tube\'s'),
    (RING + "[tube]\nlength = 2.0\n", "[tube] and [network] are both given"),
    (RING + "[growth]\nfinal_length = 4.0\n", "a network does not grow"),
    ('[network]\nfile = "none.graphml"\n', "none.graphml: no such network file"),
    ('[network]\nfile = "g.txt"\n', "unknown network format"),
    (RING + "[initial]\nmode = 1\ndirection = 1\n", "direction needs a periodic tube"),
    (
        ONE + "[network.nodes.a]\nvolume = 1e-10\n",
        'node a: volume is a bag\'s; it needs end = "bag"',
    ),
    (ONE + '[network.nodes.a]\nend = "bag"\nvolume = -1.0\n', "node a: volume must be a positive"),
    (ONE + '[network.nodes.a]\nend = "bag"\nactive = 1\n', "node a: active must be true or false"),
    (TWO + '[network.nodes.b]\nend = "bag"\n', 'node b: end = "bag" needs a node of degree 1'),
]


@pytest.mark.parametrize(("text", "message"), BAD, ids=[m[:40] for _, m in BAD])
def test_a_bad_network_scene_is_one_line_naming_the_culprit(tmp_path, text, message):
    with pytest.raises(SceneError) as info:
        scene(tmp_path, text)
    text = str(info.value)
    assert message in text and "\n" not in text
    assert text.startswith(str(tmp_path / "net.toml"))


def test_a_network_file_that_networkx_would_repair_is_refused(tmp_path):
    G = nx.MultiGraph()
    G.add_edge("a", "b", length=1.0)
    G.add_edge("b", "c", length=1.0)
    data = nx.node_link_data(nx.Graph(G), edges="edges")
    data["edges"].append({"source": "a", "target": "b", "length": 2.0})
    (tmp_path / "dup.json").write_text(json.dumps(data))
    with pytest.raises(SceneError, match="two edges a-b that the file cannot tell apart"):
        scene(tmp_path, '[network]\nfile = "dup.json"\n')
    data["edges"] = data["edges"][:2] + [{"source": "a", "target": "q", "length": 1.0}]
    (tmp_path / "unknown.json").write_text(json.dumps(data))
    with pytest.raises(SceneError, match="names node q, which the file does not declare"):
        scene(tmp_path, '[network]\nfile = "unknown.json"\n')
    graphml = (
        '<?xml version="1.0"?><graphml xmlns="http://graphml.graphdrawing.org/xmlns">'
        '<key id="d0" for="edge" attr.name="length" attr.type="double"/>'
        '<graph edgedefault="undirected"><node id="a"/><node id="b"/>'
        '<edge source="a" target="b"><data key="d0">1.0</data></edge>'
        '<edge source="b" target="z"><data key="d0">1.0</data></edge></graph></graphml>'
    )
    (tmp_path / "unknown.graphml").write_text(graphml)
    with pytest.raises(SceneError, match="names node z, which the file does not declare"):
        scene(tmp_path, '[network]\nfile = "unknown.graphml"\n')


def test_an_override_of_a_networks_flow_is_named_in_its_error(tmp_path):
    path = tmp_path / "net.toml"
    path.write_text(ONE + '[network.nodes.a]\nend = "flow"\n[flow]\nJ_net = 0.0\n')
    with pytest.raises(SceneError, match=r'^--set flow.omega="fast": \[flow\] omega must be'):
        load_scene(path, ['flow.omega="fast"'])
    with pytest.raises(SceneError, match=r"^--set flow.J_osc=-1x: \[flow\] J_osc must be"):
        load_scene(path, ["flow.J_osc=-1x"])
