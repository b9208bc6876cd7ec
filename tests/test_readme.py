"""The README works as printed: its shell and Python blocks, in the order printed,
in a fresh folder, the Python ones as scripts (``python block.py``, with the pool's
workers), and no file a command wrote is lost to a later one.

The set-up blocks' installs are CI's own (``.ci/run`` runs the second one as
it is); what follows their ``&&`` runs here, but for ``pytest``, which is this
suite.  Minutes, not seconds: it is the user's path, every command as typed.
"""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.timeouts import HUNG_S

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCK = re.compile(r"^```(sh|python|text)\n(.*?)^```$", re.DOTALL | re.MULTILINE)

pytestmark = [
    pytest.mark.full(
        reason="runs every README block as printed, ensembles and scripts with workers (minutes)"
    ),
    pytest.mark.xdist_group("readme"),
]


def blocks() -> list[tuple[str, str]]:
    """The README's fenced blocks, in order: ``(language, text)``."""
    return BLOCK.findall(README.read_text(encoding="utf-8"))


def runnable(text: str) -> str:
    """A set-up line without its install (``pip install -e . && stability report``)."""
    lines = []
    for line in text.splitlines():
        if line.startswith("pip install"):
            line = line.partition("&&")[2].strip()
            if line == "pytest":  # this suite itself
                continue
        lines.append(line)
    return "\n".join(lines)


def digests(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in folder.rglob("*.npz")
    }


@pytest.fixture(scope="module")
def readme(tmp_path_factory):
    """Every shell and Python block run in order in one folder: ``[(language, text,
    process, the .npz files and their digests after it)]``."""
    folder = tmp_path_factory.mktemp("readme")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    env.setdefault("MPLBACKEND", "Agg")
    done = []
    for i, (language, text) in enumerate(blocks()):
        if language == "text":
            continue
        if language == "sh":
            argv = ["bash", "-euo", "pipefail", "-c", runnable(text)]
        else:
            script = folder / f"readme_block_{i}.py"
            script.write_text(text, encoding="utf-8")
            argv = [sys.executable, script.name]
        proc = subprocess.run(
            argv, cwd=folder, env=env, capture_output=True, text=True, timeout=HUNG_S
        )
        done.append((language, text, proc, digests(folder)))
        if proc.returncode != 0:
            break  # the later blocks may need this one's files
    return folder, done


def test_every_block_runs_as_printed(readme):
    _, done = readme
    assert len(done) == sum(lang != "text" for lang, _ in blocks())
    for language, text, proc, _ in done:
        assert proc.returncode == 0, f"{language} block\n{text}\nfailed:\n{proc.stderr[-3000:]}"
        assert "Traceback" not in proc.stderr, text


def test_no_command_replaces_a_file_an_earlier_one_wrote(readme):
    _, done = readme
    seen: dict[str, str] = {}
    for _, text, _, files in done:
        for name, digest in seen.items():
            if name.startswith("runs/"):  # ensembles keep their runs: a resume keeps files
                continue
            assert files.get(name) == digest, f"{name} was replaced or removed by\n{text}"
        seen |= files
    assert {"fig3.npz", "fig3-spectral.npz", "fig3-continued.npz", "fig3-mu.npz"} <= set(seen)


def test_the_python_blocks_run_once_with_their_workers(readme):
    # the pool's workers do not run the user's script again: each print once
    _, done = readme
    python = [proc for language, _, proc, _ in done if language == "python"]
    assert len(python) >= 2
    simulate_block = python[-1]
    assert simulate_block.stdout.count("{'one-wave'") == 1, simulate_block.stdout
    assert "is being written by another command" not in simulate_block.stderr


def test_the_ensemble_ends_with_its_class_table(readme):
    folder, done = readme
    ensemble = next(proc for _, text, proc, _ in done if "simulate ensemble fig3" in text)
    import simulate

    runs = simulate.load_runs(folder / "runs" / "fig3")
    assert len(runs) == 16
    for name, (share, low, high) in runs.shares().items():
        assert re.search(
            rf"^  {name}\s+\d+\s+{100 * share:.1f} %  \[{100 * low:.1f}, {100 * high:.1f}\]",
            ensemble.stdout,
            re.MULTILINE,
        ), name
    assert (folder / "runs" / "fig3.png").is_file()
