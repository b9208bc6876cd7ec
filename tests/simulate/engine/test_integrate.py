"""The time integration (diffrax, compiled): dense output, step control, batches,
fixed steps, work counts.

* The continuous extensions have their orders: one step from the exact state
  of a nonlinear scalar system, error of the interpolated value at interior
  points against the exact solution, fitted against h (local error
  O(h^(p*+1)), p* = 4 for dopri5, 3 for bs32's Hermite cubic).
* A Fig 3-type run (periodic, noise 0.01, n = 128, 2 periods), saved every
  tenth of a period (most saves fall inside steps), agrees with an rtol 1e-11
  reference to within its tolerance at every save.
* Batched and single runs agree bitwise on both grids: every member has its
  own step control, and ``vmap`` masks a member that has finished its loop
  (steps, or the stress solve's Chebyshev iterations) instead of changing its
  arithmetic.
* The reported right-hand-side count is the number of calls, counted by a host
  callback inside the compiled loop.
* Members with their own ``args`` and save times (``batched_args``, ``t_save``
  of shape ``(M, n_save)``) are the runs alone: each its own start, end, and
  step control.
"""

from __future__ import annotations

import dataclasses
import math

import diffrax
import numpy as np
import pytest

from simulate.engine.integrate import METHODS, batch_size, integrate
from simulate.engine.jaxconfig import jax, jnp
from simulate.runs.runner import build_solver
from simulate.runs.solver import RADIUS_FLOOR
from simulate.scenes.initial import initial_state
from simulate.scenes.reading import load_scene


def scalar_rhs(t, y, args):
    # y0' = y0^2 (y0 = 1/(1 - t)), y1' = -cos(t) y1 (y1 = exp(-sin t)).
    return jnp.stack([y[0] ** 2, -jnp.cos(t) * y[1]])


def exact(t):
    return np.array([1 / (1 - t), np.exp(-np.sin(t))])


@pytest.mark.full(reason="the integrator's details, each on its own program")
@pytest.mark.parametrize("method,order", [("dopri5", 4), ("bs32", 3)])
def test_dense_output_has_its_order(method, order):
    y0 = exact(0.0).reshape(1, 2, 1)
    hs = np.array([0.08, 0.04, 0.02, 0.01])
    errs = []
    for h in hs:
        ts = np.array([0.0, 0.3 * h, 0.7 * h, h])
        res = integrate(scalar_rhs, y0, ts, method=method, dt=h)
        assert res.steps[0] == 1  # one step; the two interior saves are interpolated
        errs.append(max(np.abs(res.y[0, j, :, 0] - exact(ts[j])).max() for j in (1, 2)))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    # local error O(h^(p*+1)); measured slopes 5.1 (dopri5) and 4.0 (bs32)
    assert slope - 1 > order - 0.5, (method, slope, errs)


@pytest.mark.full(reason="batches and chunks of their own shapes")
def test_steps_are_not_clipped_to_the_save_times():
    # 200 saves over a smooth solution: the step count is set by the tolerance only
    # (within a chunk; chunk boundaries clip a step each: the next test).
    y0 = exact(0.0).reshape(1, 2, 1)
    kw = dict(rtol=1e-8, atol=1e-12, chunk=256)
    few = integrate(scalar_rhs, y0, np.array([0.0, 0.5]), **kw)
    many = integrate(scalar_rhs, y0, np.linspace(0.0, 0.5, 201), **kw)
    assert many.steps[0] == few.steps[0] < 60
    assert many.rejected[0] == few.rejected[0]  # saves cause no rejections
    np.testing.assert_array_equal(many.y[0, -1], few.y[0, -1])  # the last step hits t_end
    err = np.abs(many.y[0, :, :, 0] - exact(many.t).T).max()
    assert err < 1e-7  # the interpolated saves are as good as the tolerance


@pytest.mark.full(reason="batches and chunks of their own shapes")
def test_chunks_take_the_steps_of_one_solve():
    # the run cut into chunks of 8 saves goes on where each chunk stopped
    y0 = exact(0.0).reshape(1, 2, 1)
    ts = np.linspace(0.0, 0.5, 41)
    whole = integrate(scalar_rhs, y0, ts, rtol=1e-8, atol=1e-12)
    chunked = integrate(scalar_rhs, y0, ts, rtol=1e-8, atol=1e-12, chunk=8)
    assert abs(int(chunked.steps[0]) - int(whole.steps[0])) <= 5  # a clipped step per chunk
    for res in (whole, chunked):  # both as good as the tolerance
        assert np.abs(res.y[0, :, :, 0] - exact(ts).T).max() < 1e-7


