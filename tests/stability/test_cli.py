"""The ``stability`` command through subprocesses: output, JSON keys and every error case."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

from stability.cli import main
from tests.timeouts import HUNG_S

pytestmark = pytest.mark.full(
    reason="the stability command through subprocesses with a fresh derivation cache"
    " (the fast tier runs it in process: tests/stability/test_api.py)"
)

REQUIRED_KEYS = {
    "lambda_lin_m",
    "lambda_max_m",
    "stationary_band_m",
    "growth_rate_limit_per_s",
    "growth_rate_per_s",
    "omega_rad_per_s",
    "period_s",
    "alpha",
    "beta",
    "unstable",
    "oscillatory",
    "parameters",
    "reason",
}


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """A private derivation cache, warmed once for both couplings."""
    out = dict(
        os.environ, ACTIVE_TUBE_CACHE=str(tmp_path_factory.mktemp("cache")), MPLBACKEND="Agg"
    )
    _run(out, "report")
    return out


def _run(env: dict, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "stability.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=HUNG_S,
    )


def _json(env: dict, *args: str) -> dict:
    proc = _run(env, *args, "--json")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_report_prints_the_summary(env):
    proc = _run(env, "report")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for text in (
        "Parameters (SI)",
        "alpha = 1.389 > 1",
        "beta = 12.65 > 1 + alpha^2 = 2.93",
        "derived closed form      7.1099 mm",
        "paper's formula          7.1099 mm",
        "paper's approximation    5.9408 mm",
        "exact argmax of Re s     7.1099 mm",
        "omega                    0.06357 rad/s",
        "period                   98.84 s",
        "lambda < 0.25773 mm",
        "The other coupling (integrated",
        "linearly stable",
        "55 Pa",
    ):
        assert text in out, text
    assert proc.stderr == ""


@pytest.mark.parametrize("command", ["report", "lambda-lin", "criteria", "dispersion"])
def test_json_keys(env, command):
    d = _json(env, command)
    assert REQUIRED_KEYS <= set(d)
    assert round(d["lambda_lin_m"] * 1e3, 1) == 7.1
    assert d["lambda_max_m"] == pytest.approx(d["lambda_lin_m"], rel=1e-6)
    assert d["unstable"] and d["oscillatory"]
    assert d["period_s"] == pytest.approx(98.84, abs=0.01)
    assert d["stationary_band_m"][1] == pytest.approx(2.577e-4, rel=1e-3)


def test_dispersion_k_lists(env):
    d = _json(env, "dispersion", "--k", "884,2000", "--k", "1e5")
    assert d["k_per_m"] == [884.0, 2000.0, 1e5]
    assert len(d["s_real"]) == len(d["s_imag"]) == 3
    # A complex pair near lambda_lin, real eigenvalues (one positive) deep in the short waves.
    assert d["s_imag"][0][0] == pytest.approx(-d["s_imag"][0][1]) and d["s_imag"][0][0] > 0
    assert d["s_real"][0][0] == pytest.approx(d["growth_rate_per_s"], rel=1e-4)
    assert d["s_imag"][2] == [0.0, 0.0] and d["s_real"][2][0] > 0


def test_stable_parameter_set_gets_a_clear_answer(env):
    proc = _run(env, "lambda-lin", "--param", "sigma0=15")
    assert proc.returncode == 0 and "nan" not in proc.stdout.lower()
    assert "none: the uniform state is linearly stable" in proc.stdout
    d = _json(env, "lambda-lin", "--param", "sigma0=15")
    assert d["lambda_lin_m"] is None and d["lambda_max_m"] is None and not d["unstable"]
    assert "stable" in d["reason"] and d["parameters"]["sigma0"] == 15.0


def test_integrated_coupling(env):
    d = _json(env, "report", "--coupling", "integrated")
    assert d["coupling"] == "integrated" and not d["unstable"] and d["lambda_lin_m"] is None
    assert d["effective_stiffness_Pa"] == pytest.approx(55.0)
    assert d["other_coupling"]["oscillatory"]


def test_symbolic(env):
    proc = _run(env, "criteria", "--symbolic")
    assert proc.returncode == 0, proc.stderr
    # Both identities simplify to 0 and are printed as such.
    assert proc.stdout.count("simplified:\n  0\n") == 2
    d = _json(env, "lambda-lin", "--symbolic")
    assert any("printed" in name for name in d["symbolic"])


def test_phase_diagram_quick(env, tmp_path):
    target = tmp_path / "pd.png"
    d = _json(env, "phase-diagram", "--quick", "-o", str(target))
    assert target.exists() and target.with_suffix(".pdf").exists()
    assert d["grid"] == [40, 40] and sum(d["counts"].values()) == 1600


ERRORS = [
    (("report", "--param", "foo=1"), "'foo'"),
    (("report", "--param", "mu=-1"), "'mu'"),
    (("report", "--param", "mu=0"), "'mu'"),
    (("report", "--param", "E=nan"), "'E'"),
    (("lambda-lin", "--param", "D=inf"), "'D'"),
    (("criteria", "--param", "eta"), "'eta'"),
    (("report", "--param", "=3"), "'=3'"),
    (("report", "--param", "a=abc"), "'abc'"),
    (("report", "--param", "kappa=-1"), "'kappa'"),
    (("dispersion", "--k", "abc"), "'abc'"),
    (("dispersion", "--k", "-1"), "'-1'"),
    (("dispersion", "--k", "0"), "'0'"),
    (("dispersion", "--k", "inf"), "'inf'"),
    (("dispersion", "--k", "1,,2"), "'1,,2'"),
    (("phase-diagram", "-o", "x.txt"), "'x.txt'"),
    (("phase-diagram", "--n", "1"), "--n 1"),
    (("lambda-lin", "--param", "d_c=1e300"), "overflow"),
]


def test_errors_are_one_line_with_exit_status_2(env):
    with ThreadPoolExecutor(max_workers=8) as pool:
        procs = list(pool.map(lambda case: _run(env, *case[0]), ERRORS))
    for (args, culprit), proc in zip(ERRORS, procs, strict=True):
        assert proc.returncode == 2, (args, proc.stderr)
        assert "Traceback" not in proc.stderr, args
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("stability: error: "), (args, lines)
        assert culprit in lines[0], (args, lines[0])
        assert proc.stdout == ""


def test_argparse_errors_exit_2(env):
    proc = _run(env, "report", "--coupling", "foo")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "foo" in proc.stderr


def test_main_returns_2_in_process(capsys):
    assert main(["report", "--param", "nope=1"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_scene_takes_a_shipped_name_and_simulates_rules(tmp_path, capsys):
    assert main(["lambda-lin", "--scene", "hill", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["period_s"] > 112
    close = tmp_path / "close.toml"
    close.write_text('[tube]\nboundary = "close"\n')
    assert main(["report", "--scene", str(close)]) == 2
    err = capsys.readouterr().err
    assert err == (
        f'stability: error: {close}: [tube] boundary must be one of "periodic", "closed", '
        '"sealed", "flow", got "close"\n'
    )
