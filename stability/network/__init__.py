"""Networks of tubes: the metric graph and its linear spectrum.

:mod:`stability.network.graph` holds the network (:class:`Network`,
:func:`network_from_graph`); the spectrum is built from the edge's linearised
operator (:mod:`~stability.network.edge`), the vertex matrix of the metric
graph (:mod:`~stability.network.vertex`, :mod:`~stability.network.kirchhoff`,
:mod:`~stability.network.secular`) and the engine's finite volumes
(:mod:`~stability.network.discrete`); :func:`network_modes`
(:mod:`~stability.network.modes`) is the entry point, returning
:class:`NetworkMode` (:mod:`~stability.network.shape`); the edges' short-wave
bands are :mod:`~stability.network.bands`.  The spectrum's names are
imported on first use, so ``import stability.network`` stays light (numpy only).
"""

from __future__ import annotations

import importlib

from .graph import BAG_KEYS, END_KINDS, Bag, Network, NetworkError, network_from_graph

_LAZY = {
    "NetworkMode": "shape",
    "EdgeBand": "bands",
    "network_modes": "modes",
    "short_wave_bands": "bands",
    "kirchhoff_wavenumbers": "kirchhoff",
    "discrete_modes": "discrete",
    "fv_layout": "discrete",
}

__all__ = ["BAG_KEYS", "END_KINDS", "Bag", "Network", "NetworkError", "network_from_graph", *_LAZY]


def __getattr__(name: str):
    # PEP 562: the spectrum (sympy, scipy) is imported when one of its names is asked for.
    if name in _LAZY:
        value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
