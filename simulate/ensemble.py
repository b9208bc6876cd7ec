r"""Ensembles: many independent runs of one scene, stored as they finish.

::

    simulate ensemble SCENE --seeds N [--first-seed S] -o DIR [--set SECTION.KEY=VALUE ...]
                            [--workers W | --scheduler ADDRESS] [--quiet]

runs ``SCENE`` with ``initial.seed`` = S, ..., S+N-1.  The runs go to local
processes (``W``, default all cores; ``0`` runs them one after another in this
process, for debugging), or with ``--scheduler tcp://HOST:PORT`` to an existing
dask.distributed cluster (``pip install 'active-tube[dask]'``); the workers
send each result back, so the cluster needs no shared file system.

``DIR`` receives, as each run finishes:

* ``seed-00042.npz``: :meth:`simulate.run.RunResult.save` (arrays, and in
  ``meta`` the run's full scene and seed); a run that failed writes what it
  had computed;
* ``index.json``, rewritten atomically after every run::

      {"kind": "ensemble", "source": ..., "scene": {...}, "overrides": [...],
       "vary": {}, "runs": [{"run": "seed-00042", "file": "seed-00042.npz",
       "seed": 42, "values": {}, "status": "ok" | "failed", "message": "...",
       "wall_s": 1.2, "summary": {...}}, ...]}

  ``scene`` is :meth:`~simulate.scene.Scene.to_dict` without ``initial.seed``
  (each run's seed is in its entry), ``summary`` the keys of
  ``simulate run --json`` (null when the run raised before it had a result,
  ``file`` null when nothing was written).

Rerunning the same command skips the runs that are ``ok`` in the index and whose
file exists, and runs the rest, so an interrupted ensemble loses nothing; a
``DIR`` whose index holds another scene (or another sweep grid) is refused.  A
failed run, or one that raises anything at all, is recorded with a one-line
message and does not stop the others.

:mod:`simulate.sweep` uses the same machinery: a :class:`Batch` of
:class:`Job`\ s, each a set of overrides and a seed, run by :func:`run_batch`.

Exit status: 0 if every run is ok, 1 if any failed, 2 for bad input (scene,
``N < 1``, ``DIR`` a file, a foreign index, no dask, an unreachable scheduler).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .run import RunFailed, run
from .scene import Scene, SceneError, load_scene, scene_from_dict

__all__ = [
    "INDEX",
    "Batch",
    "EnsembleError",
    "Job",
    "add_batch_arguments",
    "configure",
    "ensemble_batch",
    "main",
    "run_batch",
    "run_command",
    "run_ensemble",
    "scene_base",
    "seeds_of",
]

#: The index file inside the output directory.
INDEX = "index.json"


class EnsembleError(ValueError):
    """Bad input to an ensemble or sweep (one line)."""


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


def run_ensemble(
    scene: Scene | str | Path,
    seeds: Iterable[int],
    out_dir: str | Path,
    *,
    overrides: Sequence[str] = (),
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> list[dict]:
    """Run ``scene`` once per seed into ``out_dir``; see the module docstring.

    Parameters
    ----------
    scene
        A :class:`Scene`, a scene file or a shipped scene's name.
    seeds
        The values of ``initial.seed``, distinct and >= 0.
    overrides
        ``section.key=VALUE`` items applied to the scene (recorded in the index).
    workers
        Local processes (default ``os.cpu_count()``; 0: in this process).
    scheduler
        Address of a dask.distributed scheduler to run on instead.

    Returns
    -------
    list of dict
        The index entries of these seeds, in their order.
    """
    batch = ensemble_batch(scene, seeds, overrides)
    return run_batch(batch, out_dir, workers=workers, scheduler=scheduler, progress=progress)


def ensemble_batch(
    scene: Scene | str | Path, seeds: Iterable[int], overrides: Sequence[str] = ()
) -> Batch:
    """The :class:`Batch` of one run of ``scene`` per seed (validated)."""
    seeds = list(seeds)
    if not seeds:
        raise EnsembleError("an ensemble needs at least one seed")
    if any(isinstance(s, bool) or not isinstance(s, int | np.integer) or s < 0 for s in seeds):
        raise EnsembleError(f"seeds must be integers >= 0, got {seeds}")
    if "initial.seed" in _keys(overrides):
        raise EnsembleError("initial.seed is set by the ensemble's seeds; do not --set it")
    base, source = scene_base(scene, overrides)
    jobs = tuple(Job(f"seed-{int(s):05d}", int(s)) for s in seeds)
    return Batch("ensemble", base, source, jobs, tuple(overrides))


# ----------------------------------------------------------------------
# The machinery: run a batch's jobs into a directory
# ----------------------------------------------------------------------
def run_batch(
    batch: Batch,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> list[dict]:
    """Run the jobs of ``batch`` not yet ``ok`` in ``out_dir``, storing each as it ends.

    Returns the index entries of ``batch.jobs``, in their order.

    Raises
    ------
    EnsembleError, SceneError
        For bad input, before anything runs.
    """
    _validate(batch, workers, scheduler)
    scene = _recorded_scene(batch.scene())
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise EnsembleError(f"-o {out}: is a file, not a directory")
    vary = _plain(dict(batch.vary))
    entries = _read_index(out, batch.kind, scene, vary)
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
    _write_index(out, header, entries)
    tasks = [(batch.base, batch.source, batch.job_overrides(j)) for j in pending]
    if workers is None:
        workers = os.cpu_count() or 1
    outcomes = _on_dask(client, tasks) if client is not None else _locally(tasks, workers)
    bar = _bar(len(jobs), len(jobs) - len(pending), Path(batch.source).stem, progress)
    failed = 0
    try:
        for i, (entry, data) in outcomes:
            job = pending[i]
            name = None
            if data is not None:
                name = f"{job.run}.npz"
                _write_atomic(out / name, data)
            entries[job.run] = {
                "run": job.run,
                "file": name,
                "seed": job.seed,
                "values": _plain(dict(job.values)),
                **entry,
            }
            _write_index(out, header, entries)
            failed += entry["status"] != "ok"
            bar.set_postfix(failed=failed, refresh=False)
            bar.update(1)
    finally:
        outcomes.close()  # on an interruption: cancel what has not started
        bar.close()
        if client is not None:
            client.close()
    return [entries[j.run] for j in jobs]


def _validate(batch: Batch, workers: int | None, scheduler: str | None) -> None:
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
        and entry.get("values") == _plain(dict(job.values))
        and entry.get("file") is not None
        and (out / entry["file"]).is_file()
    )


def _execute(base: Mapping, source: str, overrides: Sequence[str]) -> tuple[dict, bytes | None]:
    """Run one scene (in a worker): its entry fields and its ``.npz`` bytes.

    Never raises: any exception becomes a ``failed`` entry with its one-line text.
    """
    start = time.perf_counter()
    try:
        scene = scene_from_dict(base, source, overrides=overrides)
        try:
            result, status, message = run(scene), "ok", ""
        except RunFailed as exc:
            result, status, message = exc.result, "failed", _one_line(exc)
        with tempfile.TemporaryDirectory() as tmp:
            data = result.save(Path(tmp) / "run.npz").read_bytes()
        try:
            summary = _plain(result.summary())
        except Exception:  # a partial result too short to summarise
            summary = None
    except Exception as exc:
        return _failure(exc, time.perf_counter() - start), None
    wall = time.perf_counter() - start
    return {"status": status, "message": message, "wall_s": wall, "summary": summary}, data


def _failure(exc: BaseException, wall: float = 0.0) -> dict:
    text = _one_line(exc)
    message = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    return {"status": "failed", "message": message, "wall_s": wall, "summary": None}


def _outcome(future) -> tuple[dict, bytes | None]:
    try:
        return future.result()
    except Exception as exc:  # the worker died, or the cluster lost the task
        return _failure(exc), None


def _locally(tasks: list[tuple], workers: int) -> Iterator[tuple[int, tuple[dict, bytes | None]]]:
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
            yield futures[future], _outcome(future)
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
            f"cannot reach the dask scheduler at {address}: {_one_line(exc)}"
        ) from None


def _on_dask(client, tasks: list[tuple]) -> Iterator[tuple[int, tuple[dict, bytes | None]]]:
    from distributed import as_completed as dask_completed

    if not tasks:
        return
    futures = [client.submit(_execute, *task, pure=False) for task in tasks]
    where = {f.key: i for i, f in enumerate(futures)}
    try:
        for future in dask_completed(futures, loop=client.loop):
            yield where[future.key], _outcome(future)
    finally:
        client.cancel(futures)


# ----------------------------------------------------------------------
# The index and the files
# ----------------------------------------------------------------------
def _recorded_scene(scene: Scene) -> dict:
    data = _plain(scene.to_dict())
    data["initial"].pop("seed", None)
    return data


def _read_index(out: Path, kind: str, scene: dict, vary: dict) -> dict[str, dict]:
    path = out / INDEX
    if not path.is_file():
        return {}
    try:
        index = json.loads(path.read_text(encoding="utf-8"))
        runs = {e["run"]: e for e in index["runs"]}
        old_kind, old_scene, old_vary = index["kind"], index["scene"], index.get("vary", {})
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise EnsembleError(
            f"{path} is not an index this command can resume ({_one_line(exc)}); "
            "move it away or use another -o DIR"
        ) from None
    if old_scene != scene:
        raise EnsembleError(
            f"{path} was made from a different scene ({_difference(old_scene, scene)}); "
            "use another -o DIR"
        )
    if old_kind != kind or old_vary != vary:
        raise EnsembleError(
            f"{path} holds a {old_kind} over {old_vary or 'seeds'}, not this {kind} over "
            f"{vary or 'seeds'}; use another -o DIR"
        )
    return runs


def _difference(old: object, new: object, where: str = "") -> str:
    """The first place two JSON values differ, as ``key: OLD there, NEW here``."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(old.keys() | new.keys()):
            if key not in old or key not in new or old[key] != new[key]:
                return _difference(old.get(key, _ABSENT), new.get(key, _ABSENT), f"{where}.{key}")
    spell = ["absent" if v is _ABSENT else json.dumps(v) for v in (old, new)]
    return f"{where.lstrip('.')}: {spell[0]} there, {spell[1]} here"


