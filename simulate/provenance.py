"""Where and with what a result was computed: recorded with benchmarks and figures."""

from __future__ import annotations

import datetime as _dt
import os
import platform
from pathlib import Path

__all__ = ["machine"]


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
