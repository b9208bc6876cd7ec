"""Growing tubes: the length grows linearly, the grid doubles with it, and the
fields survive the refinement."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.runs.runner import run
from simulate.scenes.initial import resample
from simulate.scenes.reading import load_scene


def test_growing_tube_refines_and_stays_bounded():
    sc = load_scene(
        "fig4_growth",
        [
            "tube.length=0.5",
            "growth.final_length=1.2",
            "growth.duration_periods=10",
            "run.periods=12",
        ],
    )
    r = run(sc)
    g = sc.growth
    expected = np.minimum(sc.tube.length_m + g.rate_m_per_s * r.t, g.final_length_m)
    np.testing.assert_allclose(r.L, expected, rtol=1e-12)
    # 0.5 -> 1.2 lambda_lin doubles once: 32 -> 64 points
    assert r.eps.shape[1] == 2 * sc.numerics.n
    assert r.status == "ok" and np.all(np.isfinite(r.eps))
    assert np.abs(r.eps).max() < 0.2


@pytest.mark.parametrize("spectral", [True, False])
def test_refinement_interpolation_keeps_the_field(spectral):
    n = 32
    xi = np.arange(n) / n
    f = 1 + 0.1 * np.cos(2 * np.pi * xi) + 0.05 * np.sin(6 * np.pi * xi)
    fine = resample(f[None], 2 * n, spectral=spectral, periodic=True)[0]
    xi2 = np.arange(2 * n) / (2 * n)
    exact = 1 + 0.1 * np.cos(2 * np.pi * xi2) + 0.05 * np.sin(6 * np.pi * xi2)
    # spectral: exact for a band-limited field; linear: the midpoint error bound
    # max|f''| dxi^2 / 8 with max|f''| <= 0.1 (2 pi)^2 + 0.05 (6 pi)^2
    f2 = 0.1 * (2 * np.pi) ** 2 + 0.05 * (6 * np.pi) ** 2
    tol = 1e-13 if spectral else f2 / (8 * n**2)
    assert np.abs(fine - exact).max() < tol
