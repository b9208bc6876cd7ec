"""The ring/path check script: ``--quick`` end to end and its class table."""

from __future__ import annotations

import pytest

from .scripts import load, run_quick


@pytest.mark.full(reason="runs a figure script")
def test_network_tube_check_quick(tmp_path):
    out = tmp_path / "check.png"
    data, _ = run_quick(
        "network_tube_check", out, "--runs", str(tmp_path / "runs"), "--workers", "1"
    )
    (ring,) = data["rings"]
    assert ring["runs"] == {"ring": 4, "tube": 4}
    assert sum(r["ring"][0] for r in ring["classes"]) == 4
    assert sum(r["tube"][0] for r in ring["classes"]) == 4
    assert ring["against_fig3"] is not None
    assert len(data["flows"]) == 2
    for f in data["flows"]:
        assert f["path"]["runs"] == 2 and f["tube"]["runs"] == 2
        assert all(v > 0 for v in f["path"]["values"] + f["tube"]["values"])
    run_quick("network_tube_check", out, "--plot-only")


def test_class_table_counts_and_agreement():
    mod = load("network_tube_check")
    ring = ["one-wave"] * 5 + ["two-antisymmetric"] * 45
    tube = ["one-wave"] * 30 + ["two-antisymmetric"] * 20
    rows = {r["class"]: r for r in mod.class_table(ring, tube)}
    assert rows["one-wave"]["difference"] == pytest.approx(-0.5)
    assert not rows["one-wave"]["agrees"]  # 10 % against 60 %: far outside
    assert rows["other"]["agrees"] and rows["other"]["difference"] == 0
    assert mod.homogeneity(ring, tube)["p"] < 1e-6
    assert mod.homogeneity(ring, ring)["p"] == pytest.approx(1.0)
