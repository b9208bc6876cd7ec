"""Multi-wave states: tiling, Bloch blocks against the dense tiled spectrum.

The wave is the one-wave solution at L = λ_lin on 32 points (small, so that the
dense spectra of the tiled 2- and 3-wave states take milliseconds).
"""

from __future__ import annotations

import numpy as np
import pytest

from simulate.scenes.reading import load_scene
from simulate.travelling.bloch import bloch_space, bloch_spectrum, block_spectrum, tile
from simulate.travelling.moving_frame import moving_frame_jacobian
from simulate.travelling.waves import Wave, newton, stability, start_from_simulation

pytestmark = pytest.mark.full(reason="Bloch spectra of the travelling waves")

SCENE = load_scene("fig3", ["tube.length=1.0", 'numerics.method="spectral"'])
LAM = SCENE.lambda_lin_m


@pytest.fixture(scope="module")
def wave() -> Wave:
    start = start_from_simulation(SCENE, LAM, 32, periods=20)
    return newton(start.disc, start.coeffs, start.c)


@pytest.mark.parametrize("k", [2, 3])
def test_tiled_wave_is_a_k_wave_solution(wave, k):
    """The repeated wave solves the k-wave equations to round-off (the one-wave
    residual is ~1e-13), Newton on the big grid has nothing left to do, and its
    fields are the one-wave fields repeated."""
    tw = tile(wave, k)
    assert tw.disc.n == k * wave.disc.n and tw.L == pytest.approx(k * wave.L)
    assert tw.residual() < 1e-12
    again = newton(tw.disc, tw.coeffs, tw.c)
    assert len(again.history) <= 2
    assert np.abs(again.coeffs - tw.coeffs).max() < 1e-10 * np.abs(tw.coeffs).max()
    np.testing.assert_allclose(tw.Y, np.tile(wave.Y, (1, k)), rtol=0, atol=1e-14)


@pytest.mark.parametrize("k", [2, 3])
def test_bloch_spectrum_equals_the_dense_tiled_spectrum(wave, k):
    """The union of the Bloch blocks is the spectrum of the tiled state (both
    with the two neutral modes removed), eigenvalue by eigenvalue; round-off on
    matrices of norm ~1 /s gives ~1e-14, 1e-11 leaves room for the
    ill-conditioned pairs."""
    bs = bloch_spectrum(wave, k)
    ts = stability(tile(wave, k))
    assert bs.eigenvalues.size == ts.eigenvalues.size
    for s in bs.eigenvalues:
        assert np.abs(ts.eigenvalues - s).min() < 1e-11
    for s in ts.eigenvalues:
        assert np.abs(bs.eigenvalues - s).min() < 1e-11
    assert np.array_equal(np.sort(bs.long_wave), np.sort(ts.long_wave))
    assert bs.leading_long.real == pytest.approx(ts.leading_long.real, abs=1e-12)
    assert set(bs.block) == set(range(k))


def test_bloch_eigenvectors_are_eigenvectors_of_the_tiled_problem(wave):
    """A Bloch eigenvector (j != 0) extended with its phases to the whole tube
    is an eigenvector of the tiled moving-frame Jacobian with the same
    eigenvalue.  (Those of block 0 are eigenvectors of the quotient by the
    neutral modes, which differ from the full ones by a neutral component.)"""
    k = 3
    tw = tile(wave, k)
    Jt = moving_frame_jacobian(tw.disc, tw.coeffs, tw.c)
    bs = bloch_spectrum(wave, k)
    B = tw.disc.basis
    picked = [i for i in bs.index if bs.block[i] != 0]
    assert len(picked) >= 8
    for i in picked:
        f = bs.vector(i)  # (2, k n) fields on the tiled grid
        x = (f @ B).ravel()  # coefficients on the tiled kept basis
        assert np.linalg.norm((f @ B) @ B.T - f) < 1e-10 * np.linalg.norm(f)  # kept modes only
        s = bs.eigenvalues[i]
        assert np.linalg.norm(Jt @ x - s * x) < 1e-10 * np.linalg.norm(x)


def test_conjugate_blocks(wave):
    """Block k - j is the complex conjugate of block j."""
    d = wave.disc
    s1 = block_spectrum(d, wave.coeffs, wave.c, bloch_space(d, 3, 1), method="dense")[0]
    s2 = block_spectrum(d, wave.coeffs, wave.c, bloch_space(d, 3, 2), method="dense")[0]
    for s in s1:
        assert np.abs(s2 - s.conjugate()).min() < 1e-12
