"""Ensembles and sweeps: every run stored as it ends, resuming, failures, seeds,
the command line (exit codes) and a local dask cluster."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from simulate.runs import task
from simulate.runs.ensemble import EnsembleError, run_ensemble
from simulate.runs.runner import run
from simulate.runs.sweep import parse_vary, run_sweep
from simulate.scenes.reading import load_scene
from tests.timeouts import HUNG_S

THROUGH_POOLS = pytest.mark.full(
    reason="ensembles through pool workers and subprocesses"
    " (the fast tier keeps the interrupted ensemble)"
)

SHORT = ["run.periods=2"]
# Fixed steps far beyond the explicit stability limit: fig3 blows up at once.
BLOW = ["numerics.dt_s=100.0", "run.save_every_s=500.0", "run.periods=30"]


def simulate(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "simulate.commands.main", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
    )


def index(out):
    return json.loads((out / "index.json").read_text())


def meta(path):
    return json.loads(str(np.load(path)["meta"]))


def stamps(out):
    """Identity of every result file: a file rewritten (tmp + replace) changes it."""
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in out.glob("*.npz")}


def plain(data):
    return json.loads(json.dumps(data))


@THROUGH_POOLS
def test_ensemble_stores_every_run_with_its_seed_scene_and_summary(tmp_path):
    out = tmp_path / "ens"
    entries = run_ensemble("mode", range(4), out, overrides=SHORT, workers=2, progress=False)
    assert [e["seed"] for e in entries] == [0, 1, 2, 3]
    assert all(e["status"] == "ok" and e["message"] == "" for e in entries)
    idx = index(out)
    assert idx["runs"] == entries and idx["kind"] == "ensemble" and idx["overrides"] == SHORT
    scene = plain(load_scene("mode", SHORT).to_dict())
    del scene["initial"]["seed"]
    assert idx["scene"] == scene
    keys = set(run(load_scene("mode", SHORT)).summary())  # the keys of `simulate run --json`
    for e in entries:
        assert e["file"] == f"seed-{e['seed']:05d}.npz" and set(e["summary"]) == keys
        m = meta(out / e["file"])
        assert m["seed"] == e["summary"]["seed"] == e["seed"]
        full = load_scene("mode", [*SHORT, f"initial.seed={e['seed']}"]).to_dict()
        assert m["scene"] == plain(full)
    names = sorted(p.name for p in out.iterdir())
    assert names == [".lock", "index.json"] + [e["file"] for e in entries]  # .lock: the writer's


@THROUGH_POOLS
def test_the_same_seed_gives_the_same_result(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    run_ensemble("fig3", [3, 4], a, overrides=SHORT, workers=2, progress=False)
    run_ensemble("fig3", [3], b, overrides=SHORT, workers=0, progress=False)
    eps3 = np.load(a / "seed-00003.npz")["eps"]
    assert np.array_equal(eps3, np.load(b / "seed-00003.npz")["eps"])
    assert np.array_equal(eps3, run(load_scene("fig3", [*SHORT, "initial.seed=3"])).eps)
    assert not np.allclose(eps3, np.load(a / "seed-00004.npz")["eps"])


@THROUGH_POOLS
def test_resume_runs_only_what_is_missing(tmp_path):
    out = tmp_path / "ens"
    run_ensemble("mode", range(4), out, overrides=SHORT, workers=2, progress=False)
    before = stamps(out)
    # An interruption: seed 1 never reached the index, seed 2's file was lost.
    idx = index(out)
    idx["runs"] = [e for e in idx["runs"] if e["seed"] != 1]
    (out / "index.json").write_text(json.dumps(idx))
    (out / "seed-00002.npz").unlink()
    entries = run_ensemble("mode", range(5), out, overrides=SHORT, workers=2, progress=False)
    assert [e["status"] for e in entries] == ["ok"] * 5
    after = stamps(out)
    assert {n for n in after if after[n] == before.get(n)} == {"seed-00000.npz", "seed-00003.npz"}
    assert [e["seed"] for e in index(out)["runs"]] == [0, 1, 2, 3, 4]
    run_ensemble("mode", range(5), out, overrides=SHORT, workers=2, progress=False)
    assert stamps(out) == after  # nothing left to run


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_an_interrupted_ensemble_loses_nothing(tmp_path):
    # Ctrl-C (SIGINT to the process group) once a batch of two runs is stored, then
    # the same command again: what an interruption loses is the batch in flight.
    # Each batch must outlast the poll below (50 ms) by far: 30 periods take ~1-2 s.
    args = [
        sys.executable,
        "-m",
        "simulate.commands.main",
        "ensemble",
        "fig3",
        "--seeds",
        "6",
        "-o",
        "out",
    ]
    args += ["--set", "run.periods=30", "--workers", "1", "--members", "2", "--quiet"]
    out = tmp_path / "out"
    # A shell without job control starts background jobs with SIGINT ignored, and
    # Python keeps an inherited SIG_IGN: restore the default so the child sees Ctrl-C.
    p = subprocess.Popen(
        args,
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    # wait for the first batch, however long a slow machine takes to compile it
    deadline = time.monotonic() + HUNG_S
    while time.monotonic() < deadline:  # the index is replaced atomically: always readable
        if (out / "index.json").exists() and index(out)["runs"]:
            break
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)
    err = p.communicate(timeout=HUNG_S)[1]
    assert p.returncode == 130 and "interrupted" in err and "Traceback" not in err
    stored = {e["run"] for e in index(out)["runs"]}
    assert {"seed-00000", "seed-00001"} <= stored and len(stored) < 6
    before = stamps(out)
    r = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    after = stamps(out)
    assert len(after) == 6 and all(after[n] == before[n] for n in before)


@THROUGH_POOLS
def test_a_failed_run_is_recorded_and_the_others_complete(tmp_path):
    out = tmp_path / "sweep"
    entries = run_sweep(
        "fig3",
        {"numerics.dt_s": [100.0, 10.0]},
        out,
        overrides=["run.save_every_s=500.0", "run.periods=10"],
        workers=2,
        progress=False,
    )
    bad, good = entries
    assert bad["status"] == "failed" and "fixed step dt = 100 s" in bad["message"]
    assert bad["summary"]["status"] == "failed"
    assert meta(out / bad["file"])["status"] == "failed"  # what it had computed
    assert good["status"] == "ok" and good["values"] == {"numerics.dt_s": 10.0}
    before = stamps(out)
    run_sweep(
        "fig3",
        {"numerics.dt_s": [100.0, 10.0]},
        out,
        overrides=["run.save_every_s=500.0", "run.periods=10"],
        workers=0,
        progress=False,
    )
    after = stamps(out)
    assert after[good["file"]] == before[good["file"]]  # ok: skipped
    assert after[bad["file"]] != before[bad["file"]]  # failed: tried again


@THROUGH_POOLS
def test_an_unexpected_exception_fails_that_run_only(tmp_path, monkeypatch):
    # The batch of three raises as a whole; its runs are then made one by one.
    def flaky(scene, **kwargs):
        if scene.initial.seed == 1:
            raise ZeroDivisionError("boom\nsecond line")
        return run(scene, **kwargs)

    def flaky_many(scenes, **kwargs):
        for scene in scenes:
            flaky(scene)
        raise AssertionError("not reached")

    monkeypatch.setattr(task, "run", flaky)
    monkeypatch.setattr(task, "run_many", flaky_many)
    entries = run_ensemble("mode", range(3), tmp_path, overrides=SHORT, workers=0, progress=False)
    assert [e["status"] for e in entries] == ["ok", "failed", "ok"]
    assert entries[1]["message"] == "ZeroDivisionError: boom second line"
    assert entries[1]["file"] is None and entries[1]["summary"] is None
    assert not (tmp_path / "seed-00001.npz").exists()


@THROUGH_POOLS
def test_sweep_over_tube_length_with_seeds(tmp_path):
    entries = run_sweep(
        "mode",
        ["tube.length=1:2:2"],
        tmp_path,
        seeds=[0, 1],
        overrides=SHORT,
        workers=2,
        progress=False,
    )
    assert [e["run"] for e in entries] == [
        "point-0000-seed-00000",
        "point-0000-seed-00001",
        "point-0001-seed-00000",
        "point-0001-seed-00001",
    ]
    lam = load_scene("mode").lambda_lin_m
    for e in entries:
        length = e["values"]["tube.length"]
        assert e["status"] == "ok" and e["summary"]["length_m"] == pytest.approx(length * lam)
        assert e["summary"]["wave_size_over_lambda_lin"] == pytest.approx(length)  # mode 1
    assert index(tmp_path)["vary"] == {"tube.length": [1, 2]}


@pytest.mark.parametrize(
    "item, values",
    [
        ("tube.length=0.5:4:15", [float(v) for v in np.linspace(0.5, 4, 15)]),
        ("numerics.n=64:256:4", [64, 128, 192, 256]),
        ("tube.length=0.5:0.5:1", [0.5]),
        ("tube.length=1,2,5", [1, 2, 5]),
        ("tube.boundary=closed, sealed", ["closed", "sealed"]),
        ("model.constants.n=1:3:3", [1, 2, 3]),
    ],
)
def test_vary_values(item, values):
    key, got = parse_vary(item)
    assert key == item.split("=")[0] and got == values
    assert [type(v) for v in got] == [type(v) for v in values]


@pytest.mark.parametrize(
    "item",
    [
        "tube.length",
        "tube=1,2",
        "tube.length=",
        "tube.length=1:2",
        "tube.length=1:2:0",
        "tube.length=a:2:3",
        "tube.length=1,,2",
        "initial.seed=1,2",
        "model.constants=1,2",
    ],
)
def test_bad_vary_is_one_line(item):
    with pytest.raises(EnsembleError) as exc:
        parse_vary(item)
    assert "\n" not in str(exc.value)


@THROUGH_POOLS
def test_cli_ensemble_resumes_and_exit_codes(tmp_path):
    out = tmp_path / "ens"
    args = ("ensemble", "mode", "--seeds", "3", "-o", str(out), "--set", "run.periods=2")
    r = simulate(*args, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "3 ok, 0 failed" in r.stdout and [e["seed"] for e in index(out)["runs"]] == [0, 1, 2]
    before = stamps(out)
    r = simulate(*args, "--first-seed", "2", cwd=tmp_path)  # seed 2 done, seeds 3 and 4 new
    assert r.returncode == 0, r.stderr
    assert "1/3" in r.stderr and "3/3" in r.stderr  # the bar: seed 2 was done already
    after = stamps(out)
    assert all(after[n] == before[n] for n in before) and len(after) == 5
    for bad, why in [
        (("--set", "run.periods=3"), "different scene"),
        (("--seeds", "0"), "--seeds must be >= 1"),
    ]:
        r = simulate("ensemble", "mode", "--seeds", "3", "-o", str(out), *bad, cwd=tmp_path)
        assert r.returncode == 2 and why in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = simulate("ensemble", "nosuch", "--seeds", "1", "-o", str(tmp_path / "x"), cwd=tmp_path)
    assert r.returncode == 2 and "nosuch" in r.stderr and "Traceback" not in r.stderr
    r = simulate("ensemble", "mode", "--seeds", "1", "-o", str(out / "index.json"), cwd=tmp_path)
    assert r.returncode == 2 and "not a directory" in r.stderr


@THROUGH_POOLS
def test_cli_failing_runs_exit_1_and_are_recorded(tmp_path):
    args = ["--set=" + s for s in BLOW]
    r = simulate("ensemble", "fig3", "--seeds", "2", "-o", "out", *args, "--quiet", cwd=tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "seed-00000 failed: the fixed step dt = 100 s" in r.stderr
    runs = index(tmp_path / "out")["runs"]
    assert [e["status"] for e in runs] == ["failed", "failed"]
    assert all((tmp_path / "out" / e["file"]).is_file() for e in runs)


@THROUGH_POOLS
def test_cli_sweep(tmp_path):
    r = simulate(
        "sweep",
        "mode",
        "--vary",
        "tube.length=1,2",
        "--set",
        "run.periods=2",
        "-o",
        "out",
        "--workers",
        "2",
        "--quiet",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    runs = index(tmp_path / "out")["runs"]
    assert [e["values"] for e in runs] == [{"tube.length": 1}, {"tube.length": 2}]
    r = simulate("sweep", "mode", "--vary", "tube.length=1", "-o", "out", cwd=tmp_path)
    assert r.returncode == 2 and "different scene" in r.stderr


@THROUGH_POOLS
def test_ensemble_on_a_local_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        entries = run_ensemble(
            "mode", [0, 1], tmp_path, overrides=SHORT, scheduler=address, progress=False
        )
        assert [e["status"] for e in entries] == ["ok", "ok"]
        before = stamps(tmp_path)
        r = simulate(
            "ensemble",
            "mode",
            "--seeds",
            "3",
            "-o",
            str(tmp_path),
            "--set",
            "run.periods=2",
            "--scheduler",
            address,
            "--quiet",
            cwd=tmp_path,
        )
        assert r.returncode == 0, r.stderr
    after = stamps(tmp_path)
    assert all(after[n] == before[n] for n in before) and len(after) == 3
    assert meta(tmp_path / "seed-00002.npz")["seed"] == 2


def test_scheduler_without_dask_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    with pytest.raises(EnsembleError, match="dask.distributed, which is not installed"):
        run_ensemble("mode", [0], tmp_path, scheduler="tcp://127.0.0.1:8786", progress=False)
    # the Python API hands its scheduler on (the figure scripts' --scheduler)
    import simulate as api

    for call in (
        lambda: api.ensemble("mode", 1, tmp_path / "e", scheduler="tcp://127.0.0.1:8786"),
        lambda: api.sweep(
            "mode", {"tube.length": [1]}, tmp_path / "s", scheduler="tcp://127.0.0.1:8786"
        ),  # fmt: skip
    ):
        with pytest.raises(EnsembleError, match="dask.distributed, which is not installed"):
            call()


@THROUGH_POOLS
def test_sweep_over_a_model_variants_constant(tmp_path):
    # The Hill exponent n of the hill scene: each point is its own model (and
    # program); the recorded scenes carry the value swept.
    entries = run_sweep(
        "hill",
        {"model.constants.n": [1.0, 3.0]},
        tmp_path / "hill",
        overrides=[*SHORT, "numerics.n=32", "initial.noise_modes=8"],
        workers=0,
        progress=False,
    )
    assert [e["status"] for e in entries] == ["ok", "ok"]
    assert [e["values"] for e in entries] == [
        {"model.constants.n": 1.0},
        {"model.constants.n": 3.0},
    ]
    for e in entries:  # each run's file records the model it ran
        meta = json.loads(str(np.load(tmp_path / "hill" / e["file"])["meta"]))
        assert meta["scene"]["model"]["constants"]["n"] == e["values"]["model.constants.n"]
