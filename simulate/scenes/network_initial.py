r"""Initial states of a network: the uniform state plus a perturbation on the graph.

As for a tube (:mod:`simulate.scenes.initial`), the chemical starts at its
equilibrium concentration, :math:`g=(1+\epsilon)^2`, and a noise start perturbs
the strain only.

``noise_basis = "modes"`` draws a smooth random field on the graph, continuous
at the nodes and the same function of position at every resolution: a
standard normal value at every node (0 at a held, ``closed`` node), the
straight line between its two nodes' values along each edge, plus on each edge
the sines :math:`\sin(m\pi z/L_e)`, :math:`m=1..M_e`, with standard normal
coefficients, where :math:`M_e` is ``noise_modes`` per two :math:`\lambda_{lin}`
of the edge (the Fig 3 tube's 32 modes over its :math:`2\lambda_{lin}`); the
field's volume-weighted mean is removed (the network's volume is the uniform
state's) and it is scaled to a volume-weighted standard deviation of
``amplitude``.  ``"white"`` is independent noise at every point (interior and
node).  Draws come from one generator seeded by ``seed``: nodes first, then the
edges in order.

``mode = j`` starts the network's j-th long-wave linear mode
(:func:`stability.network_modes`, both fields, real part, ``amplitude`` the
largest strain).  ``state`` continues a saved network run of the same network
(each edge's fields interpolated linearly if its cells differ).
"""

from __future__ import annotations

import json

import numpy as np

from simulate.runs.network_analysis import point_volumes
from simulate.scenes.initial import InitialStateError

__all__ = ["network_initial_state", "network_noise", "tracer_start"]


def network_noise(initial, layout, lambda_lin_m: float, amplitude: float, rng, a: float) -> tuple:
    """``(cells, nodes)`` of one noise field of volume-weighted standard deviation
    ``amplitude`` drawn from ``rng`` (see the module docstring; ``a`` the
    parameter a*, the unit of the volume weights)."""
    net = layout.network
    held = np.array([k == "closed" for k in net.ends])
    z = layout.z
    edge = layout.edge
    if initial.noise_basis == "white":
        cells = rng.normal(0.0, 1.0, layout.n_interior)
        nodes = rng.normal(0.0, 1.0, net.n_nodes)
    else:
        nodes = rng.normal(0.0, 1.0, net.n_nodes)
        nodes[held] = 0.0
        cells = np.zeros(layout.n_interior)
        for e, (u, v) in enumerate(net.edges):
            L = net.lengths_m[e]
            here = edge == e
            xi = z[here] / L
            f = nodes[u] * (1 - xi) + nodes[v] * xi
            count = max(1, round(initial.noise_modes * L / (2 * lambda_lin_m)))
            for m in range(1, count + 1):
                f = f + np.sqrt(2.0) * rng.normal() * np.sin(np.pi * m * xi)
            cells[here] = f
    w_cells, w_nodes = point_volumes(net, layout.cells, a)
    nodes = np.where(held, 0.0, nodes)
    total = w_cells.sum() + w_nodes[~held].sum()
    mean = (w_cells @ cells + w_nodes[~held] @ nodes[~held]) / total
    cells, nodes = cells - mean, np.where(held, 0.0, nodes - mean)
    std = np.sqrt((w_cells @ cells**2 + w_nodes @ nodes**2) / total)
    return cells * amplitude / std, nodes * amplitude / std


def _saved(path: str, scene, layout):
    """``(cells_A, nodes_A, cells_g, nodes_g)`` of a saved network run's last complete
    frame, on this scene's cells."""
    from stability.network import Network

    try:
        data = np.load(path)
        meta = json.loads(str(data["meta"]))
        eps, c = data["eps"], data["c"]
        node_eps, node_c = data["node_eps"], data["node_c"]
    except (OSError, KeyError, ValueError) as exc:
        raise InitialStateError(f"[initial] state = {path!r}: not a network run ({exc})") from None
    from simulate.scenes.reading import scene_from_dict

    theirs = scene_from_dict(meta["scene"], path).network
    if not isinstance(theirs, Network) or theirs != layout.network:
        raise InitialStateError(
            f"[initial] state = {path!r} is a run of another network; a saved state "
            "continues the same network"
        )
    ok = np.flatnonzero(np.isfinite(eps).all(axis=1) & np.isfinite(node_eps).all(axis=1))
    if not ok.size:
        raise InitialStateError(f"[initial] state = {path!r} has no complete frame")
    j = ok[-1]
    their_cells = tuple(meta["scene"]["numerics"].get("cells") or ())
    fields = []
    for cells_f, nodes_f in ((eps[j], node_eps[j]), (c[j], node_c[j])):
        if their_cells == layout.cells or not their_cells:
            fields.append((cells_f, nodes_f))
            continue
        out = np.empty(layout.n_interior)
        start = 0
        for e, n_theirs in enumerate(their_cells):
            u, v = layout.network.edges[e]
            inner = cells_f[start : start + n_theirs - 1]
            profile = np.concatenate([[nodes_f[u]], inner, [nodes_f[v]]])
            start += n_theirs - 1
            n = layout.cells[e]
            theirs = np.arange(n_theirs + 1) / n_theirs
            out[layout.interior[e]] = np.interp(np.arange(1, n) / n, theirs, profile)
        fields.append((out, nodes_f))
    (ce, ne), (cc, nc) = fields
    return ce, ne, cc, nc


