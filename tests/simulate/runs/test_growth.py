"""Growing tubes: the length grows linearly, the grid doubles with it, and the
fields survive the refinement."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.runs.runner import run
from simulate.scenes.initial import resample
from simulate.scenes.reading import load_scene


@pytest.mark.full(
    reason="a growing run through two refinements (the fast tier has the growing mode)"
)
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


def test_a_mode_on_a_growing_tube_follows_the_dispersion_relation_of_its_length():
    """A small travelling mode on a tube growing from 1 to 1.08 lambda_lin in four
    periods: its complex Fourier amplitude a(t) is a(0) exp(int_0^t s(2 pi / L(t')) dt'),
    the dispersion relation at the wavenumber of the length at each moment (adiabatic:
    the length changes by 2 % a period, L'/L = 0.04 Re s).  Measured 2026-12-22:
    2.9e-4 of the integral's real part, 2.3e-6 of its imaginary part; the tolerances
    leave about seven and forty times that, far below a 4 % stretching correction."""
    from stability.parameters import Parameters
    from stability.spectrum import analyse, eigenvalues

    P = Parameters()
    T = analyse(P).period_s
    sc = load_scene(
        "fig4_growth",
        ["tube.length=1.0", "growth.final_length=1.3", "growth.duration_periods=15"]
        + ["run.periods=4", "initial.amplitude=1e-6", "numerics.n=32", "numerics.rtol=1e-8"]
        + [f"run.save_every_s={T / 20}"],
    )
    r = run(sc)
    a = np.fft.rfft(r.eps, axis=1)[:, 1]
    measured = np.log(np.abs(a[-1] / a[0])) + 1j * np.unwrap(np.angle(a))[-1] - 1j * np.angle(a[0])
    s = eigenvalues(P, 2 * np.pi / r.L)
    branch = s[np.argmin([abs(np.sign(b[0].imag) - np.sign(measured.imag)) for b in s])]
    theory = np.sum(0.5 * (branch[1:] + branch[:-1]) * np.diff(r.t))  # trapezoid: 80 steps
    assert abs(measured.real - theory.real) < 2e-3 * abs(theory.real), (measured, theory)
    assert abs(measured.imag - theory.imag) < 1e-4 * abs(theory.imag), (measured, theory)
