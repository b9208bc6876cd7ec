"""Sweeps over several keys (issue 14 §3): the grid with seeds, on a dask
cluster or in local processes with the same results, resuming, the batches of a
point's seeds, and a progress bar over the whole grid."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from simulate.runs.ensemble import ensemble_batch
from simulate.runs.jobs import _chunks, most_members
from simulate.runs.sweep import run_sweep, sweep_batch
from simulate.scenes.reading import load_scene
from tests.simulate.runs.test_ensemble import index, simulate

pytestmark = pytest.mark.full(reason="sweeps through pools and stores")

# A cheap noisy scene: finite volumes, 32 points, two periods; the noise makes
# each seed a different run.
CHEAP = ['numerics.method="fd"', "numerics.n=32", "initial.noise_modes=8", "run.periods=2"]
VARY = {"tube.length": [1.5, 2.0, 2.5], "parameters.eps_c": [0.28, 0.3, 0.32]}
SEEDS = [0, 1]


def stamps(out):
    """Identity of every result file: a file rewritten (tmp + replace) changes it."""
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in out.glob("*.npz")}


def grid():
    """The 3 x 3 x 2 runs in sweep order (first key slowest, seeds fastest)."""
    return [
        (i, {"tube.length": length, "parameters.eps_c": eps_c}, seed)
        for i, (length, eps_c) in enumerate(
            (a, b) for a in VARY["tube.length"] for b in VARY["parameters.eps_c"]
        )
        for seed in SEEDS
    ]


def test_a_3x3x2_sweep_on_a_local_dask_cluster_equals_the_local_one(tmp_path):
    distributed = pytest.importorskip("distributed")
    remote, here = tmp_path / "remote", tmp_path / "here"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, protocol="tcp", dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        entries = run_sweep(
            "fig3", VARY, remote, seeds=SEEDS, overrides=CHEAP, scheduler=address, progress=False
        )
        # Resume on the cluster from the command line: two runs lost, only they rerun,
        # and the bar counts the whole grid from the 16 that are done.
        idx = index(remote)
        lost = {"point-0004-seed-00001", "point-0008-seed-00000"}
        idx["runs"] = [e for e in idx["runs"] if e["run"] not in lost]
        (remote / "index.json").write_text(json.dumps(idx))
        before = stamps(remote)
        args = ["sweep", "fig3", "-o", str(remote), "--scheduler", address, "--seeds", "2"]
        for key, values in VARY.items():
            args += ["--vary", f"{key}={','.join(map(str, values))}"]
        for item in CHEAP:
            args += ["--set", item]
        r = simulate(*args, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
    assert "18 ok, 0 failed of 18 runs" in r.stdout
    assert "16/18" in r.stderr and "18/18" in r.stderr and "Traceback" not in r.stderr
    after = stamps(remote)
    assert {n for n in after if after[n] != before.get(n)} == {f"{n}.npz" for n in lost}

    local = run_sweep("fig3", VARY, here, seeds=SEEDS, overrides=CHEAP, workers=2, progress=False)
    assert index(remote)["vary"] == index(here)["vary"] == VARY
    assert len(entries) == len(local) == 18
    for entry, other, (i, values, seed) in zip(entries, local, grid(), strict=True):
        assert entry["run"] == other["run"] == f"point-{i:04d}-seed-{seed:05d}"
        assert entry["status"] == "ok" and entry["seed"] == seed and entry["values"] == values
        sets = [f"tube.length={values['tube.length']}"]
        sets.append(f"parameters.eps_c={values['parameters.eps_c']}")
        scene = load_scene("fig3", [*CHEAP, *sets, f"initial.seed={seed}"])
        with np.load(remote / entry["file"]) as a, np.load(here / other["file"]) as b:
            meta = json.loads(str(a["meta"]))
            assert meta["scene"] == json.loads(json.dumps(scene.to_dict()))
            assert meta["seed"] == seed
            assert np.array_equal(a["t"], b["t"]), entry["run"]
            # A run shares its batch with other points (jobs.MIX_MEMBERS), and the
            # batches differ between the cluster (8 workers assumed), the local
            # pool (2) and the rerun: a member with its own values is its run
            # alone to round-off amplified by its step control, not bitwise
            # (test_batch: 1e-11 of max|eps| with the same steps).  1e-6 of the
            # scale is far below the tolerance (rtol 1e-5) and far above that.
            for name in ("eps", "c", "Q"):
                scale = np.abs(b[name] - b[name].mean()).max()
                assert np.allclose(a[name], b[name], rtol=0, atol=1e-6 * scale), (
                    entry["run"],
                    name,
                )
        mine, theirs = (
            {k: v for k, v in e["summary"].items() if k != "work"} for e in (entry, other)
        )
        # the numbers to the agreement above; the rest (pattern, status, ...) exactly
        numbers = {k for k, v in theirs.items() if type(v) in (int, float)}
        assert {k: mine[k] for k in numbers} == pytest.approx(
            {k: theirs[k] for k in numbers}, rel=1e-5, abs=1e-12
        )
        assert {k: v for k, v in mine.items() if k not in numbers} == {
            k: v for k, v in theirs.items() if k not in numbers
        }
    # the nine points are nine different runs, the two seeds of a point too
    eps = [np.load(here / e["file"])["eps"][-1] for e in local]
    assert not np.allclose(eps[0], eps[1]) and not np.allclose(eps[0], eps[2])


def test_the_progress_bar_counts_the_whole_grid(tmp_path):
    args = ["sweep", "fig3", "--vary", "tube.length=1.5,2", "--vary", "parameters.eps_c=0.28,0.3"]
    args += ["--seeds", "2", "-o", "out", "--workers", "2"]
    for item in CHEAP:
        args += ["--set", item]
    r = simulate(*args, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "0/8" in r.stderr and "8/8" in r.stderr and "/4 " not in r.stderr
    assert [e["values"] for e in index(tmp_path / "out")["runs"]][::2] == [
        {"tube.length": a, "parameters.eps_c": b} for a in (1.5, 2) for b in (0.28, 0.3)
    ]


def test_a_points_seeds_are_batched_together_when_points_keep_the_workers_busy():
    batch = sweep_batch("fig3", VARY, seeds=range(8), overrides=CHEAP)
    jobs = list(batch.jobs)
    # nine points of eight seeds on two workers: one batch per point, whole (a
    # batch of several points takes its slowest point's steps: jobs.MIX_MEMBERS)
    chunks = _chunks(batch, jobs, None, 2)
    assert [len(c) for c in chunks] == [8] * 9
    assert all(len({j.overrides for j in c}) == 1 for c in chunks)
    # one point on two workers: its seeds split over them (an ensemble's rule)
    one = [j for j in jobs if j.overrides == jobs[0].overrides]
    assert [len(c) for c in _chunks(batch, one, None, 2)] == [4, 4]
    # a large point in even batches (one compiled shape), none above MAX_MEMBERS
    many = [dataclasses.replace(one[0], run=f"r{i}", seed=i) for i in range(300)]
    assert [len(c) for c in _chunks(batch, many, None, 2)] == [30] * 10
    assert [len(c) for c in _chunks(batch, many[:33], None, 1)] == [17, 16]
    assert [j for c in _chunks(batch, many, None, 2) for j in c] == many
    # an explicit --members wins (the points ordered by their cost, seeds together)
    assert [len(c) for c in _chunks(batch, jobs, 3, 2)] == [3] * 24


@pytest.mark.parametrize(
    ("sets", "most"),
    [([], 8), (["numerics.n=128"], 16), (['tube.boundary="closed"'], 4), (["numerics.n=64"], 32)],
)
def test_default_batches_hold_at_most_4096_state_values(sets, most):
    """Fig 3 as shipped (fd, n = 256: 512 values a member) in batches of 8, where 30
    integrated 1.25-1.5 times slower per run (jobs.MEMBER_VALUES); a closed tube's
    n + 1 nodes make 514 values, so 4."""
    scene = load_scene("fig3", [*sets, "initial.noise_modes=16"])
    assert most_members(scene) == most
    batch = ensemble_batch("fig3", range(300), [*sets, "initial.noise_modes=16"])
    sizes = [len(c) for c in _chunks(batch, list(batch.jobs), None, 2)]
    # the fewest batches of at most `most`, even (jobs._even)
    assert sum(sizes) == 300 and len(sizes) == -(-300 // most) and max(sizes) - min(sizes) <= 1


def test_a_sweeps_small_points_share_batches():
    # nine points of two seeds differ in traced values only (length, eps_c and
    # with it the run's length): whole points merged into batches of up to 8
    batch = sweep_batch("fig3", VARY, seeds=range(2), overrides=CHEAP)
    jobs = list(batch.jobs)
    chunks = _chunks(batch, jobs, None, 2)
    assert [len(c) for c in chunks] == [8, 8, 2]
    order = [j for c in chunks for j in c]
    assert sorted(order, key=jobs.index) == jobs  # each job once
    changes = sum(a.overrides != b.overrides for a, b in zip(order, order[1:], strict=False))
    assert changes == 8  # a point's seeds stay together
    # ... ordered by t_end (n / L)^2: the shortest tubes (the most steps) last
    lengths = [dict(c[0].values)["tube.length"] for c in chunks]
    assert lengths == sorted(lengths, reverse=True)
    # never fewer batches than workers
    assert [len(c) for c in _chunks(batch, jobs[:8], None, 2)] == [4, 4]
    # what selects the program still splits: two grids, two groups
    rest = [item for item in CHEAP if not item.startswith("numerics.n=")]
    two = sweep_batch("fig3", {"numerics.n": [32, 48]}, seeds=range(2), overrides=rest)
    assert sorted(len(c) for c in _chunks(two, list(two.jobs), None, 2)) == [2, 2]
