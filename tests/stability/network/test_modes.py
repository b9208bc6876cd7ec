"""The network's exact modes: the equal-radii theorem, the tube limits, the junction
conditions, unequal radii against the finite-volume scheme, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

import stability
from stability.model import Model
from stability.network import network_modes
from stability.network.discrete import discrete_modes, fv_layout
from stability.network.edge import point_coefficients
from stability.network.kirchhoff import kirchhoff_wavenumbers
from stability.parameters import Parameters
from stability.spectrum import eigenvalues

from .conftest import make

P, MODEL = Parameters(), Model()


def tube_modes(k):
    """s_+(k) where it is a complex pair (the long-wave branch), Im > 0."""
    s = eigenvalues(P, np.maximum(np.asarray(k, float), 1e-12), MODEL)
    s = np.concatenate([s[0], s[1]])
    return s[s.imag > 1e-9 * np.abs(s)]


def assert_same_spectrum(modes, expected, rtol=1e-10):
    """The modes' s are the fastest len(modes) of ``expected`` (with multiplicity)."""
    s = np.array([m.s for m in modes])
    want = expected[np.argsort(-expected.real)][: len(s)]
    np.testing.assert_allclose(s, want, rtol=rtol)


def test_with_equal_radii_the_modes_are_the_tube_s_at_the_kirchhoff_wavenumbers(cyclic_net):
    """The theorem of docs/networks.md on a graph with a cycle, a sealed and a
    closed end: the general solver gives s_+(k_j), k_j^2 the Kirchhoff eigenvalues."""
    modes = network_modes(cyclic_net, count=12)
    assert len(modes) == 12
    assert_same_spectrum(modes, tube_modes(kirchhoff_wavenumbers(cyclic_net, 40)))
    assert all(m.residual < 1e-12 for m in modes)


def test_with_equal_radii_the_integrated_coupling_obeys_the_theorem_too(star_net):
    """Its oscillatory branch is damped and lies at k ~ 50 /m: a star ten times longer
    has modes there; the short star has none, and gets an empty list."""
    model = Model(coupling="integrated")
    assert network_modes(star_net, model=model) == []
    net = make([("c", "x", 9.0), ("c", "y", 13.7), ("c", "z", 6.1)])
    modes = network_modes(net, model=model, count=4)
    k = kirchhoff_wavenumbers(net, 30)
    s = eigenvalues(P, np.maximum(k, 1e-12), model)
    s = np.concatenate([s[0], s[1]])
    assert len(modes) == 4
    # the damped branch: M depends weakly on s, Newton stops at its round-off, ~1e-11
    assert_same_spectrum(modes, s[s.imag > 1e-9 * np.abs(s)], rtol=1e-9)


def test_a_star_of_equal_arms_has_each_degenerate_mode_as_often_as_its_multiplicity():
    """Five equal arms: the modes with a node at the centre are four-fold; the
    finite-volume search meets them from two shifts, in two bases, and they must
    count once each (12 modes: 4 + 1 + 1 + 4 + 1 + the next)."""
    net = make([("c", leaf, 1.3) for leaf in "pqrst"])
    modes = network_modes(net, count=12)
    assert len(modes) == 12
    assert_same_spectrum(modes, tube_modes(kirchhoff_wavenumbers(net, 60)))
    first = [m for m in modes if abs(m.s - modes[0].s) < 1e-9 * abs(modes[0].s)]
    shapes = np.stack([np.concatenate([m.fields(e, [0.3 * 9.24e-3])[0] for e in range(5)])
                       for m in first])  # fmt: skip
    assert len(first) == 4 and np.linalg.matrix_rank(shapes, tol=1e-8) == 4


def test_a_one_edge_ring_is_the_periodic_tube_each_mode_twice():
    net = make([("r", "r", 4.0)])
    L = net.total_length_m
    modes = network_modes(net, count=8)
    expected = tube_modes(2 * np.pi * np.arange(1, 40) / L)
    assert_same_spectrum(modes, np.repeat(expected, 2))
    # each pair: two independent shapes (a cosine and a sine)
    z = np.linspace(0, L, 50)
    for a, b in zip(modes[::2], modes[1::2], strict=True):
        fa, fb = a.fields(0, z)[0], b.fields(0, z)[0]
        assert np.linalg.matrix_rank(np.stack([fa, fb]), tol=1e-6) == 2


