"""Batched runs (:func:`simulate.runs.runner.run_many`) equal the runs made one by one.

Each member of a batch has its own step size and error control, so a batch
changes nothing but round-off: in the finite-volume solver the elliptic solve
is per member, and in the spectral one the Chebyshev iteration runs the count
of the batch's worst member (the others get a more accurate solve).  The
tolerance below is ten times the run's ``rtol``: a wrong member order, a
shared step size or a lost member shows at order one.

A batch of a sweep's points (members with their own parameters, length, save
times and cut-off) equals the points run alone to within the integration
tolerance, and a member that fails at its parameter value stops alone.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from simulate.engine.grids import BOUNDARIES, FDGrid
from simulate.engine.integrate import CHUNK
from simulate.engine.jaxconfig import jnp
from simulate.runs.runner import run, run_many, save_times, shared_key
from simulate.scenes.reading import load_scene

pytestmark = pytest.mark.full(reason="batched runs of many shapes and batch sizes")

QUICK = ["run.periods=4", "numerics.n=48", "initial.noise_modes=8", "numerics.rtol=1e-6"]


def _scenes(name, seeds, extra=()):
    return [load_scene(name, [*QUICK, *extra, f"initial.seed={s}"]) for s in seeds]


@pytest.mark.parametrize("method", ["fd", "spectral"])
def test_batch_equals_the_runs_one_by_one(method):
    scenes = _scenes("fig3", [0, 1, 2], [f'numerics.method="{method}"'])
    together = run_many(scenes)
    alone = [run(sc) for sc in scenes]
    for sc, res, one in zip(scenes, together, alone, strict=True):
        assert res.status == "ok" and res.scene.initial.seed == sc.initial.seed
        assert res.work["batch_size"] == 3
        # the member is the same run (the members differ from each other at 1e-1)
        assert np.abs(res.eps - one.eps).max() <= 1e-3 * np.abs(one.eps).max()
    assert np.abs(together[0].eps[-1] - together[1].eps[-1]).max() > 1e-2
    # ... and as accurate: against a reference 1e4 times tighter, the batched
    # member's error is that of the run alone (measured: FD identical steps;
    # spectral 92 against 101 steps, both errors ~3e-5 relative)
    ref = run(_scenes("fig3", [0], [f'numerics.method="{method}"', "numerics.rtol=1e-10"])[0])
    err_batch = np.abs(together[0].eps - ref.eps).max()
    err_alone = np.abs(alone[0].eps - ref.eps).max()
    assert err_batch <= 2 * err_alone + 1e-9


def test_growing_batch_equals_the_runs_one_by_one():
    """Grid doubling happens for the whole batch at once."""
    extra = [
        "growth.final_length=0.8",
        "growth.duration_periods=3",
        "run.periods=4",
        "numerics.n=16",
        "initial.noise_modes=4",
    ]
    scenes = _scenes("fig4_growth_closed", [3, 4], extra)
    together = run_many(scenes)
    for sc, res in zip(scenes, together, strict=True):
        alone = run(sc)
        assert res.eps.shape == alone.eps.shape and res.eps.shape[-1] > 16
        assert np.allclose(res.L, alone.L)
        assert np.abs(res.eps - alone.eps).max() <= 10 * sc.numerics.rtol


def test_a_failing_member_leaves_the_others_running():
    """kappa = 0 without the cubic term: nothing bounds the deformation, and the
    member with 100 times the noise pinches first (measured: about 990 s)."""
    extra = [
        'numerics.method="fd"',
        "numerics.n=128",
        "parameters.kappa=0",
        "effects.nonlinear_elasticity=false",
        "run.periods=13",
    ]
    big, small = (load_scene("fig3", [*extra, f"initial.noise={a}"]) for a in (0.01, 1e-4))
    res_big, res_small = run_many([big, small])
    assert res_big.status == "failed" and "radius" in res_big.message
    assert res_big.t[-1] < big.run.t_end_s
    assert res_small.status == "ok"
    assert res_small.t[-1] == pytest.approx(small.run.t_end_s)
    assert np.all(np.isfinite(res_small.eps))


def test_scenes_that_differ_in_what_a_batch_shares_are_refused():
    a = load_scene("fig3", QUICK)
    assert shared_key(a) == shared_key(load_scene("fig3", [*QUICK, "initial.seed=9"]))
    # traced values: a sweep's points share a batch
    for item in ("tube.length=3", "parameters.eps_c=0.28", "numerics.cutoff_fraction=0.5"):
        assert shared_key(a) == shared_key(load_scene("fig3", [*QUICK, item])), item
    # what selects the program, or the frame count, does not
    for item in ("numerics.n=64", 'numerics.stepper="bs32"', "run.periods=5"):
        b = load_scene("fig3", [*QUICK, item])
        assert shared_key(a) != shared_key(b), item
    with pytest.raises(ValueError, match=r"scenes 0 and 1 differ in numerics\.n,"):
        run_many([a, load_scene("fig3", [*QUICK, "numerics.n=64"])])
    # a growing tube: its length and run stay shared (the grid doubles for all at once)
    grow = ["growth.final_length=0.8", "growth.duration_periods=3", "numerics.n=16"]
    g = load_scene("fig4_growth_closed", grow)
    with pytest.raises(ValueError, match=r"differ in .*tube\.length_m"):
        run_many([g, load_scene("fig4_growth_closed", [*grow, "tube.length_m=0.002"])])


def test_a_projection_that_removes_nothing_is_the_identity(rng):
    # A batch's finite-volume grid projects every member when any member's cut
    # removes a mode; for the others (k_cut above every mode) that is an FFT
    # round trip: the identity to round-off (measured: 4e-16 to 5e-16 relative).
    L = 0.0142
    for boundary in BOUNDARIES:
        grid = FDGrid(48, boundary=boundary, k_cut=1e9, cutoff=True)
        assert not grid.removes_modes(L, grid.k_cut)
        f = rng.standard_normal((2, grid.size))
        if grid.fixed_left:
            f[:, 0] = 0.0
        if grid.fixed_right:
            f[:, -1] = 0.0
        out = np.asarray(grid.project(jnp.asarray(f), L))
        assert np.abs(out - f).max() <= 1e-14 * np.abs(f).max(), boundary
        off = dataclasses.replace(grid, cutoff=False)
        np.testing.assert_array_equal(np.asarray(off.project(jnp.asarray(f), L)), f)


#: The members of a sweep's batch: the fig3 tube at n = 48 with other values of
#: what is traced.  ``cut``: its own cut-off removes modes 23 and 24 (the others'
#: removes none, so the batch projects all three); ``long``: another parameter
#: value, tube length and save times (41 frames, as the others); ``pinch``:
#: kappa = 0 leaves nothing to bound the deformation, and with 5 times the noise
#: its radius reaches zero (measured: at 455 s of its 1300).
MEMBERS = {
    "long": ["parameters.eps_c=0.28", "tube.length=2.2", "run.t_end_s=300", "run.save_every_s=7.5"],
    "cut": ["numerics.cutoff_fraction=0.4", "initial.seed=1"],
    "pinch": ["parameters.kappa=0", "initial.noise=0.05", "run.t_end_s=1300"]
    + ["run.save_every_s=32.5"],
}


@pytest.fixture(scope="module")
def sweep_batch():
    def scene(extra):
        own_end = any(item.startswith("run.t_end_s") for item in extra)
        return load_scene("fig3", [*(QUICK[1:] if own_end else QUICK), *extra])

    scenes = {name: scene(extra) for name, extra in MEMBERS.items()}
    return scenes, dict(zip(scenes, run_many(list(scenes.values())), strict=True))


def test_a_batch_of_a_sweeps_points_equals_the_points_run_alone(sweep_batch):
    scenes, together = sweep_batch
    assert len({shared_key(sc) for sc in scenes.values()}) == 1
    assert len({len(save_times(sc)) for sc in scenes.values()}) == 1
    assert len({tuple(save_times(sc)) for sc in scenes.values()}) == 3
    for name in ("long", "cut"):
        sc, res = scenes[name], together[name]
        one = run(sc)
        assert res.status == "ok" and res.work["batch_size"] == 3
        np.testing.assert_array_equal(res.t, save_times(sc))  # its own save times
        np.testing.assert_array_equal(res.L, one.L)
        # Not bitwise: the batch projects every member (round-off, above) and its
        # vectorised arithmetic rounds differently, and each member's own step
        # control then takes its own steps.  Both are solutions to within the
        # tolerance: the global error of these runs at rtol 1e-6 is ~1e-5 of
        # max|eps| (test_batch_equals_the_runs_one_by_one), so 1e-3 of max|eps|
        # has a margin of 100 while a wrong parameter, length or time (the
        # members differ at order one) fails it.  Measured: 1e-11 and 9e-11 of
        # max|eps|, the same steps.
        assert np.abs(res.eps - one.eps).max() <= 1e-3 * np.abs(one.eps).max(), name
        assert abs(res.work["steps"] - one.work["steps"]) <= 2, name
    assert np.abs(together["long"].eps[-1]).max() > 1e-3  # not a trivial (decayed) run


def test_a_member_failing_at_its_parameter_value_stops_alone(sweep_batch):
    scenes, together = sweep_batch
    res = together["pinch"]
    assert res.status == "failed"
    assert res.message.startswith("radius reached zero (a < 0.001 a*) at z = ")
    assert "\n" not in res.message
    assert res.t[-1] < scenes["pinch"].run.t_end_s
    for name in ("long", "cut"):  # the others ran to their own end
        assert together[name].status == "ok"
        assert together[name].t[-1] == pytest.approx(scenes[name].run.t_end_s)
        assert np.isfinite(together[name].eps).all()


def _without_work(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k != "work"}


def test_a_flux_window_skips_the_early_fluxes_and_changes_nothing_else():
    # 300 frames in chunks of 64; the window is the summary's last 10 periods (3
    # asked for is raised to them), inside the fourth and fifth chunks, so the
    # first three skip the flux program (what an ensemble storing last:K asks for)
    extra = [*QUICK[1:], "run.periods=30"]
    scenes = [load_scene("fig3", [*extra, f"initial.seed={s}"]) for s in (0, 1)]
    full, part = run_many(scenes), run_many(scenes, flux_periods=3)
    for sc, a, b in zip(scenes, full, part, strict=True):
        assert a.status == b.status == "ok"
        for name in ("t", "eps", "c", "L"):
            np.testing.assert_array_equal(getattr(b, name), getattr(a, name))
        window = a.t >= a.t[-1] - 10 * sc.period_s - (a.t[1] - a.t[0])
        np.testing.assert_array_equal(b.Q[window], a.Q[window])
        assert np.isfinite(a.Q).all() and np.isnan(b.Q[: 3 * CHUNK]).all()
        assert _without_work(b.summary()) == _without_work(a.summary())
        assert b.work["steps"] == a.work["steps"]


def test_a_member_that_stops_early_has_its_last_fluxes_computed_afterwards():
    # the pinch stops near t = 900 s, long before the window of a 20000 s run
    pinch = load_scene("fig3", [*QUICK[1:], *MEMBERS["pinch"][:2], "run.t_end_s=20000"])
    (a,) = run_many([pinch])
    (b,) = run_many([pinch], flux_periods=10)
    assert a.status == b.status == "failed" and a.t[-1] < 2000
    np.testing.assert_array_equal(b.eps, a.eps)
    tail = b.t >= b.t[-1] - 10 * pinch.period_s - (b.t[1] - b.t[0])
    assert np.isfinite(b.Q[tail]).all()
    np.testing.assert_allclose(b.Q[tail], a.Q[tail], rtol=1e-10, atol=1e-12 * np.abs(a.Q).max())
    # the fluxes come from another program (rounding ~1e-16 of Q); the net flow is
    # a mean of Q that cancels, so its bound is on the scale of the oscillatory flow
    sa, sb = _without_work(a.summary()), _without_work(b.summary())
    assert sa.keys() == sb.keys()
    scale = 1e-9 * abs(sa["osc_flow_m3_per_s"])
    for key, value in sa.items():
        if isinstance(value, float):
            assert sb[key] == pytest.approx(value, rel=1e-9, abs=scale), key
        else:
            assert sb[key] == value, key
