r"""The ``[network]`` section of a scene: a network of tubes instead of one tube.

A network is given one of three ways, each giving a :mod:`networkx` graph that
:func:`stability.network.network_from_graph` validates:

* ``edges``, a list of tables ``{ from = "c", to = "x", length = 0.9 }``
  (``length`` in :math:`\lambda_{lin}` of the scene's parameters, or ``length_m``;
  ``radius`` in m, default the parameter ``a``); parallel edges are allowed
  (each entry is its own tube), an edge from a node to itself is a ring;
* ``file``, a GraphML or node-link JSON file (:mod:`simulate.networks.files`),
  its path relative to the scene file's folder;
* ``generator`` (:data:`simulate.networks.generators.GENERATORS`) with its
  parameters as keys of ``[network]`` (lengths in :math:`\lambda_{lin}`).

Node attributes go in tables ``[network.nodes.NAME]``: ``end`` (degree-one
nodes: ``"sealed"``, the default, ``"closed"`` or ``"flow"``) and ``xy`` (a
position in :math:`\lambda_{lin}`, for pictures).  ``leaves`` sets the end of
every degree-one node that has no table of its own.

Errors are :class:`~simulate.scenes.reading.SceneError`, one line naming the file,
``[network]`` and the key, edge or node at fault.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from pathlib import Path

import networkx as nx

from stability.network import BAG_KEYS, END_KINDS, Network, NetworkError, network_from_graph

__all__ = ["NETWORK_KEYS", "GENERATOR_KEYS", "build_network", "network_table", "edge_cells"]

#: Each generator's scene keys: ``(kind, default)``; ``kind`` is ``"int"``,
#: ``"number"``, ``"length"`` (in lambda_lin) or ``"radius"`` (in m).  ``points`` is
#: the random network's ``nodes`` (a scene's ``nodes`` are the node tables).
GENERATOR_KEYS: dict[str, dict[str, tuple[str, float | None]]] = {
    "star": {"arms": ("int", 3), "arm_length": ("length", 1.0)},
    "ring": {"length": ("length", 2.0), "segments": ("int", 1)},
    "ring_with_chords": {
        "length": ("length", 4.0),
        "segments": ("int", 8),
        "chords": ("int", 2),
        "seed": ("int", 0),
    },
    "lattice": {"rows": ("int", 3), "cols": ("int", 3), "spacing": ("length", 1.0)},
    "random": {
        "points": ("int", 30),
        "size": ("length", 4.0),
        "seed": ("int", 0),
        "mean_degree": ("number", 3.0),
        "radius": ("radius", None),
        "radius_spread": ("number", 0.0),
        "fronts": ("int", 0),
        "front_length": ("length", None),
    },
}
_PARAMETER_KEYS = tuple(dict.fromkeys(k for keys in GENERATOR_KEYS.values() for k in keys))
#: Every key ``[network]`` accepts.
NETWORK_KEYS: tuple[str, ...] = ("edges", "file", "generator", "nodes", "leaves", *_PARAMETER_KEYS)
_EDGE_KEYS = ("from", "to", "length", "length_m", "radius")
_NODE_KEYS = ("end", "xy", "xy_m", *BAG_KEYS)
#: A bag's defaults, in units of the scene's parameters: the volume of a tube of
#: radius a one lambda_lin long, the tube's stiffness E and ten times its wall
#: viscosity (the bags at Physarum's fronts are more viscous than its tubes), passive.
BAG_DEFAULTS = {
    "volume": "pi a^2 lambda_lin",
    "stiffness": "E",
    "viscosity": "10 eta",
    "active": False,
}


def _fmt(value) -> str:
    from simulate.scenes.rules import _fmt as fmt

    return fmt(value)


def _error(where: str, text: str, *, section: str = "[network]"):
    # imported here: reading imports this module for NETWORK_KEYS
    from simulate.scenes.reading import SceneError

    return SceneError(f"{where}: {section} {text}")


def _edges_graph(where: str, edges, nodes) -> tuple[nx.MultiGraph, list]:
    """The graph of an edge list, and its edges ``(u, v, key)`` in the list's order;
    the nodes in the order of the node tables, then of first appearance."""
    if not isinstance(edges, list) or not edges:
        raise _error(where, f"edges must be a non-empty list of tables, got {_fmt(edges)}")
    G = nx.MultiGraph()
    named = {str(e.get(k)) for e in edges if isinstance(e, Mapping) for k in ("from", "to")}
    if isinstance(nodes, Mapping):
        G.add_nodes_from(n for n in nodes if n in named)
    order = []
    for i, edge in enumerate(edges):
        at = f"edges[{i}]"
        if not isinstance(edge, Mapping):
            raise _error(where, f"{at} must be a table {{ from = ..., to = ..., length = ... }}")
        for key in edge:
            if key not in _EDGE_KEYS:
                raise _error(where, f"{at}: unknown key {key}; known: {', '.join(_EDGE_KEYS)}")
        ends = []
        for key in ("from", "to"):
            value = edge.get(key)
            if isinstance(value, bool) or not isinstance(value, str | int) or value == "":
                raise _error(where, f"{at}: {key} must name a node, got {_fmt(value)}")
            ends.append(str(value))
        attrs = {k: edge[k] for k in ("length", "length_m", "radius") if k in edge}
        order.append((*ends, G.add_edge(*ends, **attrs)))
    return G, order


def _generated(where: str, table: Mapping, kind: object, lambda_lin_m: float | None, a: float):
    from simulate.networks.generators import GENERATORS

    if not isinstance(kind, str) or kind not in GENERATORS:
        known = ", ".join(f'"{g}"' for g in GENERATORS)
        raise _error(where, f"generator must be one of {known}, got {_fmt(kind)}")
    keys = GENERATOR_KEYS[kind]
    for key in _PARAMETER_KEYS:
        if key in table and key not in keys:
            known = ", ".join(keys)
            raise _error(where, f'{key} is not a parameter of generator "{kind}"; known: {known}')
    kwargs = {}
    for key, (what, default) in keys.items():
        value = table.get(key, default)
        if value is None:
            continue
        if what == "int":
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
                raise _error(where, f"{key} must be an integer >= 0, got {_fmt(value)}")
            value = int(value)
        else:
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if not ok or not math.isfinite(value) or value <= 0 and what != "number":
                raise _error(where, f"{key} must be a positive number, got {_fmt(value)}")
            value = float(value)
        kwargs["nodes" if key == "points" else key] = value
    if kind == "random" and "radius" not in kwargs:
        kwargs["radius"] = a
    try:
        return GENERATORS[kind](**kwargs)
    except ValueError as exc:
        raise _error(where, f'generator "{kind}": {exc}') from None


def _file_graph(where: str, path: object, base_dir: Path) -> nx.MultiGraph:
    from simulate.networks.files import read_network_file

    if not isinstance(path, str) or not path:
        raise _error(where, f"file must be the path of a network file, got {_fmt(path)}")
    full = Path(path) if Path(path).is_absolute() else base_dir / path
    try:
        return read_network_file(full)
    except NetworkError as exc:
        raise _error(where, f"file = {path!r}: {exc}") from None


def _apply_nodes(where: str, G: nx.MultiGraph, table: Mapping, unit_m: float | None) -> None:
    leaves = table.get("leaves")
    if leaves is not None:
        if leaves not in END_KINDS:
            known = ", ".join(f'"{k}"' for k in END_KINDS)
            raise _error(where, f"leaves must be one of {known}, got {_fmt(leaves)}")
        for n in G.nodes:
            if G.degree[n] == 1:
                G.nodes[n]["end"] = leaves
    nodes = table.get("nodes", {})
    if not isinstance(nodes, Mapping):
        raise _error(where, f"nodes must be tables [network.nodes.NAME], got {_fmt(nodes)}")
    names = {str(n): n for n in G.nodes}
    for name, attrs in nodes.items():
        if name not in names:
            raise _error(where, f"no edge meets node {name}", section=f"[network.nodes.{name}]")
        if not isinstance(attrs, Mapping):
            raise _error(where, "must be a table", section=f"[network.nodes.{name}]")
        for key, value in attrs.items():
            if key not in _NODE_KEYS:
                known = ", ".join(_NODE_KEYS)
                raise _error(
                    where, f"unknown key {key}; known: {known}", section=f"[network.nodes.{name}]"
                )
            G.nodes[names[name]][key] = value
        if "xy_m" in attrs:  # a position in metres (what a run's file records)
            xy = attrs["xy_m"]
            G.nodes[names[name]].pop("xy_m")
            ok = isinstance(xy, list) and len(xy) == 2
            if not ok or not all(
                isinstance(c, numbers.Real) and not isinstance(c, bool) for c in xy
            ):
                raise _error(where, "xy_m must be two numbers", section=f"[network.nodes.{name}]")
            G.nodes[names[name]]["xy"] = [c / (unit_m or 1.0) for c in xy]


def bag_defaults(params, lambda_lin_m: float | None) -> dict:
    """:data:`BAG_DEFAULTS` in SI for ``params`` (no volume without lambda_lin)."""
    volume = math.pi * params.a**2 * lambda_lin_m if lambda_lin_m else None
    return {"volume": volume, "stiffness": params.E, "viscosity": 10 * params.eta, "active": False}


def build_network(
    table: Mapping,
    where: str,
    *,
    lambda_lin_m: float | None,
    a: float,
    base_dir: Path,
    reason: str = "",
    bags: Mapping | None = None,
) -> Network:
    """The validated :class:`~stability.network.Network` of a ``[network]`` table.

    ``lambda_lin_m`` is the unit of lengths (``None``: the parameters have none,
    ``reason`` says why, and lengths must then be given in metres); ``a`` the
    default radius; ``base_dir`` the folder a ``file`` is relative to; ``bags``
    the defaults of a bag's keys (:func:`bag_defaults`).
    """
    for key in table:
        if key not in NETWORK_KEYS:
            raise _error(where, f"unknown key {key}; known: {', '.join(NETWORK_KEYS)}")
    given = [k for k in ("edges", "file", "generator") if k in table]
    if len(given) != 1:
        what = " and ".join(given) if given else "none"
        raise _error(where, f"needs exactly one of edges, file or generator, got {what}")
    source = given[0]
    order = None
    if source == "edges":
        G, order = _edges_graph(where, table["edges"], table.get("nodes", {}))
    elif source == "file":
        G = _file_graph(where, table["file"], base_dir)
    else:
        G = _generated(where, table, table["generator"], lambda_lin_m, a)
    if source != "generator":
        for key in _PARAMETER_KEYS:
            if key in table:
                raise _error(where, f"{key} is a generator's parameter; it needs generator")
    tables = table.get("nodes", {})
    uses_lambda = (
        any("length" in d for *_, d in G.edges(data=True))
        or any("xy" in d for _, d in G.nodes(data=True))
        or isinstance(tables, Mapping)
        and any(isinstance(t, Mapping) and "xy" in t for t in tables.values())
    )
    _apply_nodes(where, G, table, lambda_lin_m)
    if lambda_lin_m is None and uses_lambda:
        raise _error(
            where,
            "lengths and positions are in units of lambda_lin, which these parameters do not "
            f"have ({reason or 'no reason given'}); give each edge's length_m",
        )
    try:
        return network_from_graph(
            G, length_unit_m=lambda_lin_m or 1.0, default_radius_m=a, order=order,
            bag_defaults=bags,
        )  # fmt: skip
    except NetworkError as exc:
        raise _error(where, str(exc)) from None


def network_table(network: Network) -> dict:
    """``network`` as a ``[network]`` table in SI keys (edges with ``length_m`` and
    ``radius`` in their order, node tables with ``end`` and the position ``xy_m``):
    what :meth:`Scene.to_dict` records, so that a run's file holds its network."""
    edges = [
        {"from": str(network.nodes[u]), "to": str(network.nodes[v]), "length_m": L, "radius": r}
        for (u, v), L, r in zip(network.edges, network.lengths_m, network.radii_m, strict=True)
    ]
    nodes = {}
    for i, name in enumerate(network.nodes):
        attrs: dict = {}
        if network.ends[i] not in ("junction", "sealed"):
            attrs["end"] = network.ends[i]
        if network.xy is not None:
            attrs["xy_m"] = list(network.xy[i])
        bag = network.bag(i)
        if bag is not None:
            attrs |= {"volume": bag.volume_m3, "stiffness": bag.stiffness_Pa,
                      "viscosity": bag.viscosity_Pa_s, "active": bag.active}  # fmt: skip
        nodes[str(name)] = attrs  # every node, in order: the order of the network's nodes
    return {"edges": edges, "nodes": nodes}


def edge_cells(
    network: Network, cells_per_lambda: float, lambda_lin_m: float, band_edge
) -> tuple[int, ...]:
    """Cells per edge, at least 2: ``cells_per_lambda`` per ``lambda_lin_m`` on an
    edge of the parameter's radius, scaled on the others by their short-wave band
    edge, ``band_edge(a_e) / band_edge(a)`` (``band_edge(a)`` the wavenumber, or
    None where short waves are damped), so that every edge is as far from its
    band as an edge of radius ``a``: the band edge moves as about 1/a_e, as
    lambda_lin does."""
    out = []
    k_ref = band_edge(None)
    for L, a in zip(network.lengths_m, network.radii_m, strict=True):
        k = band_edge(a)
        scale = k / k_ref if k and k_ref else 1.0
        out.append(max(2, math.ceil(cells_per_lambda * scale * L / lambda_lin_m - 1e-9)))
    return tuple(out)
