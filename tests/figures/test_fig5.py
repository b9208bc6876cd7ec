"""The Fig 5 script: ``--quick`` runs end to end into a temporary directory and
writes the figure and its JSON; the settling rule against known answers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.timeouts import HUNG_S

from .scripts import load, run_quick

pytestmark = pytest.mark.full(reason="runs a figure script (minutes of simulation)")


def _load():
    return load("fig5_imposed_flow")


def _quick(tmp_path: Path, *extra: str) -> dict:
    runs = ["--runs", str(tmp_path / "runs")]
    return run_quick("fig5_imposed_flow", tmp_path / "fig5.png", *runs, *extra, timeout=HUNG_S)[0]


def test_fig5_quick(tmp_path):
    data = _quick(tmp_path, "--workers", "2")
    assert (tmp_path / "runs" / "index.json").is_file()
    assert data["wall_s"] > 0
    assert data["failed"] == []
    assert len(data["runs"]) == 4
    assert len(data["map"]) == 4
    seen = {(r["J_net_m3_per_s"], r["J_osc_m3_per_s"]) for r in data["runs"]}
    assert seen == {(0.0, 0.0), (0.0, 6e-13), (2e-13, 0.0), (2e-13, 6e-13)}
    for r in data["runs"]:
        assert r["wave_size_over_lambda_lin"] > 0
        assert r["settled_periods"] is None or 10 <= r["settled_periods"] <= 15.01
        assert len(r["window_sizes"]) == 6  # windows ending at 10, 11, ..., 15 periods
    for cell in data["map"]:
        assert cell["runs"] == 1
    # the imposed oscillating flow shows in the measured flux
    strong = [r for r in data["runs"] if r["J_osc_m3_per_s"] > 0]
    assert all(r["measured_osc_flow_m3_per_s"] > 1e-13 for r in strong)
    # --plot-only redraws from the index, keeping the measured wall time
    again = _quick(tmp_path, "--plot-only")
    assert again["wall_s"] == data["wall_s"]
    assert again["map"] == data["map"]


def test_settling_of_a_wave_that_lengthens():
    """A wave of length L/3 for 30 periods, then one of length L: the first ten-period
    window whose wave size is the final one ends between 30 and 41 periods."""
    fig5 = _load()
    T, N, L = 100.0, 64, 3.0
    t = np.arange(0, 50 * T + 1e-9, T / 10)
    z = np.linspace(0, L, N)
    short = np.cos(2 * np.pi * (3 * z[None] / L - t[:, None] / T))
    long = np.cos(2 * np.pi * (z[None] / L - t[:, None] / T))
    eps = 0.05 * np.where(t[:, None] < 30 * T, short, long)
    st = fig5.settling(eps, t, T, L, 1.0)
    assert abs(st["sizes"][0] - 1.0) < 0.1
    assert abs(st["sizes"][-1] - 3.0) < 0.3
    assert 30 < st["settled_periods"] <= 41
    # a pattern that never changes is stable from the first window
    st = fig5.settling(0.05 * long, t, T, L, 1.0)
    assert st["settled_periods"] == 10.0


def test_correlations_are_spearman_ranks():
    fig5 = _load()
    # the wave size rises with J_osc, falls with J_net (a monotone map of J_osc);
    # settling rises with the wave size
    pts = [
        {"J_osc_m3_per_s": jo, "J_net_m3_per_s": -jo**3, "wave_size_over_lambda_lin": 0.5 + jo,
         "settled_periods": 20 + 10 * jo}
        for jo in (0.0, 0.3, 1.0, 1.2, 2.0)
    ]  # fmt: skip
    c = fig5.correlations(pts)
    # perfectly ordered ranks: |rho| = 1 up to the round-off of scipy's ranking
    assert c["wave_size_vs_J_osc"]["rho"] == pytest.approx(1.0, abs=1e-12)
    assert c["wave_size_vs_J_net"]["rho"] == pytest.approx(-1.0, abs=1e-12)
    assert c["settling_vs_wave_size"]["rho"] == pytest.approx(1.0, abs=1e-12)
    assert c["settling_vs_wave_size"]["runs"] == 5
    bands = c["settling_median_by_wave_size"]
    assert bands["below_1.1"] == {"runs": 2, "median_periods": 21.5}  # sizes 0.5 and 0.8
    assert bands["1.1_to_1.6"]["runs"] == 1 and bands["from_1.6"]["runs"] == 2
