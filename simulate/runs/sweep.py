"""Sweeps: runs over the Cartesian product of scene values, optionally with seeds.

::

    simulate sweep SCENE --vary SECTION.KEY=START:STOP:COUNT [--vary SECTION.KEY=V1,V2,...]
                         [--seeds N [--first-seed S]] -o DIR [--set SECTION.KEY=VALUE ...]
                         [--workers W | --scheduler ADDRESS] [--members M]
                         [--store all|last:K|summary] [--quiet]

``START:STOP:COUNT`` is ``numpy.linspace(START, STOP, COUNT)`` (integers when
START and STOP are integers and every value is one); ``V1,V2,...`` is an
explicit list of TOML values (bare words are strings: ``tube.boundary=closed,sealed``).
The first ``--vary`` varies slowest.  Each point runs once with the scene's
seed, or with ``--seeds N`` once per seed S, ..., S+N-1.  The varied keys are
set on the scene file as written, as ``simulate run --set`` does, so
``--vary parameters.mu=...`` keeps a ``length`` given in units of λ_lin in
those units.  Example (Fig 2B)::

    simulate sweep fig2_periodic --vary tube.length=0.5:4:15 -o runs/fig2b

Storage, resuming, failures, the progress bar and the exit status are those of
:mod:`simulate.runs.ensemble` (the same :func:`~simulate.runs.jobs.run_batch`); files
are ``point-0003-seed-00000.npz`` and each index entry carries its ``values``.
A ``DIR`` made by a different grid is refused.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import tomllib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from simulate.runs.ensemble import (  # the shared command-line parts
    Batch,
    EnsembleError,
    Job,
    add_batch_arguments,
    run_batch,
    run_command,
    scene_base,
    seeds_of,
)
from simulate.runs.store import Storage
from simulate.scenes.reading import Scene, load_scene

__all__ = ["configure", "main", "parse_vary", "run_sweep", "sweep_batch"]


def parse_vary(item: str) -> tuple[str, list]:
    """``"tube.length=0.5:4:15"`` or ``"tube.length=1,2,5"`` as ``(key, values)``; a model
    variant's ``model.constants.NAME`` and ``model.laws.NAME`` too.

    Raises
    ------
    EnsembleError
        For a malformed item (the message quotes it).
    """
    key, sep, spec = (part.strip() for part in item.partition("="))
    section, dot, name = key.partition(".")
    if section == "model" and name.partition(".")[0] in ("laws", "constants"):
        name = name.partition(".")[2]  # model.laws.NAME, model.constants.NAME
    if not (sep and dot and section and name and spec) or "." in name:
        raise EnsembleError(
            f"--vary {item!r}: expected SECTION.KEY=START:STOP:COUNT or SECTION.KEY=V1,V2,..."
        )
    if key == "initial.seed":
        raise EnsembleError("--vary initial.seed: give seeds with --seeds and --first-seed")
    if ":" in spec:
        parts = [p.strip() for p in spec.split(":")]
        try:
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise EnsembleError(
                f"--vary {item!r}: START:STOP:COUNT needs two numbers and an integer"
            ) from None
        if count < 1 or not (math.isfinite(start) and math.isfinite(stop)):
            raise EnsembleError(f"--vary {item!r}: COUNT must be >= 1 and START, STOP finite")
        values = [float(v) for v in np.linspace(start, stop, count)]
        if _is_int(parts[0]) and _is_int(parts[1]) and all(v.is_integer() for v in values):
            values = [int(v) for v in values]
        return key, values
    values = [_value(text.strip(), item) for text in spec.split(",")]
    return key, values


def sweep_batch(
    scene: Scene | str | Path,
    vary: Mapping[str, Sequence] | Sequence[str],
    *,
    seeds: Sequence[int] | None = None,
    overrides: Sequence[str] = (),
) -> Batch:
    """The :class:`~simulate.runs.ensemble.Batch` of a sweep (validated, nothing run).

    ``vary`` maps ``"section.key"`` to its values, or is a list of ``--vary``
    items; ``seeds`` default to the scene's own seed.

    Raises
    ------
    EnsembleError, SceneError
        For a malformed ``vary``, a key both set and varied, or an invalid scene.
    """
    if not isinstance(vary, Mapping):
        pairs = [parse_vary(item) for item in vary]
        if len({k for k, _ in pairs}) != len(pairs):
            raise EnsembleError("a key is given to --vary twice")
        vary = dict(pairs)
    if not vary:
        raise EnsembleError("a sweep needs at least one --vary")
    vary = {key: list(values) for key, values in vary.items()}
    for key, values in vary.items():
        if not values:
            raise EnsembleError(f"--vary {key}: no values")
        for v in values:
            _toml(key, v)
    both = sorted(set(vary) & {item.partition("=")[0].strip() for item in overrides})
    if both:
        raise EnsembleError(f"{', '.join(both)} given by both --set and --vary; give it once")
    if seeds is not None and "initial.seed" in {
        item.partition("=")[0].strip() for item in overrides
    }:
        raise EnsembleError("initial.seed is set by --seeds and --first-seed; do not --set it")
    base, source = scene_base(scene, overrides)
    if seeds is None:
        loaded = scene if isinstance(scene, Scene) else load_scene(scene, overrides)
        seeds = [loaded.initial.seed]
    jobs = []
    for i, point in enumerate(itertools.product(*vary.values())):
        values = tuple(zip(vary, point, strict=True))
        sets = tuple(f"{k}={_toml(k, v)}" for k, v in values)
        jobs += [Job(f"point-{i:04d}-seed-{s:05d}", int(s), sets, values) for s in seeds]
    return Batch("sweep", base, source, tuple(jobs), tuple(overrides), vary)


def run_sweep(
    scene: Scene | str | Path,
    vary: Mapping[str, Sequence] | Sequence[str],
    out_dir: str | Path,
    *,
    seeds: Sequence[int] | None = None,
    overrides: Sequence[str] = (),
    workers: int | None = None,
    scheduler: str | None = None,
    members: int | None = None,
    store: Storage | str = "all",
    progress: bool = True,
    log: Callable[[str], None] | None = None,
) -> list[dict]:
    """Run a sweep into ``out_dir`` (see :func:`sweep_batch` and
    :func:`simulate.runs.ensemble.run_ensemble`); returns the index entries."""
    batch = sweep_batch(scene, vary, seeds=seeds, overrides=overrides)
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


def _is_int(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def _value(text: str, item: str) -> object:
    if not text:
        raise EnsembleError(f"--vary {item!r}: an empty value")
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _toml(key: str, value: object) -> str:
    """``value`` spelled as TOML for an override."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating) and math.isfinite(value):
        return repr(float(value))
    raise EnsembleError(f"--vary {key}: cannot set {value!r}; give numbers, booleans or strings")


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``simulate sweep`` arguments to ``parser``."""
    parser.add_argument(
        "--vary",
        action="append",
        default=[],
        required=True,
        metavar="SECTION.KEY=START:STOP:COUNT|V1,V2,...",
        help="a scene key and its values; repeat for a grid",
    )
    add_batch_arguments(parser, seeds_required=False)


def main(args: argparse.Namespace) -> int:
    """``simulate sweep``."""
    return run_command(
        args,
        lambda: sweep_batch(args.scene, args.vary, seeds=seeds_of(args), overrides=args.overrides),
    )
