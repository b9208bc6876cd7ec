r"""Pictures of a run and of an ensemble or sweep directory: ``simulate plot``.

::

    simulate plot RUN.npz [-o FILE]   # kymograph, flux at mid-tube, power spectrum
    simulate plot DIR [-o FILE]       # class shares, wave sizes, a few kymographs

A run picture shows what :meth:`simulate.runs.result.RunResult.summary` reads, over
the same window (the last ten linear periods of the finite frames, or the
whole run when the parameters have no linear period): the kymograph of
:math:`\epsilon(z,t)`, the flux :math:`Q` at mid-tube against time (the window
shaded), and the time-averaged spatial power spectrum of the radius
(:func:`simulate.runs.analysis.spatial_spectrum`) with the wave size marked.  The
title gives the scene, the seed, the Fig 3 class and the wave size, and what
the run changes of the paper's model (parameters, coupling, laws, effects).

A directory picture is drawn by :mod:`simulate.plots.batch`.

Only the file formats are relied on (the ``.npz`` of
:meth:`~simulate.runs.result.RunResult.save` and the index), with
:mod:`simulate.runs.analysis` for the observables and :func:`stability.analyse`
for the linear period, so this module does not depend on the engine.
Bad input raises :class:`PlotError` (a :class:`ValueError`) with one line
naming the file; on the command line that is exit status 2.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simulate.runs.analysis import classify_pattern, spatial_spectrum, wave_size

__all__ = [
    "ARRAYS",
    "PlotError",
    "RunView",
    "SavedRun",
    "configure",
    "draw_run",
    "kymograph",
    "main",
    "plot",
    "read_run",
    "run_view",
]

#: The arrays of a run file.
ARRAYS = ("t", "z", "L", "eps", "c", "Q")
#: The arrays of a network run's file besides: each cell's edge, the node values.
NETWORK_ARRAYS = ("edge", "node_eps", "node_c")
#: A tracer's concentration, at the cells (and a network's nodes).
TRACER_ARRAYS = ("tracer", "node_tracer")


class PlotError(ValueError):
    """Input that cannot be drawn; the one-line message names the file."""


@dataclass(frozen=True)
class SavedRun:
    """The arrays (SI) and ``meta`` of one run file, as written by ``RunResult.save``."""

    path: Path
    t: np.ndarray
    z: np.ndarray
    L: np.ndarray
    eps: np.ndarray
    c: np.ndarray
    Q: np.ndarray
    meta: dict
    edge: np.ndarray | None = None
    node_eps: np.ndarray | None = None
    node_c: np.ndarray | None = None
    tracer: np.ndarray | None = None
    node_tracer: np.ndarray | None = None

    @property
    def scene(self) -> dict:
        """The run's scene as data (``Scene.to_dict()``)."""
        return self.meta["scene"]

    @property
    def is_network(self) -> bool:
        return self.edge is not None

    @functools.cached_property
    def network(self):
        """A network run's :class:`~stability.network.Network` (its scene records it in SI)."""
        from simulate.scenes.network import build_network

        return build_network(
            self.scene["network"], str(self.path), lambda_lin_m=None,
            a=float(self.scene["parameters"]["a"]), base_dir=self.path.parent,
        )  # fmt: skip

    @functools.cached_property
    def period_s(self) -> float | None:
        """The linear period of the run's parameters (None if there is none)."""
        return _linear_scales(self.scene)[1]


def read_run(path: str | Path) -> SavedRun:
    """Read a run file, checking that it is one.

    Raises
    ------
    PlotError
        If ``path`` is missing, not an ``.npz`` or lacks a run's arrays or meta.
    """
    path = Path(path)
    what = f"{str(path)!r} is not a run file of simulate"
    try:
        data = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise PlotError(f"{str(path)!r}: no such file") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        raise PlotError(f"{what} (not an .npz archive)") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise PlotError(f"{what} (a single array, not an .npz archive)")
    with data:
        missing = [name for name in (*ARRAYS, "meta") if name not in data.files]
        if missing:
            raise PlotError(f"{what} (no {missing[0]!r} array)")
        arrays = {name: np.asarray(data[name], dtype=float) for name in ARRAYS}
        if all(name in data.files for name in NETWORK_ARRAYS):
            arrays |= {name: np.asarray(data[name]) for name in NETWORK_ARRAYS}
        arrays |= {name: np.asarray(data[name]) for name in TRACER_ARRAYS if name in data.files}
        meta_text = str(data["meta"])
    try:
        meta = json.loads(meta_text)
        scene = meta["scene"]
        float(scene["parameters"]["a"])
        if "edge" in arrays:
            dict(scene["network"])
        else:
            str(scene["tube"]["boundary"])
    except (ValueError, KeyError, TypeError) as exc:
        raise PlotError(f"{what} (its meta has no scene: {_one_line(exc)})") from None
    if arrays["eps"].ndim != 2 or arrays["eps"].shape[0] != arrays["t"].shape[0]:
        raise PlotError(f"{what} (eps is not one row per saved time)")
    return SavedRun(path=path, meta=meta, **arrays)


