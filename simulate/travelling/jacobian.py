r"""The periodic spectral right-hand side as dense matrices, and its exact Jacobian.

The travelling-wave solver (:mod:`simulate.travelling.waves`) needs the tendencies
of the compiled right-hand side (:mod:`simulate.engine.vector_field`) on a
:class:`simulate.engine.grids.SpectralGrid`
and their derivative.  Here the same discrete operations are written with dense
matrices: :math:`D` the spectral derivative (``grid.grad``/``grid.div``, the
Nyquist mode without derivative), :math:`\Pi` the grid's projection
(``grid.mask(L)``: the 2/3 rule and the cut-off), and a direct Cholesky solve of
the elliptic operator :math:`\mathcal L=\operatorname{diag}(c)-D\operatorname{diag}(m)D`
in place of the solver's iterative solve (so the tendency is the solver's
to its solve tolerance and exact for the discrete equations).  With
:math:`\epsilon=\sqrt A-1`, :math:`\tilde c=g/A`:

.. math::

    \sigma=\mathcal L^{-1}(cP),\quad q=-m\,D\sigma,\quad
    \dot A=-\Pi Dq,\quad
    \dot g=\Pi\big[R-D\big(\tilde c\,q-\mathcal D(q^2/A)\,A\,D\tilde c\big)\big].

The Jacobian follows by the chain rule through the elliptic solve,

.. math::

    \delta\sigma=\mathcal L^{-1}\big(\delta(cP)-\delta\mathcal L\,\sigma\big)
    =\mathcal L^{-1}\big[(c_\epsilon(P-\sigma)+cP_\epsilon)\,\delta\epsilon
    +cP_g\,\delta g+D\big(m_\epsilon\,D\sigma\,\delta\epsilon\big)\big],

and so on for :math:`q`, :math:`\tilde c` and the chemical flux (see
:func:`jacobian`).  The pointwise derivatives (:math:`P_\epsilon`, :math:`m_\epsilon`,
:math:`R_g`, ...) are taken by the complex step
:math:`f'(x)=\operatorname{Im}f(x+ih)/h` with :math:`h=10^{-30}`, which is
exact to round-off for the analytic terms of :mod:`simulate.engine.terms`.  Every
function here accepts complex states, so the complex step through the whole
tendency (:func:`complex_step_jacobian`, :func:`length_derivative`) gives an
independent exact Jacobian for the tests.

The same :func:`jacobian` acts on Bloch perturbations (``operators``): on
:math:`\delta y(z+\ell)=e^{i\theta}\delta y(z)` of a state of period :math:`\ell`
the pointwise factors are unchanged and every derivative, the elliptic
operator and the projection become those of the shifted wavenumbers
(:mod:`simulate.travelling.bloch`).  The moving frame (:math:`J+cD`, its spectrum without
the neutral modes) is :mod:`simulate.travelling.moving_frame`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from simulate.engine.jaxconfig import jax, jnp
from simulate.engine.terms import Terms
from simulate.engine.vector_field import Problem

__all__ = [
    "Discretisation",
    "discretise",
    "tendency",
    "jacobian",
    "complex_step_jacobian",
    "length_derivative",
    "discretise_like",
    "transfer",
    "Operators",
    "periodic_operators",
    "basis_modes",
]

_H = 1e-30  # complex step


@dataclass(frozen=True)
class Discretisation:
    """The operators of one periodic spectral grid at one tube length.

    Attributes
    ----------
    problem
        The engine's :class:`~simulate.engine.vector_field.Problem` of the
        scene's spectral solver: its grid, its model (effects, coupling: static)
        and its parameters (traced values, so a new parameter set reuses the
        compiled programs).  Its length fields are not used.
    n, L
        Grid points and tube length [m].
    modes
        The kept mode numbers (``grid.mask(L)``), ``0`` first.
    D1
        The spectral derivative for unit length, ``(n, n)``; ``D = D1 / L``.
    basis
        Orthonormal real Fourier basis of the kept modes, ``(n, K)`` with
        ``K = 2 len(modes) - 1``: the constant, then ``cos, sin`` per mode.
    fourier, K1
        The full orthonormal real Fourier basis ``(n, n)`` (constant, ``cos, sin``
        of modes ``1 .. n/2-1``, Nyquist) and ``d/dz`` in it for unit length
        (``D1 = fourier @ K1 @ fourier.T``).
    space
        The periodic perturbations as a :class:`Space` (what the compiled
        tendency and its derivatives act on).
    """

    problem: Problem
    n: int
    L: float
    modes: np.ndarray
    D1: np.ndarray
    basis: np.ndarray
    fourier: np.ndarray
    K1: np.ndarray
    space: Space

    @property
    def terms(self) -> Terms:
        """The model's pointwise terms (numpy-capable: the parameters are floats)."""
        return self.problem.terms()

    @property
    def grid(self):
        """The solver's grid (its ``mask`` rule builds the masks of tiled and Bloch problems)."""
        return self.problem.grid

    @property
    def D(self) -> np.ndarray:
        return self.D1 / self.L

    @property
    def projector(self) -> np.ndarray:
        return self.basis @ self.basis.T

    @property
    def size(self) -> int:
        """Number of kept real coefficients per field."""
        return self.basis.shape[1]

    def wavenumbers(self) -> np.ndarray:
        """Wavenumber [1/m] of each basis column (0 for the constant)."""
        return 2 * math.pi * basis_modes(self.modes) / self.L

    def coefficient_derivative(self) -> np.ndarray:
        """``d/dz`` on the kept coefficients of one field, ``(K, K)`` (exact)."""
        return _real_fourier(self.n, self.modes)[1] / self.L


