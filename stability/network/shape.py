r"""One mode of a network: its growth rate and its shape on the graph (:class:`NetworkMode`).

The shape is the exact solution on every piece of every edge
(:func:`stability.network.vertex.along`, from the node values of the vertex
matrix's null vector), in the junction variables :math:`(\hat\sigma,\hat c)`, turned
into the strain by :math:`S^{-1}(s)` (a bag's wall's at a bag node).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .edge import edge_operator
from .graph import Network
from .secular import SecularProblem
from .vertex import along, matrix_function

__all__ = ["NetworkMode", "mode_of"]


@dataclass(frozen=True, eq=False)
class NetworkMode:
    r"""One long-wave mode of a network.

    The shape is normalised to :math:`\max|\hat\epsilon|=1` over the edges and
    the nodes' values, with :math:`\hat\epsilon` real and positive there.  In the
    engine's variables, :math:`\hat A=2\hat\epsilon` and
    :math:`\hat g=\hat c+2\hat\epsilon`.

    Attributes
    ----------
    s
        The growth rate, complex [1/s], :math:`\operatorname{Im}s>0`.
    growth_per_s, omega_rad_per_s, period_s
        :math:`\operatorname{Re}s`, :math:`\operatorname{Im}s` and :math:`2\pi/\omega`.
    edge_shares
        Per edge, its share of the mode's norm :math:`\int|\hat\epsilon|^2a_e^2\,dz`
        (the volume the strain displaces); they sum to 1.
    residual
        The relative residual of the exact problem at ``s``,
        :math:`\|M(s)v\|/(\|M\|_F\|v\|)`.
    discrete_s
        The finite-volume eigenvalue it was refined from.
    network
        The network it lives on.
    """

    s: complex
    growth_per_s: float
    omega_rad_per_s: float
    period_s: float
    edge_shares: tuple[float, ...]
    residual: float
    discrete_s: complex
    network: Network
    _problem: SecularProblem = field(repr=False)
    _u: np.ndarray = field(repr=False)  # (nodes of the pieces, 2): (sigma/E, c), normalised
    _X: np.ndarray = field(repr=False)  # (E, 2, 2)
    _S_inv: np.ndarray = field(repr=False)  # (eps, g) from (sigma/E, c) on the edges
    _node_S_inv: np.ndarray = field(repr=False)  # the same per graph node (a bag's wall's)

    def fields(self, edge, z_m) -> tuple[np.ndarray, np.ndarray]:
        """``(eps_hat, c_hat)`` (complex) on edge(s) ``edge`` at ``z_m`` [m] from
        the edge's start node; ``edge`` an int or an array broadcast with ``z_m``."""
        z = np.asarray(z_m, float)
        e = np.broadcast_to(np.asarray(edge), z.shape)
        if (
            not np.issubdtype(e.dtype, np.integer)
            or e.size
            and (e.min() < 0 or e.max() >= self.network.n_edges)
        ):
            raise ValueError(f"edge must be an edge index 0 .. {self.network.n_edges - 1}")
        e = e.astype(int)
        lengths = np.asarray(self.network.lengths_m)
        if z.size and (np.any(z < 0) or np.any(z > lengths[e] * (1 + 1e-12))):
            raise ValueError("z_m must lie on the edge: 0 <= z <= its length")
        shape = z.shape
        u = self._u_at(e.ravel(), z.ravel())
        eps = u @ self._S_inv.T
        return eps[:, 0].reshape(shape), u[:, 1].reshape(shape)

    def _u_at(self, e: np.ndarray, z: np.ndarray) -> np.ndarray:
        prob = self._problem
        per = np.asarray(prob.per_edge)
        first = np.concatenate([[0], np.cumsum(per)])
        ell = np.asarray(self.network.lengths_m)[e] / per[e]
        j = np.clip(np.floor(z / ell).astype(int), 0, per[e] - 1)
        zp = np.clip(z - j * ell, 0.0, ell)
        p = first[e] + j
        X = self._X[e]
        start = matrix_function(X, along, ell, zp)
        end = matrix_function(X, along, ell, ell - zp)
        u0 = self._u[prob.pieces.start[p]]
        u1 = self._u[prob.pieces.end[p]]
        return np.einsum("bij,bj->bi", start, u0) + np.einsum("bij,bj->bi", end, u1)

    def node_values(self) -> tuple[np.ndarray, np.ndarray]:
        """``(eps_hat, c_hat)`` at each graph node (zero at ``closed`` ones).  At a
        ``bag`` node the strain is the bag's (its wall's law, its own normalisation),
        not its edge's end value: the two share the stress and the concentration."""
        u = self._u[: self.network.n_nodes]
        return np.einsum("nij,nj->ni", self._node_S_inv, u)[:, 0], u[:, 1].copy()

    def main_edges(self, min_share: float = 0.05) -> tuple[tuple[int, float], ...]:
        """``(edge, share)`` of the edges holding at least ``min_share`` of the
        mode, largest first."""
        order = np.argsort(self.edge_shares)[::-1]
        return tuple(
            (int(e), float(self.edge_shares[e])) for e in order if self.edge_shares[e] >= min_share
        )


