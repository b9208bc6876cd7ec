"""The toolkit's commands run in the test's own process.

A command's ``main(argv)`` with its output captured, its exit status returned and the
working directory set, so that a test of the command line costs what the command
computes: no new interpreter importing JAX (2-4 CPU-s each), and the programs the
process has compiled already are reused.  What only a separate process shows (signals,
the installed entry points, a closed pipe) is tested through subprocesses elsewhere.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Completed:
    """What a command did: ``subprocess.CompletedProcess``'s fields that tests read."""

    returncode: int
    stdout: str
    stderr: str


def run_main(
    main: Callable[[list[str]], int], *args: str, cwd: Path | str | None = None
) -> Completed:
    """``main(list(args))`` in this process, in ``cwd``; its exit status and output.

    ``SystemExit`` (argparse's errors and ``--help``) gives its code, as the shell would
    see it.  Signal handlers a command installs are put back afterwards.
    """
    out, err = io.StringIO(), io.StringIO()
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        # numpy's default error handling, as in a user's process (the suite raises)
        with (
            contextlib.redirect_stdout(out),
            contextlib.redirect_stderr(err),
            np.errstate(divide="warn", over="warn", under="ignore", invalid="warn"),
        ):
            try:
                code = main([str(a) for a in args])
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
                if isinstance(exc.code, str):
                    print(exc.code, file=err)
    finally:
        os.chdir(here)
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    return Completed(int(code or 0), out.getvalue(), err.getvalue())


def simulate(*args: str, cwd: Path | str | None = None) -> Completed:
    """The ``simulate`` command, in process."""
    from simulate.commands.main import main

    return run_main(main, *args, cwd=cwd)


def stability(*args: str, cwd: Path | str | None = None) -> Completed:
    """The ``stability`` command, in process."""
    from stability.cli import main

    return run_main(main, *args, cwd=cwd)
