"""``simulate ensemble`` and ``simulate sweep`` end with what the runs found: the
share of each pattern class with its Wilson interval, per point."""

from __future__ import annotations

import re

import simulate
from simulate.commands import main as cli
from simulate.runs.analysis import PATTERN_WORDS, PATTERNS
from simulate.runs.ensemble import report_lines


def entry(pattern, values=None, status="ok", size=1.0):
    summary = {"pattern": pattern, "wave_size_over_lambda_lin": size}
    return {"run": "r", "status": status, "values": values or {}, "summary": summary}


def test_the_table_gives_counts_shares_and_wilson_intervals_in_the_classes_words():
    entries = [entry("one-wave")] * 3 + [entry("two-waves")] + [entry(None, status="failed")]
    lines = report_lines(entries)
    rows = {line.split()[0]: line for line in lines if line.strip()}
    assert set(PATTERNS) <= set(rows)
    # 3 of 4 classified: 75.0 %, Wilson [30.1, 95.4]
    assert re.search(
        r"one-wave\s+3\s+75\.0 %\s+\[30\.1, 95\.4\]\s+one travelling wave", rows["one-wave"]
    )
    assert PATTERN_WORDS["two-waves"] in rows["two-waves"] and "co-travelling" in rows["two-waves"]
    assert re.search(r"classified\s+4$", rows["classified"])


def test_a_sweep_has_a_table_per_point_and_closed_tubes_their_wave_sizes():
    lines = report_lines(
        [entry("one-wave", {"tube.length": 1.5}), entry("two-waves", {"tube.length": 3.0})]
        + [entry(None, {"tube.length": 4.0}, size=s) for s in (0.9, 1.1, 1.5)]
    )
    text = "\n".join(lines)
    assert sum(line.startswith("  pattern class ") for line in lines) == 2
    assert "tube.length = 1.5:" in text and "tube.length = 3.0:" in text
    assert (
        "tube.length = 4.0:\n  wave size / lambda_lin over 3 ok runs: median 1.1, from 0.9 to 1.5"
        in text
    )


def test_the_command_ends_with_the_class_table_of_its_runs(tmp_path, capsys):
    argv = ["ensemble", "mode", "--seeds", "2", "-o", str(tmp_path / "e"), "--workers", "0"]
    assert cli.main([*argv, "--set", "run.periods=2", "--quiet"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"2 ok, 0 failed of 2 runs; {tmp_path / 'e' / 'index.json'}"
    shares = simulate.load_runs(tmp_path / "e").shares()
    for name, (share, low, high) in shares.items():
        row = next(line for line in out if line.split()[:1] == [name])
        assert f"{100 * share:.1f} %  [{100 * low:.1f}, {100 * high:.1f}]" in row
    assert out[-1].split() == ["classified", "2"]
