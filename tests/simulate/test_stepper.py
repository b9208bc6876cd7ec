"""The stepper: dense output, step control, batches, fixed steps.

* The continuous extensions have their orders: one step from the exact state
  of a nonlinear scalar system, error of the interpolated value at interior
  points against the exact solution, fitted against h (local error
  O(h^(p*+1)), p* = 4 for dopri5, 3 for bs32's Hermite cubic).
* A Fig 3-type run (periodic, noise 0.01, n = 128, 2 periods), saved every
  tenth of a period (most saves fall inside steps), agrees with an rtol 1e-11
  reference to within its tolerance at every save.
* Batched and single runs agree: bitwise for finite differences (every member
  has its own step control; the arithmetic is per member), to the elliptic
  tolerance for the spectral grid (its CG iterates until every member of the
  batch has converged, so members of a batch get a few extra iterations).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from simulate.initial import initial_state
from simulate.run import build_solver
from simulate.scene import load_scene
from simulate.stepper import TABLEAUX, integrate


def scalar_rhs(t, y, L):
    # y0' = y0^2 (y0 = 1/(1 - t)), y1' = -cos(t) y1 (y1 = exp(-sin t)).
    out = np.empty_like(y)
    out[:, 0] = y[:, 0] ** 2
    out[:, 1] = -np.cos(t)[:, None] * y[:, 1]
    return out


def exact(t):
    return np.array([1 / (1 - t), np.exp(-np.sin(t))])


def one_length(t):
    return np.ones((len(t), 1))


@pytest.mark.parametrize("method,order", [("dopri5", 4), ("bs32", 3)])
def test_dense_output_has_its_order(method, order):
    y0 = exact(0.0).reshape(1, 2, 1)
    hs = np.array([0.08, 0.04, 0.02, 0.01])
    errs = []
    for h in hs:
        ts = np.array([0.0, 0.3 * h, 0.7 * h, h])
        res = integrate(scalar_rhs, y0, ts, length=one_length, method=method, dt=h)
        assert res.stats.steps[0] == 1  # one step; the two interior saves are interpolated
        errs.append(max(np.abs(res.y[0, j, :, 0] - exact(ts[j])).max() for j in (1, 2)))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    # local error O(h^(p*+1)); measured slopes 5.0 (dopri5) and 4.0 (bs32)
    assert slope - 1 > order - 0.5, (method, slope, errs)


def test_steps_are_not_clipped_to_the_save_times():
    # 200 saves over a smooth solution: the step count is set by the tolerance only.
    y0 = exact(0.0).reshape(1, 2, 1)
    kw = dict(length=one_length, rtol=1e-8, atol=1e-12)
    few = integrate(scalar_rhs, y0, np.array([0.0, 0.5]), **kw)
    many = integrate(scalar_rhs, y0, np.linspace(0.0, 0.5, 201), **kw)
    assert many.stats.steps[0] == few.stats.steps[0] < 60
    assert many.stats.rejected[0] == 0
    np.testing.assert_array_equal(many.y[0, -1], few.y[0, -1])  # the last step hits t_end
    err = np.abs(many.y[0, :, :, 0] - exact(many.t).T).max()
    assert err < 1e-7  # the interpolated saves are as good as the tolerance


def test_fixed_steps_are_exact_multiples_of_dt():
    y0 = exact(0.0).reshape(1, 2, 1)
    ts = np.array([0.0, 0.013, 0.25, 0.3])
    res = integrate(scalar_rhs, y0, ts, length=one_length, dt=0.1)
    assert res.stats.steps[0] == 3  # 0.1, 0.2, 0.3; no step ends on 0.013 or 0.25
    assert np.abs(res.y[0, :, :, 0] - exact(ts).T).max() < 1e-6


def fig3_batch(method, seeds, periods=2.0):
    sc = load_scene("fig3", [f'numerics.method="{method}"', f"run.periods={periods}"])
    grid, rhs = build_solver(sc)
    L = sc.tube.length_m
    y0 = np.concatenate(
        [
            initial_state(dataclasses.replace(sc.initial, seed=s), "periodic", grid, L, rhs)
            for s in seeds
        ]
    )
    ts = np.arange(0.0, sc.run.t_end_s + 1e-6, sc.run.save_every_s)
    return rhs, y0, ts, lambda t: np.full((len(t), 1), L)


def test_fig3_run_is_within_its_tolerance_at_every_save():
    rhs, y0, ts, length = fig3_batch("fd", [0])
    ref = integrate(rhs, y0, ts, length=length, rtol=1e-11, atol=1e-14)
    rtol = 1e-5
    res = integrate(rhs, y0, ts, length=length, rtol=rtol, atol=rtol * 1e-3)
    assert res.stats.steps[0] < len(ts) - 1  # so most saves are interpolated
    err = np.abs(res.y - ref.y).max()
    # A and g are O(1); the global error of 2 periods of a growing pattern is
    # a small multiple of rtol (measured 12.7 rtol at rtol 1e-5, 8.3 at 1e-6).
    assert err < 30 * rtol, err


@pytest.mark.parametrize("method,tol", [("fd", 0.0), ("spectral", 1e-5)])
def test_batched_and_single_runs_agree(method, tol):
    rhs, y0, ts, length = fig3_batch(method, [0, 1, 2], periods=1.0)
    kw = dict(length=length, rtol=1e-5, atol=1e-8)
    batch = integrate(rhs, y0, ts, **kw)
    singles = np.concatenate([integrate(rhs, y0[i : i + 1], ts, **kw).y for i in range(3)])
    # measured: 0 (fd) and 1.2e-6 (spectral, 2 periods)
    assert np.abs(batch.y - singles).max() <= tol
    assert batch.status == ["ok"] * 3


def test_a_failing_member_leaves_the_batch_and_the_others_finish():
    y0 = np.concatenate([exact(0.0).reshape(1, 2, 1)] * 2)

    def check(t, y):
        return ["too big" if yi[0, 0] > 1.5 else None for yi in y]

    def rhs(t, y, L):
        out = scalar_rhs(t, y, L)
        out[1:] *= 3.0  # the second member runs three times as fast towards the pole
        return out

    res = integrate(rhs, y0, np.linspace(0, 0.3, 4), length=one_length, check=check)
    assert res.status == ["ok", "failed"] and res.message[1] == "too big"
    assert np.isfinite(res.y[0]).all() and res.saved.tolist() == [4, res.saved[1]]
    assert res.saved[1] < 4 and np.isnan(res.y[1, -1]).all()


def test_every_tableau_has_consistent_weights():
    for tab in TABLEAUX.values():
        assert sum(tab.b) == pytest.approx(1.0) and sum(tab.b_hat) == pytest.approx(1.0)
        if tab.dense is not None:  # Shampine's extension: d sums to zero
            assert sum(tab.dense) == pytest.approx(0.0, abs=1e-12)


def _mean_step(n: int, rtol: float) -> dict:
    from simulate.run import run
    from simulate.scene import load_scene

    sets = ['numerics.method="fd"', 'numerics.regularisation="resolve"', f"numerics.n={n}"]
    sets += [
        "initial.noise_modes=16",
        "initial.noise=0.03",
        "run.periods=2",
        f"numerics.rtol={rtol}",
    ]
    return run(load_scene("fig3", sets)).work


def test_the_chosen_step_shows_where_stability_sets_it():
    # Without the cut-off the finite-volume grid's diffusion limit 4D/dz^2 caps the
    # step at fine n: there the mean step no longer moves with rtol (measured: n = 512,
    # 2.01 s against 1.94 s), while on a coarse grid accuracy sets it (n = 64: 13.1 s
    # against 6.0 s).
    coarse = [_mean_step(64, r) for r in (1e-4, 1e-6)]
    fine = [_mean_step(512, r) for r in (1e-4, 1e-6)]
    for w in coarse + fine:
        assert 0 < w["dt_min_s"] <= w["dt_mean_s"] <= w["dt_max_s"]
    assert coarse[0]["dt_mean_s"] / coarse[1]["dt_mean_s"] > 1.8
    assert fine[0]["dt_mean_s"] / fine[1]["dt_mean_s"] < 1.15


def test_fixed_steps_are_reported_as_such():
    from simulate.run import run
    from simulate.scene import load_scene

    w = run(load_scene("fig3", ['numerics.method="fd"', "numerics.dt_s=7.0", "run.periods=1"])).work
    assert w["dt_min_s"] == pytest.approx(7.0) and w["dt_max_s"] == pytest.approx(7.0)
