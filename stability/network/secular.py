r"""The network's exact linear spectrum: the vertex matrix :math:`M(s)` and its eigenvalues.

On every edge the perturbation solves :math:`u''=-X_e(s)u` in the junction
variables :math:`u=(\hat\sigma,\hat c)` (:mod:`stability.network.edge`); at the
nodes :math:`u` is continuous and :math:`\sum_{e\ni v}a_e^2F_e\,\partial_nu_e=0`
(``docs/networks.md``).  With the edges' Dirichlet-to-Neumann maps
(:mod:`stability.network.vertex`) that is :math:`M(s)\,u_{nodes}=0`, and the
network's growth rates are the :math:`s` where :math:`M(s)` is singular: a
nonlinear eigenvalue problem.

The DtN map of an edge has poles where the edge has a Dirichlet eigenvalue,
and near them :math:`M` is useless: a mode that vanishes at the nodes (two equal
edges through a degree-2 node) sits on a pole.  So every edge is cut into
pieces short enough that :math:`|k|\ell\le2` for both characteristic roots
(the cut points are nodes of degree two with both conditions exact): the
pieces have no Dirichlet eigenvalue, :math:`M` is analytic in :math:`s` and its
entries are bounded (the evanescent root of the chemical, :math:`|k|` up to
:math:`\sim10^4` /m, makes the pieces sub-millimetre on thin edges).

:func:`refine` solves :math:`M(s)v=0`, :math:`c^Hv=1` by Newton's method on
:math:`(s,v)`, in the form of nonlinear inverse iteration:
:math:`u=M(s)^{-1}M'(s)v`, :math:`s\leftarrow s-1/c^Hu`, :math:`v\leftarrow u/c^Hu`
(one sparse LU per step, :math:`M'v` by a central difference in :math:`s`).  It
converges quadratically to a simple eigenvalue and, from different vectors, to
the different eigenvectors of a semisimple multiple one.  :func:`beyn` finds
every eigenvalue inside a circle from contour integrals of :math:`M^{-1}`
(Beyn 2012), for the clusters inverse iteration cannot separate.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..model import Model
from ..parameters import Parameters
from .edge import edge_operator, point_coefficients
from .graph import Network
from .vertex import Pieces, kcot, kcsc, matrix_function, vertex_matrix

__all__ = ["SecularProblem", "secular_problem", "refine", "beyn", "Refined"]

#: The largest |k| l of a piece: cot and csc are far from their first pole (k l = pi).
KL_MAX = 2.0


@dataclass(frozen=True)
class SecularProblem:
    """:math:`M(s)` of one network, parameter set and model, with its pieces.

    The unknowns are ``(sigma_hat / E, c_hat)`` at each free node of the pieces
    (two per node); ``weights`` are the node conditions' :math:`a_e^2F_e` per
    piece, made dimensionless by those of the parameter ``a`` and a length.
    """

    network: Network
    params: Parameters
    model: Model
    pieces: Pieces
    per_edge: tuple[int, ...]

    @cached_property
    def _operator(self):
        return edge_operator(self.model)

    @cached_property
    def _unit(self) -> np.ndarray:
        """``D = diag(1/E, 1)``: the unknowns are ``D u``."""
        return np.diag([1.0 / self.params.E, 1.0])

    @cached_property
    def _row_scale(self) -> np.ndarray:
        """What the node conditions are multiplied by: the inverse of the flux matrix
        :math:`a^2F D^{-1}` of the parameter ``a``, times the pieces' mean length."""
        F_ref = self._operator.F_at(self.params, self.params.a) * self.params.a**2
        return float(np.mean(self.pieces.length)) * np.linalg.inv(F_ref @ np.linalg.inv(self._unit))

    @cached_property
    def weights(self) -> np.ndarray:
        radii = np.asarray(self.network.radii_m)
        F = self._operator.F_at(self.params, radii) * (radii**2)[:, None, None]
        return (self._row_scale @ F @ np.linalg.inv(self._unit))[self.pieces.edge]

    @cached_property
    def _bags(self) -> list:
        """Per bag node: ``(node, V0 / pi, wall values, R_eps, R_g)``, its reactions at
        the radius :math:`2V_0/A_w` of its wall (the engine's node radius as the
        half cells vanish)."""
        out = []
        for i in self.network.nodes_of_kind("bag"):
            bag = self.network.bag(i)
            values = bag.wall_values(self.params)
            pc = point_coefficients(self.model, self.params, values)
            R_eps, R_g = pc.reaction(2 * bag.volume_m3 / bag.wall_area_m2)
            out.append((i, bag.volume_m3 / np.pi, values, float(R_eps), float(R_g)))
        return out

    def node_S_inv(self, s: complex) -> np.ndarray:
        """Per graph node, ``(eps_hat, g_hat)`` from the unknowns ``D u``: the tube's
        :math:`S^{-1}D^{-1}`, a bag's wall's at its node, ``(nodes, 2, 2)``."""
        D_inv = np.linalg.inv(self._unit)
        out = np.broadcast_to(
            self._operator.S_inv_at(s, self.params) @ D_inv, (self.network.n_nodes, 2, 2)
        ).copy()
        for i, _, values, _, _ in self._bags:
            out[i] = self._operator.S_inv_at(s, self.params, values) @ D_inv
        return out

    def node_blocks(self, s: complex):
        r"""The bags' terms of their nodes' conditions:
        :math:`(V_0/\pi)\,(2s\hat\epsilon_b,\ s\hat g_b-\hat R_b)` (the volume and
        chemical a bag takes up) with :math:`(\hat\epsilon_b,\hat g_b)=S_b^{-1}u`."""
        if not self._bags:
            return None
        S_inv = self.node_S_inv(s)
        nodes, blocks = [], []
        for i, vol, _, R_eps, R_g in self._bags:
            N = np.array([[2 * s, 0.0], [-R_eps, s - R_g]])
            nodes.append(i)
            blocks.append(self._row_scale @ (vol * N) @ S_inv[i])
        return np.asarray(nodes), np.asarray(blocks)

    def X(self, s: complex) -> np.ndarray:
        """:math:`DX_eD^{-1}` of every edge at ``s``, ``(E, 2, 2)``."""
        X = self._operator.X_at(s, self.params, np.asarray(self.network.radii_m))
        return self._unit @ X @ np.linalg.inv(self._unit)

    def roots(self, s: complex) -> np.ndarray:
        """The squared wavenumbers :math:`x_{1,2}` of every edge at ``s``, ``(E, 2)``."""
        return np.linalg.eigvals(self.X(s))

    def kl(self, s: complex) -> float:
        """The largest :math:`|k|\\ell` of the pieces at ``s``."""
        ell = np.asarray(self.network.lengths_m) / np.asarray(self.per_edge)
        return float(np.max(np.sqrt(np.abs(self.roots(s))) * ell[:, None]))

    def blocks(self, s: complex) -> tuple[np.ndarray, np.ndarray]:
        """:math:`k\\cot k\\ell` and :math:`k\\csc k\\ell` of every piece, ``(P, 2, 2)``."""
        X = self.X(s)
        ell = np.asarray(self.network.lengths_m) / np.asarray(self.per_edge)
        cot = matrix_function(X, kcot, ell)
        csc = matrix_function(X, kcsc, ell)
        e = self.pieces.edge
        return cot[e], csc[e]

    def matrix(self, s: complex):
        """The sparse :math:`M(s)`."""
        cot, csc = self.blocks(s)
        return vertex_matrix(self.pieces, cot, csc, self.weights, self.node_blocks(s))

    @property
    def size(self) -> int:
        return 2 * self.pieces.n_free

    def stress_unit(self) -> float:
        return self.params.E


