r"""Solvers for the elliptic problem :math:`c\,\sigma-\partial_z(m\,\partial_z\sigma)=f`.

Every right-hand-side evaluation needs one solve (the :math:`\eta\,\partial_t\epsilon`
term couples every point of the tube), with coefficients that change as the
tube deforms.

* Finite differences: the discrete operator is tridiagonal (cyclic for a
  periodic tube).  The systems of all batch members are stacked into one
  tridiagonal system with zero coupling between members and handed to LAPACK
  in one call (``gtsv``; ``pttrf``/``pttrs`` for the symmetric positive
  definite periodic case, its corners by Sherman--Morrison), so the cost has
  no Python loop over members or points.
* Spectral (:class:`simulate.grids.SpectralGrid`): :func:`pcg`,
  preconditioned by the operator with the coefficients replaced by their
  means (diagonal in Fourier space).
  Measured on the Fig 3 run (n = 128, rtol 1e-9): 9.9 iterations per solve with
  that preconditioner, 13.7 with the finite-difference operator with the
  actual coefficients (:class:`CyclicSPD`, spectrally equivalent, ratio of
  symbols in [1, pi^2/4]), and 7.3 with that operator symmetrically corrected
  by the Fourier ratio of the symbols, which costs four more FFTs per
  iteration and was slower overall.  The coefficients vary by less (m by a
  factor of about 1.6 at ten percent deformation) than the symbols differ.
  A dense direct solve (``diag(c) - D diag(m) D`` by FFTs, Cholesky per
  member) halved the solve at n = 128 for one member but lost from four
  members on, and its round-off (the operator's condition number grows as
  m k_max^2 / c) spoilt the decay rates of a short stable mode
  (``tests/simulate/test_theory.py``, L = 0.05 lambda_lin: relative error
  0.5 against 1e-6 with CG), so it is not used.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.linalg import lapack

__all__ = [
    "solve_tridiagonal",
    "solve_cyclic_tridiagonal",
    "CyclicSPD",
    "solve_cyclic_spd",
    "pcg",
    "pcg_fourier",
    "parseval_dot",
    "EllipticError",
]


class EllipticError(RuntimeError):
    """The elliptic solve failed (singular matrix or no convergence)."""


def solve_tridiagonal(lower, diag, upper, rhs):
    """Solve tridiagonal systems along the last axis, batched over the others.

    ``lower[..., i]`` multiplies ``x[..., i-1]`` (``lower[..., 0]`` unused),
    ``upper[..., i]`` multiplies ``x[..., i+1]`` (``upper[..., -1]`` unused).
    The systems are stacked into one of size ``B n`` (zero coupling between
    them, so partial pivoting never crosses a block) and solved by one
    LAPACK ``gtsv``.
    """
    lower, diag, upper, rhs = np.broadcast_arrays(lower, diag, upper, rhs)
    shape = rhs.shape
    n = shape[-1]
    lo = np.array(lower.reshape(-1, n), dtype=float)
    up = np.array(upper.reshape(-1, n), dtype=float)
    lo[:, 0] = 0.0
    up[:, -1] = 0.0
    *_, x, info = lapack.dgtsv(
        lo.reshape(-1)[1:],
        np.array(diag, dtype=float).reshape(-1),
        up.reshape(-1)[:-1],
        np.array(rhs, dtype=float).reshape(-1),
        overwrite_dl=1,
        overwrite_d=1,
        overwrite_du=1,
        overwrite_b=1,
    )
    if info != 0:
        raise EllipticError(f"tridiagonal solve failed (LAPACK info {info})")
    return x.reshape(shape)


class CyclicSPD:
    r"""Symmetric positive definite cyclic tridiagonal systems, factorised once.

    Parameters
    ----------
    diag
        ``(M, n)`` diagonals.
    off
        ``(M, n)`` couplings: ``off[:, i]`` is the entry ``(i, i+1)`` and
        ``(i+1, i)``; ``off[:, -1]`` the corners ``(n-1, 0)`` and ``(0, n-1)``.

    The corners are split off symmetrically, :math:`A=T'+\gamma^{-1}ww^T` with
    :math:`w=\gamma e_0+a\,e_{n-1}`, :math:`\gamma=-A_{00}`, so :math:`T'` is
    tridiagonal and SPD (``pttrf``, no pivoting) and
    :math:`A^{-1}f=y-z\,(w\cdot y)/(\gamma+w\cdot z)` with :math:`y=T'^{-1}f`,
    :math:`z=T'^{-1}w` (Sherman--Morrison).
    """

    def __init__(self, diag: np.ndarray, off: np.ndarray):
        M, n = diag.shape
        self.shape = (M, n)
        self.gamma = -diag[:, 0]
        self.a = off[:, -1]
        d = diag.copy()
        d[:, 0] *= 2.0
        d[:, -1] += self.a * self.a / diag[:, 0]
        e = off.copy()
        e[:, -1] = 0.0  # no coupling between members
        self.d, self.e, info = lapack.dpttrf(
            d.reshape(-1), e.reshape(-1)[:-1], overwrite_d=1, overwrite_e=1
        )
        if info != 0:
            raise EllipticError(f"tridiagonal factorisation failed (LAPACK info {info})")
        w = np.zeros((M, n))
        w[:, 0] = self.gamma
        w[:, -1] = self.a
        self.z = self._tri(w)
        self.denom = self.gamma + self._dot_w(self.z)

    def _tri(self, f):
        x, info = lapack.dpttrs(self.d, self.e, f.reshape(-1, 1))
        if info != 0:  # pragma: no cover - only for invalid arguments
            raise EllipticError(f"tridiagonal solve failed (LAPACK info {info})")
        return x.reshape(self.shape)

    def _dot_w(self, y):
        return self.gamma * y[:, 0] + self.a * y[:, -1]

    def solve(self, f: np.ndarray) -> np.ndarray:
        """``A^{-1} f`` for ``f`` of shape ``(M, n)``."""
        y = self._tri(f)
        y -= (self._dot_w(y) / self.denom)[:, None] * self.z
        return y


def solve_cyclic_spd(diag: np.ndarray, off: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """One-shot :class:`CyclicSPD` solve: factorisation and both right-hand sides
    (``rhs`` and the Sherman--Morrison vector) in one LAPACK ``ptsv`` call.
    (Written for few numpy calls: at n = 128 and one member each costs about
    as much as the arithmetic.)"""
    M, n = diag.shape
    d0 = diag[:, :1]
    a = off[:, -1:]
    d = diag.copy()
    d[:, :1] += d0
    d[:, -1:] += a * a / d0
    e = off.copy()
    e[:, -1] = 0.0  # no coupling between members
    b = np.zeros((2, M, n))
    b[0] = rhs
    b[1, :, :1] = -d0
    b[1, :, -1:] = a
    *_, x, info = lapack.dptsv(
        d.reshape(-1),
        e.reshape(-1)[:-1],
        b.reshape(2, -1).T,
        overwrite_d=1,
        overwrite_e=1,
        overwrite_b=1,
    )
    if info != 0:
        raise EllipticError(f"tridiagonal solve failed (LAPACK info {info})")
    yz = x.T.reshape(2, M, n)
    y, z = yz
    # w = -d0 e_0 + a e_{n-1};  x = y - z (w.y) / (-d0 + w.z)
    ends = yz[:, :, :: n - 1]  # (y, z) at nodes 0 and n-1
    w_dot = ends[:, :, 1:] * a - ends[:, :, :1] * d0  # (w.y, w.z), shape (2, M, 1)
    y -= (w_dot[0] / (w_dot[1] - d0)) * z
    return y


def solve_cyclic_tridiagonal(lower, diag, upper, rhs):
    """Like :func:`solve_tridiagonal` with the corner entries of a periodic grid:
    ``lower[..., 0]`` multiplies ``x[..., -1]`` and ``upper[..., -1]`` multiplies ``x[..., 0]``.
    (General, non-symmetric: one stacked ``gtsv`` with two right-hand sides and
    Sherman--Morrison.  The symmetric case is :class:`CyclicSPD`.)
    """
    lower, diag, upper, rhs = np.broadcast_arrays(lower, diag, upper, rhs)
    alpha = upper[..., -1]  # A[n-1, 0]
    beta = lower[..., 0]  # A[0, n-1]
    gamma = -diag[..., :1]
    d = diag.copy()
    d[..., 0] -= gamma[..., 0]
    d[..., -1] -= alpha * beta / gamma[..., 0]
    u = np.zeros_like(rhs, dtype=float)
    u[..., 0] = gamma[..., 0]
    u[..., -1] = alpha
    both = solve_tridiagonal(
        np.stack([lower, lower]), np.stack([d, d]), np.stack([upper, upper]), np.stack([rhs, u])
    )
    y, zz = both[0], both[1]
    factor = (y[..., 0] + beta * y[..., -1] / gamma[..., 0]) / (
        1 + zz[..., 0] + beta * zz[..., -1] / gamma[..., 0]
    )
    return y - factor[..., None] * zz


def _euclid(u, v):
    return np.einsum("ij,ij->i", u, v)


def parseval_dot(n: int) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The row-wise real-space inner product of fields given by their ``rfft``
    coefficients (``n`` points, up to the factor ``n``): each complex mode
    counts twice, the mean and the Nyquist mode once."""
    w = np.full(n // 2 + 1, 2.0)
    w[0] = 1.0
    if n % 2 == 0:
        w[-1] = 1.0
    w2 = np.repeat(w, 2)  # real and imaginary parts, interleaved as in .view(float)

    def dot(u, v):
        return np.einsum("ij,ij,j->i", u.view(float), v.view(float), w2)

    return dot


def pcg(
    apply: Callable[[np.ndarray], np.ndarray],
    rhs: np.ndarray,
    x0: np.ndarray,
    precondition: Callable[[np.ndarray], np.ndarray],
    *,
    rtol: float,
    maxiter: int = 200,
    dot: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
):
    """Batched preconditioned CG for ``apply(x) = rhs`` along the last axis.

    Stops when ``|r| <= rtol |rhs|`` for every member (shape ``(M, n)``), in
    the norm of ``dot`` (default: the Euclidean row-wise product).

    Returns
    -------
    x, iterations
    """
    _rowdot = dot or _euclid
    x = x0.copy()
    r = rhs - apply(x)
    bnorm2 = _rowdot(rhs, rhs)
    bnorm2 = np.where(bnorm2 > 0, bnorm2, 1.0) * rtol**2
    if (_rowdot(r, r) <= bnorm2).all():
        return x, 0
    zr = precondition(r)
    p = zr
    rz = _rowdot(r, zr)
    for it in range(1, maxiter + 1):
        Ap = apply(p)
        # converged members have p = 0: a zero step, not 0 / 0
        pAp = _rowdot(p, Ap)
        step = (rz / np.where(pAp > 0, pAp, np.inf))[:, None]
        x += step * p
        r -= step * Ap
        if (_rowdot(r, r) <= bnorm2).all():
            return x, it
        zr = precondition(r)
        rz_new = _rowdot(r, zr)
        p = zr + (rz_new / np.where(rz != 0, rz, np.inf))[:, None] * p
        rz = rz_new
    raise EllipticError(f"conjugate gradients did not converge in {maxiter} iterations")


def pcg_fourier(apply, rhs, x0, precond_diag, *, rtol: float, maxiter: int = 200):
    """:func:`pcg` in real space with a Fourier-diagonal preconditioner (symbol
    ``(M, n//2 + 1)``).  (The spectral grid runs CG on the Fourier coefficients
    instead, where this preconditioner costs no FFT.)"""
    n = rhs.shape[-1]

    def precondition(r):
        return np.fft.irfft(np.fft.rfft(r) / precond_diag, n=n)

    return pcg(apply, rhs, x0, precondition, rtol=rtol, maxiter=maxiter)
