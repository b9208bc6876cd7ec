"""Running and importing the figure scripts from the tests."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path
from types import ModuleType

from tests.timeouts import HUNG_S

FIGURES = Path(__file__).resolve().parents[2] / "figures"


def load(name: str) -> ModuleType:
    """The script ``figures/<name>.py`` as a module (for its helpers)."""
    spec = importlib.util.spec_from_file_location(f"figure_{name}", FIGURES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # a script's dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def run_quick(
    name: str, out: Path, *extra: str, timeout: float = HUNG_S
) -> tuple[dict, subprocess.CompletedProcess]:
    """Run ``figures/<name>.py --quick --quiet -o out`` (and ``extra``); check that it
    succeeded and wrote the figure (PNG, PDF) and its JSON; return the JSON and the run."""
    argv = [sys.executable, str(FIGURES / f"{name}.py"), "--quick", "--quiet", "-o", str(out)]
    done = subprocess.run([*argv, *extra], capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr[-2000:]
    for suffix in (".png", ".pdf", ".json"):
        assert out.with_suffix(suffix).stat().st_size > 0
    return json.loads(out.with_suffix(".json").read_text()), done
