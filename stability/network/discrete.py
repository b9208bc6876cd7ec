r"""The network's linear operator in finite volumes: the engine's scheme, linearised.

The scheme is that of ``simulate.engine.network_grid``: edge :math:`e` has
:math:`n_e` cells of :math:`\Delta z_e=L_e/n_e`, its :math:`n_e-1` interior
points carry the tube's fields, and each graph node is one control volume made
of the half cells of its edges.  Per reference area :math:`\pi a^{*2}`, with
:math:`\rho_e=a_e/a^*`, an interior point has the volume
:math:`w_p=\rho_e^2\Delta z_e`, a node :math:`w_v=\sum_{e\ni v}\rho_e^2\Delta z_e/2`,
and a face of edge :math:`e` with conductivity :math:`\kappa_e` the conductance
:math:`\rho_e^2\kappa_e/\Delta z_e`.  With :math:`K_\kappa` the matrix of those
conductances (:math:`(K_\kappa\phi)_p=\sum_f\rho_f^2\kappa_f(\phi_p-\phi_{p'})/\Delta z_f`)
and :math:`W=\mathrm{diag}(w)`, the engine's right-hand side linearised at the
uniform state is, at every point that is not held,

.. math::

    \partial_t\hat A &= c_0(\hat\sigma-\hat P), \qquad
    \hat P=\tfrac12P_\epsilon\hat A+P_g\hat g, \\
    \partial_t\hat g &= \hat R + c_0(\hat\sigma-\hat P) - W^{-1}K_D(\hat g-\hat A), \\
    0 &= c_0W\hat\sigma + K_{m_0}\hat\sigma - c_0W\hat P,

with :math:`\hat A=2\hat\epsilon` and :math:`\hat g` the engine's state
deviations (:math:`A-1`, :math:`g-1`), the reaction :math:`\hat R` at each
point's radius (a node's is :math:`\sum\rho_e^2\Delta z_e/\sum\rho_e\Delta z_e`
times :math:`a^*`, which makes its reaction the half cells' sum) and the
advective term :math:`c_0(\hat\sigma-\hat P)=-\nabla\cdot\hat q` present only
with advection.  A held (``closed``) node has :math:`\hat A=\hat g=\hat\sigma=0`
and drops out; a ``flow`` node, with no imposed flux in the linear theory, is a
sealed one; a ``bag`` node's volume holds the bag's, its wall (the half cells'
with it) takes the bag's constants (:meth:`~stability.network.Bag.wall_values`) and
its reactions its wall's area.  The coefficients are
:func:`stability.network.edge.point_coefficients`, derived from the same
pointwise pieces the engine generates its terms from.

The generalised eigenproblem :math:`\mathcal A y=s\,\mathcal By`,
:math:`y=(\hat A,\hat g,\hat\sigma)` is sparse; :func:`discrete_modes` solves it
by shift-invert Arnoldi (ARPACK).  Its eigenvalues are those of the engine's
Jacobian at the uniform state, to round-off: the check of a network run
against theory at the run's own resolution.  :func:`graph_laplacian` is the
same assembly for the scalar Kirchhoff Laplacian of the metric graph.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..model import Model
from ..parameters import Parameters
from .edge import point_coefficients
from .graph import Network

__all__ = ["FVLayout", "FVPencil", "DiscreteModes", "fv_layout", "fv_pencil", "graph_laplacian",
           "discrete_modes"]  # fmt: skip


@dataclass(frozen=True)
class FVLayout:
    """Where the finite-volume points of a network are.

    Points are the interior points of every edge in edge order (edge ``e``'s
    at ``interior[e]``, positions ``z`` along it), then the graph nodes (node
    ``v`` at ``n_interior + v``): the engine's state order without its padding
    (``simulate.engine.network_grid.NetworkLayout``).
    """

    network: Network
    cells: tuple[int, ...]

    def __post_init__(self) -> None:
        if len(self.cells) != self.network.n_edges or min(self.cells) < 2:
            raise ValueError(
                f"cells: need at least 2 per edge for {self.network.n_edges} edges,"
                f" got {self.cells}"
            )

    @cached_property
    def offsets(self) -> np.ndarray:
        return np.concatenate([[0], np.cumsum(np.asarray(self.cells) - 1)])

    @property
    def n_interior(self) -> int:
        return int(self.offsets[-1])

    @property
    def size(self) -> int:
        return self.n_interior + self.network.n_nodes

    def interior(self, e: int) -> slice:
        return slice(int(self.offsets[e]), int(self.offsets[e + 1]))

    @cached_property
    def dz(self) -> np.ndarray:
        return np.asarray(self.network.lengths_m) / np.asarray(self.cells)

    @cached_property
    def point_edge(self) -> np.ndarray:
        """The edge of each interior point."""
        return np.repeat(np.arange(self.network.n_edges), np.asarray(self.cells) - 1)

    @cached_property
    def z(self) -> np.ndarray:
        """Each interior point's position along its edge [m]."""
        return (np.arange(self.n_interior) - self.offsets[self.point_edge] + 1) * self.dz[
            self.point_edge
        ]

    @cached_property
    def faces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(edge, left, right)`` of every face: its edge and its two points."""
        net, n_int = self.network, self.n_interior
        edge, left, right = [], [], []
        for e, ((u, v), n) in enumerate(zip(net.edges, self.cells, strict=True)):
            points = np.arange(self.offsets[e], self.offsets[e + 1])
            edge.append(np.full(n, e))
            left.append(np.concatenate([[n_int + u], points]))
            right.append(np.concatenate([points, [n_int + v]]))
        return tuple(np.concatenate(a) for a in (edge, left, right))  # type: ignore[return-value]

    def _half_cells(self, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per node, its half cells' volume and half their wall (relative radii ``rho``)."""
        vol, wall = np.zeros(self.network.n_nodes), np.zeros(self.network.n_nodes)
        for e, (u, v) in enumerate(self.network.edges):
            for w in (u, v):
                vol[w] += rho[e] ** 2 * self.dz[e] / 2
                wall[w] += rho[e] * self.dz[e] / 2
        return vol, wall

    def _nodes(self, a: float) -> tuple[np.ndarray, np.ndarray]:
        """Per node, its volume and half its wall per reference area pi a^2, a bag's
        included (a sphere's wall, :attr:`~stability.network.Bag.wall_area_m2`)."""
        vol, wall = self._half_cells(np.asarray(self.network.radii_m) / a)
        for i in self.network.nodes_of_kind("bag"):
            bag = self.network.bag(i)
            vol[i] += bag.volume_m3 / (np.pi * a**2)
            wall[i] += bag.wall_area_m2 / (2 * np.pi * a)
        return vol, wall

    def volumes(self, a: float) -> np.ndarray:
        """Each point's volume per reference area :math:`\\pi a^2` [m] (``a`` the
        parameter a*), a bag's in its node's."""
        rho = np.asarray(self.network.radii_m) / a
        return np.concatenate([rho[self.point_edge] ** 2 * self.dz[self.point_edge],
                               self._nodes(a)[0]])  # fmt: skip

    def point_radius(self, a: float) -> np.ndarray:
        """Each point's radius for its wall's reactions [m]: its edge's, or at a node
        its volume over half its wall (the engine's), so that the reactions per
        volume are its parts' sum."""
        vol, wall = self._nodes(a)
        return np.concatenate([np.asarray(self.network.radii_m)[self.point_edge], a * vol / wall])

    def stiffness(self, conductance: np.ndarray):
        """The sparse symmetric :math:`K` with face conductances ``conductance[e]``
        per unit length on edge ``e`` (``rho_e^2 kappa_e``)."""
        from scipy.sparse import coo_matrix

        edge, left, right = self.faces
        c = (conductance / self.dz)[edge]
        rows = np.concatenate([left, right, left, right])
        cols = np.concatenate([left, right, right, left])
        data = np.concatenate([c, c, -c, -c])
        return coo_matrix((data, (rows, cols)), shape=(self.size, self.size)).tocsr()

    @cached_property
    def free(self) -> np.ndarray:
        """The points that move: all but the held (``closed``) nodes."""
        keep = np.ones(self.size, dtype=bool)
        keep[self.n_interior + np.asarray(self.network.nodes_of_kind("closed"), int)] = False
        return np.flatnonzero(keep)

    def profile(self, values: np.ndarray, e: int) -> tuple[np.ndarray, np.ndarray]:
        """``(z, f)`` along edge ``e``, both end nodes included, of point values."""
        u, v = self.network.edges[e]
        n, L = self.cells[e], self.network.lengths_m[e]
        i = self.n_interior
        f = np.concatenate([values[..., i + u : i + u + 1], values[..., self.interior(e)],
                            values[..., i + v : i + v + 1]], axis=-1)  # fmt: skip
        return np.arange(n + 1) * L / n, f


