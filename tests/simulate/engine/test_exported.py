"""The store of exported programs: reused only under the same key, never wrong.

A new process is simulated by forgetting this process's programs
(``exported._PROGRAMS``): the program then comes from the file, as it would in a
second ``simulate run``.
"""

from __future__ import annotations

import numpy as np
import pytest

from simulate.engine import exported
from simulate.engine.jaxconfig import jax, jnp


def _affine(x, a, *, power):
    """A stand-in for the engine's chunk: static ``power``, traced ``x`` and ``a``."""
    return {"y": a * x**power, "sum": jnp.sum(x)}


@pytest.fixture
def store(tmp_path, monkeypatch):
    monkeypatch.setenv("ACTIVE_TUBE_CACHE", str(tmp_path))
    monkeypatch.delenv("ACTIVE_TUBE_XLA_CACHE", raising=False)
    monkeypatch.setattr(exported, "_PROGRAMS", {})
    return tmp_path / "exported"


def _files(store):
    return sorted(store.glob("*.jaxexport")) if store.exists() else []


def test_a_second_process_loads_the_program_and_gets_the_same_result(store):
    x, a = np.linspace(0.0, 1.0, 5), np.float64(2.0)
    call, _ = exported.compiled(_affine, (x, a), {"power": 3}, name="affine")
    first = call(x, a)
    (path,) = _files(store)
    exported._PROGRAMS.clear()  # a new process
    mtime = path.stat().st_mtime_ns
    call2, _ = exported.compiled(_affine, (x, a), {"power": 3}, name="affine")
    assert path.stat().st_mtime_ns == mtime  # read, not written again
    x2 = x + 1.0  # new values, same program
    np.testing.assert_array_equal(np.asarray(call2(x2, a)["y"]), a * x2**3)
    np.testing.assert_array_equal(np.asarray(first["y"]), a * x**3)
    assert float(first["sum"]) == pytest.approx(2.5)


def test_a_new_static_value_or_shape_is_a_new_program(store):
    x, a = np.linspace(0.0, 1.0, 5), np.float64(2.0)
    exported.compiled(_affine, (x, a), {"power": 3}, name="affine")
    call, _ = exported.compiled(_affine, (x, a), {"power": 2}, name="affine")
    np.testing.assert_array_equal(np.asarray(call(x, a)["y"]), a * x**2)
    exported.compiled(_affine, (np.zeros(7), a), {"power": 2}, name="affine")
    assert len(_files(store)) == 3


def test_functions_that_cannot_be_named_safely_are_not_stored(store):
    x, a = np.ones(3), np.float64(1.5)
    for power in (2, 3):  # two lambdas with one qualified name

        def local(x, a, *, power=power):
            return a * x**power

        call, _ = exported.compiled(local, (x, a), {}, name="local")
        np.testing.assert_array_equal(np.asarray(call(x, a)), 1.5 * x**power)
    assert _files(store) == []


def test_a_damaged_file_falls_back_to_tracing(store):
    x, a = np.arange(4.0), np.float64(3.0)
    exported.compiled(_affine, (x, a), {"power": 1}, name="affine")
    (path,) = _files(store)
    path.write_bytes(b"not a program")
    exported._PROGRAMS.clear()
    call, _ = exported.compiled(_affine, (x, a), {"power": 1}, name="affine")
    np.testing.assert_array_equal(np.asarray(call(x, a)["y"]), 3.0 * x)


def test_off_switch_stores_nothing(store, monkeypatch):
    monkeypatch.setenv("ACTIVE_TUBE_XLA_CACHE", "off")
    call, _ = exported.compiled(_affine, (np.ones(2), np.float64(1.0)), {"power": 2}, name="a")
    assert exported.store_dir() is None and _files(store) == []
    np.testing.assert_array_equal(np.asarray(call(np.ones(2), np.float64(1.0))["y"]), 1.0)


def test_the_key_follows_the_code(monkeypatch):
    leaves, treedef = exported._leaves((np.ones(2), np.float64(1.0)))
    key = exported._key("affine", leaves, treedef, {"power": 2})
    monkeypatch.setattr(exported, "_code_fingerprint", lambda: "edited")
    assert exported._key("affine", leaves, treedef, {"power": 2}) != key


_RUN = """
import sys
from simulate.commands.main import main
code = main(["run", "fig3", "--set", "run.periods=1", "-o", sys.argv[1], "--quiet"])
print("diffrax" in sys.modules, "equinox" in sys.modules)
sys.exit(code)
"""


