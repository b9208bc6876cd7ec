"""A result is never replaced unless asked (``--force``, ``overwrite=True``), and a
run never writes over the saved state it starts from; all refused before any work."""

from __future__ import annotations

import json

import numpy as np
import pytest

import simulate
from simulate.commands import main as cli

QUICK = ["--quiet", "--set", "run.periods=1"]


def _refuse(*args, **kwargs):
    raise AssertionError("the run started")


@pytest.fixture
def no_run(monkeypatch):
    """Fail the test if a run starts: refusals come before any computing."""
    monkeypatch.setattr("simulate.runs.runner.run", _refuse)


def run(capsys, *argv):
    code = cli.main(["run", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_an_existing_result_is_kept_unless_force_is_given(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "mode", *QUICK, "-o", "m.npz")
    assert code == 0, err
    before = (tmp_path / "m.npz").read_bytes()
    # the README's second run without -o writes ./NAME.npz: the same protection
    code, _, err = run(capsys, "mode", *QUICK)
    assert code == 0 and (tmp_path / "mode.npz").is_file()
    with monkeypatch.context() as m:
        m.setattr("simulate.runs.runner.run", _refuse)
        for argv in (["-o", "m.npz"], ["-o", "m"], []):
            code, out, err = run(capsys, "mode", *QUICK, "--set", "run.periods=2", *argv)
            name = "m.npz" if argv else "mode.npz"
            assert code == 2 and out == "", argv
            assert err.count("\n") == 1 and "Traceback" not in err
            assert f"{name}: exists; pass --force to replace it" in err
    assert (tmp_path / "m.npz").read_bytes() == before
    code, out, err = run(capsys, "mode", *QUICK, "--set", "run.periods=2", "-o", "m.npz", "--force")
    assert code == 0, err
    assert json.loads(str(np.load(tmp_path / "m.npz")["meta"]))["scene"]["run"]["t_end_s"] > 0
    assert (tmp_path / "m.npz").read_bytes() != before


@pytest.mark.full(reason="two runs (the fast tier keeps the refusal to overwrite)")
def test_a_run_never_writes_over_its_initial_state(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert run(capsys, "mode", *QUICK)[0] == 0
    before = (tmp_path / "mode.npz").read_bytes()
    state = ["--set", 'initial.state="mode.npz"']
    monkeypatch.setattr("simulate.runs.runner.run", _refuse)
    for argv in ([], ["--force"], ["-o", "./mode.npz", "--force"]):
        code, out, err = run(capsys, "mode", *QUICK, *state, *argv)
        assert code == 2 and out == "" and err.count("\n") == 1, argv
        assert "mode.npz: is this run's [initial] state; write the continued run to another" in err
    assert (tmp_path / "mode.npz").read_bytes() == before


def test_a_file_that_appears_during_the_run_is_not_replaced(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    from simulate.runs import runner

    real = runner.run

    def run_then_someone_writes(scene, **kwargs):
        result = real(scene, **kwargs)
        (tmp_path / "m.npz").write_bytes(b"another command's result")
        return result

    monkeypatch.setattr(runner, "run", run_then_someone_writes)
    code, out, err = run(capsys, "mode", *QUICK, "-o", "m.npz")
    assert code == 1 and err.count("\n") == 1 and "File exists" in err
    assert (tmp_path / "m.npz").read_bytes() == b"another command's result"
    kept = list(tmp_path.glob("mode-*.npz"))
    assert len(kept) == 1 and str(kept[0]) in err  # the run is kept under a new name


def test_the_api_refuses_to_replace_a_file_without_overwrite(tmp_path):
    result = simulate.run("mode", {"run.periods": 1})
    path = result.save(tmp_path / "r.npz")
    before = path.read_bytes()
    with pytest.raises(FileExistsError, match=r"r\.npz' exists; pass overwrite=True to replace"):
        result.save(tmp_path / "r")
    assert path.read_bytes() == before
    assert result.save(path, overwrite=True) == path
    continued = simulate.run("mode", {"run.periods": 1, "initial.state": str(path)})
    with pytest.raises(ValueError, match=r"is this run's initial state"):
        continued.save(path, overwrite=True)
    assert simulate.load_result(continued.save(tmp_path / "next.npz")).scene.initial.kind == "state"


def test_travelling_wave_refuses_an_existing_output_before_computing(tmp_path, capsys, no_run):
    out = tmp_path / "branch.json"
    out.write_text("{}")
    code = cli.main(["travelling-wave", "--lengths", "1:2", "--quick", "--quiet", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "branch.json: exists; pass --force" in err
    assert out.read_text() == "{}"
