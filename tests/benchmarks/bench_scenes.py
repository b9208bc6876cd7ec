"""Benchmarks of the paper's scenes (issue 3, section 7): wall time and work, not timed tests.

Cases (60 linear periods each, the shipped scenes' settings otherwise):

* ``fig3 spectral``: the Fig 3 scene, periodic, L = 2 λ_lin, n = 128, Fourier
  pseudo-spectral (PCG elliptic solve);
* ``fig3 fd``: the same with finite volumes (cyclic tridiagonal solve);
* ``fig2_closed fd``: the Fig 2 closed scene, L = 3 λ_lin, n = 128, finite volumes.

Each case runs once untimed (one period: imports, FFT plans, caches), then
``--repeat`` times; the table gives the median, min and max wall time of
:func:`simulate.runs.runner.run` and the work counts (accepted steps, rejected steps,
right-hand-side evaluations, iterations of the spectral stress solve), which are the same
every repeat (the runs are deterministic), with the machine and the date.

Command::

    python tests/benchmarks/bench_scenes.py [--repeat 5] [--json out.json] [--case fig3-fd ...]

Not collected by pytest (the name does not start with ``test_``).  Runtime with
the default 5 repeats: about 3 minutes on an idle 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from simulate.runs.provenance import machine  # noqa: E402

#: name -> (scene, overrides)
CASES: dict[str, tuple[str, list[str]]] = {
    "fig3-spectral": ("fig3", ['numerics.method="spectral"', "numerics.n=128", "run.periods=60"]),
    "fig3-fd": ("fig3", ['numerics.method="fd"', "numerics.n=128", "run.periods=60"]),
    "fig2_closed-fd": ("fig2_closed", ['numerics.method="fd"', "numerics.n=128", "run.periods=60"]),
}


def bench(name: str, repeat: int) -> dict:
    from simulate.runs.runner import run
    from simulate.scenes.reading import load_scene

    scene_name, overrides = CASES[name]
    run(load_scene(scene_name, [*overrides, "run.periods=1"]))  # warm-up, untimed
    scene = load_scene(scene_name, overrides)
    walls, works = [], []
    for _ in range(repeat):
        start = time.perf_counter()
        result = run(scene)
        walls.append(time.perf_counter() - start)
        works.append({k: v for k, v in result.work.items() if k != "wall_s"})
    same = all(w == works[0] for w in works)
    return {
        "case": name,
        "scene": scene_name,
        "overrides": overrides,
        "method": scene.numerics.method,
        "n": scene.numerics.n,
        "boundary": scene.tube.boundary,
        "periods": scene.run.t_end_s / scene.period_s,
        "repeat": repeat,
        "wall_s": walls,
        "median_s": statistics.median(walls),
        "min_s": min(walls),
        "max_s": max(walls),
        "work": works[0],
        "work_identical_over_repeats": same,
    }


def table(rows: list[dict], info: dict) -> str:
    lines = [
        f"date {info['date']}; {info['nproc']} x {info['cpu']}; python {info['python']}, "
        f"numpy {info['numpy']}, scipy {info['scipy']}; "
        f"load average at start {info['loadavg']}",
        "",
        "| case | ends | method | n | periods | median [s] | min [s] | max [s] | repeats "
        "| steps | rejected | nfev | solve iterations | per nfev |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        w = r["work"]
        per = w["solve_iterations"] / w["nfev"] if w["nfev"] else 0.0
        lines.append(
            f"| {r['case']} | {r['boundary']} | {r['method']} | {r['n']} | {r['periods']:.0f} | "
            f"{r['median_s']:.2f} | {r['min_s']:.2f} | {r['max_s']:.2f} | {r['repeat']} | "
            f"{w['steps']} | "
            f"{w['rejected']} | {w['nfev']} | {w['solve_iterations']} | {per:.1f} |"
            + ("" if r["work_identical_over_repeats"] else " (work varied!)")
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--repeat", type=int, default=5, help="timed repeats per case (default 5)")
    parser.add_argument("--case", action="append", choices=list(CASES), help="only these cases")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error("--repeat must be >= 1")
    info = machine()
    rows = []
    for name in args.case or list(CASES):
        rows.append(bench(name, args.repeat))
        print(f"{name}: median {rows[-1]['median_s']:.2f} s", file=sys.stderr, flush=True)
    print(table(rows, info))
    if args.json:
        args.json.write_text(json.dumps({"machine": info, "results": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
