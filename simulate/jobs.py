r"""Jobs on one scene run into one directory: the machinery of ensembles and sweeps.

A :class:`Batch` is a scene (``base``, ``source``, shared ``overrides``) and
its :class:`Job`\ s, each a set of further overrides and a seed.
:func:`run_batch` runs the jobs that are not already done in the output
directory, in local processes or on a dask.distributed cluster, and stores
each result as it arrives (:mod:`simulate.store`).

Jobs whose scenes differ only in ``[initial]`` (an ensemble's seeds; a sweep's
seeds at one point) can be integrated together, ``members`` at a time, as one
array (:func:`simulate.run.run_many`): the runs are the same to within the
tolerance, and the cost per run falls because the Python overhead of a step is
paid once for all members.  A batch whose start fails (say one member's
initial state is invalid) is rerun one member at a time, so that each failure
is recorded against its own run.
"""

from __future__ import annotations

import os
import tempfile
import time
import tomllib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from .run import RunFailed, batch_key, run, run_many
from .scene import Scene, SceneError, load_scene, scene_from_dict
from .store import (
    EnsembleError,
    one_line,
    plain,
    read_index,
    recorded_scene,
    write_atomic,
    write_index,
)

__all__ = ["Batch", "Job", "run_batch", "scene_base"]


@dataclass(frozen=True)
class Job:
    """One run: the overrides that make it (beyond the batch's) and its seed.

    ``run`` names it (its file is ``run + ".npz"``); ``values`` are the varied
    ``(key, value)`` pairs a sweep records, empty for an ensemble.
    """

    run: str
    seed: int
    overrides: tuple[str, ...] = ()
    values: tuple[tuple[str, object], ...] = ()


@dataclass(frozen=True)
class Batch:
    """Jobs on one scene into one directory: what ``index.json`` records and checks.

    Each job's scene is ``scene_from_dict(base, source, overrides=overrides +
    job.overrides + ["initial.seed=SEED"])``.
    """

    kind: str
    base: Mapping
    source: str
    jobs: tuple[Job, ...]
    overrides: tuple[str, ...] = ()
    vary: Mapping[str, list] = field(default_factory=dict)

    def job_overrides(self, job: Job) -> tuple[str, ...]:
        """All the overrides of ``job``'s scene."""
        return (*self.overrides, *job.overrides, f"initial.seed={job.seed}")

    def scene(self) -> Scene:
        """The scene before the jobs' overrides and seeds."""
        return scene_from_dict(self.base, self.source, overrides=self.overrides)


def scene_base(scene: Scene | str | Path, overrides: Sequence[str] = ()) -> tuple[dict, str]:
    """The data and source that jobs' overrides apply to, validated.

    For a file or shipped-scene name it is the file as written (so a length
    in units of λ_lin follows a varied parameter, as with ``simulate run
    --set``); for a :class:`Scene` its :meth:`~Scene.to_dict` (SI values).

    Raises
    ------
    SceneError
        If the scene (with ``overrides``) is invalid.
    """
    if isinstance(scene, Scene):
        scene_from_dict(scene.to_dict(), scene.source, overrides=overrides)
        return scene.to_dict(), scene.source
    loaded = load_scene(scene, overrides)
    return tomllib.loads(Path(loaded.source).read_text(encoding="utf-8")), loaded.source


