r"""The stress solve :math:`c\,\sigma-\partial_z(m\,\partial_z\sigma)=f`, compiled.

Every right-hand side needs one solve (the wall viscosity :math:`\eta\,\partial_t\epsilon`
couples every point of the tube), with coefficients that change as the tube
deforms.  The functions here act on one tube (no batch axis): the engine maps
them over the members of a batch with :func:`jax.vmap`.

* Finite volumes: the operator is tridiagonal, cyclic for a periodic tube
  (:func:`solve_tridiagonal`, :func:`solve_cyclic_spd`: XLA's tridiagonal
  solve, LAPACK ``gtsv`` on the CPU, the corners of the cyclic system by
  Sherman--Morrison).
* Fourier: :func:`chebyshev`, the preconditioned Chebyshev iteration with exact
  eigenvalue bounds (see :meth:`simulate.engine.grids.SpectralGrid.stress_flux`):
  no inner products inside the loop and an iteration count fixed before it
  starts, from the bounds and the first residual, which suits a compiled loop
  (``lax.while_loop``; under ``vmap`` the batch runs its worst member's count).

History (the numpy engine, commit 854217b): the same Chebyshev iteration took 5.7
iterations per solve where CG took 9.1 for the same accuracy, from a warm start
(the previous stage's stress).  A compiled right-hand side is a pure function, so
the start is now ``f / c`` (the stress without the viscous part), about one
iteration more.
"""

from __future__ import annotations

from collections.abc import Callable

from simulate.engine.jaxconfig import jax, jnp

__all__ = ["solve_tridiagonal", "solve_cyclic_spd", "chebyshev", "chebyshev_iterations"]


def solve_tridiagonal(lower, diag, upper, rhs):
    """Solve one tridiagonal system (``rhs`` of shape ``(n,)`` or ``(n, k)``).

    ``lower[i]`` multiplies ``x[i-1]`` (``lower[0]`` unused), ``upper[i]``
    multiplies ``x[i+1]`` (``upper[-1]`` unused).
    """
    lower = lower.at[0].set(0.0)
    upper = upper.at[-1].set(0.0)
    vector = rhs.ndim == 1
    b = rhs[:, None] if vector else rhs
    x = jax.lax.linalg.tridiagonal_solve(lower, diag, upper, b)
    return x[:, 0] if vector else x


def solve_cyclic_spd(diag, off, rhs):
    """A symmetric positive definite cyclic tridiagonal system of size ``n``.

    ``off[i]`` is the entry ``(i, i+1)`` and ``(i+1, i)``; ``off[-1]`` the corners
    ``(n-1, 0)`` and ``(0, n-1)``.  With :math:`d_0` the first diagonal entry and
    :math:`a` the corner, :math:`A=T+uu^T/(-d_0)`, :math:`u=(-d_0,0,\\dots,0,a)`,
    where :math:`T` is tridiagonal (its first and last diagonal entries
    raised by :math:`d_0` and :math:`a^2/d_0`); Sherman--Morrison then needs
    :math:`T^{-1}` of ``rhs`` and of :math:`u`, one solve with two columns.
    """
    d0, a = diag[0], off[-1]
    d = diag.at[0].add(d0).at[-1].add(a * a / d0)
    e = off.at[-1].set(0.0)
    u = jnp.zeros_like(rhs).at[0].set(-d0).at[-1].set(a)
    yz = solve_tridiagonal(jnp.roll(e, 1), d, e, jnp.stack([rhs, u], axis=-1))
    y, z = yz[:, 0], yz[:, 1]
    uy = a * y[-1] - d0 * y[0]
    uz = a * z[-1] - d0 * z[0]
    return y - (uy / (uz - d0)) * z


