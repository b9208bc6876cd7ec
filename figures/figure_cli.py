"""What the figure scripts share: the core of their command line and their data file.

Every script runs its simulations (unless ``--plot-only``), writes what it
measured as JSON beside the figure (``-o fig.png`` -> ``fig.json``) and draws the
figure from that JSON, so a figure can always be redrawn without rerunning it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

__all__ = ["figure_parser", "positive_int", "data_path", "read_data", "require_data", "write_data"]


def figure_parser(
    doc: str,
    output: Path,
    *,
    quick: str,
    plot_only: str = "redraw from the JSON",
    runs: str | None = None,
    workers: bool = False,
    scheduler: bool = False,
    seeds: str | None = None,
) -> argparse.ArgumentParser:
    """A parser with the options every figure script has: ``-o/--output``,
    ``--quick`` (help ``quick``), ``--plot-only`` and ``--quiet``; with ``runs`` (its
    help) a ``--runs DIR``, with ``workers`` a ``--workers N`` (default: all
    cores), with ``scheduler`` a ``--scheduler ADDRESS`` (a dask scheduler to run on
    instead), and with ``seeds`` (its help) a ``--seeds N`` (an integer >= 1, default
    None: the script's own).  The script adds its own.  The description is the
    first line of ``doc``."""
    parser = argparse.ArgumentParser(description=doc.split("\n", 1)[0])
    parser.add_argument("-o", "--output", type=Path, default=output)
    parser.add_argument("--quick", action="store_true", help=quick)
    parser.add_argument("--plot-only", action="store_true", help=plot_only)
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    if runs is not None:
        parser.add_argument("--runs", type=Path, default=None, help=runs)
    if workers:
        parser.add_argument(
            "--workers", type=int, default=os.cpu_count() or 1, help="local processes (all cores)"
        )
    if scheduler:
        parser.add_argument(
            "--scheduler",
            default=None,
            metavar="ADDRESS",
            help="a dask.distributed scheduler's address (tcp://host:8786) to run on "
            "instead of local processes",
        )
    if seeds is not None:
        parser.add_argument("--seeds", type=positive_int, default=None, help=seeds)
    return parser


def positive_int(text: str) -> int:
    """An argparse ``type``: an integer >= 1 (``--repeat``, counts)."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def data_path(output: Path) -> Path:
    """The JSON beside the figure ``output``."""
    return Path(output).with_suffix(".json")


def read_data(path: Path) -> dict:
    """The saved data, or ``{}`` if there is none yet."""
    path = Path(path)
    return json.loads(path.read_text()) if path.is_file() else {}


def require_data(path: Path, *, flag: str = "--plot-only") -> dict:
    """The saved data for ``flag`` (redraw only); without it, a one-line error and exit
    status 2."""
    path = Path(path)
    if not path.is_file():
        print(f"error: no data at {path}; run without {flag} first", file=sys.stderr)
        raise SystemExit(2)
    return json.loads(path.read_text())


def _jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON: {type(x).__name__}")


def write_data(path: Path, data: dict, *, indent: int = 1) -> Path:
    """Write ``data`` as JSON (numpy scalars and arrays as numbers and lists)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=indent, default=_jsonable) + "\n")
    return path
