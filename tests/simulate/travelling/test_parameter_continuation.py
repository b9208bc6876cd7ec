"""The one-wave branch continued in eps_sigma at a fixed length (issue 14 §2): its
end against the tube's linear onsets, its character, the solver's own wave, the CLI.

The branch of most tests is that of L = λ_lin (of the paper's point) on 32 points
from eps_sigma = 2 (α = 1.39) towards 2.6 (α = 0.79), found from a 20-period run.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from simulate.runs.runner import build_solver
from simulate.scenes.reading import load_scene
from simulate.travelling.branch_report import (
    character,
    linear_onsets,
    mode_growth,
    parameter_report,
)
from simulate.travelling.continuation import discretisation
from simulate.travelling.parameter_continuation import continue_in_parameter, scene_at
from simulate.travelling.waves import newton, start_from_simulation

pytestmark = pytest.mark.full(
    reason="continues the travelling-wave branch over parameters (minutes)"
)

SPECTRAL = ['numerics.method="spectral"']
LAM = load_scene("fig3").lambda_lin_m
SCENE = load_scene("fig3", [*SPECTRAL, f"tube.length_m={LAM!r}"])
N = 32
ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1")


@pytest.fixture(scope="module")
def branch():
    start = start_from_simulation(SCENE, LAM, N, periods=20)
    return continue_in_parameter(SCENE, start, "eps_sigma", 2.6)


@pytest.fixture(scope="module")
def report(branch):
    return parameter_report(branch, SCENE, 2.6)


def test_the_branch_ends_where_mode_1_turns_neutral(branch, report):
    assert not branch.reached and branch.end_value is not None
    (neutral,) = report["linear_neutral_mode_1"]
    # the fit in a^2 of the last four amplitude levels: its own error estimate is ~1e-11
    # (measured), the discrete wave's Hopf point is the linear one to round-off
    assert abs(branch.end_value - neutral) < 1e-8
    assert branch.end_error < 1e-8
    # at L = lambda_lin mode 1 is the tube's critical mode: its neutral point is the onset
    assert report["linear_onset_tube"] == [neutral]
    # alpha = 1.0010 there: lambda_lin moves with alpha, so the discrete mode sits off k_c
    assert report["branch_end_alpha"] == pytest.approx(1.00097, abs=1e-5)
    assert report["paper_alpha_1"][0] > neutral


def test_the_onset_is_supercritical(branch, report):
    assert report["character"] == "supercritical" and report["folds"] == []
    assert not report["exists_where_uniform_is_stable"]
    # along the branch eps_sigma only grows and the amplitude only falls, to zero
    values = np.array(branch.values)
    amps = np.array([p.wave.amplitude for p in branch.points])
    assert np.all(np.diff(values) > 0) and np.all(np.diff(amps) < 0)
    assert amps[-1] < 0.01 * amps[0]
    # amplitude^2 is linear in the distance to the end (a Hopf point): slope the same
    # within 2 % on the last points of the parameter stage and of the amplitude stage
    d = branch.end_value - values
    last = [i for i, p in enumerate(branch.points) if p.stage == "parameter"][-1]
    k1, k2 = amps[last] ** 2 / d[last], amps[-1] ** 2 / d[-1]
    assert k2 == pytest.approx(k1, rel=0.02)


def test_character_reads_the_side_of_the_hopf_point():
    # mode 1's growth falls as eps_sigma grows; a branch bending back (b > 0) into
    # the values where it decays is subcritical
    end = 2.381854914830265
    fake = SimpleNamespace(name="eps_sigma", L=LAM, end_value=end, end_curvature=-30.0)
    assert character(fake, SCENE) == "supercritical"
    fake.end_curvature = 30.0
    assert character(fake, SCENE) == "subcritical"
    fake.end_value = None
    assert character(fake, SCENE) is None
    s = [mode_growth(scene_at(SCENE, "eps_sigma", v), LAM, [1])[0] for v in (2.37, 2.39)]
    assert s[0] > 0 > s[1]


def test_a_tube_of_two_wavelengths_has_its_onset_at_mode_2():
    # mode 2 of 2 L is mode 1 of L: the same wavenumber, the same neutral value
    one = linear_onsets(SCENE, "eps_sigma", LAM, 2.0, 2.6)
    two = linear_onsets(SCENE, "eps_sigma", 2 * LAM, 2.0, 2.6)
    assert two["modes"][2] == pytest.approx(one["modes"][1], abs=1e-12)
    assert two["tube"] == pytest.approx(two["modes"][2], abs=1e-12)
    # so the one-wave branch of 2 lambda_lin (mode 1) ends at alpha = 1.0104, before the
    # tube's onset: between them the uniform state is unstable to mode 2 only
    assert two["modes"][1][0] < two["tube"][0]
    assert two["paper_alpha_1"] == one["paper_alpha_1"]


def test_a_point_of_the_branch_is_the_solvers_wave_at_that_value(branch):
    i = next(i for i, v in enumerate(branch.values) if v > 2.3)
    value, point = branch.values[i], branch.points[i]
    scene = scene_at(SCENE, "eps_sigma", value)
    # Newton from the continued wave on a fresh discretisation of the rebuilt scene: nothing moves
    disc = discretisation(scene, LAM, N)
    again = newton(disc, point.wave.coeffs, point.wave.c)
    assert again.c == pytest.approx(point.wave.c, rel=1e-9)
    assert np.abs(again.coeffs - point.wave.coeffs).max() < 1e-9
    # and the scene's solver carries it unchanged: after five periods the amplitude is
    # the same within the run's tolerance (rtol 1e-7 of the deviation)
    _, solver = build_solver(scene, N, method="spectral")
    T = point.wave.period_s
    res = solver.integrate(point.wave.Y[None], np.array([0.0, 5 * T]), L=LAM, rtol=1e-7)
    eps = np.sqrt(res.y[0, -1, 0]) - 1
    assert (eps.max() - eps.min()) / 2 == pytest.approx(point.wave.amplitude, rel=1e-4)


def test_reaching_the_target_before_the_end():
    start = start_from_simulation(SCENE, LAM, N, periods=20)
    b = continue_in_parameter(SCENE, start, "eps_sigma", 2.2)
    assert b.reached and b.end_value is None and b.values[-1] == pytest.approx(2.2, abs=1e-12)
    assert "reaches eps_sigma = 2.2" in b.note


def simulate(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "simulate.commands.main", "travelling-wave", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=ENV,
    )


@pytest.mark.parametrize(
    "args, why",
    [
        (["--vary", "eps_sigma=2:2.6"], "expected parameters.NAME=A:B"),
        (["--vary", "parameters.nope=2:2.6"], "expected parameters.NAME=A:B"),
        (["--vary", "parameters.eps_sigma=2:2"], "finite A != B"),
        (["--vary", "parameters.eps_sigma=2:x"], "two numbers"),
        (["--vary", "parameters.eps_sigma=2:2.6", "--lengths", "1:2"], "not --lengths"),
        (["--vary", "parameters.eps_sigma=2:2.6", "--length", "-1"], "--length must be"),
        (["--vary", "parameters.eps_sigma=-1:2"], "eps_sigma"),
        (["--vary", "parameters.eps_sigma=2.6:2"], "no oscillatory mode grows"),
        (["--length", "2"], "--length goes with --vary"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, args, why):
    r = simulate(*args, cwd=tmp_path)
    assert r.returncode == 2 and why in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_cli_vary_writes_the_report(tmp_path):
    out = tmp_path / "branch.json"
    args = ["--vary", "parameters.eps_sigma=2:2.6", "--length", "1", "--quick", "--quiet"]
    r = simulate(*args, "-o", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert data["parameter"] == "eps_sigma" and data["character"] == "supercritical"
    assert data["length_over_lambda_lin"] == pytest.approx(1.0, rel=1e-12)
    assert abs(data["branch_end"] - data["linear_neutral_mode_1"][0]) < 1e-8
    assert data["n"] == N and len(data["branch"]) > 10
    assert math.isclose(data["branch"][0]["alpha"], 1.3893721478544745, rel_tol=1e-12)
    assert "character: supercritical" in r.stdout
