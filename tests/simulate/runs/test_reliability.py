"""Faults and bad output paths (issue 15): what a run or an ensemble does when
its output cannot be written, when a finished file is damaged, when the
command or a worker is killed, and when the disk refuses writes partway.

The slow test kills an ensemble with SIGKILL at 20 moments drawn with a fixed
seed; ``-s`` prints its counts (quoted in the README's "Reliability")::

    python -m pytest tests/simulate/runs/test_reliability.py -k twenty -s
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from simulate.commands import main as cli
from simulate.runs import store
from simulate.runs.ensemble import run_ensemble
from simulate.runs.runner import run
from simulate.runs.store import EnsembleError, Storage, check_file
from simulate.scenes.reading import load_scene
from tests.timeouts import HUNG_S

FAULTS = pytest.mark.full(
    reason="fault cases through pool workers and subprocesses"
    " (the fast tier keeps one SIGKILL case)"
)

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux /proc")

HERE = Path(__file__).resolve().parent
FAULTY = HERE / "faulty_disk.py"
SHORT = ["run.periods=2"]


def simulate(*args, cwd, timeout=HUNG_S):
    return subprocess.run(
        [sys.executable, "-m", "simulate.commands.main", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
    )


def start(args, cwd, *, faults=()):
    """The command in a session of its own (its workers share its group id)."""
    head = (
        [sys.executable, str(FAULTY), *faults, "--"] if faults else ["-m", "simulate.commands.main"]
    )
    if not faults:
        head = [sys.executable, *head]
    return subprocess.Popen(
        [*head, *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def alive_in_group(pgid: int) -> list[int]:
    """Pids of the live (not zombie) processes of group ``pgid``."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        fields = text.rsplit(")", 1)[1].split()  # after "pid (comm)"
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def workers_in_group(pgid: int) -> list[int]:
    """The pool workers of group ``pgid`` (spawned: their command lines say so; the
    multiprocessing resource tracker, also spawned, is not a worker)."""
    out = []
    for pid in alive_in_group(pgid):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmd:
            out.append(pid)
    return out


def wait_gone(pgid: int, timeout: float = 10.0) -> list[int]:
    deadline = time.monotonic() + timeout
    while (left := alive_in_group(pgid)) and time.monotonic() < deadline:
        time.sleep(0.02)
    return left


def writing(out: Path, pattern: str, since_ns: int) -> bool:
    """Whether a file matching ``pattern`` is being written since ``since_ns``
    (a ``.part`` of this launch, not one a killed launch left)."""
    for path in out.glob(pattern):
        try:
            if path.stat().st_mtime_ns >= since_ns:
                return True
        except FileNotFoundError:  # renamed into place meanwhile
            pass
    return False


def index(out: Path) -> dict:
    return json.loads((out / "index.json").read_text())


def stamps(out: Path) -> dict:
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in out.glob("*.npz")}


def all_verify(out: Path) -> list[str]:
    """The problems of the ok entries' files (empty if every one verifies)."""
    bad = []
    for e in index(out)["runs"]:
        if e["status"] == "ok" and e["file"] is not None:
            why = check_file(out / e["file"], e)
            if why:
                bad.append(f"{e['file']}: {why}")
    return bad


