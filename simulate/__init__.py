"""Simulations of the active tube of Julien & Alim (PNAS 2018): scenes, runs, ensembles, waves.

The Python API (the functions of :mod:`simulate.api`)::

    import simulate

    scene = simulate.load_scene("fig3", {"run.periods": 20})
    r = simulate.run(scene)                    # a Result: r.t, r.z, r.eps, r.summary
    r.plot("fig3.png"); r.save("fig3.npz")     # the picture and file of the commands
    runs = simulate.ensemble("fig3", seeds=8)  # Runs: runs.counts(), runs.summaries()
    w = simulate.travelling_wave("fig3", lengths=(1, 10))

The names are imported on first use, so ``import simulate`` (and every
``simulate`` command, which imports this package first) stays cheap: the
scenes load sympy and the runs JAX only when called.  The modules below hold
the work: :mod:`simulate.scenes`, :mod:`simulate.engine`, :mod:`simulate.runs`,
:mod:`simulate.travelling`, :mod:`simulate.plots`, :mod:`simulate.commands`.
"""

from __future__ import annotations

import importlib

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


def __getattr__(name: str):
    # PEP 562: the API is imported when one of its names is first asked for.
    if name in __all__:
        value = getattr(importlib.import_module("simulate.api"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'simulate' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
