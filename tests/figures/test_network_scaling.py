"""The network scaling script: ``--quick`` end to end, and its median interval."""

from __future__ import annotations

import numpy as np
import pytest

from .scripts import load, run_quick


@pytest.mark.full(reason="runs a figure script")
def test_network_scaling_quick(tmp_path):
    out = tmp_path / "scaling.png"
    data, _ = run_quick("network_scaling", out, "--runs", str(tmp_path / "runs"), "--workers", "1")
    assert data["failed"] == []
    assert [p["size"] for p in data["per_size"]] == [1.5, 2.5]
    assert len(data["networks"]) == 4
    for r in data["networks"]:
        # the pattern is read on the network: no longer than twice its diameter
        assert 0 < r["wave_size_over_lambda_lin"] <= 2 * r["diameter_over_lambda_lin"] + 1e-9
        assert r["total_length_over_lambda_lin"] >= r["diameter_over_lambda_lin"]
        assert r["cycles"] == r["edges"] - r["nodes"] + 1
    big, small = data["per_size"][1], data["per_size"][0]
    assert big["diameter_median"] > small["diameter_median"]
    assert data["tube"]["periodic"] and data["tube"]["sealed"]  # Fig 2's curve beside it
    # --plot-only redraws from the JSON
    run_quick("network_scaling", out, "--plot-only")


def test_median_interval_covers_the_median_95_percent_of_the_time():
    mod = load("network_scaling")
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(2000):
        lo, hi = mod.median_interval(rng.exponential(1.0, 20))
        hits += lo <= np.log(2) <= hi
    assert 0.94 <= hits / 2000 <= 0.98  # 95.9 % by construction for n = 20
    assert mod.median_interval([3.0, 1.0, 2.0]) == [1.0, 3.0]  # small n: the range
