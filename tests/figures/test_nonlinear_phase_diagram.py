"""The nonlinear phase diagram (issue 14 §1): the points' linear data, ``--quick`` end
to end (the JSON, a run rerun from its recorded scene, resuming, --plot-only)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from simulate.runs.runner import run
from simulate.scenes.reading import scene_from_dict
from stability.parameters import Parameters
from stability.phase_diagram import alpha_beta
from stability.spectrum import analyse
from tests.timeouts import HUNG_S

from .scripts import FIGURES, load, run_quick

pytestmark = pytest.mark.full(reason="runs a figure script (minutes of simulation)")

npd = load("nonlinear_phase_diagram")


def test_the_point_of_the_paper_is_its_fastest_oscillatory_mode():
    p = npd.linear_point(*alpha_beta(Parameters()))
    s = analyse(Parameters())
    assert p.kind == "oscillatory"
    # the same maximum as stability.spectrum's (its own bounded Brent): 1e-6 is the
    # flatness of Re s at the top (a relative change 1e-12 in Re s moves k by ~1e-6)
    assert p.lambda_f_m == pytest.approx(s.lambda_max_m, rel=1e-6)
    assert p.period_s == pytest.approx(s.period_s, rel=1e-6)
    assert p.growth_per_s == pytest.approx(s.growth_rate_per_s, rel=1e-9)
    assert p.length_m == pytest.approx(2 * p.lambda_f_m, rel=1e-15)
    assert p.t_end_s == pytest.approx(200 * p.period_s, rel=1e-12)
    assert p.save_every_s == pytest.approx(p.period_s / 10, rel=1e-12)
    # the kept modes are lambda >= 10 a*: the cut-off at 2 pi / 1 mm, 14 modes in 14.2 mm
    batch = npd.map_batch([p], [0], False)
    sc = scene_from_dict(batch.base, batch.source, overrides=batch.job_overrides(batch.jobs[0]))
    assert sc.numerics.cutoff_fraction * sc.band_edge_k_per_m == pytest.approx(
        2 * math.pi / 1e-3, rel=1e-12
    )
    assert sc.initial.noise_modes == 14 and sc.tube.length_m == p.length_m


@pytest.mark.parametrize(
    "alpha, beta, kind",
    [(2.0, 2.0, "stationary"), (-0.5, 8.0, "none"), (0.5, 8.0, "none"), (3.0, 15.0, "oscillatory")],
)
def test_points_of_the_other_regions(alpha, beta, kind):
    p = npd.linear_point(alpha, beta)
    assert p.kind == kind
    assert alpha_beta(Parameters(eps_sigma=p.eps_sigma, eps_c=p.eps_c)) == pytest.approx(
        (alpha, beta), rel=1e-12
    )
    if kind == "stationary":  # Re s grows with k up to the lubrication limit
        assert p.lambda_f_m == pytest.approx(1e-3, rel=1e-12) and p.t_end_s == 2e4
    if kind == "none":  # two lambda_lin of the paper's point, 2e4 s
        assert p.lambda_f_m is None and p.t_end_s == 2e4
        assert p.length_m == pytest.approx(2 * analyse(Parameters()).lambda_lin_m, rel=1e-12)
    if alpha < 0:  # no stationary short-wave band: nothing to cut
        assert p.cutoff_fraction is None


def index(path):
    return json.loads((path / "index.json").read_text())


def test_quick_map_end_to_end(tmp_path):
    out, runs = tmp_path / "npd.png", tmp_path / "runs"
    data, done = run_quick(
        "nonlinear_phase_diagram", out, "--runs", str(runs), "--workers", "2", timeout=HUNG_S
    )
    assert data["grid"] == 4 and data["seeds"] == [0, 1] and len(data["points"]) == 16
    assert data["timing"]["runs"] == data["timing"]["runs_this_session"] == 32
    for p in data["points"]:
        assert alpha_beta(Parameters(eps_sigma=p["eps_sigma"], eps_c=p["eps_c"])) == (
            pytest.approx((p["alpha"], p["beta"]), rel=1e-12)
        )
        assert sum(p["shares"].values()) == pytest.approx(1.0, rel=1e-12)
        assert p["shares"][p["dominant"]] == p["dominant_share"] == max(p["shares"].values())
        assert [r["seed"] for r in p["runs"]] == [0, 1]
        for r in p["runs"]:
            assert {"seed", "scene", "pattern", "wave_size_over_lambda_lin", "max_abs_eps"} <= set(
                r
            )
            assert r["scene"]["initial"]["seed"] == r["seed"]
            assert r["scene"]["parameters"]["eps_sigma"] == p["eps_sigma"]
            assert r["scene"]["tube"]["length_m"] == p["length_m"]
    # alpha = -1 is linearly stable at every wavelength: every run decays
    assert all(p["dominant"] == "decayed" for p in data["points"] if p["alpha"] < 0)
    # a run rerun from its recorded scene (as simulate run would) gives its summary.
    # Not bitwise: the quick map's 2-seed points share batches with other points
    # (jobs._chunks), so a run was integrated by another program (values batched
    # per member, the batch's cut-off switch) that agrees with the run alone to
    # round-off, which the error control and 200 periods of an unstable flow
    # amplify (measured 6.6e-10 relative); far below the run's own error at rtol 1e-5.
    p = next(p for p in data["points"] if p["kind"] == "oscillatory")
    r = p["runs"][1]
    again = run(scene_from_dict(r["scene"], "again")).summary()
    assert again["outcome"] == r["pattern"]
    assert again["max_abs_eps"] == pytest.approx(r["max_abs_eps"], rel=1e-6)

    # resume: three runs lost from the index; only they run again, the bar counts the map
    idx = index(runs)
    lost = {e["run"] for e in idx["runs"][5:8]}
    kept = {e["run"]: e for e in idx["runs"] if e["run"] not in lost}
    idx["runs"] = list(kept.values())
    (runs / "index.json").write_text(json.dumps(idx))
    done = subprocess.run(  # not run_quick: with the progress bar
        [sys.executable, str(FIGURES / "nonlinear_phase_diagram.py"), "--quick", "-o", str(out)]
        + ["--runs", str(runs), "--workers", "1"],
        capture_output=True,
        text=True,
        timeout=HUNG_S,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    data = json.loads(out.with_suffix(".json").read_text())
    assert data["timing"]["runs_this_session"] == 3 and "29/32" in done.stderr
    after = {e["run"]: e for e in index(runs)["runs"]}
    assert set(after) == set(kept) | lost
    assert all(after[name] == entry for name, entry in kept.items())

    # --plot-only redraws from the JSON, runs nothing
    before = out.with_suffix(".json").read_text()
    r = subprocess.run(
        [
            sys.executable,
            str(FIGURES / "nonlinear_phase_diagram.py"),
            "--plot-only",
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=HUNG_S,
    )
    assert r.returncode == 0, r.stderr
    assert out.with_suffix(".json").read_text() == before


def test_plot_only_without_data_is_one_line(tmp_path):
    r = subprocess.run(
        [sys.executable, str(FIGURES / "nonlinear_phase_diagram.py"), "--plot-only"]
        + ["-o", str(tmp_path / "x.png")],
        capture_output=True,
        text=True,
        timeout=HUNG_S,
    )
    assert r.returncode == 2 and "no data" in r.stderr and "Traceback" not in r.stderr
