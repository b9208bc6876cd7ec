"""Every command of both command lines ends quietly when its reader has gone
(``stability lambda-lin --json | head -1``): no traceback, exit status 141
(128 + SIGPIPE), as Unix tools end; and what a run computed is still saved.

Real processes on real pipes (the installed entry points): a pipe whose read end
is closed before the command starts makes its first write fail, every time.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from stability.pipes import CLOSED_PIPE_STATUS
from tests.timeouts import HUNG_S

pytestmark = pytest.mark.full(reason="true shell pipes: a process per command")

BIN = Path(sys.executable).parent
QUICK = ["--quiet", "--set", "run.periods=1"]

COMMANDS = [
    ["stability", "report"],
    ["stability", "lambda-lin", "--json"],
    ["stability", "criteria", "--symbolic"],
    ["stability", "dispersion"],
    ["stability", "phase-diagram", "--quick", "-o", "pd.png"],
    ["stability", "--help"],
    ["simulate", "--help"],
    ["simulate", "scenes"],
    ["simulate", "scenes", "--keys"],
    ["simulate", "run", "mode", *QUICK, "--json", "-o", "m.npz"],
    ["simulate", "ensemble", "mode", "--seeds", "2", "-o", "e", "--workers", "0", *QUICK],
    [
        "simulate",
        "sweep",
        "mode",
        "--vary",
        "initial.mode=1,2",
        "-o",
        "s",
        "--workers",
        "0",
        *QUICK,
    ],
]


def closed_pipe_run(argv, cwd):
    read, write = os.pipe()
    os.close(read)  # the reader has gone before the first write
    try:
        return subprocess.run(
            [str(BIN / argv[0]), *argv[1:]],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            cwd=cwd,
            timeout=HUNG_S,
        )
    finally:
        os.close(write)


@pytest.mark.parametrize("argv", COMMANDS, ids=" ".join)
def test_a_closed_output_ends_the_command_quietly(argv, tmp_path):
    proc = closed_pipe_run(argv, tmp_path)
    # argparse's --help drops a failed write itself and exits 0
    expected = (0, CLOSED_PIPE_STATUS) if argv[-1] == "--help" else (CLOSED_PIPE_STATUS,)
    assert proc.stderr == "" and proc.returncode in expected, proc.stderr[-2000:]
    if argv[1] == "run":  # the output went nowhere, the result did not
        assert (tmp_path / "m.npz").is_file()


def test_the_plot_command_too(tmp_path):
    made = [str(BIN / "simulate"), "run", "mode", *QUICK, "-o", "m.npz"]
    assert subprocess.run(made, cwd=tmp_path, capture_output=True, timeout=HUNG_S).returncode == 0
    proc = closed_pipe_run(["simulate", "plot", "m.npz"], tmp_path)
    assert proc.stderr == "" and proc.returncode == CLOSED_PIPE_STATUS
    assert (tmp_path / "m.png").is_file()


def test_head_as_the_issue_ran_it(tmp_path):
    # The race of a real `| head -1`: the whole output may fit in the pipe before
    # head exits (status 0) or not (141); quiet either way.
    proc = subprocess.run(
        ["bash", "-c", f"set -o pipefail; {BIN / 'stability'} lambda-lin --json | head -1"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=HUNG_S,
    )
    assert proc.stdout == "{\n" and proc.stderr == ""
    assert proc.returncode in (0, CLOSED_PIPE_STATUS)


def test_an_open_output_is_untouched(capsys):
    from stability.cli import main

    assert main(["lambda-lin", "--json"]) == 0
    assert capsys.readouterr().out.startswith("{")
