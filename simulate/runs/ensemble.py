r"""Ensembles: many independent runs of one scene, stored as they finish.

::

    simulate ensemble SCENE --seeds N [--first-seed S] -o DIR [--set SECTION.KEY=VALUE ...]
                            [--workers W | --scheduler ADDRESS] [--members M]
                            [--store all|last:K|summary] [--quiet]

runs ``SCENE`` with ``initial.seed`` = S, ..., S+N-1.  The runs go to local
processes (``W``, default all cores; ``0`` runs them one after another in this
process, for debugging), or with ``--scheduler tcp://HOST:PORT`` to an existing
dask.distributed cluster (``pip install 'active-tube[dask]'``); the workers
send each result back, so the cluster needs no shared file system, and only
this command writes ``DIR``.  Local workers end when the command does, however
it ends (:mod:`simulate.runs.pool`); one whose process dies under it has its runs
tried again, up to three times in all, as dask does.

Runs are integrated ``M`` at a time as one array (:func:`simulate.runs.runner.run_many`;
default: the seeds spread evenly over the workers, at most 32 per batch), which
costs less per run than running them alone; each member keeps its own step size
and error control, so a run is the same to within its tolerance whatever batch
it was in (bitwise the same for the finite-volume solver, where the elliptic
solve is per member; the spectral solver runs the iteration count of the
batch's worst member).  ``--members 1`` runs each alone.

``DIR`` receives, as each batch finishes:

* ``seed-00042.npz``: :meth:`simulate.runs.runner.RunResult.save` (arrays, and in
  ``meta`` the run's full scene and seed) of the frames ``--store`` keeps
  (:class:`~simulate.runs.store.Storage`): ``all``, the ``last:K`` linear periods
  (the command's default ``last:10``, the window of the summary), or none
  (``summary``: the index entry only); a run that failed writes what it had
  computed, trimmed the same way;
* ``index.json``, rewritten atomically after every batch::

      {"kind": "ensemble", "source": ..., "scene": {...}, "overrides": [...],
       "vary": {}, "runs": [{"run": "seed-00042", "file": "seed-00042.npz",
       "bytes": 301234, "sha256": "...", "stored": "last:10",
       "seed": 42, "values": {}, "status": "ok" | "failed", "message": "...",
       "wall_s": 1.2, "summary": {...}}, ...]}

  (``wall_s`` is the run's share of its batch's wall time.)

  ``scene`` is :meth:`~simulate.scenes.reading.Scene.to_dict` without ``initial.seed``
  (each run's seed is in its entry), ``summary`` the keys of
  ``simulate run --json``, always from the whole run (null when the run
  raised before it had a result; ``file``, ``bytes`` and ``sha256`` absent or
  null when nothing was written);
* ``.lock``, held (``flock``) by the command writing ``DIR``: a second
  command on the same ``DIR`` is refused.

Every file is written to a ``.part`` beside it, synced and renamed, so a kill
at any moment leaves no half file under a run's name.  Rerunning the same
command skips the runs that are ``ok`` in the index, stored at least what
``--store`` asks, and whose file has the recorded size and SHA-256; it runs
the rest, reporting (one line each) an ``ok`` run whose file is missing or
corrupt, so an interrupted ensemble loses only the batches in flight.  A
``DIR`` whose index holds another scene (or another sweep grid) is refused.  A
failed run, or one that raises anything at all, is recorded with a one-line
message and does not stop the others.

:mod:`simulate.runs.sweep` uses the same machinery (:mod:`simulate.runs.jobs`): a
:class:`~simulate.runs.jobs.Batch` of :class:`~simulate.runs.jobs.Job`\ s, each a set of
overrides and a seed, run by :func:`~simulate.runs.jobs.run_batch`.

Exit status: 0 if every run is ok; 1 if any failed, or if writing ``DIR``
failed once runs had started (one line; what was stored stays indexed, and
the same command continues); 2 for bad input (scene, ``N < 1``, ``--store``,
``DIR`` a file or not writable, a foreign index, ``DIR`` in use by another
command, no dask, an unreachable scheduler).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from simulate.runs.jobs import Batch, Job, override_keys, run_batch, scene_base
from simulate.runs.store import INDEX, EnsembleError, Storage, StoreFailed, one_line
from simulate.scenes.overrides import add_override_arguments
from simulate.scenes.reading import Scene, SceneError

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
    "COMMAND_STORE",
]

#: What ``simulate ensemble`` and ``simulate sweep`` store by default: the last
#: ten periods, the window of every summary observable (wave size, period,
#: flows, pattern class) and of the figures' kymographs, at 1/20 of the disk
#: of a 200-period run.  The Python functions default to all frames.
COMMAND_STORE = "last:10"


def run_ensemble(
    scene: Scene | str | Path,
    seeds: Iterable[int],
    out_dir: str | Path,
    *,
    overrides: Sequence[str] = (),
    workers: int | None = None,
    scheduler: str | None = None,
    members: int | None = None,
    store: Storage | str = "all",
    progress: bool = True,
    log: Callable[[str], None] | None = None,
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
    workers, scheduler, members, store, progress, log
        Where and how the runs go, what they keep, where notices go: see
        :func:`simulate.runs.jobs.run_batch`.

    Returns
    -------
    list of dict
        The index entries of these seeds, in their order.
    """
    batch = ensemble_batch(scene, seeds, overrides)
    return run_batch(
        batch,
        out_dir,
        workers=workers,
        scheduler=scheduler,
        members=members,
        store=store,
        progress=progress,
        log=log,
    )


