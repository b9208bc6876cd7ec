r"""Multi-wave states: the one-wave wave repeated, and its stability by Bloch blocks.

A k-wave travelling wave of a tube of length :math:`L` is the one-wave wave
of length :math:`\ell=L/k` repeated k times (:func:`tile`), so its existence
comes free with the one-wave branch.  Its stability in the tube of length
:math:`L` is that of perturbations of period :math:`L`.  The linearisation
about a state of period :math:`\ell` commutes with the shift by :math:`\ell`,
so those perturbations split into k Bloch classes

.. math::

    \delta y(z+\ell)=e^{i\theta_j}\,\delta y(z),\qquad \theta_j=2\pi j/k,
    \quad j=0,\dots,k-1,

the modes :math:`m\equiv j \pmod k` of :math:`L`.  On such a perturbation the
pointwise factors of the Jacobian are unchanged and every operator is
diagonal in the modes :math:`m`, so each class is a problem on one cell of
``n`` points (:class:`BlochSpace`): the basis
:math:`\Phi_{ir}=e^{2\pi i m_r i/(kn)}/\sqrt n` of the cell's values
(:math:`m_r\equiv kr+j`, taken in :math:`[-kn/2,kn/2)` as on the tiled grid),
the derivative :math:`\operatorname{diag}(2\pi i m_r/L)` (none at the tiled
Nyquist mode) and the tiled grid's mask of :math:`m_r`.  The block itself is
automatic differentiation of the one tendency with these operators in the
tangent (:class:`simulate.travelling.jacobian.Space`,
:func:`simulate.travelling.jacobian.linearise`): no Bloch chain rule is
written by hand.  The spectrum of the k-wave state is the union of the k
block spectra, exactly (:func:`bloch_spectrum`); the block :math:`j=0` is the
one-wave problem with its two neutral modes, removed as in
:mod:`simulate.travelling.moving_frame`; blocks :math:`j` and :math:`k-j` are complex
conjugates, so :math:`\lfloor k/2\rfloor+1` blocks suffice.  The dense
spectrum of :func:`tile`'s state, ``k^3`` times dearer, checks it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from simulate.travelling.jacobian import Discretisation, Space, discretise, padded_space
from simulate.travelling.moving_frame import (
    Stability,
    eigen,
    long_wave_classes,
    moving_frame_jacobian,
    spectrum,
)

__all__ = [
    "BlochSpace",
    "bloch_modes",
    "bloch_space",
    "block_spectrum",
    "bloch_spectrum",
    "tile",
    "tiled_grid",
]


@dataclass(frozen=True)
class BlochSpace:
    """The Bloch class ``j`` of perturbations of period ``k l`` of a state of
    period ``l`` on ``n`` points.

    ``modes`` the kept mode numbers of ``L = k l`` (signed), ``wavenumbers``
    theirs [1/m], ``basis`` ``(n, K)`` the cell values of those modes
    (orthonormal), ``derivative`` ``d/dz`` on them, ``operators`` the
    :class:`simulate.travelling.jacobian.Space` the linearisation's tangent
    lives in (:func:`simulate.travelling.jacobian.linearise`).
    """

    k: int
    j: int
    operators: Space
    basis: np.ndarray
    derivative: np.ndarray
    modes: np.ndarray
    wavenumbers: np.ndarray

    @property
    def theta(self) -> float:
        return 2 * math.pi * self.j / self.k


def tiled_grid(disc: Discretisation, k: int):
    """The solver's grid of ``k n`` points (same cut-off and dealiasing)."""
    if disc.grid is None:
        raise ValueError("the discretisation carries no grid (use jacobian.discretise)")
    return dataclasses.replace(disc.grid, n=k * disc.n)