_ABSENT = object()


def _write_index(out: Path, header: dict, entries: dict[str, dict]) -> None:
    index = header | {"runs": [entries[k] for k in sorted(entries)]}
    _write_atomic(out / INDEX, (json.dumps(index, indent=1) + "\n").encode("utf-8"))


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _plain(value: object) -> object:
    """``value`` as strict JSON data: numpy scalars unwrapped, NaN and inf as None."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _keys(overrides: Iterable[str]) -> set[str]:
    return {item.partition("=")[0].strip() for item in overrides}


def _bar(total: int, initial: int, desc: str, enabled: bool):
    from tqdm import tqdm

    bar = tqdm(total=total, initial=initial, desc=desc, unit="run", disable=not enabled)
    bar.set_postfix(failed=0, refresh=False)
    return bar


# ----------------------------------------------------------------------
# Command line
# ----------------------------------------------------------------------
def add_batch_arguments(parser: argparse.ArgumentParser, *, seeds_required: bool) -> None:
    """The arguments ``ensemble`` and ``sweep`` share (all but the first few)."""
    parser.add_argument("scene", help="a scene file, or the name of a shipped scene")
    parser.add_argument(
        "--seeds",
        type=int,
        required=seeds_required,
        metavar="N",
        help="runs per point, with initial.seed = S, ..., S+N-1"
        + ("" if seeds_required else " (default: one run, the scene's seed)"),
    )
    parser.add_argument("--first-seed", type=int, default=0, metavar="S", help="the first seed (0)")
    parser.add_argument("-o", "--output", required=True, metavar="DIR", help="the output directory")
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE"
    )
    parser.add_argument(
        "--workers",
        type=int,
        metavar="W",
        help="local processes (default: all cores; 0: in this process)",
    )
    parser.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on this dask.distributed scheduler instead"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def seeds_of(args: argparse.Namespace) -> list[int] | None:
    """The seeds ``--seeds`` and ``--first-seed`` ask for (None if not given)."""
    if args.seeds is None:
        return None
    if args.seeds < 1:
        raise EnsembleError(f"--seeds must be >= 1, got {args.seeds}")
    if args.first_seed < 0:
        raise EnsembleError(f"--first-seed must be >= 0, got {args.first_seed}")
    return list(range(args.first_seed, args.first_seed + args.seeds))


def run_command(args: argparse.Namespace, batch: Callable[[], Batch]) -> int:
    """Build the batch, run it, report; the exit status of the module docstring."""
    prog = f"simulate {args.command}"
    try:
        entries = run_batch(
            batch(),
            args.output,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.quiet,
        )
    except (EnsembleError, SceneError, OSError) as exc:
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; rerun the same command to complete the runs", file=sys.stderr)
        return 130
    failed = [e for e in entries if e["status"] != "ok"]
    for e in failed[:10]:
        print(f"{prog}: {e['run']} failed: {e['message']}", file=sys.stderr)
    if len(failed) > 10:
        print(f"{prog}: ... and {len(failed) - 10} more failed runs (see {INDEX})", file=sys.stderr)
    index = Path(args.output) / INDEX
    print(f"{len(entries) - len(failed)} ok, {len(failed)} failed of {len(entries)} runs; {index}")
    return 1 if failed else 0


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``simulate ensemble`` arguments to ``parser``."""
    add_batch_arguments(parser, seeds_required=True)


def main(args: argparse.Namespace) -> int:
    """``simulate ensemble``."""
    return run_command(args, lambda: ensemble_batch(args.scene, seeds_of(args), args.overrides))
