r"""Grids: where fields live, how they are differentiated, and how the tube ends act.

Both grids offer the same small interface to :mod:`simulate.rhs` (arrays have a
leading batch axis ``M`` and the tube length ``L`` is an array of shape
``(M, 1)``, so growing tubes and batches need nothing special):

``to_faces(f)``, ``grad(f, L)``, ``div(F, L, left, right)``, ``solve_stress(...)``,
``project(dy, L)``, ``nodes(L)``.

* :class:`SpectralGrid` -- periodic, Fourier pseudo-spectral.  Faces are the
  nodes; derivatives are exact for band-limited fields.  Tendencies are
  de-aliased by the 2/3 rule.
* :class:`FDGrid` -- second-order finite volumes on a staggered grid: the
  fields at the nodes, fluxes at the faces half-way between them.  Ends:
  ``periodic``; ``closed`` (radius and concentration held at equilibrium at both
  ends, as in the paper's Methods; fluid may still cross them); ``sealed``
  (zero flux of fluid and chemical at both ends); ``flow`` (the volume flux
  :math:`Q(t)` imposed at :math:`z=0`, inflowing fluid at equilibrium
  concentration; radius and concentration at equilibrium at :math:`z=L`).
  End nodes with a flux condition get half cells.

The *cut-off* regularisation removes from the tendencies every wavenumber
above ``k_cut`` (the edge of the stationary short-wave band of the linear
theory); on the finite-difference grid the projection uses the even/odd
extension that matches each end's condition, so it keeps the boundary values
and the volume integral.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .elliptic import pcg_fourier, solve_cyclic_tridiagonal, solve_tridiagonal

__all__ = ["SpectralGrid", "FDGrid", "BOUNDARIES"]

BOUNDARIES = ("periodic", "closed", "sealed", "flow")


def _mode_numbers(n: int) -> np.ndarray:
    return np.arange(n // 2 + 1, dtype=float)


@dataclass
class SpectralGrid:
    """Periodic Fourier grid of ``n`` points (``n`` even)."""

    n: int
    k_cut: float = math.inf
    dealias: bool = True
    boundary: str = "periodic"
    rtol: float = 1e-10

    def __post_init__(self) -> None:
        if self.n % 2:
            raise ValueError(f"the spectral grid needs an even n, got {self.n}")
        self.size = self.n
        self._m = _mode_numbers(self.n)
        self._ik_unit = 2j * math.pi * self._m
        self._ik_unit[-1] = 0.0  # the Nyquist mode has no derivative
        self.iterations = 0

    def nodes(self, L):
        return np.asarray(L).reshape(-1, 1) * np.arange(self.n) / self.n

    def wavenumbers(self, L) -> np.ndarray:
        return 2 * math.pi * self._m / np.asarray(L).reshape(-1, 1)

    def _d(self, f, L):
        return np.fft.irfft(np.fft.rfft(f) * (self._ik_unit / L), n=self.n)

    def to_faces(self, f):
        return f

    def grad(self, f, L):
        return self._d(f, L)

    def div(self, F, L, left=None, right=None):
        return self._d(F, L)

    def mask(self, L) -> np.ndarray:
        keep = np.ones((np.asarray(L).reshape(-1, 1).shape[0], self._m.size), dtype=bool)
        if self.dealias:
            keep &= self._m <= self.n // 3
        if math.isfinite(self.k_cut):
            keep &= self.wavenumbers(L) <= self.k_cut
        return keep

    def project(self, f, L):
        """Remove masked modes from ``f`` of shape ``(M, ..., n)``."""
        keep = self.mask(L)
        shape = (keep.shape[0],) + (1,) * (f.ndim - 2) + (keep.shape[1],)
        return np.fft.irfft(np.fft.rfft(f) * keep.reshape(shape), n=self.n)

    def solve_stress(self, c, m, rhs, L, guess, q_left=None):
        """Solve ``c s - d/dz(m ds/dz) = rhs`` by Fourier-preconditioned CG."""

        def apply(s):
            return c * s - self._d(m * self._d(s, L), L)

        k2 = (2 * math.pi * self._m / L) ** 2
        symbol = c.mean(axis=-1, keepdims=True) + m.mean(axis=-1, keepdims=True) * k2
        x, its = pcg_fourier(apply, rhs, guess, symbol, rtol=self.rtol)
        self.iterations += its
        return x

    def dirichlet(self, dy):
        return dy


@dataclass
class FDGrid:
    """Second-order staggered finite-volume grid with ``n`` cells.

    ``periodic``: ``n`` nodes; otherwise ``n + 1`` nodes including both ends.
    """

    n: int
    boundary: str = "closed"
    k_cut: float = math.inf

    def __post_init__(self) -> None:
        if self.boundary not in BOUNDARIES:
            raise ValueError(f"unknown boundary {self.boundary!r}; known: {', '.join(BOUNDARIES)}")
        self.periodic = self.boundary == "periodic"
        self.size = self.n if self.periodic else self.n + 1
        self.iterations = 0
        # Which ends hold their values (Dirichlet) and which get a flux.
        self.fixed_left = self.boundary == "closed"
        self.fixed_right = self.boundary in ("closed", "flow")

    def nodes(self, L):
        return np.asarray(L).reshape(-1, 1) * np.arange(self.size) / self.n

    def _dz(self, L):
        return np.asarray(L).reshape(-1, 1) / self.n

    def to_faces(self, f):
        if self.periodic:
            return 0.5 * (f + np.roll(f, -1, axis=-1))
        return 0.5 * (f[..., 1:] + f[..., :-1])

    def grad(self, f, L):
        if self.periodic:
            return (np.roll(f, -1, axis=-1) - f) / self._dz(L)
        return (f[..., 1:] - f[..., :-1]) / self._dz(L)

    def div(self, F, L, left=None, right=None):
        """Divergence at the nodes of face fluxes ``F``; ``left``/``right`` are
        the fluxes through the ends (ignored at fixed ends)."""
        dz = self._dz(L)
        if self.periodic:
            return (F - np.roll(F, 1, axis=-1)) / dz
        out = np.zeros(F.shape[:-1] + (self.size,))
        out[..., 1:-1] = (F[..., 1:] - F[..., :-1]) / dz
        if not self.fixed_left:
            out[..., 0] = (F[..., 0] - (0.0 if left is None else left)) / (0.5 * dz[..., 0])
        if not self.fixed_right:
            out[..., -1] = ((0.0 if right is None else right) - F[..., -1]) / (0.5 * dz[..., 0])
        return out

    def dirichlet(self, dy):
        """Zero the tendencies of fixed end nodes."""
        if self.fixed_left:
            dy[..., 0] = 0.0
        if self.fixed_right:
            dy[..., -1] = 0.0
        return dy

    def solve_stress(self, c, m, rhs, L, guess=None, q_left=None):
        """Solve ``c s - d/dz(m ds/dz) = rhs`` with the ends' conditions.

        At a fixed end the radius does not move, so ``s = rhs / c`` there
        (``s = P``); at a flux end the half cell balances the imposed flux
        ``q_left`` (zero for ``sealed``).
        """
        dz2 = self._dz(L) ** 2
        mf = self.to_faces(m) / dz2
        if self.periodic:
            lower = -np.roll(mf, 1, axis=-1)
            upper = -mf
            diag = c + mf + np.roll(mf, 1, axis=-1)
            return solve_cyclic_tridiagonal(lower, diag, upper, rhs)
        M = rhs.shape[0]
        lower = np.zeros((M, self.size))
        upper = np.zeros((M, self.size))
        lower[:, 1:-1] = -mf[:, :-1]
        upper[:, 1:-1] = -mf[:, 1:]
        diag = c.copy()
        diag[:, 1:-1] += mf[:, :-1] + mf[:, 1:]
        b = rhs.copy()
        if self.fixed_left:
            pass  # row 0: c s = rhs
        else:
            upper[:, 0] = -2 * mf[:, 0]
            diag[:, 0] += 2 * mf[:, 0]
            if q_left is not None:
                b[:, 0] += 2 * q_left / self._dz(L)[:, 0]
        if not self.fixed_right:
            lower[:, -1] = -2 * mf[:, -1]
            diag[:, -1] += 2 * mf[:, -1]
        return solve_tridiagonal(lower, diag, upper, b)

    # -- the cut-off projection -------------------------------------------------
    def _extend(self, f):
        """Periodic extension matching the ends: odd about a fixed end, even about a flux end."""
        if self.periodic:
            return f, 1
        inner = f[..., 1:-1][..., ::-1]
        s_left = -1.0 if self.fixed_left else 1.0
        s_right = -1.0 if self.fixed_right else 1.0
        if s_left == s_right:  # closed or sealed: period 2L
            return np.concatenate([f, s_right * inner], axis=-1), 2
        # flow: odd about L (the first half period), even about 0: f(4L - z) = f(z).
        half = np.concatenate([f, s_right * inner], axis=-1)  # z in [0, 2L)
        full = np.concatenate([half, -f[..., :1], half[..., 1:][..., ::-1]], axis=-1)
        return full, 4

    def project(self, f, L):
        if not math.isfinite(self.k_cut):
            return f
        ext, factor = self._extend(f)
        n_ext = ext.shape[-1]
        m = _mode_numbers(n_ext)
        k = 2 * math.pi * m / (factor * np.asarray(L).reshape(-1, 1))
        keep = k <= self.k_cut
        shape = (keep.shape[0],) + (1,) * (f.ndim - 2) + (keep.shape[1],)
        out = np.fft.irfft(np.fft.rfft(ext) * keep.reshape(shape), n=n_ext)
        return out[..., : self.size]
