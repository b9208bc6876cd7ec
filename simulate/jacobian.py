r"""The periodic spectral right-hand side as dense matrices, and its exact Jacobian.

The travelling-wave solver (:mod:`simulate.travelling`) needs the tendencies
of :class:`simulate.rhs.RightHandSide` on a :class:`simulate.grids.SpectralGrid`
and their derivative.  Here the same discrete operations are written with dense
matrices: :math:`D` the spectral derivative (``grid.grad``/``grid.div``, the
Nyquist mode without derivative), :math:`\Pi` the grid's projection
(``grid.mask(L)``: the 2/3 rule and the cut-off), and a direct Cholesky solve of
the elliptic operator :math:`\mathcal L=\operatorname{diag}(c)-D\operatorname{diag}(m)D`
in place of the solver's conjugate gradients (so the tendency is the solver's
to its CG tolerance and exact for the discrete equations).  With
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
exact to round-off for the analytic terms of :mod:`simulate.terms`.  Every
function here accepts complex states, so the complex step through the whole
tendency (:func:`complex_step_jacobian`, :func:`length_derivative`) gives an
independent exact Jacobian for the tests.

The moving frame: :func:`moving_frame_jacobian` is :math:`J+cD` on the kept
coefficients of a travelling wave and :func:`spectrum` its eigenvalues with the
two neutral modes removed (see :mod:`simulate.travelling`);
:func:`linear_travelling_mode` is the uniform state's travelling eigenmode.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve, null_space

from .terms import Terms

__all__ = [
    "Discretisation",
    "discretise",
    "tendency",
    "jacobian",
    "complex_step_jacobian",
    "length_derivative",
    "discretise_like",
    "transfer",
    "moving_frame_jacobian",
    "Stability",
    "spectrum",
    "mode_content",
    "linear_travelling_mode",
]

_H = 1e-30  # complex step


@dataclass(frozen=True)
class Discretisation:
    """The dense operators of one periodic spectral grid at one tube length.

    Attributes
    ----------
    terms
        The model's pointwise terms.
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
    """

    terms: Terms
    n: int
    L: float
    modes: np.ndarray
    D1: np.ndarray
    basis: np.ndarray
    fourier: np.ndarray
    K1: np.ndarray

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


def discretise(terms: Terms, grid, L: float) -> Discretisation:
    """The dense operators of ``grid`` (a periodic ``SpectralGrid``) at length ``L``."""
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
    return Discretisation(terms, n, float(L), modes, D1, basis, fourier, K1)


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


def _solver(Lh):
    if np.iscomplexobj(Lh):
        return lambda b: np.linalg.solve(Lh, b)
    chol = cho_factor(Lh)
    return lambda b: cho_solve(chol, b)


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


def jacobian(disc: Discretisation, Y: np.ndarray) -> np.ndarray:
    """The exact Jacobian ``d tendency / dY`` at a real state ``Y``, shape ``(2n, 2n)``.

    Rows and columns are ordered ``(A_0..A_{n-1}, g_0..g_{n-1})``.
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
    # elliptic solve, d sigma = Lop^-1 (d(cP) - dLop sigma), in the Fourier basis
    # (Phi^T D = K Phi^T); only d sigma / dz is needed
    rhs_A = Phi.T * ((c_e * (P - sigma) + c * P_e) * de)[None, :] + K @ (
        Phi.T * (m_e * s_z * de)[None, :]
    )
    sz_A = Phi @ (K @ solve(rhs_A))
    sz_g = Phi @ (K @ solve(Phi.T * (c * P_g)[None, :]))
    q_A = -np.diag(m_e * de * s_z) - m[:, None] * sz_A
    q_g = -m[:, None] * sz_g
    J_AA, J_Ag = -D @ q_A, -D @ q_g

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
                + (Dis * A)[:, None] * (D * ct_A[None, :])
            )
            F_g -= (Dis_v * A * ct_z)[:, None] * v2_g + (Dis * A)[:, None] * (D * ct_g[None, :])
        J_gA = J_gA - D @ F_A
        J_gg = J_gg - D @ F_g
    Pi = disc.projector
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


# ----------------------------------------------------------------------
# The moving frame: spectrum of a travelling wave, the uniform state's modes
# ----------------------------------------------------------------------
def moving_frame_jacobian(disc: Discretisation, coeffs: np.ndarray, c: float) -> np.ndarray:
    """``J + c D`` on the kept coefficients ``(A, g)`` of a state, ``(2K, 2K)``."""
    d, n = disc, disc.n
    B = d.basis
    J = jacobian(d, coeffs @ B.T)
    top = np.block(
        [[B.T @ J[:n, :n] @ B, B.T @ J[:n, n:] @ B], [B.T @ J[n:, :n] @ B, B.T @ J[n:, n:] @ B]]
    )
    return top + c * np.kron(np.eye(2), d.coefficient_derivative())


