r"""The spectrum of a travelling wave in its moving frame.

A wave :math:`Y(z-ct)` of :math:`\dot y=F(y)` is a steady state of
:math:`\dot y=F(y)+cDy`; its stability is the spectrum of
:math:`J+cD` (:func:`moving_frame_jacobian`) on the kept coefficients.  Two
neutral modes are removed exactly, not by discarding small eigenvalues: the
row of :math:`\overline A` is zero (volume conservation), so that row and
column are dropped; the translation mode :math:`u=DY` is an eigenvector with
eigenvalue 0 and is quotiented out by the Householder reflector :math:`H` with
:math:`Hu\propto e_1` (:math:`W=H_{:,1:}` spans :math:`u^\perp` and
:math:`W^T(J+cD)W` has the spectrum of the quotient).

Eigenvalues are dense (``numpy.linalg.eig``) or, for large matrices, the
``nev`` nearest to a shift :math:`\sigma` by shift-invert Arnoldi
(``scipy.sparse.linalg.eigs``, one LU of :math:`M-\sigma I`): every
eigenvalue within :math:`|s-\sigma|<` ``radius`` is then found, so a growth
rate is certified when the radius exceeds it.  Each eigenvector is classed
*long-wave* when most of its power lies at wavelengths of at least 10 a*
(the lubrication limit).  :func:`linear_travelling_mode` is the uniform
state's travelling eigenmode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simulate.travelling.jacobian import Discretisation, linearise

__all__ = [
    "moving_frame_jacobian",
    "Stability",
    "spectrum",
    "eigen",
    "long_wave_classes",
    "mode_content",
    "linear_travelling_mode",
    "DENSE_LIMIT",
]

#: Matrix size above which ``method = "auto"`` uses shift-invert.
DENSE_LIMIT = 1500


def moving_frame_jacobian(
    disc: Discretisation, coeffs: np.ndarray, c: float, space=None
) -> np.ndarray:
    """``J + c D`` on the kept coefficients ``(A, g)`` of a state, ``(2K, 2K)``.

    ``space`` (default: periodic perturbations) has ``operators`` (a
    :class:`simulate.travelling.jacobian.Space`), ``basis`` ``(n, K)``
    (orthonormal kept columns) and ``derivative`` (``d/dz`` on them); a
    :class:`simulate.travelling.bloch.BlochSpace` gives the Bloch block.
    """
    Y = coeffs @ disc.basis.T
    if space is None:
        J, _ = linearise(disc, Y)
        Dc = disc.coefficient_derivative()
    else:
        J, _ = linearise(disc, Y, space.operators)
        Dc = space.derivative
    return J + c * np.kron(np.eye(2), Dc)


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
    vanish when the two neutral modes are exact.  ``method`` is ``"dense"``
    (the whole spectrum) or ``"shift-invert"`` (the eigenvalues within
    ``radius`` of each shift ``sigma`` only); ``block`` the Bloch index ``j`` of each
    eigenvalue for a multi-wave state (:mod:`simulate.travelling.bloch`), else ``None``.
    """

    eigenvalues: np.ndarray
    long_wave: np.ndarray
    vectors: np.ndarray
    index: np.ndarray
    volume_row: float
    translation_residual: float
    long_wavelength_m: float
    method: str = "dense"
    sigma: object = 0.0
    radius: float = math.inf
    block: np.ndarray | None = None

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


def eigen(
    M: np.ndarray, *, method: str = "auto", nev: int = 40, sigma=0.0
) -> tuple[np.ndarray, np.ndarray, str, float]:
    """Eigenpairs of ``M`` sorted by decreasing real part: ``(s, vectors, method, radius)``.

    ``method``: ``"dense"`` (all), ``"shift-invert"`` (the ``nev`` nearest each
    shift of ``sigma``, a number or a sequence, merged; ``radius`` = the
    smallest over the shifts of the largest ``|s - sigma|`` returned: within
    that distance of every shift none is missed) or ``"auto"`` (dense up to
    :data:`DENSE_LIMIT`).  A real ``M`` has conjugate pairs, so shifts on the
    upper half of the imaginary axis cover both halves.
    """
    if method == "auto":
        method = "dense" if M.shape[0] <= DENSE_LIMIT else "shift-invert"
    if method == "dense" or nev >= M.shape[0] - 2:
        s, y = np.linalg.eig(M)
        method, radius = "dense", math.inf
    elif method == "shift-invert":
        from scipy.sparse.linalg import eigs

        found, vecs, radius = [], [], math.inf
        for sh in np.atleast_1d(sigma):
            sh = complex(sh)
            A = M.astype(complex) if sh.imag else M
            si, yi = eigs(A, k=nev, sigma=sh if sh.imag else sh.real, which="LM")
            radius = min(radius, float(np.abs(si - sh).max()))
            for x, v in zip(si, yi.T, strict=True):
                conj = not np.iscomplexobj(M) and x.imag
                for xx, vv in ((x, v), (x.conjugate(), v.conjugate())) if conj else ((x, v),):
                    if not any(abs(xx - f) <= 1e-9 * max(abs(xx), 1e-12) for f in found):
                        found.append(xx)
                        vecs.append(vv)
        s, y = np.array(found), np.array(vecs).T
    else:
        raise ValueError(f"method must be dense, shift-invert or auto, got {method!r}")
    order = np.argsort(-s.real, kind="stable")
    return s[order], y[:, order], method, radius


