r"""Ensembles: many independent runs of one scene, stored as they finish.

::

    simulate ensemble SCENE --seeds N [--first-seed S] -o DIR [--set SECTION.KEY=VALUE ...]
                            [--workers W | --scheduler ADDRESS] [--members M] [--quiet]

runs ``SCENE`` with ``initial.seed`` = S, ..., S+N-1.  The runs go to local
processes (``W``, default all cores; ``0`` runs them one after another in this
process, for debugging), or with ``--scheduler tcp://HOST:PORT`` to an existing
dask.distributed cluster (``pip install 'active-tube[dask]'``); the workers
send each result back, so the cluster needs no shared file system.

Runs are integrated ``M`` at a time as one array (:func:`simulate.run.run_many`;
default: the seeds spread evenly over the workers, at most 32 per batch), which
costs less per run than running them alone; each member keeps its own step size
and error control, so a run is the same to within its tolerance whatever batch
it was in (bitwise the same for the finite-volume solver, where the elliptic
solve is per member; the spectral solver runs the iteration count of the
batch's worst member).  ``--members 1`` runs each alone.

``DIR`` receives, as each batch finishes:

* ``seed-00042.npz``: :meth:`simulate.run.RunResult.save` (arrays, and in
  ``meta`` the run's full scene and seed); a run that failed writes what it
  had computed;
* ``index.json``, rewritten atomically after every run::

      {"kind": "ensemble", "source": ..., "scene": {...}, "overrides": [...],
       "vary": {}, "runs": [{"run": "seed-00042", "file": "seed-00042.npz",
       "seed": 42, "values": {}, "status": "ok" | "failed", "message": "...",
       "wall_s": 1.2, "summary": {...}}, ...]}

  (``wall_s`` is the run's share of its batch's wall time.)

  ``scene`` is :meth:`~simulate.scene.Scene.to_dict` without ``initial.seed``
  (each run's seed is in its entry), ``summary`` the keys of
  ``simulate run --json`` (null when the run raised before it had a result,
  ``file`` null when nothing was written).

Rerunning the same command skips the runs that are ``ok`` in the index and whose
file exists, and runs the rest, so an interrupted ensemble loses only the
batches in flight; a
``DIR`` whose index holds another scene (or another sweep grid) is refused.  A
failed run, or one that raises anything at all, is recorded with a one-line
message and does not stop the others.

:mod:`simulate.sweep` uses the same machinery (:mod:`simulate.jobs`): a
:class:`~simulate.jobs.Batch` of :class:`~simulate.jobs.Job`\ s, each a set of
overrides and a seed, run by :func:`~simulate.jobs.run_batch`.

Exit status: 0 if every run is ok, 1 if any failed, 2 for bad input (scene,
``N < 1``, ``DIR`` a file, a foreign index, no dask, an unreachable scheduler).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from .jobs import Batch, Job, override_keys, run_batch, scene_base
from .scene import Scene, SceneError
from .store import INDEX, EnsembleError, one_line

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


def run_ensemble(
    scene: Scene | str | Path,
    seeds: Iterable[int],
    out_dir: str | Path,
    *,
    overrides: Sequence[str] = (),
    workers: int | None = None,
    scheduler: str | None = None,
    members: int | None = None,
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
    workers, scheduler, members, progress
        Where and how the runs go: see :func:`simulate.jobs.run_batch`.

    Returns
    -------
    list of dict
        The index entries of these seeds, in their order.
    """
    batch = ensemble_batch(scene, seeds, overrides)
    return run_batch(
        batch, out_dir, workers=workers, scheduler=scheduler, members=members, progress=progress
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
    parser.add_argument(
        "--members",
        type=int,
        metavar="M",
        help="runs integrated together as one array (default: the runs spread evenly "
        "over the workers, at most 32 at a time; 1: each run alone)",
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
            members=args.members,
            progress=not args.quiet,
        )
    except (EnsembleError, SceneError, OSError) as exc:
        print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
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