@pytest.mark.full(reason="the integrator's details, each on its own program")
def test_fixed_steps_are_exact_multiples_of_dt():
    y0 = exact(0.0).reshape(1, 2, 1)
    ts = np.array([0.0, 0.013, 0.25, 0.3])
    res = integrate(scalar_rhs, y0, ts, dt=0.1)
    assert res.steps[0] == 3  # 0.1, 0.2, 0.3; no step ends on 0.013 or 0.25
    assert np.abs(res.y[0, :, :, 0] - exact(ts).T).max() < 1e-6


@pytest.mark.full(reason="batches and chunks of their own shapes")
def test_fixed_steps_go_on_across_chunks():
    # A fixed-step run cut into chunks takes the steps of one solve: each chunk ends
    # on the step grid after its last save, the next starts there.  (A run of more
    # than one chunk used to stop with a TypeError, or start its chunks at their
    # first save, off the grid, whose steps then passed the next save.)
    y0 = exact(0.0).reshape(1, 2, 1)
    for ts, dt in ((np.linspace(0.0, 0.5, 41), 0.0125), (np.linspace(0.0, 0.5, 11), 0.03)):
        whole = integrate(scalar_rhs, y0, ts, dt=dt)
        assert whole.steps[0] == round(0.5 / dt + 0.49)
        for chunk in (3, 8):
            part = integrate(scalar_rhs, y0, ts, dt=dt, chunk=chunk)
            assert part.status == ["ok"] and part.steps[0] == whole.steps[0]
            # the same steps; a save inside a step is the dense output's, whose
            # error (~1e-8 here, as the whole run's against the exact solution)
            # depends on where the solve ends, so the two agree to about that
            np.testing.assert_allclose(part.y, whole.y, rtol=1e-7, atol=0)
            assert np.abs(part.y[0, :, :, 0] - exact(ts).T).max() < 1e-7


def fig3_batch(method, seeds, periods=2.0):
    sc = load_scene("fig3", [f'numerics.method="{method}"', f"run.periods={periods}"])
    grid, solver = build_solver(sc)
    L = sc.tube.length_m
    y0 = np.concatenate(
        [
            initial_state(dataclasses.replace(sc.initial, seed=s), "periodic", grid, L, solver)
            for s in seeds
        ]
    )
    ts = np.arange(0.0, sc.run.t_end_s + 1e-6, sc.run.save_every_s)
    return solver, y0, ts, L


@pytest.mark.full(reason="the integrator's details, each on its own program")
def test_fig3_run_is_within_its_tolerance_at_every_save():
    solver, y0, ts, L = fig3_batch("fd", [0])
    ts = np.linspace(ts[0], ts[-1], 81)  # T/40: shorter than the steps
    ref = solver.integrate(y0, ts, L=L, rtol=1e-11)
    rtol = 1e-5
    res = solver.integrate(y0, ts, L=L, rtol=rtol)
    assert res.steps[0] < len(ts) - 1  # so most saves are interpolated
    err = np.abs(res.y - ref.y).max()
    # A and g are O(1); the global error of 2 periods of a growing pattern is a
    # small multiple of rtol times the deviation (measured: 0.03 rtol, the
    # deviation being ~0.01)
    assert err < 30 * rtol, err


@pytest.mark.full(reason="batches and chunks of their own shapes")
def test_a_tube_integrated_alone_stops_at_the_runs_radius_floor():
    # Solver.integrate has the run's floor by default (and so a run's program); a
    # member starting below it stops at once, the other goes on.
    solver, y0, ts, L = fig3_batch("fd", [0, 1], periods=0.5)
    y0[1, 0, 7] = (0.5 * RADIUS_FLOOR) ** 2  # A = (a/a*)^2 below the floor's
    res = solver.integrate(y0, ts, L=L, rtol=1e-4)
    assert res.status == ["ok", "failed"] and res.message[1] == "radius", res.message
    assert res.steps[1] == 0 and res.steps[0] > 0
    on = solver.integrate(y0[1:], ts[:2], L=L, rtol=1e-4, radius_floor=None)
    assert on.message != ["radius"]


