"""Batched runs (:func:`simulate.runs.runner.run_many`) equal the runs made one by one.

Each member of a batch has its own step size and error control, so a batch
changes nothing but round-off: in the finite-volume solver the elliptic solve
is per member, and in the spectral one the Chebyshev iteration runs the count
of the batch's worst member (the others get a more accurate solve).  The
tolerance below is ten times the run's ``rtol``: a wrong member order, a
shared step size or a lost member shows at order one.
"""

from __future__ import annotations

import numpy as np
import pytest

from simulate.runs.runner import batch_key, run, run_many
from simulate.scenes.reading import load_scene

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


def test_scenes_that_differ_beyond_initial_are_refused():
    a, b = load_scene("fig3", QUICK), load_scene("fig3", [*QUICK, "tube.length=3"])
    assert batch_key(a) != batch_key(b)
    assert batch_key(a) == batch_key(load_scene("fig3", [*QUICK, "initial.seed=9"]))
    with pytest.raises(ValueError, match="more than \\[initial\\]"):
        run_many([a, b])