def long_wave_classes(vectors: np.ndarray, wavenumbers: np.ndarray, lw: float) -> np.ndarray:
    """Whether each coefficient vector ``(2K, m)`` (fields ``A``, ``g`` on basis
    columns of ``wavenumbers`` [1/m]) has most of its power at wavelengths ``>= lw``."""
    K = wavenumbers.size
    power = np.abs(vectors.reshape(2, K, -1)) ** 2
    power = power / np.maximum(power.sum(axis=1, keepdims=True), 1e-300)  # each field to unit norm
    power = power.sum(axis=0)
    k = np.abs(wavenumbers)
    long = (k <= 2 * math.pi / lw) & (k > 0)
    return power[long].sum(axis=0) > 0.5 * power[k > 0].sum(axis=0)


def _householder(u: np.ndarray) -> np.ndarray:
    """``v`` of the reflector ``H = I - 2 v v^T`` with ``H u = -sign(u_0) |u| e_1``."""
    v = u.copy()
    v[0] += math.copysign(np.linalg.norm(u), u[0])
    return v / np.linalg.norm(v)


def spectrum(
    disc: Discretisation,
    coeffs: np.ndarray,
    c: float,
    *,
    vectors: int = 4,
    long_wavelength_m: float | None = None,
    method: str = "auto",
    nev: int = 40,
    sigma=0.0,
) -> Stability:
    """Eigenvalues of the moving-frame linearisation at the wave ``(coeffs, c)``
    with the volume and translation modes removed, each eigenvector classed
    long- or short-wave; the fields of the ``vectors`` leading ones of each
    class.  ``method``, ``nev``, ``sigma``: see :func:`eigen`."""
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
    v = _householder(u)
    Jv, vJ = Jr @ v, v @ Jr
    HJH = Jr - 2 * np.outer(v, vJ) - 2 * np.outer(Jv, v) + 4 * (v @ Jv) * np.outer(v, v)
    s, y, used, radius = eigen(HJH[1:, 1:], method=method, nev=nev, sigma=sigma)
    y = np.insert(y, 0, 0.0, axis=0)
    full = np.insert(y - 2 * np.outer(v, v @ y), 0, 0.0, axis=0)  # W y, then the mean of A
    long_wave = long_wave_classes(full, d.wavenumbers(), lw)
    pick = np.concatenate(
        [np.flatnonzero(long_wave)[:vectors], np.flatnonzero(~long_wave)[:vectors]]
    )
    pick = np.unique(np.concatenate([pick, np.arange(min(vectors, s.size))]))
    fields = full[:, pick].T.reshape(-1, 2, K) @ d.basis.T
    return Stability(s, long_wave, fields, pick, volume_row, translation, lw, used, sigma, radius)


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
    n, K = disc.n, disc.size
    kept = list(disc.modes)
    if m not in kept or m == 0:
        raise ValueError(f"mode {m} is not a kept wave mode of this grid")
    i = kept.index(m)
    J, _ = linearise(disc, np.ones((2, n)))
    cs = np.array([2 * i - 1, 2 * i])  # the orthonormal cos, sin of mode m in disc.basis
    R = J[np.concatenate([cs, K + cs])][:, np.concatenate([cs, K + cs])].reshape(2, 2, 2, 2)
    # R: (field, cos|sin) x (field, cos|sin); e^{i k z} / sqrt(n) = (cos + i sin) / sqrt(2)
    M = 0.5 * (R[:, 0, :, 0] + R[:, 1, :, 1] + 1j * (R[:, 0, :, 1] - R[:, 1, :, 0]))
    s, v = np.linalg.eig(M)
    # e^{i k z + s t} moves towards +z when Im s < 0
    i = int(np.argmin(direction * s.imag))
    v = v[:, i] / v[0, i]
    e = np.exp(2j * math.pi * m * np.arange(n) / n)
    return np.real(v[:, None] * e[None, :]), complex(s[i])
