r"""A network of tubes as a metric graph: validated once, frozen, SI.

A network is a graph whose edges are tubes (a length and an equilibrium radius
each) and whose nodes are junctions or, at nodes of degree one, the tube's
ends.  Generators and file readers produce :mod:`networkx` graphs with the
attributes below; :func:`network_from_graph` checks one and returns the
:class:`Network` that the linear theory (:mod:`stability.network.spectrum`)
and the engine consume.

==========  =========  ==============================================================
attribute   on         meaning
==========  =========  ==============================================================
length      edge       length in the caller's unit (``length_unit_m`` metres each,
                       for scenes :math:`\lambda_{lin}`); or ``length_m`` in metres;
                       if neither, the distance between the two nodes' ``xy``
radius      edge       equilibrium radius in m (``radius_m`` also accepted);
                       default: the caller's (the parameter ``a``)
end         node       degree-one nodes only: ``"sealed"`` (no flux of fluid or
                       chemical, the default), ``"closed"`` (radius and
                       concentration held at equilibrium, fluid passes: the
                       paper's closed ends), ``"flow"`` (the imposed flux
                       :math:`Q(t)=J_{net}+J_{osc}\cos\omega t` into the network),
                       ``"bag"`` (a compliant reservoir, :class:`Bag`)
volume      node       a bag's volume [m^3]
stiffness   node       a bag's wall stiffness [Pa]
viscosity   node       a bag's wall viscosity [Pa s]
active      node       whether a bag's wall is active (default: the caller's
                       ``bag_defaults`` for all four)
xy          node       a position ``(x, y)`` in the unit of ``length``, for pictures
==========  =========  ==============================================================

An edge runs from its first node (``z = 0``) to its second (``z = L``): that
orientation is the sign of its flux.  A node's *degree* counts a self-loop
twice, so one edge from a node to itself is a ring: the periodic tube.

Errors are :class:`NetworkError`, one line naming the edge or node at fault.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Hashable, Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import networkx as nx

__all__ = ["BAG_KEYS", "END_KINDS", "Bag", "Network", "NetworkError", "network_from_graph"]

#: What a degree-one node can be; ``"junction"`` marks nodes of degree two or more.
END_KINDS: tuple[str, ...] = ("sealed", "closed", "flow", "bag")
#: A bag's node attributes.
BAG_KEYS: tuple[str, ...] = ("volume", "stiffness", "viscosity", "active")


class NetworkError(ValueError):
    """A network is not acceptable; the one-line message names the edge or node."""


@dataclass(frozen=True)
class Bag:
    r"""A compliant reservoir at the end of a tube: the fluid pooled at a growing front.

    Its volume is :math:`V=V_0(1+\epsilon)^2` and its wall obeys the tube's law
    with its own constants: the pressure of its fluid is
    :math:`\sigma=K\epsilon+\kappa\epsilon^3+\eta_b\partial_t\epsilon`, plus,
    if ``active``, the tube's contractile stress driven by the concentration of
    the chemical in it.  Its fluid and chemical join its node's (one pressure,
    one concentration), so its volume's change is the flux into the node.

    Attributes
    ----------
    volume_m3, stiffness_Pa, viscosity_Pa_s
        :math:`V_0`, :math:`K`, :math:`\eta_b`.
    active
        Whether the wall contracts with the chemical, as a tube's does.
    """

    volume_m3: float
    stiffness_Pa: float
    viscosity_Pa_s: float
    active: bool = False

    @property
    def wall_area_m2(self) -> float:
        r"""Its wall's area, a sphere's of its volume: :math:`(36\pi)^{1/3}V_0^{2/3}`
        (the wall the chemical is released from and captured on)."""
        return (36 * math.pi) ** (1 / 3) * self.volume_m3 ** (2 / 3)

    def wall_values(self, params) -> dict[str, float]:
        """Its wall's constants in place of the tube's parameters ``params``
        (:class:`~stability.parameters.Parameters`): ``E`` its stiffness, ``eta``
        its viscosity, ``sigma0`` zero unless it is active."""
        return {
            "E": self.stiffness_Pa,
            "eta": self.viscosity_Pa_s,
            "sigma0": params.sigma0 if self.active else 0.0,
        }


@dataclass(frozen=True)
class Network:
    """A validated network of tubes (SI units).

    Attributes
    ----------
    nodes
        The node names, as given (strings for scenes and files).
    edges
        ``(start, end)`` node indices per edge, ``z = 0`` at ``start``.
    lengths_m, radii_m
        Per edge: its length and equilibrium radius [m].
    ends
        Per node: ``"junction"`` (degree two or more) or its end kind
        (:data:`END_KINDS`).
    xy
        Per node, its position [m], or ``None`` if the input gave none.
    bags
        Per node, its :class:`Bag` (at ``"bag"`` ends) or ``None``; ``None``
        for a network without bags.
    """

    nodes: tuple[Hashable, ...]
    edges: tuple[tuple[int, int], ...]
    lengths_m: tuple[float, ...]
    radii_m: tuple[float, ...]
    ends: tuple[str, ...]
    xy: tuple[tuple[float, float], ...] | None = None
    bags: tuple[Bag | None, ...] | None = None

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    @cached_property
    def degree(self) -> np.ndarray:
        """Edge ends at each node (a self-loop counts twice)."""
        out = np.zeros(self.n_nodes, dtype=int)
        for u, v in self.edges:
            out[u] += 1
            out[v] += 1
        return out

    @property
    def total_length_m(self) -> float:
        return float(sum(self.lengths_m))

    @property
    def structure(self) -> tuple:
        """What a compiled program depends on: the edges and the end kinds (not the
        lengths, radii or positions, which are values)."""
        return (self.edges, self.ends)

    def edge_name(self, e: int) -> str:
        """``"u-v"``, the edge's nodes' names, for messages (``#e`` where two share them)."""
        u, v = self.edges[e]
        name = f"{self.nodes[u]}-{self.nodes[v]}"
        if sum(1 for f in self.edges if set(f) == {u, v}) > 1:
            name += f" #{e}"
        return name

    def bag(self, i: int) -> Bag | None:
        """Node ``i``'s :class:`Bag`, or None."""
        return None if self.bags is None else self.bags[i]

    def nodes_of_kind(self, kind: str) -> tuple[int, ...]:
        return tuple(i for i, k in enumerate(self.ends) if k == kind)

    def with_values(self, *, lengths_m=None, radii_m=None) -> Network:
        """The same network with new edge lengths or radii (validated positive)."""
        lengths = self.lengths_m if lengths_m is None else tuple(map(float, lengths_m))
        radii = self.radii_m if radii_m is None else tuple(map(float, radii_m))
        for name, values in (("length", lengths), ("radius", radii)):
            if len(values) != self.n_edges:
                raise NetworkError(f"{len(values)} {name} values for {self.n_edges} edges")
            for e, value in enumerate(values):
                _check_positive(self.edge_name(e), name, value)
        return Network(self.nodes, self.edges, lengths, radii, self.ends, self.xy, self.bags)

    def to_graph(self, *, length_unit_m: float = 1.0) -> nx.MultiGraph:
        """A :class:`networkx.MultiGraph` with ``length`` (in ``length_unit_m``),
        ``length_m``, ``radius``, ``end`` and ``xy``; :func:`network_from_graph` of
        it with the same unit gives this network back."""
        import networkx as nx

        G = nx.MultiGraph()
        for i, name in enumerate(self.nodes):
            attrs: dict = {"end": self.ends[i]} if self.ends[i] != "junction" else {}
            if self.xy is not None:
                attrs["xy"] = tuple(c / length_unit_m for c in self.xy[i])
            attrs |= _bag_attributes(self.bag(i))
            G.add_node(name, **attrs)
        for e, (u, v) in enumerate(self.edges):
            G.add_edge(
                self.nodes[u],
                self.nodes[v],
                length=self.lengths_m[e] / length_unit_m,
                radius=self.radii_m[e],
            )
        return G

    def to_dict(self) -> dict:
        """Plain, JSON-serialisable data (SI): what a run's ``meta`` records."""
        out = {
            "nodes": [str(n) for n in self.nodes],
            "edges": [list(e) for e in self.edges],
            "lengths_m": list(self.lengths_m),
            "radii_m": list(self.radii_m),
            "ends": list(self.ends),
        }
        if self.xy is not None:
            out["xy_m"] = [list(p) for p in self.xy]
        if self.bags is not None:
            out["bags"] = [_bag_attributes(b) or None for b in self.bags]
        return out

    @classmethod
    def from_dict(cls, data: Mapping) -> Network:
        """The network of :meth:`to_dict`'s data, validated again."""
        import networkx as nx

        G = nx.MultiGraph()
        nodes = list(data["nodes"])
        xy = data.get("xy_m")
        for i, name in enumerate(nodes):
            attrs = {} if data["ends"][i] == "junction" else {"end": data["ends"][i]}
            if xy is not None:
                attrs["xy"] = tuple(xy[i])
            attrs |= (data.get("bags") or [None] * len(nodes))[i] or {}
            G.add_node(name, **attrs)
        for (u, v), L, a in zip(data["edges"], data["lengths_m"], data["radii_m"], strict=True):
            G.add_edge(nodes[u], nodes[v], length_m=L, radius=a)
        return network_from_graph(G, default_radius_m=1.0)


def _bag_attributes(bag: Bag | None) -> dict:
    if bag is None:
        return {}
    return {
        "volume": bag.volume_m3,
        "stiffness": bag.stiffness_Pa,
        "viscosity": bag.viscosity_Pa_s,
        "active": bag.active,
    }


def _bag(name, attrs: Mapping, defaults: Mapping) -> Bag:
    """The :class:`Bag` of node ``name`` from its attributes and the defaults."""
    values = {}
    for key in ("volume", "stiffness", "viscosity"):
        value = attrs.get(key, defaults.get(key))
        if value is None:
            raise NetworkError(f'node {name}: end = "bag" needs a {key}')
        if not _number(value) or not math.isfinite(value) or value <= 0:
            raise NetworkError(f"node {name}: {key} must be a positive number, got {value!r}")
        values[key] = float(value)
    active = attrs.get("active", defaults.get("active", False))
    if not isinstance(active, bool | np.bool_):
        raise NetworkError(f"node {name}: active must be true or false, got {active!r}")
    return Bag(values["volume"], values["stiffness"], values["viscosity"], bool(active))


def _number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _check_positive(where: str, name: str, value) -> None:
    if not _number(value) or not math.isfinite(value):
        raise NetworkError(f"edge {where}: {name} must be a finite number, got {value!r}")
    if value <= 0:
        raise NetworkError(f"edge {where}: {name} must be > 0, got {value!r}")


def _components(G: nx.Graph) -> list[list]:
    import networkx as nx

    return sorted(
        (sorted(map(str, c)) for c in nx.connected_components(G)), key=lambda c: (-len(c), c)
    )


def network_from_graph(
    G: nx.Graph,
    *,
    length_unit_m: float = 1.0,
    default_radius_m: float,
    order=None,
    bag_defaults: Mapping | None = None,
) -> Network:
    """Check a :mod:`networkx` graph of tubes and return its :class:`Network`.

    Parameters
    ----------
    G
        A ``Graph`` or ``MultiGraph`` (directed ones are read undirected, each
        edge from its source), with the attributes of the module's table.
    length_unit_m
        Metres per unit of the ``length`` and ``xy`` attributes (scenes:
        :math:`\\lambda_{lin}`).
    default_radius_m
        The radius of an edge without ``radius`` (scenes: the parameter ``a``).
    order
        The edges in the order (and orientation) wanted, as ``(u, v, key)`` of a
        multigraph or ``(u, v)`` of a graph; default: networkx's order.  A scene's
        edge list keeps its own order this way.
    bag_defaults
        ``volume``, ``stiffness``, ``viscosity``, ``active`` of a bag whose node
        does not give them.

    Raises
    ------
    NetworkError
        For an empty or disconnected graph, a length or radius that is not a
        positive number, an unknown end kind, or an end on a node of degree
        other than one; the message names the edge or node.
    """
    if G.number_of_edges() == 0:
        raise NetworkError("the network has no edges")
    undirected = G.to_undirected(as_view=False) if G.is_directed() else G
    parts = _components(undirected)
    if len(parts) > 1:
        other = ", ".join(parts[1][:5]) + (", ..." if len(parts[1]) > 5 else "")
        raise NetworkError(
            f"the network is disconnected: {len(parts)} parts; node(s) {other} cannot be "
            f"reached from node {parts[0][0]}"
        )
    names = list(G.nodes)
    index = {n: i for i, n in enumerate(names)}
    xy_given = [G.nodes[n].get("xy") for n in names]
    positions = None
    if all(p is not None for p in xy_given):
        positions = []
        for n, p in zip(names, xy_given, strict=True):
            if (
                not isinstance(p, list | tuple | np.ndarray)
                or len(p) != 2
                or not all(_number(c) and math.isfinite(c) for c in p)
            ):
                raise NetworkError(f"node {n}: xy must be two finite numbers, got {p!r}")
            positions.append((float(p[0]) * length_unit_m, float(p[1]) * length_unit_m))

    edges, lengths, radii = [], [], []
    if order is None:
        items = G.edges(keys=True, data=True) if G.is_multigraph() else G.edges(data=True)
    else:
        items = [(*e, G.edges[e]) for e in order]
        if len(items) != G.number_of_edges():
            raise NetworkError(f"order lists {len(items)} of the {G.number_of_edges()} edges")
    for item in items:
        u, v, data = item[0], item[1], item[-1]
        where = f"{u}-{v}"
        if "length" in data and "length_m" in data:
            raise NetworkError(f"edge {where}: length and length_m are both given; give one")
        if "length_m" in data:
            length = data["length_m"]
            _check_positive(where, "length_m", length)
        elif "length" in data:
            _check_positive(where, "length", data["length"])
            length = data["length"] * length_unit_m
        elif positions is not None and u != v:
            length = math.dist(positions[index[u]], positions[index[v]])
            if length <= 0:
                raise NetworkError(f"edge {where}: no length, and its nodes' xy coincide")
        else:
            raise NetworkError(f"edge {where}: no length (give length, or xy on both nodes)")
        radius = data.get("radius", data.get("radius_m", default_radius_m))
        _check_positive(where, "radius", radius)
        edges.append((index[u], index[v]))
        lengths.append(float(length))
        radii.append(float(radius))

    degree = np.zeros(len(names), dtype=int)
    for u, v in edges:
        degree[u] += 1
        degree[v] += 1
    ends = []
    bags: list[Bag | None] = []
    for i, n in enumerate(names):
        kind = G.nodes[n].get("end")
        attrs = G.nodes[n]
        given = [k for k in BAG_KEYS if k in attrs]
        if given and kind != "bag":
            raise NetworkError(f'node {n}: {given[0]} is a bag\'s; it needs end = "bag"')
        bags.append(_bag(n, attrs, bag_defaults or {}) if kind == "bag" else None)
        if kind is None:
            ends.append("sealed" if degree[i] == 1 else "junction")
            continue
        if not isinstance(kind, str) or kind not in END_KINDS:
            known = ", ".join(f'"{k}"' for k in END_KINDS)
            raise NetworkError(f"node {n}: end must be one of {known}, got {kind!r}")
        if degree[i] != 1:
            raise NetworkError(
                f'node {n}: end = "{kind}" needs a node of degree 1 (a tube\'s end), '
                f"but {degree[i]} edge ends meet there"
            )
        ends.append(kind)
    return Network(
        nodes=tuple(names),
        edges=tuple(edges),
        lengths_m=tuple(lengths),
        radii_m=tuple(radii),
        ends=tuple(ends),
        xy=None if positions is None else tuple(positions),
        bags=tuple(bags) if any(b is not None for b in bags) else None,
    )
