"""A user's script that runs an ensemble with the pool's workers works as printed:
no ``if __name__ == "__main__":`` needed, run as a file, as a module, or as a
notebook cell runs (``__main__`` without a file), each print once."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.timeouts import HUNG_S

pytestmark = pytest.mark.full(reason="user scripts with pool workers: a process per worker")

SCRIPT = """\
import simulate

print("top of the script")
runs = simulate.ensemble("mode", seeds=2, directory="runs/m", workers=2,
                         overrides={"run.periods": 1})
print(runs)
"""


@pytest.mark.parametrize(
    "how",
    [
        ["my_script.py"],  # python my_script.py
        ["-m", "my_script"],  # python -m my_script: multiprocessing re-imports it by name
        ["-c", "exec(open('my_script.py').read())"],  # a notebook's __main__ has no file
    ],
    ids=["file", "module", "notebook-like"],
)
def test_a_script_with_workers_runs_once_and_finishes(how, tmp_path):
    (tmp_path / "my_script.py").write_text(SCRIPT)
    proc = subprocess.run(
        [sys.executable, *how], cwd=tmp_path, capture_output=True, text=True, timeout=HUNG_S
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.count("top of the script") == 1, proc.stdout
    assert "2 runs, 2 ok" in proc.stdout
    assert "Traceback" not in proc.stderr and "another command" not in proc.stderr


def test_the_workers_are_children_that_never_saw_the_main_module(tmp_path):
    # the preparation data multiprocessing sends names no main module to run
    code = (
        "import multiprocessing.spawn as spawn, sys\n"
        "from unittest import mock\n"
        "from simulate.runs import pool\n"
        "seen = []\n"
        "real = spawn.get_preparation_data\n"
        "with mock.patch.object(spawn, 'get_preparation_data',\n"
        "                       lambda name: seen.append(real(name)) or seen[-1]):\n"
        "    for i, v in pool.local(abs, [(-1,), (-2,)], 2):\n"
        "        pass\n"
        "print(len(seen), [k for d in seen for k in d if k.startswith('init_main')])\n"
    )
    (tmp_path / "probe.py").write_text(code)
    proc = subprocess.run(
        [sys.executable, "probe.py"], cwd=tmp_path, capture_output=True, text=True, timeout=HUNG_S
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split("\n")[0] == "2 []"
