r"""Networks of tubes to simulate: seeded generators returning :mod:`networkx` graphs.

Every generator returns a :class:`networkx.MultiGraph` whose nodes are the
strings ``"0"``, ``"1"``, ... with a position ``xy`` and whose edges have a
``length`` (in the caller's unit, for scenes :math:`\lambda_{lin}`) and, where
the generator draws them, a ``radius`` in metres (otherwise the scene's
parameter ``a`` applies).  :func:`stability.network.network_from_graph` turns
one into the validated description the linear theory and the engine use.  The
random ones take a ``seed`` and give the same graph for the same seed.

==========================  ======================================================
generator                   shape
==========================  ======================================================
:func:`star`                ``arms`` tubes of ``arm_length`` from one centre node
:func:`ring`                a cycle of total ``length`` cut into ``segments`` edges
                            (one segment: a single edge from a node to itself,
                            the periodic tube)
:func:`ring_with_chords`    a ring of ``segments`` edges plus ``chords`` straight
                            chords between random non-adjacent ring nodes
:func:`lattice`             a ``rows`` x ``cols`` square lattice of ``spacing``
:func:`random_network`      a random planar, Physarum-like mesh (below)
==========================  ======================================================

The random network is the Delaunay triangulation of ``nodes`` points thrown
in a square of side ``size`` with a minimum spacing (so that no edge is much
shorter than the mesh size), pruned to a mean degree near ``mean_degree``
(a Delaunay mesh has mean degree near 6, *Physarum* networks near 3 with
junctions mostly of degree 3: Baumgarten et al., *J. R. Soc. Interface* 2010):
an edge between the two most connected nodes goes first (random among
equals), never one that leaves a node below degree 3 while another can go,
nor one that disconnects the mesh.  Edge lengths are the distances between
the points; radii are log-normal, :math:`a_e=a\,e^{s\xi}` with :math:`\xi` standard normal and
``s = radius_spread`` (0 gives equal radii); ``fronts`` adds that many tubes
of ``front_length`` pointing outwards from the nodes nearest the square's
edge: the growing fronts, whose ends a scene can make ``"flow"``, ``"closed"``
or (with bags) pumps.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np

__all__ = ["GENERATORS", "star", "ring", "ring_with_chords", "lattice", "random_network"]


def _graph(xy: np.ndarray, edges, lengths=None, radii=None) -> nx.MultiGraph:
    G = nx.MultiGraph()
    for i, p in enumerate(xy):
        G.add_node(str(i), xy=(float(p[0]), float(p[1])))
    for k, (u, v) in enumerate(edges):
        attrs = {}
        if lengths is not None:
            attrs["length"] = float(lengths[k])
        else:
            attrs["length"] = float(np.hypot(*(xy[u] - xy[v])))
        if radii is not None:
            attrs["radius"] = float(radii[k])
        G.add_edge(str(u), str(v), **attrs)
    return G


def star(arms: int = 3, arm_length: float = 1.0) -> nx.MultiGraph:
    """``arms`` edges of ``arm_length`` from node ``"0"`` to the leaves ``"1"``, ``"2"``, ...."""
    angles = 2 * np.pi * np.arange(arms) / arms
    xy = np.vstack([[0.0, 0.0], arm_length * np.c_[np.cos(angles), np.sin(angles)]])
    return _graph(xy, [(0, i + 1) for i in range(arms)], lengths=[arm_length] * arms)


def ring(length: float = 2.0, segments: int = 1) -> nx.MultiGraph:
    """A cycle of total ``length`` in ``segments`` equal edges (1: a self-loop)."""
    angles = 2 * np.pi * np.arange(segments) / segments
    xy = length / (2 * np.pi) * np.c_[np.cos(angles), np.sin(angles)]
    edges = [(i, (i + 1) % segments) for i in range(segments)]
    return _graph(xy, edges, lengths=[length / segments] * segments)


def ring_with_chords(
    length: float = 4.0, segments: int = 8, chords: int = 2, *, seed: int = 0
) -> nx.MultiGraph:
    """A ring of ``segments`` equal arcs plus ``chords`` straight chords (lengths
    from the ring nodes' positions) between distinct, non-adjacent, random ring
    nodes."""
    if segments < 4 and chords:
        raise ValueError(f"chords need a ring of at least 4 segments, got {segments}")
    G = ring(length, segments)
    xy = np.array([G.nodes[str(i)]["xy"] for i in range(segments)])
    rng = np.random.default_rng(seed)
    pairs = [(i, j) for i in range(segments) for j in range(i + 2, segments)
             if not (i == 0 and j == segments - 1)]  # fmt: skip
    if chords > len(pairs):
        raise ValueError(f"a ring of {segments} segments has only {len(pairs)} chords")
    for k in rng.choice(len(pairs), size=chords, replace=False):
        i, j = pairs[k]
        G.add_edge(str(i), str(j), length=float(np.hypot(*(xy[i] - xy[j]))))
    return G


def lattice(rows: int = 3, cols: int = 3, spacing: float = 1.0) -> nx.MultiGraph:
    """A ``rows`` x ``cols`` square lattice of nodes, edges of ``spacing``."""
    index = {(r, c): r * cols + c for r in range(rows) for c in range(cols)}
    xy = np.array([[c * spacing, r * spacing] for r in range(rows) for c in range(cols)], float)
    edges = [(index[r, c], index[r, c + 1]) for r in range(rows) for c in range(cols - 1)]
    edges += [(index[r, c], index[r + 1, c]) for r in range(rows - 1) for c in range(cols)]
    if not edges:
        raise ValueError("a lattice needs at least two nodes")
    return _graph(xy, edges)


def _spaced_points(rng: np.random.Generator, n: int, size: float) -> np.ndarray:
    """``n`` points in the square ``[0, size]^2``, no two closer than a spacing
    that a random close packing reaches easily (half the mean spacing)."""
    spacing = 0.5 * size / math.sqrt(n)
    points: list[np.ndarray] = []
    tries = 0
    while len(points) < n:
        p = rng.uniform(0.0, size, 2)
        tries += 1
        if tries > 1000 * n:  # pragma: no cover - the spacing is far from dense packing
            raise RuntimeError("could not place the points")
        if all(np.hypot(*(p - q)) >= spacing for q in points):
            points.append(p)
    return np.array(points)


def random_network(
    nodes: int = 30,
    size: float = 4.0,
    *,
    seed: int = 0,
    mean_degree: float = 3.0,
    radius: float = 100e-6,
    radius_spread: float = 0.0,
    fronts: int = 0,
    front_length: float | None = None,
) -> nx.MultiGraph:
    """A random planar Physarum-like network (see the module docstring).

    Parameters
    ----------
    nodes
        Points of the mesh (at least 4).
    size
        Side of the square they are thrown in (the caller's unit).
    seed
        Seeds the points, the pruning order and the radii.
    mean_degree
        The mean degree the pruning stops at (between 2 and the Delaunay's).
    radius, radius_spread
        The median radius [m] and the standard deviation of its logarithm.
    fronts, front_length
        Outward tubes from the nodes nearest the square's sides, of length
        ``front_length`` (default: half the mean spacing ``size / sqrt(nodes)``).
    """
    from scipy.spatial import Delaunay

    if nodes < 4:
        raise ValueError(f"a random network needs at least 4 nodes, got {nodes}")
    if not 2.0 <= mean_degree <= 6.0:
        raise ValueError(f"mean_degree must be between 2 and 6, got {mean_degree}")
    rng = np.random.default_rng(seed)
    xy = _spaced_points(rng, nodes, size)
    tri = Delaunay(xy)
    G = nx.Graph()
    G.add_nodes_from(range(nodes))
    for simplex in tri.simplices:
        for a, b in ((0, 1), (1, 2), (0, 2)):
            G.add_edge(int(simplex[a]), int(simplex[b]))
    # prune towards junctions of degree 3: always an edge between the most connected
    # nodes (random among equals), never one that leaves a node below degree 3 while
    # another is possible, nor one that disconnects the mesh
    keys = dict(zip(sorted(G.edges), rng.permutation(G.number_of_edges()), strict=True))
    floor = 3
    while 2 * G.number_of_edges() / nodes > mean_degree and floor >= 2:
        candidates = [e for e in G.edges if min(G.degree[e[0]], G.degree[e[1]]) > floor]
        candidates.sort(key=lambda e: (-(G.degree[e[0]] + G.degree[e[1]]), keys[tuple(sorted(e))]))
        for u, v in candidates:
            G.remove_edge(u, v)
            if nx.has_path(G, u, v):
                break
            G.add_edge(u, v)
        else:
            floor -= 1  # nothing left to remove above this degree
    edges = sorted(G.edges)
    points = xy
    if fronts:
        length = front_length if front_length is not None else 0.5 * size / math.sqrt(nodes)
        # the nodes nearest the sides, outwards: perpendicular to the nearest side
        margin = np.minimum.reduce([xy[:, 0], size - xy[:, 0], xy[:, 1], size - xy[:, 1]])
        tips = []
        for i in np.argsort(margin, kind="stable")[:fronts]:
            x, y = xy[i]
            side = int(np.argmin([x, size - x, y, size - y]))
            direction = [(-1, 0), (1, 0), (0, -1), (0, 1)][side]
            tips.append(xy[i] + length * np.asarray(direction, float))
            edges.append((int(i), nodes + len(tips) - 1))
        points = np.vstack([xy, np.array(tips)])
    radii = radius * np.exp(radius_spread * rng.standard_normal(len(edges)))
    return _graph(points, edges, radii=radii)


#: The generators a scene can name (``[network] generator``), with their keywords.
GENERATORS = {
    "star": star,
    "ring": ring,
    "ring_with_chords": ring_with_chords,
    "lattice": lattice,
    "random": random_network,
}
