r"""What a network run shows: the size of its contraction pattern on the graph.

The tube's wave size (:mod:`simulate.runs.analysis`, the paper's definition) is
the inverse of the dominant spatial frequency of the power spectral density of
the radius, averaged over the last ten periods.  A network has no Fourier
basis, but a power spectrum needs only distances: with
:math:`R_{pq}=\langle\tilde\epsilon_p(t)\tilde\epsilon_q(t)\rangle_t` the time-averaged
product of the mean-free strain at two points and :math:`d_{pq}` their
shortest-path distance along the edges,

.. math::

    P(k)=\sum_{p,q}\ell_p\ell_q\,R_{pq}\cos(k\,d_{pq}),\qquad k_m=\pi m/d_{max},

with :math:`\ell_p` each point's length of tube and :math:`d_{max}` the largest
distance between two points of the network.  The **wave size** is
:math:`2\pi/k_{m^*}=2d_{max}/m^*` at the largest :math:`P(k_m)`: wave sizes are
resolved in steps of the network's size, as a periodic tube's are in steps of
its length (``L/m``).  On a periodic tube of length :math:`L`,
:math:`d_{max}=L/2` and :math:`\cos(k_md_{pq})=\cos(k_m(z_p-z_q))`, so
:math:`P(k_m)=\langle|\sum_p\ell_p\tilde\epsilon_pe^{ik_mz_p}|^2\rangle_t` is exactly
the tube's periodogram and the wave size is the tube's, ``L/m``
(``tests/simulate/network/test_network_analysis.py`` checks it on rings of one
to five edges, and on simulated rings against the tube's reading of the same
frames).  On a sealed path of length :math:`L` the :math:`k_m` are its cosine
modes :math:`\pi m/L`, so a half-cosine reads :math:`2L`, its wavelength (the
tube's zero-padded periodogram reads 1.6 ``L``).  Pairs are binned by distance
(:data:`BINS` bins, each at its pairs' mean distance) and a network of many
cells is thinned to at most :data:`MAX_POINTS` evenly spaced cells (and every
node); a wave shorter than two points of the coarsest edge (thinned) or two
bins is not read, so that it cannot alias onto a long one.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "point_positions",
    "point_volumes",
    "graph_distances",
    "distance_spectrum",
    "network_wave_size",
    "network_flows",
    "spreading_rate",
    "taylor_enhancement",
    "tracer_spreading",
    "tube_frames",
]


def point_positions(network, cells) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(edge, z, length)`` of every point of a run's fields, cells (in edge order)
    then nodes: the edge a cell lies on and its distance from the edge's start
    node [m] (a node: the index ``-1 - v`` and 0), and each point's length of tube
    (a cell's dz, a node's half cells)."""
    edges, zs, ells = [], [], []
    for e, (n, L) in enumerate(zip(cells, network.lengths_m, strict=True)):
        edges.append(np.full(n - 1, e))
        zs.append(np.arange(1, n) * L / n)
        ells.append(np.full(n - 1, L / n))
    node_len = np.zeros(network.n_nodes)
    for e, (u, v) in enumerate(network.edges):
        dz = network.lengths_m[e] / cells[e]
        node_len[u] += dz / 2
        node_len[v] += dz / 2
    edge = np.concatenate([*edges, -1 - np.arange(network.n_nodes)])
    z = np.concatenate([*zs, np.zeros(network.n_nodes)])
    return edge, z, np.concatenate([*ells, node_len])


def point_volumes(network, cells, a: float) -> tuple[np.ndarray, np.ndarray]:
    """``(cells, nodes)``: each point's volume per reference area pi a^2 [m] (an
    interior point its cell, a node its half cells and its bag), the weights of
    the network's volume and amounts."""
    rho2 = (np.asarray(network.radii_m) / a) ** 2
    dz = np.asarray(network.lengths_m) / np.asarray(cells)
    edge = np.repeat(np.arange(network.n_edges), np.asarray(cells) - 1)
    nodes = np.zeros(network.n_nodes)
    for e, (u, v) in enumerate(network.edges):
        nodes[u] += rho2[e] * dz[e] / 2
        nodes[v] += rho2[e] * dz[e] / 2
    for i in network.nodes_of_kind("bag"):
        nodes[i] += network.bag(i).volume_m3 / (math.pi * a**2)
    return (rho2 * dz)[edge], nodes


