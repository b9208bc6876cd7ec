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

from .elliptic import chebyshev, parseval_dot, solve_cyclic_spd, solve_tridiagonal

__all__ = ["SpectralGrid", "FDGrid", "BOUNDARIES"]

BOUNDARIES = ("periodic", "closed", "sealed", "flow")


def _mode_numbers(n: int) -> np.ndarray:
    return np.arange(n // 2 + 1, dtype=float)


def _next(f):
    """``f[..., i + 1]`` on a periodic grid (cheaper than ``np.roll``)."""
    return np.concatenate((f[..., 1:], f[..., :1]), axis=-1)


def _prev(f):
    """``f[..., i - 1]`` on a periodic grid."""
    return np.concatenate((f[..., -1:], f[..., :-1]), axis=-1)


class _MaskCache:
    """The last projection mask and the lengths it was made for (a tube that does
    not grow asks for the same mask at every stage)."""

    def __init__(self, make):
        self.make = make
        self.key = None
        self.value = None

    def __call__(self, L):
        L = np.asarray(L, dtype=float).reshape(-1, 1)
        key = L.tobytes()
        if key != self.key:
            self.key, self.value = key, self.make(L)
        return self.value


@dataclass
class SpectralGrid:
    """Periodic Fourier grid of ``n`` points (``n`` even).

    ``rtol`` is the relative error of each stress solve in the operator's
    energy norm (:func:`simulate.elliptic.chebyshev`).
    """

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
        self._mask = _MaskCache(self._make_mask)
        self._dot = parseval_dot(self.n)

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

    def _make_mask(self, L) -> np.ndarray:
        keep = np.ones((L.shape[0], self._m.size), dtype=bool)
        if self.dealias:
            keep &= self._m <= self.n // 3
        if math.isfinite(self.k_cut):
            keep &= self.wavenumbers(L) <= self.k_cut
        return keep

    def mask(self, L) -> np.ndarray:
        return self._mask(L).copy()

    def project(self, f, L):
        """Remove masked modes from ``f`` of shape ``(M, ..., n)``."""
        keep = self._mask(L)
        shape = (keep.shape[0],) + (1,) * (f.ndim - 2) + (keep.shape[1],)
        return np.fft.irfft(np.fft.rfft(f) * keep.reshape(shape), n=self.n)

    def solve_stress(self, c, m, rhs, L, guess, q_left=None):
        """Solve ``c s - d/dz(m ds/dz) = rhs`` by preconditioned Chebyshev iteration.

        The preconditioner is the same operator with the coefficients replaced
        by their means, which is diagonal in Fourier space, so the iteration
        runs on the Fourier coefficients (two FFT calls per iteration, the
        real-space inner product by Parseval).  Its Rayleigh quotient against
        the operator lies between the smallest and the largest of ``c/mean(c)``
        and ``m/mean(m)``: exact eigenvalue bounds, which Chebyshev needs and
        which make the iteration count known in advance.  For deformations of
        ten percent ``m`` varies by a factor of about 1.6, and the solve takes
        about six iterations from a warm start (CG took ten for the same
        accuracy, with three inner products each: :mod:`simulate.elliptic`).
        """
        return self._irfft(self._solve_hat(c, m, np.fft.rfft(rhs), L, guess))

    def _irfft(self, f_hat):
        return np.fft.irfft(f_hat, n=self.n)

    def _solve_hat(self, c, m, rhs_hat, L, guess):
        """The ``rfft`` of the stress from that of the right-hand side."""
        L = np.asarray(L).reshape(-1, 1)
        ik = self._ik_unit / L
        n = self.n
        M = rhs_hat.shape[0]
        both = np.empty((M, 2, self._m.size), dtype=complex)
        cm = np.stack([c, m], axis=1)

        def apply(s_hat):
            both[:, 0] = s_hat
            np.multiply(s_hat, ik, out=both[:, 1])
            real = np.fft.irfft(both, n=n)  # s and ds/dz
            real *= cm
            back = np.fft.rfft(real)  # c s and m ds/dz
            out = back[:, 0]
            out -= ik * back[:, 1]
            return out

        # the preconditioner's symbol from the operator's own derivative (so the
        # Nyquist mode, which has none, gets none here either)
        k2 = ik.imag**2
        c_mean = c.mean(axis=-1, keepdims=True)
        m_mean = m.mean(axis=-1, keepdims=True)
        symbol = c_mean + m_mean * k2
        c_ratio, m_ratio = c / c_mean, m / m_mean
        bounds = (
            np.minimum(c_ratio.min(axis=-1), m_ratio.min(axis=-1)),
            np.maximum(c_ratio.max(axis=-1), m_ratio.max(axis=-1)),
        )
        x, its = chebyshev(
            apply,
            rhs_hat,
            np.fft.rfft(guess),
            lambda r: r / symbol,
            bounds,
            rtol=self.rtol,
            dot=self._dot,
        )
        self.iterations += its
        return x

    def stress_flux(self, c, m, P, L, guess, q_left=None):
        """The total stress and the volume flux ``q = -m ds/dz`` (at the nodes)."""
        s_hat = self._solve_hat(c, m, np.fft.rfft(c * P), L, guess)
        ik = self._ik_unit / np.asarray(L).reshape(-1, 1)
        sigma, ds = np.fft.irfft(np.stack([s_hat, ik * s_hat], axis=1), n=self.n).transpose(1, 0, 2)
        return sigma, -m * ds

    def tendencies(self, q, R, F, L, q_left=None, chem_left=None):
        """``project([-dq/dz, R - dF/dz])`` in Fourier space (one FFT pair for both)."""
        parts = [q, R] if F is None else [q, R, F]
        X = np.fft.rfft(np.stack(parts, axis=1))
        ik = self._ik_unit / np.asarray(L).reshape(-1, 1)
        out = np.empty((X.shape[0], 2, X.shape[-1]), dtype=complex)
        np.multiply(X[:, 0], -ik, out=out[:, 0])
        if F is None:
            out[:, 1] = X[:, 1]
        else:
            np.subtract(X[:, 1], ik * X[:, 2], out=out[:, 1])
        out *= self._mask(L)[:, None, :]
        return np.fft.irfft(out, n=self.n)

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
        self._keep = _MaskCache(self._make_keep)

    def nodes(self, L):
        return np.asarray(L).reshape(-1, 1) * np.arange(self.size) / self.n

    def _dz(self, L):
        return np.asarray(L).reshape(-1, 1) / self.n

    def to_faces(self, f):
        if self.periodic:
            return 0.5 * (f + _next(f))
        return 0.5 * (f[..., 1:] + f[..., :-1])

    def grad(self, f, L):
        if self.periodic:
            return (_next(f) - f) / self._dz(L)
        return (f[..., 1:] - f[..., :-1]) / self._dz(L)

    def div(self, F, L, left=None, right=None):
        """Divergence at the nodes of face fluxes ``F``; ``left``/``right`` are
        the fluxes through the ends (ignored at fixed ends)."""
        dz = self._dz(L)
        if self.periodic:
            return (F - _prev(F)) / dz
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
        return self._solve(c, self.to_faces(m), rhs, L, q_left)

    def _solve(self, c, m_faces, rhs, L, q_left=None):
        dz = self._dz(L)
        mf = m_faces / (dz * dz)
        if self.periodic:
            return solve_cyclic_spd(c + mf + _prev(mf), -mf, rhs)
        M = rhs.shape[0]
        lower = np.zeros((M, self.size))
        upper = np.zeros((M, self.size))
        lower[:, 1:-1] = -mf[:, :-1]
        upper[:, 1:-1] = -mf[:, 1:]
        diag = c.copy()
        diag[:, 1:-1] += mf[:, :-1] + mf[:, 1:]
        b = rhs.copy()
        if not self.fixed_left:  # a fixed row 0 reads c s = rhs
            upper[:, 0] = -2 * mf[:, 0]
            diag[:, 0] += 2 * mf[:, 0]
            if q_left is not None:
                b[:, 0] += 2 * q_left / dz[:, 0]
        if not self.fixed_right:
            lower[:, -1] = -2 * mf[:, -1]
            diag[:, -1] += 2 * mf[:, -1]
        return solve_tridiagonal(lower, diag, upper, b)

    def stress_flux(self, c, m, P, L, guess=None, q_left=None):
        """The total stress at the nodes and the volume flux ``q = -m ds/dz`` on the faces."""
        m_faces = self.to_faces(m)
        sigma = self._solve(c, m_faces, c * P, L, q_left)
        return sigma, -m_faces * self.grad(sigma, L)

    def tendencies(self, q, R, F, L, q_left=None, chem_left=None):
        """``[-dq/dz, R - dF/dz]``, projected (the cut-off) and with the fixed ends held."""
        out = np.empty((q.shape[0], 2, self.size))
        out[:, 0] = self.div(q, L, left=q_left)
        np.negative(out[:, 0], out=out[:, 0])
        if F is None:
            out[:, 1] = R
        else:
            np.subtract(R, self.div(F, L, left=chem_left), out=out[:, 1])
        return self.dirichlet(self.project(out, L))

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

    def _extension_factor(self) -> int:
        if self.periodic:
            return 1
        return 2 if self.fixed_left == self.fixed_right else 4

    def _make_keep(self, L):
        """The modes of the extension the cut-off keeps; ``None`` if it keeps them all."""
        factor = self._extension_factor()
        n_ext = factor * self.n
        k = 2 * math.pi * _mode_numbers(n_ext) / (factor * L)
        keep = k <= self.k_cut
        return None if keep.all() else keep

    def project(self, f, L):
        if not math.isfinite(self.k_cut):
            return f
        keep = self._keep(L)
        if keep is None:  # the cut-off is above every mode of the grid: nothing to remove
            return f
        ext, _ = self._extend(f)
        n_ext = ext.shape[-1]
        shape = (keep.shape[0],) + (1,) * (f.ndim - 2) + (keep.shape[1],)
        out = np.fft.irfft(np.fft.rfft(ext) * keep.reshape(shape), n=n_ext)
        return out[..., : self.size]
