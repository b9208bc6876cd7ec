"""The work-precision script: ``--quick`` runs end to end, writes its JSON and
figure, and its errors behave as the methods say (they fall with rtol, the
finite volumes converge at second order, the linear mode matches theory)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.timeouts import HUNG_S

# one worker runs this module: its module fixture (the whole script) then runs once
pytestmark = [
    pytest.mark.full(reason="runs a figure script (minutes of simulation)"),
    pytest.mark.xdist_group("work_precision"),
]

SCRIPT = Path(__file__).resolve().parents[2] / "figures" / "work_precision.py"


def _run(out: Path, *extra: str) -> subprocess.CompletedProcess:
    argv = [sys.executable, str(SCRIPT), "--quiet", "-o", str(out), *extra]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=HUNG_S)
    assert done.returncode == 0, done.stderr[-2000:]
    return done


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("wp") / "wp.png"
    done = _run(out, "--quick")
    for suffix in (".png", ".pdf", ".json"):
        assert out.with_suffix(suffix).stat().st_size > 0
    return out, done.stdout, json.loads(out.with_suffix(".json").read_text())


def _slope(records, field):
    recs = sorted(records, key=lambda r: r["rtol"])
    x = np.log([r["rtol"] for r in recs])
    y = np.log([r[field] for r in recs])
    assert np.all(np.diff(y) > 0), [r[field] for r in recs]  # tighter rtol, smaller error
    return np.polyfit(x, y, 1)[0]


def test_linear_mode_matches_the_dispersion_relation(quick):
    _, _, data = quick
    recs = data["a"]["records"]
    assert all(r["status"] == "ok" for r in recs)
    for solver in ("spectral", "fd-periodic"):
        tight = [r for r in recs if r["solver"] == solver and r["family"] == "dopri5 rtol"]
        best = min(tight, key=lambda r: r["rtol"])
        # measured at rtol 1e-8: 5e-5 (growth rate) and 1e-5 (frequency); 20x margin
        assert best["err_growth_rate"] < 1e-3 and best["err_frequency"] < 2e-4, best
        # The error control is relative to the deviation from the uniform state, so the
        # mode (amplitude 1e-4) gets rtol relative to itself: at rtol 1e-6 the rate is
        # 2e-5 from the dispersion relation (the numpy engine, relative to A ~ 1: slope
        # 1.0 from a larger error), and the tightest rtol reaches the nonlinear floor
        # of the amplitude (1e-5); between 1e-4 and 1e-6 the error falls as rtol^0.48.
        loose = [r for r in tight if r["rtol"] >= 1e-6]
        assert len(loose) == 2 and 0.4 < _slope(loose, "err_growth_rate") < 1.6
        at_1e6 = next(r for r in tight if r["rtol"] == 1e-6)
        assert at_1e6["err_growth_rate"] < 1e-4, at_1e6
    # the nonlinear shift at amplitude 1e-4 is far below every target
    for floor in data["a"]["linear_floor"].values():
        assert floor["growth_rate"] < 5e-5 and floor["frequency"] < 5e-6


def test_field_error_falls_with_rtol_and_converges_in_space(quick):
    _, _, data = quick
    recs = data["b"]["records"]
    for solver in ("fd-periodic", "fd-closed"):
        mine = [r for r in recs if r["solver"] == solver]
        # measured slope 1.14 for both
        assert 0.7 < _slope([r for r in mine if r["family"] == "dopri5 rtol"], "err_eps") < 1.6
        sweep = sorted((r for r in mine if r["family"] == "n sweep"), key=lambda r: r["n"])
        order = np.log2(sweep[0]["err_eps"] / sweep[1]["err_eps"])
        assert 1.6 < order < 2.4, (solver, order)  # finite volumes: second order (measured 2.0)


def test_plot_only_redraws_the_same_table(quick, tmp_path):
    out, stdout, _ = quick
    again = _run(out, "--plot-only")
    table = [line for line in stdout.splitlines() if line.startswith("|")]
    assert table and table == [line for line in again.stdout.splitlines() if line.startswith("|")]


def test_bad_arguments_are_one_line_errors(tmp_path):
    argv = [sys.executable, str(SCRIPT), "--plot-only", "-o", str(tmp_path / "none.png")]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=HUNG_S)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "no data" in done.stderr