def basis_modes(modes: np.ndarray) -> np.ndarray:
    """The mode number of each basis column: ``0, m1, m1, m2, m2, ...``."""
    return np.concatenate([[0], np.repeat(np.asarray(modes[1:]), 2)]).astype(float)


def discretise(problem: Problem, L: float) -> Discretisation:
    """The operators of ``problem.grid`` (a periodic ``SpectralGrid``) at length ``L``.

    ``problem`` is the scene's spectral solver's (``build_solver(scene, n,
    method="spectral")[1].problem``).
    """
    grid = problem.grid
    n = grid.n
    keep = grid.mask(np.array([L]))[0]
    modes = np.flatnonzero(keep)
    if modes[0] != 0 or modes[-1] >= n / 2:
        raise ValueError("the mask must keep the mean and no Nyquist mode")
    ik = 2j * math.pi * np.arange(n // 2 + 1)
    ik[-1] = 0.0
    D1 = np.fft.irfft(np.fft.rfft(np.eye(n), axis=0) * ik[:, None], n=n, axis=0)
    fourier, K1 = _real_fourier(n, np.arange(n // 2))
    x = np.arange(n) / n
    nyquist = np.cos(math.pi * n * x)[:, None] / math.sqrt(n)
    fourier = np.concatenate([fourier, nyquist], axis=1)
    K1 = np.pad(K1, ((0, 1), (0, 1)))
    basis, _ = _real_fourier(n, modes)
    space = cell_space(grid, L)
    return Discretisation(problem, n, float(L), modes, D1, basis, fourier, K1, space)


def _real_fourier(n: int, modes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal ``[1, cos, sin, ...]`` of ``modes`` (``0`` first) on ``n`` points,
    and ``d/dz`` on those coefficients for unit length."""
    x = np.arange(n) / n
    cols = [np.full(n, 1 / math.sqrt(n))]
    K1 = np.zeros((2 * len(modes) - 1,) * 2)
    for j, m in enumerate(modes[1:]):
        cols += [
            math.sqrt(2 / n) * np.cos(2 * math.pi * m * x),
            math.sqrt(2 / n) * np.sin(2 * math.pi * m * x),
        ]
        K1[2 + 2 * j, 1 + 2 * j] = -2 * math.pi * m  # d/dz cos = -k sin
        K1[1 + 2 * j, 2 + 2 * j] = 2 * math.pi * m  # d/dz sin = k cos
    return np.stack(cols, axis=1), K1


def _dx(f, args, i):
    """Complex-step derivative of the pointwise ``f(*args)`` in its ``i``-th argument."""
    shifted = list(args)
    shifted[i] = shifted[i] + 1j * _H
    return np.imag(f(*shifted)) / _H


def _elliptic(disc: Discretisation, L, c, m):
    """The elliptic operator in the full real Fourier basis,
    ``Phi^T Lop Phi = Phi^T diag(c) Phi + K^T (Phi^T diag(m) Phi) K``.

    Formed there, the operator keeps the mean mode (stress ~30 Pa) out of the
    derivative terms exactly; formed on the grid, the round-off of
    ``D diag(m) D`` (entries ~1e3 per s) times that mean would set a relative
    noise floor of ~1e-10 on the tendencies.
    """
    Phi, K = disc.fourier, disc.K1 / L
    Lh = Phi.T @ (c[:, None] * Phi) + K.T @ (Phi.T @ (m[:, None] * Phi)) @ K
    return Lh, Phi, K


def _solver(Lh, hermitian: bool = False):
    """Solve with ``Lh``: Cholesky when real (or complex Hermitian, for Bloch
    operators), LU for the complex-symmetric matrices of complex steps."""
    if np.iscomplexobj(Lh) and not hermitian:
        return lambda b: np.linalg.solve(Lh, b)
    chol = cho_factor(Lh)
    return lambda b: cho_solve(chol, b)


@dataclass(frozen=True)
class Operators:
    """The linear operators of the space a Jacobian acts on.

    ``Phi`` ``(n, n)`` a unitary basis of grid functions (real for periodic
    perturbations, complex for Bloch ones), ``K`` ``d/dz`` in it (so the grid
    derivative is ``D = Phi K Phi^H``), ``projector`` the solver's mask on
    grid functions.  ``hermitian`` says the elliptic operator formed in it is
    complex Hermitian (Bloch) rather than real.
    """

    Phi: np.ndarray
    K: np.ndarray
    D: np.ndarray
    projector: np.ndarray
    hermitian: bool = False


def periodic_operators(disc: Discretisation) -> Operators:
    """The operators of periodic perturbations of ``disc`` (real Fourier basis)."""
    return Operators(disc.fourier, disc.K1 / disc.L, disc.D, disc.projector)


def _stress_gradient(disc, L, P, m, c):
    """``(sigma, d sigma/dz)`` with ``Lop sigma = c P``."""
    Lh, Phi, K = _elliptic(disc, L, c, m)
    sh = _solver(Lh)(Phi.T @ (c * P))
    return Phi @ sh, Phi @ (K @ sh)


def tendency(disc: Discretisation, Y: np.ndarray, L: complex | None = None) -> np.ndarray:
    """``dY/dt`` of the state ``Y = (A, g)`` of shape ``(2, n)``.

    Complex ``Y`` or ``L`` are allowed (for complex-step derivatives); ``L``
    defaults to ``disc.L``.
    """
    T = disc.terms
    D = disc.D1 / (disc.L if L is None else L)
    A, g = Y[0], Y[1]
    eps = np.sqrt(A) - 1
    P, m, c = T.stress(eps, g), T.mobility(eps), T.viscous(eps)
    q = -m * _stress_gradient(disc, disc.L if L is None else L, P, m, c)[1]
    dA = -D @ q
    dg = T.reaction(eps, g)
    ct = g / A
    F = 0.0
    if T.advects:
        F = ct * q
    if T.dispersivity is not None:
        F = F - T.dispersivity(q * q / A) * A * (D @ ct)
    if T.advects or T.dispersivity is not None:
        dg = dg - D @ F
    Pi = disc.projector
    return np.stack([Pi @ dA, Pi @ dg])


def flux(disc: Discretisation, Y: np.ndarray) -> np.ndarray:
    """Volume flux per reference area ``q = Q / (pi a*^2)`` at the nodes [m/s]."""
    T = disc.terms
    eps = np.sqrt(Y[0]) - 1
    P, m, c = T.stress(eps, Y[1]), T.mobility(eps), T.viscous(eps)
    return -m * _stress_gradient(disc, disc.L, P, m, c)[1]


def jacobian(disc: Discretisation, Y: np.ndarray, operators: Operators | None = None) -> np.ndarray:
    """The exact Jacobian ``d tendency / dY`` at a real state ``Y``, shape ``(2n, 2n)``.

    Rows and columns are ordered ``(A_0..A_{n-1}, g_0..g_{n-1})``.  With
    ``operators`` (default: :func:`periodic_operators`) the derivatives, the
    elliptic operator and the projection acting on the perturbation are
    those given, the state's own those of ``disc``: Bloch perturbations of a
    periodic state (:mod:`simulate.travelling.bloch`) give a complex Jacobian.
    """
    T, D = disc.terms, disc.D
    A, g = Y[0], Y[1]
    eps = np.sqrt(A) - 1
    de = 0.5 / np.sqrt(A)  # d eps / dA
    P = T.stress(eps, g)
    P_e, P_g = _dx(T.stress, (eps, g), 0), _dx(T.stress, (eps, g), 1)
    m, m_e = T.mobility(eps), _dx(T.mobility, (eps,), 0)
    c, c_e = T.viscous(eps), _dx(T.viscous, (eps,), 0)
    Lh, Phi, K = _elliptic(disc, disc.L, c, m)
    solve = _solver(Lh)
    sh = solve(Phi.T @ (c * P))
    sigma, s_z = Phi @ sh, Phi @ (K @ sh)
    q = -m * s_z
    ops = periodic_operators(disc) if operators is None else operators
    Pp, Kp, Dp = ops.Phi, ops.K, ops.D  # acting on the perturbation
    if operators is not None:
        Lp = Pp.conj().T @ (c[:, None] * Pp) + Kp.conj().T @ (Pp.conj().T @ (m[:, None] * Pp)) @ Kp
        solve = _solver(Lp, ops.hermitian)
    PpH = Pp.conj().T
    # elliptic solve, d sigma = Lop^-1 (d(cP) - dLop sigma), in the Fourier basis
    # (Phi^H D = K Phi^H); only d sigma / dz is needed
    rhs_A = PpH * ((c_e * (P - sigma) + c * P_e) * de)[None, :] + Kp @ (
        PpH * (m_e * s_z * de)[None, :]
    )
    sz_A = Pp @ (Kp @ solve(rhs_A))
    sz_g = Pp @ (Kp @ solve(PpH * (c * P_g)[None, :]))
    q_A = -np.diag(m_e * de * s_z) - m[:, None] * sz_A
    q_g = -m[:, None] * sz_g
    J_AA, J_Ag = -Dp @ q_A, -Dp @ q_g

    R_A = _dx(T.reaction, (eps, g), 0) * de
    R_g = _dx(T.reaction, (eps, g), 1)
    J_gA, J_gg = np.diag(R_A), np.diag(R_g)
    if T.advects or T.dispersivity is not None:
        ct = g / A
        ct_A, ct_g = -g / A**2, 1 / A
        F_A = np.zeros_like(J_AA)
        F_g = np.zeros_like(J_AA)
        if T.advects:
            F_A += np.diag(q * ct_A) + ct[:, None] * q_A
            F_g += np.diag(q * ct_g) + ct[:, None] * q_g
        if T.dispersivity is not None:
            v2 = q * q / A
            Dis = T.dispersivity(v2)
            Dis_v = _dx(T.dispersivity, (v2,), 0)
            ct_z = D @ ct
            v2_A = (2 * q / A)[:, None] * q_A - np.diag(q * q / A**2)
            v2_g = (2 * q / A)[:, None] * q_g
            F_A -= (
                (Dis_v * A * ct_z)[:, None] * v2_A
                + np.diag(Dis * ct_z)
                + (Dis * A)[:, None] * (Dp * ct_A[None, :])
            )
            F_g -= (Dis_v * A * ct_z)[:, None] * v2_g + (Dis * A)[:, None] * (Dp * ct_g[None, :])
        J_gA = J_gA - Dp @ F_A
        J_gg = J_gg - Dp @ F_g
    Pi = ops.projector
    return np.block([[Pi @ J_AA, Pi @ J_Ag], [Pi @ J_gA, Pi @ J_gg]])


def complex_step_jacobian(disc: Discretisation, Y: np.ndarray) -> np.ndarray:
    """The Jacobian by the complex step through :func:`tendency`, column by column."""
    n = disc.n
    J = np.empty((2 * n, 2 * n))
    for j in range(2 * n):
        Yc = Y.astype(complex)
        Yc.flat[j] += 1j * _H
        J[:, j] = np.imag(tendency(disc, Yc)).ravel() / _H
    return J


def length_derivative(disc: Discretisation, Y: np.ndarray) -> np.ndarray:
    """``d tendency / dL`` at fixed ``Y`` and fixed kept modes, ``(2, n)`` (complex step)."""
    return np.imag(tendency(disc, Y.astype(complex), disc.L + 1j * _H * disc.L)) / (_H * disc.L)


def discretise_like(disc: Discretisation, L: float) -> Discretisation:
    """``disc`` at another length with the same grid and kept modes."""
    return dataclasses.replace(disc, L=float(L))


def _physical(disc: Discretisation) -> np.ndarray:
    """Factor from basis coefficients to the amplitudes of ``1, cos, sin``."""
    w = np.full(disc.size, math.sqrt(2 / disc.n))
    w[0] = 1 / math.sqrt(disc.n)
    return w


def transfer(coeffs: np.ndarray, old: Discretisation, new: Discretisation) -> np.ndarray:
    """Coefficients ``(2, K_old)`` of ``old`` as the same function of ``z/L`` on
    ``new``: amplitudes copied by mode number, modes ``new`` lacks dropped."""
    amp = coeffs * _physical(old)
    index = {int(m): j for j, m in enumerate(old.modes)}
    out = np.zeros((coeffs.shape[0], new.size))
    out[:, 0] = amp[:, 0]
    for j, m in enumerate(new.modes[1:]):
        if int(m) in index:
            i = index[int(m)]
            out[:, 1 + 2 * j : 3 + 2 * j] = amp[:, 2 * i - 1 : 2 * i + 1]
    return out / _physical(new)


# -- the compiled tendency and its derivatives by automatic differentiation -----------


@dataclass(frozen=True)
class Space:
    r"""The grid functions of one cell of ``n`` points that a tendency or its
    derivative acts on: periodic ones, or the Bloch functions
    :math:`f(z+\ell)=e^{i\theta}f(z)` of a state of period :math:`\ell`.

    A function of the space is ``ramp`` times a periodic one whose discrete
    Fourier coefficient ``r`` (``numpy.fft`` order) is a mode ``m_r`` of the
    tube; ``kappa`` is its wavenumber for unit cell length (0 for the grid's
    Nyquist mode, which has no derivative) and ``keep`` (0 or 1) says whether
    the solver keeps it.  ``bloch`` (static) is whether ``ramp`` is not 1.
    """

    ramp: object
    kappa: object
    keep: object
    bloch: bool = False


Space = jax.tree_util.register_dataclass(
    Space, data_fields=["ramp", "kappa", "keep"], meta_fields=["bloch"]
)


def bloch_modes(n: int, k: int, j: int) -> np.ndarray:
    """The mode ``m_r`` of the tube of ``k`` cells (``k n`` points) carried by the
    Fourier coefficient ``r`` of the Bloch class ``j``: ``m_r = k r + j``, taken in
    ``[-k n / 2, k n / 2)`` as on the tiled grid."""
    N = k * n
    return (k * np.arange(n) + j + N // 2) % N - N // 2


def cell_space(grid, L: float, k: int = 1, j: int = 0) -> Space:
    """The Bloch class ``j`` of ``k`` (periodic: ``k = 1, j = 0``) of the
    perturbations of period ``k L`` of a state of period ``L`` on ``grid``: the
    modes ``m = j (mod k)`` of the ``k``-tiled grid, kept as that grid keeps them."""
    n, N = grid.n, k * grid.n
    m = bloch_modes(n, k, j)
    tiled = dataclasses.replace(grid, n=N)
    keep = tiled.mask(np.array([k * L]))[0][np.abs(m)]
    kappa = np.where(m == -N // 2, 0.0, 2 * math.pi * m / k)
    ramp = np.exp(2j * math.pi * j * np.arange(n) / N)
    return Space(jnp.asarray(ramp), jnp.asarray(kappa), jnp.asarray(keep, float), j % k != 0)


def _coefficients(space: Space, f):
    """The Fourier coefficients of ``f / ramp`` (last axis)."""
    return jnp.fft.fft(f * jnp.conj(space.ramp) if space.bloch else f)


def _field(space: Space, f_hat, real: bool):
    """The grid function of the coefficients ``f_hat``; its real part for real data."""
    f = jnp.fft.ifft(f_hat)
    if space.bloch:
        f = f * space.ramp
    return f.real if real else f


def _apply(kind: str, space: Space, f):
    """``d/dz`` (unit length) or the solver's projection of ``f`` in ``space``."""
    f_hat = _coefficients(space, f)
    f_hat = 1j * space.kappa * f_hat if kind == "derivative" else space.keep * f_hat
    return _field(space, f_hat, not jnp.iscomplexobj(f))


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _linear(kind: str, state: Space, tangent: Space, f):
    r""":func:`_apply` of the state's space, whose derivative is that of ``tangent``.

    With ``tangent = state`` this is plain automatic differentiation of a
    linear map.  A Bloch ``tangent`` turns the Jacobian into the Bloch block:
    on :math:`\delta y(z+\ell)=e^{i\theta}\delta y(z)` every linear operator
    of the tendency acts through its shifted wavenumbers, every pointwise
    factor is the state's.
    """
    return _apply(kind, state, f)


@_linear.defjvp
def _linear_jvp(kind, primals, tangents):
    state, tangent, f = primals
    return _apply(kind, state, f), _apply(kind, tangent, tangents[2])


def _operator(space: Space, c, m):
    r"""The elliptic operator :math:`c-\partial_z m\,\partial_z` (unit length) on
    the Fourier coefficients of ``space``: :math:`\hat C+\kappa\hat M\kappa` with
    :math:`\hat C_{rs}=\hat c_{r-s}/n` (the product with ``c`` on the grid is the
    cyclic convolution of the coefficients, the ramp cancels), Hermitian.

    Formed on the coefficients, the mean mode (stress ~30 Pa) never meets the
    derivative terms (``kappa[0] = 0``): formed on the grid, their round-off
    (entries ~1e3 per s) times that mean would put a floor of ~1e-10 on the
    tendencies.
    """
    n = c.shape[-1]
    lag = (np.arange(n)[:, None] - np.arange(n)[None, :]) % n
    c_hat = jnp.fft.fft(jnp.real(c)) / n
    m_hat = jnp.fft.fft(jnp.real(m)) / n
    return c_hat[lag] + space.kappa[:, None] * m_hat[lag] * space.kappa[None, :]


def _solve_stress(space: Space, c, m, b):
    """``(sigma, d sigma / dz)`` (unit length) with ``c sigma - (m sigma')' = b``,
    by Cholesky: the tendency is exact for the discrete equations."""
    factor = jax.scipy.linalg.cho_factor(_operator(space, c, m))
    s_hat = jax.scipy.linalg.cho_solve(factor, _coefficients(space, b))
    real = not jnp.iscomplexobj(b)
    return _field(space, s_hat, real), _field(space, 1j * space.kappa * s_hat, real)


@jax.custom_jvp
def _stress_slope(state: Space, tangent: Space, c, m, b):
    r"""``d sigma / dz`` (unit length) of the elliptic solve :math:`\mathcal L\sigma=b`,
    :math:`\mathcal L=c-\partial_z m\,\partial_z`, whose derivative is the
    implicit one in ``tangent``,
    :math:`\delta\sigma=\mathcal L^{-1}\big(\delta b-\delta c\,\sigma
    +\partial_z(\delta m\,\partial_z\sigma)\big)` (only a linear solve: the
    derivative of the Cholesky factor is never formed)."""
    return _solve_stress(state, c, m, b)[1]


@_stress_slope.defjvp
def _stress_slope_jvp(primals, tangents):
    state, tangent, c, m, b = primals
    _, _, dc, dm, db = tangents
    sigma, s_z = _solve_stress(state, c, m, b)
    rhs = _coefficients(tangent, db - dc * sigma)
    rhs = rhs + 1j * tangent.kappa * _coefficients(tangent, dm * s_z)
    factor = jax.scipy.linalg.cho_factor(_operator(tangent, c, m))
    ds_hat = jax.scipy.linalg.cho_solve(factor, rhs)
    return s_z, _field(tangent, 1j * tangent.kappa * ds_hat, not jnp.iscomplexobj(db))


def _tendency(T: Terms, Y, L, state: Space, tangent: Space):
    """``(dY/dt, q)`` of the state ``Y = (A, g)`` ``(2, n)`` of a tube of length ``L``
    (the equations of :mod:`simulate.engine.terms`, in ``jax.numpy``)."""
    A, g = Y[0], Y[1]
    eps = jnp.sqrt(A) - 1
    P, m, c = T.stress(eps, g), T.mobility(eps), T.viscous(eps)
    q = -m * _stress_slope(state, tangent, c, m / L**2, c * P) / L

    def dz(f):
        return _linear("derivative", state, tangent, f) / L

    dA = -dz(q)
    dg = T.reaction(eps, g)
    F = None
    if T.advects:
        F = (g / A) * q
    if T.dispersivity is not None:
        dispersive = T.dispersivity(q * q / A) * A * dz(g / A)
        F = -dispersive if F is None else F - dispersive
    if F is not None:
        dg = dg - dz(F)
    return _linear("project", state, tangent, jnp.stack([dA, dg])), q


@jax.jit
def _evaluate(problem: Problem, space: Space, Y, L):
    return _tendency(problem.terms(), Y, L, space, space)


@jax.jit
def _directional(problem: Problem, state: Space, tangent: Space, Y, L, V, dL):
    """The derivatives of the tendency along the directions ``(V[i], dL[i])`` in ``(Y, L)``."""
    T = problem.terms()

    def f(y, length):
        return _tendency(T, y, length, state, tangent)[0]

    return jax.vmap(lambda v, dl: jax.jvp(f, (Y, L), (v, dl))[1])(V, dL)


def _width(disc: Discretisation) -> int:
    """Directions per field of a compiled linearisation: the most coefficients a
    periodic or Bloch space of this grid can keep, so the program depends on
    ``n`` alone (the cut-off moves the count with ``L``)."""
    return 2 * int(disc.grid.mask(np.array([np.inf]))[0].sum())


def autodiff_tendency(disc: Discretisation, Y: np.ndarray, L: float | None = None) -> np.ndarray:
    """``dY/dt`` of the state ``Y = (A, g)`` ``(2, n)`` (``L`` defaults to ``disc.L``), compiled."""
    F, _ = _evaluate(disc.problem, disc.space, jnp.asarray(Y, float), disc.L if L is None else L)
    return np.asarray(F)


def linearise(
    disc: Discretisation, Y: np.ndarray, basis: np.ndarray | None = None, space: Space | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    """The Jacobian of the tendency at the real state ``Y`` ``(2, n)`` on ``basis``
    and its derivative in ``L``, by forward-mode automatic differentiation.

    Parameters
    ----------
    basis
        Orthonormal columns ``(n, K)`` of the perturbations (default: the kept
        real Fourier basis ``disc.basis``; the identity gives the Jacobian on
        the grid values).
    space
        The space of the perturbations (default: periodic, ``disc.space``); a
        Bloch space (:func:`cell_space`) gives the Bloch block of the tiled state.

    Returns
    -------
    M, dL
        ``M = B^H J B`` ``(2K, 2K)``, rows and columns ``(A, g)`` by basis
        column; ``dL = B^H dF/dL`` ``(2K,)`` at fixed kept modes (``None`` for
        a Bloch space).
    """
    B = disc.basis if basis is None else basis
    sp = disc.space if space is None else space
    n, K = B.shape
    w = max(K, _width(disc))
    dtype = complex if sp.bloch else float
    V = np.zeros((2 * w + 1, 2, n), dtype)
    V[:K, 0] = B.T
    V[w : w + K, 1] = B.T
    dL = np.zeros(2 * w + 1)
    if not sp.bloch:
        dL[-1] = 1.0
    out = _directional(
        disc.problem, disc.space, sp, jnp.asarray(Y, dtype), disc.L, jnp.asarray(V), jnp.asarray(dL)
    )
    out = np.asarray(out)
    BH = B.conj().T
    cols = np.concatenate([out[:K], out[w : w + K]]) @ BH.T  # (2K, 2, K): column, field, row
    M = cols.reshape(2 * K, 2 * K).T
    return M, (None if sp.bloch else (out[-1] @ BH.T).ravel())


def autodiff_jacobian(disc: Discretisation, Y: np.ndarray, space: Space | None = None):
    """The Jacobian ``d tendency / dY`` on the grid values ``(2n, 2n)`` (rows and
    columns ``A_0..A_{n-1}, g_0..g_{n-1}``) and ``d tendency / dL`` ``(2, n)``."""
    M, dL = linearise(disc, Y, np.eye(disc.n), space)
    return M, (None if dL is None else dL.reshape(2, disc.n))
