r"""The picture of an ensemble or sweep directory (``simulate plot DIR``).

It reads ``DIR/index.json`` (the format is in :mod:`simulate.runs.ensemble`) and
shows the shares of the Fig 3 pattern classes among the ok runs that have one,
with Wilson 95 % intervals (:func:`simulate.runs.analysis.wilson_interval`); the wave
sizes, as a histogram for an ensemble or against the first varied value for a
sweep; and the kymographs of up to three runs, spread over the index, drawn as
:func:`simulate.plots.run.draw_run` draws them.  The class counts come from the
index's summaries, which the batch wrote from the same window the run picture
uses.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from simulate.plots.run import PlotError, _one_line, kymograph, read_run, run_view
from simulate.runs.analysis import PATTERNS, wilson_interval

__all__ = ["KYMOGRAPHS", "axis_label", "batch_counts", "draw_batch", "read_index"]

#: Kymographs in a directory picture.
KYMOGRAPHS = 3


def read_index(directory: str | Path) -> dict:
    """``DIR/index.json`` of an ensemble or sweep, checked.

    Raises
    ------
    PlotError
        If there is no index or it is not one.
    """
    directory = Path(directory)
    path = directory / "index.json"  # simulate.runs.store.INDEX, named here to need only the format
    if not path.is_file():
        raise PlotError(f"{str(directory)!r} has no index.json: not an ensemble or sweep directory")
    try:
        index = json.loads(path.read_text(encoding="utf-8"))
        kind, runs = index["kind"], index["runs"]
        for entry in runs:
            entry["run"], entry["status"]  # noqa: B018 - the keys every entry has
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise PlotError(
            f"{str(path)!r} is not an ensemble or sweep index ({_one_line(exc)})"
        ) from None
    if kind not in ("ensemble", "sweep"):
        raise PlotError(f"{str(path)!r} is an index of kind {kind!r}, not ensemble or sweep")
    return index


def batch_counts(index: dict) -> dict[str, int]:
    """Runs per Fig 3 class among the ok runs that have one (periodic tubes)."""
    classes = [
        (e.get("summary") or {}).get("pattern") for e in index["runs"] if e["status"] == "ok"
    ]
    return {name: sum(c == name for c in classes) for name in PATTERNS}


def _wave_sizes(index: dict) -> tuple[list[dict], bool]:
    """The ok runs with a wave size, and whether all are in units of λ_lin."""
    runs = [
        e
        for e in index["runs"]
        if e["status"] == "ok" and (e.get("summary") or {}).get("wave_size_m") is not None
    ]
    relative = bool(runs) and all(e["summary"].get("wave_size_over_lambda_lin") for e in runs)
    return runs, relative


def axis_label(key: str) -> str:
    """A varied key with its unit (``tube.length [lambda_lin]``), from the scene keys."""
    from simulate.scenes.keys import KEYS

    section, _, name = key.partition(".")
    unit = next((k.unit for k in KEYS.get(section, ()) if k.name == name), "")
    return f"{key} [{unit}]" if unit and unit != "-" else key


def _classes_panel(ax, index: dict) -> None:
    counts = batch_counts(index)
    n = sum(counts.values())
    if n == 0:
        ax.text(0.5, 0.5, "no pattern classes\n(not a periodic tube)", ha="center", va="center")
        ax.set_axis_off()
        return
    share = [counts[name] / n for name in PATTERNS]
    bounds = [wilson_interval(counts[name], n) for name in PATTERNS]
    # Clipped at 0: for a count of 0 the Wilson bound is 0 only up to round-off.
    err = np.clip(
        [
            [s - lo for s, (lo, _) in zip(share, bounds, strict=True)],
            [hi - s for s, (_, hi) in zip(share, bounds, strict=True)],
        ],
        0,
        None,
    )
    bars = ax.bar(range(len(PATTERNS)), share, yerr=err, capsize=3, color="C0")
    ax.bar_label(bars, labels=[str(counts[name]) for name in PATTERNS], fontsize=8)
    ax.set_xticks(range(len(PATTERNS)), PATTERNS, rotation=30, ha="right", fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel(f"share of {n} classified runs (Wilson 95 %)")


def _sizes_panel(ax, index: dict) -> None:
    runs, relative = _wave_sizes(index)
    if not runs:
        ax.text(0.5, 0.5, "no wave sizes", ha="center", va="center")
        ax.set_axis_off()
        return
    key = "wave_size_over_lambda_lin" if relative else "wave_size_m"
    sizes = np.array([e["summary"][key] for e in runs]) * (1 if relative else 1e3)
    label = r"wave size / $\lambda_{lin}$" if relative else "wave size [mm]"
    varied = list(index.get("vary") or {})
    if index["kind"] == "sweep" and varied:
        values = [e.get("values", {}).get(varied[0]) for e in runs]
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
            x = np.array(values, dtype=float)
        else:  # a list of words (say boundaries): one column each
            names = list(dict.fromkeys(map(str, values)))
            x = np.array([names.index(str(v)) for v in values], dtype=float)
            ax.set_xticks(range(len(names)), names)
        ax.plot(x, sizes, "o", color="C1")
        ax.set_xlabel(
            axis_label(varied[0]) + (f" (and {', '.join(varied[1:])})" if varied[1:] else "")
        )
        ax.set_ylabel(label)
    else:
        ax.hist(sizes, bins=min(20, max(5, len(sizes) // 2)), color="C1")
        ax.set_xlabel(label)
        ax.set_ylabel("runs")


def draw_batch(directory: str | Path):
    """A matplotlib Figure of an ensemble or sweep directory.

    The class bars have heights ``count / n`` (:func:`batch_counts`); the
    kymographs hold the runs' ``eps[window].T`` as in :func:`draw_run`.
    """
    import matplotlib.pyplot as plt

    directory = Path(directory)
    index = read_index(directory)
    runs = index["runs"]
    ok = [e for e in runs if e["status"] == "ok" and e.get("file")]
    # First, middle and last: spread over a sweep's points.
    picks = np.unique(np.linspace(0, len(ok) - 1, min(KYMOGRAPHS, len(ok))).round().astype(int))
    shown = [ok[i] for i in picks]
    fig = plt.figure(figsize=(12.0, 8.0), constrained_layout=True)
    grid = fig.add_gridspec(2, max(KYMOGRAPHS, 2) * 2)
    if sum(batch_counts(index).values()):
        _classes_panel(fig.add_subplot(grid[0, :KYMOGRAPHS]), index)
        _sizes_panel(fig.add_subplot(grid[0, KYMOGRAPHS:]), index)
    else:  # no pattern classes (not a periodic tube): the wave sizes take the row
        _sizes_panel(fig.add_subplot(grid[0, :]), index)
    for i, entry in enumerate(shown):
        ax = fig.add_subplot(grid[1, 2 * i : 2 * i + 2])
        run = read_run(directory / entry["file"])
        values = ", ".join(f"{k}={v}" for k, v in (entry.get("values") or {}).items())
        if run.is_network:  # the network at the run's last frame
            from simulate.plots.network import draw_snapshot

            fig.colorbar(draw_snapshot(ax, run, -1), ax=ax, label=r"$\epsilon$")
            ax.set_title(f"{entry['run']}" + (f"\n{values}" if values else ""), fontsize=9)
            continue
        view = run_view(run)
        kymograph(ax, run, view, fig)
        label = f"{entry['run']}: {view.pattern or 'no class'}"
        ax.set_title(label + (f"\n{values}" if values else ""), fontsize=9)
    failed = sum(e["status"] != "ok" for e in runs)
    source = Path(str(index.get("source", directory.name))).stem
    where = "" if directory.resolve().name == source else f" ({directory.resolve().name})"
    fig.suptitle(
        f"{index['kind']} of {source}{where}: {len(runs)} runs,"
        f" {len(runs) - failed} ok, {failed} failed",
        fontsize=11,
    )
    return fig
