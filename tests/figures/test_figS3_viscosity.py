"""The Fig S3 script: ``--quick`` end to end, and the exponents it fits."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from .scripts import FIGURES, run_quick

pytestmark = pytest.mark.full(reason="runs a figure script (minutes of simulation)")


def test_figS3_quick(tmp_path):
    runs = ["--workers", "2", "--runs", str(tmp_path / "runs")]
    data, _ = run_quick("figS3_viscosity", tmp_path / "figS3.png", *runs)
    # the exact lambda_lin is not the paper's approximation mu^(-1/4) but close to it:
    # -0.247 over 0.4-5 mPa s (docs/travelling_waves.md)
    assert data["fits"]["lambda_lin"]["exponent"] == pytest.approx(-0.247, abs=0.002)
    # the continuation's table gives mu^-0.491 (docs/travelling_waves.md)
    assert data["fits"]["continuation"]["exponent"] == pytest.approx(-0.491, abs=0.002)
    assert [g["mu_Pa_s"] for g in data["growth"]] == [1.0e-3, 2.0e-3]
    lam = {round(g["mu_Pa_s"], 6): g["lambda_lin_m"] for g in data["growth"]}
    assert lam[0.001] > lam[0.002]  # a lower viscosity, a longer wave
    assert all(g["status"] == "ok" for g in data["growth"])
    # the fit itself, on a known power law
    sys.path.insert(0, str(FIGURES))
    import figS3_viscosity

    x = np.array([0.5, 1.0, 2.0, 4.0])
    fit = figS3_viscosity.power_fit(x, 3.0 * x**-0.5)
    assert fit["exponent"] == pytest.approx(-0.5, abs=1e-12) and fit["exponent_se"] < 1e-10