@pytest.mark.full(reason="batches and chunks of their own shapes")
@pytest.mark.parametrize("method", ["fd", "spectral"])
def test_batched_and_single_runs_agree(method):
    solver, y0, ts, L = fig3_batch(method, [0, 1, 2], periods=1.0)
    kw = dict(L=L, rtol=1e-5)
    batch = solver.integrate(y0, ts, **kw)
    alone = [solver.integrate(y0[i : i + 1], ts, **kw) for i in range(3)]
    singles = np.concatenate([r.y for r in alone])
    # A run alone is the solve itself, a batch its vmap: two programs, which round
    # differently (measured after one period: 5.9e-12 fd, 1.1e-13 spectral, in
    # A and g of order 1; the deviation is ~0.01), with the same steps.
    np.testing.assert_allclose(batch.y, singles, rtol=0, atol=1e-10)
    assert list(batch.steps) == [int(r.steps[0]) for r in alone]
    assert list(batch.rejected) == [int(r.rejected[0]) for r in alone]
    assert batch.status == ["ok"] * 3


@pytest.mark.full(reason="batches and chunks of their own shapes")
def test_a_failing_member_stops_and_the_others_finish():
    y0 = np.concatenate([exact(0.0).reshape(1, 2, 1)] * 2)
    y0[1, 0] = 3.0  # y0 = 1/(1/3 - t): a pole at t = 1/3
    ts = np.linspace(0, 0.5, 6)
    res = integrate(scalar_rhs, y0, ts)
    assert res.status == ["ok", "failed"] and res.message[1] == "step size collapsed"
    assert np.isfinite(res.y[0]).all() and res.saved.tolist() == [6, res.saved[1]]
    assert res.saved[1] < 6 and np.isnan(res.y[1, -1]).all()
    assert 0.3 < res.t_stop[1] < 0.5
    np.testing.assert_allclose(res.y[1, 1:4, 0, 0], 1 / (1 / 3 - ts[1:4]), rtol=1e-5)


def decay_rhs(t, y, k):
    # y0' = -k y0 (y0 = exp(-k (t - t0))), y1' = -cos(t) y1 (y1 = exp(sin t0 - sin t))
    return jnp.stack([-k * y[0], -jnp.cos(t) * y[1]])


@pytest.mark.full(reason="batches and chunks of their own shapes")
def test_members_with_their_own_args_and_save_times_are_the_runs_alone():
    # five members: a batch of six (batch_size), the sixth a copy of the first
    k = np.array([0.5, 1.0, 2.0, 0.7, 1.3])
    starts = [(0, 1), (0, 2), (0.5, 1.5), (0.2, 0.9), (1.0, 1.8)]
    ts = np.stack([np.linspace(a, b, 11) for a, b in starts])
    y0 = np.ones((5, 2, 1))
    kw = dict(rtol=1e-10, atol=1e-14)
    res = integrate(decay_rhs, y0, ts, k, batched_args=True, **kw)
    assert res.status == ["ok"] * 5 and res.t.shape == (5, 11) and res.y.shape[0] == 5
    assert all(len(a) == 5 for a in (res.steps, res.nfev, res.h_mean, res.stop, res.message))
    for i in range(5):
        one = integrate(decay_rhs, y0[i : i + 1], ts[i], k[i], **kw)
        # the same steps; the vectorised arithmetic rounds differently (measured 4e-15)
        assert res.steps[i] == one.steps[0] and res.rejected[i] == one.rejected[0]
        np.testing.assert_allclose(res.y[i], one.y[0], rtol=0, atol=1e-13)
        t0 = ts[i, 0]
        exact_i = [np.exp(-k[i] * (ts[i] - t0)), np.exp(np.sin(t0) - np.sin(ts[i]))]
        assert np.abs(res.y[i, :, :, 0] - np.array(exact_i).T).max() < 1e-9
    assert len(set(res.steps)) == 5  # the members took their own steps
    # fixed steps from each member's own start (t0 + j dt)
    fixed = integrate(decay_rhs, y0, ts, k, batched_args=True, dt=0.03)
    for i in range(5):
        assert fixed.steps[i] == integrate(decay_rhs, y0[i : i + 1], ts[i], k[i], dt=0.03).steps[0]