# ----------------------------------------------------------------------
# Running a batch's jobs into a directory
# ----------------------------------------------------------------------
def run_batch(
    batch: Batch,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    members: int | None = None,
    progress: bool = True,
) -> list[dict]:
    """Run the jobs of ``batch`` not yet ``ok`` in ``out_dir``, storing each as it ends.

    Parameters
    ----------
    workers
        Local processes (default ``os.cpu_count()``; 0: in this process).
    scheduler
        Address of a dask.distributed scheduler to run on instead.
    members
        Runs integrated together as one array (jobs that differ only in
        ``[initial]``); default: the pending runs of a group spread evenly over
        the workers, at most :data:`MAX_MEMBERS` per batch.  1 runs each alone.

    Returns the index entries of ``batch.jobs``, in their order.

    Raises
    ------
    EnsembleError, SceneError
        For bad input, before anything runs.
    """
    _validate(batch, workers, scheduler, members)
    scene = recorded_scene(batch.scene())
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise EnsembleError(f"-o {out}: is a file, not a directory")
    vary = plain(dict(batch.vary))
    entries = read_index(out, batch.kind, scene, vary)
    client = _dask_client(scheduler) if scheduler is not None else None
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError:
        if client is not None:
            client.close()
        raise
    header = {
        "kind": batch.kind,
        "source": batch.source,
        "scene": scene,
        "overrides": list(batch.overrides),
        "vary": vary,
    }

    jobs = batch.jobs
    pending = [j for j in jobs if not _is_done(entries.get(j.run), j, out)]
    write_index(out, header, entries)
    if workers is None:
        workers = os.cpu_count() or 1
    chunks = _chunks(batch, pending, members, workers if client is None else 8)
    tasks = [(batch.base, batch.source, [batch.job_overrides(j) for j in c]) for c in chunks]
    outcomes = _on_dask(client, tasks) if client is not None else _locally(tasks, workers)
    bar = _bar(len(jobs), len(jobs) - len(pending), Path(batch.source).stem, progress)
    failed = 0
    try:
        for c, outcome in outcomes:
            _store(out, header, entries, chunks[c], outcome)
            failed += sum(entry["status"] != "ok" for entry, _ in outcome)
            bar.set_postfix(failed=failed, refresh=False)
            bar.update(len(chunks[c]))
    finally:
        outcomes.close()  # on an interruption: cancel what has not started
        bar.close()
        if client is not None:
            client.close()
    return [entries[j.run] for j in jobs]


#: The largest batch the default ``members`` makes: beyond it the per-run cost
#: no longer falls much, and an interruption would lose more work.
MAX_MEMBERS = 32


