"""The ``simulate`` command in process: output, errors, failed runs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.commands import simulate


@pytest.mark.full(
    reason="the mode scene's program through the command (the fast tier runs it by the API)"
)
def test_run_writes_npz_and_json_summary(tmp_path):
    out = tmp_path / "mode.npz"
    r = simulate("run", "mode", "--quiet", "--json", "-o", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["wave_size_over_lambda_lin"] == 1.0
    data = np.load(out)
    meta = json.loads(str(data["meta"]))
    assert meta["seed"] == 0 and meta["scene"]["tube"]["boundary"] == "periodic"
    assert data["eps"].shape[0] == data["t"].shape[0] == data["Q"].shape[0]


def test_bad_scene_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[tube]\nlength = -1\n")
    r = simulate("run", str(bad), cwd=tmp_path)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "length" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.full(
    reason="a variant's own program (the fast tier refuses bad laws: stability/test_laws.py)"
)
def test_a_variant_run_records_its_laws_and_a_bad_law_is_exit_2(tmp_path):
    out = tmp_path / "hill.npz"
    r = simulate("run", "hill", "--set", "run.periods=2", "--quiet", "-o", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    model = json.loads(str(np.load(out)["meta"]))["scene"]["model"]
    assert model["laws"] == {"activation": "c**n / (K**n + c**n) * (1 + K**n)"}
    assert model["constants"] == {"K": 0.8, "n": 2.0}
    bad = tmp_path / "bad.toml"
    bad.write_text('[model.laws]\nactivation = "__import__(1)"\n')
    r = simulate("run", str(bad), cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == (
        f"simulate: error: {bad}: model.laws.activation: call of '__import__' is not allowed"
        " (allowed: exp, log, sqrt, tanh)"
    )


@pytest.mark.full(reason="a blow-up run of its own shape")
def test_failed_run_says_why_writes_partial_result_and_exits_1(tmp_path):
    # Fixed steps far beyond the explicit stability limit: the state blows up.
    out = tmp_path / "blow.npz"
    r = simulate(
        "run",
        "fig3",
        "--quiet",
        "--set",
        "numerics.dt_s=100.0",
        "--set",
        "run.save_every_s=500.0",
        "--set",
        "run.periods=30",
        "-o",
        str(out),
        cwd=tmp_path,
    )
    assert r.returncode == 1
    assert "Traceback" not in r.stderr and "run failed" in r.stderr
    data = np.load(out)
    assert np.all(np.isfinite(data["eps"]))  # only what was computed before the failure
    assert json.loads(str(data["meta"]))["status"] == "failed"


def test_travelling_start_needs_a_periodic_tube_and_a_mode(tmp_path):
    r = simulate(
        "run",
        "fig2_closed",
        "--quiet",
        "--set",
        "initial.mode=1",
        "--set",
        "initial.amplitude=1e-3",
        "--set",
        "initial.direction=1",
        cwd=tmp_path,
    )
    assert r.returncode == 2 and "periodic" in r.stderr and "Traceback" not in r.stderr
    r = simulate("run", "fig3", "--quiet", "--set", "initial.direction=1", cwd=tmp_path)
    assert r.returncode == 2 and "direction needs mode" in r.stderr
