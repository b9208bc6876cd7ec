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
* Spectral (:class:`simulate.grids.SpectralGrid`): :func:`chebyshev`,
  preconditioned by the operator with the coefficients replaced by their
  means (diagonal in Fourier space), whose Rayleigh quotients against the
  operator lie between the extremes of ``c/mean(c)`` and ``m/mean(m)``: exact
  eigenvalue bounds, so the iteration needs no inner products and its count
  is known before it starts.

  Measured on the Fig 3 run (n = 128, 10 periods; 2026-12-13, quiet 2-core
  machine): at rtol 3.16e-6 the run took 0.227 s with 5.7 Chebyshev
  iterations per solve against 0.337 s with 9.1 CG iterations (code before
  this change).  At rtol 1e-10, the energy-norm tolerance 1e-12 gives the same
  eps(10 T) as CG's residual tolerance 1e-10 (1.4e-9 from a solve at 1e-13
  for both) with 6.0 iterations against 9.6.  Earlier alternatives, all slower
  (code in the history, commit 57c9eec): CG on the Fourier coefficients with
  this preconditioner (three inner products an iteration; its residual test
  is dominated by the uniform background stress); the finite-difference
  operator with the actual coefficients as preconditioner (13.7 CG
  iterations against 9.9; the ratio of its symbol to k^2 spans [1, pi^2/4],
  more than m varies), or that operator corrected by the ratio of the
  symbols (7.3 iterations, four more FFTs each); a dense direct solve
  (``diag(c) - D diag(m) D``, Cholesky per member), which halved the solve
  for one member but lost from four members on, and whose round-off (the
  condition number grows as m k_max^2 / c) spoilt the decay rate of a short
  stable mode (``tests/simulate/test_theory.py``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.linalg import lapack

__all__ = [
    "solve_tridiagonal",
    "solve_cyclic_tridiagonal",
    "solve_cyclic_spd",
    "chebyshev",
    "chebyshev_iterations",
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


def solve_cyclic_spd(diag: np.ndarray, off: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Symmetric positive definite cyclic tridiagonal systems, ``(M, n)``: ``diag``, and
    ``off[:, i]`` the entry ``(i, i+1)`` and ``(i+1, i)`` (``off[:, -1]`` the corners).
    The corners are split off symmetrically (Sherman--Morrison); the factorisation
    and both right-hand sides (``rhs`` and the Sherman--Morrison vector) go to one
    LAPACK ``ptsv`` call.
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
    Sherman--Morrison.  The symmetric case is :func:`solve_cyclic_spd`.)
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


def chebyshev_iterations(kappa, residual_ratio, rtol: float):
    r"""How many Chebyshev iterations guarantee ``|e|_A <= rtol |x|_A``.

    With the eigenvalues of :math:`M^{-1}A` in :math:`[\lambda_-,\lambda_+]`,
    :math:`\kappa=\lambda_+/\lambda_-` and :math:`\rho=(\sqrt\kappa-1)/(\sqrt\kappa+1)`,
    the error after ``k`` iterations obeys :math:`|e_k|_A\le2\rho^k|e_0|_A`, and
    :math:`|e_0|_A\le|r_0|_{M^{-1}}/\sqrt{\lambda_-}`,
    :math:`|x|_A\ge|b|_{M^{-1}}/\sqrt{\lambda_+}`.  So ``k`` is the least integer
    with :math:`2\rho^k\sqrt\kappa\,|r_0|_{M^{-1}}/|b|_{M^{-1}}\le` ``rtol``
    (``residual_ratio`` is :math:`|r_0|_{M^{-1}}/|b|_{M^{-1}}`); 1 if
    :math:`\kappa=1` (the preconditioner is the operator), 0 if the start is
    already good enough.  Elementwise for arrays of ``kappa`` and
    ``residual_ratio``.
    """
    root = np.sqrt(np.asarray(kappa, dtype=float))
    bound = root * np.asarray(residual_ratio, dtype=float)
    rho = (root - 1) / (root + 1)
    with np.errstate(divide="ignore"):
        steps = np.log(np.maximum(2 * bound / rtol, 1.0)) / -np.log(np.where(rho > 0, rho, 0.5))
    k = np.where(rho > 0, np.maximum(1, np.ceil(steps)), 1)
    return np.where(bound <= rtol, 0, k).astype(int)


def chebyshev(
    apply: Callable[[np.ndarray], np.ndarray],
    rhs: np.ndarray,
    x0: np.ndarray,
    precondition: Callable[[np.ndarray], np.ndarray],
    bounds: tuple[np.ndarray, np.ndarray],
    *,
    rtol: float,
    dot: Callable[[np.ndarray, np.ndarray], np.ndarray],
    maxiter: int = 500,
):
    r"""Batched preconditioned Chebyshev iteration for ``apply(x) = rhs``.

    Parameters
    ----------
    apply, precondition
        :math:`A` and :math:`M^{-1}`, both symmetric positive definite in
        ``dot``, on arrays of shape ``(M, n)`` (a leading batch axis).
    bounds
        ``(lo, hi)``, shape ``(M,)``: every eigenvalue of :math:`M^{-1}A` lies
        in ``[lo, hi]`` (``lo > 0``).  They must be true bounds: the
        iteration amplifies eigencomponents outside them.
    rtol
        The relative error reached in the energy norm of each member,
        :math:`|x-x_*|_A\le` ``rtol`` :math:`|x_*|_A`, guaranteed a priori
        (:func:`chebyshev_iterations`).
    maxiter
        A member that would need more iterations (its coefficients vary by
        far more than a tube does: ``hi/lo`` of about 1000 at rtol 1e-11, a
        radius of about a fifth of its neighbours') gets NaN, which the
        stepper treats as a failed stage, and does not hold up the others.
        So does a member whose bounds or first residual are not finite and
        positive (a non-physical state or a NaN right-hand side).

    Returns
    -------
    x, iterations

    Notes
    -----
    Unlike CG, no inner product is taken inside the loop (the step lengths
    follow from the bounds), so each iteration costs one ``apply``, one
    ``precondition`` and two vector updates; and the count is fixed before the
    loop from the bounds and the first residual, so it needs no convergence
    test.  The one count serves the whole batch (its worst member's).

    The guarantee holds in exact arithmetic.  In floating point the energy-norm
    error of the spectral stress solve stops falling near 1e-11 (measured at
    n = 128 and 256), so tighter requests only add iterations.
    """
    lo, hi = (np.asarray(b, dtype=float).reshape(-1, 1) for b in bounds)
    x = x0.copy()
    r = rhs - apply(x)
    z = precondition(r)
    bb = dot(rhs, precondition(rhs))
    ratio = np.sqrt(dot(r, z) / np.where(bb > 0, bb, 1.0))
    positive = lo[:, 0] > 0
    kappa = hi[:, 0] / np.where(positive, lo[:, 0], 1.0)
    sane = positive & np.isfinite(kappa) & np.isfinite(ratio)
    counts = chebyshev_iterations(np.where(sane, kappa, 1.0), np.where(sane, ratio, 0.0), rtol)
    hopeless = ~sane | (counts > maxiter)
    k = int(counts[~hopeless].max(initial=0))
    theta = 0.5 * (hi + lo)
    # a member with lo == hi is solved exactly by the first step; a floor on
    # the half-width keeps the later (zero) steps free of 0 / 0
    delta = np.maximum(0.5 * (hi - lo), 1e-12 * theta)
    s1 = theta / delta
    rho = 1.0 / s1
    d = z / theta
    for it in range(k):
        x += d
        if it == k - 1:
            break
        r -= apply(d)
        rho_next = 1.0 / (2.0 * s1 - rho)
        d *= rho_next * rho
        d += (2.0 * rho_next / delta) * precondition(r)
        rho = rho_next
    x[hopeless] = np.nan
    return x, k