@dataclass(frozen=True)
class RunView:
    """What a run picture shows: the analysis window and the observables on it.

    ``window`` indexes the frames (rows of ``eps``); ``kymograph`` is
    ``eps[window]``; ``frequency`` [1/m] and ``power`` the spectrum that
    ``wave_size_m`` is read from; ``pattern`` is None for a tube that is not
    periodic; ``period_s`` the linear period (None if there is none).
    """

    window: slice
    kymograph: np.ndarray
    frequency: np.ndarray
    power: np.ndarray
    wave_size_m: float
    lambda_lin_m: float | None
    period_s: float | None
    pattern: str | None


def _linear_scales(scene: dict) -> tuple[float | None, float | None]:
    """λ_lin and the linear period of a recorded scene, or None where missing."""
    import stability

    try:
        r = stability.analyse(scene=scene)
    except (ValueError, RuntimeError):  # not analysable: the summary has no period either
        return None, None
    return r.lambda_lin_m, r.period_s


def run_view(run: SavedRun) -> RunView:
    """The window and observables of ``run``, as :meth:`RunResult.summary` computes them.

    Raises
    ------
    PlotError
        If the run has fewer than two finite frames.
    """
    n_ok = int(np.sum(np.all(np.isfinite(run.eps), axis=1)))
    if n_ok < 2:
        raise PlotError(f"{str(run.path)!r} has fewer than two finite frames: nothing to draw")
    lambda_lin, period = _linear_scales(run.scene)
    span = period or (run.t[-1] - run.t[0]) / 10
    dt = run.t[1] - run.t[0]
    w = max(2, min(n_ok, int(round(10 * span / dt)) + 1))
    window = slice(n_ok - w, n_ok)
    a = run.scene["parameters"]["a"] * (1 + run.eps[window])
    periodic = run.scene["tube"]["boundary"] == "periodic"
    L_end = float(run.L[n_ok - 1])
    frequency, power = spatial_spectrum(a, L_end, periodic)
    return RunView(
        window=window,
        kymograph=run.eps[window],
        frequency=frequency,
        power=power,
        wave_size_m=wave_size(a, L_end, periodic),
        lambda_lin_m=lambda_lin,
        period_s=period,
        pattern=classify_pattern(run.eps[window]) if periodic else None,
    )


def _title(run: SavedRun, view: RunView) -> str:
    size = f"wave size {view.wave_size_m * 1e3:.4g} mm"
    if view.lambda_lin_m:
        size += f" = {view.wave_size_m / view.lambda_lin_m:.3g} $\\lambda_{{lin}}$"
    name = run.meta.get("name", run.path.stem)
    text = f"{name}, seed {run.meta.get('seed')}: {view.pattern or 'no class (not periodic)'}"
    text += f", {size}"
    changed = changed_from_paper(run.scene)
    if changed:
        text += "\n" + changed
    if run.meta.get("status", "ok") != "ok":
        text += f"\nrun {run.meta['status']}: {run.meta.get('message', '')}"
    return text


def changed_from_paper(scene: dict) -> str:
    """What a recorded scene changes of the paper's model: its parameters that
    differ, its coupling and laws if not the paper's ("" for the paper's model)."""
    from stability.parameters import Parameters

    paper = Parameters().as_dict()
    given = scene.get("parameters", {})
    parts = [f"{k} = {v:.4g}" for k, v in given.items() if k in paper and v != paper[k]]
    model = scene.get("model", {})
    if model.get("coupling", "local") != "local":
        parts.append(f"{model['coupling']} coupling")
    parts += [f"{law} = {text}" for law, text in (model.get("laws") or {}).items()]
    parts += [f"{k} = {v:g}" for k, v in (model.get("constants") or {}).items()]
    off = [e for e, on in (scene.get("effects") or {}).items() if not on]
    if off:
        parts.append("without " + ", ".join(off))
    return ("not the paper's: " + ", ".join(parts)) if parts else ""


def kymograph(ax, run: SavedRun, view: RunView, fig) -> None:
    """``eps(z, t)`` over the window, time across, position up."""
    t = run.t[view.window]
    dt = t[1] - t[0]
    L = run.L[view.window]
    fixed = np.allclose(L, L[-1], rtol=1e-12)
    top, label = (L[-1] * 1e3, "z [mm]") if fixed else (1.0, "z / L(t)")
    limit = float(np.abs(view.kymograph).max()) or 1.0
    image = ax.imshow(
        view.kymograph.T,
        origin="lower",
        aspect="auto",
        extent=(t[0] - dt / 2, t[-1] + dt / 2, 0.0, top),  # pixels centred on the saves
        cmap="RdBu_r",
        vmin=-limit,
        vmax=limit,
        interpolation="nearest",
    )
    ax.set_xlabel("t [s]")
    ax.set_ylabel(label)
    fig.colorbar(image, ax=ax, label=r"$\epsilon$")


