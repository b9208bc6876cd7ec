"""A network that is one cycle or one path read as a tube (:func:`tube_frames`)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from simulate.runs.analysis import classify_pattern
from simulate.runs.network_analysis import point_positions, tube_frames
from stability.network import network_from_graph

from .test_network_analysis import OMEGA, L, T, ring


def split(net, eps):
    n_cells = eps.shape[1] - net.n_nodes
    return eps[:, :n_cells], eps[:, n_cells:]


@pytest.mark.parametrize("segments", [1, 3, 5])  # (the helper cannot place two parallel arcs)
def test_a_ring_is_read_in_order_around_it(segments):
    net, cells, x = ring(segments, 60 // segments)
    frames, periodic = tube_frames(net, cells, *split(net, x[None]))
    assert periodic and frames.shape == (1, 60)
    step = np.diff(np.r_[frames[0], frames[0, 0]]) % L  # each point one cell on, either way
    dz = L / 60
    assert np.allclose(step, dz) or np.allclose(step, L - dz)
    assert frames[0, 0] == 0.0  # from node 0


def test_a_travelling_wave_on_a_ring_of_three_edges_is_the_tubes_one_wave():
    net, cells, x = ring(3, 40)
    eps = 0.05 * np.cos(2 * np.pi * x[None] / L - OMEGA * T[:, None])
    frames, _ = tube_frames(net, cells, *split(net, eps))
    assert classify_pattern(frames) == "one-wave"
    eps2 = 0.05 * np.cos(4 * np.pi * x[None] / L) * np.cos(OMEGA * T[:, None])
    assert classify_pattern(tube_frames(net, cells, *split(net, eps2))[0]) == "two-antisymmetric"


def path(end_b: str | None = None):
    G = nx.MultiGraph()
    G.add_edge("a", "m", length_m=0.4 * L)
    G.add_edge("b", "m", length_m=0.6 * L)
    if end_b:
        G.nodes["b"]["end"] = end_b
    net = network_from_graph(G, default_radius_m=1e-4)
    cells = [40, 60]
    edge, z, _ = point_positions(net, cells)
    where = {"a": 0.0, "m": 0.4 * L, "b": L}
    x = np.empty(len(edge))
    for p, e in enumerate(edge):
        if e < 0:
            x[p] = where[net.nodes[-1 - e]]
        else:
            u, v = (net.nodes[i] for i in net.edges[e])
            x[p] = where[u] + np.sign(where[v] - where[u]) * z[p]
    return net, cells, x


def test_a_path_is_read_from_an_end_to_the_other():
    net, cells, x = path()
    frames, periodic = tube_frames(net, cells, *split(net, x[None]))
    assert not periodic
    assert frames[0] == pytest.approx(np.linspace(0.0, L, 101))
    back, _ = tube_frames(net, cells, *split(net, x[None]), start="b")
    assert back[0] == pytest.approx(np.linspace(L, 0.0, 101))


def test_a_path_starts_at_its_flow_end():
    net, cells, x = path("closed")
    assert tube_frames(net, cells, *split(net, x[None]))[0][0, 0] == 0.0  # no flow end: "a"
    net, cells, x = path("flow")
    frames, _ = tube_frames(net, cells, *split(net, x[None]))
    assert frames[0] == pytest.approx(np.linspace(L, 0.0, 101))


def test_other_networks_and_uneven_cells_are_refused():
    G = nx.MultiGraph([("c", "x"), ("c", "y"), ("c", "z")])
    for *_, d in G.edges(data=True):
        d["length_m"] = 0.01
    star = network_from_graph(G, default_radius_m=1e-4)
    with pytest.raises(ValueError, match="neither one cycle nor one path"):
        tube_frames(star, [10, 10, 10], np.zeros((1, 27)), np.zeros((1, 4)))
    net, _, _ = path()
    with pytest.raises(ValueError, match="not evenly spaced"):
        tube_frames(net, [40, 40], np.zeros((1, 78)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="not an end"):
        tube_frames(net, [40, 60], np.zeros((1, 98)), np.zeros((1, 3)), start="m")


@pytest.mark.full(reason="simulates rings (a compiled network program)")
def test_a_ring_runs_summary_has_the_tubes_class(tmp_path):
    """A ring's summary classes its last ten periods as the periodic tube's frames
    (node, then cells, from z = 0) are classed; a star's has no class."""
    import simulate
    from simulate.runs.analysis import classify_outcome

    path = tmp_path / "ring.toml"
    path.write_text(
        '[network]\ngenerator = "ring"\nlength = 2.0\nsegments = 2\n[run]\nperiods = 40\n'
    )
    for seed in (0, 1):
        r = simulate.run(path, {"initial.seed": seed})
        rec = r.record
        window = slice(len(rec.t) - 101, None)  # the summary's last ten periods
        net, cells = rec.scene.network, rec.scene.numerics.cells
        frames, periodic = tube_frames(net, cells, rec.eps[window], rec.node_eps[window])
        assert periodic
        assert r.summary["pattern"] == classify_pattern(frames)
        assert r.summary["outcome"] == classify_outcome(frames)
    assert simulate.run("star", {"run.periods": 5}).summary["pattern"] is None
