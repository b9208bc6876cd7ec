"""Where and with what a result was computed: recorded with benchmarks and figures."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import subprocess
from pathlib import Path

__all__ = ["machine", "code_commit"]


def machine() -> dict:
    """Date, cores, CPU model, Python/numpy/scipy versions and the load average now."""
    import numpy
    import scipy

    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {
        "date": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "nproc": os.cpu_count(),
        "cpu": cpu,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "platform": platform.platform(),
        "loadavg": load,
    }


def code_commit() -> dict:
    """The commit of the ``simulate`` package imported: a checkout (its last commit
    touching ``simulate/`` and any uncommitted changes there), or a snapshot
    exported with ``git archive`` with a ``COMMIT`` file beside it."""
    import simulate

    where = Path(simulate.__file__).resolve().parent.parent
    if (where / "COMMIT").is_file():
        return {"commit": (where / "COMMIT").read_text().strip(), "dirty": [], "path": str(where)}

    def git(*args):
        try:
            done = subprocess.run(["git", *args], cwd=where, capture_output=True, text=True)
        except OSError:  # no git on this machine
            return ""
        return done.stdout.strip()

    return {
        "commit": git("log", "-1", "--format=%h", "--", "simulate"),
        "dirty": git("status", "--porcelain", "--", "simulate").splitlines(),
        "path": str(where),
    }
