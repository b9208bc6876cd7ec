"""Networks of tubes: generators (:mod:`simulate.networks.generators`) and files
(:mod:`simulate.networks.files`), all producing :mod:`networkx` graphs that
:func:`stability.network.network_from_graph` validates."""

from simulate.networks.files import read_network_file, write_network_file
from simulate.networks.generators import (
    GENERATORS,
    lattice,
    random_network,
    ring,
    ring_with_chords,
    star,
)

__all__ = [
    "GENERATORS",
    "lattice",
    "random_network",
    "read_network_file",
    "ring",
    "ring_with_chords",
    "star",
    "write_network_file",
]