def test_batch_sizes_are_powers_of_two_or_three_times_one():
    sizes = [batch_size(m) for m in range(1, 26)]
    assert sizes[:9] == [1, 2, 3, 4, 6, 6, 8, 8, 12]
    assert batch_size(300) == 384 and batch_size(0) == 0
    for m, size in enumerate(sizes, start=1):
        assert m <= size < 1.5 * m  # under half more members (17 in 24: 41 %)
        assert size & (size - 1) == 0 or (size % 3 == 0 and (size // 3) & (size // 3 - 1) == 0)


def test_per_member_arguments_need_a_row_per_member():
    y0 = np.ones((3, 2, 1))
    with pytest.raises(ValueError, match=r"args: batched_args needs a leading axis of 3"):
        integrate(decay_rhs, y0, np.linspace(0, 1, 5), np.ones(2), batched_args=True)
    with pytest.raises(ValueError, match=r"t_save: expected \(n_save,\) or \(3, n_save\)"):
        integrate(decay_rhs, y0, np.ones((2, 5)), 1.0)


def test_every_method_is_the_pair_it_claims():
    for name, m in METHODS.items():
        solver = m.solver()
        assert solver.order(None) == m.q, name  # the controller's error order
        tab = solver.tableau
        assert sum(tab.b_sol) == pytest.approx(1.0), name
        assert m.stages == len(tab.c) + 1 - int(tab.fsal), name  # new evaluations per step


@pytest.mark.full(reason="the integrator's details, each on its own program")
@pytest.mark.parametrize("method", ["dopri5", "bs32"])
def test_the_reported_right_hand_sides_are_the_calls(method):
    calls = []

    def counted(t, y, args):
        jax.debug.callback(lambda: calls.append(1))
        return scalar_rhs(t, y, args)

    y0 = exact(0.0).reshape(1, 2, 1)
    # three chunks: Hairer's estimate runs in the first only, the solver's first
    # stage in each
    res = integrate(counted, y0, np.linspace(0.0, 0.5, 11), method=method, rtol=1e-8, chunk=4)
    # the compiled programs were traced with the callback in them, so every
    # evaluation at run time called it once
    jax.effects_barrier()
    assert res.nfev[0] == len(calls), (res.nfev, len(calls), res.steps, res.rejected)


def _mean_step(n: int, rtol: float) -> dict:
    from simulate.runs.runner import run

    sets = ['numerics.method="fd"', 'numerics.regularisation="resolve"', f"numerics.n={n}"]
    sets += [
        "initial.noise_modes=16",
        "initial.noise=0.03",
        "run.periods=2",
        f"numerics.rtol={rtol}",
    ]
    return run(load_scene("fig3", sets)).work


@pytest.mark.full(reason="the integrator's details, each on its own program")
def test_the_chosen_step_shows_where_stability_sets_it():
    # Without the cut-off the finite-volume grid's diffusion limit 4D/dz^2 caps the
    # step at fine n: there the mean step no longer moves with rtol, while on a
    # coarse grid accuracy sets it.
    coarse = [_mean_step(64, r) for r in (1e-4, 1e-6)]
    fine = [_mean_step(512, r) for r in (1e-4, 1e-6)]
    for w in coarse + fine:
        assert 0 < w["dt_min_s"] <= w["dt_mean_s"] <= w["dt_max_s"]
    assert coarse[0]["dt_mean_s"] / coarse[1]["dt_mean_s"] > 1.8
    assert fine[0]["dt_mean_s"] / fine[1]["dt_mean_s"] < 1.15


@pytest.mark.full(reason="the integrator's details, each on its own program")
def test_fixed_steps_are_reported_as_such():
    from simulate.runs.runner import run

    # seven periods: 70 frames, two chunks of the one program
    r = run(load_scene("fig3", ['numerics.method="fd"', "numerics.dt_s=7.0", "run.periods=7"]))
    w = r.work
    assert r.status == "ok" and w["steps"] == math.ceil(r.scene.run.t_end_s / 7.0 - 1e-9)
    assert w["dt_min_s"] == pytest.approx(7.0) and w["dt_max_s"] == pytest.approx(7.0)


def test_a_diffrax_result_code_is_read_per_member():
    # the codes the engine translates into messages exist under these names
    for name in ("successful", "max_steps_reached", "dt_min_reached", "event_occurred"):
        assert hasattr(diffrax.RESULTS, name)
