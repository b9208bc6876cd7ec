"""Pictures of a network run: the network coloured by the strain, per-edge
kymographs, and an animation.

* :func:`draw_snapshot` -- the edges at their nodes' positions, each cell's
  segment coloured by ``eps`` and drawn as wide as the edge's radius;
* :func:`draw_network_run` -- the snapshot at the last frame, the kymographs of
  every edge stacked (each edge's cells from its start node up, edges
  separated by lines) and the strain at the nodes;
* :func:`animate_network` -- the snapshot over the run's last periods, written
  by a matplotlib writer (``.gif`` by Pillow, ``.mp4`` by ffmpeg).

Positions are the network's own (``xy``, a generator's or a file's); a network
without them is laid out by :func:`networkx.kamada_kawai_layout` weighted by
the edge lengths (deterministic).  A self-loop is drawn as a circle, parallel
edges as arcs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["positions", "draw_snapshot", "draw_network_run", "animate_network"]


def positions(network) -> np.ndarray:
    """Node positions ``(nodes, 2)`` [m]: the network's, else a layout by length."""
    if network.xy is not None:
        return np.asarray(network.xy, dtype=float)
    import networkx as nx

    G = nx.Graph()
    G.add_nodes_from(range(network.n_nodes))
    for (u, v), L in zip(network.edges, network.lengths_m, strict=True):
        if u != v:
            w = G.edges[u, v]["weight"] if G.has_edge(u, v) else np.inf
            G.add_edge(u, v, weight=min(w, L))
    if network.n_nodes == 1:
        return np.zeros((1, 2))
    pos = nx.kamada_kawai_layout(G, weight="weight")
    xy = np.array([pos[i] for i in range(network.n_nodes)])
    # scale so that the mean drawn edge is as long as the mean edge
    drawn = [np.hypot(*(xy[u] - xy[v])) for u, v in network.edges if u != v]
    scale = np.mean([L for (u, v), L in zip(network.edges, network.lengths_m, strict=True)
                     if u != v]) / np.mean(drawn) if drawn else 1.0  # fmt: skip
    return xy * scale


