"""Travelling waves: Newton, the neutral modes, the branch end, the CLI.

The tendency and its autodiff derivatives are ``test_autodiff.py``.

The wave of most tests is the one-wave solution at L = λ_lin on 64 points,
found by Newton from a 20-period run of the scene's solver.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from simulate.runs.runner import build_solver
from simulate.scenes.reading import load_scene
from simulate.travelling.continuation import (
    Options,
    continue_branch,
    discretisation,
    linear_neutral_length,
)
from simulate.travelling.moving_frame import linear_travelling_mode, moving_frame_jacobian
from simulate.travelling.waves import Wave, newton, shift, stability, start_from_simulation

ROOT = Path(__file__).resolve().parents[3]
SCENE = load_scene("fig3", ["tube.length=1.0", 'numerics.method="spectral"'])
LAM = SCENE.lambda_lin_m
ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1")


@pytest.fixture(scope="module")
def start() -> Wave:
    return start_from_simulation(SCENE, LAM, 64, periods=20)


@pytest.fixture(scope="module")
def wave(start) -> Wave:
    return newton(start.disc, start.coeffs, start.c)


def test_newton_converges_quadratically(start, wave):
    # from the run's end state: three iterations
    assert len(wave.history) <= 4 and wave.history[0] > 1e-4 and wave.history[-1] < 1e-12
    # from a poor guess (every mode 50 % too strong, speed 50 % too high)
    a = start.coeffs.copy()
    a[:, 1:] *= 1.5
    e = np.array(newton(start.disc, a, 1.5 * start.c).history)
    assert e[0] > 0.1 and e[-1] < 1e-11
    assert np.all(e[1:] < 10 * e[:-1] ** 2), e  # e_{k+1} <= C e_k^2 at every step
    p = np.log(e[-1] / e[-2]) / np.log(e[-2] / e[-3])  # order from the last three
    assert p > 1.8, e


def test_newton_solution_is_a_wave_of_the_set_volume(wave):
    assert abs(wave.mu) < 1e-12 * abs(wave.c / wave.L)  # the volume multiplier vanishes
    assert wave.Y[0].mean() == pytest.approx(1.0, abs=1e-14)  # the uniform state's volume
    assert wave.residual() < 1e-11
    assert 0.04 < wave.amplitude < 0.08 and wave.c > 0
    np.testing.assert_allclose(wave.period_s, SCENE.period_s, rtol=0.05)


def test_newton_solution_is_a_travelling_wave(wave):
    """The solver started from the wave keeps its shape and moves at c."""
    _, solver = build_solver(SCENE, wave.disc.n)
    T = 0.5 * wave.period_s
    res = solver.with_grid(rtol=1e-13).integrate(
        wave.Y[None], np.array([0.0, T]), L=LAM, rtol=1e-11, atol=1e-13
    )
    end = res.y[0, -1]
    moved = Wave(wave.disc, shift(wave, wave.c * T), wave.c).Y
    err = np.abs(end - moved).max() / np.abs(wave.Y - wave.Y.mean(axis=1, keepdims=True)).max()
    assert err < 1e-7
    assert np.abs(end - wave.Y).max() > 1e3 * np.abs(end - moved).max()  # it did move


def test_neutral_modes_have_eigenvalue_zero_and_are_removed(wave):
    d = wave.disc
    Jm = moving_frame_jacobian(d, wave.coeffs, wave.c)
    # translation: (J + cD) dY/dz = 0; volume: the mean-A row vanishes
    u = (d.coefficient_derivative() @ wave.coeffs.T).T.ravel()
    rate = np.abs(np.linalg.eigvals(Jm)).max()
    assert np.linalg.norm(Jm @ u) < 1e-12 * rate * np.linalg.norm(u)
    assert np.abs(Jm[0]).max() < 1e-14 * rate
    full = np.linalg.eigvals(Jm)
    near = np.sort(np.abs(full))[:2]
    assert near.max() < 1e-6 * 1e-3  # two eigenvalues at zero (a Jordan pair: ~sqrt(round-off))
    st = stability(wave)
    assert st.translation_residual < 1e-13 and st.volume_row < 1e-15
    assert st.eigenvalues.size == full.size - 2
    assert np.abs(st.eigenvalues).min() > 1e-4  # nothing near zero is left
    rest = full[np.argsort(np.abs(full))[2:]]
    for s in st.eigenvalues[:40]:  # the removal changes no other eigenvalue
        assert np.abs(rest - s).min() < 1e-9
    assert st.leading.real < 0  # one wave in a tube of lambda_lin is stable


@pytest.mark.full(reason="a continuation to the branch's end")
def test_branch_end_is_the_linear_neutral_point_of_mode_1():
    """Followed to where it joins the uniform state, the branch ends where mode 1
    turns neutral.  The semi-discrete model linearised at the uniform state is
    the exact dispersion relation for every kept mode (spectral derivatives are
    exact and the cut-off keeps mode 1), so the only error is that of the
    extrapolation L(α) = L_end + b α² + O(α⁴) from α ≤ 2e-3 (~1e-10 relative);
    1e-8 leaves room for the Brent tolerance of the neutral point."""
    L_neutral = linear_neutral_length(SCENE)
    n = 256
    disc = discretisation(SCENE, L_neutral, n)
    mode, s = linear_travelling_mode(disc, 1)
    c = -s.imag * L_neutral / (2 * math.pi)
    alpha = 0.01
    guess = disc.basis.T @ (1.0 + alpha * mode).T
    near = newton(disc, guess.T, c, amplitude=alpha)
    branch = continue_branch(SCENE, near, 10 * LAM, Options(points_per_lambda=29))
    assert branch.end_L is not None and not branch.folds
    assert branch.end_L / L_neutral - 1 == pytest.approx(0, abs=1e-8)
    assert L_neutral / LAM == pytest.approx(8.8344, abs=1e-4)


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "simulate.commands.main", "travelling-wave", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=ENV,
    )


@pytest.mark.full(reason="the command through subprocesses")
@pytest.mark.parametrize(
    "args,word",
    [(["--lengths", "3:1"], "lengths"), (["fig2_closed"], "periodic"), (["nope"], "nope")],
)
def test_cli_bad_input_is_one_line_and_exit_2(args, word):
    r = run_cli(*args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and word in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.full(reason="the command through a subprocess")
def test_cli_json_has_the_keys(tmp_path):
    r = run_cli("--lengths", "1:1.4", "--quick", "--json", "--quiet", "--start-periods", "15")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("L_lim_over_lambda_lin", "branch_end_over_lambda_lin", "critical", "branch"):
        assert key in out
    point = out["branch"][0]
    for key in (
        "length_over_lambda_lin",
        "speed_m_per_s",
        "amplitude",
        "net_flow_m3_per_s",
        "leading_growth_rate_per_s",
    ):
        assert key in point
    assert point["length_over_lambda_lin"] == pytest.approx(1.0)
    assert out["branch"][-1]["length_over_lambda_lin"] == pytest.approx(1.4)


@pytest.mark.full(reason="runs a figure script")
def test_figure_quick(tmp_path):
    out = tmp_path / "tw.png"
    r = subprocess.run(
        [sys.executable, str(ROOT / "figures" / "travelling_waves.py"), "--quick", "-o", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=ENV,
    )
    assert r.returncode == 0, r.stderr
    assert out.exists() and out.with_suffix(".json").exists()
    data = json.loads(out.with_suffix(".json").read_text())
    assert [b["waves"] for b in data["waves"]] == [1, 2]
    # Fig 4's growing tubes over the bands, when its JSON exists (here a stand-in)
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "tw_fig", ROOT / "figures" / "travelling_waves.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    fig4 = {
        "runs": [
            {"boundary": "periodic", "final_length_over_lambda_lin": 8.0,
             "wave_size_over_lambda_lin": 1.1, "n_waves": 7},
            {"boundary": "closed", "final_length_over_lambda_lin": 8.0,
             "wave_size_over_lambda_lin": None, "n_waves": None},
        ],
        "L_lim_vs_rate": [
            {"growth_rate_lambda_per_period": 0.01, "L_split_over_lambda_lin": 6.5},
            {"growth_rate_lambda_per_period": 0.1, "L_split_over_lambda_lin": None},
        ],
    }  # fmt: skip
    paths = mod.plot(data, tmp_path / "overlay.png", fig4)
    assert all(p.exists() for p in paths)
    assert mod.read_fig4(tmp_path / "absent.json") is None
