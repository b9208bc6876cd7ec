"""What a run returns: its fields, its work and its summary (:class:`RunResult`)."""

from __future__ import annotations

import json
import platform
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

from simulate.runs.analysis import (
    classify_outcome,
    classify_pattern,
    dominant_period,
    flow_stats,
    wave_size,
)
from simulate.runs.network_analysis import (
    network_flows,
    network_wave_size,
    point_volumes,
    spreading_rate,
    tracer_spreading,
    tube_frames,
)

__all__ = ["RunResult", "SUMMARY_PERIODS", "run_period", "last_periods_start"]


#: The last periods of a run that :meth:`RunResult.summary` reads.
SUMMARY_PERIODS = 10


def run_period(scene, t: np.ndarray) -> float:
    """The period a run's windows are counted in: the scene's linear period, or,
    for a scene without one (a stable tube), a tenth of the run's times ``t``."""
    return scene.period_s or (t[-1] - t[0]) / 10


def last_periods_start(scene, t: np.ndarray, periods: float) -> float:
    """The time ``periods`` run periods (:func:`run_period`) before the end of ``t``,
    a hair earlier, so that round-off keeps the frame at exactly that time."""
    return float(t[-1] - periods * run_period(scene, t) * (1 + 1e-9))


@dataclass
class RunResult:
    """Fields and work of one run (SI).

    ``eps`` and ``c`` (``c/c*``, the local concentration) have shape
    ``(n_t, N)`` on the final grid, ``z`` the node positions at the last save,
    ``L`` the length at each save, ``Q`` the volume flux at the nodes [m^3/s].

    A network's run holds the cells (interior points) of all its edges in edge
    order: ``edge`` is each cell's edge, ``z`` its position along it, ``L`` the
    network's total length; ``node_eps`` and ``node_c`` are ``(n_t, nodes)``, and
    the network itself is ``scene.network``.  With a ``[tracer]``, ``tracer`` is its
    concentration at the cells (and ``node_tracer`` at a network's nodes).
    """

    scene: object
    t: np.ndarray
    z: np.ndarray
    L: np.ndarray
    eps: np.ndarray
    c: np.ndarray
    Q: np.ndarray
    status: str = "ok"
    message: str = ""
    work: dict = field(default_factory=dict)
    edge: np.ndarray | None = None
    node_eps: np.ndarray | None = None
    node_c: np.ndarray | None = None
    tracer: np.ndarray | None = None
    node_tracer: np.ndarray | None = None

    @property
    def is_network(self) -> bool:
        return self.edge is not None

    def summary(self) -> dict:
        """The observables of :mod:`simulate.runs.analysis` over the last ten periods.

        A network's ``net_flow_m3_per_s`` and ``osc_flow_m3_per_s`` are per cell
        (:func:`~simulate.runs.network_analysis.network_flows`): the mean size of
        the period-mean flux, which circulates around cycles, and of its
        oscillation."""
        sc = self.scene
        n_ok = int(np.sum(np.all(np.isfinite(self.eps), axis=1)))
        if n_ok < 2:  # nothing to analyse: the run failed at its start
            return {
                "status": self.status,
                "message": self.message,
                "seed": sc.initial.seed,
                "t_end_s": float(self.t[0]) if n_ok else None,
                "work": self.work,
            }
        period = run_period(sc, self.t)
        dt = self.t[1] - self.t[0] if len(self.t) > 1 else period
        w = max(2, min(n_ok, int(round(SUMMARY_PERIODS * period / dt)) + 1))
        sl = slice(n_ok - w, n_ok)
        L_end = float(self.L[n_ok - 1])
        if self.is_network:  # per cell: the edges' orientations are arbitrary
            net, osc = network_flows(sc.network, sc.numerics.cells, self.Q[sl])
        else:
            net, osc = flow_stats(self.Q[sl])
        network = {}
        frames = self.eps[sl]  # what the Fig 3 classes read (a periodic tube's)
        if self.is_network:
            periodic = False
            if np.all(sc.network.degree == 2):  # one cycle: the periodic tube's classes
                try:
                    frames, periodic = tube_frames(
                        sc.network, sc.numerics.cells, self.eps[sl], self.node_eps[sl]
                    )
                except ValueError:  # unevenly spaced cells: no tube to read it as
                    periodic = False
            pattern = network_wave_size(
                sc.network, sc.numerics.cells, self.eps[sl], self.node_eps[sl], self.t[sl]
            )
            size = pattern["wave_size_m"]
            network = {"largest_distance_m": pattern["largest_distance_m"]}
            if self.tracer is not None:
                network |= self._tracer_summary(sl, n_ok)
            drift = self._network_volume_drift(n_ok)
        else:
            periodic = sc.tube.boundary == "periodic"
            size = wave_size(sc.parameters.a * (1 + self.eps[sl]), L_end, periodic)
            # The finite-volume end nodes own half cells: the volume is the trapezoid sum.
            w = np.ones(self.eps.shape[-1])
            if not periodic:
                w[[0, -1]] = 0.5
            v0 = np.sum(w * (1 + self.eps[0]) ** 2) * self.L[0]
            v1 = np.sum(w * (1 + self.eps[n_ok - 1]) ** 2) * self.L[n_ok - 1]
            drift = float((v1 - v0) / v0)
        out = {
            "status": self.status,
            "message": self.message,
            "seed": sc.initial.seed,
            "t_end_s": float(self.t[n_ok - 1]),
            "length_m": L_end,
            "wave_size_m": size,
            "wave_size_over_lambda_lin": (
                size / sc.lambda_lin_m if sc.lambda_lin_m and size is not None else None
            ),
            **network,
            "period_s": dominant_period(self.eps[sl], dt),
            "net_flow_m3_per_s": net,
            "osc_flow_m3_per_s": osc,
            "max_abs_eps": float(np.abs(self.eps[sl]).max()),
            "volume_drift": drift if sc.growth is None else None,
            "pattern": classify_pattern(frames) if periodic else None,
            # the pattern, or decayed / stationary (analysis.classify_outcome)
            "outcome": classify_outcome(frames) if periodic else None,
            "work": self.work,
        }
        return out

    def tracer_spreading(self, since: float | None = None, stop: int | None = None) -> dict:
        """A network tracer's spreading from its node over the frames before ``stop``
        (:func:`~simulate.runs.network_analysis.tracer_spreading`; ``since`` [s]
        starts its fit)."""
        sc = self.scene
        if not self.is_network or self.tracer is None:
            raise ValueError("tracer_spreading: the run is not a network run with a [tracer]")
        sl = slice(0, stop)
        return tracer_spreading(
            sc.network, sc.numerics.cells, sc.parameters.a, sc.tracer.node,
            self.tracer[sl], self.node_tracer[sl], self.eps[sl], self.node_eps[sl], self.t[sl],
            since=since,
        )  # fmt: skip

    def _tracer_summary(self, sl: slice, n_ok: int) -> dict:
        """The tracer's effective diffusivity over the summary's window (its frames
        ``sl``) and over the whole run (until it has spread half way), alone and
        over the tracer's own D, and how far it has spread by the end (0 at its
        start, 1 evenly over the network).  The window's rate is local in time:
        a flow circulating around a cycle carries the tracer to and from its start
        and makes it swing (it can read below D, even below 0); the run's averages
        that out."""
        D = self.scene.tracer.D
        run = self.tracer_spreading(stop=n_ok)
        s2, even = run["sigma2_m2"], run["sigma2_even_m2"]
        window = spreading_rate(self.t[:n_ok], s2, even, since=float(self.t[sl.start]))
        out = {"tracer_spread": (s2[-1] - s2[0]) / (even - s2[0])}
        for key, D_eff in (("tracer_D_eff", window), ("tracer_D_eff_run", run["D_eff_m2_per_s"])):
            out[f"{key}_m2_per_s"] = D_eff
            out[f"{key}_over_D"] = None if D_eff is None else D_eff / D
        return out

    def _network_volume_drift(self, n_ok: int) -> float:
        """The relative change of a network's volume from the first frame to frame
        ``n_ok - 1`` (each cell and node weighted by its volume)."""
        sc = self.scene
        w_cells, w_nodes = point_volumes(sc.network, sc.numerics.cells, sc.parameters.a)

        def volume(j):
            return w_cells @ (1 + self.eps[j]) ** 2 + w_nodes @ (1 + self.node_eps[j]) ** 2

        return float(volume(n_ok - 1) / volume(0) - 1)

    def meta(self) -> dict:
        """The ``meta`` record of the run's file: its scene, seed, status, work, versions."""
        return {
            "scene": self.scene.to_dict(),
            "name": self.scene.name,
            "seed": self.scene.initial.seed,
            "status": self.status,
            "message": self.message,
            "c_is": "local concentration c/c*",
            "work": self.work,
            "versions": {
                "active-tube": _our_version(),
                "numpy": np.__version__,
                "python": platform.python_version(),
            },
        }

    def save(self, path: str | Path) -> Path:
        """Write an ``.npz`` with the arrays and the :meth:`meta` as a JSON string."""
        path = Path(path)
        # Not compressed: a run's fields are noisy float64, which zlib shrinks by
        # 7 % at 120 times the time (a Fig 3 run of 100 frames: 0.58 against
        # 0.63 MB, 39 against 0.3 ms); in a batch of 30 Fig 3 runs of 20 periods
        # it took 1.7 of the worker's 6.3 s.
        network = {}
        if self.is_network:
            network = {"edge": self.edge, "node_eps": self.node_eps, "node_c": self.node_c}
        for name in ("tracer", "node_tracer"):
            if getattr(self, name) is not None:
                network[name] = getattr(self, name)
        np.savez(
            path,
            t=self.t,
            z=self.z,
            L=self.L,
            eps=self.eps,
            c=self.c,
            Q=self.Q,
            meta=json.dumps(self.meta()),
            **network,
        )
        return path


@cache
def _our_version() -> str:
    """The installed version of this package (asked once: 4 ms a call, per run of
    an ensemble before)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("active-tube")
    except PackageNotFoundError:  # pragma: no cover - running from a checkout
        return "unknown"