@pytest.mark.full(reason="two fresh processes")
def test_a_second_simulate_run_loads_its_program_without_diffrax(tmp_path):
    """The whole path: the first process exports the chunk program, the second
    loads it, never imports diffrax or equinox, and writes the same run."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, ACTIVE_TUBE_CACHE=str(tmp_path / "cache"))
    env.pop("ACTIVE_TUBE_XLA_CACHE", None)
    out = []
    for i in range(2):
        path = tmp_path / f"run{i}.npz"
        done = subprocess.run(
            [sys.executable, "-c", _RUN, str(path)], env=env, capture_output=True, text=True
        )
        assert done.returncode == 0, done.stderr
        out.append((done.stdout.split()[-2:], np.load(path)))
    assert out[0][0] == ["True", "True"]  # the first one traced the program
    assert out[1][0] == ["False", "False"]
    stored = sorted(f.name.split("-")[0] for f in (tmp_path / "cache" / "exported").iterdir())
    assert stored == ["_chunk", "_observe_chunk"]  # the run's two programs, once each
    for key in ("eps", "c", "Q", "t"):
        np.testing.assert_array_equal(out[0][1][key], out[1][1][key])


def test_compile_options_make_their_own_program_from_one_file(store):
    x, a = np.linspace(0.0, 1.0, 5), np.float64(2.0)
    plain, _ = exported.compiled(_affine, (x, a), {"power": 3}, name="affine")
    legacy, _ = exported.compiled(
        _affine, (x, a), {"power": 3}, name="affine", options={"xla_cpu_use_fusion_emitters": False}
    )
    assert len(_files(store)) == 1 and len(exported._PROGRAMS) == 2
    np.testing.assert_allclose(np.asarray(legacy(x, a)["y"]), np.asarray(plain(x, a)["y"]))


def test_an_option_this_xla_does_not_know_is_dropped(store):
    x, a = np.arange(4.0), np.float64(3.0)
    options = {"xla_no_such_option_anywhere": True, "xla_cpu_use_fusion_emitters": False}
    call, _ = exported.compiled(_affine, (x, a), {"power": 1}, name="affine", options=options)
    np.testing.assert_array_equal(np.asarray(call(x, a)["y"]), 3.0 * x)
    # and an error that is not an unknown option still raises
    with pytest.raises(Exception, match="xla_cpu_use_fusion_emitters"):
        exported._compile(
            jax.jit(lambda v: v + 1).lower(x), {"xla_cpu_use_fusion_emitters": "not a bool"}
        )


def test_a_program_being_made_is_waited_for_not_made_twice(store, monkeypatch):
    # flock conflicts between two opens of the lock file, so threads stand in for
    # the two processes
    import threading
    import time

    store.mkdir(parents=True)
    path = store / "affine-x.jaxexport"
    order = []
    with exported._making(path):
        waiter = threading.Thread(target=lambda: order.append(_enter(path)))
        waiter.start()
        time.sleep(0.3)
        order.append("made")
        path.write_bytes(b"")  # the program, on disk before the lock goes
    waiter.join(5)
    assert order == ["made", "entered"]
    # one already on disk is not locked; a holder that hangs is waited for only
    # MAKING_TIMEOUT_S
    with exported._making(path):
        assert _enter(path) == "entered"
    other = store / "other.jaxexport"
    monkeypatch.setattr(exported, "MAKING_TIMEOUT_S", 0.2)
    with exported._making(other):
        start = time.monotonic()
        assert _enter(other) == "entered" and 0.2 <= time.monotonic() - start < 2
    assert _files(store) == [path]  # the locks are kept outside the store


def test_a_programs_file_appears_only_once_it_is_compiled(store, monkeypatch):
    # A process finding the file takes no lock and loads it, trusting XLA's cache for
    # the machine code.  Written before the compile (as it was), a process arriving
    # during the first's compile compiled the program too: three programs in one
    # suite's census (2026-12-21), e.g. a test_theory chunk 4.5 then 3.5 CPU-s.
    seen = []
    compile_ = exported._compile

    def watched(lowered, options):
        seen.append(_files(store))
        return compile_(lowered, options)

    monkeypatch.setattr(exported, "_compile", watched)
    x, a = np.linspace(0.0, 1.0, 5), np.float64(2.0)
    exported.compiled(_affine, (x, a), {"power": 3}, name="affine")
    assert seen == [[]] and len(_files(store)) == 1


def _enter(path):
    with exported._making(path):
        return "entered"
