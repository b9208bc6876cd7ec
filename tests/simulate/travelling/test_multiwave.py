"""The branch's short end, the k-wave stability bands and their command line.

The branch here runs from λ_lin down to its short end on 32 points (the grid's
minimum, the cut-off binding): a few seconds.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from simulate.scenes.reading import load_scene
from simulate.travelling.bloch import tile
from simulate.travelling.branch_report import linear_neutral_length
from simulate.travelling.continuation import Options, continue_branch, solve_at
from simulate.travelling.multiwave import stability_band
from simulate.travelling.waves import newton, stability, start_from_simulation

pytestmark = pytest.mark.full(reason="k-wave branches: long Newton continuations")

ROOT = Path(__file__).resolve().parents[3]
SCENE = load_scene("fig3", ["tube.length=1.0", 'numerics.method="spectral"'])
LAM = SCENE.lambda_lin_m
ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1")
OPTS = Options(points_per_lambda=32, bisect_tol=1e-3)


@pytest.fixture(scope="module")
def branch():
    start = start_from_simulation(SCENE, LAM, 32, periods=20)
    w = newton(start.disc, start.coeffs, start.c)
    return continue_branch(SCENE, w, LAM, OPTS, L_min=0.1 * LAM)


def test_short_end_is_the_linear_short_neutral_point(branch):
    """Followed down, the branch joins the uniform state where mode 1 leaves the
    unstable band at large wavenumber; as at the long end the only error is the
    extrapolation in α² (1e-8 leaves room for it and for Brent)."""
    neutral = linear_neutral_length(SCENE, side="short")
    assert neutral / LAM == pytest.approx(0.1581, abs=1e-4)
    assert branch.low_end_L is not None
    assert branch.low_end_L / neutral - 1 == pytest.approx(0, abs=1e-8)
    L = [p.L for p in branch.points]
    assert np.all(np.diff(L) > 0)  # in branch order, from the short end
    assert branch.loss is None  # one wave is stable all the way down


def test_two_wave_short_edge_agrees_with_the_tiled_spectrum(branch):
    """The 2-wave state gains stability going up through a short edge; at the
    two ends of the bisected bracket the dense spectrum of the tiled state
    (an independent computation) has leading long-wave growth rates of
    opposite signs."""
    band = stability_band(SCENE, branch, 2, OPTS)
    short = [e for e in band.edges if e.side == "short"]
    assert len(short) == 1
    e = short[0]
    assert 0.2 < e.wave_length / LAM < 0.4
    assert e.critical["block"] == 1 and e.critical["theta_over_2pi"] == 0.5
    pts = [p for p in branch.points if p.stage != "bisection"]
    rates = []
    for L in e.bracket:
        near = sorted(pts, key=lambda p: abs(p.L - L))[:2]
        w = solve_at(SCENE, sorted(near, key=lambda p: p.L), L, near[0].wave.disc.n, OPTS)
        rates.append(stability(tile(w, 2)).leading_long.real)
    assert rates[0] > 0 >= rates[1], rates
    assert band.stable and band.stable[0][0] == pytest.approx(e.wave_length)
    one = stability_band(SCENE, branch, 1, OPTS)  # one wave: stable to the branch end
    assert not one.edges and one.stable[0][0] == pytest.approx(branch.points[0].L)


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "simulate.commands.main", "travelling-wave", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=ENV,
    )


def test_cli_waves(tmp_path):
    r = run_cli(
        "--lengths", "0.5:1.2", "--quick", "--waves", "1,2", "--json", "--quiet",
        "--start-periods", "15",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert [b["waves"] for b in out["waves"]] == [1, 2]
    for band in out["waves"]:
        assert band["stable_wave_size_over_lambda_lin"]
        a, b = band["stable_length_over_lambda_lin"][0]
        assert a == pytest.approx(band["waves"] * band["stable_wave_size_over_lambda_lin"][0][0])
    assert out["branch"][0]["length_over_lambda_lin"] == pytest.approx(0.5)


@pytest.mark.parametrize("waves", ["0", "two", "1,,2"])
def test_cli_bad_waves_is_one_line_and_exit_2(waves):
    r = run_cli("--waves", waves)
    assert r.returncode == 2 and "--waves" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
