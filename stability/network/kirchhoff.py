r"""The Kirchhoff Laplacian of a metric graph: its wavenumbers from the secular equation.

:math:`-\phi''=k^2\phi` on every edge, :math:`\phi` continuous at every node,
:math:`\sum_{e\ni v}\partial_n\phi_e=0` at every free node (Kirchhoff; a
degree-one node is a Neumann end) and :math:`\phi=0` at ``closed`` nodes.  The
eigenvalues :math:`k_j^2` are where the vertex matrix :math:`\Lambda(k)`
(:func:`stability.network.vertex.vertex_matrix` with entries
:math:`k\cot k L_e`, :math:`-k\csc kL_e`) is singular, or where an eigenfunction
vanishes at every node (poles of :math:`\Lambda`).

Both are caught without scanning for sign changes by counting: for real
:math:`k` that is not a pole, the number of eigenvalues below :math:`k^2` is

.. math::

    N(k)=\sum_e\Big\lfloor\frac{kL_e}{\pi}\Big\rfloor+n_-(\Lambda(k)),

the edges' Dirichlet eigenvalues below :math:`k` plus the negative eigenvalues of
the symmetric :math:`\Lambda(k)` (Friedlander's count: :math:`\Lambda` decreases
with :math:`k` between its poles).  :func:`kirchhoff_wavenumbers` bisects
:math:`N`, so each :math:`k_j` comes with its multiplicity and none is missed.
Near a pole the sign of :math:`\Lambda`'s small eigenvalue drowns in the round-off
of its large ones (an eigenvalue on a pole, like the star's :math:`kL=m\pi` with
equal edges, would be found to :math:`10^{-8}` only), so the edges are first cut
into pieces shorter than :math:`\pi/k_{max}` (cut points are degree-2 nodes,
invisible to the spectrum): :math:`\Lambda` then has no pole below
:math:`k_{max}` and the bisection converges to :math:`10^{-13}` relative.
"""

from __future__ import annotations

import math

import numpy as np

from .graph import Network
from .vertex import Pieces, kcot, kcsc, vertex_matrix

__all__ = ["eigenvalue_count", "kirchhoff_matrix", "kirchhoff_wavenumbers"]

_RTOL = 1e-13


def kirchhoff_matrix(network: Network, k: float, pieces: Pieces | None = None) -> np.ndarray:
    """The symmetric vertex matrix :math:`\\Lambda(k)` on the free nodes (dense), of
    the graph's edges or of ``pieces`` of them."""
    if pieces is None:
        pieces = Pieces.of(network, np.ones(network.n_edges, int))
    x, ell = np.full(len(pieces.length), float(k) ** 2), pieces.length
    return vertex_matrix(pieces, kcot(x, ell).real, kcsc(x, ell).real, np.ones_like(x)).toarray()


def eigenvalue_count(network: Network, k: float, pieces: Pieces | None = None) -> int:
    """The number of Kirchhoff eigenvalues :math:`k_j<k` (multiplicity counted)."""
    if pieces is None:
        pieces = Pieces.of(network, np.ones(network.n_edges, int))
    dirichlet = int(np.sum(np.floor(k * pieces.length / math.pi)))
    M = kirchhoff_matrix(network, k, pieces)
    negative = int(np.sum(np.linalg.eigvalsh(M) < 0)) if M.size else 0
    return dirichlet + negative


def kirchhoff_wavenumbers(network: Network, count: int) -> np.ndarray:
    """The first ``count`` wavenumbers :math:`k_j\\ge0` [1/m], ascending, each as
    often as its multiplicity (``k = 0`` first when no node is ``closed``)."""
    if count < 1:
        raise ValueError(f"count must be at least 1, got {count}")
    total = network.total_length_m
    neumann = not network.nodes_of_kind("closed")
    out = [0.0] if neumann else []
    # Below pi/(2 L_total) the only eigenvalue is k = 0 (Nicaise's inequality): start
    # there, away from the round-off of Lambda's near-zero eigenvalue at k -> 0.
    lo = 0.25 * math.pi / total
    n_lo = eigenvalue_count(network, lo)
    if n_lo != len(out):  # pragma: no cover - a guard on the count itself
        raise RuntimeError(f"{n_lo} eigenvalues below pi/(4 L_total)")
    hi = math.pi * (count + 1) / total
    while eigenvalue_count(network, hi) < count:
        hi *= 2
    lengths = np.asarray(network.lengths_m)
    pieces = Pieces.of(network, np.ceil(lengths * hi / (0.9 * math.pi)).astype(int))
    n_hi = eigenvalue_count(network, hi, pieces)
    _bisect(network, pieces, lo, hi, n_lo, n_hi, out, count)
    return np.asarray(sorted(out)[:count])


def _bisect(network, pieces, lo, hi, n_lo, n_hi, out, count) -> None:
    r"""Locate the jumps of the count in ``(lo, hi)``: each jump by ``m`` is an
    eigenvalue of multiplicity ``m``.  A simple one is refined by Brent's method on
    the eigenvalue of :math:`\Lambda` that crosses zero there (no pole below the
    pieces' ``k_max``, so it is continuous); a multiple one by bisection."""
    if n_lo == n_hi or n_lo >= count:
        return
    if n_hi - n_lo == 1 and not np.any(np.floor(hi * pieces.length / math.pi)):
        from scipy.optimize import brentq

        def crossing(k):
            return np.linalg.eigvalsh(kirchhoff_matrix(network, k, pieces))[n_lo]

        out.append(brentq(crossing, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps))
        return
    if hi - lo <= _RTOL * hi:
        out.extend([0.5 * (lo + hi)] * (n_hi - n_lo))
        return
    mid = 0.5 * (lo + hi)
    n_mid = eigenvalue_count(network, mid, pieces)
    _bisect(network, pieces, lo, mid, n_lo, n_mid, out, count)
    _bisect(network, pieces, mid, hi, n_mid, n_hi, out, count)
