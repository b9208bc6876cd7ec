"""Network files: GraphML and networkx node-link JSON, read with networkx.

:func:`read_network_file` reads either format into a :class:`networkx.MultiGraph`
with the attributes of :mod:`stability.network.graph` (``length``/``length_m`` and
``radius`` on edges, ``end`` and ``xy`` on nodes; a GraphML ``xy`` is two node
attributes ``x`` and ``y``, or one string ``"x,y"``), and refuses what networkx
would silently repair: an edge to a node the file does not declare (networkx
adds the node), and in a node-link file that is not a multigraph two edges
between the same nodes (networkx keeps one).  A GraphML file lists each edge as
its own element, so two edges between the same nodes are two parallel tubes.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import networkx as nx

from stability.network import NetworkError

__all__ = ["read_network_file", "write_network_file", "FORMATS"]

#: File suffixes and their formats.
FORMATS = {".graphml": "graphml", ".json": "node-link JSON"}


def _xy(attrs: dict, where: str) -> None:
    """Fold GraphML's ``x``/``y`` (or an ``"x,y"`` string) into ``xy``."""
    if "x" in attrs or "y" in attrs:
        if "x" not in attrs or "y" not in attrs:
            raise NetworkError(f"{where}: needs both x and y, or neither")
        attrs["xy"] = (attrs.pop("x"), attrs.pop("y"))
    elif isinstance(attrs.get("xy"), str):
        try:
            attrs["xy"] = tuple(float(c) for c in attrs["xy"].split(","))
        except ValueError:
            raise NetworkError(f"{where}: xy must be 'x,y', got {attrs['xy']!r}") from None


def _graphml(path: Path) -> nx.MultiGraph:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise NetworkError(f"{path}: not valid GraphML: {exc}") from None
    ns = root.tag.partition("}")[0] + "}" if root.tag.startswith("{") else ""
    declared = {n.get("id") for n in root.iter(f"{ns}node")}
    for edge in root.iter(f"{ns}edge"):
        for end in ("source", "target"):
            if edge.get(end) not in declared:
                raise NetworkError(
                    f"{path}: an edge {edge.get('source')}-{edge.get('target')} names node "
                    f"{edge.get(end)}, which the file does not declare"
                )
    try:
        G = nx.read_graphml(path, force_multigraph=True)
    except (nx.NetworkXError, ValueError, KeyError) as exc:
        raise NetworkError(f"{path}: not a readable GraphML graph: {exc}") from None
    return nx.MultiGraph(G)


def _node_link(path: Path) -> nx.MultiGraph:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise NetworkError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(data, dict) or "nodes" not in data:
        raise NetworkError(f"{path}: not a networkx node-link graph (no 'nodes' list)")
    key = "edges" if "edges" in data else "links"
    links = data.get(key, [])
    ids = [n.get("id") for n in data["nodes"] if isinstance(n, dict)]
    known = set(map(str, ids))
    seen = set()
    for link in links:
        u, v = str(link.get("source")), str(link.get("target"))
        for end in (u, v):
            if end not in known:
                raise NetworkError(
                    f"{path}: an edge {u}-{v} names node {end}, which the file does not declare"
                )
        pair = (frozenset((u, v)), link.get("key")) if data.get("multigraph") else frozenset((u, v))
        if pair in seen:
            how = "key" if data.get("multigraph") else "multigraph: false"
            raise NetworkError(
                f"{path}: two edges {u}-{v} that the file cannot tell apart ({how}); "
                "make it a multigraph with distinct keys, or remove one"
            )
        seen.add(pair)
    try:
        G = nx.node_link_graph(data, edges=key)
    except (nx.NetworkXError, KeyError, TypeError) as exc:
        raise NetworkError(f"{path}: not a readable node-link graph: {exc}") from None
    return nx.MultiGraph(G)


def read_network_file(path: str | Path) -> nx.MultiGraph:
    """Read a ``.graphml`` or node-link ``.json`` network file.

    Raises
    ------
    NetworkError
        For a missing or unreadable file, an unknown suffix, an edge to an
        undeclared node, or duplicate edges the format cannot tell apart.
    """
    path = Path(path)
    kind = FORMATS.get(path.suffix.lower())
    if kind is None:
        raise NetworkError(f"{path}: unknown network format; known: {', '.join(FORMATS)}")
    if not path.is_file():
        raise NetworkError(f"{path}: no such network file")
    G = _graphml(path) if kind == "graphml" else _node_link(path)
    for n, attrs in G.nodes(data=True):
        _xy(attrs, f"{path}: node {n}")
    return G


def write_network_file(G: nx.Graph, path: str | Path) -> Path:
    """Write ``G`` as GraphML or node-link JSON, by the suffix (``xy`` as ``x``, ``y``)."""
    path = Path(path)
    kind = FORMATS.get(path.suffix.lower())
    if kind is None:
        raise NetworkError(f"{path}: unknown network format; known: {', '.join(FORMATS)}")
    H = nx.MultiGraph(G)
    if kind == "graphml":
        for _, attrs in H.nodes(data=True):
            if "xy" in attrs:
                attrs["x"], attrs["y"] = (float(c) for c in attrs.pop("xy"))
        nx.write_graphml(H, path)
    else:
        data = nx.node_link_data(H, edges="edges")
        for node in data["nodes"]:
            if "xy" in node:
                node["xy"] = list(node["xy"])
        path.write_text(json.dumps(data, indent=1), encoding="utf-8")
    return path
