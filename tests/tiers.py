"""Markers for the two tiers (``pytest`` fast, ``pytest --full`` all; see conftest)."""

from __future__ import annotations

from collections.abc import Iterable

import pytest


def fast_first(values: Iterable, keep: int, reason: str) -> list:
    """``values`` for ``parametrize``: the first ``keep`` in the fast tier, the rest
    marked ``full`` with ``reason`` (each case its own compiled program or derivation,
    where the first already checks the claim)."""
    mark = pytest.mark.full(reason=reason)
    return [v if i < keep else pytest.param(*_args(v), marks=mark) for i, v in enumerate(values)]


def _args(v) -> tuple:
    # parametrize's several names take a tuple per case; one name takes the value itself
    return v if isinstance(v, tuple) else (v,)