def secular_problem(
    network: Network, params: Parameters, model: Model, *, k_max: np.ndarray
) -> SecularProblem:
    """The :class:`SecularProblem` with edge ``e`` cut so that ``k_max[e] * l <= KL_MAX``."""
    lengths = np.asarray(network.lengths_m)
    per_edge = np.maximum(1, np.ceil(lengths * np.asarray(k_max) / KL_MAX)).astype(int)
    pieces = Pieces.of(network, per_edge)
    return SecularProblem(network, params, model, pieces, tuple(int(n) for n in per_edge))


@dataclass(frozen=True)
class Refined:
    """An eigenpair of :math:`M`: ``s`` [1/s], ``v`` (the node unknowns), the
    relative residual :math:`|Mv|/(|M|_F|v|)`, iterations, and whether it converged."""

    s: complex
    v: np.ndarray
    residual: float
    iterations: int
    converged: bool


def factor(M):
    """The sparse LU of :math:`M` (minimum degree on :math:`M^TM`: 2.2x faster than
    the default COLAMD on a 200-edge network's 17 448 unknowns, 27 against 59 ms)."""
    from scipy.sparse.linalg import splu

    return splu(M.tocsc(), permc_spec="MMD_ATA")


def _derivative_times(problem: SecularProblem, s: complex, v: np.ndarray) -> np.ndarray:
    h = 1e-6 * abs(s) + 1e-12
    return (problem.matrix(s + h) @ v - problem.matrix(s - h) @ v) / (2 * h)


