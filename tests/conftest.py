"""Shared test set-up: a headless matplotlib, figures closed after each test,
a seeded generator, and numpy floating-point errors turned into exceptions so
that a NaN is a failure.  (.ci/run points ACTIVE_TUBE_CACHE at an empty folder,
so CI derives or reads the shipped expressions, never a developer's cache.)"""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402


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
