"""The linearised finite-volume scheme: on one edge it is the tube's, mode by mode."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stability.model import Model
from stability.network.discrete import discrete_modes, fv_layout, fv_pencil
from stability.parameters import Parameters
from stability.spectrum import eigenvalues

from .conftest import make

P, MODEL = Parameters(), Model()


def _tube_discrete(k, dz):
    """s_+-(k_h) with the second-order scheme's wavenumber k_h = 2 sin(k dz/2)/dz."""
    kh = 2 * np.sin(k * dz / 2) / dz
    return eigenvalues(P, np.maximum(kh, 1e-12), MODEL).ravel()


def _matches(s, expected, atol):
    return np.array([np.min(np.abs(expected - v)) for v in s]) <= atol


@pytest.mark.parametrize(
    ("ends", "modes"),
    [
        ({}, lambda L, n: np.pi * np.arange(n + 1) / L),  # sealed: cos(pi j z / L)
        ({"a": "closed", "b": "closed"}, lambda L, n: np.pi * np.arange(1, n) / L),
    ],
    ids=["sealed", "closed"],
)
def test_one_edge_is_the_tube_scheme_exactly(ends, modes):
    """Every eigenvalue of the scheme on one edge is s_+-(k_h) of a tube mode."""
    net = make([("a", "b", 2.7)], ends)
    n = 30
    L = net.total_length_m
    J = fv_pencil(fv_layout(net, [n]), P, MODEL).jacobian()
    s = np.linalg.eigvals(J)
    expected = _tube_discrete(modes(L, n), L / n)
    assert len(s) == (2 * (n + 1) if not ends else 2 * (n - 1))
    assert _matches(s, expected, 1e-12 * np.max(np.abs(s))).all()


def test_a_one_edge_ring_is_the_periodic_tube_scheme():
    net = make([("r", "r", 2.7)])
    n = 30
    L = net.total_length_m
    s = np.linalg.eigvals(fv_pencil(fv_layout(net, [n]), P, MODEL).jacobian())
    expected = _tube_discrete(2 * np.pi * np.arange(n // 2 + 1) / L, L / n)
    assert len(s) == 2 * n
    assert _matches(s, expected, 1e-12 * np.max(np.abs(s))).all()


def test_shift_invert_finds_the_eigenvalues_nearest_the_shift(cyclic_net):
    layout = fv_layout(cyclic_net, [24, 30, 18, 20, 12])
    s_dense = np.linalg.eigvals(fv_pencil(layout, P, MODEL).jacobian())
    shift = 0.005 + 0.063j
    dm = discrete_modes(layout, P, MODEL, count=10, shift=shift)
    nearest = s_dense[np.argsort(np.abs(s_dense - shift))[:10]]
    np.testing.assert_allclose(np.sort_complex(dm.s), np.sort_complex(nearest), rtol=1e-10)
    # the eigenvectors solve the pencil
    pen = fv_pencil(layout, P, MODEL)
    for j in range(3):
        A, g, sigma = dm.A_hat[j], dm.g_hat[j], dm.sigma_hat[j]
        y = np.concatenate([A[layout.free], g[layout.free], sigma[layout.free] / P.E])
        r = pen.A @ y - dm.s[j] * (pen.B @ y)
        assert np.linalg.norm(r) < 1e-10 * np.linalg.norm(pen.A @ y)


def test_held_nodes_stay_put_and_the_layout_is_the_engine_s(cyclic_net):
    layout = fv_layout(cyclic_net, [4, 5, 3, 2, 6])
    assert layout.n_interior == sum(n - 1 for n in layout.cells)
    assert layout.size == layout.n_interior + cyclic_net.n_nodes
    closed = layout.n_interior + cyclic_net.nodes.index("p")
    assert closed not in layout.free
    z, _ = layout.profile(np.arange(layout.size), 1)
    np.testing.assert_allclose(z, np.arange(6) * cyclic_net.lengths_m[1] / 5)
    assert math.isclose(layout.volumes(cyclic_net.radii_m[0]).sum(), cyclic_net.total_length_m)
