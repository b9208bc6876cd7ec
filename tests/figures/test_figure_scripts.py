"""The figure scripts of Figs 2 and 3: their ``--quick`` modes run end to end and
write the figure and its JSON; the pieces with arithmetic (the Wilson interval,
the settling time, the wave-size references) against known answers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.timeouts import HUNG_S

from .scripts import FIGURES, run_quick
from .scripts import load as _load

pytestmark = pytest.mark.full(reason="runs a figure script (minutes of simulation)")


def _quick(name: str, tmp_path: Path, *extra: str) -> dict:
    runs = ["--runs", str(tmp_path / "runs")]
    return run_quick(name, tmp_path / f"{name}.png", *runs, *extra, timeout=HUNG_S)[0]


def test_fig2_quick(tmp_path):
    data = _quick("fig2_wave_size", tmp_path)
    assert set(data["boundaries"]) == {"closed", "periodic", "sealed"}
    assert data["wall_s"] > 0
    for b, d in data["boundaries"].items():
        assert (tmp_path / "runs" / b / "index.json").is_file()
        assert d["counts_all"]["runs"] == len(d["runs"]) == 2, d["failed"]
        assert sum(d["counts_all"][k] for k in ("lambda_lin", "L", "L/2", "other")) == 2
        for run in d["runs"]:
            assert run["wave_size_over_lambda_lin"] > 0
    # the grid follows the length: 32 points per lambda_lin in the quick mode
    assert {r["n"] for r in data["boundaries"]["closed"]["runs"]} == {32, 64}
    # per length, the share at lambda_lin and its Wilson interval, which holds it
    for d in data["boundaries"].values():
        assert [r["length_over_lambda_lin"] for r in d["by_length"]] == [1.0, 2.0]
        for r in d["by_length"]:
            a = r["at_lambda_lin"]
            assert a["runs"] == 1 and a["at"] == r["lambda_lin"]
            assert a["wilson95"][0] <= a["share"] <= a["wilson95"][1]
    assert set(data["comparisons"]) == {"closed_vs_sealed", "periodic_vs_sealed"}
    # --plot-only redraws from the indices, keeping the measured wall time
    again = _quick("fig2_wave_size", tmp_path, "--plot-only")
    assert again["wall_s"] == data["wall_s"]
    assert again["boundaries"] == data["boundaries"]


def test_fig3_quick(tmp_path):
    data = _quick("fig3_patterns", tmp_path, "--workers", "2")
    for key in ("probabilities", "settling", "runs", "paper", "wall_s", "period_s"):
        assert key in data
    assert len(data["runs"]) == 4, data["failed"]
    assert sum(v["count"] for v in data["probabilities"].values()) == 4
    for v in data["probabilities"].values():
        lo, hi = v["wilson95"]
        assert 0 <= lo <= v["p"] <= hi <= 1
    for run in data["runs"]:
        assert 10 <= run["settled_periods"] <= 15.01
    # --data plots an existing directory without running anything
    again = _quick("fig3_patterns", tmp_path, "--data", str(tmp_path / "runs"))
    assert again["wall_s"] is None
    assert again["probabilities"] == data["probabilities"]


def test_wilson_interval():
    fig3 = _load("fig3_patterns")
    from scipy.stats import binomtest

    for k, n in ((0, 10), (150, 300), (37, 160), (160, 160)):
        ci = binomtest(k, n).proportion_ci(method="wilson")
        assert fig3.wilson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_settling_of_a_pattern_that_switches():
    """A travelling one-wave for 30 periods, then a standing mode 2: the first
    window of ten periods classed as mode 2 ends between 30 and 40 periods."""
    fig3 = _load("fig3_patterns")
    T, N = 100.0, 32
    t = np.arange(0, 50 * T + 1e-9, T / 10)
    xi = np.arange(N) / N
    one = np.cos(2 * np.pi * (xi[None] - t[:, None] / T))
    two = np.cos(4 * np.pi * xi[None]) * np.cos(2 * np.pi * t[:, None] / T)
    eps = 0.05 * np.where(t[:, None] < 30 * T, one, two)
    st = fig3.settling(eps, t, T)
    assert st["classes"][0] == "one-wave"
    assert st["classes"][-1] == "two-antisymmetric"
    assert st["changes"] == 1
    assert 30 < st["settled_periods"] < 40


def _runs(at: list[int], of: list[int], lengths: list[float]) -> list[dict]:
    """Fig 2 run entries: ``at[i]`` of ``of[i]`` runs at λ_lin (size 1) at ``lengths[i]``,
    the others at L/2."""
    out = []
    for k, n, L in zip(at, of, lengths, strict=True):
        out += [{"length_over_lambda_lin": L, "matches": "lambda_lin",
                 "wave_size_over_lambda_lin": 1.0}] * k  # fmt: skip
        out += [{"length_over_lambda_lin": L, "matches": "L/2",
                 "wave_size_over_lambda_lin": L / 2}] * (n - k)  # fmt: skip
    return out


def test_fig2_share_difference_against_newcombe():
    """Newcombe (Stat. Med. 17, 873, 1998), Table II, example (a): 56/70 against 48/80,
    difference 0.2000, his method 10 (from Wilson intervals) 0.0524 to 0.3339."""
    fig2 = _load("fig2_wave_size")
    c = fig2.compare(_runs([56], [70], [2.0]), _runs([48], [80], [2.0]))
    assert c["difference"] == pytest.approx(0.2, abs=1e-12)
    assert c["newcombe95"] == pytest.approx([0.0524, 0.3339], abs=5e-5)  # his 4 decimals
    from scipy.stats import chi2_contingency, fisher_exact

    table = [[56, 14], [48, 32]]
    assert c["fisher_p"] == pytest.approx(fisher_exact(table).pvalue, rel=1e-12)
    # one stratum: the Mantel-Haenszel statistic is (N - 1)/N times Pearson's chi-square
    pearson = chi2_contingency(table, correction=False).statistic
    assert c["cmh_chi2"] == pytest.approx(pearson * 149 / 150, rel=1e-12)


def test_fig2_stratified_test_sees_a_difference_at_every_length():
    """Two lengths, a at λ_lin far more often than b at each: both tests reject; equal
    groups give a share difference of 0 and no evidence."""
    fig2 = _load("fig2_wave_size")
    a = _runs([18, 15], [20, 20], [2.0, 3.0])
    b = _runs([6, 3], [20, 20], [2.0, 3.0])
    c = fig2.compare(a, b)
    assert c["a"]["at"] == 33 and c["b"]["runs"] == 40
    assert c["fisher_p"] < 1e-6 and c["cmh_p"] < 1e-6
    assert c["newcombe95"][0] > 0
    same = fig2.compare(a, a)
    assert same["difference"] == 0 and same["fisher_p"] == 1 and same["cmh_chi2"] == 0
    # the sizes: a has 35 of 40 at 1.0 (L/2 = 1 at L = 2), b 23, and 17 at L/2 = 1.5
    assert c["median_wave_size"] == [1.0, 1.0]
    from scipy.stats import mannwhitneyu

    x = [p["wave_size_over_lambda_lin"] for p in a]
    y = [p["wave_size_over_lambda_lin"] for p in b]
    assert c["mannwhitney_p"] == pytest.approx(mannwhitneyu(x, y).pvalue, rel=1e-12)
    assert same["mannwhitney_p"] == pytest.approx(1.0)


def test_fig2_references():
    fig2 = _load("fig2_wave_size")
    assert fig2.classify(1.1, 3.0) == "lambda_lin"
    assert fig2.classify(2.9, 3.0) == "L"
    assert fig2.classify(1.5, 3.0) == "L/2"
    assert fig2.classify(1.6, 5.0) == "other"
    assert fig2.grid_points(0.5, 64) == 32
    assert fig2.grid_points(4.0, 64) == 256
    assert fig2.grid_points(0.1, 64) == 16


@pytest.mark.parametrize(
    "name, args",
    [
        ("cost_scaling", ["--plot-only", "-o", "{tmp}/x.png"]),
        ("work_precision", ["--plot-only", "-o", "{tmp}/x.png"]),
        ("fig4_growth", ["--plot-only", "-o", "{tmp}/x.png"]),
        ("figS3_viscosity", ["--plot-only", "-o", "{tmp}/x.png"]),
        ("travelling_waves", ["--replot", "-o", "{tmp}/x.png"]),
        ("regularisation", ["--plot-only", "--out", "{tmp}"]),
        ("fig2_wave_size", ["--plot-only", "--runs", "{tmp}", "-o", "{tmp}/x.png"]),
        ("fig3_patterns", ["--plot-only", "--runs", "{tmp}", "-o", "{tmp}/x.png"]),
        ("fig5_imposed_flow", ["--plot-only", "--runs", "{tmp}", "-o", "{tmp}/x.png"]),
    ],
)
def test_redraw_without_data_is_a_one_line_error(name, args, tmp_path):
    argv = [sys.executable, str(FIGURES / f"{name}.py")]
    argv += [a.format(tmp=tmp_path / "none") for a in args]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=HUNG_S)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: no data at "), done.stderr


@pytest.mark.parametrize("name", ["cost_scaling", "work_precision"])
def test_a_repeat_below_one_is_refused(name, tmp_path):
    argv = [
        sys.executable,
        str(FIGURES / f"{name}.py"),
        "--repeat",
        "0",
        "-o",
        str(tmp_path / "x.png"),
    ]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=HUNG_S)
    assert done.returncode == 2
    assert "--repeat: must be >= 1, got 0" in done.stderr
    assert not (tmp_path / "x.json").exists()