def ensemble_batch(
    scene: Scene | str | Path, seeds: Iterable[int], overrides: Sequence[str] = ()
) -> Batch:
    """The :class:`Batch` of one run of ``scene`` per seed (validated)."""
    seeds = list(seeds)
    if not seeds:
        raise EnsembleError("an ensemble needs at least one seed")
    if any(isinstance(s, bool) or not isinstance(s, int | np.integer) or s < 0 for s in seeds):
        raise EnsembleError(f"seeds must be integers >= 0, got {seeds}")
    if "initial.seed" in override_keys(overrides):
        raise EnsembleError("initial.seed is set by the ensemble's seeds; do not --set it")
    base, source = scene_base(scene, overrides)
    jobs = tuple(Job(f"seed-{int(s):05d}", int(s)) for s in seeds)
    return Batch("ensemble", base, source, jobs, tuple(overrides))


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
    add_override_arguments(parser)
    parser.add_argument(
        "--workers",
        type=int,
        metavar="W",
        help="local processes (default: all cores; 0: in this process)",
    )
    parser.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on this dask.distributed scheduler instead"
    )
    parser.add_argument(
        "--members",
        type=int,
        metavar="M",
        help="runs integrated together as one array (default: the seeds of a point "
        "together, spread over the workers when there are fewer points than workers, "
        "at most 32 at a time; 1: each run alone)",
    )
    parser.add_argument(
        "--store",
        default=COMMAND_STORE,
        metavar="all|last:K|summary",
        help="what each run's file keeps: every frame, the frames of the last K periods, "
        f"or none (the summary in {INDEX} only); default {COMMAND_STORE}",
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
        made = batch()
        for note in made.scene().notes:
            print(f"{prog}: note: {note}", file=sys.stderr)
        entries = run_batch(
            made,
            args.output,
            workers=args.workers,
            scheduler=args.scheduler,
            members=args.members,
            store=args.store,
            progress=not args.quiet,
            log=lambda line: print(f"{prog}: {line}", file=sys.stderr),
        )
    except (EnsembleError, SceneError, OSError) as exc:
        print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except StoreFailed as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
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
    print("\n".join(report_lines(entries)))
    return 1 if failed else 0


def report_lines(entries: Sequence[dict]) -> list[str]:
    """What an ensemble or sweep found, point by point: the share of each Fig 3
    pattern class with its Wilson 95 % interval (periodic tubes), else the wave sizes."""
    from simulate.runs.analysis import PATTERN_WORDS, class_shares

    points: dict[tuple, list[dict]] = {}
    for e in entries:
        points.setdefault(tuple((e.get("values") or {}).items()), []).append(e)
    lines = []
    for values, runs in points.items():
        summaries = [e.get("summary") or {} for e in runs if e["status"] == "ok"]
        head = ", ".join(f"{k} = {v}" for k, v in values)
        lines.append("")
        if head:
            lines.append(f"{head}:")
        classes = [s.get("pattern") for s in summaries if s.get("pattern") is not None]
        if not classes:
            sizes = sorted(
                s["wave_size_over_lambda_lin"]
                for s in summaries
                if s.get("wave_size_over_lambda_lin") is not None
            )
            if sizes:
                network = any("largest_distance_m" in s for s in summaries)
                why = "a network's" if network else "the tube is not periodic"
                lines.append(
                    f"  wave size / lambda_lin over {len(sizes)} ok runs: median "
                    f"{float(np.median(sizes)):.3g}, from {sizes[0]:.3g} to {sizes[-1]:.3g} "
                    f"(no pattern classes: {why})"
                )
            else:
                lines.append("  no ok run to summarise")
            continue
        lines.append(f"  {'pattern class':<19}{'runs':>5}  {'share':>7}  Wilson 95 %")
        for name, (k, share, low, high) in class_shares(classes).items():
            interval = f"[{100 * low:.1f}, {100 * high:.1f}]"
            lines.append(
                f"  {name:<19}{k:>5}  {100 * share:>5.1f} %  {interval:<15} {PATTERN_WORDS[name]}"
            )
        lines.append(f"  {'classified':<19}{len(classes):>5}")
    return lines


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``simulate ensemble`` arguments to ``parser``."""
    add_batch_arguments(parser, seeds_required=True)


def main(args: argparse.Namespace) -> int:
    """``simulate ensemble``."""
    return run_command(args, lambda: ensemble_batch(args.scene, seeds_of(args), args.overrides))
