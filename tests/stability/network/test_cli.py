"""``stability network SCENE``: its report as a function, its scene reading, and bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from types import SimpleNamespace

import pytest

from stability.cli import main
from stability.model import Model
from stability.network import cli as network_cli
from stability.parameters import Parameters
from tests.timeouts import HUNG_S

from .conftest import make

# the star of the tests below, a thin and a thick arm, its first leaf a flow end
SCENE = """
[[network.edges]]
from = "c"
to = "x"
length = 0.9
[[network.edges]]
from = "c"
to = "y"
length = 1.37
radius = 70e-6
[[network.edges]]
from = "c"
to = "z"
length = 0.61
radius = 130e-6
[network.nodes.x]
end = "flow"
[flow]
J_osc = 1e-13
"""


@pytest.fixture(scope="module")
def star_flow():
    return make([("c", "x", 0.9), ("c", "y", 1.37, 70e-6), ("c", "z", 0.61, 130e-6)], {"x": "flow"})


def test_the_report_lists_the_modes_fastest_first_with_their_edges(star_flow):
    payload, lines = network_cli.report(star_flow, Parameters(), Model(), count=4)
    modes = payload["modes"]
    assert len(modes) == 4
    assert [m["growth"] for m in modes] == sorted((m["growth"] for m in modes), reverse=True)
    for m in modes:
        assert set(m) == {"growth", "omega", "period_s", "edges", "residual"}
        assert m["omega"] > 0 and m["period_s"] == pytest.approx(6.283185307179586 / m["omega"])
        shares = [e["share"] for e in m["edges"]]
        assert shares == sorted(shares, reverse=True) and 0.5 < sum(shares) <= 1 + 1e-12
        assert {e["name"] for e in m["edges"]} <= {"c-x", "c-y", "c-z"}
    bands = payload["short_wave_band"]
    assert [b["radius_m"] for b in bands] == [70e-6, 100e-6, 130e-6]
    # a thicker tube's band reaches longer waves (the band edge moves as about 1/a)
    edges = [b["lambda_below_m"] for b in bands]
    assert edges == sorted(edges)
    assert payload["flow_ends"] == {"nodes": ["x"], "treated_as": "sealed"}
    text = "\n".join(lines)
    assert "Flow ends (x) are treated as sealed" in text and "c-z" in text
    json.dumps(payload)  # plain data


def test_the_command_reads_the_scene_and_prints_json(monkeypatch, capsys, star_flow):
    """The scene reading, with a stand-in for simulate's loader."""
    import simulate.scenes.reading as reading

    seen = []

    def fake_load(path):
        seen.append(path)
        return SimpleNamespace(network=star_flow, parameters=Parameters(), model=Model())

    monkeypatch.setattr(reading, "load_scene", fake_load)
    assert main(["network", "net.toml", "--json", "--count", "2"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert seen == ["net.toml"] and len(payload["modes"]) == 2
    direct, _ = network_cli.report(star_flow, Parameters(), Model(), count=2)
    assert payload["modes"] == direct["modes"]


def test_a_tube_scene_is_refused(monkeypatch, capsys):
    import simulate.scenes.reading as reading

    monkeypatch.setattr(
        reading, "load_scene", lambda path: SimpleNamespace(network=None, parameters=None)
    )
    assert main(["network", "tube.toml"]) == 2
    err = capsys.readouterr().err
    assert (
        err.strip()
        == "stability: error: tube.toml: not a network scene (it has no [network] section)"
    )


def _run(*args, cwd):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, "-m", "stability.cli", "network", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=HUNG_S,
    )


@pytest.mark.full(reason="a subprocess")
def test_a_network_scene_through_the_command_line(tmp_path):
    (tmp_path / "star.toml").write_text(SCENE)
    proc = _run("star.toml", "--json", "--count", "3", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    modes = json.loads(proc.stdout)["modes"]
    assert len(modes) == 3 and modes[0]["growth"] >= modes[-1]["growth"]
    assert modes[0]["edges"][0]["name"] == "c-z"  # the thickest edge grows fastest


@pytest.mark.parametrize(
    ("args", "scene", "message"),
    [
        (("missing.toml",), None, "no scene file or shipped scene named 'missing.toml'"),
        (("bad.toml",), SCENE.replace("length = 0.9", "length = -0.9"), "length must be > 0"),
        (("star.toml", "--count", "0"), SCENE, "--count must be at least 1, got 0"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, scene, message):
    if scene is not None:
        (tmp_path / args[0]).write_text(scene)
    proc = _run(*args, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and lines[0].startswith("stability: error:")
