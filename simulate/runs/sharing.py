"""What the runs of one batch share, from their scenes alone: the batching key
(:func:`shared_key`) and the save times (:func:`save_times`).

Kept apart from :mod:`simulate.runs.runner` so that a command that only plans
and stores runs (an ensemble's or a sweep's parent process, whose workers
integrate) groups them without importing the engine and JAX (0.5 s a process).
"""

from __future__ import annotations

import json

import numpy as np

from simulate.padding import network_sizes

__all__ = ["shared_key", "save_times"]


def shared_key(scene) -> str:
    """What the members of one batch share: scenes with equal keys can be run
    together by :func:`~simulate.runs.runner.run_many`.

    Static (in the key: it selects the compiled program, or the batch's one
    schedule): the grid's method and ``n``, the boundary, the effects, the
    coupling, the model's laws and constants, the stepper, ``rtol``/``atol`` or
    ``dt_s``, the regularisation's kind, the presence of ``[flow]``, the number
    of frames, and a growing tube's whole tube, growth and run (its grid doubles
    at the same times for every member).

    A network's edges, lengths, radii and cells are traced too: networks whose
    grids pad to the same sizes (:func:`simulate.padding.network_sizes`) batch.

    Traced (not in the key: each member has its own value in the same
    program): ``[initial]`` (seeds, noise, modes, a saved state), and without
    growth ``[parameters]``, ``tube.length_m``, ``run.t_end_s`` and
    ``run.save_every_s`` (the frame count being equal), ``numerics.cutoff_fraction``
    (the cut-off wavenumber is traced; the finite-volume grid's static
    ``cutoff`` switch is then on for the batch when any member's cut removes a
    mode) and the ``[flow]`` values.
    """
    data = scene.to_dict()
    data.pop("initial", None)
    if scene.network is not None:
        # a network's wiring, lengths, radii and cells are traced: only its grid's
        # padded sizes select the program
        data["network"] = network_sizes(scene.network, scene.numerics.cells)
        data["numerics"].pop("cells_per_lambda")
    if scene.growth is None:
        data.pop("parameters")
        if scene.network is None:
            data["tube"].pop("length_m")
        data.pop("flow", None)
        data["flow"] = scene.flow is not None
        data["run"] = {"frames": len(save_times(scene))}
        data["numerics"].pop("cutoff_fraction")
    return json.dumps(data, sort_keys=True, default=str)


def save_times(scene) -> np.ndarray:
    """The times a run of ``scene`` saves at: every ``save_every_s`` from 0, and
    ``t_end_s`` (the last interval clipped)."""
    r = scene.run
    t = np.arange(0.0, r.t_end_s + 0.5 * r.save_every_s, r.save_every_s)
    t[-1] = min(t[-1], r.t_end_s)
    return t
