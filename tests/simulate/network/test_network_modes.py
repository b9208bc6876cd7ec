"""A network run split over the network's Laplacian eigenmodes: the basis against
the exact Kirchhoff spectrum, the split against states of known make-up, and a
run started from a linear mode against that mode."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

import simulate
from simulate.runs.network_analysis import point_volumes
from simulate.runs.network_modes import laplacian_modes, project_onto_modes
from stability.network import kirchhoff_wavenumbers, network_from_graph

A = 1e-4


def network(lengths, edges, radii=None, ends=None):
    """A network of ``edges`` (node pairs) of ``lengths`` [m] (and ``radii``)."""
    G = nx.MultiGraph()
    for i, ((u, v), L) in enumerate(zip(edges, lengths, strict=True)):
        G.add_edge(u, v, length_m=L, radius_m=A if radii is None else radii[i])
    for node, end in (ends or {}).items():
        G.nodes[node]["end"] = end
    return network_from_graph(G, default_radius_m=A)


STAR = (network([6e-3, 9e-3, 4e-3], [("c", "a"), ("c", "b"), ("c", "d")]))  # fmt: skip
CYCLE = network([5e-3, 7e-3, 4e-3, 6e-3], [("a", "b"), ("b", "c"), ("c", "a"), ("a", "d")])


def cells_of(net, per_m):
    return [max(4, round(L * per_m)) for L in net.lengths_m]


@pytest.mark.parametrize("net", [STAR, CYCLE], ids=["star", "cycle"])
def test_the_basis_converges_to_the_kirchhoff_spectrum_and_is_orthonormal(net):
    exact = kirchhoff_wavenumbers(net, 12)
    errors = []
    for per_m in (4e3, 8e3):  # 4 and 8 cells per mm
        cells = cells_of(net, per_m)
        k, psi = laplacian_modes(net, cells, A)
        w = np.concatenate(point_volumes(net, cells, A))
        np.testing.assert_allclose(psi * w @ psi.T, np.eye(len(k)), atol=1e-10)
        assert k[0] < 1e-6 * k[1]  # the uniform mode, first
        errors.append(np.abs(k[1:12] / exact[1:12] - 1))
        # second order: the error of a mode is about (k dz)^2 / 24
        dz = max(np.asarray(net.lengths_m) / cells)
        assert np.all(errors[-1] < (exact[1:12] * dz) ** 2 / 12 + 1e-12)
    assert np.all(errors[1] < 0.3 * errors[0] + 1e-12)  # halving dz: a quarter


def test_closed_nodes_hold_every_mode_at_zero():
    net = network([6e-3, 9e-3], [("a", "b"), ("b", "c")], ends={"a": "closed"})
    cells = cells_of(net, 4e3)
    k, psi = laplacian_modes(net, cells, A)
    n_cells = sum(cells) - net.n_edges
    assert np.all(psi[:, n_cells + net.nodes.index("a")] == 0)
    assert k[0] > 0  # no uniform mode
    # a path held at one end: k_j = (j + 1/2) pi / L
    np.testing.assert_allclose(k[:4], (np.arange(4) + 0.5) * math.pi / 15e-3, rtol=2e-3)


def frames_of(net, cells, values):
    n_cells = sum(cells) - net.n_edges
    return values[:, :n_cells], values[:, n_cells:]


def test_shares_sum_to_one_and_find_the_modes_a_state_is_made_of():
    net = network([6e-3, 9e-3, 4e-3, 5e-3], [("c", "a"), ("c", "b"), ("c", "d"), ("a", "b")],
                  radii=[1e-4, 1.3e-4, 0.8e-4, 1.1e-4])  # fmt: skip
    cells = cells_of(net, 4e3)
    k, psi = laplacian_modes(net, cells, A)
    t = np.arange(0.0, 1000.0, 10.0)
    omega = 2 * math.pi / 100.0
    rng = np.random.default_rng(0)
    noise = rng.normal(size=(len(t), psi.shape[1]))
    P = project_onto_modes(net, cells, A, *frames_of(net, cells, noise), t)
    assert P.shares.sum() == pytest.approx(1.0, abs=1e-12)  # a complete basis
    # two modes, 0.8 to 0.6 in amplitude, a phase apart: their shares and quadrature
    for phase, quadrature in ((math.pi / 2, 1.0), (math.pi / 3, math.sin(math.pi / 3)), (0, 0)):
        x = (
            0.8 * np.cos(omega * t)[:, None] * psi[3]
            + 0.6 * np.cos(omega * t + phase)[:, None] * psi[7]
        )
        P = project_onto_modes(net, cells, A, *frames_of(net, cells, x), t, growth=np.sqrt)
        assert P.dominant == 2  # the uniform mode is left out of the list
        np.testing.assert_allclose(P.k_per_m, k[1:])
        assert P.shares[[2, 6]] == pytest.approx([0.64, 0.36], abs=1e-9)  # whole periods
        assert P.shares.sum() == pytest.approx(1.0, abs=1e-12)
        assert P.quadrature == pytest.approx(quadrature, abs=1e-9)
        assert P.growth_per_s == pytest.approx(np.sqrt(k[1:]))
        assert P.growth_rank == len(k) - 1 - 3  # growth sqrt(k): the faster ones are above it
        assert P.share_between(k[3], k[4]) == pytest.approx(P.shares[2])
        numbers = P.to_dict()  # what a figure's JSON keeps
        assert numbers["dominant_k_per_m"] == pytest.approx(k[3])
        assert numbers["quadrature"] == pytest.approx(quadrature, abs=1e-9)
        assert P.wavelengths_m[2] == pytest.approx(2 * math.pi / k[3])


def test_a_mean_strain_is_no_mode():
    cells = cells_of(CYCLE, 4e3)
    k, psi = laplacian_modes(CYCLE, cells, A)
    t = np.arange(10.0)
    x = 0.01 + 0.001 * np.cos(t)[:, None] * psi[2]
    P = project_onto_modes(CYCLE, cells, A, *frames_of(CYCLE, cells, x), t)
    assert P.shares[1] == pytest.approx(1.0, abs=1e-12)


def test_frames_of_another_grid_are_refused():
    cells = cells_of(STAR, 4e3)
    with pytest.raises(ValueError, match="the frames have 5 points"):
        project_onto_modes(STAR, cells, A, np.zeros((3, 2)), np.zeros((3, 3)), np.arange(3.0))


def test_a_tube_run_has_no_network_modes():
    from simulate.runs.result import RunResult

    scene = simulate.load_scene("fig3")
    t = np.arange(3.0)
    record = RunResult(scene, t, np.zeros(4), np.ones(3), *(np.zeros((3, 4)),) * 3)
    with pytest.raises(ValueError, match="not a network run"):
        simulate.Result(record).mode_projection()


@pytest.mark.full(reason="a run of a network of its own shape")
def test_a_run_started_from_a_linear_mode_is_that_mode(tmp_path):
    # equal radii: the exact mode's shape is a Kirchhoff eigenfunction, its rate s(k_j)
    path = tmp_path / "star.toml"
    path.write_text(
        """