def draw_run(run: SavedRun | str | Path):
    """A matplotlib Figure of one run: kymograph, flux at mid-tube, power spectrum.

    The kymograph image holds ``eps[window].T`` and the spectrum line the
    power of :func:`run_view`, unchanged.
    """
    import matplotlib.pyplot as plt

    run = run if isinstance(run, SavedRun) else read_run(run)
    if run.is_network:
        from simulate.plots.network import draw_network_run

        return draw_network_run(run)
    view = run_view(run)
    fig = plt.figure(figsize=(11.0, 7.0), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, height_ratios=(3, 2))
    kymo = fig.add_subplot(grid[0, :])
    kymograph(kymo, run, view, fig)
    span = run.t[view.window.stop - 1] - run.t[view.window.start]
    kymo.set_title(
        f"strain over the last {span / view.period_s:.3g} linear periods"
        if view.period_s
        else "strain over the whole run (no linear period)"
    )

    flux = fig.add_subplot(grid[1, 0])
    n_ok = view.window.stop
    mid = run.Q.shape[1] // 2
    flux.plot(run.t[:n_ok], run.Q[:n_ok, mid], color="C0", lw=0.8)
    flux.axvspan(run.t[view.window.start], run.t[n_ok - 1], color="0.9", label="window")
    flux.set_xlabel("t [s]")
    flux.set_ylabel(r"Q at mid-tube [m$^3$/s]")
    flux.legend(loc="upper left", fontsize=8)

    spec = fig.add_subplot(grid[1, 1])
    q = view.frequency[1:] * 1e-3  # 1/mm
    power = view.power[1:]
    spec.semilogy(q, power, ".-" if len(q) < 100 else "-", color="C2")
    spec.axvline(1e-3 / view.wave_size_m, color="k", ls=":", label="1 / wave size")
    spec.set_xlabel("spatial frequency [1/mm]")
    spec.set_ylabel(r"power of a, $|\mathrm{DFT}|^2$ averaged over the window [m$^2$]")
    right = min(q[-1], 8e-3 / view.wave_size_m)
    spec.set_xlim(0, right)
    shown = power[(q <= right) & (power > 0)]
    if shown.size:  # the shown frequencies' range, the round-off floor cut at 12 decades
        low = max(shown.min(), 1e-12 * shown.max())
        spec.set_ylim(low / 2, 2 * shown.max())
    spec.legend(fontsize=8)
    fig.suptitle(_title(run, view), fontsize=10)
    return fig


def plot(source: str | Path, output: str | Path | None = None) -> Path:
    """Draw a run file or an ensemble/sweep directory to ``output``; return the path.

    ``output`` defaults to ``RUN.png`` beside a run file and ``DIR.png``
    beside a directory; its suffix picks the format.

    Raises
    ------
    PlotError
        For a source that is neither, or an output that cannot be written.
    """
    import matplotlib

    matplotlib.use("Agg")
    from stability.figure_io import save_figure

    source = Path(source)
    if source.is_dir():
        from simulate.plots.batch import draw_batch

        fig = draw_batch(source)
        default = source.with_name(source.resolve().name + ".png")
    elif source.exists():
        fig = draw_run(source)
        default = source.with_suffix(".png")
    else:
        raise PlotError(f"{str(source)!r}: no such file or directory")
    try:
        return save_figure(fig, output if output is not None else default)
    except ValueError as exc:
        raise PlotError(f"-o {exc}") from None


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, KeyError):  # str(KeyError) is the bare key
        return f"no key {exc}"
    return " ".join(str(exc).split()) or type(exc).__name__


# ----------------------------------------------------------------------
# The command
# ----------------------------------------------------------------------
def configure(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``simulate plot``."""
    parser.description = (
        "Draw a run file (kymograph, flux at mid-tube, power spectrum) or an ensemble or"
        " sweep directory (class shares, wave sizes, kymographs)."
    )
    parser.add_argument(
        "source", metavar="RUN.npz|DIR", help="a run file or an ensemble/sweep directory"
    )
    parser.add_argument(
        "-o", "--output", help="the picture to write (default RUN.png or DIR.png beside it)"
    )
    parser.add_argument(
        "--animate",
        metavar="OUT.gif",
        help="a network run: also write an animation of its last periods (.gif; .mp4 needs ffmpeg)",
    )


def main(args: argparse.Namespace) -> int:
    """Run ``simulate plot``; 2 for bad input, with one line on stderr."""
    try:
        path = plot(args.source, args.output)
        if args.animate:
            movie = animate(args.source, args.animate)
    except PlotError as exc:
        print(f"simulate: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    if args.animate:
        print(f"wrote {movie}")
    return 0


def animate(source: str | Path, output: str | Path) -> Path:
    """Write the animation of a network run file to ``output``.

    Raises
    ------
    PlotError
        If ``source`` is not a network run, or the output cannot be written.
    """
    import matplotlib

    matplotlib.use("Agg")
    run = read_run(source)
    if not run.is_network:
        raise PlotError(f"--animate: {str(source)!r} is a tube's run; animations are of networks")
    from simulate.plots.network import animate_network

    try:
        return animate_network(run, output)
    except (OSError, ValueError, RuntimeError) as exc:
        raise PlotError(f"--animate {str(output)!r}: {_one_line(exc)}") from None
