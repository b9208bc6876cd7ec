r"""The sizes compiled programs are made for: :func:`bucket`.

Every array size is a program of its own (seconds to compile), so nearby sizes
are padded to one: a batch's number of members
(:func:`simulate.engine.integrate.batch_size`) and a network grid's points,
edges and nodes (:mod:`simulate.engine.network_grid`).  No JAX here: the
commands that only plan runs use it too.
"""

from __future__ import annotations

__all__ = ["bucket", "network_sizes"]


def bucket(n: int) -> int:
    r"""The least size at least ``n`` of the form :math:`2^k` or :math:`3\cdot2^k`
    (1, 2, 3, 4, 6, 8, 12, 16, 24, ...; 0 for 0)."""
    if n <= 2:
        return max(n, 0)
    power = 1 << (n - 1).bit_length()  # the least power of two >= n
    return 3 * power // 4 if 3 * power // 4 >= n else power


def network_sizes(network, cells) -> tuple[int, int, int, int, bool]:
    """The static sizes of a network's grid: padded interior points, nodes and
    edges, the flow nodes, whether a node is held (the program's shape: networks
    with equal sizes run one compiled program)."""
    interior = sum(cells) - network.n_edges
    return (
        bucket(max(interior, 1)),
        bucket(network.n_nodes),
        bucket(network.n_edges),
        len(network.nodes_of_kind("flow")),
        bool(network.nodes_of_kind("closed")),
    )
