r"""Travelling waves in the Python API: :func:`travelling_wave` and :class:`TravellingWave`.

::

    import simulate

    w = simulate.travelling_wave("fig3", lengths=(1, 10), waves=(1, 2))
    w.report["L_lim_over_lambda_lin"]    # what `simulate travelling-wave --json` prints
    w.lengths_over_lambda_lin, w.speeds_m_per_s
    w.plot("branch.png")

The one-wave branch of a periodic tube is started from a short run, continued
in the tube length with its moving-frame stability, and its loss of
stability bisected (:func:`simulate.travelling.continuation.continue_branch`);
with ``waves`` the bands where k-wave states are stable
(:func:`simulate.travelling.multiwave.stability_band`).  The method and the
report's keys are in ``docs/travelling_waves.md``.
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simulate.api.scenes import Overrides, as_scene
from simulate.scenes.reading import Scene

__all__ = ["TravellingWave", "travelling_wave"]


@dataclass(frozen=True, eq=False)
class TravellingWave:
    """The one-wave travelling branch of a periodic tube, its stability and its end.

    Attributes
    ----------
    branch : simulate.travelling.continuation.Branch
        The branch as computed: its points (waves and their spectra), ends,
        folds, loss of stability and k-wave bands.
    scene : simulate.scenes.reading.Scene
        The scene whose parameters and numerics were used.
    report : dict
        The JSON of ``simulate travelling-wave --json``: ``L_lim_over_lambda_lin``,
        ``branch_end_over_lambda_lin``, ``critical``, ``waves``, ``branch`` (one
        dict per point), ...
    """

    branch: object
    scene: Scene
    report: dict

    def __repr__(self) -> str:
        r = self.report
        return (
            f"TravellingWave({r['scene']!r}: {len(r['branch'])} points, "
            f"L_lim = {r['L_lim_over_lambda_lin']} lambda_lin, "
            f"end = {r['branch_end_over_lambda_lin']} lambda_lin)"
        )

    def to_dict(self) -> dict:
        """The report (``simulate travelling-wave --json``), plain JSON data."""
        return self.report

    def _column(self, key: str) -> np.ndarray:
        return np.array([p[key] for p in self.report["branch"]], dtype=float)

    @property
    def lengths_over_lambda_lin(self) -> np.ndarray:
        """Tube length of each branch point, in units of λ_lin (bisection points left out)."""
        return self._column("length_over_lambda_lin")

    @property
    def speeds_m_per_s(self) -> np.ndarray:
        """Wave speed of each branch point [m/s]."""
        return self._column("speed_m_per_s")

    @property
    def amplitudes(self) -> np.ndarray:
        """Amplitude of the radius strain ε of each branch point."""
        return self._column("amplitude")

    @property
    def growth_rates_per_s(self) -> np.ndarray:
        """Leading long-wave growth rate in the moving frame of each branch point [1/s]."""
        return self._column("leading_growth_rate_per_s")

    def plot(self, path: str | Path | None = None):
        """Speed, amplitude and leading growth rate against L/λ_lin, L_lim and the ends marked.

        Parameters
        ----------
        path
            Also write the picture here (its suffix picks the format).

        Returns
        -------
        matplotlib.figure.Figure
            The figure of :func:`simulate.plots.branch.draw_branch` (closed in
            pyplot when written to ``path``).
        """
        from simulate.plots.branch import draw_branch
        from stability.figure_io import save_figure

        fig = draw_branch(self.report)
        if path is not None:
            save_figure(fig, path)
        return fig


def _number(name: str, value: object, low: float, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not low < float(value) < high:
        raise ValueError(f"{name} must be in ({low:g}, {high:g}), got {value!r}")
    return float(value)


def _lengths(lengths: object) -> tuple[float, float]:
    try:
        a, b = lengths  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ValueError(f"lengths must be (A, B) in lambda_lin, got {lengths!r}") from None
    a, b = _number("lengths[0]", a, 0.0), _number("lengths[1]", b, 0.0)
    if not a < b:
        raise ValueError(f"lengths needs A < B, got {lengths!r}")
    return a, b


def _waves(waves: Iterable[int]) -> list[int]:
    ks = list(waves)
    for k in ks:
        if isinstance(k, bool) or not isinstance(k, numbers.Integral) or not 1 <= k <= 64:
            raise ValueError(f"waves must be integers from 1 to 64, got {k!r}")
    return sorted({int(k) for k in ks})


def travelling_wave(
    scene: Scene | str | Path = "fig3",
    overrides: Overrides = None,
    *,
    lengths: tuple[float, float] = (1.0, 10.0),
    waves: Iterable[int] = (),
    points_per_lambda: int = 64,
    start_periods: float = 20.0,
    bisect_tol: float = 1e-4,
    progress: bool = False,
) -> TravellingWave:
    """Continue the one-wave travelling branch in tube length (as ``simulate travelling-wave``).

    Parameters
    ----------
    scene
        A periodic scene (its parameters, model and numerics), a file or a
        shipped scene's name; default ``"fig3"``.
    overrides
        Keys of the scene to change, as :func:`simulate.api.scenes.load_scene` takes them.
    lengths
        ``(A, B)``: the lengths in λ_lin to continue over.  The start-up run
        is at ``max(A, 1)`` λ_lin; with ``A < 1`` the branch is followed down
        to ``A`` (or its short end) first.
    waves
        Also the bands of wave size where these K-wave states are stable
        (``(1, 2, 3)``; 24 approximates a long tube).
    points_per_lambda
        Grid points per λ_lin, at least 16 (64 converges L_lim; 32 is quick).
    start_periods
        Linear periods of the start-up run.
    bisect_tol
        Width in λ_lin to which the loss of stability is bisected.
    progress
        Show progress bars.

    Returns
    -------
    TravellingWave
        The branch, its scene and its report.

    Raises
    ------
    ValueError
        For bad input, naming the argument: lengths, waves, points_per_lambda,
        start_periods, bisect_tol; a scene that is not periodic or has no
        oscillatory instability (:class:`~simulate.scenes.reading.SceneError`
        for an unknown scene or key).
    RuntimeError
        If the start-up run fails or Newton's method does not converge
        (:class:`simulate.travelling.waves.NewtonFailed`).
    """
    a, b = _lengths(lengths)
    ks = _waves(waves)
    if (
        isinstance(points_per_lambda, bool)
        or not isinstance(points_per_lambda, numbers.Integral)
        or points_per_lambda < 16
    ):
        raise ValueError(f"points_per_lambda must be an integer >= 16, got {points_per_lambda!r}")
    start_periods = _number("start_periods", start_periods, 0.0)
    bisect_tol = _number("bisect_tol", bisect_tol, 0.0, 1.0)
    sc = as_scene(scene, overrides)
    if sc.network is not None:
        raise ValueError(f"{sc.name}: travelling waves are a tube's; this scene is a network")
    if sc.tube.boundary != "periodic":
        raise ValueError(
            f'{sc.name}: travelling waves need [tube] boundary = "periodic", '
            f"got {sc.tube.boundary!r}"
        )
    if sc.lambda_lin_m is None:
        raise ValueError(
            f"{sc.name}: the uniform state has no oscillatory instability (no lambda_lin)"
        )
    from threadpoolctl import threadpool_limits

    from simulate.travelling.branch_report import report
    from simulate.travelling.continuation import Options, continue_branch, grid_size
    from simulate.travelling.multiwave import stability_band
    from simulate.travelling.waves import start_from_simulation

    lam = sc.lambda_lin_m
    opts = Options(points_per_lambda=int(points_per_lambda), bisect_tol=bisect_tol)
    start_at = min(max(a, 1.0), b) * lam  # the start-up run needs a wave that grows fast
    # one BLAS thread: dense LAPACK of these sizes gains nothing from more, and
    # on a shared machine threads contend (as in simulate travelling-wave)
    with threadpool_limits(1):
        t0 = time.perf_counter()
        start = start_from_simulation(
            sc, start_at, grid_size(start_at, lam, opts.points_per_lambda), periods=start_periods
        )
        t_start = time.perf_counter() - t0
        branch = continue_branch(
            sc,
            start,
            b * lam,
            opts,
            L_min=a * lam if a * lam < start_at else None,
            progress=progress,
        )
        branch.wall_s["start_run"] = t_start
        for k in ks:
            branch.bands.append(stability_band(sc, branch, k, opts, progress=progress))
            branch.wall_s[f"waves_{k}"] = branch.bands[-1].wall_s
        out = report(branch, sc, opts)
    return TravellingWave(branch, sc, out)
