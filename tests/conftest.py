"""Shared test set-up: a headless matplotlib, figures closed after each test,
a seeded generator, and numpy floating-point errors turned into exceptions so
that a NaN is a failure.  (.ci/run points ACTIVE_TUBE_CACHE at an empty folder,
so CI derives or reads the shipped expressions, never a developer's cache.)

Two tiers: ``pytest`` runs the fast tier, ``pytest --full`` every test.  A test
leaves the fast tier only by a ``full`` marker that says why
(``@pytest.mark.full(reason="...")`` or a module's ``pytestmark``); what the
fast tier must still cover is checked by ``tests/test_tiers.py``.  A command line
that names tests (``-m``, ``-k``, files) picks from every test."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

# XLA's backend optimisation off for the tests' programs (and the commands they start):
# the fast tier took 164 CPU-s with it off against 190-212 with it on (2026-12-22), every
# tolerance holding; the tests' runs are short, so compiling is most of their cost.  Not
# for benchmarks or users' runs (they never load this file); JAX's compilation cache keys
# on XLA_FLAGS, so these programs are never handed to a user's run.  A flag already in
# XLA_FLAGS wins.
if "xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (
        os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0"
    ).strip()

import numpy as np  # noqa: E402
import pytest  # noqa: E402


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--full",
        action="store_true",
        help="run the full suite (CI's); without it only the fast tier runs",
    )


def full_reason(item: pytest.Item) -> str | None:
    """Why ``item`` is in the full tier only, or ``None`` for a fast-tier test."""
    marker = item.get_closest_marker("full")
    if marker is None:
        return None
    reason = marker.kwargs.get("reason", marker.args[0] if marker.args else "")
    if not isinstance(reason, str) or not reason.strip():
        raise pytest.UsageError(f"{item.nodeid}: @pytest.mark.full needs reason='...'")
    return reason


def _selects(config: pytest.Config) -> bool:
    """Whether the command line picks tests itself (``-m``, ``-k``, files or node ids
    other than the test folder): then it picks from every test, so that ``pytest -m
    hard`` and ``pytest tests/figures/test_fig5.py`` run what they name."""
    if config.getoption("markexpr") or config.getoption("keyword"):
        return True
    if config.args_source != pytest.Config.ArgsSource.ARGS:
        return False
    folders = {(config.rootpath / p).resolve() for p in config.getini("testpaths")}
    return any(Path(a.split("::")[0]).resolve() not in folders for a in config.args)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    reasons = {item.nodeid: full_reason(item) for item in items}
    if config.getoption("--full") or _selects(config):
        return
    fast = [item for item in items if reasons[item.nodeid] is None]
    left = [item for item in items if reasons[item.nodeid] is not None]
    if left:
        config.hook.pytest_deselected(items=left)
        items[:] = fast


def pytest_report_header(config: pytest.Config) -> str:
    if config.getoption("--full"):
        return "tier: full (every test)"
    if _selects(config):
        return "tier: the tests named (-m, -k or paths pick from every test)"
    return "tier: fast (pytest --full runs every test)"


@pytest.fixture(autouse=True, scope="session")
def _one_blas_thread():
    # The dense solves of the travelling-wave tests are 10-40x slower with BLAS
    # threads fighting over two shared cores; the 1-D solvers do not use BLAS.
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        yield


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture(autouse=True)
def _fp_errors():
    with np.errstate(invalid="raise", divide="raise", over="raise"):
        yield


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20181001)


os.environ.setdefault("MPLBACKEND", "Agg")
