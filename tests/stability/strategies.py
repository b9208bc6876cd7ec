"""Hypothesis strategies and samplers for parameter sets near the paper's values."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from stability.parameters import PARAMETER_NAMES, Parameters

PAPER = Parameters()


def parameters(factor: float = 10.0) -> st.SearchStrategy[Parameters]:
    """Every parameter log-uniform in ``[p/factor, p*factor]`` around the paper's ``p``."""
    span = float(np.log10(factor))
    exponents = st.tuples(*[st.floats(-span, span) for _ in PARAMETER_NAMES])
    return exponents.map(
        lambda u: Parameters(
            **{
                name: getattr(PAPER, name) * 10.0**e
                for name, e in zip(PARAMETER_NAMES, u, strict=True)
            }
        )
    )


def random_parameters(rng: np.random.Generator, n: int, factor: float = 10.0) -> list[Parameters]:
    """``n`` seeded samples of the same distribution."""
    base = np.array([getattr(PAPER, name) for name in PARAMETER_NAMES])
    rows = base * factor ** rng.uniform(-1.0, 1.0, (n, base.size))
    return [Parameters(**dict(zip(PARAMETER_NAMES, map(float, r), strict=True))) for r in rows]