def graph_distances(network, edge: np.ndarray, z: np.ndarray, sources=None) -> np.ndarray:
    """Shortest-path distances along the edges [m] between the points ``(edge, z)``
    of :func:`point_positions`: a matrix, a row per point of ``sources`` (indices;
    default every point) and a column per point."""
    from scipy.sparse.csgraph import shortest_path

    V = network.n_nodes
    u = np.array([a for a, _ in network.edges])
    v = np.array([b for _, b in network.edges])
    L = np.asarray(network.lengths_m)
    # the shortest of parallel edges (a dense matrix: 0 is no edge, every length > 0)
    dense = np.full((V, V), np.inf)
    np.minimum.at(dense, (u, v), L)
    np.minimum.at(dense, (v, u), L)
    np.fill_diagonal(dense, np.inf)  # a self-loop shortens no path
    D = shortest_path(np.where(np.isfinite(dense), dense, 0.0), method="D", directed=False)
    node = edge < 0
    e = np.where(node, 0, edge)
    # each point's distance to the two ends of its edge (a node: 0 to itself)
    start = np.where(node, -1 - edge, u[e])
    end = np.where(node, -1 - edge, v[e])
    to_start = np.where(node, 0.0, z)
    to_end = np.where(node, 0.0, L[e] - z)
    rows = np.arange(len(edge)) if sources is None else np.atleast_1d(sources)
    s_start, s_end = start[rows][:, None], end[rows][:, None]
    s_to_start, s_to_end = to_start[rows][:, None], to_end[rows][:, None]
    via = np.minimum.reduce(
        [
            s_to_start + D[s_start, start[None, :]] + to_start[None, :],
            s_to_start + D[s_start, end[None, :]] + to_end[None, :],
            s_to_end + D[s_end, start[None, :]] + to_start[None, :],
            s_to_end + D[s_end, end[None, :]] + to_end[None, :],
        ]
    )
    same = (~node[rows][:, None]) & (~node[None, :]) & (edge[rows][:, None] == edge[None, :])
    along = np.abs(z[rows][:, None] - z[None, :])
    return np.where(same, np.minimum(via, along), via)


#: Distance bins of the pair sums (each at its pairs' mean distance).
BINS = 256
#: Points kept: every k-th cell so that at most this many remain with the nodes
#: (the pair matrices are this size squared; 2000 points: 32 MB each).
MAX_POINTS = 2000