def _paths(network, xy: np.ndarray, samples: list[int]) -> list[np.ndarray]:
    """For each edge, ``samples[e]`` points ``(n, 2)`` from its start node to its end
    node: a straight line, an arc for a parallel edge, a circle for a self-loop."""
    out = []
    seen: dict[frozenset, int] = {}
    span = np.ptp(xy, axis=0).max() if len(xy) > 1 else max(network.lengths_m)
    for e, (u, v) in enumerate(network.edges):
        s = np.linspace(0.0, 1.0, samples[e])
        p, q = xy[u], xy[v]
        key = frozenset((u, v))
        k = seen.get(key, 0)
        seen[key] = k + 1
        if u == v:
            r = network.lengths_m[e] / (2 * np.pi)
            r = min(r, 0.25 * span) if span > 0 else r
            angle = 2 * np.pi * s + np.pi * k / 2
            centre = p + r * np.array([np.cos(np.pi * k / 2), np.sin(np.pi * k / 2)])
            out.append(centre + r * np.c_[np.cos(angle + np.pi), np.sin(angle + np.pi)])
            continue
        d = q - p
        normal = np.array([-d[1], d[0]])
        bend = 0.0 if k == 0 else 0.25 * (1 if k % 2 else -1) * ((k + 1) // 2)
        out.append(p + np.outer(s, d) + np.outer(4 * s * (1 - s), bend * normal))
    return out


def _edge_fields(run, frame: int) -> list[np.ndarray]:
    """Each edge's strain from its start node to its end node, at ``frame``."""
    net = run.network
    out = []
    for e, (u, v) in enumerate(net.edges):
        cells = run.eps[frame, run.edge == e]
        out.append(np.concatenate([[run.node_eps[frame, u]], cells, [run.node_eps[frame, v]]]))
    return out


def draw_snapshot(ax, run, frame: int = -1, *, limit: float | None = None):
    """Draw ``run``'s network at ``frame`` on ``ax``; return the LineCollection
    (its array is every cell segment's mean strain, edge by edge)."""
    from matplotlib.collections import LineCollection

    net = run.network
    xy = positions(net)
    fields = _edge_fields(run, frame)
    paths = _paths(net, xy, [len(f) for f in fields])
    segments, values, widths = [], [], []
    a = run.scene["parameters"]["a"]
    for e, (path, f) in enumerate(zip(paths, fields, strict=True)):
        segments += [path[i : i + 2] for i in range(len(path) - 1)]
        values += list(0.5 * (f[1:] + f[:-1]))
        widths += [1.0 + 3.0 * net.radii_m[e] / a] * (len(path) - 1)
    values = np.asarray(values)
    lim = limit or float(np.abs(values).max()) or 1.0
    lines = LineCollection(
        np.asarray(segments) * 1e3, cmap="RdBu_r", linewidths=widths, capstyle="round"
    )
    lines.set_array(values)
    lines.set_clim(-lim, lim)
    ax.add_collection(lines)
    ax.autoscale()
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    return lines


def _kymographs(ax, run, window: slice, fig) -> None:
    """Every edge's kymograph, stacked: edge e from its start (bottom) to its end."""
    net = run.network
    fields = [np.stack([_edge_fields(run, j)[e] for j in range(window.start, window.stop)])
              for e in range(net.n_edges)]  # fmt: skip
    lim = max(float(np.abs(f).max()) for f in fields) or 1.0
    t = run.t[window]
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    bottom = 0.0
    for e, f in enumerate(fields):
        L = net.lengths_m[e] * 1e3
        image = ax.imshow(
            f.T,
            origin="lower",
            aspect="auto",
            extent=(t[0] - dt / 2, t[-1] + dt / 2, bottom, bottom + L),
            cmap="RdBu_r",
            vmin=-lim,
            vmax=lim,
            interpolation="nearest",
        )
        if net.n_edges <= 30:
            ax.text(t[0], bottom + L / 2, f" {net.edge_name(e)}", fontsize=6, va="center")
        bottom += L
        ax.axhline(bottom, color="k", lw=0.4)
    ax.set_ylim(0, bottom)
    ax.set_xlim(t[0] - dt / 2, t[-1] + dt / 2)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("position along the edges, stacked [mm]")
    fig.colorbar(image, ax=ax, label=r"$\epsilon$")


def _window(run) -> slice:
    n_ok = int(np.sum(np.all(np.isfinite(run.eps), axis=1)))
    period = run.period_s or (run.t[n_ok - 1] - run.t[0]) / 10
    dt = run.t[1] - run.t[0] if len(run.t) > 1 else period
    w = max(2, min(n_ok, int(round(10 * period / dt)) + 1))
    return slice(n_ok - w, n_ok)


def draw_network_run(run):
    """A Figure of one network run: the last frame on the network, the edges'
    kymographs over the last ten periods, the strain at the nodes."""
    import matplotlib.pyplot as plt

    window = _window(run)
    fig = plt.figure(figsize=(12.0, 7.5), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, width_ratios=(1, 1.3), height_ratios=(3, 2))
    snap = fig.add_subplot(grid[0, 0])
    lines = draw_snapshot(snap, run, window.stop - 1)
    fig.colorbar(lines, ax=snap, label=r"$\epsilon$", shrink=0.8)
    snap.set_title(f"t = {run.t[window.stop - 1]:.5g} s", fontsize=9)
    kymo = fig.add_subplot(grid[:, 1])
    _kymographs(kymo, run, window, fig)
    kymo.set_title("strain along every edge, last ten periods", fontsize=9)
    nodes = fig.add_subplot(grid[1, 0])
    n_ok = window.stop
    net = run.network
    show = np.argsort(-net.degree)[: min(6, net.n_nodes)]
    for v in show:
        nodes.plot(run.t[:n_ok], run.node_eps[:n_ok, v], lw=0.8, label=f"node {net.nodes[v]}")
    nodes.axvspan(run.t[window.start], run.t[n_ok - 1], color="0.9")
    nodes.set_xlabel("t [s]")
    nodes.set_ylabel(r"$\epsilon$ at nodes")
    nodes.legend(fontsize=7, ncol=2)
    name = run.meta.get("name", Path(run.path).stem)
    title = f"{name}, seed {run.meta.get('seed')}: network of {net.n_edges} tubes"
    if run.meta.get("status", "ok") != "ok":
        title += f"\nrun {run.meta['status']}: {run.meta.get('message', '')}"
    fig.suptitle(title, fontsize=10)
    return fig


def animate_network(run, output, *, periods: float = 3.0, fps: int = 12) -> Path:
    """Write the network's strain over the run's last ``periods`` linear periods
    (every saved frame) to ``output`` (``.gif`` by Pillow; other suffixes by
    matplotlib's ffmpeg writer)."""
    import matplotlib.pyplot as plt
    from matplotlib import animation

    output = Path(output)
    n_ok = int(np.sum(np.all(np.isfinite(run.eps), axis=1)))
    period = run.period_s or (run.t[n_ok - 1] - run.t[0]) / 10
    dt = run.t[1] - run.t[0] if len(run.t) > 1 else period
    count = max(2, min(n_ok, int(round(periods * period / dt)) + 1))
    frames = range(n_ok - count, n_ok)
    lim = max(float(np.abs(run.eps[frames.start : n_ok]).max()), 1e-12)
    fig, ax = plt.subplots(figsize=(6.0, 5.0), constrained_layout=True)
    lines = draw_snapshot(ax, run, frames.start, limit=lim)
    fig.colorbar(lines, ax=ax, label=r"$\epsilon$")
    title = ax.set_title("")

    def update(j):
        fields = _edge_fields(run, j)
        values = np.concatenate([0.5 * (f[1:] + f[:-1]) for f in fields])
        lines.set_array(values)
        title.set_text(f"t = {run.t[j]:.5g} s")
        return lines, title

    anim = animation.FuncAnimation(fig, update, frames=frames, blit=False)
    writer = animation.PillowWriter(fps=fps) if output.suffix.lower() == ".gif" else None
    anim.save(output, writer=writer or animation.FFMpegWriter(fps=fps))
    plt.close(fig)
    return output