@dataclass(frozen=True)
class Stability:
    """The spectrum of a wave in its moving frame, neutral modes removed.

    ``eigenvalues`` [1/s] sorted by decreasing real part; ``long_wave[i]``
    says whether eigenvector ``i`` has most of its power at wavelengths of at
    least ``long_wavelength_m`` (the lubrication limit, 10 a*, by default);
    ``vectors`` are the eigenvectors ``index`` as complex fields
    ``(m, 2, n)`` (``A``, ``g``) on the grid: the leading few of each class.
    ``volume_row`` and ``translation_residual`` are the sizes (relative to the
    matrix norm) of the mean-``A`` row and of ``(J + cD) DY / |DY|``, which
    vanish when the two neutral modes are exact.
    """

    eigenvalues: np.ndarray
    long_wave: np.ndarray
    vectors: np.ndarray
    index: np.ndarray
    volume_row: float
    translation_residual: float
    long_wavelength_m: float

    @property
    def leading(self) -> complex:
        """The leading eigenvalue over all kept modes."""
        return complex(self.eigenvalues[0])

    @property
    def leading_long(self) -> complex:
        """The leading eigenvalue among long-wave eigenvectors."""
        i = np.flatnonzero(self.long_wave)
        return complex(self.eigenvalues[i[0]]) if i.size else complex(-np.inf)

    def vector(self, i: int) -> np.ndarray:
        """Eigenvector ``i`` (an index into ``eigenvalues``) as fields ``(2, n)``."""
        return self.vectors[list(self.index).index(i)]


def spectrum(
    disc: Discretisation,
    coeffs: np.ndarray,
    c: float,
    *,
    vectors: int = 4,
    long_wavelength_m: float | None = None,
) -> Stability:
    """Eigenvalues of the moving-frame linearisation at the wave ``(coeffs, c)``
    with the volume and translation modes removed, each eigenvector classed
    long- or short-wave; the fields of the ``vectors`` leading ones of each class."""
    d = disc
    K = d.size
    lw = 10 * d.terms.params.a if long_wavelength_m is None else long_wavelength_m
    Jm = moving_frame_jacobian(disc, coeffs, c)
    norm = np.linalg.norm(Jm, 1)
    volume_row = float(np.abs(Jm[0]).max() / norm)
    Jr = Jm[1:, 1:]  # the mean-A row is zero: its column leaves the spectrum
    u = np.delete((d.coefficient_derivative() @ coeffs.T).T.ravel(), 0)  # keeps the mean
    u /= np.linalg.norm(u)
    translation = float(np.linalg.norm(Jr @ u) / norm)
    W = null_space(u[None, :])
    s, y = np.linalg.eig(W.T @ Jr @ W)
    order = np.argsort(-s.real, kind="stable")
    s, full = s[order], np.insert(W @ y[:, order], 0, 0.0, axis=0)  # (2K, m) coefficients
    power = np.abs(full.reshape(2, K, -1)) ** 2
    power = power / power.sum(axis=1, keepdims=True)  # each field to unit norm
    power = power.sum(axis=0)
    long = np.abs(d.wavenumbers()) <= 2 * math.pi / lw
    long_wave = power[long & (d.wavenumbers() > 0)].sum(axis=0) > 0.5 * power[1:].sum(axis=0)
    pick = np.concatenate(
        [np.flatnonzero(long_wave)[:vectors], np.flatnonzero(~long_wave)[:vectors]]
    )
    pick = np.unique(np.concatenate([pick, np.arange(min(vectors, s.size))]))
    fields = full[:, pick].T.reshape(-1, 2, K) @ d.basis.T
    return Stability(s, long_wave, fields, pick, volume_row, translation, lw)


def mode_content(field: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed mode numbers and power fractions of complex fields ``(..., n)``.

    The power is summed over the leading axes (``A`` and ``g``, each scaled to
    unit norm); modes are ordered by decreasing power.
    """
    f = np.asarray(field, dtype=complex).reshape(-1, field.shape[-1])
    f = f / np.linalg.norm(f, axis=-1, keepdims=True)
    power = (np.abs(np.fft.fft(f, axis=-1)) ** 2).sum(axis=0)
    power[0] = 0.0  # a perturbation's mean is not a wave
    m = np.fft.fftfreq(f.shape[-1], d=1.0 / f.shape[-1]).astype(int)
    order = np.argsort(-power, kind="stable")
    return m[order], power[order] / power.sum()


def linear_travelling_mode(
    disc: Discretisation, m: int = 1, direction: int = 1
) -> tuple[np.ndarray, complex]:
    """The linear eigenmode ``(A, g)`` ``(2, n)`` of mode ``m`` of the uniform
    state that travels towards ``+z`` (``direction = 1``) or ``-z``, with its
    eigenvalue ``s``; ``A`` has unit cosine amplitude at ``z = 0``."""
    n = disc.n
    J = jacobian(disc, np.ones((2, n)))
    e = np.exp(2j * math.pi * m * np.arange(n) / n)
    M = np.array(
        [
            [np.vdot(e, J[i * n : (i + 1) * n, j * n : (j + 1) * n] @ e) / n for j in range(2)]
            for i in range(2)
        ]
    )
    s, v = np.linalg.eig(M)
    # e^{i k z + s t} moves towards +z when Im s < 0
    i = int(np.argmin(direction * s.imag))
    v = v[:, i] / v[0, i]
    return np.real(v[:, None] * e[None, :]), complex(s[i])
