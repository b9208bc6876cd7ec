"""What a worker does with a chunk of jobs: run them, summarise, trim, serialise.

:func:`execute` runs in a worker process (or on a dask worker): it takes
plain data (the scene's base and source, each run's overrides, the
:class:`~simulate.runs.store.Storage`) and returns, per run, its index fields and
the bytes of its ``.npz``, so that only the command writes the output
directory.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from simulate.runs.store import Storage, one_line, plain
from simulate.scenes.reading import scene_from_dict

__all__ = ["execute", "failure"]


# The engine is imported on a worker's first run, not with this module: the
# command that sends ``execute`` to its workers imports it too, and has no use
# for JAX (0.5 s of its start; see simulate.runs.sharing).
def run(scene, **kwargs):
    """:func:`simulate.runs.runner.run`."""
    from simulate.runs import runner

    return runner.run(scene, **kwargs)


def run_many(scenes, **kwargs):
    """:func:`simulate.runs.runner.run_many`."""
    from simulate.runs import runner

    return runner.run_many(scenes, **kwargs)


def execute(
    base: Mapping, source: str, overrides: Sequence[Sequence[str]], storage: Storage
) -> list[tuple[dict, bytes | None]]:
    """Run the scenes of one chunk together (in a worker): per run, its entry
    fields and the bytes of its ``.npz`` as ``storage`` trims it.

    Never raises: any exception becomes a ``failed`` entry with its one-line
    text.  If the batch as a whole raises (before or while integrating), its
    runs are made one at a time, so each error lands on its own run.
    """
    from simulate.runs.runner import RunFailed

    if len(overrides) > 1:
        start = time.perf_counter()
        try:
            scenes = [scene_from_dict(base, source, overrides=o) for o in overrides]
            results = run_many(scenes, flux_periods=storage.flux_periods())
        except Exception:
            return [execute(base, source, [o], storage)[0] for o in overrides]
        share = (time.perf_counter() - start) / len(scenes)
        return [_entry(r, r.status, r.message, share, storage) for r in results]
    start = time.perf_counter()
    try:
        scene = scene_from_dict(base, source, overrides=overrides[0])
        try:
            result, status, message = run(scene, flux_periods=storage.flux_periods()), "ok", ""
        except RunFailed as exc:
            result, status, message = exc.result, "failed", one_line(exc)
        return [_entry(result, status, message, time.perf_counter() - start, storage)]
    except Exception as exc:
        return [(failure(exc, time.perf_counter() - start), None)]


def _entry(
    result, status: str, message: str, wall: float, storage: Storage
) -> tuple[dict, bytes | None]:
    """A run's index fields (``wall_s``: its share of its batch's time) and file.

    The summary is taken from the whole run, before ``storage`` trims it.
    """
    try:
        summary = plain(result.summary())
    except Exception:  # a partial result too short to summarise
        summary = None
    data = None
    kept = storage.trim(result)
    if kept is not None:
        with tempfile.TemporaryDirectory() as tmp:  # the worker's own, not the output's
            data = kept.save(Path(tmp) / "run.npz").read_bytes()
    message = one_line(message) if message else message
    return {"status": status, "message": message, "wall_s": wall, "summary": summary}, data


def failure(exc: BaseException, wall: float = 0.0) -> dict:
    """The index fields of a run lost to ``exc`` (no result, so no file)."""
    text = one_line(exc)
    message = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    return {"status": "failed", "message": message, "wall_s": wall, "summary": None}
