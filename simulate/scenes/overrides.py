"""``--set`` and ``--unset``: the scene overrides every ``simulate`` subcommand takes.

Kept apart from the scene rules so that building a parser (``simulate --help``)
imports nothing heavy.
"""

from __future__ import annotations

import argparse

__all__ = ["add_override_arguments"]

_SET_HELP = (
    "change a scene key, repeatable; VALUE is TOML (2.5, true, '\"spectral\"'); "
    "--unset SECTION.KEY removes one; every key with its unit and default: "
    "`simulate scenes --keys` (docs/scenes.md)"
)
_UNSET_HELP = (
    "remove a scene key, so that it takes its default (say model.laws.activation: the "
    "paper's law again); repeatable"
)


def add_override_arguments(parser: argparse.ArgumentParser) -> None:
    """``--set SECTION.KEY=VALUE`` and ``--unset SECTION.KEY``, in the order given,
    into ``args.overrides`` (an unset is the item ``~SECTION.KEY``)."""
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help=_SET_HELP,
    )
    parser.add_argument(
        "--unset",
        dest="overrides",
        action="append",
        type=lambda key: f"~{key}",
        metavar="SECTION.KEY",
        help=_UNSET_HELP,
    )
