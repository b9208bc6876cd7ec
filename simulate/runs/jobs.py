r"""Jobs on one scene run into one directory: the machinery of ensembles and sweeps.

A :class:`Batch` is a scene (``base``, ``source``, shared ``overrides``) and
its :class:`Job`\ s, each a set of further overrides and a seed.
:func:`run_batch` runs the jobs that are not already done in the output
directory, in local processes or on a dask.distributed cluster, and stores
each result as it arrives (:mod:`simulate.runs.store`).

Jobs whose scenes have the same :func:`~simulate.runs.sharing.shared_key` (an
ensemble's seeds; a sweep's points, which differ in traced values only) can be
integrated together, ``members`` at a time, as one array
(:func:`simulate.runs.runner.run_many`): the runs are the same to within the
tolerance, and the cost per run falls because the overhead of a step is paid
once for all members.  A batch takes as many steps as its slowest member, so
by default a point's seeds are one batch and only points with fewer seeds are
merged, up to :data:`MIX_MEMBERS` (:func:`_chunks`).  A batch whose start fails (say one member's
initial state is invalid) is rerun one member at a time, so that each failure
is recorded against its own run.

Only the command writes the output directory, holding its lock
(:func:`simulate.runs.store.exclusive`): workers send their results back
(:mod:`simulate.runs.pool`).  On resume a run counts as done only if its entry is
``ok``, it stored at least what is asked now (:class:`~simulate.runs.store.Storage`)
and its file has the recorded size and checksum; any other run is made again,
and an ``ok`` run made again is reported with the reason.
"""

from __future__ import annotations

import os
import sys
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from simulate.runs import pool
from simulate.runs.sharing import shared_key
from simulate.runs.store import (
    INDEX,
    EnsembleError,
    Storage,
    StoreFailed,
    check_file,
    exclusive,
    file_record,
    one_line,
    plain,
    read_index,
    recorded_scene,
    remove_parts,
    stored_as,
    write_atomic,
    write_index,
)
from simulate.runs.task import execute, failure
from simulate.scenes.reading import Scene, SceneError, load_scene, scene_from_dict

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
    store: Storage | str = "all",
    progress: bool = True,
    log: Callable[[str], None] | None = None,
) -> list[dict]:
    """Run the jobs of ``batch`` not yet done in ``out_dir``, storing each as it ends.

    Parameters
    ----------
    workers
        Local processes (default ``os.cpu_count()``; 0: in this process).
    scheduler
        Address of a dask.distributed scheduler to run on instead.
    members
        Runs integrated together as one array (jobs with the same
        :func:`~simulate.runs.sharing.shared_key`, ordered by :func:`_cost`);
        default: a point's runs spread evenly over the workers when there are
        fewer points than workers (an ensemble), else each point whole, at most
        :data:`MAX_MEMBERS` per batch, and points of fewer runs merged up to
        :data:`MIX_MEMBERS`.  1 runs each alone.
    store
        What each run's file keeps (:class:`~simulate.runs.store.Storage`: ``"all"``
        frames, the ``"last:K"`` periods, or the ``"summary"`` in the index
        only).  The default keeps all: the settling analyses of the Fig 3 and
        Fig 5 scripts read every frame.
    log
        Where the one-line notices go (a done run whose file is missing or
        corrupt and is made again); default: standard error.

    Returns the index entries of ``batch.jobs``, in their order.

    Raises
    ------
    EnsembleError, SceneError
        For bad input, before anything runs.
    OSError
        If the directory cannot be made or its index written (before anything runs).
    StoreFailed
        If writing fails once runs have started (what was stored stays indexed).
    """
    storage = Storage.parse(store)
    _validate(batch, workers, scheduler, members)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise EnsembleError(f"-o {out}: is a file, not a directory")
    header = {
        "kind": batch.kind,
        "source": batch.source,
        "scene": recorded_scene(batch.scene()),
        "overrides": list(batch.overrides),
        "vary": plain(dict(batch.vary)),
    }
    client = pool.dask_client(scheduler) if scheduler is not None else None
    try:
        out.mkdir(parents=True, exist_ok=True)
        with exclusive(out):
            entries, pending = _resume(batch, out, header, storage, log or _stderr)
            if workers is None:
                workers = os.cpu_count() or 1
            chunks = _chunks(batch, pending, members, workers if client is None else 8)
            tasks = [
                (batch.base, batch.source, [batch.job_overrides(j) for j in c], storage)
                for c in chunks
            ]
            if client is not None:
                outcomes = pool.on_dask(client, execute, tasks)
            elif workers == 0:
                outcomes = ((i, execute(*task)) for i, task in enumerate(tasks))
            else:
                outcomes = pool.local(execute, tasks, workers)
            total = len(batch.jobs)
            bar = _bar(total, total - len(pending), Path(batch.source).stem, progress)
            failed = 0
            try:
                for c, value in outcomes:
                    outcome = _outcome(value, len(chunks[c]))
                    _store(out, header, entries, chunks[c], outcome, storage)
                    failed += sum(entry["status"] != "ok" for entry, _ in outcome)
                    bar.set_postfix(failed=failed, refresh=False)
                    bar.update(len(chunks[c]))
            finally:
                outcomes.close()  # on an interruption or a failed write: stop what runs
                bar.close()
    finally:
        if client is not None:
            client.close()
    return [entries[j.run] for j in batch.jobs]