def mode_of(
    problem: SecularProblem, s: complex, v: np.ndarray, *, residual: float, discrete_s: complex
) -> NetworkMode:
    """The normalised :class:`NetworkMode` of the eigenpair ``(s, v)`` of ``problem``."""
    net, params = problem.network, problem.params
    op = edge_operator(problem.model)
    pieces = problem.pieces
    u = np.zeros((pieces.n_nodes, 2), complex)
    u[~pieces.dirichlet] = v.reshape(-1, 2)
    S_inv = op.S_inv_at(s, params) @ np.diag([params.E, 1.0])
    X = problem.X(s)
    node_S_inv = problem.node_S_inv(s)
    mode = NetworkMode(
        s=complex(s),
        growth_per_s=float(s.real),
        omega_rad_per_s=float(s.imag),
        period_s=2 * math.pi / s.imag,
        edge_shares=(),
        residual=float(residual),
        discrete_s=complex(discrete_s),
        network=net,
        _problem=problem,
        _u=u,
        _X=X,
        _S_inv=S_inv,
        _node_S_inv=node_S_inv,
    )
    scale, shares = _normalisation(mode)
    object.__setattr__(mode, "_u", u * scale)
    object.__setattr__(mode, "edge_shares", shares)
    return mode


def _normalisation(mode: NetworkMode) -> tuple[complex, tuple[float, ...]]:
    """The factor that makes :math:`\\max|\\hat\\epsilon|=1`, real and positive, and
    the shares of each edge.  One evaluation at the ends and 6 Gauss-Legendre
    points of every piece (:math:`|k|\\ell\\le2`: the share's quadrature error is
    below :math:`10^{-6}`) serves both; the maximum is then refined on its edge."""
    from scipy.optimize import minimize_scalar

    prob, net = mode._problem, mode.network
    pieces = prob.pieces
    lengths = np.asarray(net.lengths_m)
    ell = lengths / np.asarray(prob.per_edge)
    t, w = np.polynomial.legendre.leggauss(6)
    pe = pieces.edge
    z = np.concatenate([(pieces.z0[:, None] + ell[pe][:, None] * (t + 1) / 2).ravel(), pieces.z0])
    e = np.concatenate([np.repeat(pe, len(t)), pe])
    eps, _ = mode.fields(e, z)
    gauss = np.abs(eps[: len(pe) * len(t)]) ** 2
    weight = (np.asarray(net.radii_m)[pe][:, None] ** 2 * ell[pe][:, None] / 2 * w).ravel()
    per_edge = np.bincount(e[: len(gauss)], weights=weight * gauss, minlength=net.n_edges)
    # the largest strain: the best sample, refined between its neighbours on its edge
    i = int(np.argmax(np.abs(eps)))
    ei = int(e[i])
    lo, hi = max(0.0, z[i] - ell[ei]), min(lengths[ei], z[i] + ell[ei])
    best = minimize_scalar(
        lambda zz: -abs(mode.fields(ei, np.array([zz]))[0][0]),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-12 * lengths[ei]},
    )
    peak = mode.fields(ei, np.array([best.x]))[0][0]
    for candidate in (eps[i], *mode.fields(ei, np.array([lengths[ei]]))[0]):
        if abs(candidate) > abs(peak):
            peak = candidate
    nodes, _ = mode.node_values()  # a bag's strain is its own
    if np.max(np.abs(nodes)) > abs(peak):
        peak = nodes[np.argmax(np.abs(nodes))]
    return 1.0 / peak, tuple(float(x) for x in per_edge / per_edge.sum())
