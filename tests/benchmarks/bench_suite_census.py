"""Where the test suite's time goes: processes, programs compiled, programs loaded.

Runs ``pytest`` (with the project's options, so ``-n auto``) with an empty
``ACTIVE_TUBE_CACHE``, as ``.ci/run`` does, and ``tests/benchmarks/census`` on
``PYTHONPATH``, whose ``sitecustomize`` logs every Python process the tests start and
every program request (:func:`simulate.engine.exported.compiled`), then prints the
totals: processes by kind with their CPU, programs compiled and loaded with their
seconds, and the tests that compiled the most.  ``--summary DIR`` prints the totals of
an earlier census only.

Command::

    python tests/benchmarks/bench_suite_census.py [pytest arguments ...]
    python tests/benchmarks/bench_suite_census.py --summary DIR

Not collected by pytest (the name does not start with ``test_``).  The whole suite
takes its usual 10-15 minutes; the hook's own cost is a file append per event.
"""

from __future__ import annotations

import collections
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def summary(folder: Path) -> None:
    """Print the census in ``folder``."""
    records = [json.loads(line) for f in folder.glob("*.jsonl") for line in f.open()]
    by = collections.defaultdict(list)
    for r in records:
        by[r["kind"]].append(r)
    print(f"processes started: {len(by['start'])} ({len(by['process'])} ended normally)")
    groups = collections.defaultdict(list)
    for p in by["process"]:
        groups[p.get("role", "?")].append(p)
    for name, ps in sorted(groups.items(), key=lambda g: -sum(p["cpu"] for p in g[1])):
        cpu = sum(p["cpu"] for p in ps)
        print(f"  {name:20s} {len(ps):4d}  CPU {cpu:7.1f} s  ({cpu / len(ps):.2f} s each)")
    print("program requests:")
    table = collections.defaultdict(list)
    for p in by["program"]:
        table[(p["name"], p["src"])].append(p)
    for (name, src), ps in sorted(table.items()):
        distinct = len({p["key"] for p in ps})
        wall, cpu = sum(p["s"] for p in ps), sum(p["cpu"] for p in ps)
        print(f"  {name:16s} {src:5s} {len(ps):4d} ({distinct:3d} distinct)", end="")
        print(f"  {wall:7.1f} s, CPU {cpu:7.1f} s")
    new = collections.defaultdict(list)
    for p in by["program"]:
        if p["src"] == "new":
            new[p["test"].split(" (")[0]].append(p)
    print("tests that compiled the most (seconds, programs):")
    for test, ps in sorted(new.items(), key=lambda t: -sum(p["s"] for p in t[1]))[:15]:
        print(f"  {sum(p['s'] for p in ps):6.1f} {len(ps):3d}  {test[:110]}")


def main(argv: list[str]) -> int:
    if argv[:1] == ["--summary"]:
        summary(Path(argv[1]))
        return 0
    folder = Path(tempfile.mkdtemp(prefix="census-"))
    env = dict(os.environ, CENSUS_DIR=str(folder), ACTIVE_TUBE_CACHE=tempfile.mkdtemp())
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(HERE / "census"), env.get("PYTHONPATH")]))
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", *argv], cwd=ROOT, env=env)
    print(f"census in {folder}")
    summary(folder)
    return done.returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