def chebyshev_iterations(kappa, residual_ratio, rtol):
    r"""How many Chebyshev iterations guarantee ``|e|_A <= rtol |x|_A``.

    With the eigenvalues of :math:`M^{-1}A` in :math:`[\lambda_-,\lambda_+]`,
    :math:`\kappa=\lambda_+/\lambda_-` and :math:`\rho=(\sqrt\kappa-1)/(\sqrt\kappa+1)`,
    the error after ``k`` iterations obeys :math:`|e_k|_A\le2\rho^k|e_0|_A`, and
    :math:`|e_0|_A\le|r_0|_{M^{-1}}/\sqrt{\lambda_-}`,
    :math:`|x|_A\ge|b|_{M^{-1}}/\sqrt{\lambda_+}`.  So ``k`` is the least integer
    with :math:`2\rho^k\sqrt\kappa\,|r_0|_{M^{-1}}/|b|_{M^{-1}}\le` ``rtol``
    (``residual_ratio`` is :math:`|r_0|_{M^{-1}}/|b|_{M^{-1}}`); 1 if
    :math:`\kappa=1` (the preconditioner is the operator), 0 if the start is
    already good enough.  Works on numpy and JAX arrays alike.
    """
    xp = jnp if isinstance(kappa, jax.Array) or isinstance(residual_ratio, jax.Array) else None
    if xp is None:
        import numpy as xp
    root = xp.sqrt(xp.asarray(kappa, dtype=float))
    bound = root * xp.asarray(residual_ratio, dtype=float)
    rho = (root - 1) / (root + 1)
    safe_rho = xp.where(rho > 0, rho, 0.5)
    steps = xp.log(xp.maximum(2 * bound / rtol, 1.0)) / -xp.log(safe_rho)
    k = xp.where(rho > 0, xp.maximum(1, xp.ceil(steps)), 1)
    return xp.where(bound <= rtol, 0, k).astype(int)


def chebyshev(
    apply: Callable,
    rhs,
    x0,
    precondition: Callable,
    bounds: tuple,
    *,
    rtol,
    dot: Callable,
    maxiter: int = 500,
):
    r"""Preconditioned Chebyshev iteration for ``apply(x) = rhs`` (one system).

    Parameters
    ----------
    apply, precondition
        :math:`A` and :math:`M^{-1}`, both symmetric positive definite in ``dot``.
    bounds
        ``(lo, hi)``: every eigenvalue of :math:`M^{-1}A` lies in ``[lo, hi]``
        (``lo > 0``).  They must be true bounds: the iteration amplifies
        eigencomponents outside them.
    rtol
        The relative error reached in the energy norm,
        :math:`|x-x_*|_A\le` ``rtol`` :math:`|x_*|_A`, guaranteed a priori
        (:func:`chebyshev_iterations`).
    maxiter
        A system that would need more iterations (coefficients varying by far
        more than a tube's: ``hi/lo`` of about 1000 at rtol 1e-11), or whose
        bounds or first residual are not finite and positive, gets NaN: a
        failed stage for the time stepper, never a wrong answer.

    Returns
    -------
    x, iterations
    """
    lo, hi = bounds
    r = rhs - apply(x0)
    z = precondition(r)
    bb = dot(rhs, precondition(rhs))
    ratio = jnp.sqrt(dot(r, z) / jnp.where(bb > 0, bb, 1.0))
    positive = lo > 0
    kappa = hi / jnp.where(positive, lo, 1.0)
    sane = positive & jnp.isfinite(kappa) & jnp.isfinite(ratio)
    k = chebyshev_iterations(jnp.where(sane, kappa, 1.0), jnp.where(sane, ratio, 0.0), rtol)
    hopeless = ~sane | (k > maxiter)
    k = jnp.where(hopeless, 0, k)
    theta = 0.5 * (hi + lo)
    # lo == hi is solved exactly by the first step; the floor keeps 0 / 0 out
    delta = jnp.maximum(0.5 * (hi - lo), 1e-12 * theta)
    s1 = theta / delta
    d = z / theta
    x = jnp.where(k >= 1, x0 + d, x0)

    def more(carry):
        return carry[0] < k

    def step(carry):
        i, x, r, d, rho = carry
        r = r - apply(d)
        rho_next = 1.0 / (2.0 * s1 - rho)
        d = (rho_next * rho) * d + (2.0 * rho_next / delta) * precondition(r)
        return i + 1, x + d, r, d, rho_next

    _, x, *_ = jax.lax.while_loop(more, step, (jnp.asarray(1), x, r, d, 1.0 / s1))
    return jnp.where(hopeless, jnp.nan, x), k