# ----------------------------------------------------------------------
# Item 1: simulate run -o
# ----------------------------------------------------------------------
@FAULTS
def test_an_output_that_cannot_be_written_is_refused_before_the_run(tmp_path):
    (tmp_path / "notes.txt").write_text("my notes\n")
    # 1000 periods would take minutes: the refusal must come first
    r = simulate("run", "fig3", "--set", "run.periods=1000", "-o", "notes.txt/x.npz", cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == "" and "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1 and "notes.txt is a file, not a directory" in r.stderr
    r = simulate("run", "fig3", "--set", "run.periods=1000", "-o", str(tmp_path), cwd=tmp_path)
    assert r.returncode == 2 and "is a directory" in r.stderr and r.stderr.count("\n") == 1
    assert list(tmp_path.glob("**/*.npz")) == []


@FAULTS
def test_output_folders_are_made_and_the_name_is_the_one_written(tmp_path):
    r = simulate("run", "mode", "--quiet", "--json", "--set", "run.periods=1", "-o", "a/b/c",
                 cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["output"] == "a/b/c.npz" and (tmp_path / "a/b/c.npz").is_file()
    assert [p.name for p in (tmp_path / "a/b").iterdir()] == ["c.npz"]  # no .part left


def test_a_write_failing_at_the_end_saves_the_result_elsewhere(tmp_path, monkeypatch, capsys):
    real, calls = cli.save_result, []

    def full_disk(result, path, **options):
        calls.append(path)
        if len(calls) == 1:
            raise OSError(28, "No space left on device", str(path))
        return real(result, path, **options)

    monkeypatch.setattr(cli, "save_result", full_disk)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    code = cli.main(["run", "mode", "--quiet", "--set", "run.periods=1", "-o", "out/m.npz"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "No space left on device" in err
    saved = calls[1]
    assert saved.parent == tmp_path and saved.name.startswith("mode-") and str(saved) in err
    assert json.loads(str(np.load(saved)["meta"]))["status"] == "ok"
    assert not (tmp_path / "out" / "m.npz").exists()


# ----------------------------------------------------------------------
# Item 2: a damaged finished file is noticed on resume
# ----------------------------------------------------------------------
@FAULTS
def test_a_truncated_or_missing_file_is_rerun_and_reported(tmp_path):
    args = ("ensemble", "mode", "--seeds", "4", "-o", "out", "--set", "run.periods=2", "--quiet")
    assert simulate(*args, "--workers", "2", cwd=tmp_path).returncode == 0
    out = tmp_path / "out"
    entries = {e["run"]: e for e in index(out)["runs"]}
    assert all(e["bytes"] == (out / e["file"]).stat().st_size for e in entries.values())
    before = stamps(out)
    os.truncate(out / "seed-00001.npz", 100)
    (out / "seed-00002.npz").unlink()
    r = simulate(*args, "--workers", "2", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 2 and "Traceback" not in r.stderr
    assert "seed-00001.npz is corrupt (100 bytes on disk" in lines[0]
    assert "seed-00002: seed-00002.npz is missing; running it again" in lines[1]
    assert "4 ok, 0 failed of 4 runs" in r.stdout
    after = stamps(out)
    assert {n for n in after if after[n] == before[n]} == {"seed-00000.npz", "seed-00003.npz"}
    assert all_verify(out) == [] and len(index(out)["runs"]) == 4
    r = simulate(*args, cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "" and stamps(out) == after


def test_a_flipped_byte_is_caught_by_the_checksum(tmp_path):
    run_ensemble("mode", [0], tmp_path, overrides=SHORT, workers=0, progress=False)
    path = tmp_path / "seed-00000.npz"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 1
    path.write_bytes(bytes(data))  # same size
    assert "SHA-256" in check_file(path, index(tmp_path)["runs"][0])
    logged = []
    run_ensemble("mode", [0], tmp_path, overrides=SHORT, workers=0, progress=False,
                 log=logged.append)  # fmt: skip
    assert len(logged) == 1 and "seed-00000.npz is corrupt" in logged[0]
    assert all_verify(tmp_path) == []


@pytest.mark.full(reason="an ensemble of its own")
def test_an_index_from_before_checksums_is_checked_by_the_zip_crcs(tmp_path):
    run_ensemble("mode", [0, 1], tmp_path, overrides=SHORT, workers=0, progress=False)
    idx = index(tmp_path)
    for e in idx["runs"]:
        for key in ("bytes", "sha256", "stored"):
            del e[key]
    (tmp_path / "index.json").write_text(json.dumps(idx))
    os.truncate(tmp_path / "seed-00001.npz", 1000)
    before, logged = stamps(tmp_path), []
    run_ensemble("mode", [0, 1], tmp_path, overrides=SHORT, workers=0, progress=False,
                 log=logged.append)  # fmt: skip
    assert len(logged) == 1 and "seed-00001.npz is corrupt" in logged[0]
    assert stamps(tmp_path)["seed-00000.npz"] == before["seed-00000.npz"]
    assert all("sha256" in e for e in index(tmp_path)["runs"])  # recorded now
    assert all_verify(tmp_path) == []


# ----------------------------------------------------------------------
# Item 4: what a run stores
# ----------------------------------------------------------------------
def test_each_storage_keeps_what_it_says(tmp_path):
    over = ["run.periods=6"]
    full = run(load_scene("mode", over))
    per_period = round(full.scene.period_s / (full.t[1] - full.t[0]))
    sizes = {}
    for spec in ("all", "last:2", "summary"):
        out = tmp_path / spec.replace(":", "")
        (e,) = run_ensemble("mode", [0], out, overrides=over, workers=0, store=spec,
                            progress=False)  # fmt: skip
        assert e["stored"] == spec and e["summary"]["t_end_s"] == pytest.approx(full.t[-1])
        if spec == "summary":
            assert e["file"] is None and list(out.glob("*.npz")) == []
            continue
        with np.load(out / e["file"]) as z:
            t, eps, q = z["t"], z["eps"], z["Q"]
        sizes[spec] = e["bytes"]
        frames = len(full.t) if spec == "all" else 2 * per_period + 1
        assert t.shape == (frames,) and eps.shape[0] == q.shape[0] == frames
        assert np.array_equal(eps, full.eps[-frames:]) and t[-1] == full.t[-1]
    assert sizes["last:2"] < sizes["all"] / 2


@pytest.mark.full(reason="an ensemble of its own, run twice")
def test_a_resume_asking_for_more_than_was_stored_reruns(tmp_path):
    run_ensemble("mode", [0, 1], tmp_path, overrides=SHORT, workers=0, store="summary",
                 progress=False)  # fmt: skip
    logged = []
    run_ensemble("mode", [0, 1], tmp_path, overrides=SHORT, workers=0, store="summary",
                 progress=False, log=logged.append)  # fmt: skip
    assert logged == []  # done
    entries = run_ensemble("mode", [0, 1], tmp_path, overrides=SHORT, workers=0,
                           store="last:1", progress=False, log=logged.append)  # fmt: skip
    assert len(logged) == 2 and "it stored summary, --store last:1 asks for more" in logged[0]
    assert [e["stored"] for e in entries] == ["last:1", "last:1"]
    before = stamps(tmp_path)
    for fewer in ("summary", "last:0.5"):  # covered by what is there: nothing runs
        run_ensemble("mode", [0, 1], tmp_path, overrides=SHORT, workers=0, store=fewer,
                     progress=False, log=logged.append)  # fmt: skip
    assert stamps(tmp_path) == before and len(logged) == 2


@pytest.mark.parametrize("spec", ["last", "last:0", "last:-1", "last:x", "first:3", "ALL", ""])
def test_a_bad_storage_is_one_line(spec):
    with pytest.raises(EnsembleError, match="expected all, summary or last:K") as exc:
        Storage.parse(spec)
    assert "\n" not in str(exc.value)


@FAULTS
def test_the_command_refuses_a_bad_storage_before_anything(tmp_path):
    r = simulate("ensemble", "mode", "--seeds", "1", "-o", "o", "--store", "last:0", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--store 'last:0'" in r.stderr
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------
# Item 5 and the workers: one writer, no orphans, a dead worker's runs retried
# ----------------------------------------------------------------------
@FAULTS
def test_a_killed_command_leaves_no_worker_behind(tmp_path):
    args = ["ensemble", "fig3", "--seeds", "2", "-o", "out", "--set", "run.periods=400"]
    p = start([*args, "--workers", "1", "--quiet"], tmp_path)
    deadline = time.monotonic() + HUNG_S  # the wait ends as soon as the worker is up
    while not workers_in_group(p.pid) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert len(workers_in_group(p.pid)) == 1  # the command's one worker
    time.sleep(0.5)  # integrating
    p.kill()
    p.communicate()
    assert wait_gone(p.pid, 5.0) == []
    before = {q.name: q.stat().st_mtime_ns for q in (tmp_path / "out").iterdir()}
    time.sleep(0.3)
    assert {q.name: q.stat().st_mtime_ns for q in (tmp_path / "out").iterdir()} == before


@FAULTS
def test_a_second_writer_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(store, "LOCK_WAIT_S", 0.2)
    tmp_path.mkdir(exist_ok=True)
    with store.exclusive(tmp_path):
        with pytest.raises(
            EnsembleError, match=f"being written by another command .pid {os.getpid()}"
        ):
            run_ensemble("mode", [0], tmp_path, overrides=SHORT, workers=0, progress=False)
    run_ensemble("mode", [0], tmp_path, overrides=SHORT, workers=0, progress=False)


def _workers_die_on(monkeypatch, seeds, marker=None):
    """Make spawned pool workers kill themselves on ``seeds`` (tests/simulate/runs/dying_worker.py,
    imported by each worker through ACTIVE_TUBE_WORKER_INIT)."""
    monkeypatch.setenv("ACTIVE_TUBE_WORKER_INIT", "tests.simulate.runs.dying_worker")
    monkeypatch.setenv("ACTIVE_TUBE_TEST_DIE_ON", ",".join(map(str, seeds)))
    monkeypatch.setenv("ACTIVE_TUBE_TEST_DIE_MARKER", str(marker or ""))


def test_a_pool_worker_killed_mid_batch_has_its_run_retried(tmp_path, monkeypatch):
    _workers_die_on(monkeypatch, {2}, tmp_path / "died-once")
    out = tmp_path / "out"
    entries = run_ensemble("mode", range(5), out, overrides=SHORT, workers=2, members=1,
                           progress=False)  # fmt: skip
    assert (tmp_path / "died-once").exists()
    assert [e["status"] for e in entries] == ["ok"] * 5 and all_verify(out) == []


@FAULTS
def test_a_run_whose_worker_always_dies_fails_with_the_cause_and_the_others_finish(
    tmp_path, monkeypatch
):
    _workers_die_on(monkeypatch, {1})
    entries = run_ensemble("mode", range(4), tmp_path, overrides=SHORT, workers=2, members=1,
                           progress=False)  # fmt: skip
    assert [e["status"] for e in entries] == ["ok", "failed", "ok", "ok"]
    assert entries[1]["message"] == (
        "WorkerDied: a worker process died (killed by SIGKILL) while running it (3 attempts)"
    )
    assert entries[1]["file"] is None and all_verify(tmp_path) == []


@FAULTS
@pytest.mark.slow
def test_a_dask_worker_killed_mid_batch_has_its_runs_retried(tmp_path):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        pids = client.run(os.getpid)
        result = {}

        def ensemble():
            result["entries"] = run_ensemble(
                "fig3",
                range(4),
                tmp_path,
                overrides=["run.periods=40", 'numerics.method="fd"', "numerics.n=64"]
                + ["initial.noise_modes=16"],
                scheduler=cluster.scheduler_address,
                members=1,
                progress=False,
            )

        thread = threading.Thread(target=ensemble)
        thread.start()
        deadline = time.monotonic() + HUNG_S
        victim = None
        while victim is None and time.monotonic() < deadline:
            busy = [w for w, tasks in client.processing().items() if tasks]
            victim = busy[0] if busy else None
            time.sleep(0.05)
        assert victim is not None
        time.sleep(0.3)  # well inside its first run
        os.kill(pids[victim], signal.SIGKILL)
        thread.join(timeout=HUNG_S)
        assert pids[victim] not in client.run(os.getpid).values()  # it did die (and restarted)
    assert not thread.is_alive()
    entries = result["entries"]
    assert [e["status"] for e in entries] == ["ok"] * 4 and all_verify(tmp_path) == []


# ----------------------------------------------------------------------
# A disk that refuses writes partway
# ----------------------------------------------------------------------
@FAULTS
@pytest.mark.parametrize("fail_at", [6, 7])  # a run file's write, then an index update
def test_a_disk_refusing_writes_is_one_line_and_a_rerun_continues(tmp_path, fail_at):
    # writes: the index at the start (1), then per run its file and the index (2, 3), ...
    args = ["ensemble", "mode", "--seeds", "6", "-o", "out", "--set", "run.periods=2"]
    args += ["--workers", "1", "--members", "1", "--quiet"]
    p = start(args, tmp_path, faults=["--fail-at", str(fail_at)])
    stdout, err = p.communicate(timeout=HUNG_S)
    assert wait_gone(p.pid) == []
    assert p.returncode == 1 and err.count("\n") == 1 and "Traceback" not in err
    assert "No space left on device" in err and "rerun the same command" in err
    out = tmp_path / "out"
    kept = {e["run"] for e in index(out)["runs"]}
    assert kept == {"seed-00000", "seed-00001"} and all_verify(out) == []
    assert list(out.glob("*.part")) == []
    before = {n: s for n, s in stamps(out).items() if n[:-4] in kept}
    r = simulate(*args, cwd=tmp_path)
    assert r.returncode == 0 and "6 ok, 0 failed of 6 runs" in r.stdout, r.stderr
    after = stamps(out)
    assert all(after[n] == before[n] for n in before) and all_verify(out) == []


# ----------------------------------------------------------------------
# 20 kills
# ----------------------------------------------------------------------
#: The seed of the kill moments (recorded so that a failure can be replayed).
KILL_SEED = 20181015
KILLS = 20


@FAULTS
@pytest.mark.slow
def test_twenty_sigkills_lose_nothing(tmp_path):
    rng = random.Random(KILL_SEED)
    seeds, slow = 48, 0.08  # each write into DIR takes ~80 ms: kills land in writes
    args = ["ensemble", "mode", "--seeds", str(seeds), "-o", "out", "--set", "run.periods=10"]
    args += ["--workers", "1", "--members", "1", "--quiet"]
    out = tmp_path / "out"
    finished: dict[str, tuple] = {}  # run -> (sha256, inode, mtime) once in the index
    hit = {"integration": 0, "run file write": 0, "index update": 0}
    for k in range(KILLS):
        aim = ("integration", "run file write", "index update")[k % 3]
        pattern = {"run file write": "*.npz.part", "index update": "index.json.part"}.get(aim)
        skip = rng.randrange(3)  # writes of that kind to let pass first: the index grows
        launched = time.time_ns()
        p = start(args, tmp_path, faults=["--slow", str(slow)])
        deadline, seen, was = time.monotonic() + HUNG_S, 0, False
        while time.monotonic() < deadline and p.poll() is None:
            if pattern is None:
                if workers_in_group(p.pid):  # the worker is up
                    time.sleep(rng.uniform(0.0, 1.5))
                    break
            else:  # a .part of this launch (not a stale one) appearing
                now = writing(out, pattern, launched)
                seen += now and not was
                was = now
                if now and seen > skip:
                    time.sleep(rng.uniform(0.0, slow))
                    break
            time.sleep(0.002)
        assert p.poll() is None, f"kill {k}: the ensemble ended before it ({p.stderr.read()})"
        now = {q.name for q in out.glob("*.part")} if out.exists() else set()
        p.kill()
        p.communicate()
        hit["index update" if "index.json.part" in now else
            "run file write" if now else "integration"] += 1  # fmt: skip
        assert wait_gone(p.pid) == [], f"kill {k}: processes left"
        # the directory is consistent: every finished run verifies and none changed
        runs = index(out)["runs"] if (out / "index.json").exists() else []
        assert len({e["run"] for e in runs}) == len(runs)
        assert all_verify(out) == [], f"kill {k}"
        for e in runs:
            path = out / e["file"]
            mark = (e["sha256"], path.stat().st_ino, path.stat().st_mtime_ns)
            assert finished.setdefault(e["run"], mark) == mark, f"kill {k}: {e['run']} rewritten"
    stored_before = len(finished)
    r = simulate(*args, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"{seeds} ok, 0 failed of {seeds} runs" in r.stdout
    runs = index(out)["runs"]
    assert sorted(e["seed"] for e in runs) == list(range(seeds)) and all_verify(out) == []
    assert list(out.glob("*.part")) == []
    for e in runs:
        path = out / e["file"]
        mark = (e["sha256"], path.stat().st_ino, path.stat().st_mtime_ns)
        assert finished.setdefault(e["run"], mark) == mark, f"{e['run']} rewritten"
    print(
        f"\n{KILLS} SIGKILLs (seed {KILL_SEED}) survived: at the kill {hit}; "
        f"{stored_before} of {seeds} runs finished before the last rerun, none lost or "
        f"rewritten; no process left after any kill"
    )


@FAULTS
def test_a_pool_killed_mid_task_has_its_manager_thread_ended():
    """After ``close(kill=True)`` (an interrupted ensemble) the executor's manager
    thread has ended, so the interpreter's exit does not race it for the wake-up pipe
    (CPython 3.11 writes to it unlocked; a clean-clone CI run printed "Exception
    ignored" and a traceback after an interrupted ensemble).  Without the wait the
    thread was still alive here in 3 of 3 runs."""
    from simulate.runs.pool import _Pool

    pool = _Pool(1)
    future = pool.submit(0, time.sleep, (60.0,))
    deadline = time.monotonic() + HUNG_S
    while not future.running() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert future.running()
    manager = pool.executor._executor_manager_thread  # shutdown drops the reference
    pool.close(kill=True)
    assert not manager.is_alive()
    assert all(not p.is_alive() for p in pool.processes)
