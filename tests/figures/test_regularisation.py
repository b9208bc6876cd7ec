"""``figures/regularisation.py --quick`` runs end to end, and its records show what
the cut-off does: nothing where it lies above the grid's Nyquist wavenumber,
something where it lies below."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.timeouts import HUNG_S

# one worker runs this module: its module fixture (the whole script) then runs once
pytestmark = [
    pytest.mark.full(reason="runs a figure script (minutes of simulation)"),
    pytest.mark.xdist_group("regularisation"),
]

SCRIPT = Path(__file__).resolve().parents[2] / "figures" / "regularisation.py"


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("reg")
    done = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=HUNG_S,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return out, json.loads((out / "regularisation_quick.json").read_text())


def _one(runs, **sel):
    (r,) = [r for r in runs if all(r[k] == v for k, v in sel.items())]
    return r


def test_quick_writes_its_outputs_and_every_run_is_ok(quick):
    out, data = quick
    assert (out / "regularisation_quick.png").stat().st_size > 0
    assert all(r["status"] == "ok" for r in data["runs"]) and len(data["runs"]) >= 10
    assert data["meta"]["command"].endswith("--quick")


def test_cutoff_changes_a_run_only_where_it_removes_modes(quick):
    _, data = quick
    runs = [r for r in data["runs"] if r["scene"] == "fig3" and r["cutoff_fraction"] == 1.0]
    for n in (96, 128):
        a = _one(runs, method="fd", n=n, regularisation="cutoff")
        b = _one(runs, method="fd", n=n, regularisation="resolve")
        nyquist = n / 2 * 2 * 3.141592653589793 / a["length_m"]
        if a["k_cut_per_m"] >= nyquist:  # nothing to remove: the same run
            assert a["max_abs_eps"] == b["max_abs_eps"]
        else:  # modes removed from the tendencies: a different (nearby) run
            assert a["max_abs_eps"] != b["max_abs_eps"]
            assert a["max_abs_eps"] == pytest.approx(b["max_abs_eps"], rel=0.02)
    # both cases occur in the quick set (n = 96 keeps all, n = 128 cuts)
    active = {
        n: _one(runs, method="fd", n=n, regularisation="cutoff")["k_cut_per_m"]
        < n * 3.141592653589793 / runs[0]["length_m"]
        for n in (96, 128)
    }
    assert active == {96: False, 128: True}
