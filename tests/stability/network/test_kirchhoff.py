"""The Kirchhoff Laplacian's wavenumbers: closed forms, and the finite-volume
graph Laplacian converging to them at second order."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import eigh
from scipy.optimize import brentq

from stability.network.discrete import fv_layout, graph_laplacian
from stability.network.kirchhoff import eigenvalue_count, kirchhoff_wavenumbers

from .conftest import make


def star_function(k, lengths):
    """sum_e tan(k L_e) times prod_e cos(k L_e): entire, its zeros are the star's
    wavenumbers with their multiplicity (sealed leaves)."""
    k = np.asarray(k, float)[..., None]
    L = np.asarray(lengths)
    c, s = np.cos(k * L), np.sin(k * L)
    return sum(s[..., e] * np.prod(np.delete(c, e, axis=-1), axis=-1) for e in range(len(L)))


def test_a_ring_has_2_pi_j_over_L_twice_and_zero_once():
    net = make([("r", "r", 2.3)])
    L = net.total_length_m
    k = kirchhoff_wavenumbers(net, 9)
    expected = 2 * np.pi / L * np.array([0, 1, 1, 2, 2, 3, 3, 4, 4])
    np.testing.assert_allclose(k, expected, rtol=1e-12, atol=1e-12 / L)


def test_a_star_with_sealed_leaves_solves_sum_tan_kL_equal_zero(star_net):
    lengths = star_net.lengths_m
    k = kirchhoff_wavenumbers(star_net, 16)
    grid = np.linspace(1e-9, 1.05 * k[-1], 40001)
    f = star_function(grid, lengths)
    roots = [0.0] + [
        brentq(lambda x: star_function(x, lengths)[()], a, b)
        for a, b, fa, fb in zip(grid[:-1], grid[1:], f[:-1], f[1:], strict=True)
        if fa * fb < 0
    ]
    np.testing.assert_allclose(k, roots[:16], rtol=1e-11)
    assert len(set(np.round(k * 1e6))) == 16  # unequal lengths: all simple


def test_a_star_with_equal_edges_has_the_degenerate_cos_kL_family():
    """Three leaves of length L and one of L': where cos kL = 0 the centre is a node
    and the modes live on the equal edges, twice; elsewhere sum tan = 0."""
    L, L2 = 1.0, 0.61
    net = make([("c", "x", L), ("c", "y", L), ("c", "w", L), ("c", "z", L2)])
    Lm = L * net.total_length_m / (3 * L + L2)
    k = kirchhoff_wavenumbers(net, 14)
    for m in range(3):
        k_cos = (m + 0.5) * math.pi / Lm
        if k_cos < k[-1]:
            assert np.sum(np.abs(k - k_cos) < 1e-10 * k_cos) == 2, m
    others = k[np.min(np.abs(k[:, None] - (np.arange(3) + 0.5) * math.pi / Lm), axis=1) > 1e-6]
    lengths = net.lengths_m
    # the others are simple zeros of sum tan kL_e = 0
    assert np.all(np.abs(star_function(others, lengths)) < 1e-10)


def test_an_eigenvalue_on_every_edge_s_pole_is_found_to_round_off():
    """Equal edges: k L = m pi is an eigenvalue where the vertex matrix has poles."""
    net = make([("c", "x", 1.5), ("c", "y", 1.5), ("c", "z", 1.5)])
    Lm = net.lengths_m[0]
    k = kirchhoff_wavenumbers(net, 12)
    on_pole = k[np.abs(k * Lm / math.pi - np.round(k * Lm / math.pi)) < 1e-6][1:]  # not 0
    assert len(on_pole) >= 3
    np.testing.assert_allclose(on_pole * Lm / math.pi, np.round(on_pole * Lm / math.pi), rtol=1e-12)


def test_a_closed_end_is_a_dirichlet_node():
    net = make([("a", "b", 1.3)], {"b": "closed"})
    L = net.total_length_m
    k = kirchhoff_wavenumbers(net, 6)
    np.testing.assert_allclose(k, (np.arange(6) + 0.5) * math.pi / L, rtol=1e-12)
    assert eigenvalue_count(net, 0.4 * math.pi / L) == 0


def _fv_wavenumbers(net, n_per_unit, count):
    cells = [max(2, round(n_per_unit * L / net.lengths_m[0])) for L in net.lengths_m]
    K, w = graph_laplacian(fv_layout(net, cells))
    lam = eigh(K.toarray(), np.diag(w), eigvals_only=True)
    return np.sqrt(np.abs(lam[:count]))


@pytest.mark.parametrize("which", ["star", "cyclic"])
def test_the_finite_volume_graph_laplacian_converges_at_second_order(which, star_net, cyclic_net):
    """Cells in proportion to the lengths (n, 2n, 4n): the error of the first
    wavenumbers falls by 4 per doubling."""
    net = star_net if which == "star" else cyclic_net
    count = 8
    exact = kirchhoff_wavenumbers(net, count)
    nonzero = exact > 0
    errors = [
        np.max(np.abs(_fv_wavenumbers(net, n, count) - exact)[nonzero] / exact[nonzero])
        for n in (20, 40, 80)
    ]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 1.9) & (orders < 2.1)), (errors, orders)
    assert errors[-1] < 2e-3