def _resume(
    batch: Batch, out: Path, header: dict, storage: Storage, log: Callable[[str], None]
) -> tuple[dict[str, dict], list[Job]]:
    """The index entries of ``out`` (checked against ``header``) and the jobs to run.

    With the lock held: removes the ``.part`` files a killed writer left, drops
    from the index (and reports) each ``ok`` run that has to be made again, and
    rewrites the index, which also proves the directory writable.
    """
    entries = read_index(out, batch.kind, header["scene"], header["vary"])
    remove_parts(out)
    pending, redo = [], []
    for job in batch.jobs:
        done, why = _check_done(entries.get(job.run), job, out, storage)
        if not done:
            pending.append(job)
        if why is not None:
            redo.append(f"{job.run}: {why}; running it again")
            del entries[job.run]  # the index lists only runs that are done or failed
    for line in redo[:10]:
        log(line)
    if len(redo) > 10:
        log(f"... and {len(redo) - 10} more runs to make again")
    write_index(out, header, entries)
    return entries, pending


#: The largest batch the default ``members`` makes: beyond it the per-run cost
#: no longer falls much, and an interruption would lose more work.
MAX_MEMBERS = 32

#: The state values (members x fields x nodes) the default ``members`` puts in one
#: batch: a batch whose stages outgrow the core's cache costs more per run.  The
#: 300-run Fig 3 ensemble (fd n = 256: 512 values a member, 200 periods, rtol 1e-4,
#: 2 workers, warm caches) integrated in 40-48 s in batches of 8 and 41 s of 4,
#: against 60 s in batches of 30 (2026-12-20, `simulate ensemble fig3 --members M`).
MEMBER_VALUES = 4096


