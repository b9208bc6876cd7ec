"""Shift-invert eigenvalues of the moving-frame problem against the dense ones.

The state is the one-wave solution at λ_lin on 32 points tiled six times
(a 6-wave state on 192 points, 254 unknowns): moderate, so that the dense
spectrum is the reference.
"""

from __future__ import annotations

import numpy as np
import pytest

from simulate.scenes.reading import load_scene
from simulate.travelling.bloch import bloch_space, block_spectrum, tile
from simulate.travelling.moving_frame import eigen, spectrum
from simulate.travelling.waves import newton, start_from_simulation

pytestmark = pytest.mark.full(reason="travelling-wave Bloch blocks")

SCENE = load_scene("fig3", ["tube.length=1.0", 'numerics.method="spectral"'])
LAM = SCENE.lambda_lin_m


@pytest.fixture(scope="module")
def wave():
    start = start_from_simulation(SCENE, LAM, 32, periods=20)
    return newton(start.disc, start.coeffs, start.c)


def test_shift_invert_equals_dense(wave):
    """Every shift-invert eigenvalue is a dense one, every dense one within the
    returned radius of a shift is found, the leading long-wave growth rate is the
    same (ARPACK converges to ~1e-12 relative here; 1e-9 /s on rates ~1)."""
    tw = tile(wave, 6)
    d = spectrum(tw.disc, tw.coeffs, tw.c, method="dense")
    shifts = [0.0, 0.3j]
    si = spectrum(tw.disc, tw.coeffs, tw.c, method="shift-invert", nev=30, sigma=shifts)
    assert si.method == "shift-invert" and 0 < si.radius < np.inf
    assert 30 <= si.eigenvalues.size < d.eigenvalues.size
    for s in si.eigenvalues:
        assert np.abs(d.eigenvalues - s).min() < 1e-9
    for s in d.eigenvalues:
        near = min(abs(s - sh) for sh in shifts) < 0.999 * si.radius
        near |= min(abs(s.conjugate() - sh) for sh in shifts) < 0.999 * si.radius
        if near:
            assert np.abs(si.eigenvalues - s).min() < 1e-9
    assert si.leading_long.real == pytest.approx(d.leading_long.real, abs=1e-9)
    assert abs(si.leading_long.imag) == pytest.approx(abs(d.leading_long.imag), abs=1e-9)
    i, j = (np.flatnonzero(x.long_wave)[0] for x in (si, d))
    assert si.long_wave[: i + 1].sum() == 1 and d.long_wave[: j + 1].sum() == 1


def test_shift_invert_on_a_complex_bloch_block(wave):
    d = wave.disc
    sp = bloch_space(d, 3, 1)
    s_d = block_spectrum(d, wave.coeffs, wave.c, sp, method="dense")[0]
    s_s, _, how, radius = block_spectrum(d, wave.coeffs, wave.c, sp, method="shift-invert", nev=12)
    assert how == "shift-invert" and s_s.size == 12
    for s in s_s:
        assert np.abs(s_d - s).min() < 1e-9
    assert np.sum(np.abs(s_d) < 0.999 * radius) <= 12


def test_eigen_rejects_an_unknown_method():
    with pytest.raises(ValueError, match="method"):
        eigen(np.eye(4), method="qr", nev=1)
