r"""Many runs in the Python API: :func:`ensemble`, :func:`sweep`, :func:`load_runs`, :class:`Runs`.

::

    import simulate

    runs = simulate.ensemble("fig3", seeds=8, directory="runs/fig3", workers=2)
    runs.counts()                    # runs per Fig 3 pattern class
    runs.shares()                    # their shares, with Wilson 95 % intervals
    runs.summaries()                 # one dict per run: seed, values, summary
    for result in runs: ...          # each stored run as a simulate.Result
    runs.plot("fig3-runs.png")       # the picture of `simulate plot DIR`

    grid = simulate.sweep("fig2_periodic", {"tube.length": [1.5, 3.0]}, directory="runs/f2")
    simulate.load_runs("runs/fig3")  # a directory written before (or by the command)

The runs go through the machinery of ``simulate ensemble`` and ``simulate
sweep`` (:func:`simulate.runs.ensemble.run_ensemble`,
:func:`simulate.runs.sweep.run_sweep`): the same directory, index and files,
stored as they finish, resumed when called again on the same directory.  A
:class:`Runs` reads only that directory, so it opens the commands' output too.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simulate.api.result import Result, load_result
from simulate.api.scenes import Overrides, override_items
from simulate.scenes.reading import Scene

__all__ = ["Runs", "ensemble", "load_runs", "sweep"]


@dataclass(frozen=True)
class Runs:
    """The runs of an ensemble or sweep directory: its index, its results, their summaries.

    Attributes
    ----------
    directory : pathlib.Path
        The directory (``index.json`` and one ``.npz`` per stored run).
    index : dict
        ``index.json`` as read (its format is in :mod:`simulate.runs.ensemble`).
    """

    directory: Path
    index: dict

    @property
    def kind(self) -> str:
        """``"ensemble"`` or ``"sweep"``."""
        return self.index["kind"]

    @property
    def entries(self) -> list[dict]:
        """The index entry of each run (name, seed, values, status, summary, file)."""
        return self.index["runs"]

    @property
    def scene(self) -> Scene:
        """The scene the runs share, before each run's seed and varied values.

        Rebuilt from the index (its ``initial.seed`` is not recorded: the
        scene's default, 0, stands in).

        Raises
        ------
        ValueError
            If the recorded scene is not valid (naming the index).
        """
        from simulate.scenes.reading import SceneError, scene_from_dict

        try:
            return scene_from_dict(self.index["scene"], str(self.index.get("source", "index")))
        except (SceneError, KeyError) as exc:
            where = self.directory / "index.json"
            raise ValueError(f"{str(where)!r}: its recorded scene is not valid: {exc}") from None

    @property
    def vary(self) -> dict:
        """A sweep's varied keys and their values (empty for an ensemble)."""
        return dict(self.index.get("vary") or {})

    def __len__(self) -> int:
        return len(self.entries)

    def __repr__(self) -> str:
        ok = sum(e["status"] == "ok" for e in self.entries)
        return f"Runs({self.kind}, {str(self.directory)!r}: {len(self)} runs, {ok} ok)"

    def __iter__(self) -> Iterator[Result]:
        """Each run that stored a file, read as a :class:`~simulate.api.result.Result`."""
        for entry in self.entries:
            if entry.get("file"):
                yield load_result(self.directory / entry["file"])

    def __getitem__(self, run: int | str) -> Result:
        """The run at position ``run`` of the index, or the run named ``run`` (``"seed-00003"``).

        Raises
        ------
        KeyError
            For a name that is not in the index, or a run that stored no file.
        """
        entries = self.entries
        if isinstance(run, int | np.integer):
            entry = entries[run]
        else:
            found = [e for e in entries if e["run"] == run]
            if not found:
                raise KeyError(f"{run!r} is not a run of {self.directory}")
            entry = found[0]
        if not entry.get("file"):
            raise KeyError(f"{entry['run']} stored no file ({entry['status']}: {entry['message']})")
        return load_result(self.directory / entry["file"])

    def summaries(self) -> list[dict]:
        """One flat dict per run, in index order: its table row.

        The keys are ``run``, ``seed``, each varied key (a sweep's),
        ``status``, ``message``, then the summary's observables (those of
        ``simulate run --json``, from the whole run, ``work`` left out); a run
        without a summary has only the first ones.
        """
        rows = []
        for e in self.entries:
            row = {"run": e["run"], "seed": e.get("seed"), **(e.get("values") or {})}
            row |= {"status": e["status"], "message": e.get("message", "")}
            summary = e.get("summary") or {}
            row |= {k: v for k, v in summary.items() if k not in row and k != "work"}
            rows.append(row)
        return rows

    def table(self):
        """:meth:`summaries` as a :class:`pandas.DataFrame`, one row per run.

        Raises
        ------
        ModuleNotFoundError
            Without pandas (then use :meth:`summaries`, the same rows as dicts).
        """
        try:
            import pandas as pd
        except ModuleNotFoundError:
            raise ModuleNotFoundError(
                "Runs.table needs pandas; Runs.summaries() gives the same rows as dicts"
            ) from None
        return pd.DataFrame(self.summaries())

    def counts(self) -> dict[str, int]:
        """Runs per Fig 3 pattern class, among the ok runs that have one (periodic tubes)."""
        from simulate.plots.batch import batch_counts

        return batch_counts(self.index)

    def shares(self) -> dict[str, tuple[float, float, float]]:
        """Share of each Fig 3 class among the classified runs, with its Wilson 95 % interval.

        Returns
        -------
        dict
            ``{class: (share, low, high)}`` over :data:`simulate.runs.analysis.PATTERNS`,
            from :meth:`counts` (the bars of :meth:`plot`); ``(0, 0, 1)`` each
            when no run has a class (a tube that is not periodic).
        """
        from simulate.runs.analysis import class_shares

        classes = [
            (e.get("summary") or {}).get("pattern") for e in self.entries if e["status"] == "ok"
        ]
        return {c: (share, low, high) for c, (_, share, low, high) in class_shares(classes).items()}

    def plot(self, path: str | Path | None = None):
        """The picture of ``simulate plot DIR``: class shares, wave sizes, a few kymographs.

        Parameters
        ----------
        path
            Also write the picture here (its suffix picks the format).

        Returns
        -------
        matplotlib.figure.Figure
            The figure (closed in pyplot when written to ``path``).

        Raises
        ------
        ValueError
            For a picture path with an unknown format or that cannot be written.
        """
        from simulate.plots.batch import draw_batch
        from stability.figure_io import save_figure

        fig = draw_batch(self.directory)
        if path is not None:
            save_figure(fig, path)
        return fig


def load_runs(directory: str | Path) -> Runs:
    """Open an ensemble or sweep directory (written by the API or the commands).

    Raises
    ------
    ValueError
        If ``directory`` has no ``index.json``, or it is not an ensemble or
        sweep index (one line naming it).
    """
    from simulate.plots.batch import read_index

    directory = Path(directory)
    if directory.is_file():
        raise ValueError(
            f"{str(directory)!r} is a file, not an ensemble or sweep directory; "
            "read a run file with simulate.load_result"
        )
    return Runs(directory, read_index(directory))


@contextlib.contextmanager
def _directory(directory: str | Path | None, kind: str) -> Iterator[Path]:
    """``directory``, or a new temporary one, removed again if the input was bad."""
    if directory is not None:
        yield Path(directory)
        return
    out = Path(tempfile.mkdtemp(prefix=f"simulate-{kind}-"))  # kept: the runs are read from it
    try:
        yield out
    except ValueError:  # bad input, refused before anything ran: leave nothing behind
        shutil.rmtree(out, ignore_errors=True)
        raise


def _seeds(seeds: int | Iterable[int]) -> list[int]:
    if isinstance(seeds, bool):
        raise ValueError(f"seeds must be a number of runs or a list of seeds, got {seeds!r}")
    if isinstance(seeds, int | np.integer):
        if seeds < 1:
            raise ValueError(f"seeds must be >= 1 runs, got {seeds}")
        return list(range(int(seeds)))
    return list(seeds)


def ensemble(
    scene: Scene | str | Path,
    seeds: int | Iterable[int],
    directory: str | Path | None = None,
    *,
    overrides: Overrides = None,
    workers: int | None = None,
    scheduler: str | None = None,
    members: int | None = None,
    store: str = "all",
    progress: bool = False,
) -> Runs:
    """Run ``scene`` once per seed into ``directory`` (as ``simulate ensemble``).

    Parameters
    ----------
    scene
        A :class:`~simulate.scenes.reading.Scene`, a scene file or a shipped
        scene's name.
    seeds
        The values of ``initial.seed`` (distinct, >= 0), or a number ``N`` of
        runs: seeds ``0, ..., N-1``.
    directory
        Where the runs are stored; default a new temporary directory, kept
        (:attr:`Runs.directory` names it).  A directory holding runs of the
        same scene is resumed: only the runs not yet done are made.
    overrides
        Keys of the scene to change, as :func:`simulate.api.scenes.load_scene`
        takes them (not ``initial.seed``).
    workers
        Local processes (default: all cores; 0: one after another in this process).
    scheduler
        The address of a dask scheduler (``"tcp://host:8786"``) to run on
        instead of local processes (as ``--scheduler``); needs ``dask.distributed``.
    members
        Runs integrated together as one array (default: spread over the workers).
    store
        What each run's file keeps: ``"all"`` frames, the ``"last:K"``
        periods, or ``"summary"`` (no file; the index holds the summary).
    progress
        Show a progress bar counting runs.

    Returns
    -------
    Runs
        The directory's runs (this ensemble's, and any it held before).

    Raises
    ------
    ValueError
        For bad input, before anything runs: an unknown scene or key
        (:class:`~simulate.scenes.reading.SceneError`), bad seeds, workers,
        members or store, a directory that holds another scene, or a file.
    """
    from simulate.runs.ensemble import run_ensemble

    with _directory(directory, "ensemble") as out:
        run_ensemble(
            scene,
            _seeds(seeds),
            out,
            overrides=override_items(overrides),
            workers=workers,
            scheduler=scheduler,
            members=members,
            store=store,
            progress=progress,
        )
    return load_runs(out)


def sweep(
    scene: Scene | str | Path,
    vary: Mapping[str, Sequence] | Sequence[str],
    directory: str | Path | None = None,
    *,
    seeds: int | Iterable[int] | None = None,
    overrides: Overrides = None,
    workers: int | None = None,
    scheduler: str | None = None,
    members: int | None = None,
    store: str = "all",
    progress: bool = False,
) -> Runs:
    """Run ``scene`` over the grid of ``vary`` into ``directory`` (as ``simulate sweep``).

    Parameters
    ----------
    scene
        A :class:`~simulate.scenes.reading.Scene`, a scene file or a shipped
        scene's name.  The varied keys are set on the file as written, so a
        length in units of λ_lin stays in those units.
    vary
        ``{"section.key": [values...], ...}``: the Cartesian product of the
        values, the first key varying slowest; or ``--vary`` items
        (``["tube.length=0.5:4:15"]``).
    seeds
        Seeds run at each point (a list, or a number ``N``: ``0, ..., N-1``);
        default the scene's own seed.
    directory, overrides, workers, scheduler, members, store, progress
        As for :func:`ensemble`.

    Returns
    -------
    Runs
        The directory's runs; each entry's ``values`` holds its point.

    Raises
    ------
    ValueError
        For bad input, before anything runs (as for :func:`ensemble`; also a
        key both varied and overridden, or a point with an invalid value).
    """
    from simulate.runs.sweep import run_sweep

    with _directory(directory, "sweep") as out:
        run_sweep(
            scene,
            vary,
            out,
            seeds=None if seeds is None else _seeds(seeds),
            overrides=override_items(overrides),
            workers=workers,
            scheduler=scheduler,
            members=members,
            store=store,
            progress=progress,
        )
    return load_runs(out)
