"""The API reference builds with Sphinx, warnings as errors: a broken docstring fails here."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.timeouts import HUNG_S

pytestmark = pytest.mark.full(reason="builds the Sphinx reference (20 s)")

DOCS = Path(__file__).resolve().parents[1] / "docs" / "api"


def test_api_reference_builds_without_warnings(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-E", "-W", "--keep-going", "-q", "-b", "html"]
        + [str(DOCS), str(tmp_path / "html")],
        capture_output=True,
        text=True,
        timeout=HUNG_S,
    )
    assert proc.returncode == 0, proc.stderr
    page = (tmp_path / "html" / "modules.html").read_text(encoding="utf-8")
    for name in (
        "stability.api.analyse",
        "stability.api.Analysis",
        "simulate.plots.run.draw_run",
        "simulate.api.result.Result",
        "simulate.api.result.run",
    ):
        assert f'id="{name}"' in page, name
    assert "travelling_wave" in (tmp_path / "html" / "tutorial.html").read_text()  # included
