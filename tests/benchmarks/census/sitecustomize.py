"""The suite's census hook: with ``CENSUS_DIR`` set, every Python process that has this
folder on ``PYTHONPATH`` logs, one JSON line each, to ``$CENSUS_DIR/<pid>.jsonl``:

* ``start``: its command line, when it starts;
* ``process``: its wall time and CPU (``getrusage``, all threads) when it exits
  normally (a killed process logs only its start);
* ``program``: every request to :func:`simulate.engine.exported.compiled`, with the
  program's name and key, where it came from (``new``: traced and compiled, or waited
  for while another process made it; ``disk``; ``mem``), its seconds and CPU, and the
  shape of its first argument (members, fields, nodes for a chunk).

Used by ``tests/benchmarks/bench_suite_census.py``; does nothing without ``CENSUS_DIR``.
"""

from __future__ import annotations

import atexit
import importlib.abc
import importlib.util
import json
import os
import resource
import sys
import time
from pathlib import Path

_DIR = os.environ.get("CENSUS_DIR")
_T0 = time.time()


def _log(record: dict) -> None:
    with open(f"{_DIR}/{os.getpid()}.jsonl", "a") as fh:
        fh.write(json.dumps(record) + "\n")


def _where() -> str:
    return os.environ.get("PYTEST_CURRENT_TEST", " ".join(sys.argv)[:150])


def _patch(mod) -> None:
    original = mod.compiled

    def logged(fn, args, static, *, name, options=None):
        leaves, treedef = mod._leaves(args)
        root = mod.store_dir()
        key = mod._key(name + mod._describe(fn), leaves, treedef, static)
        path = None if root is None else root / f"{name}-{key}.jaxexport"
        if any(k[0] == path for k in mod._PROGRAMS):
            source = "mem"
        else:
            source = "disk" if path is not None and path.exists() else "new"
        start, cpu = time.perf_counter(), time.process_time()
        out = original(fn, args, static, name=name, options=options)
        shape = next((list(a.shape) for a in leaves if a.ndim >= 1), [])
        _log({"kind": "program", "test": _where(), "name": name, "key": key, "src": source,
              "s": time.perf_counter() - start, "cpu": time.process_time() - cpu,
              "shape": shape})  # fmt: skip
        return out

    mod.compiled = logged


class _Finder(importlib.abc.MetaPathFinder):
    """Patches ``simulate.engine.exported`` as it is imported."""

    def find_spec(self, name, path, target=None):
        if name != "simulate.engine.exported":
            return None
        sys.meta_path.remove(self)
        try:
            spec = importlib.util.find_spec(name)
        finally:
            sys.meta_path.insert(0, self)
        run = spec.loader.exec_module

        def exec_module(module):
            run(module)
            _patch(module)

        spec.loader.exec_module = exec_module
        return spec


def _role() -> str:
    """What this process was: its script, or for ``python -c`` who ran it."""
    script = sys.argv[0] if sys.argv else ""
    if script == "-c":
        return "pytest worker" if "_pytest" in sys.modules else "pool or dask worker"
    if "pytest" in Path(script).name:
        return "pytest"
    if "/figures/" in script or "tutorial" in script:
        return "figure script"
    return "command"


def _end() -> None:
    use = resource.getrusage(resource.RUSAGE_SELF)
    _log({"kind": "process", "role": _role(), "argv": " ".join(sys.argv)[:200],
          "wall": time.time() - _T0, "cpu": use.ru_utime + use.ru_stime})  # fmt: skip


if _DIR:
    sys.meta_path.insert(0, _Finder())
    atexit.register(_end)
    _log({"kind": "start", "argv": " ".join(sys.argv)[:200], "t": _T0})