@pytest.mark.parametrize("ends", [{}, {"a": "closed", "b": "closed"}], ids=["sealed", "closed"])
def test_a_one_edge_path_is_the_sealed_or_closed_tube(ends):
    net = make([("a", "b", 3.0)], ends)
    L = net.total_length_m
    modes = network_modes(net, count=5)
    k = np.pi * np.arange(1, 40) / L
    assert_same_spectrum(modes, tube_modes(k))
    z = np.linspace(0, L, 201)
    s_j = eigenvalues(P, k, MODEL)[0]
    for m in modes:
        j = 1 + int(np.argmin(np.abs(s_j - m.s)))
        eps, c = m.fields(0, z)
        shape = np.cos(np.pi * j * z / L) if not ends else np.sin(np.pi * j * z / L)
        np.testing.assert_allclose(np.abs(eps), np.abs(shape), atol=1e-8)  # max |eps| = 1
    if ends:
        eps, c = modes[0].node_values()
        assert np.all(np.abs(eps) < 1e-12) and np.all(np.abs(c) < 1e-12)


def test_a_degree_two_node_between_equal_edges_is_invisible():
    """Two halves of equal length: the modes with a node at the junction sit on the
    poles of each half's Dirichlet-to-Neumann map, and must still be found."""
    whole = make([("a", "c", 3.0)])
    halves = make([("a", "b", 1.5), ("b", "c", 1.5)])
    one, two = network_modes(whole, count=6), network_modes(halves, count=6)
    np.testing.assert_allclose([m.s for m in two], [m.s for m in one], rtol=1e-10)
    L2 = halves.lengths_m[0]
    for m in two:  # continuous through the node, and the same shape as the whole tube's
        left, right = m.fields(0, [L2]), m.fields(1, [0.0])
        np.testing.assert_allclose(left, right, atol=1e-12)
    z = np.linspace(0, L2, 30)
    for a, b in zip(one, two, strict=True):  # equal up to the phase (equal maxima: +-1)
        fa, fb = a.fields(0, z + L2)[0], b.fields(1, z)[0]
        phase = np.vdot(fa, fb) / np.vdot(fa, fa)
        assert abs(abs(phase) - 1) < 1e-9
        np.testing.assert_allclose(fb, phase * fa, atol=1e-8)


UNEQUAL = [("c", "x", 0.9, 100e-6), ("c", "y", 1.37, 70e-6), ("c", "z", 0.61, 130e-6)]


def test_the_mode_satisfies_the_junction_conditions_with_unequal_radii():
    """sigma and c continuous, sum a_e^4 dsigma/dn = 0 and sum a_e^2 dc/dn = 0 at the
    centre, measured on the returned fields by finite differences."""
    net = make(UNEQUAL)
    pc = point_coefficients(MODEL, P)
    for m in network_modes(net, count=4):
        h = 1e-6 * np.array(net.lengths_m)
        sig, cs, d_sig, d_c = [], [], [], []
        for e in range(3):  # every edge starts at the centre: d/dn = -d/dz
            z = np.array([0.0, h[e], 2 * h[e]])
            eps, c = m.fields(e, z)
            sigma = (pc.P_eps + P.eta * m.s) * eps + pc.P_g * (c + 2 * eps)
            sig.append(sigma[0])
            cs.append(c[0])
            d_sig.append(-(-3 * sigma[0] + 4 * sigma[1] - sigma[2]) / (2 * h[e]))
            d_c.append(-(-3 * c[0] + 4 * c[1] - c[2]) / (2 * h[e]))
        a = np.array(net.radii_m)
        assert np.ptp(np.abs(sig)) < 1e-9 * np.max(np.abs(sig))
        assert np.ptp(np.abs(cs)) < 1e-9 * np.max(np.abs(cs))
        volume, chemical = a**4 * np.array(d_sig), a**2 * np.array(d_c)
        assert abs(volume.sum()) < 1e-5 * np.abs(volume).max()
        assert abs(chemical.sum()) < 1e-5 * np.abs(chemical).max()


def test_with_unequal_radii_the_scheme_converges_to_the_modes_at_second_order():
    net = make(UNEQUAL)
    exact = network_modes(net, count=3)
    errors = []
    for n in (80, 160, 320):  # cells per lambda_lin (at 40 the thick edge's modes are not
        # yet asymptotic: orders 1.8, 1.5, 0.9 from 40 to 80)
        cells = [round(n * L / 7.1099e-3) for L in net.lengths_m]
        dm = discrete_modes(fv_layout(net, cells), P, MODEL, count=12, shift=exact[0].s)
        errors.append([np.min(np.abs(dm.s - m.s)) / abs(m.s) for m in exact])
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all((orders > 1.8) & (orders < 2.2)), (errors, orders)
    assert np.all(orders[-1] > 1.9), orders


