"""The Python API of ``simulate``, re-exported by the package: ``simulate.run(...)``.

* :func:`~simulate.api.scenes.load_scene`: a scene by name or file, with overrides;
* :func:`~simulate.api.result.run`: run a scene, giving a :class:`~simulate.api.result.Result`;
* :func:`~simulate.api.result.load_result`: read a run file (``simulate run -o``);
* :func:`~simulate.api.batch.ensemble`: one run per seed into a directory, giving
  :class:`~simulate.api.batch.Runs`;
* :func:`~simulate.api.batch.sweep`: runs over a grid of scene values, giving
  :class:`~simulate.api.batch.Runs`;
* :func:`~simulate.api.batch.load_runs`: open an ensemble or sweep directory;
* :func:`~simulate.api.travelling.travelling_wave`: the travelling-wave branch, giving
  :class:`~simulate.api.travelling.TravellingWave`;
* the observables of a run's arrays, for windows of one's own
  (:mod:`simulate.runs.analysis`): :func:`~simulate.runs.analysis.wave_size`,
  :func:`~simulate.runs.analysis.dominant_period`,
  :func:`~simulate.runs.analysis.classify_pattern` (into :data:`~simulate.runs.analysis.PATTERNS`)
  and :func:`~simulate.runs.analysis.wilson_interval`;
* where a result was computed, to record beside it (:mod:`simulate.runs.provenance`):
  :func:`~simulate.runs.provenance.machine` and :func:`~simulate.runs.provenance.code_commit`.

Bad input raises a :class:`ValueError` (a :class:`~simulate.scenes.reading.SceneError`
for scenes) whose one-line message names the argument, key or file.
"""

from simulate.api.batch import Runs, ensemble, load_runs, sweep
from simulate.api.result import Result, load_result, run
from simulate.api.scenes import load_scene
from simulate.api.travelling import TravellingWave, travelling_wave
from simulate.runs.analysis import (
    PATTERNS,
    classify_pattern,
    dominant_period,
    wave_size,
    wilson_interval,
)
from simulate.runs.provenance import code_commit, machine
from simulate.scenes.reading import Scene, SceneError, shipped_scenes

__all__ = [
    "PATTERNS",
    "Result",
    "Runs",
    "Scene",
    "SceneError",
    "TravellingWave",
    "classify_pattern",
    "code_commit",
    "dominant_period",
    "ensemble",
    "load_result",
    "load_runs",
    "load_scene",
    "machine",
    "run",
    "shipped_scenes",
    "sweep",
    "travelling_wave",
    "wave_size",
    "wilson_interval",
]