[network]
edges = [{ from = "c", to = "a", length = 0.9 }, { from = "c", to = "b", length = 1.3 },
         { from = "c", to = "d", length = 0.6 }]
[initial]
mode = 1
amplitude = 1e-4
[run]
periods = 2
"""
    )
    r = simulate.run(path)
    P = r.mode_projection(periods=1)
    import stability

    mode = stability.network_modes(r.network, params=r.scene.parameters, count=1)[0]
    # the mode's own Laplacian wavenumber: where the tube's s(k) is its exact s (6e-6
    # measured: the grid's k_j differ from the continuum's by (k dz)^2 / 24 ~ 4e-4, and
    # s(k) is flat near its peak)
    assert P.growth_per_s[P.dominant] == pytest.approx(mode.growth_per_s, rel=1e-4)
    # the whole state in that mode (1 - 4e-8 measured): the rest is the scheme's
    # departure from the continuum mode at 64 cells per lambda_lin and the harmonics of
    # an amplitude of 1e-4
    assert P.shares[P.dominant] > 0.9999
    # an earlier window: the same mode, its amplitude smaller by its growth
    early = r.mode_projection(periods=0.5, end_s=float(r.t[len(r.t) // 2]))
    assert early.dominant == P.dominant and early.shares[early.dominant] > 0.9999
    late_amp = np.sqrt(np.mean(P.amplitudes[:, P.dominant] ** 2))
    early_amp = np.sqrt(np.mean(early.amplitudes[:, P.dominant] ** 2))
    assert late_amp > early_amp
    with pytest.raises(ValueError, match="fewer than two frames"):
        r.mode_projection(end_s=float(r.t[0]) - 1.0)
