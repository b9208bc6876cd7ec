"""The exact linear solution on a periodic grid, for tests against the engine."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm


def mode_one_propagator(J: np.ndarray, x: np.ndarray, t: float) -> np.ndarray:
    """``exp(J t)`` on mode 1 (cos and sin of A and g at phases ``x``), zero elsewhere.

    The periodic grid's operators are circulant, so mode 1 is an invariant
    subspace and the exponential is taken there (the whole ``J`` holds fast
    decaying modes whose exponential overflows in scaling and squaring).  The
    caller checks the invariance it relies on with :func:`mode_one_residual`.
    """
    B, Bp = _basis(x)
    return B @ expm(Bp @ J @ B * t) @ Bp


def mode_one_residual(J: np.ndarray, x: np.ndarray) -> float:
    """How far ``J`` maps mode 1 out of itself, relative to ``|J B|``."""
    B, Bp = _basis(x)
    JB = J @ B
    return float(np.abs(JB - B @ (Bp @ JB)).max() / np.abs(JB).max())


def _basis(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    zero = np.zeros_like(x)
    B = np.stack(
        [np.r_[np.cos(x), zero], np.r_[np.sin(x), zero]]
        + [np.r_[zero, np.cos(x)], np.r_[zero, np.sin(x)]],
        axis=1,
    )
    return B, np.linalg.pinv(B)