def residual(problem: SecularProblem, s: complex, v: np.ndarray) -> float:
    from scipy.sparse.linalg import norm

    M = problem.matrix(s)
    return float(np.linalg.norm(M @ v) / (norm(M) * np.linalg.norm(v)))


def refine(
    problem: SecularProblem, s0: complex, v0: np.ndarray, *, rtol: float = 1e-13, maxiter: int = 40
) -> Refined:
    r"""Newton's method for :math:`M(s)v=0`, :math:`c^Hv=1` from ``(s0, v0)``, with
    ``c = v0``: nonlinear inverse iteration (module docstring).

    Converged when a step is below ``rtol |s|``, or when the steps stop shrinking
    below :math:`10^{-9}|s|`: the round-off floor of :math:`M`'s evaluation (of
    order :math:`\epsilon|M|/|M'|`), reached before ``rtol`` where :math:`M`
    depends weakly on :math:`s`.
    """
    c = np.conj(v0) / np.vdot(v0, v0)  # c^H v0 = 1
    s, v = complex(s0), np.asarray(v0, complex)
    converged = False
    it = 0
    last = np.inf
    while it < maxiter:
        it += 1
        try:
            lu = factor(problem.matrix(s))
        except RuntimeError:  # exactly singular: s is an eigenvalue
            converged = True
            break
        u = lu.solve(_derivative_times(problem, s, v))
        cu = c @ u
        if not np.isfinite(cu) or cu == 0:
            break
        step = 1.0 / cu
        s, v = s - step, u / cu
        size = abs(step)
        if size <= rtol * abs(s) or (size <= 1e-9 * abs(s) and size > 0.5 * last):
            converged = True
            break
        last = size
    return Refined(s, v, residual(problem, s, v), it, converged)


def beyn(
    problem: SecularProblem,
    center: complex,
    radius: float,
    *,
    probes: int,
    points: int = 48,
    rng: np.random.Generator,
) -> list[tuple[complex, np.ndarray]]:
    """Every eigenpair of :math:`M` inside the circle ``|s - center| < radius``.

    Beyn's integral method: with ``probes`` random columns :math:`V` (at least
    the number of eigenvalues inside), :math:`A_j=\\frac1{2\\pi i}\\oint s^jM(s)^{-1}V\\,ds`
    by the trapezoid rule on ``points`` nodes; the rank of :math:`A_0` counts the
    eigenvalues inside and the eigenvalues of the reduced matrix are theirs.
    """
    n = problem.size
    V = rng.standard_normal((n, probes)) + 1j * rng.standard_normal((n, probes))
    A0 = np.zeros((n, probes), complex)
    A1 = np.zeros((n, probes), complex)
    for j in range(points):
        w = np.exp(2j * np.pi * j / points)
        z = center + radius * w
        Y = factor(problem.matrix(z)).solve(V)
        weight = radius * w / points  # ds / (2 pi i) on the circle
        A0 += weight * Y
        A1 += weight * (z - center) * Y
    U, sv, Wh = np.linalg.svd(A0, full_matrices=False)
    rank = int(np.sum(sv > 1e-9 * sv[0])) if sv.size and sv[0] > 0 else 0
    if rank == 0:
        return []
    U, sv, W = U[:, :rank], sv[:rank], Wh[:rank].conj().T
    B = (U.conj().T @ A1 @ W) / sv
    mu, Z = np.linalg.eig(B)
    out = []
    for m, zvec in zip(mu, Z.T, strict=True):
        if abs(m) < radius:
            out.append((center + m, U @ zvec))
    return out
