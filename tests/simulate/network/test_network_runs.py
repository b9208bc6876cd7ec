"""Network runs through the public API: a run, its file and picture, and batches
of networks that share one compiled program."""

from __future__ import annotations

import numpy as np
import pytest

import simulate
from simulate.runs.runner import run_many
from simulate.scenes.reading import SCENES_DIR, load_scene

RANDOM = """
[network]
generator = "random"
points = 10
size = 2.0
seed = 0
radius_spread = 0.2
[run]
periods = 3
"""


@pytest.fixture
def star(tmp_path):
    """The shipped star (three tubes of unequal radii), 4 periods, as a scene file."""
    path = tmp_path / "star.toml"
    path.write_text((SCENES_DIR / "star.toml").read_text().replace("periods = 60", "periods = 4"))
    return path


def test_a_network_run_is_saved_loaded_and_drawn(star, tmp_path):
    r = simulate.run(star)
    rec = r.record
    net = rec.scene.network
    assert rec.eps.shape == (len(rec.t), sum(rec.scene.numerics.cells) - net.n_edges)
    assert rec.node_eps.shape == (len(rec.t), net.n_nodes)
    assert list(np.bincount(rec.edge)) == [n - 1 for n in rec.scene.numerics.cells]
    assert abs(r.summary["volume_drift"]) < 1e-13
    path = r.save(tmp_path / "star.npz")
    again = simulate.load_result(path)
    assert again.record.scene.to_dict() == rec.scene.to_dict()
    np.testing.assert_array_equal(again.record.node_eps, rec.node_eps)
    np.testing.assert_array_equal(again.record.edge, rec.edge)
    assert again.summary["period_s"] == r.summary["period_s"]
    r.plot(tmp_path / "star.png")
    assert (tmp_path / "star.png").stat().st_size > 10_000


@pytest.mark.full(reason="two runs")
def test_a_run_continues_from_its_file(star, tmp_path):
    first = simulate.run(star)
    path = first.save(tmp_path / "first.npz")
    second = simulate.run(star, {"initial.state": str(path), "run.periods": 1})
    np.testing.assert_allclose(second.record.eps[0], first.record.eps[-1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(second.record.node_eps[0], first.record.node_eps[-1], atol=1e-15)


@pytest.mark.full(reason="batched network runs")
def test_networks_of_one_padded_shape_share_a_program_and_batch(tmp_path):
    path = tmp_path / "random.toml"
    path.write_text(RANDOM)
    scenes = [load_scene(path, [f"network.seed={s}"]) for s in (1, 2)]
    assert scenes[0].network != scenes[1].network
    alone = [run_many([sc])[0] for sc in scenes]
    # the second network ran the first one's compiled program
    assert alone[1].work["compile_s"] < 0.2 * alone[0].work["compile_s"]
    together = run_many(scenes)  # two networks as the members of one batch
    for a, b in zip(alone, together, strict=True):
        assert b.status == "ok" and b.scene == a.scene
        # a member of a batch meets its tolerance (rtol 1e-5) as it does alone
        err = np.abs(b.eps[-1] - a.eps[-1]).max() / np.abs(a.eps[-1]).max()
        assert err < 1e-3


@pytest.mark.full(reason="a sweep through the pool's workers")
def test_a_sweep_over_network_seeds_resumes(tmp_path):
    path = tmp_path / "random.toml"
    path.write_text(RANDOM)
    kw = dict(workers=0, store="summary")
    runs = simulate.sweep(path, {"network.seed": [0, 1]}, tmp_path / "sweep", **kw)
    assert [e["status"] for e in runs.entries] == ["ok", "ok"]
    assert runs.entries[0]["summary"] != runs.entries[1]["summary"]  # two networks
    again = simulate.sweep(path, {"network.seed": [0, 1]}, tmp_path / "sweep", **kw)
    assert again.entries == runs.entries  # nothing made again
