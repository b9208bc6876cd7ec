"""The bags-as-pumps script: ``--quick`` runs every end kind end to end, resumes, and
its scenes are the ends they name."""

from __future__ import annotations

import pytest

from simulate.scenes.reading import load_scene
from tests.timeouts import HUNG_S

from .scripts import load, run_quick

pytestmark = pytest.mark.full(reason="runs a figure script (minutes of simulation)")


def test_quick_runs_every_end_and_resumes(tmp_path):
    runs = ["--runs", str(tmp_path / "runs"), "--workers", "0"]
    data = run_quick("network_bags", tmp_path / "bags.png", *runs, timeout=HUNG_S)[0]
    script = load("network_bags")
    assert [r["end"] for r in data["rows"]] == list(script.ENDS)
    for r in data["rows"]:
        assert r["runs"] == 2 and len(r["wave_sizes"]) == 2
        assert all(size > 0 for size in r["wave_sizes"])
        low, high = r["long_interval"]
        assert 0 <= low <= r["long_share"] <= high <= 1
    again = run_quick("network_bags", tmp_path / "bags.png", *runs, timeout=HUNG_S)[0]
    assert [r["wave_sizes"] for r in again["rows"]] == [r["wave_sizes"] for r in data["rows"]]


def test_each_scene_has_the_end_it_names(tmp_path):
    script = load("network_bags")
    kinds = {"sealed": "sealed", "flow": "flow", "passive bag": "bag", "active bag": "bag",
             "active fluid bag": "bag"}  # fmt: skip
    for end, kind in kinds.items():
        path = tmp_path / f"{end.replace(' ', '_')}.toml"
        path.write_text(script.scene_text(end, 2.0, 3e-13))
        net = load_scene(path).network
        ends = dict(zip(net.nodes, net.ends, strict=True))
        assert ends == {"front": kind, "back": "sealed"}, end
        if end.startswith("active"):
            bag = net.bags[net.nodes.index("front")]
            assert bag.active and bag.volume_m3 == 3e-13 and bag.stiffness_Pa == 5.0
            assert bag.viscosity_Pa_s == (240.0 if "fluid" in end else 2400.0)
