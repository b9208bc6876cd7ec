"""The stationary short-wave band of a network's edges, each at its own radius."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import Model
from ..parameters import Parameters
from .graph import Network

__all__ = ["EdgeBand", "short_wave_bands"]


@dataclass(frozen=True)
class EdgeBand:
    """The stationary short-wave band of the edges of one radius.

    ``lambda_below_m``: wavelengths below it have a positive real growth rate
    (``None``: no band reaching :math:`k\\to\\infty`); ``growth_limit_per_s`` the
    growth rate as :math:`k\\to\\infty`; ``stationary_bands_m`` every interval
    of wavelengths with a positive real eigenvalue (as the tube's report).
    """

    radius_m: float
    edges: tuple[int, ...]
    lambda_below_m: float | None
    growth_limit_per_s: float
    stationary_bands_m: tuple[tuple[float, float], ...]


def short_wave_bands(
    network: Network, params: Parameters | None = None, model: Model | None = None
) -> tuple[EdgeBand, ...]:
    """The tube's stationary band at each distinct edge radius (smallest first)."""
    from ..spectrum import analyse

    params = params or Parameters()
    model = model or Model()
    radii = np.asarray(network.radii_m)
    out = []
    for a in np.unique(radii):
        sp_ = analyse(params.replace(a=float(a)), model)
        edge_k = sp_.stationary_band_edge_k_per_m
        out.append(
            EdgeBand(
                radius_m=float(a),
                edges=tuple(int(e) for e in np.flatnonzero(radii == a)),
                lambda_below_m=None if edge_k is None else 2 * math.pi / edge_k,
                growth_limit_per_s=sp_.growth_rate_limit_per_s,
                stationary_bands_m=sp_.stationary_bands_m,
            )
        )
    return tuple(out)