def most_members(scene: Scene) -> int:
    """The largest default batch for runs of ``scene``: the power of two at most
    :data:`MAX_MEMBERS` whose states hold at most :data:`MEMBER_VALUES` values."""
    n = scene.numerics.n
    if scene.network is not None:  # all edges' interior points and the nodes
        nodes = n - scene.network.n_edges + scene.network.n_nodes
    else:
        nodes = n if scene.tube.boundary == "periodic" else n + 1
    fits = max(1, MEMBER_VALUES // (2 * nodes))
    return min(MAX_MEMBERS, 1 << (fits.bit_length() - 1))


#: The batch a sweep's points are merged up to when each has fewer seeds: the
#: cost per member-step falls 2.4 times from 1 to 8 members and little beyond
#: (fig3, fd n = 128: 571, 238-410, 186-363, 276-306 us at 1, 8, 16, 32
#: members, load 4-6), while under ``vmap`` a batch of several points takes
#: the steps of its slowest (on an 8 x 8 sample of the nonlinear map, batches
#: of 32 ordered by the best proxy took 1.3 times the member-steps of one
#: point's 8 seeds per batch, in sweep order 1.8 times).
MIX_MEMBERS = 8


def _chunks(batch: Batch, pending: list[Job], members: int | None, workers: int) -> list[list[Job]]:
    """``pending`` in groups that can be integrated together, ``members`` at most each.

    Jobs can go together when their scenes have the same
    :func:`~simulate.runs.sharing.shared_key`: a sweep's points may share a
    batch (their parameters, lengths and run lengths are traced values), not
    only a point's seeds.  Under ``vmap`` a batch takes as many steps as its
    slowest member, so a point's seeds stay together and whole points are
    merged only up to :data:`MIX_MEMBERS` members, neighbours in the order of
    :func:`_cost` (a point with that many seeds is a batch of its own, split
    at ``members`` or :func:`most_members`).  With an explicit ``members`` the
    ordered jobs are cut into batches of that size.
    """
    groups: dict[str, dict[tuple[str, ...], list[Job]]] = {}  # key -> point -> its jobs
    costs: dict[tuple[str, ...], float] = {}
    most: dict[tuple[str, ...], int] = {}
    keys: dict[tuple[str, ...], str] = {}  # jobs that differ only in their seed share a key
    for job in pending:
        if job.overrides not in keys:
            scene = scene_from_dict(batch.base, batch.source, overrides=batch.job_overrides(job))
            keys[job.overrides], costs[job.overrides] = shared_key(scene), _cost(scene)
            most[job.overrides] = most_members(scene)
        groups.setdefault(keys[job.overrides], {}).setdefault(job.overrides, []).append(job)
    # A group is split over the workers only when there are fewer groups than
    # workers: a sweep's many points already keep every worker busy, and a
    # whole group per batch costs less per run (one program for all its seeds).
    points = sum(len(g) for g in groups.values())
    share = max(1, max(workers, 1) // max(points, 1))
    out: list[list[Job]] = []
    for group in groups.values():
        ordered = sorted(group.items(), key=lambda item: costs[item[0]])  # stable
        if members is not None:
            flat = [j for _, jobs in ordered for j in jobs]
            out += [flat[i : i + members] for i in range(0, len(flat), members)]
            continue
        # small points merged, but into no fewer batches than workers
        target = max(1, min(MIX_MEMBERS, -(-sum(map(len, group.values())) // max(workers, 1))))
        mixed: list[Job] = []
        for point, jobs in ordered:
            if len(jobs) >= MIX_MEMBERS or share > 1:  # a point of its own
                out += _even(jobs, min(most[point], -(-len(jobs) // share)))
                continue
            if mixed and len(mixed) + len(jobs) > target:
                out.append(mixed)
                mixed = []
            mixed += jobs
        if mixed:
            out.append(mixed)
    return out


def _even(jobs: list[Job], most: int) -> list[list[Job]]:
    """``jobs`` cut into the fewest batches of at most ``most``, their sizes
    differing by one at most.

    Every batch size is a compiled program of its own: 300 seeds in batches of
    32 were 9 of 32 and one of 12, two programs (each 5-8 s to compile); in 10
    of 30 they are one.
    """
    count = -(-len(jobs) // most)
    size, extra = divmod(len(jobs), count)
    out, start = [], 0
    for i in range(count):
        stop = start + size + (i < extra)
        out.append(jobs[start:stop])
        start = stop
    return out


def _cost(scene: Scene) -> float:
    """A proxy of a run's steps, to merge points of similar cost: its length over
    the square of its grid spacing, ``t_end (n / L)^2`` (explicit steps over a
    diffusive limit).  On an 8 x 8 sample of the nonlinear map it ordered the
    points better than the sweep's order (batches of 16: 1.23 against 1.42
    times the member-steps of the points run alone; the steps themselves, 1.12),
    the linear growth rate (1.28) or the stiffness ``t_end max|s(k)|`` (1.25)."""
    return scene.run.t_end_s * (scene.numerics.n / scene.length_m) ** 2


def _store(
    out: Path, header: dict, entries: dict, chunk: list[Job], outcome: list, storage: Storage
) -> None:
    """Write the files of a finished chunk, then its index entries.

    Raises
    ------
    StoreFailed
        If a write fails: the runs of the chunk written so far are indexed if
        the disk still takes the index, so a rerun makes only the others.
    """
    stored = False
    try:
        for job, (entry, data) in zip(chunk, outcome, strict=True):
            name, record = None, {}
            if data is not None:
                name = f"{job.run}.npz"
                write_atomic(out / name, data)
                record = file_record(data)
            entries[job.run] = {
                "run": job.run,
                "file": name,
                **record,
                "stored": str(storage),
                "seed": job.seed,
                "values": plain(dict(job.values)),
                **entry,
            }
            stored = True
        write_index(out, header, entries)
    except OSError as exc:
        if stored:
            try:
                write_index(out, header, entries)
            except OSError:
                pass
        raise StoreFailed(
            f"writing into {out} failed ({one_line(exc)}); the runs stored before are "
            f"kept in {out / INDEX}; rerun the same command to complete the others"
        ) from None


def _check_done(entry: dict | None, job: Job, out: Path, storage: Storage):
    """``(done, why)``: whether ``entry`` of the index is ``job`` done as
    ``storage`` asks, and if it was ``ok`` but is not done, why not."""
    if (
        entry is None
        or entry.get("status") != "ok"
        or entry.get("seed") != job.seed
        or entry.get("values") != plain(dict(job.values))
    ):
        return False, None
    stored = stored_as(entry)
    if not stored.covers(storage):
        return False, f"it stored {stored}, --store {storage} asks for more"
    if entry.get("file") is None:
        if stored.keep == "summary" and entry.get("summary"):
            return True, None
        return False, "its entry names no file"
    path = out / entry["file"]
    problem = check_file(path, entry)
    if problem is not None:
        return False, f"{entry['file']} is {problem}"
    if "sha256" not in entry:  # made before checksums: record them now
        entry |= file_record(path.read_bytes())
    return True, None


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)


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


def _outcome(value: object, size: int) -> list[tuple[dict, bytes | None]]:
    """A chunk's outcome from what its task gave: its runs, or the exception
    that lost them all (a worker died, the cluster lost the task)."""
    if isinstance(value, Exception):
        return [(failure(value), None)] * size
    return value


def override_keys(overrides: Iterable[str]) -> set[str]:
    return {item.partition("=")[0].strip() for item in overrides}


def _bar(total: int, initial: int, desc: str, enabled: bool):
    from tqdm import tqdm

    bar = tqdm(total=total, initial=initial, desc=desc, unit="run", disable=not enabled)
    bar.set_postfix(failed=0, refresh=False)
    return bar