def _chunks(batch: Batch, pending: list[Job], members: int | None, workers: int) -> list[list[Job]]:
    """``pending`` in groups that can be integrated together, ``members`` at most each."""
    groups: dict[str, list[Job]] = {}
    keys: dict[tuple[str, ...], str] = {}  # jobs that differ only in their seed share a key
    for job in pending:
        if job.overrides not in keys:
            scene = scene_from_dict(batch.base, batch.source, overrides=batch.job_overrides(job))
            keys[job.overrides] = batch_key(scene)
        groups.setdefault(keys[job.overrides], []).append(job)
    out = []
    for group in groups.values():
        size = members or min(MAX_MEMBERS, -(-len(group) // max(workers, 1)))
        out += [group[i : i + size] for i in range(0, len(group), size)]
    return out


def _store(out: Path, header: dict, entries: dict, chunk: list[Job], outcome: list) -> None:
    """Write the files of a finished chunk and its index entries."""
    for job, (entry, data) in zip(chunk, outcome, strict=True):
        name = None
        if data is not None:
            name = f"{job.run}.npz"
            write_atomic(out / name, data)
        entries[job.run] = {
            "run": job.run,
            "file": name,
            "seed": job.seed,
            "values": plain(dict(job.values)),
            **entry,
        }
    write_index(out, header, entries)


def _validate(
    batch: Batch, workers: int | None, scheduler: str | None, members: int | None
) -> None:
    """Every job's scene valid, names distinct, options sane: before anything runs."""
    jobs = batch.jobs
    if not jobs:
        raise EnsembleError("nothing to run: no jobs")
    if len({j.run for j in jobs}) != len(jobs):
        raise EnsembleError("two jobs have the same name (a seed or point given twice)")
    if scheduler is not None and workers is not None:
        raise EnsembleError(
            "--workers is for local processes; with --scheduler the cluster decides"
        )
    if workers is not None and workers < 0:
        raise EnsembleError(f"--workers must be >= 0, got {workers}")
    if members is not None and (isinstance(members, bool) or members < 1):
        raise EnsembleError(f"--members must be >= 1, got {members}")
    checked: set[tuple[str, ...]] = set()
    for job in jobs:  # cheap: scenes of one parameter set share a cached spectrum
        if job.overrides not in checked:
            try:
                scene_from_dict(batch.base, batch.source, overrides=batch.job_overrides(job))
            except SceneError as exc:
                raise EnsembleError(f"{job.run} ({', '.join(job.overrides)}): {exc}") from None
            checked.add(job.overrides)


def _is_done(entry: dict | None, job: Job, out: Path) -> bool:
    """Whether ``entry`` of the index is ``job``, ok, with its file in place."""
    return (
        entry is not None
        and entry.get("status") == "ok"
        and entry.get("seed") == job.seed
        and entry.get("values") == plain(dict(job.values))
        and entry.get("file") is not None
        and (out / entry["file"]).is_file()
    )


def _execute(
    base: Mapping, source: str, overrides: Sequence[Sequence[str]]
) -> list[tuple[dict, bytes | None]]:
    """Run the scenes of one chunk together (in a worker): per run, its entry
    fields and its ``.npz`` bytes.

    Never raises: any exception becomes a ``failed`` entry with its one-line
    text.  If the batch as a whole raises (before or while integrating), its
    runs are made one at a time, so each error lands on its own run.
    """
    if len(overrides) > 1:
        start = time.perf_counter()
        try:
            scenes = [scene_from_dict(base, source, overrides=o) for o in overrides]
            results = run_many(scenes)
        except Exception:
            return [_execute(base, source, [o])[0] for o in overrides]
        share = (time.perf_counter() - start) / len(scenes)
        return [_entry(r, r.status, r.message, share) for r in results]
    start = time.perf_counter()
    try:
        scene = scene_from_dict(base, source, overrides=overrides[0])
        try:
            result, status, message = run(scene), "ok", ""
        except RunFailed as exc:
            result, status, message = exc.result, "failed", one_line(exc)
        return [_entry(result, status, message, time.perf_counter() - start)]
    except Exception as exc:
        return [(_failure(exc, time.perf_counter() - start), None)]


def _entry(result, status: str, message: str, wall: float) -> tuple[dict, bytes | None]:
    """A run's index fields (``wall_s``: its share of its batch's time) and file."""
    with tempfile.TemporaryDirectory() as tmp:
        data = result.save(Path(tmp) / "run.npz").read_bytes()
    try:
        summary = plain(result.summary())
    except Exception:  # a partial result too short to summarise
        summary = None
    message = one_line(message) if message else message
    return {"status": status, "message": message, "wall_s": wall, "summary": summary}, data


def _failure(exc: BaseException, wall: float = 0.0) -> dict:
    text = one_line(exc)
    message = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    return {"status": "failed", "message": message, "wall_s": wall, "summary": None}


def _outcome(future, size: int) -> list[tuple[dict, bytes | None]]:
    try:
        return future.result()
    except Exception as exc:  # the worker died, or the cluster lost the task
        return [(_failure(exc), None)] * size


def _locally(
    tasks: list[tuple], workers: int
) -> Iterator[tuple[int, list[tuple[dict, bytes | None]]]]:
    if not tasks:
        return
    if workers == 0:
        for i, task in enumerate(tasks):
            yield i, _execute(*task)
        return
    pool = ProcessPoolExecutor(max_workers=min(workers, len(tasks)))
    finished = False
    try:
        futures = {pool.submit(_execute, *task): i for i, task in enumerate(tasks)}
        for future in as_completed(futures):
            i = futures[future]
            yield i, _outcome(future, len(tasks[i][2]))
        finished = True
    finally:
        if finished:
            pool.shutdown()
        else:  # interrupted: do not wait for the running runs (nor start queued ones)
            _abandon(pool)


def _abandon(pool: ProcessPoolExecutor) -> None:
    """Shut ``pool`` down at once, its running work lost."""
    if hasattr(pool, "terminate_workers"):  # Python >= 3.14
        pool.terminate_workers()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()


def _dask_client(address: str):
    try:
        from distributed import Client
    except ImportError:
        raise EnsembleError(
            "--scheduler needs dask.distributed, which is not installed: "
            "pip install 'active-tube[dask]'"
        ) from None
    try:
        return Client(address, timeout="10s", set_as_default=False)
    except Exception as exc:
        raise EnsembleError(
            f"cannot reach the dask scheduler at {address}: {one_line(exc)}"
        ) from None


def _on_dask(client, tasks: list[tuple]) -> Iterator[tuple[int, list[tuple[dict, bytes | None]]]]:
    from distributed import as_completed as dask_completed

    if not tasks:
        return
    futures = [client.submit(_execute, *task, pure=False) for task in tasks]
    where = {f.key: i for i, f in enumerate(futures)}
    try:
        for future in dask_completed(futures, loop=client.loop):
            i = where[future.key]
            yield i, _outcome(future, len(tasks[i][2]))
    finally:
        client.cancel(futures)


def override_keys(overrides: Iterable[str]) -> set[str]:
    return {item.partition("=")[0].strip() for item in overrides}


def _bar(total: int, initial: int, desc: str, enabled: bool):
    from tqdm import tqdm

    bar = tqdm(total=total, initial=initial, desc=desc, unit="run", disable=not enabled)
    bar.set_postfix(failed=0, refresh=False)
    return bar