def network_initial_state(initial, scene, solver) -> np.ndarray:
    """Absolute state ``(1, 2, size)`` of a network scene's start on ``solver``'s grid.

    Raises
    ------
    InitialStateError
        If the start puts a radius or the concentration through zero, or a saved
        state is not a run of this network, or mode ``j`` does not exist.
    """
    layout = solver.layout
    lam, a = scene.lambda_lin_m, scene.parameters.a
    if initial.kind == "state":
        eps_c, eps_n, c_c, c_n = _saved(initial.state, scene, layout)
    elif initial.kind == "mode":
        eps_c, eps_n, c_c, c_n = _mode(initial, scene, layout)
    else:
        rng = np.random.default_rng(initial.seed)
        eps_c, eps_n = network_noise(initial, layout, lam, initial.amplitude, rng, a)
        c_c, c_n = np.ones_like(eps_c), np.ones_like(eps_n)
    if getattr(initial, "added_noise", 0.0):
        rng = np.random.default_rng(initial.seed)
        de_c, de_n = network_noise(initial, layout, lam, initial.added_noise, rng, a)
        dc_c, dc_n = network_noise(initial, layout, lam, initial.added_noise, rng, a)
        eps_c, eps_n, c_c, c_n = eps_c + de_c, eps_n + de_n, c_c + dc_c, c_n + dc_n
    for name, low in (
        ("radius", min(eps_c.min(), eps_n.min()) + 1),
        ("c", min(c_c.min(), c_n.min())),
    ):
        if low <= 0:
            raise InitialStateError(
                f"[initial] puts the {name} through zero on the network; give a smaller amplitude"
            )
    A = layout.join((1 + eps_c) ** 2, (1 + eps_n) ** 2, fill=1.0)
    g = layout.join(c_c * (1 + eps_c) ** 2, c_n * (1 + eps_n) ** 2, fill=1.0)
    return np.stack([A, g])[None]


def _mode(initial, scene, layout):
    """The real part of network mode ``initial.mode`` (1-based), largest strain
    ``amplitude``, on the layout's points."""
    import stability

    modes = stability.network_modes(
        layout.network, params=scene.parameters, model=scene.model, count=initial.mode
    )
    if len(modes) < initial.mode:
        raise InitialStateError(
            f"[initial] mode = {initial.mode}: the network has {len(modes)} long-wave modes"
        )
    mode = modes[initial.mode - 1]
    net = layout.network
    eps_c = np.empty(layout.n_interior)
    c_c = np.empty(layout.n_interior)
    z = layout.z
    for e in range(net.n_edges):
        here = layout.interior[e]
        de, dc = mode.fields(e, z[here])
        eps_c[here], c_c[here] = de.real, dc.real
    # the nodes' own values (a bag's strain is its wall's, not its edge's end)
    node_eps, node_c = mode.node_values()
    eps_n, c_n = np.asarray(node_eps).real, np.asarray(node_c).real
    a = initial.amplitude
    return a * eps_c, a * eps_n, 1 + a * c_c, 1 + a * c_n


def tracer_start(scene, grid, layout=None) -> np.ndarray:
    r"""The tracer's concentration at the start ``(N,)`` on the state's points: a
    Gaussian bump ``peak`` :math:`e^{-d^2/2w^2}` in the distance ``d`` along the tube
    (periodic: the shorter way round) or the network (from the tracer's node)."""
    tr = scene.tracer
    if layout is None:  # a tube
        L = scene.tube.length_m
        z = grid.nodes(np.array([L]))[0]
        d = np.abs(z - tr.position_m)
        if scene.tube.boundary == "periodic":
            d = np.minimum(d, L - d)
        return tr.peak * np.exp(-0.5 * (d / tr.width_m) ** 2)
    from simulate.runs.network_analysis import graph_distances, point_positions

    net = layout.network
    edge, z, _ = point_positions(net, layout.cells)
    start = n_cells = layout.n_interior
    start += list(map(str, net.nodes)).index(tr.node)
    d = graph_distances(net, edge, z, sources=start)[0]
    theta = tr.peak * np.exp(-0.5 * (d / tr.width_m) ** 2)
    return layout.join(theta[:n_cells], theta[n_cells:])
