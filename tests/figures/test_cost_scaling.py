"""The cost-scaling script: ``--quick`` runs end to end, and the step-size
regimes it reports are the ones the numerics predict: with the cut-off the
step is set by accuracy and does not depend on n; without it the fine grid's
diffusive modes set a stability limit that no longer moves with rtol."""

from __future__ import annotations

import pytest

from .scripts import load, run_quick

# one worker runs this module: its module fixture (the whole script) then runs once
pytestmark = [
    pytest.mark.full(reason="runs a figure script (minutes of simulation)"),
    pytest.mark.xdist_group("cost_scaling"),
]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    data, done = run_quick("cost_scaling", tmp_path_factory.mktemp("cs") / "cs.png")
    assert "fitted exponents" in done.stdout
    return data


def _load():
    return load("cost_scaling")


def test_all_points_ran(quick):
    assert len(quick["records"]) == 2 * (2 + 2 + 2 + 1) + 2 * (2 + 2)  # + kvaerno5 at 64
    assert all(r["status"] == "ok" and r["wall_per_rhs_s"] > 0 for r in quick["records"])
    assert {f["sweep"] for f in quick["fits"]} == {"n", "length"}


def test_cutoff_steps_are_set_by_accuracy_and_independent_of_n(quick):
    cs = _load()
    for method in ("spectral", "fd"):
        for rtol in cs.RTOLS:
            calls = [r["nfev_per_period"] for r in cs._series(quick, "n", method, "cutoff", rtol)]
            # the cut-off bounds the stiffness: the same work per period at every n
            # (measured: identical)
            assert max(calls) <= 1.15 * min(calls), (method, rtol, calls)
    points = [s for s in cs.stability_limited(quick) if s["regularisation"] == "cutoff"]
    # dopri5 accuracy-limited: ~100^(1/5) = 2.5 times the steps for 100x tighter rtol
    # (measured 1.9-2.1; the first steps of the ramp-up dilute it)
    assert points and all(1.6 < s["ratio"] < 3.2 for s in points), points


def test_resolved_band_makes_fine_grids_stability_limited(quick):
    cs = _load()
    pts = {s["n"]: s for s in cs.stability_limited(quick) if s["regularisation"] == "resolve"}
    assert not pts[128]["stability_limited"]
    # n = 512 without the cut-off: D k^2 at the grid scale sets the step (measured with
    # the JAX engine: 48 steps per period at rtol 1e-4 against 20 at n = 128, whose
    # accuracy-limited steps are shorter than the numpy engine's 8.5 because rtol is now
    # relative to the deviation from the uniform state; the numpy engine had 5.6 times)
    assert pts[512]["stability_limited"]
    assert pts[512]["steps_per_period"][0] > 2 * pts[128]["steps_per_period"][0]
