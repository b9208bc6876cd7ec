"""An interrupted run keeps what it had computed (issue 15, item 6).

The engine runs in chunks of saves; Ctrl-C or SIGTERM takes effect at the end
of a chunk.  In-process, an interrupt raised from the progress callback (where
a signal's KeyboardInterrupt surfaces) stops the run with status
``interrupted`` and its frames so far; continuing from them
(``[initial] state``) reaches the uninterrupted run's final state to within
the tolerance.  Through the command line, SIGINT and SIGTERM write the partial
result and exit with status 130.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from simulate.runs.runner import RunFailed, run
from simulate.scenes.reading import load_scene
from tests.timeouts import HUNG_S

# rtol 1e-5, the default, over fig3.toml's 1e-4: the continued run's bound below is
# set by it (at 1e-4 the restarted step control moves eps(13 T) by 1.4e-3)
GRID = ['numerics.method="fd"', "numerics.n=64", "initial.noise_modes=16", "numerics.rtol=1e-5"]
SETS = [*GRID, "run.periods=13"]


@pytest.mark.full(reason="two runs of their own shape")
def test_an_interrupted_run_keeps_its_frames_and_continues_to_the_same_state(tmp_path, monkeypatch):
    import simulate.engine.integrate as I

    whole = run(load_scene("fig3", SETS))
    calls = {"n": 0}
    real = I.integrate

    def interrupted_after_one_chunk(*args, **kwargs):
        def progress(t):
            calls["n"] += 1
            raise KeyboardInterrupt

        return real(*args, **{**kwargs, "progress": progress})

    monkeypatch.setattr("simulate.runs.runner.integrate", interrupted_after_one_chunk)
    with pytest.raises(RunFailed) as info:
        run(load_scene("fig3", SETS))
    part = info.value.result
    assert part.status == "interrupted" and "interrupted at t =" in part.message
    assert calls["n"] == 1 and len(part.t) == I.CHUNK + 1  # one chunk of saves, and frame 0
    np.testing.assert_array_equal(part.eps, whole.eps[: len(part.t)])  # the same steps
    monkeypatch.undo()
    saved = part.save(tmp_path / "part.npz")
    rest = float(whole.t[-1] - part.t[-1])
    cont = run(load_scene("fig3", GRID + [f'initial.state="{saved}"', f"run.t_end_s={rest!r}"]))
    err = np.linalg.norm(cont.eps[-1] - whole.eps[-1]) / np.linalg.norm(whole.eps[-1])
    # the continued run restarts its step control at the cut: a difference at the
    # tolerance's level (rtol 1e-5 of the deviation; measured 4e-6)
    assert err < 1e-3, err


def test_a_signal_whose_exception_was_dropped_still_stops_the_run(monkeypatch):
    """The command's handler sets ``STOP`` and raises; Python drops an exception
    raised inside a finalizer, so the flag alone must stop the run at the chunk's
    end (here the handler's flag without its exception, after the first chunk)."""
    import simulate.engine.integrate as I

    real = I.integrate

    def flagged_after_one_chunk(*args, **kwargs):
        return real(*args, **{**kwargs, "progress": lambda t: I.STOP.set()})

    monkeypatch.setattr("simulate.runs.runner.integrate", flagged_after_one_chunk)
    try:
        with pytest.raises(RunFailed) as info:
            run(load_scene("fig3", SETS))
    finally:
        I.STOP.clear()
    part = info.value.result
    assert part.status == "interrupted" and len(part.t) == I.CHUNK + 1


def test_a_later_command_in_the_same_process_is_not_stopped(tmp_path):
    """``STOP`` outlives the run it stopped; ``main()`` called again in-process (a
    notebook, a test) clears it, or every later run would stop after one chunk."""
    import simulate.engine.integrate as I
    from simulate.commands.main import main

    out = tmp_path / "again.npz"
    I.STOP.set()  # as the handler of an earlier, interrupted command left it
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        code = main(["run", "fig3", "-o", str(out), "--quiet", *_sets(SETS)])
    finally:
        I.STOP.clear()
        for s, handler in previous.items():
            signal.signal(s, handler)
    assert code == 0
    with np.load(out) as data:
        assert json.loads(str(data["meta"]))["status"] == "ok"
        assert len(data["t"]) > I.CHUNK + 1  # past the first chunk


def _sets(overrides):
    return [arg for o in overrides for arg in ("--set", o)]


@pytest.mark.full(reason="signals to a subprocess")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_the_command_writes_what_it_had_on_a_signal(tmp_path, sig):
    out = tmp_path / "int.npz"
    cmd = [sys.executable, "-m", "simulate.commands.main", "run", "fig3", "-o", str(out)]
    cmd += ["--set", 'numerics.method="fd"', "--set", "numerics.n=64"]
    cmd += ["--set", "initial.noise_modes=16", "--set", "run.periods=100000"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, env=env, start_new_session=True)
    # wait until the progress bar shows that periods are being integrated
    seen = b""
    deadline = time.monotonic() + HUNG_S
    while time.monotonic() < deadline:
        chunk = os.read(proc.stderr.fileno(), 4096)
        if not chunk:
            break
        seen += chunk
        if b"periods" in seen and b" 0/" not in seen.split(b"\r")[-1]:
            break
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=HUNG_S)
    text = (seen + err).decode(errors="replace")
    assert proc.returncode == 130, text[-500:]
    assert "interrupted at t =" in text and "continue it with" in text
    with np.load(out) as data:
        meta = json.loads(str(data["meta"]))
        assert meta["status"] == "interrupted"
        assert len(data["t"]) > 1 and np.isfinite(data["eps"]).all()
