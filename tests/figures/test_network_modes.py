"""The modes-and-transport figure's plumbing: ``--quick`` runs, projects, writes and
redraws."""

from __future__ import annotations

import math

import pytest

from tests.figures.scripts import load, run_quick

pytestmark = pytest.mark.full(reason="runs a figure script's sweeps")


def test_network_modes_quick(tmp_path):
    out = tmp_path / "modes.png"
    data, paths = run_quick("network_modes", out, "--runs", str(tmp_path / "runs"),
                            "--workers", "1")  # fmt: skip
    assert data["failed"] == []
    assert [p["size"] for p in data["per_size"]] == [1.5, 2.5]
    assert len(data["networks"]) == 4
    for r in data["networks"]:
        # the shares of a complete basis: bands and beyond, and the named parts, sum to 1
        assert sum(r["band_shares"]) + r["beyond_share"] == pytest.approx(1.0, abs=1e-9)
        parts = r["large_scale_share"] + r["short_share"]
        assert parts + r["fastest_band_share"] <= 1 + 1e-9
        assert 0 <= r["quadrature"] <= 1 or math.isnan(r["quadrature"])
        assert r["tracer_D_eff_over_D"] is not None and r["tracer_D_eff_over_D"] > 0
        assert r["tracer_D_eff_run_over_D"] > 0 and r["taylor_over_D"] > 0
        assert 0 < r["tracer_spread"] < 1
        assert 0 < r["dominant_growth_over_fastest"] <= 1
    # the make-up over time: one network stored whole, its windows up to the run's end
    dyn = data["dynamics"]
    assert dyn["ends_periods"] == [10] and len(dyn["networks"]) == 1
    window = dyn["networks"][0]["windows"][0]
    assert 0 <= window["large_scale_share"] + window["fastest_band_share"] <= 1 + 1e-9
    # both figures, the transport one named after -o
    assert (tmp_path / "modes_transport.png").is_file()
    run_quick("network_modes", out, "--plot-only")


def test_the_transport_figure_is_named_after_the_modes_figure(tmp_path):
    script = load("network_modes")
    assert script.transport_path(tmp_path / "network_modes.png").name == "network_transport.png"
    assert (
        script.transport_path(tmp_path / "network_modes_equal_radii.png").name
        == "network_transport_equal_radii.png"
    )
