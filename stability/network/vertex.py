r"""The vertex matrix of a metric graph: each edge's Dirichlet-to-Neumann map, summed at the nodes.

On an edge of length :math:`\ell` where the unknowns solve :math:`u''=-Xu`
(:math:`X` a number, or a matrix for a system), the solution with end values
:math:`u_0,u_\ell` is :math:`u(z)=\frac{\sin k(\ell-z)}{\sin k\ell}u_0
+\frac{\sin kz}{\sin k\ell}u_\ell` with :math:`k^2=X`, and its derivatives out of
the edge at its two ends are

.. math::

    \partial_nu(0)=k\cot(k\ell)\,u_0-k\csc(k\ell)\,u_\ell,\qquad
    \partial_nu(\ell)=k\cot(k\ell)\,u_\ell-k\csc(k\ell)\,u_0 .

The node conditions :math:`\sum_{e\ni v}W_e\,\partial_nu_e=0` (``W`` the edge's
weight: 1 for the Kirchhoff Laplacian, the flux matrix for the tube system)
with continuity at every free node and :math:`u=0` at Dirichlet nodes are the
linear system :math:`M\,u_{nodes}=0`: :func:`vertex_matrix` assembles
:math:`M` from the per-edge blocks, once for every graph (a self-loop adds
:math:`2W(k\cot k\ell-k\csc k\ell)` to its node).

The functions of :math:`X` (:func:`matrix_function`) are even in :math:`k`, so
they are functions of :math:`X` itself, analytic until :math:`k\ell=\pi` (the
edge's first Dirichlet eigenvalue).  For a 2x2 :math:`X` with eigenvalues
:math:`x_1\ne x_2` they are :math:`f(x_2)I+f[x_1,x_2](X-x_2I)` (the
interpolating polynomial), and where the eigenvalues nearly coincide the
Cauchy integral :math:`\frac1{2\pi i}\oint f(\zeta)(\zeta-X)^{-1}d\zeta` on a
small circle (trapezoid rule), which stays exact through a Jordan block.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["Pieces", "matrix_function", "kcot", "kcsc", "vertex_matrix", "along"]

_CLOSE = 1e-3  # eigenvalues this close (relative) use the contour integral
_RADIUS = 1e-2  # its circle's radius, relative to |x| + 1/l^2
_POINTS = 16


def _sinc(kl):
    return np.sinc(kl / np.pi)  # sin(kl)/(kl), 1 at 0 (numpy's sinc is sin(pi x)/(pi x))


def kcot(x, ell):
    """:math:`k\\cot k\\ell` as a function of :math:`x=k^2` (analytic through 0)."""
    k = np.sqrt(x + 0j)
    return np.cos(k * ell) / (ell * _sinc(k * ell))


def kcsc(x, ell):
    """:math:`k/\\sin k\\ell` as a function of :math:`x=k^2`."""
    k = np.sqrt(x + 0j)
    return 1.0 / (ell * _sinc(k * ell))


def along(x, ell, z):
    """:math:`\\sin k(\\ell-z)/\\sin k\\ell`: the weight of the start value at ``z``."""
    k = np.sqrt(x + 0j)
    return (ell - z) * _sinc(k * (ell - z)) / (ell * _sinc(k * ell))


def matrix_function(X: np.ndarray, f: Callable, *args) -> np.ndarray:
    """``f(X, *args)`` for a batch ``X`` of 2x2 matrices ``(B, 2, 2)``.

    ``f(x, *args)`` is a scalar function analytic near the eigenvalues, with
    ``args`` arrays of shape ``(B,)`` (per matrix) broadcast against ``x``
    (``(B,)``, or ``(B, points)`` on the contour); ``args[0]`` is a length that
    sets the scale of ``x`` (``1/args[0]**2``).
    """
    X = np.asarray(X, complex)
    tr = X[:, 0, 0] + X[:, 1, 1]
    det = X[:, 0, 0] * X[:, 1, 1] - X[:, 0, 1] * X[:, 1, 0]
    root = np.sqrt(tr**2 / 4 - det)
    x1, x2 = tr / 2 + root, tr / 2 - root
    scale = np.abs(tr) / 2 + np.abs(root) + 1.0 / np.asarray(args[0]) ** 2
    close = np.abs(x1 - x2) < _CLOSE * scale
    eye = np.eye(2)
    out = np.empty_like(X)
    far = ~close
    if far.any():
        a = tuple(np.asarray(v)[far] for v in args)
        f1, f2 = f(x1[far], *a), f(x2[far], *a)
        dd = (f1 - f2) / (x1[far] - x2[far])
        out[far] = f2[:, None, None] * eye + dd[:, None, None] * (
            X[far] - x2[far, None, None] * eye
        )
    if close.any():
        Xc = X[close]
        m = (tr[close] / 2)[:, None]
        rho = (_RADIUS * scale[close])[:, None]
        w = np.exp(2j * np.pi * np.arange(_POINTS) / _POINTS)[None, :]
        zeta = m + rho * w  # (C, P)
        a = tuple(np.asarray(v)[close][:, None] for v in args)
        fz = f(zeta, *a)
        # (zeta - X)^-1 in closed form, summed with the trapezoid rule's weights
        d = (zeta - Xc[:, 0, 0, None]) * (zeta - Xc[:, 1, 1, None]) - Xc[:, 0, 1, None] * Xc[
            :, 1, 0, None
        ]
        g = fz * rho * w / d / _POINTS
        out[close, 0, 0] = np.sum(g * (zeta - Xc[:, 1, 1, None]), axis=1)
        out[close, 1, 1] = np.sum(g * (zeta - Xc[:, 0, 0, None]), axis=1)
        out[close, 0, 1] = np.sum(g * Xc[:, 0, 1, None], axis=1)
        out[close, 1, 0] = np.sum(g * Xc[:, 1, 0, None], axis=1)
    return out


@dataclass(frozen=True)
class Pieces:
    """A graph's edges cut into pieces, for the vertex matrix.

    Nodes ``0 .. n_graph_nodes - 1`` are the graph's, the rest the points that
    cut its edges.  Piece ``p`` lies on edge ``edge[p]`` from ``z0[p]`` to
    ``z0[p] + length[p]``, from node ``start[p]`` to node ``end[p]``;
    ``dirichlet`` marks the nodes held at zero.
    """

    edge: np.ndarray
    z0: np.ndarray
    length: np.ndarray
    start: np.ndarray
    end: np.ndarray
    dirichlet: np.ndarray
    n_graph_nodes: int

    @classmethod
    def of(cls, network, per_edge) -> Pieces:
        """Edge ``e`` of ``network`` cut into ``per_edge[e]`` equal pieces."""
        edge, z0, length, start, end = [], [], [], [], []
        nxt = network.n_nodes
        for e, ((u, v), L) in enumerate(zip(network.edges, network.lengths_m, strict=True)):
            n = int(per_edge[e])
            inner = list(range(nxt, nxt + n - 1))
            nxt += n - 1
            chain = [u, *inner, v]
            for j in range(n):
                edge.append(e)
                z0.append(j * L / n)
                length.append(L / n)
                start.append(chain[j])
                end.append(chain[j + 1])
        dirichlet = np.zeros(nxt, dtype=bool)
        dirichlet[list(network.nodes_of_kind("closed"))] = True
        return cls(*(np.asarray(a) for a in (edge, z0, length, start, end)), dirichlet,
                   network.n_nodes)  # fmt: skip

    @property
    def n_nodes(self) -> int:
        return len(self.dirichlet)

    @cached_property
    def free(self) -> np.ndarray:
        """Index of each node among the unknowns, -1 at Dirichlet nodes."""
        out = np.full(self.n_nodes, -1)
        keep = ~self.dirichlet
        out[keep] = np.arange(int(keep.sum()))
        return out

    @property
    def n_free(self) -> int:
        return int((~self.dirichlet).sum())

    @cached_property
    def _pattern(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, cols, keep)`` of the four blocks of every piece, in the order
        of :func:`vertex_matrix`'s data, with Dirichlet rows and columns dropped."""
        u, v = self.free[self.start], self.free[self.end]
        blocks = [(u, u), (u, v), (v, v), (v, u)]
        rows = np.stack([b[0] for b in blocks], axis=1)  # (P, 4)
        cols = np.stack([b[1] for b in blocks], axis=1)
        keep = (rows >= 0) & (cols >= 0)
        return rows, cols, keep

    @cached_property
    def _csc_patterns(self) -> dict:
        return {}

    def csc_pattern(self, b: int, nodes: tuple[int, ...] = ()):
        """``(keep, slot, indices, indptr)`` of :func:`vertex_matrix` with ``b x b``
        blocks and node blocks at ``nodes``: which piece blocks are kept (no
        Dirichlet row or column), where each of their entries (then the node
        blocks') lands in the CSC data, and the CSC structure.  Built once."""
        key = (b, nodes)
        if key not in self._csc_patterns:
            rows, cols, keep = self._pattern
            i, j = np.meshgrid(np.arange(b), np.arange(b), indexing="ij")
            R = (rows[:, :, None] * b + i.ravel())[keep].ravel()
            C = (cols[:, :, None] * b + j.ravel())[keep].ravel()
            if nodes:
                f = self.free[np.asarray(nodes)]
                R = np.concatenate([R, (f[:, None, None] * b + i).ravel()])
                C = np.concatenate([C, (f[:, None, None] * b + j).ravel()])
            n = self.n_free * b
            unique, slot = np.unique(C.astype(np.int64) * n + R, return_inverse=True)
            indices = (unique % n).astype(np.int32)
            indptr = np.searchsorted(unique // n, np.arange(n + 1)).astype(np.int32)
            self._csc_patterns[key] = (keep, slot, indices, indptr)
        return self._csc_patterns[key]


def vertex_matrix(pieces: Pieces, cot, csc, weight, node_blocks=None):
    """The sparse vertex matrix from per-piece blocks.

    ``cot``, ``csc`` and ``weight`` are ``(P,)`` numbers or ``(P, b, b)`` blocks
    (:math:`k\\cot k\\ell`, :math:`k\\csc k\\ell` and :math:`W`); the matrix has
    ``b`` rows and columns per free node.  ``node_blocks`` ``(nodes, blocks)`` adds
    a ``(b, b)`` block to those nodes' diagonal (a lumped element at a node).
    The sparsity pattern is built once per :class:`Pieces`, block size and node
    set; each call only sums the data into it.
    """
    from scipy.sparse import csc_matrix

    cot, csc, weight = (np.asarray(a) for a in (cot, csc, weight))
    if cot.ndim == 1:
        cot, csc, weight = (a[:, None, None] for a in (cot, csc, weight))
    b = cot.shape[-1]
    Wc, Ws = weight @ cot, -(weight @ csc)
    data = np.stack([Wc, Ws, Wc, Ws], axis=1)  # (P, 4, b, b), blocks (u,u) (u,v) (v,v) (v,u)
    nodes = () if node_blocks is None else tuple(int(i) for i in node_blocks[0])
    keep, slot, indices, indptr = pieces.csc_pattern(b, nodes)
    values = data.reshape(len(data), 4, b * b)[keep].ravel()
    if nodes:
        values = np.concatenate([values, np.asarray(node_blocks[1]).ravel()])
    # duplicates (a self-loop's four blocks on one node, nodes shared by pieces) add up
    summed = np.zeros(len(indices), values.dtype)
    np.add.at(summed, slot, values)
    n = pieces.n_free * b
    return csc_matrix((summed, indices, indptr), shape=(n, n))
