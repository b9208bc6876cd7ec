r"""Finite volumes on a network of tubes: the tube grid's interface on a graph.

Each edge :math:`e` (length :math:`L_e`, equilibrium radius :math:`a_e=\rho_e a^*`)
is cut into :math:`n_e` cells of :math:`\Delta z_e=L_e/n_e`: its :math:`n_e-1`
interior points are the tube's finite-volume nodes, its two ends are graph
nodes, shared by every edge that meets there.  A graph node is one control
volume made of the half cells of its edges (the tube's end nodes own half cells
too).  On an edge the fields are the tube's, normalised by the edge's own
radius (:math:`A=(a/a_e)^2`, :math:`g=\mathcal C/\mathcal C^*_e`, fluxes per
reference area :math:`\pi a_e^2`), so an edge's interior is exactly the tube's
scheme; at a node the stress :math:`\sigma` and the concentration
:math:`c/c^*` are single values and the strain is too (the junction
conditions, ``docs/networks.md``).

Per reference area :math:`\pi a^{*2}`, point :math:`p` has the volume
:math:`w_p=\rho_e^2\Delta z_e` (interior) or
:math:`w_v=\sum_{e\ni v}\rho_e^2\Delta z_e/2` (a node), a face :math:`f` of edge
:math:`e` the area :math:`\rho_e^2`.  Volume and chemical balance of every
control volume,

.. math::

    w_p\,\partial_tA_p = \sum_{f\ni p}\pm\rho_f^2 q_f + Q_p/\pi a^{*2}, \qquad
    w_p\,\partial_tg_p = w_pR_p + \sum_{f\ni p}\pm\rho_f^2 F_f,

telescope over the network: its volume and chemical (reactions aside) are
conserved to round-off.  With :math:`\partial_tA=c\,(\sigma-P)` the stress
solves the symmetric positive definite system

.. math::

    w_p c_p\sigma_p+\sum_{f\ni p}\kappa_f(\sigma_p-\sigma_{p'}) = w_pc_pP_p+Q_p/\pi a^{*2},
    \qquad \kappa_f=\rho_f^2 m_f/\Delta z_f,

which is tridiagonal on the interior points of each edge and couples the edges
only through the nodes.  :meth:`NetworkGrid.stress_flux` eliminates the
interior (one tridiagonal solve of all edges' interior points, three columns:
the right-hand side and each edge's coupling to its two nodes) and solves the
Schur complement on the node unknowns (dense, ``nodes x nodes``): O(cells)
plus O(nodes³).  A held (``closed``) node reads :math:`\sigma=P` and does not
move; a ``flow`` node receives the imposed flux.

No projection: a network is regularised by its resolution.  The
finite-volume operator's wavenumbers are :math:`\tilde k=2\sin(k\Delta z/2)/\Delta z
\le2/\Delta z`, so a grid with :math:`2/\Delta z_e` below the edge of the
stationary short-wave band has no mode in that band (the scene refuses finer
cells unless ``regularisation = "resolve"``).

Every array of the grid is a traced value, its sizes (padded to a few
buckets) and end kinds are static: a new network with the same padded sizes,
other lengths, radii, cells or wiring, runs the same compiled program, and
networks batch with :func:`jax.vmap`.  Padding points, faces, edges and nodes
are inert: no flux, zero tendency.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from jax.scipy.linalg import cho_factor, cho_solve

from simulate.engine.jaxconfig import jax, jnp
from simulate.padding import network_sizes
from stability.network import Network

__all__ = ["NetworkGrid", "NetworkLayout", "network_grid", "one_blas_thread", "padded_lengths"]


@dataclass(frozen=True)
class NetworkGrid:
    """Finite volumes on a graph (see the module docstring); arrays are per padded
    point, face, edge or node, and traced."""

    n_interior: int  # padded interior points (static)
    n_nodes: int  # padded graph nodes
    n_edges: int  # padded edges
    n_flow: int  # nodes with an imposed flux
    held: bool  # whether any node is held (closed)
    bags: bool  # whether any node is a bag
    rho: jax.Array  # (E,) a_e / a
    cells: jax.Array  # (E,) n_e (float)
    edge_mask: jax.Array  # (E,) 1 for a real edge
    first_face: jax.Array  # (E,) its face at its start node
    last_face: jax.Array  # (E,) its face at its end node
    first_point: jax.Array  # (E,) its first interior point
    last_point: jax.Array  # (E,) its last interior point
    start_node: jax.Array  # (E,) node index (0 .. n_nodes - 1)
    end_node: jax.Array  # (E,)
    face_edge: jax.Array  # (F,) the edge of each face
    face_left: jax.Array  # (F,) point index at its z-start
    face_right: jax.Array  # (F,) point index at its z-end
    face_mask: jax.Array  # (F,) 1 for a real face
    point_edge: jax.Array  # (I,) the edge of each interior point
    before: jax.Array  # (I,) the face before each interior point
    after: jax.Array  # (I,) the face after it
    joined: jax.Array  # (I,) 1 where interior point p + 1 is on p's edge
    is_first: jax.Array  # (I,) 1 at an edge's first interior point
    is_last: jax.Array  # (I,) 1 at an edge's last interior point
    point_mask: jax.Array  # (I + V,) 1 for a real point
    node_held: jax.Array  # (V,) 1 for a held node
    node_rho: jax.Array  # (V,) a node's effective radius / a (see radius)
    node_extra: jax.Array  # (V,) a bag's volume per reference area pi a*^2 [m]
    bag: jax.Array  # (V,) 1 at a bag
    bag_stiffness: jax.Array  # (V,) its wall's stiffness [Pa] (0 elsewhere)
    bag_viscosity: jax.Array  # (V,) its wall's viscosity [Pa s] (1 elsewhere)
    bag_active: jax.Array  # (V,) 1 at an active bag
    flow_nodes: jax.Array  # (n_flow,) node indices
    k_cut: float = math.inf
    boundary: str = "network"

    # -- sizes and host-side facts --------------------------------------------
    @property
    def size(self) -> int:
        return self.n_interior + self.n_nodes

    @property
    def n_faces(self) -> int:
        return self.n_interior + self.n_edges

    periodic = False

    @property
    def has_inflow(self) -> bool:
        return self.n_flow > 0

    # -- geometry ---------------------------------------------------------------
    def _dz(self, L):
        return L / self.cells  # (E,)

    def _dz_faces(self, L):
        return self._dz(L)[self.face_edge]

    def _node_sums(self, values_at_ends):
        """Per node, the sum over its edge ends of ``values_at_ends`` ``(2, E)``
        (row 0 at each edge's start node, row 1 at its end node)."""
        out = jnp.zeros(self.n_nodes, values_at_ends.dtype)
        out = out.at[self.start_node].add(values_at_ends[0] * self.edge_mask)
        return out.at[self.end_node].add(values_at_ends[1] * self.edge_mask)

    def volumes(self, L):
        """``w``: each point's volume per reference area pi a*^2 [m], 1 at padding."""
        dz = self._dz(L)
        half = self.rho**2 * dz / 2
        w_nodes = self._node_sums(jnp.stack([half, half]))
        w_int = (self.rho**2 * dz)[self.point_edge]
        w = jnp.concatenate([w_int, w_nodes + self.node_extra])
        return jnp.where(self.point_mask > 0, w, 1.0)

    def parameters(self, where: str, params):
        r"""The parameters at the ``"points"`` or the ``"faces"``: each edge's radius
        (a node's is its half cells' volume over half their wall area,
        :math:`\sum\rho_e^2\Delta z_e/\sum\rho_e\Delta z_e` times ``a``, a bag's
        included, so that the wall's reactions per volume are those of its parts),
        and at a bag its wall's stiffness, viscosity and, if passive, no active
        stress."""
        if where == "faces":
            return params._replace(a=params.a * self.rho[self.face_edge])
        rho = jnp.concatenate([self.rho[self.point_edge], self.node_rho])
        out = params._replace(a=params.a * rho)
        if not self.bags:
            return out
        ones = jnp.ones(self.n_interior)

        def at_bags(value, bag_value):
            return jnp.concatenate([value * ones, jnp.where(self.bag > 0, bag_value, value)])

        passive = self.bag * (1.0 - self.bag_active)
        return out._replace(
            E=at_bags(params.E, self.bag_stiffness),
            eta=at_bags(params.eta, self.bag_viscosity),
            sigma0=params.sigma0 * jnp.concatenate([ones, 1.0 - passive]),
        )

    # -- fields on faces --------------------------------------------------------
    def to_faces(self, f):
        return 0.5 * (f[self.face_left] + f[self.face_right])

    def face_mean(self, fn, f):
        """The mean of ``fn`` (per-face parameters) at each face's two points."""
        return 0.5 * (fn(f[self.face_left]) + fn(f[self.face_right]))

    def grad(self, f, L):
        return (f[self.face_right] - f[self.face_left]) / self._dz_faces(L)

    # -- the stress ---------------------------------------------------------------
    def stress_flux(self, c, m_faces, P, L, q_left=None):
        """The stress at the points, the volume flux ``q = -m ds/dz`` on the faces
        (per reference area of each face's edge), 0."""
        sigma = self._solve(c, m_faces, c * P, L, q_left)
        return sigma, -m_faces * self.grad(sigma, L), jnp.asarray(0)

    def solve_stress(self, c, m, rhs, L, q_left=None):
        """``(s, 0)`` for point mobilities ``m`` and the right-hand side ``rhs`` of
        ``c s - div(m grad s) = rhs`` (the tube grids' test interface)."""
        return self._solve(c, self.to_faces(m), rhs, L, q_left), jnp.asarray(0)

    def _solve(self, c, m_faces, rhs, L, q_left=None):
        nI = self.n_interior
        dz = self._dz_faces(L)
        kappa = self.face_mask * self.rho[self.face_edge] ** 2 * m_faces / dz
        w = self.volumes(L)
        b = w * rhs
        if q_left is not None:
            b = b.at[nI + self.flow_nodes].add(q_left)
        wc = w * c
        kb, ka = kappa[self.before], kappa[self.after]
        diag = wc[:nI] + kb + ka
        upper = -ka * self.joined
        lower = -kb * jnp.concatenate([jnp.zeros(1), self.joined[:-1]])
        cols = jnp.stack([b[:nI], -kb * self.is_first, -ka * self.is_last], axis=-1)
        lower = lower.at[0].set(0.0)
        upper = upper.at[-1].set(0.0)
        x, ys, ye = jax.lax.linalg.tridiagonal_solve(lower, diag, upper, cols).T
        # the Schur complement on the nodes: each edge's interior, eliminated, couples
        # its two nodes through its end points' responses
        k0 = kappa[self.first_face] * self.edge_mask
        k1 = kappa[self.last_face] * self.edge_mask
        f0, f1 = self.first_point, self.last_point
        u, v = self.start_node, self.end_node
        S = jnp.diag(wc[nI:] + self._node_sums(jnp.stack([k0, k1])))
        S = S.at[u, u].add(k0 * ys[f0]).at[u, v].add(k0 * ye[f0])
        S = S.at[v, u].add(k1 * ys[f1]).at[v, v].add(k1 * ye[f1])
        r = b[nI:] + self._node_sums(jnp.stack([k0 * x[f0], k1 * x[f1]]))
        if self.held:
            # a held node reads c s = rhs: known, so eliminated symmetrically (its
            # column moves to the right-hand side), which keeps S for Cholesky
            held = self.node_held > 0
            known = jnp.where(held, rhs[nI:] / c[nI:], 0.0)
            r = jnp.where(held, known, r - S @ known)
            either = held[:, None] | held[None, :]
            S = jnp.where(either, 0.0, S) + jnp.diag(held.astype(S.dtype))
        # S is symmetric positive definite (the Schur complement of such a system):
        # Cholesky, half the work of LU (LAPACK potrf: 0.2-3 ms at 32-192 nodes)
        s_nodes = cho_solve(cho_factor(S, lower=True), r)
        e = self.point_edge
        s_int = x - ys * s_nodes[u[e]] - ye * s_nodes[v[e]]
        return jnp.concatenate([s_int, s_nodes])

    # -- tendencies ---------------------------------------------------------------
    def _div(self, F, L, inflow=None):
        """The outflow of face fluxes ``F`` per volume, minus ``inflow`` at the flow
        nodes: ``-div F`` at every point."""
        flux = F * self.rho[self.face_edge] ** 2 * self.face_mask
        out_int = flux[self.after] - flux[self.before]
        # an edge's first face carries flux out of its start node, its last into its end
        out_nodes = self._node_sums(jnp.stack([flux[self.first_face], -flux[self.last_face]]))
        if inflow is not None:
            out_nodes = out_nodes.at[self.flow_nodes].add(-inflow)
        return -jnp.concatenate([out_int, out_nodes]) / self.volumes(L)

    def tendencies(self, q, R, F, L, q_left=None, chem_left=None):
        """``[-div q, R - div F]``, the held nodes and the padding kept still."""
        dA = self._div(q, L, q_left)
        dg = R if F is None else R + self._div(F, L, chem_left)
        return self.hold_ends(jnp.stack([dA, dg]))

    def hold_ends(self, dy):
        """Zero the tendencies of held nodes and of the padding."""
        keep = self.point_mask
        if self.held:
            keep = keep * jnp.concatenate([jnp.ones(self.n_interior), 1.0 - self.node_held])
        return dy * keep

    def project(self, f, L):
        """The identity: a network is regularised by its resolution."""
        return f

    def at_inflow(self, f):
        """``f`` at the flow nodes."""
        return f[self.n_interior + self.flow_nodes]

    def point_flux(self, q, q_left=None):
        """The face fluxes at the points: the mean of an interior point's two faces;
        the imposed inflow at a flow node (per reference area pi a*^2), else 0."""
        inner = 0.5 * (q[self.before] + q[self.after])
        nodes = jnp.zeros(self.n_nodes)
        if q_left is not None:
            nodes = nodes.at[self.flow_nodes].add(q_left)
        return jnp.concatenate([inner, nodes])


NetworkGrid = jax.tree_util.register_dataclass(
    NetworkGrid,
    data_fields=[
        f.name
        for f in dataclasses.fields(NetworkGrid)
        if f.name not in ("n_interior", "n_nodes", "n_edges", "n_flow", "held", "bags", "boundary")
    ],
    meta_fields=["n_interior", "n_nodes", "n_edges", "n_flow", "held", "bags", "boundary"],
)


@dataclass(frozen=True)
class NetworkLayout:
    """Where a network's cells live in the engine's state, on the host (numpy).

    The state's points are the interior points of every edge, in edge order (edge
    ``e``'s are ``interior[e]``), then padding, then the graph nodes (node ``v``
    at ``node_offset + v``), then padding.
    """

    network: Network
    cells: tuple[int, ...]
    interior: tuple[slice, ...]
    n_interior: int  # real interior points
    node_offset: int  # the padded interior size
    size: int  # the padded state size

    @property
    def edge(self) -> np.ndarray:
        """The edge of each interior point (cell), in state order."""
        return np.repeat(np.arange(len(self.cells)), np.asarray(self.cells) - 1)

    @property
    def z(self) -> np.ndarray:
        """Each interior point's position along its edge [m]."""
        out = [
            np.arange(1, n) * L / n for n, L in zip(self.cells, self.network.lengths_m, strict=True)
        ]
        return np.concatenate(out)

    @property
    def nodes(self) -> slice:
        return slice(self.node_offset, self.node_offset + self.network.n_nodes)

    def where(self, j: int) -> str:
        """Where state point ``j`` is, for messages: ``at node c`` or ``on edge c-x at
        z = ... m``."""
        if j >= self.node_offset:
            return f"at node {self.network.nodes[j - self.node_offset]}"
        e = int(self.edge[j])
        return f"on edge {self.network.edge_name(e)} at z = {self.z[j]:.4g} m"

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(cells, nodes)`` of states ``y`` (``(..., size)``): the real interior
        points and the graph nodes."""
        return y[..., : self.n_interior], y[..., self.nodes]

    def join(self, cells: np.ndarray, nodes: np.ndarray, fill: float = 0.0) -> np.ndarray:
        """States ``(..., size)`` from interior and node values, the padding at
        ``fill`` (1 for absolute states, the uniform state; 0 for deviations)."""
        shape = np.broadcast_shapes(cells.shape[:-1], nodes.shape[:-1])
        out = np.full(shape + (self.size,), float(fill))
        out[..., : self.n_interior] = cells
        out[..., self.nodes] = nodes
        return out

    def edge_profile(self, cells: np.ndarray, nodes: np.ndarray, e: int):
        """``(z, f)`` along edge ``e`` from its start node to its end node, both
        included: the field's values on that tube."""
        u, v = self.network.edges[e]
        n, L = self.cells[e], self.network.lengths_m[e]
        f = np.concatenate(
            [nodes[..., u : u + 1], cells[..., self.interior[e]], nodes[..., v : v + 1]], axis=-1
        )
        return np.arange(n + 1) * L / n, f


def network_grid(
    network: Network, cells, *, a: float, k_cut: float = math.inf
) -> tuple[NetworkGrid, NetworkLayout]:
    """The :class:`NetworkGrid` of ``network`` with ``cells[e]`` cells on edge ``e``
    (at least 2), and its :class:`NetworkLayout`.

    ``a`` is the parameter a* (the radii's unit).  Sizes are padded by :func:`bucket`.
    """
    cells = tuple(int(n) for n in cells)
    E, V = network.n_edges, network.n_nodes
    if len(cells) != E or min(cells) < 2:
        raise ValueError(f"cells: need at least 2 per edge for {E} edges, got {cells}")
    n_int = sum(cells) - E
    I_pad, V_pad, E_pad, _, _ = network_sizes(network, cells)
    F_pad = I_pad + E_pad
    off = np.concatenate([[0], np.cumsum(np.asarray(cells) - 1)])
    off_f = np.concatenate([[0], np.cumsum(cells)])
    node = I_pad + np.arange(V_pad)  # state index of each node

    face_edge = np.zeros(F_pad, int)
    face_left = np.zeros(F_pad, int)
    face_right = np.zeros(F_pad, int)
    face_mask = np.zeros(F_pad)
    dummy_face = F_pad - 1
    point_edge = np.zeros(I_pad, int)
    before = np.full(I_pad, dummy_face)
    after = np.full(I_pad, dummy_face)
    joined, is_first, is_last = np.zeros(I_pad), np.zeros(I_pad), np.zeros(I_pad)
    per_edge = {k: np.zeros(E_pad, int) for k in ("ff", "lf", "fp", "lp", "u", "v")}
    per_edge["ff"][:] = per_edge["lf"][:] = dummy_face
    for e, ((u, v), n) in enumerate(zip(network.edges, cells, strict=True)):
        faces = off_f[e] + np.arange(n)
        points = off[e] + np.arange(n - 1)
        face_edge[faces] = e
        face_mask[faces] = 1.0
        face_left[faces] = np.concatenate([[node[u]], points])
        face_right[faces] = np.concatenate([points, [node[v]]])
        point_edge[points] = e
        before[points], after[points] = faces[:-1], faces[1:]
        joined[points[:-1]] = 1.0
        is_first[points[0]], is_last[points[-1]] = 1.0, 1.0
        ends = (faces[0], faces[-1], points[0], points[-1], u, v)
        for key, value in zip(("ff", "lf", "fp", "lp", "u", "v"), ends, strict=True):
            per_edge[key][e] = value

    rho = np.ones(E_pad)
    rho[:E] = np.asarray(network.radii_m) / a
    n_cells = np.ones(E_pad)
    n_cells[:E] = cells
    dz = np.asarray(network.lengths_m) / np.asarray(cells)
    vol, wall = np.zeros(V_pad), np.zeros(V_pad)
    for e, (u, v) in enumerate(network.edges):
        for w in (u, v):
            vol[w] += rho[e] ** 2 * dz[e] / 2
            wall[w] += rho[e] * dz[e] / 2
    point_mask = np.zeros(I_pad + V_pad)
    point_mask[:n_int] = 1.0
    point_mask[I_pad : I_pad + V] = 1.0
    node_held = np.zeros(V_pad)
    node_held[list(network.nodes_of_kind("closed"))] = 1.0
    extra, bag, stiffness = np.zeros(V_pad), np.zeros(V_pad), np.zeros(V_pad)
    viscosity, active = np.ones(V_pad), np.zeros(V_pad)
    for i in network.nodes_of_kind("bag"):
        b = network.bag(i)
        extra[i] = b.volume_m3 / (math.pi * a**2)
        # its wall per 2 pi a*, as the half cells' walls are counted
        vol[i] += extra[i]
        wall[i] += b.wall_area_m2 / (2 * math.pi * a)
        bag[i], stiffness[i], viscosity[i] = 1.0, b.stiffness_Pa, b.viscosity_Pa_s
        active[i] = float(b.active)
    node_rho = np.where(wall > 0, vol / np.where(wall > 0, wall, 1.0), 1.0)
    flow = np.asarray(network.nodes_of_kind("flow"), dtype=int)
    edge_mask = np.zeros(E_pad)
    edge_mask[:E] = 1.0

    def j(x):
        return jnp.asarray(x)

    grid = NetworkGrid(
        n_interior=I_pad,
        n_nodes=V_pad,
        n_edges=E_pad,
        n_flow=len(flow),
        held=bool(node_held.any()),
        bags=bool(bag.any()),
        rho=j(rho),
        cells=j(n_cells),
        edge_mask=j(edge_mask),
        first_face=j(per_edge["ff"]),
        last_face=j(per_edge["lf"]),
        first_point=j(per_edge["fp"]),
        last_point=j(per_edge["lp"]),
        start_node=j(per_edge["u"]),
        end_node=j(per_edge["v"]),
        face_edge=j(face_edge),
        face_left=j(face_left),
        face_right=j(face_right),
        face_mask=j(face_mask),
        point_edge=j(point_edge),
        before=j(before),
        after=j(after),
        joined=j(joined),
        is_first=j(is_first),
        is_last=j(is_last),
        point_mask=j(point_mask),
        node_held=j(node_held),
        node_rho=j(node_rho),
        node_extra=j(extra),
        bag=j(bag),
        bag_stiffness=j(stiffness),
        bag_viscosity=j(viscosity),
        bag_active=j(active),
        flow_nodes=j(flow),
        k_cut=k_cut,
    )
    layout = NetworkLayout(
        network=network,
        cells=cells,
        interior=tuple(slice(off[e], off[e + 1]) for e in range(E)),
        n_interior=n_int,
        node_offset=I_pad,
        size=I_pad + V_pad,
    )
    return grid, layout


def one_blas_thread(grid):
    """A context in which a network's dense node solve runs on one BLAS thread.

    XLA calls LAPACK (``potrf``) from the BLAS that scipy loaded, whose threads
    spin against each other and against the other engine processes on a small
    solve: a 192-node solve took 22-130 ms with OpenBLAS's threads on this
    2-core machine under load, 3 ms with one (2026-12-22).  Tubes call no
    threaded BLAS: for them this is a no-op."""
    import contextlib

    if not isinstance(grid, NetworkGrid):
        return contextlib.nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1, user_api="blas")


def padded_lengths(network: Network, n_edges: int) -> np.ndarray:
    """The edge lengths padded to ``n_edges`` (1 m at padding: finite cells)."""
    out = np.ones(n_edges)
    out[: network.n_edges] = network.lengths_m
    return out