def fv_layout(network: Network, cells) -> FVLayout:
    """The :class:`FVLayout` of ``network`` with ``cells[e]`` (>= 2) cells on edge ``e``."""
    return FVLayout(network, tuple(int(n) for n in cells))


def graph_laplacian(layout: FVLayout):
    """``(K, w)``: the finite-volume Kirchhoff Laplacian of the metric graph,
    :math:`-\\Delta\\phi\\approx W^{-1}K\\phi`, restricted to the free points
    (Dirichlet at ``closed`` nodes); ``K`` sparse symmetric, ``w`` the volumes."""
    ones = np.ones(layout.network.n_edges)
    K = layout.stiffness(ones)
    w = np.concatenate([layout.dz[layout.point_edge], layout._half_cells(ones)[0]])
    f = layout.free
    return K[f][:, f], w[f]


@dataclass(frozen=True)
class FVPencil:
    """The sparse pencil :math:`(\\mathcal A,\\mathcal B)` of the linearised scheme.

    Unknowns ``(A_hat, g_hat, sigma_hat)``, each on the free points
    (``layout.free``); ``sigma_hat`` in units of ``E``.
    """

    A: object
    B: object
    layout: FVLayout
    stress_unit: float

    @property
    def n(self) -> int:
        return len(self.layout.free)

    def jacobian(self) -> np.ndarray:
        """The dense Jacobian of ``(A_hat, g_hat)`` on the free points, the stress
        eliminated: the engine's Jacobian at the uniform state (small networks)."""
        n = self.n
        A = self.A.toarray()
        ss = A[2 * n :, 2 * n :]
        return A[: 2 * n, : 2 * n] - A[: 2 * n, 2 * n :] @ np.linalg.solve(ss, A[2 * n :, : 2 * n])

    def point_values(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A_hat, g_hat, sigma_hat [Pa])`` at every point (held nodes 0) of
        eigenvectors ``y`` (``(..., 3 n)``)."""
        n, size = self.n, self.layout.size
        out = []
        for i, unit in enumerate((1.0, 1.0, self.stress_unit)):
            full = np.zeros(y.shape[:-1] + (size,), complex)
            full[..., self.layout.free] = unit * y[..., i * n : (i + 1) * n]
            out.append(full)
        return tuple(out)  # type: ignore[return-value]


def fv_pencil(layout: FVLayout, params: Parameters, model: Model) -> FVPencil:
    """Assemble the :class:`FVPencil` of ``layout`` (see the module docstring); a
    bag's node takes its wall's constants, as in the engine."""
    from scipy.sparse import bmat, diags, identity

    net = layout.network
    pc = point_coefficients(model, params)
    rho = np.asarray(net.radii_m) / params.a
    n_all = layout.size
    P_A, P_g, c0 = (np.full(n_all, v) for v in (pc.P_eps / 2, pc.P_g, pc.c0))
    for i in net.nodes_of_kind("bag"):
        wall = point_coefficients(model, params, net.bag(i).wall_values(params))
        j = layout.n_interior + i
        P_A[j], P_g[j], c0[j] = wall.P_eps / 2, wall.P_g, wall.c0
    R_eps, R_g = pc.reaction(layout.point_radius(params.a))
    f = layout.free
    K_m = layout.stiffness(rho**2 * pc.mobility(np.asarray(net.radii_m)))[f][:, f]
    K_D = layout.stiffness(rho**2 * pc.D0)[f][:, f]
    w, R_A, R_g = layout.volumes(params.a)[f], R_eps[f] / 2, R_g[f]
    P_A, P_g, c0 = P_A[f], P_g[f], c0[f]
    n = len(f)
    E = params.E  # the stress in units of E: all blocks of similar size
    one = identity(n, format="csr")
    W_inv_K_D = diags(1 / w) @ K_D
    adv = c0 if pc.advects else np.zeros(n)
    # rows: dA/dt, dg/dt, the stress equation (scaled by 1/(c0 w), so its diagonal is ~1)
    A = bmat(
        [
            [diags(-c0 * P_A), diags(-c0 * P_g), diags(c0 * E)],
            [diags(R_A - adv * P_A) + W_inv_K_D, diags(R_g - adv * P_g) - W_inv_K_D,
             diags(adv * E)],
            [diags(P_A / E), diags(P_g / E), -one - diags(1 / (c0 * w)) @ K_m],
        ],
        format="csc",
    )  # fmt: skip
    B = bmat([[one, None, None], [None, one, None], [None, None, 0 * one]], format="csc")
    return FVPencil(A=A, B=B, layout=layout, stress_unit=E)


@dataclass(frozen=True)
class DiscreteModes:
    """Eigenpairs of a :class:`FVPencil`: ``s`` (complex, 1/s) and the point values
    (``(modes, layout.size)``) of ``A_hat = 2 eps_hat``, ``g_hat`` and
    ``sigma_hat`` [Pa], in :class:`FVLayout` order."""

    s: np.ndarray
    A_hat: np.ndarray
    g_hat: np.ndarray
    sigma_hat: np.ndarray
    layout: FVLayout

    @property
    def c_hat(self) -> np.ndarray:
        """The concentration :math:`\\hat c=\\hat g-\\hat A` at the points."""
        return self.g_hat - self.A_hat


def discrete_modes(
    layout: FVLayout,
    params: Parameters,
    model: Model,
    *,
    count: int,
    shift: complex,
) -> DiscreteModes:
    """The ``count`` eigenpairs of the linearised scheme nearest ``shift`` [1/s].

    Shift-invert Arnoldi on :math:`(\\mathcal A-\\sigma\\mathcal B)^{-1}\\mathcal B`
    (one sparse LU), or a dense solve of the Jacobian when ``count`` is close to
    the problem's size.  Infinite eigenvalues (the stress rows) map to 0 and are
    never returned.  The start vector is fixed, so the result is reproducible.
    """
    from scipy.sparse.linalg import LinearOperator, eigs, splu

    pencil = fv_pencil(layout, params, model)
    n = pencil.n
    if count >= 2 * n - 2:
        J = pencil.jacobian()
        s, V2 = np.linalg.eig(J)
        # the stress of each eigenvector, from its third block row
        A = pencil.A.toarray()
        sigma = -np.linalg.solve(A[2 * n :, 2 * n :], A[2 * n :, : 2 * n] @ V2)
        V = np.concatenate([V2, sigma], axis=0)
        order = np.argsort(np.abs(s - shift))[:count]
        s, V = s[order], V[:, order]
    else:
        lu = splu((pencil.A - shift * pencil.B).tocsc().astype(complex))
        B = pencil.B

        def op(y):
            return lu.solve(np.asarray(B @ y, dtype=complex))

        operator = LinearOperator((3 * n, 3 * n), matvec=op, dtype=complex)
        start = np.concatenate([np.ones(2 * n), np.zeros(n)]).astype(complex)
        theta, V = eigs(operator, k=count, v0=start, which="LM", ncv=min(3 * n, 2 * count + 20))
        s = shift + 1.0 / theta
    A_hat, g_hat, sigma_hat = pencil.point_values(V.T)
    return DiscreteModes(s=s, A_hat=A_hat, g_hat=g_hat, sigma_hat=sigma_hat, layout=layout)
