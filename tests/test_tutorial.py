"""``docs/tutorial.py`` runs as a script: ``--quick`` draws its pictures and prints the
linear theory's numbers; the full tutorial runs its ensemble on the pool's workers.

The tutorial is a script in ``# %%`` cells (jupytext's percent format); here
it runs as a script, as CI would run a notebook, in its quick form (about 20 s
alone on the 2-core machine).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import pytest

import simulate
import stability
from tests.timeouts import HUNG_S

# one worker runs this module: its module fixture (the whole script) then runs once
pytestmark = [
    pytest.mark.full(reason="runs the tutorial as a script and a notebook, with workers (minutes)"),
    pytest.mark.xdist_group("tutorial"),
]

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial.py"
PICTURES = ("dispersion.png", "run.png", "ensemble.png", "branch.png")


@pytest.fixture(scope="module")
def tutorial(tmp_path_factory):
    out = tmp_path_factory.mktemp("tutorial")
    proc = subprocess.run(
        [sys.executable, str(TUTORIAL), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=HUNG_S,
        cwd=out,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, proc.stdout


def printed(stdout: str, key: str) -> str:
    found = re.findall(rf"^{re.escape(key)} = (.+)$", stdout, flags=re.MULTILINE)
    assert len(found) == 1, (key, found)
    return found[0]


def test_the_tutorial_draws_its_pictures(tutorial):
    out, _ = tutorial
    for name in PICTURES:
        pixels = matplotlib.image.imread(out / name)[..., :3]
        assert pixels.std() > 0.05, f"{name} is blank"


def test_the_printed_numbers_are_those_of_stability_analyse(tutorial):
    _, stdout = tutorial
    params = json.loads(printed(stdout, "parameters"))
    assert params, "the tutorial analyses parameters of its own"
    linear = stability.analyse(**params)
    for key in ("lambda_lin_m", "period_s", "growth_rate_per_s", "alpha", "beta"):
        assert float(printed(stdout, key)) == getattr(linear, key), key  # repr: every digit
    assert f"unstable = {linear.unstable}, oscillatory = {linear.oscillatory}" in stdout
    # the dispersion grid's maximum is the fastest growth, up to the grid's spacing
    # (2 % in k at a flat maximum: far below 1e-3 relative)
    top = float(printed(stdout, "max Re s+ on the grid"))
    assert linear.growth_rate_per_s * (1 - 1e-3) <= top <= linear.growth_rate_per_s * (1 + 1e-12)


def test_the_runs_use_the_tutorials_parameters(tutorial):
    out, stdout = tutorial
    params = json.loads(printed(stdout, "parameters"))
    run = simulate.load_result(out / "run.npz")
    for name, value in params.items():
        assert getattr(run.scene.parameters, name) == value, name
    assert run.scene.lambda_lin_m == stability.analyse(**params).lambda_lin_m
    assert float(printed(stdout, "run wave_size_m")) == run.summary["wave_size_m"]
    runs = simulate.load_runs(out / "ensemble")
    assert len(runs) == 4 and all(e["status"] == "ok" for e in runs.entries)
    for name, value in params.items():
        assert runs.index["scene"]["parameters"][name] == value, name
    for name, (share, _, _) in runs.shares().items():
        assert f"{name:>18}: {share:5.0%}" in stdout


def test_the_variant_cell_derives_the_variants_own_period(tutorial):
    # The Hill variant (f(1) = 1, f'(1) = 0.78): λ_lin is the paper's, the period
    # is not; both printed as stability.analyse derives them for the scene.
    _, stdout = tutorial
    hill = stability.analyse(scene=simulate.load_scene("hill").source)
    paper = stability.analyse()
    assert f"period: paper {paper.period_s:.2f} s, variant {hill.period_s:.2f} s" in stdout
    assert hill.period_s > 1.1 * paper.period_s
    run_period = float(re.search(r"variant run: pattern \S+, period (\S+) s", stdout).group(1))
    # 12 quick periods on 64 points from noise: the run's period within 5 % of the
    # variant's linear one (measured 1.5 %), and far from the paper's (14 % off).
    assert abs(run_period / hill.period_s - 1) < 0.05


def test_the_full_tutorial_runs_as_a_script_with_workers(tmp_path):
    # Not --quick: the ensemble cell runs on the pool's workers (all cores), which
    # must not run the script again (it has no `if __name__ == "__main__":`).
    # About 2 CPU-minutes (5 min wall on two cores at load 9).
    proc = subprocess.run(
        [sys.executable, str(TUTORIAL), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=HUNG_S,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.count("pictures go to") == 1, "the script ran more than once"
    runs = simulate.load_runs(tmp_path / "ensemble")
    assert len(runs) == 16 and all(e["status"] == "ok" for e in runs.entries)
    assert all((tmp_path / name).is_file() for name in PICTURES)
