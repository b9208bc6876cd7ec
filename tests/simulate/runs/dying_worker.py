"""Imported by each pool worker in the fault-injection tests (``ACTIVE_TUBE_WORKER_INIT``):
the worker kills itself when it starts a run of a seed in ``ACTIVE_TUBE_TEST_DIE_ON``
(only the first time if ``ACTIVE_TUBE_TEST_DIE_MARKER`` names a file, which then
remembers that it did)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

from simulate.runs import task

_SEEDS = {int(s) for s in os.environ.get("ACTIVE_TUBE_TEST_DIE_ON", "").split(",") if s}
_MARKER = os.environ.get("ACTIVE_TUBE_TEST_DIE_MARKER") or None
_run = task.run


def _dying_run(scene, **kwargs):
    marker = Path(_MARKER) if _MARKER else None
    if scene.initial.seed in _SEEDS and not (marker and marker.exists()):
        if marker:
            marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return _run(scene, **kwargs)


task.run = _dying_run
