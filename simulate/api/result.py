r"""One run in the Python API: :func:`run` a scene, :func:`load_result` a run file, :class:`Result`.

::

    import simulate

    r = simulate.run("fig3", {"run.periods": 20})   # a Result
    r.t, r.z, r.eps                                  # numpy arrays; eps is (len(t), len(z))
    r.summary["pattern"], r.summary["wave_size_m"]   # what `simulate run --json` prints
    r.plot("fig3.png")                               # the picture of `simulate plot`
    r.save("fig3.npz")                               # the file of `simulate run -o`
    simulate.load_result("fig3.npz").to_xarray()     # an xarray.Dataset (dims t, z)

A :class:`Result` wraps the engine's :class:`~simulate.runs.result.RunResult`
(the arrays, the scene, the work) with the summary computed once; the file
format is :meth:`RunResult.save <simulate.runs.result.RunResult.save>`'s and
the picture :func:`simulate.plots.run.draw_run`'s, unchanged.
"""

from __future__ import annotations

import functools
import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simulate.api.scenes import Overrides, as_scene
from simulate.runs.result import RunResult
from simulate.scenes.reading import Scene, SceneError, scene_from_dict

__all__ = ["Result", "load_result", "run"]


@dataclass(frozen=True, eq=False)
class Result:
    """The fields, work and summary of one run (SI units).

    Attributes
    ----------
    record : simulate.runs.result.RunResult
        The engine's record of the run, which the properties below read.
    path : pathlib.Path or None
        The file it was read from (:func:`load_result`); None for a fresh run.
    """

    record: RunResult
    path: Path | None = None

    @functools.cached_property
    def summary(self) -> dict:
        """The observables of :meth:`RunResult.summary <simulate.runs.result.RunResult.summary>`.

        The dict ``simulate run --json`` prints, without its ``output`` key:
        status, seed, wave size, period, flows, pattern class (periodic
        tubes), work; computed on first use (a timed run does not pay for it).
        For a file that stored only the last periods of a run (an ensemble's
        ``--store last:K``) it is the summary of the frames stored; for a run
        that stopped too early to be summarised, its status, message, seed and work.
        """
        record = self.record
        try:
            return record.summary()
        except Exception as exc:
            if record.status == "ok":
                raise
            # a run that stopped too early to summarise (as simulate.runs.task records it)
            return {
                "status": record.status,
                "message": f"{record.message}; no summary: {exc}",
                "seed": record.scene.initial.seed,
                "work": record.work,
            }

    @property
    def t(self) -> np.ndarray:
        """Save times [s], shape ``(n_t,)``."""
        return self.record.t

    @property
    def z(self) -> np.ndarray:
        """Node positions at the last save [m], shape ``(n_z,)``."""
        return self.record.z

    @property
    def L(self) -> np.ndarray:
        """Tube length at each save [m], shape ``(n_t,)`` (it changes only on a growing tube)."""
        return self.record.L

    @property
    def eps(self) -> np.ndarray:
        r"""Radius strain :math:`\epsilon=a/a^*-1`, shape ``(n_t, n_z)``."""
        return self.record.eps

    @property
    def c(self) -> np.ndarray:
        """Local concentration ``c/c*``, shape ``(n_t, n_z)``."""
        return self.record.c

    @property
    def Q(self) -> np.ndarray:
        """Volume flux at the nodes [m^3/s], shape ``(n_t, n_z)``."""
        return self.record.Q

    @property
    def scene(self) -> Scene:
        """The validated scene that was run."""
        return self.record.scene

    @property
    def network(self):
        """A network run's :class:`stability.network.Network` (None for a tube)."""
        return self.record.scene.network

    @property
    def edge(self) -> np.ndarray | None:
        """A network run: the edge of each cell (column of :attr:`eps`), else None."""
        return self.record.edge

    @property
    def node_eps(self) -> np.ndarray | None:
        """A network run: the strain at the nodes, shape ``(n_t, nodes)``, else None."""
        return self.record.node_eps

    @property
    def node_c(self) -> np.ndarray | None:
        """A network run: ``c/c*`` at the nodes, shape ``(n_t, nodes)``, else None."""
        return self.record.node_c

    @property
    def tracer(self) -> np.ndarray | None:
        """A run with a ``[tracer]``: its concentration at the cells (a tube's nodes),
        shape ``(n_t, n_z)``, else None."""
        return self.record.tracer

    @property
    def node_tracer(self) -> np.ndarray | None:
        """A network run with a ``[tracer]``: its concentration at the nodes, else None."""
        return self.record.node_tracer

    def tracer_spreading(self, since: float | None = None) -> dict:
        """How a network run's tracer spreads from its node: its mean square distance
        along the network per frame and its effective diffusivity
        (:func:`simulate.runs.network_analysis.tracer_spreading`, fitted from
        ``since`` [s], default the first frame).

        Raises
        ------
        ValueError
            If the run is not a network run with a ``[tracer]``.
        """
        return self.record.tracer_spreading(since=since)

    def mode_projection(self, periods: float = 10, end_s: float | None = None):
        """A network run's last ``periods`` split over the network's spatial modes.

        The modes are the Laplacian eigenmodes of the run's grid, the shapes of
        the linear theory's modes on a network of equal radii
        (:mod:`simulate.runs.network_modes`), each with the tube's growth rate at
        its wavenumber under the scene's parameters and model.

        Parameters
        ----------
        periods
            The window: the last linear periods of the run (its finite frames).
        end_s
            The window's end [s] instead (its ``periods`` before it), to follow
            the make-up of a run stored whole from its linear phase on.

        Returns
        -------
        simulate.runs.network_modes.ModeProjection
            Each mode's wavenumber, share and growth rate; the dominant mode, its
            growth rank and the two largest shares' quadrature.

        Raises
        ------
        ValueError
            If the run is not a network run.
        """
        from simulate.runs.network_modes import project_onto_modes
        from simulate.runs.result import last_periods_start
        from stability.spectrum import eigenvalues

        r, sc = self.record, self.scene
        if not r.is_network:
            raise ValueError("mode_projection: the run is not a network run")
        ok = np.all(np.isfinite(r.eps), axis=1)
        if end_s is not None:
            ok &= r.t <= end_s * (1 + 1e-12)
        window = ok & (r.t >= last_periods_start(sc, r.t[ok], periods)) if ok.any() else ok
        if np.sum(window) < 2:
            raise ValueError(f"mode_projection: fewer than two frames before end_s = {end_s}")

        def growth(k):
            return eigenvalues(sc.parameters, k, sc.model).real.max(axis=0)

        return project_onto_modes(
            sc.network, sc.numerics.cells, sc.parameters.a,
            r.eps[window], r.node_eps[window], r.t[window], growth=growth,
        )  # fmt: skip

    @property
    def work(self) -> dict:
        """Steps, rejected steps, right-hand-side evaluations, step sizes and wall time."""
        return self.record.work

    @property
    def status(self) -> str:
        """``"ok"``, ``"failed"`` or ``"interrupted"`` (then :attr:`message` says why)."""
        return self.record.status

    @property
    def message(self) -> str:
        """Why the run stopped early; empty for an ``ok`` run."""
        return self.record.message

    def __repr__(self) -> str:
        where = f", path={str(self.path)!r}" if self.path else ""
        net = self.network
        space = (
            f"{len(self.z)} nodes" if net is None else f"{len(self.z)} cells on {net.n_edges} edges"
        )
        return (
            f"Result({self.scene.name!r}, seed={self.scene.initial.seed}, "
            f"status={self.status!r}, t=[{self.t[0]:.6g}..{self.t[-1]:.6g}] s "
            f"in {len(self.t)} saves, {space}{where})"
        )

    def _saved(self):
        """The run as :func:`simulate.plots.run.draw_run` reads a file (no file written)."""
        from simulate.plots.run import SavedRun

        r = self.record
        return SavedRun(
            path=self.path or Path(f"{self.scene.name}.npz"),
            t=r.t,
            z=r.z,
            L=r.L,
            eps=r.eps,
            c=r.c,
            Q=r.Q,
            meta=r.meta(),
            edge=r.edge,
            node_eps=r.node_eps,
            node_c=r.node_c,
            tracer=r.tracer,
            node_tracer=r.node_tracer,
        )

    def plot(self, path: str | Path | None = None):
        """The picture of ``simulate plot RUN.npz``: kymograph, flux at mid-tube, power spectrum.

        Parameters
        ----------
        path
            Also write the picture here (its suffix picks the format: ``.png``,
            ``.pdf``, ``.svg``, ...).

        Returns
        -------
        matplotlib.figure.Figure
            The figure (closed in pyplot when written to ``path``).

        Raises
        ------
        ValueError
            If the run has fewer than two finite frames, or ``path`` has an
            unknown format or cannot be written (the message names it).
        """
        from simulate.plots.run import draw_run
        from stability.figure_io import save_figure

        fig = draw_run(self._saved())
        if path is not None:
            save_figure(fig, path)
        return fig

    def save(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write the run to ``path``: the ``.npz`` that ``simulate run -o`` writes.

        The file is written atomically (a ``.part`` file beside it, then
        renamed) and its folder made if missing; ``.npz`` is appended to a
        name without it, as numpy does.  An existing file is replaced only with
        ``overwrite=True`` (``simulate run --force``), and never the saved run
        this one started from (``[initial] state``).

        Returns
        -------
        pathlib.Path
            The file written.

        Raises
        ------
        FileExistsError
            If ``path`` exists and ``overwrite`` is false (one line naming it).
        ValueError
            If ``path`` is a directory, this run's initial state, or cannot be
            written (the message names it).
        """
        from simulate.commands.main import OutputError, refuse_existing, save_result

        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        if path.is_dir():
            raise ValueError(f"save: {str(path)!r} is a directory; give the .npz file to write")
        try:
            refuse_existing(path, force=True, state=self.scene.initial.state)
        except OutputError:
            raise ValueError(
                f"save: {str(path)!r} is this run's initial state ([initial] state); "
                "save the continued run to another file"
            ) from None
        if path.exists() and not overwrite:
            raise FileExistsError(f"save: {str(path)!r} exists; pass overwrite=True to replace it")
        try:
            return save_result(self.record, path, overwrite=overwrite)
        except FileExistsError:
            raise FileExistsError(
                f"save: {str(path)!r} appeared while saving; pass overwrite=True to replace it"
            ) from None
        except OSError as exc:
            raise ValueError(f"save: cannot write {str(path)!r}: {exc.strerror or exc}") from None

    def to_xarray(self):
        """The run as an :class:`xarray.Dataset` (dimensions ``t``, ``z``; metadata in attributes).

        Variables ``eps``, ``c``, ``Q`` on ``(t, z)`` and ``L`` on ``t``, each
        with ``units`` and ``long_name``; coordinates ``t`` [s] and ``z`` [m].
        The attributes are netCDF-safe: ``name``, ``seed``, ``status``,
        ``message``, ``boundary``, ``lambda_lin_m`` and ``period_s`` (where the
        scene has them), and as JSON strings ``scene`` (its ``to_dict()``),
        ``summary`` and ``work``.

        Raises
        ------
        ModuleNotFoundError
            Without xarray (``pip install 'active-tube[xarray]'``).
        """
        try:
            import xarray as xr
        except ModuleNotFoundError:
            raise ModuleNotFoundError(
                "to_xarray needs xarray: pip install 'active-tube[xarray]'"
            ) from None
        from simulate.runs.store import plain

        sc = self.scene
        network = sc.network is not None
        field = ("t", "cell") if network else ("t", "z")
        attrs = {
            "name": sc.name,
            "seed": int(sc.initial.seed),
            "status": self.status,
            "message": self.message,
            "boundary": "network" if network else sc.tube.boundary,
            **({"lambda_lin_m": sc.lambda_lin_m} if sc.lambda_lin_m else {}),
            **({"period_s": sc.period_s} if sc.period_s else {}),
            "scene": json.dumps(plain(sc.to_dict())),
            "summary": json.dumps(plain(self.summary)),
            "work": json.dumps(plain(self.work)),
        }
        data = {
            "eps": (field, self.eps, {"units": "1", "long_name": "radius strain a/a* - 1"}),
            "c": (field, self.c, {"units": "1", "long_name": "local concentration c/c*"}),
            "Q": (field, self.Q, {"units": "m^3/s", "long_name": "volume flux"}),
            "L": (
                "t",
                self.L,
                {"units": "m", "long_name": "total length" if network else "tube length"},
            ),
        }
        coords = {"t": ("t", self.t, {"units": "s", "long_name": "time"})}
        if network:
            data["node_eps"] = (
                ("t", "node"),
                self.node_eps,
                {"units": "1", "long_name": "strain at the nodes"},
            )
            data["node_c"] = (
                ("t", "node"),
                self.node_c,
                {"units": "1", "long_name": "c/c* at the nodes"},
            )
            coords["z"] = ("cell", self.z, {"units": "m", "long_name": "position along its edge"})
            coords["edge"] = ("cell", self.edge, {"long_name": "the cell's edge"})
            coords["node"] = (
                "node",
                [str(n) for n in sc.network.nodes],
                {"long_name": "node name"},
            )
        else:
            coords["z"] = (
                "z",
                self.z,
                {"units": "m", "long_name": "node position at the last save"},
            )
        return xr.Dataset(data, coords=coords, attrs=attrs)


def run(scene_or_name: Scene | str | Path, overrides: Overrides = None, progress: bool = False):
    """Run a scene and return its :class:`Result`.

    Parameters
    ----------
    scene_or_name
        A :class:`~simulate.scenes.reading.Scene`, a scene file, or the name
        of a shipped scene (``"fig3"``).
    overrides
        Keys to change first, as :func:`simulate.api.scenes.load_scene` takes
        them (``{"run.periods": 10, "initial.seed": 3}``).
    progress
        Show a progress bar counting linear periods.

    Returns
    -------
    Result
        The run.  A run that stopped early (``status`` ``"failed"`` or
        ``"interrupted"``) is returned too, with what it had computed and a
        :class:`RuntimeWarning`; check :attr:`Result.status`, as for
        :func:`scipy.integrate.solve_ivp`.

    Raises
    ------
    SceneError
        For an unknown scene or override key, or an invalid value (one line
        naming the file and the key).
    ValueError
        For an initial state that is not a tube (the radius through zero).
    """
    from simulate.runs.runner import RunFailed
    from simulate.runs.runner import run as run_scene
    from simulate.scenes.initial import InitialStateError

    scene = as_scene(scene_or_name, overrides)
    if scene.resolution_warning:
        warnings.warn(scene.resolution_warning, stacklevel=2)
    try:
        record = run_scene(scene, progress=bool(progress))
    except InitialStateError as exc:
        raise InitialStateError(f"{Path(scene.source).name}: {exc}") from None
    except RunFailed as exc:
        record = exc.result
        warnings.warn(f"{scene.name}: run {record.status}: {exc}", RuntimeWarning, stacklevel=2)
    return Result(record)


def load_result(path: str | Path) -> Result:
    """Read a run file written by ``simulate run -o``, :meth:`Result.save` or an ensemble.

    Parameters
    ----------
    path
        The ``.npz`` file.

    Returns
    -------
    Result
        The run, its scene rebuilt from the file's record and its summary
        recomputed from the arrays stored.

    Raises
    ------
    ValueError
        If ``path`` is missing, a directory, or not a run file of
        ``simulate`` (one line naming it).
    """
    from simulate.plots.run import read_run

    path = Path(path)
    if path.is_dir():
        raise ValueError(
            f"{str(path)!r} is a directory, not a run file; "
            "open an ensemble or sweep directory with simulate.load_runs"
        )
    saved = read_run(path)  # PlotError, a ValueError naming the file
    meta = saved.meta
    try:
        scene = scene_from_dict(saved.scene, str(meta.get("name") or path.stem))
    except SceneError as exc:
        raise ValueError(f"{str(path)!r}: its recorded scene is not valid: {exc}") from None
    record = RunResult(
        scene=scene,
        t=saved.t,
        z=saved.z,
        L=saved.L,
        eps=saved.eps,
        c=saved.c,
        Q=saved.Q,
        status=str(meta.get("status", "ok")),
        message=str(meta.get("message", "")),
        work=dict(meta.get("work") or {}),
        edge=saved.edge,
        node_eps=saved.node_eps,
        node_c=saved.node_c,
        tracer=saved.tracer,
        node_tracer=saved.node_tracer,
    )
    return Result(record, path)