def bloch_modes(n: int, k: int, j: int) -> np.ndarray:
    """The mode ``m_r`` of the tube of ``k`` cells (``k n`` points) carried by
    column ``r`` of the Bloch class ``j``: ``m_r = k r + j``, taken in
    ``[-k n / 2, k n / 2)`` as on the tiled grid."""
    N = k * n
    return (k * np.arange(n) + j + N // 2) % N - N // 2


def bloch_space(disc: Discretisation, k: int, j: int) -> BlochSpace:
    """The Bloch class ``j`` of ``k`` (``0 <= j < k``) for states of ``disc``."""
    if not (k >= 1 and 0 <= j < k):
        raise ValueError(f"need k >= 1 and 0 <= j < k, got k = {k}, j = {j}")
    n, N, L = disc.n, k * disc.n, k * disc.L
    m = bloch_modes(n, k, j)
    phase = np.outer(np.arange(n), m) % N / N  # reduced exactly: see jacobian._real_fourier
    Phi = np.exp(2j * math.pi * phase) / math.sqrt(n)
    kappa = 2 * math.pi * m / L
    ik = 1j * np.where(m == -N // 2, 0.0, kappa)  # the Nyquist mode has no derivative
    keep = tiled_grid(disc, k).mask(np.array([L]))[0][np.abs(m)]
    # d/dz is diagonal in Phi; the Space's derivative is for unit cell length
    space = padded_space(Phi, np.arange(n), ik * disc.L, keep)
    return BlochSpace(k, j, space, Phi[:, keep], np.diag(ik[keep]), m[keep], kappa[keep])


def block_spectrum(
    disc: Discretisation,
    coeffs: np.ndarray,
    c: float,
    space: BlochSpace,
    *,
    method: str = "auto",
    nev: int = 40,
    sigma: complex = 0.0,
) -> tuple[np.ndarray, np.ndarray, str, float]:
    """Eigenpairs ``(s, coefficient vectors (2K, m), method, radius)`` of the
    Bloch block ``space`` (``j != 0``: no neutral modes) of the wave
    ``(coeffs, c)`` on ``disc``, by :func:`simulate.travelling.moving_frame.eigen`."""
    if space.j == 0:
        raise ValueError("block 0 is the one-wave problem: use moving_frame.spectrum")
    M = moving_frame_jacobian(disc, coeffs, c, space)
    return eigen(M, method=method, nev=nev, sigma=sigma)


def bloch_spectrum(
    wave,
    k: int,
    *,
    vectors: int = 4,
    long_wavelength_m: float | None = None,
    method: str = "auto",
    nev: int = 40,
    sigma: complex = 0.0,
    one_wave: Stability | None = None,
) -> Stability:
    """The spectrum of the k-wave state made of ``wave`` (a one-wave
    :class:`simulate.travelling.waves.Wave` of length ``L/k``) in the tube of length
    ``L``, as the union of its Bloch blocks.

    ``block`` of the result gives ``j`` per eigenvalue; ``vectors`` holds the
    leading eigenvectors of each class as fields ``(2, k n)`` on the tiled
    grid.  ``one_wave`` reuses an already computed block 0.  Options as in
    :func:`simulate.travelling.moving_frame.spectrum`; with shift-invert, ``radius`` is
    the smallest over the blocks.
    """
    d = wave.disc
    lw = 10 * d.terms.params.a if long_wavelength_m is None else long_wavelength_m
    opts = dict(method=method, nev=nev, sigma=sigma)
    st0 = one_wave or spectrum(
        d, wave.coeffs, wave.c, vectors=vectors, long_wavelength_m=lw, **opts
    )
    # entries: (j, eigenvalues, long-wave classes, picked local indices, their tiled fields)
    entries = [(0, st0.eigenvalues, st0.long_wave, st0.index, _tiled(st0.vectors, k, 0))]
    radius, used = st0.radius, {st0.method}
    for j in range(1, k // 2 + 1):
        sp = bloch_space(d, k, j)
        s, y, how, r = block_spectrum(d, wave.coeffs, wave.c, sp, **opts)
        long = long_wave_classes(y, sp.wavenumbers, lw)
        radius, used = min(radius, r), used | {how}
        pick = np.unique(
            np.concatenate([np.flatnonzero(long)[:vectors], np.flatnonzero(~long)[:vectors]])
        )
        cells = y[:, pick].T.reshape(-1, 2, sp.basis.shape[1]) @ sp.basis.T
        entries.append((j, s, long, pick, _tiled(cells, k, j)))
        if 2 * j != k:  # block k - j holds the complex conjugates
            entries.append((k - j, s.conj(), long, pick, _tiled(cells.conj(), k, k - j)))
    s = np.concatenate([e[1] for e in entries])
    order = np.argsort(-s.real, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    offsets = np.cumsum([0] + [e[1].size for e in entries])
    index = np.concatenate(
        [rank[o + np.asarray(e[3], int)] for o, e in zip(offsets[:-1], entries, strict=True)]
    )
    return Stability(
        s[order],
        np.concatenate([e[2] for e in entries])[order],
        np.concatenate([e[4] for e in entries]),
        index,
        st0.volume_row,
        st0.translation_residual,
        lw,
        "+".join(sorted(used)),
        sigma,
        radius,
        np.concatenate([np.full(e[1].size, e[0]) for e in entries])[order],
    )


def _tiled(cell: np.ndarray, k: int, j: int) -> np.ndarray:
    """Cell values ``(..., n)`` of a Bloch-``j`` function extended to the ``k n``
    points of the whole tube: ``f(z + p l) = e^{2 pi i p j / k} f(z)``."""
    phase = np.exp(2j * math.pi * j * np.arange(k) / k)
    return (phase[:, None] * cell[..., None, :]).reshape(*cell.shape[:-1], -1)


def tile(wave, k: int):
    """The k-wave state: ``wave`` (length ``l``, ``n`` points) repeated on the
    solver's grid of ``k n`` points and length ``k l``, as a
    :class:`simulate.travelling.waves.Wave` (mode ``m`` of ``l`` is mode ``k m``)."""
    from simulate.travelling.waves import Wave

    d = wave.disc
    big = discretise(dataclasses.replace(d.problem, grid=tiled_grid(d, k)), k * d.L)
    index = {int(m): i for i, m in enumerate(big.modes)}
    out = np.zeros((2, big.size))
    scale = math.sqrt(k)  # the orthonormal basis of k n points is 1/sqrt(k) smaller
    out[:, 0] = wave.coeffs[:, 0] * scale
    for i, m in enumerate(d.modes[1:]):
        jj = index[int(k * m)]
        out[:, 2 * jj - 1 : 2 * jj + 1] = wave.coeffs[:, 2 * i + 1 : 2 * i + 3] * scale
    return Wave(big, out, wave.c, wave.mu, wave.history)
