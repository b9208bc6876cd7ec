"""``[initial] state = "run.npz"``: a run continued from a saved run's last frame."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from simulate.runs.runner import run
from simulate.scenes.reading import SceneError, load_scene, scene_from_dict

BASE = ['numerics.method="fd"', "numerics.n=64", "initial.noise_modes=8", "numerics.rtol=1e-9"]


def test_a_continued_run_is_the_longer_run(tmp_path):
    # 4 periods, then 2 more from the saved end, against 6 in one go: the restart
    # changes only the step sequence, so they agree to the integration error
    # (rtol 1e-9, amplified by the instability: measured 2e-9 in ε, 1e-10 in c)
    first = run(load_scene("fig3", [*BASE, "run.periods=4"]))
    saved = first.save(tmp_path / "first.npz")
    more = run(load_scene("fig3", [*BASE, "run.periods=2", f'initial.state="{saved}"']))
    whole = run(load_scene("fig3", [*BASE, "run.periods=6"]))
    np.testing.assert_allclose(more.eps[0], first.eps[-1], rtol=0, atol=1e-15)
    scale = np.abs(whole.eps[-1]).max()
    assert np.abs(more.eps[-1] - whole.eps[-1]).max() < 1e-7 * scale
    assert np.abs(more.c[-1] - whole.c[-1]).max() < 1e-8


@pytest.mark.full(reason="runs on two grids")
def test_a_state_is_resampled_to_another_grid(tmp_path):
    method = 'numerics.method="spectral"'
    spectral = [method, "numerics.n=64", "initial.noise_modes=8", "run.periods=1"]
    first = run(load_scene("fig3", spectral))
    saved = first.save(tmp_path / "s.npz")
    finer = load_scene(
        "fig3", [method, "numerics.n=128", "run.periods=0.1", f'initial.state="{saved}"']
    )
    start = run(finer).eps[0]
    # the Fourier interpolant holds the coarse nodes (every other fine node)
    np.testing.assert_allclose(start[::2], first.eps[-1], atol=1e-12)


def test_state_round_trips_through_to_dict(tmp_path):
    first = run(load_scene("fig3", [*BASE, "run.periods=0.5"]))
    saved = str(first.save(tmp_path / "a.npz"))
    scene = load_scene("fig3", [*BASE, f'initial.state="{saved}"'])
    assert scene.initial.kind == "state" and scene.initial.state == saved
    assert scene_from_dict(scene.to_dict(), scene.source) == scene


@pytest.mark.parametrize(
    "value, words",
    [('"nowhere.npz"', "no such file"), ("3", "must be the path")],
)
def test_bad_state_is_a_scene_error(value, words):
    with pytest.raises(SceneError, match=words):
        load_scene("fig3", [f"initial.state={value}"])


def test_state_with_noise_is_refused(tmp_path):
    first = run(load_scene("fig3", [*BASE, "run.periods=0.5"]))
    saved = first.save(tmp_path / "a.npz")
    path = tmp_path / "both.toml"
    path.write_text(f'[initial]\nstate = "{saved}"\nnoise = 0.01\n')
    with pytest.raises(SceneError, match="state and noise are both given"):
        load_scene(path)


@pytest.mark.full(reason="a run of its own shape")
def test_another_tube_is_one_line_and_exit_2(tmp_path):
    first = run(load_scene("fig3", [*BASE, "run.periods=0.5"]))
    saved = first.save(tmp_path / "a.npz")
    for extra, words in (
        ("tube.length=3", "long, this scene's"),
        ('tube.boundary="sealed"', "from a periodic tube"),
    ):
        command = [sys.executable, "-m", "simulate.commands.main", "run", "fig3", "--quiet"]
        command += ["--set", BASE[0], "--set", f'initial.state="{saved}"', "--set", extra]
        p = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path)
        assert p.returncode == 2, p.stderr
        assert words in p.stderr and "Traceback" not in p.stderr
        assert len(p.stderr.strip().splitlines()) == 1


def test_a_continued_run_opens_after_its_start_is_gone(tmp_path):
    # its recorded scene names a state file that was moved: the record still loads,
    # with its linear scales (the picture's window of ten periods), and a new run
    # from the record is still refused at load
    import simulate
    from simulate.plots.run import read_run, run_view

    first = simulate.run("fig3", [*BASE, "run.periods=0.5"])
    start = first.save(tmp_path / "a.npz")
    then = simulate.run("fig3", [*BASE, "run.periods=0.5", f'initial.state="{start}"'])
    saved = then.save(tmp_path / "b.npz")
    start.unlink()
    back = simulate.load_result(saved)
    assert back.scene.initial.state == str(start) and back.scene.period_s == then.scene.period_s
    assert run_view(read_run(saved)).period_s == then.scene.period_s
    with pytest.raises(SceneError, match="no such file"):
        load_scene("fig3", [f'initial.state="{start}"'])