def distance_spectrum(
    eps: np.ndarray, weights: np.ndarray, D: np.ndarray, k: np.ndarray, *, bins: int = BINS
) -> np.ndarray:
    """:math:`P(k)` of the module docstring for frames ``eps`` ``(n_t, points)``,
    the points' lengths ``weights`` and distance matrix ``D``, at wavenumbers ``k``."""
    x = eps - (eps @ weights / weights.sum())[:, None]  # mean-free at every time
    R = (x.T @ x) / len(x) * np.outer(weights, weights)
    edges = np.linspace(0.0, float(D.max()) * (1 + 1e-12), bins + 1)
    which = np.clip(np.digitize(D, edges) - 1, 0, bins - 1).ravel()
    total = np.bincount(which, R.ravel(), bins)
    pairs = np.bincount(which, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        at = np.bincount(which, D.ravel(), bins) / pairs
    at = np.where(pairs > 0, at, 0.0)
    return np.cos(np.outer(k, at)) @ total


def network_wave_size(network, cells, eps_cells, eps_nodes, t=None) -> dict:
    """The size of the pattern of network frames (the window's) on the graph.

    Parameters
    ----------
    network, cells
        The run's :class:`~stability.network.Network` and cells per edge.
    eps_cells, eps_nodes
        The strain at the cells ``(n_t, cells)`` (edge order) and the nodes.
    t
        Unused (the frames' times); kept for symmetry with the tube's analysis.

    Returns
    -------
    dict
        ``wave_size_m`` (None for a uniform state), ``largest_distance_m``, and
        the spectrum ``k_per_m``, ``power``.
    """
    edge, z, ell = point_positions(network, cells)
    eps = np.concatenate([eps_cells, eps_nodes], axis=1)
    n_cells = eps_cells.shape[1]
    keep = np.arange(len(edge))
    ell = ell.copy()
    step = 1
    if len(keep) > MAX_POINTS:  # thin the cells evenly, keep every node
        step = math.ceil(n_cells / (MAX_POINTS - network.n_nodes))
        keep = np.r_[np.arange(0, n_cells, step), np.arange(n_cells, len(edge))]
        ell[:n_cells] *= step  # each kept cell stands for ``step``
    D = graph_distances(network, edge[keep], z[keep])
    d_max = float(D.max())
    # the shortest wave read is two points apart on the coarsest edge and two distance
    # bins long: a shorter one would alias onto a long k (a mesh of 11 lambda_lin,
    # thinned, read a wave of 1.1 lambda_lin as 0.042)
    spacing = step * float(np.max(np.asarray(network.lengths_m) / np.asarray(cells)))
    resolution = max(spacing, 2 * d_max / BINS)
    m = np.arange(1, max(2, int(d_max / resolution) + 1))
    k = math.pi * m / d_max
    power = distance_spectrum(eps[:, keep], ell[keep], D, k)
    out = {"largest_distance_m": d_max, "k_per_m": k.tolist(), "power": power.tolist()}
    if not np.any(power > 0):  # a uniform state
        return out | {"wave_size_m": None}
    return out | {"wave_size_m": 2 * d_max / int(m[np.argmax(power)])}


def tracer_spreading(network, cells, a: float, start_node, tracer_cells, tracer_nodes,
                     eps_cells, eps_nodes, t, *, since: float | None = None) -> dict:  # fmt: skip
    r"""How a tracer spreads over a network from its start node.

    The tracer's amount at each point, :math:`m_p=w_p(1+\epsilon_p)^2\theta_p` (its
    volume :func:`point_volumes`), and its distance :math:`d_p` along the network
    from ``start_node`` give the mean square distance
    :math:`\sigma^2(t)=\sum_pm_pd_p^2/\sum_pm_p`.  It grows as :math:`2D_{eff}t` while
    the tracer is far from the network's ends, then saturates at the value of an
    even spread, :math:`\sigma^2_\infty=\sum_pw_pd_p^2/\sum_pw_p`.  ``D_eff`` is
    the slope over the times where :math:`\sigma^2` has grown by less than half of
    :math:`\sigma^2_\infty-\sigma^2(0)` (a least-squares line through them),
    ``t_half_s`` the first time it has grown by half.  With ``since`` [s], the
    line is fitted only through the frames at and after that time (still those
    grown by less than half): the spreading of a developed flow, where the first
    frames hold the tracer's start in a tube at rest.

    Returns
    -------
    dict
        ``D_eff_m2_per_s`` (None if the tracer spread too little to fit),
        ``t_half_s`` (None if never reached), ``sigma2_m2`` per frame and
        ``sigma2_even_m2``.
    """
    edge, z, _ = point_positions(network, cells)
    n_cells = len(edge) - network.n_nodes
    source = n_cells + list(map(str, network.nodes)).index(str(start_node))
    d = graph_distances(network, edge, z, sources=source)[0]
    w_c, w_n = point_volumes(network, cells, a)
    w = np.concatenate([w_c, w_n])
    theta = np.concatenate([tracer_cells, tracer_nodes], axis=1)
    A = (1 + np.concatenate([eps_cells, eps_nodes], axis=1)) ** 2
    m = w * A * theta
    sigma2 = (m @ d**2) / m.sum(axis=1)
    even = float(w @ d**2 / w.sum())
    half = np.flatnonzero((sigma2 - sigma2[0]) / (even - sigma2[0]) >= 0.5)
    return {"sigma2_m2": sigma2.tolist(), "sigma2_even_m2": even,
            "t_half_s": float(t[half[0]]) if half.size else None,
            "D_eff_m2_per_s": spreading_rate(t, sigma2, even, since=since)}  # fmt: skip


def spreading_rate(t, sigma2, even: float, *, since: float | None = None) -> float | None:
    r"""Half the least-squares slope of :math:`\sigma^2(t)` [m^2/s] through the frames
    at and after ``since`` (default the first) that have grown by less than half of
    ``even`` :math:`-\sigma^2(0)` (:func:`tracer_spreading`); None for fewer than three."""
    t, sigma2 = np.asarray(t), np.asarray(sigma2)
    early = (sigma2 - sigma2[0]) / (even - sigma2[0]) < 0.5
    fit = np.flatnonzero(early & (t >= (t[0] if since is None else since)))
    if fit.size < 3:
        return None
    return float(np.polyfit(t[fit] - t[fit[0]], sigma2[fit], 1)[0] / 2)


def network_flows(network, cells, Q_cells) -> tuple[float, float]:
    r"""``(net, oscillating)`` volume flux [m^3/s] of a network run's frames: the
    length-weighted means over the cells of :math:`|\langle Q\rangle_t|` (a flow
    that circulates around a cycle or passes through; its sign is dropped, as an
    edge's orientation is arbitrary) and of :math:`\sqrt2\,\mathrm{std}_tQ`
    (the tube's :func:`~simulate.runs.analysis.flow_stats` per cell)."""
    edge = np.repeat(np.arange(network.n_edges), np.asarray(cells) - 1)
    dz = (np.asarray(network.lengths_m) / np.asarray(cells))[edge]
    Q = np.asarray(Q_cells)
    net = np.abs(Q.mean(axis=0))
    osc = np.sqrt(2) * Q.std(axis=0)
    return float(dz @ net / dz.sum()), float(dz @ osc / dz.sum())


def taylor_enhancement(network, cells, D: float, eps_cells, Q_cells) -> float:
    r"""The flow's Taylor dispersivity over the molecular one, averaged over a run's
    cells and frames.

    A solute of diffusivity :math:`D` in a tube of radius :math:`a` carrying the
    mean flow :math:`\bar u=Q/\pi a^2` spreads along it with
    :math:`D+a^2\bar u^2/48D` (the model's dispersion, :mod:`stability.tracer`);
    this returns the volume-weighted time mean of
    :math:`a^2\bar u^2/48D^2=Q^2/(48\pi^2a^2D^2)` over the cells, with
    :math:`a=a_e(1+\epsilon)`: how much faster than diffusion the flow alone
    spreads it, wherever it is, without a tracer's start or the network's ends.

    Parameters
    ----------
    network, cells
        The run's :class:`~stability.network.Network` and cells per edge.
    D
        The solute's diffusivity [m^2/s].
    eps_cells, Q_cells
        The strain and the volume flux [m^3/s] at the cells ``(n_t, cells)``.
    """
    edge = np.repeat(np.arange(network.n_edges), np.asarray(cells) - 1)
    a = np.asarray(network.radii_m)[edge] * (1 + np.asarray(eps_cells))
    dz = (np.asarray(network.lengths_m) / np.asarray(cells))[edge]
    volume = a**2 * dz
    enhancement = np.asarray(Q_cells) ** 2 / (48 * math.pi**2 * a**2 * D**2)
    return float(np.sum(volume * enhancement) / np.sum(volume))


def tube_frames(network, cells, eps_cells, eps_nodes, *, start=None) -> tuple[np.ndarray, bool]:
    """The frames of a network that is one tube, a cycle or a path, as a tube's.

    A cycle (every node of degree 2, a one-edge ring included) is a periodic
    tube: its points in order around it from ``start``, each node before the
    cells of the edge leaving it; a path is a tube from its end ``start`` to its
    other end, both nodes included.  The tube's analysis
    (:mod:`simulate.runs.analysis`: the wave size, the Fig 3 classes) then reads
    the network's run as the tube's.

    Parameters
    ----------
    network, cells
        The run's :class:`~stability.network.Network` and cells per edge.
    eps_cells, eps_nodes
        The strain ``(n_t, cells)`` (edge order) and ``(n_t, nodes)``.
    start
        The node (its name or index) the tube starts at; default node 0 of a
        cycle, and a path's ``flow`` end if it has one, else its first end.

    Returns
    -------
    (numpy.ndarray, bool)
        The frames ``(n_t, points)`` along the tube, evenly spaced, and whether
        the tube is periodic.

    Raises
    ------
    ValueError
        If the network is not one cycle or one path, or its cells are not evenly
        spaced along it (the tube's analysis assumes an even grid).
    """
    deg = network.degree
    V, E = network.n_nodes, network.n_edges
    periodic = bool(np.all(deg == 2))
    if not periodic and not (E == V - 1 and np.all(deg <= 2)):
        raise ValueError("tube_frames: the network is neither one cycle nor one path")
    dz = np.asarray(network.lengths_m) / np.asarray(cells)
    if not np.allclose(dz, dz[0], rtol=1e-9):
        raise ValueError(
            f"tube_frames: the cells are not evenly spaced (dz {dz.min()}..{dz.max()} m)"
        )
    names = [str(n) for n in network.nodes]
    if start is None:
        leaves = [i for i in range(V) if deg[i] == 1]
        flow = [i for i in leaves if network.ends[i] == "flow"]
        node = 0 if periodic else (flow or leaves)[0]
    else:
        node = names.index(str(start)) if str(start) in names else int(start)
        if not periodic and deg[node] != 1:
            raise ValueError(f"tube_frames: the start {start!r} is not an end of the path")
    offsets = np.r_[0, np.cumsum(np.asarray(cells) - 1)]
    columns, used = [], set()
    for _ in range(E):
        e = next(k for k, (u, v) in enumerate(network.edges) if k not in used and node in (u, v))
        used.add(e)
        u, v = network.edges[e]
        interior = np.arange(offsets[e], offsets[e + 1])
        forward = u == node
        columns.append(eps_nodes[:, [node]])
        columns.append(eps_cells[:, interior if forward else interior[::-1]])
        node = v if forward else u
    if not periodic:
        columns.append(eps_nodes[:, [node]])
    return np.concatenate(columns, axis=1), periodic
