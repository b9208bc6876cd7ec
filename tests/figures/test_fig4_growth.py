"""The Fig 4 script: ``--quick`` end to end (runs, resume, JSON keys, --plot-only), and
the analysis helpers on known answers."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from .scripts import FIGURES, load, run_quick

sys.path.insert(0, str(FIGURES))

import growth_runs  # noqa: E402

pytestmark = pytest.mark.full(reason="runs a figure script (minutes of simulation)")


def _quick(tmp_path: Path, *extra: str) -> dict:
    runs = ["--runs", str(tmp_path / "runs")]
    return run_quick("fig4_growth", tmp_path / "fig4.png", *runs, *extra)[0]


def test_fig4_quick_runs_resumes_and_replots(tmp_path):
    data = _quick(tmp_path, "--workers", "2")
    runs = data["runs"]
    assert {r["boundary"] for r in runs} == {"periodic", "closed"}
    keys = {"boundary", "final_length_over_lambda_lin", "wave_size_over_lambda_lin", "n_waves",
            "seed", "growth_rate_lambda_per_period"}  # fmt: skip
    for r in runs:
        assert keys <= set(r) and r["status"] == "ok"
        assert r["growth_rate_lambda_per_period"] == 0.2
    # a travelling mode-1 start in a periodic tube of at most lambda_lin stays one wave:
    # the wave size is the tube length exactly (a Fourier mode)
    for r in (r for r in runs if r["boundary"] == "periodic"):
        assert r["n_waves"] == 1
        assert r["wave_size_over_lambda_lin"] == pytest.approx(r["final_length_over_lambda_lin"])
        assert 0.01 < r["max_abs_eps"] < 0.2 and r["osc_speed_um_per_s"] > 0.1
    for r in (r for r in runs if r["boundary"] == "closed"):
        assert 0.3 < r["wave_size_over_lambda_lin"] < 2.5
    rates = data["L_lim_vs_rate"]
    assert [r["growth_rate_lambda_per_period"] for r in rates] == [0.4, 0.2]
    assert all(r["history"]["mode"] and r["history"]["tw_residual"] for r in rates)
    # a rerun finds every record and runs nothing
    files = sorted((tmp_path / "runs").glob("*.json"))
    stamps = [f.stat().st_mtime_ns for f in files]
    again = _quick(tmp_path)
    assert [f.stat().st_mtime_ns for f in files] == stamps
    assert again["runs"] == runs
    replot = _quick(tmp_path, "--plot-only")
    assert replot == again


def _travelling(p: float, N: int = 64) -> np.ndarray:
    z, t = np.arange(N) / N, np.arange(10) * 0.1
    ph = 2 * np.pi * (z[None] - 0.37 * t[:, None])
    wave = 0.05 * np.cos(ph) + 0.01 * np.cos(2 * ph + 0.3)
    return wave + p * np.cos(2 * np.pi * (6 * z[None] + 2.1 * t[:, None]))


def test_tw_residual_is_zero_for_a_travelling_wave_and_linear_in_a_perturbation():
    assert growth_runs.tw_residual(_travelling(0.0)) < 1e-12
    small, large = (
        growth_runs.tw_residual(_travelling(1e-6)),
        growth_runs.tw_residual(_travelling(1e-4)),
    )
    assert large / small == pytest.approx(100, rel=1e-3)


def test_split_of_reads_the_first_mode_change_and_the_settled_count():
    modes = [1] * 5 + [3, 4] + [5] * 12
    h = {"mode": modes, "L_over_lambda_lin": list(np.arange(len(modes)) * 0.1 + 6.0)}
    s = growth_runs.split_of(h)
    assert s["L_split_over_lambda_lin"] == pytest.approx(6.5)
    assert (s["first_mode"], s["n_waves_after"]) == (3, 5)
    assert growth_runs.split_of({"mode": [1] * 5, "L_over_lambda_lin": [1.0] * 5}) is None


def test_delay_fit_recovers_a_square_root_law():
    v = np.array([0.016, 0.008, 0.004, 0.002])
    rows = [{"growth_rate_lambda_per_period": x, "L_split_over_lambda_lin": 6.254 + 12 * x**0.5,
             "split_during_growth": True} for x in v]  # fmt: skip
    fit = growth_runs.delay_fit(rows)
    assert fit["L_lim_intercept"] == pytest.approx(6.254, abs=1e-9)
    assert fit["C_per_sqrt_rate"] == pytest.approx(12, rel=1e-9)
    assert fit["exponent_of_L_split_minus_continuation"] == pytest.approx(0.5, abs=1e-3)


def test_the_distributions_count_waves_per_length_and_amplitude():
    fig4 = load("fig4_growth")
    runs = [
        {"boundary": "periodic", "status": "ok", "final_length_over_lambda_lin": 7.0,
         "n_waves": n, "split": {"n_waves_after": n} if n > 1 else None}
        for n in (9, 9, 5, 1)
    ] + [{"boundary": "closed", "status": "ok", "final_length_over_lambda_lin": 7.0,
          "n_waves": 7, "split": None}]  # fmt: skip
    study = [
        {"status": "ok", "seed": seed, "added_noise": a, "L_split_over_lambda_lin": L,
         "n_waves_after": n, "n_waves": n}
        for seed, a, L, n in ((0, 0.0, 7.9, 9), (0, 1e-3, 6.6, 6), (1, 1e-3, 6.7, 7),
                              (2, 1e-3, 6.8, 6), (0, 1e-2, 6.5, 6), (1, 1e-2, 6.4, 4))
    ]  # fmt: skip
    d = fig4.distributions(runs, study)
    (row,) = d["periodic_by_length"]  # the closed run is not counted
    assert (row["runs"], row["one_wave"], row["split"]) == (4, 1, 3)
    assert row["n_waves"] == {"1": 1, "5": 1, "9": 2}
    assert row["n_waves_after_split"] == {"5": 1, "9": 2}
    lo, hi = row["one_wave_wilson95"]
    assert lo < 0.25 < hi
    assert d["fig4_n_waves_after_split"] == {"5": 1, "9": 2}
    none, some, more = d["study_by_amplitude"]
    assert none["added_noise"] == 0.0 and none["n_waves_after_split"] == {"9": 1}
    assert some["n_waves_after_split"] == {"6": 2, "7": 1}
    assert some["L_split_median"] == pytest.approx(6.7)
    assert (some["L_split_min"], some["L_split_max"]) == (6.6, 6.8)
    # per seed, the noisy runs only; seed 0 keeps its count, seed 1 changes it at 1e-2
    assert d["study_by_seed"] == {"0": {"0.001": 6, "0.01": 6}, "1": {"0.001": 7, "0.01": 4},
                                  "2": {"0.001": 6}}  # fmt: skip
    # up to LINEAR_NOISE (1e-3) every seed has one count
    assert d["seeds_with_one_count_up_to_linear_noise"] == 3
    assert more["n_waves_after_split"] == {"4": 1, "6": 1}


def test_delay_vs_noise_recovers_the_slow_passage_law():
    """Splits placed exactly on ΔL² = (2v/σ') ln(A/δ) give σ' back; the 1e-2 runs
    (beyond LINEAR_NOISE) are left out of the fit."""
    noise = load("fig4_noise")
    v, T, sigma, A = 0.02, 98.84, 1.7e-3, 0.05
    study = [
        {"status": "ok", "added_noise": d, "L_split_over_lambda_lin":
         growth_runs.L_LIM_CONTINUATION + np.sqrt(2 * v / T / sigma * np.log(A / d))}
        for d in (1e-5, 1e-4, 1e-3, 1e-3)
    ] + [{"status": "ok", "added_noise": 1e-2, "L_split_over_lambda_lin": 6.3}]  # fmt: skip
    fit = noise.delay_vs_noise(study, v, T)
    assert fit["runs"] == 4
    assert fit["sigma_prime_per_s_per_lambda"] == pytest.approx(sigma, rel=1e-9)
    assert fit["slope_se"] < 1e-9


def test_groups_batch_seeds_and_split_large_groups():
    specs = [
        growth_runs.spec("fig4", "periodic", L, 0.02, 200, seed, growth_runs.TRAVELLING)
        for L in (3.0, 5.0)
        for seed in range(10)
    ]
    groups = growth_runs.groups(specs, size=8)
    # per length 10 seeds: a batch of 8 and one of 2, the longest growth first
    assert [len(g) for g in groups] == [8, 8, 2, 2]
    assert {s["final"] for s in groups[0]} == {5.0}
    for g in groups:
        assert len({s["final"] for s in g}) == 1
