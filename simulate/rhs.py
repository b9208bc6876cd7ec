r"""The semi-discrete right-hand side, shared by every grid.

The state has shape ``(M, 2, N)``: ``y[:, 0]`` is :math:`A=(a/a^*)^2`,
``y[:, 1]`` is :math:`g=\mathcal C/\mathcal C^*` (see :mod:`simulate.terms`
for the equations).  One evaluation:

1. pointwise stress :math:`P`, mobility :math:`m` and :math:`c=2(1+\epsilon)/\eta`;
2. the elliptic solve for the total stress :math:`\sigma` (the grid's solver);
3. the volume flux :math:`q=-m\,\partial_z\sigma` on the faces and
   :math:`\partial_tA=-\partial_zq`;
4. the chemical flux and :math:`\partial_tg=R-\partial_zF`;
5. the grid's projection (de-aliasing, cut-off) and fixed ends.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .terms import Terms

__all__ = ["RightHandSide", "fields"]


def fields(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(eps, g)`` from a state ``y`` of shape ``(..., 2, N)``."""
    return np.sqrt(y[..., 0, :]) - 1.0, y[..., 1, :]


@dataclass
class RightHandSide:
    """``f(t, y, L) -> dy/dt`` for a batch of tubes.

    Parameters
    ----------
    terms
        The model's enabled terms.
    grid
        A :class:`~simulate.grids.SpectralGrid` or :class:`~simulate.grids.FDGrid`.
    inflow
        For ``flow`` ends: ``Q(t) / (pi a*^2)`` [m/s] at ``z = 0`` for times ``t`` (shape ``(M,)``).
    """

    terms: Terms
    grid: object
    inflow: Callable[[np.ndarray], np.ndarray] | None = None
    nfev: int = 0
    # The last stress solved for: the next stage's state is close to this one,
    # so it starts the iterative (spectral) solve a few iterations from the end.
    # Only a guess: a batch whose members changed reuses it if the shape fits.
    _guess: np.ndarray | None = field(default=None, repr=False)

    def stress_and_flux(self, t, y, L):
        """Total stress at the nodes, volume flux on the faces and the inflow."""
        eps, g = fields(y)
        return self._mechanics(t, eps, g, L)

    def _mechanics(self, t, eps, g, L):
        T = self.terms
        P = T.stress(eps, g)
        q_left = self.inflow(t) if self.inflow is not None else None
        guess = self._guess if self._guess is not None and self._guess.shape == P.shape else P
        sigma, q = self.grid.stress_flux(T.viscous(eps), T.mobility(eps), P, L, guess, q_left)
        # a member whose solve failed (NaN) must not start the next solve from NaN
        failed = ~np.isfinite(sigma).all(axis=-1)
        self._guess = np.where(failed[:, None], P, sigma) if failed.any() else sigma
        return sigma, q, q_left

    def __call__(self, t, y, L):
        self.nfev += 1
        # A stage of a too-long step can leave the physical states (A <= 0 is
        # a radius through zero).  Such members get NaN tendencies, so the
        # stepper rejects the step or, at fixed steps, fails that member with a
        # message, instead of the elliptic solver failing for the whole batch.
        # (min(A) > 0 is False for NaN; a sum is finite only if every term is.)
        bad = ~(y[:, 0].min(axis=-1) > 0) | ~np.isfinite(y[:, 1].sum(axis=-1))
        if bad.any():
            y = y.copy()
            y[bad] = 1.0
            dy = self._tendencies(t, y, L)
            dy[bad] = np.nan
            return dy
        return self._tendencies(t, y, L)

    def _tendencies(self, t, y, L):
        T, grid = self.terms, self.grid
        A, g = y[:, 0], y[:, 1]
        eps = np.sqrt(A)
        eps -= 1.0
        _, q, q_left = self._mechanics(t, eps, g, L)

        ct = g / A  # c / c*
        F = None
        chem_left = None
        if T.advects:
            F = grid.to_faces(ct) * q
            if q_left is not None:
                # inflowing fluid carries the equilibrium concentration; outflow the local one
                chem_left = np.where(q_left > 0, q_left, q_left * ct[:, 0])
        if T.dispersivity is not None:
            Af = grid.to_faces(A)
            D = T.dispersivity(q * q / Af)
            diffusive = D * Af * grid.grad(ct, L)
            F = -diffusive if F is None else F - diffusive
        return grid.tendencies(q, T.reaction(eps, g), F, L, q_left, chem_left)
