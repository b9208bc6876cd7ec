r"""Solvers for the elliptic problem :math:`c\,\sigma-\partial_z(m\,\partial_z\sigma)=f`.

Every right-hand-side evaluation needs one solve (the :math:`\eta\,\partial_t\epsilon`
term couples every point of the tube), with coefficients that change as the
tube deforms.

* Finite differences: the discrete operator is tridiagonal (cyclic for a
  periodic tube).  LAPACK ``gtsv`` per batch member for small batches, a
  vectorised Thomas sweep over the batch axis for large ones; the cyclic case by
  Sherman--Morrison.
* Spectral: preconditioned conjugate gradients.  The operator is symmetric
  positive definite; the preconditioner is the same operator with the
  coefficients replaced by their means, which is diagonal in Fourier space.
  Since :math:`m\propto(1+\epsilon)^4` varies by a factor of about two for
  deformations of ten percent, the preconditioned condition number is O(1) and
  CG converges in about ten iterations from a warm start.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

__all__ = ["solve_tridiagonal", "solve_cyclic_tridiagonal", "pcg_fourier", "EllipticError"]

_BATCH_VECTORISE = 64  # above this many members the vectorised sweep is faster


class EllipticError(RuntimeError):
    """The elliptic solve failed (singular matrix or no convergence)."""


def solve_tridiagonal(lower, diag, upper, rhs):
    """Solve tridiagonal systems along the last axis, batched over the others.

    ``lower[..., i]`` multiplies ``x[..., i-1]`` (``lower[..., 0]`` unused),
    ``upper[..., i]`` multiplies ``x[..., i+1]`` (``upper[..., -1]`` unused).
    """
    lower, diag, upper, rhs = np.broadcast_arrays(lower, diag, upper, rhs)
    shape = rhs.shape
    n = shape[-1]
    lo = lower.reshape(-1, n)
    di = diag.reshape(-1, n)
    up = upper.reshape(-1, n)
    b = rhs.reshape(-1, n)
    if lo.shape[0] <= _BATCH_VECTORISE:
        out = np.empty_like(b, dtype=float)
        for j in range(b.shape[0]):
            *_, x, info = lapack.dgtsv(lo[j, 1:], di[j], up[j, :-1], b[j])
            if info != 0:
                raise EllipticError(f"tridiagonal solve failed (LAPACK info {info})")
            out[j] = x
        return out.reshape(shape)
    # Thomas algorithm, vectorised over the batch.
    cp = np.empty_like(b, dtype=float)
    dp = np.empty_like(b, dtype=float)
    cp[:, 0] = up[:, 0] / di[:, 0]
    dp[:, 0] = b[:, 0] / di[:, 0]
    for i in range(1, n):
        denom = di[:, i] - lo[:, i] * cp[:, i - 1]
        cp[:, i] = up[:, i] / denom
        dp[:, i] = (b[:, i] - lo[:, i] * dp[:, i - 1]) / denom
    x = np.empty_like(dp)
    x[:, -1] = dp[:, -1]
    for i in range(n - 2, -1, -1):
        x[:, i] = dp[:, i] - cp[:, i] * x[:, i + 1]
    return x.reshape(shape)


def solve_cyclic_tridiagonal(lower, diag, upper, rhs):
    """Like :func:`solve_tridiagonal` with the corner entries of a periodic grid:
    ``lower[..., 0]`` multiplies ``x[..., -1]`` and ``upper[..., -1]`` multiplies ``x[..., 0]``.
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


def pcg_fourier(apply, rhs, x0, precond_diag, *, rtol: float, maxiter: int = 200):
    """Batched preconditioned CG for ``apply(x) = rhs`` along the last axis.

    Parameters
    ----------
    apply
        The SPD operator, acting on arrays shaped like ``rhs``.
    rhs, x0
        Right-hand side and initial guess, shape ``(M, n)``.
    precond_diag
        The Fourier symbol of the preconditioner, shape ``(M, n//2 + 1)``.
    rtol
        Stop when ``|r| <= rtol |rhs|`` for every member.

    Returns
    -------
    x, iterations
    """
    fft, ifft = np.fft.rfft, np.fft.irfft
    n = rhs.shape[-1]

    def precondition(r):
        return ifft(fft(r) / precond_diag, n=n)

    x = x0.copy()
    r = rhs - apply(x)
    bnorm = np.sqrt(np.sum(rhs * rhs, axis=-1))
    bnorm = np.where(bnorm > 0, bnorm, 1.0)
    zr = precondition(r)
    p = zr.copy()
    rz = np.sum(r * zr, axis=-1)
    for it in range(maxiter):
        if np.all(np.sqrt(np.sum(r * r, axis=-1)) <= rtol * bnorm):
            return x, it
        Ap = apply(p)
        pAp = np.sum(p * Ap, axis=-1)
        step = np.where(pAp > 0, rz / np.where(pAp > 0, pAp, 1.0), 0.0)
        x += step[:, None] * p
        r -= step[:, None] * Ap
        zr = precondition(r)
        rz_new = np.sum(r * zr, axis=-1)
        p = zr + (rz_new / np.where(rz != 0, rz, 1.0))[:, None] * p
        rz = rz_new
    raise EllipticError(f"conjugate gradients did not converge in {maxiter} iterations")