def test_modes_are_normalised_sorted_and_their_shares_sum_to_one():
    net = make(UNEQUAL)
    modes = network_modes(net, count=5)
    growth = [m.growth_per_s for m in modes]
    assert growth == sorted(growth, reverse=True)
    for m in modes:
        assert m.omega_rad_per_s > 0 and m.period_s == pytest.approx(2 * np.pi / m.omega_rad_per_s)
        assert sum(m.edge_shares) == pytest.approx(1.0, abs=1e-12)
        peak = 0.0
        for e, L in enumerate(net.lengths_m):
            eps, _ = m.fields(e, np.linspace(0, L, 2001))
            assert np.max(np.abs(eps)) <= 1 + 1e-9
            peak = max(peak, np.max(eps.real))
        assert peak == pytest.approx(1.0, abs=1e-5)  # samples every L/2000: (k dz)^2/2
    # arrays of edges and positions at once, as on an engine's grid
    e = np.array([0, 1, 2, 2])
    z = np.array([0.0, 1e-3, 2e-3, net.lengths_m[2]])
    eps, c = modes[0].fields(e, z)
    for i in range(4):
        assert eps[i] == pytest.approx(modes[0].fields(int(e[i]), z[i])[0], rel=1e-12)


def test_the_package_exports_network_modes_lazily():
    assert stability.network_modes is network_modes


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"count": 0}, "count must be an integer >= 1"),
        ({"params": {"mu": -1}}, "'mu' must be positive"),
        ({"params": {"nu": 1}}, "unknown parameter 'nu'"),
        ({"model": Model(effects=MODEL.effects - {"diffusion"})}, "needs the diffusion"),
    ],
)
def test_bad_input_is_refused_in_one_line(star_net, kwargs, message):
    with pytest.raises(ValueError, match=message) as info:
        network_modes(star_net, **kwargs)
    assert "\n" not in str(info.value)


def test_a_graph_that_is_not_a_network_is_refused():
    import networkx as nx

    with pytest.raises(ValueError, match="network_from_graph"):
        network_modes(nx.star_graph(3))


def _bagged(volume=3e-9):
    return make(
        [("c", "x", 0.9), ("c", "y", 1.37), ("c", "z", 0.61)],
        {"y": "bag", "z": "bag"},
        bags={
            "y": {"volume": volume, "stiffness": 5.0, "viscosity": 100.0},
            "z": {"volume": volume / 3, "stiffness": 20.0, "viscosity": 300.0, "active": True},
        },
    )


def test_a_bag_takes_up_the_volume_its_edge_delivers():
    """At a bag node the edge's outflow pi a^2 q = 2 V0 s eps_b (the bag's own strain),
    and the stress and concentration are the bag's."""
    net = _bagged()
    pc = point_coefficients(MODEL, P)
    m0 = P.a**2 / (8 * P.mu)
    for m in network_modes(net, count=3):
        eps_nodes, c_nodes = m.node_values()
        for e, node in ((1, "y"), (2, "z")):
            L, h = net.lengths_m[e], 1e-6 * net.lengths_m[e]
            eps, c = m.fields(e, np.array([L, L - h, L - 2 * h]))
            sigma = (pc.P_eps + P.eta * m.s) * eps + pc.P_g * (c + 2 * eps)
            d_sigma = (3 * sigma[0] - 4 * sigma[1] + sigma[2]) / (2 * h)  # at z = L, outward
            inflow = np.pi * P.a**2 * (-m0 * d_sigma)
            i = net.nodes.index(node)
            bag = net.bag(i)
            assert inflow == pytest.approx(2 * bag.volume_m3 * m.s * eps_nodes[i], rel=1e-6)
            assert c[0] == pytest.approx(c_nodes[i], rel=1e-12)
            # the bag's strain follows from its own wall law, not the tube's
            assert abs(eps[0] - eps_nodes[i]) > 1e-3 * abs(eps_nodes[i])


def test_with_bags_the_scheme_converges_to_the_modes_at_second_order():
    net = _bagged()
    exact = network_modes(net, count=3)
    errors = []
    for n in (40, 80, 160):
        cells = [round(n * L / 7.1099e-3) for L in net.lengths_m]
        dm = discrete_modes(fv_layout(net, cells), P, MODEL, count=12, shift=exact[0].s)
        errors.append([np.min(np.abs(dm.s - m.s)) / abs(m.s) for m in exact])
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 1.85) & (orders < 2.2)), (errors, orders)


def test_a_vanishing_bag_is_a_sealed_end():
    """The bag's uptake goes as its wall's reactions, ~ V0^(2/3): the modes approach
    the sealed star's 100 times closer for a volume 1000 times smaller."""
    sealed = network_modes(make([("c", "x", 0.9), ("c", "y", 1.37), ("c", "z", 0.61)]), count=4)
    s = np.array([m.s for m in sealed])
    gaps = []
    for volume in (1e-18, 1e-21):
        tiny = np.array([m.s for m in network_modes(_bagged(volume=volume), count=4)])
        gaps.append(np.max(np.abs(tiny - s) / np.abs(s)))
    assert gaps[1] < 1e-8 and 60 < gaps[0] / gaps[1] < 160, gaps
