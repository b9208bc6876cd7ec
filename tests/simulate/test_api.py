"""The Python API (``simulate.run``, ``load_result``, ``ensemble``, ``sweep``, ``travelling_wave``).

What the API returns must be what the commands write: the arrays of
``simulate run -o``, the summary of ``--json``, the report of ``simulate
travelling-wave --json``.  The runs are short (two linear periods, 32 or 64
points) and share two configurations, the spectral ``mode`` scene and the
finite-volume ``fig3``, so each compiles once.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import matplotlib.image
import numpy as np
import pytest

import simulate
from simulate.plots.run import run_view
from simulate.runs.result import RunResult
from simulate.runs.store import plain

MODE = {"run.periods": 2, "numerics.n": 32}  # one small spectral run (as tests/simulate/plots)
FIG3 = {"run.periods": 2, "numerics.n": 64, "initial.noise_modes": 8}  # noise, finite volumes
TIMING = ("wall_s", "compile_s")  # the only entries of ``work`` that differ between two runs


def cli(*argv: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "simulate.commands.main", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
    )


def without_timing(work: dict) -> dict:
    return {k: v for k, v in work.items() if k not in TIMING}


def one_line_error(excinfo, *words: str) -> None:
    text = str(excinfo.value)
    assert "\n" not in text, text
    for word in words:
        assert word in text, (word, text)


@pytest.fixture(scope="module")
def command_run(tmp_path_factory):
    """``simulate run mode ... -o mode.npz --json``: the file and the printed summary."""
    tmp = tmp_path_factory.mktemp("command")
    sets = [f"--set={k}={v}" for k, v in MODE.items()]
    proc = cli("run", "mode", *sets, "-o", str(tmp / "mode.npz"), "--json", "--quiet", cwd=tmp)
    assert proc.returncode == 0, proc.stderr
    return tmp / "mode.npz", json.loads(proc.stdout)


@pytest.fixture(scope="module")
def result():
    return simulate.run("mode", MODE)


@pytest.fixture(scope="module")
def ensemble_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("api") / "ensemble"
    return simulate.ensemble("fig3", 3, out, overrides=FIG3, workers=0)


# ----------------------------------------------------------------------
# import and scenes
# ----------------------------------------------------------------------
def test_import_is_cheap_and_every_name_is_documented():
    code = (
        "import sys, simulate; heavy = [m for m in ('jax', 'sympy', 'matplotlib', 'scipy')"
        " if m in sys.modules]; print(heavy)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
    import simulate.api

    assert simulate.__all__ == simulate.api.__all__  # the lazy names are the API's
    for name in simulate.__all__:
        value = getattr(simulate, name)
        assert value.__doc__ and value.__doc__.strip(), name
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        simulate.nope  # noqa: B018


def test_the_three_spellings_of_overrides_give_one_scene():
    items = simulate.load_scene("fig3", ["tube.length=1.5", 'numerics.method="spectral"'])
    flat = simulate.load_scene(
        "fig3", {"tube.length": np.float64(1.5), "numerics.method": "spectral"}
    )
    nested = simulate.load_scene(
        "fig3", {"tube": {"length": 1.5}, "numerics": {"method": "spectral"}}
    )
    assert items.to_dict() == flat.to_dict() == nested.to_dict()
    assert items.tube.length_m == pytest.approx(1.5 * items.lambda_lin_m, rel=1e-12)
    assert items.numerics.method == "spectral"
    assert simulate.load_scene("fig3").numerics.method == "fd"


@pytest.mark.parametrize(
    ("scene", "overrides", "words"),
    [
        ("no_such_scene", None, ["'no_such_scene'", "shipped: "]),
        ("fig3", {"tube.lenght": 2}, ["--set tube.lenght=2:", "[tube] lenght", "known: length"]),
        ("fig3", {"tub": {"length": 2}}, ["--set tub.length=2:", "unknown section [tub]"]),
        ("fig3", {"length": 2}, ["'length' is not section.key"]),
        ("fig3", {"tube.length": [1, 2]}, ["tube.length = [1, 2]", "a number, a boolean"]),
        ("fig3", [3], ["'section.key=VALUE'", "got 3"]),
        ("fig3", {"tube.length": "long"}, ['--set tube.length="long":', "length must be a number"]),
    ],
)
def test_bad_scenes_and_overrides_are_one_line_scene_errors(scene, overrides, words):
    with pytest.raises(simulate.SceneError) as excinfo:
        simulate.load_scene(scene, overrides)
    one_line_error(excinfo, *words)
    with pytest.raises(simulate.SceneError):  # run refuses it the same way, before any work
        simulate.run(scene, overrides)


# ----------------------------------------------------------------------
# one run
# ----------------------------------------------------------------------
def test_run_gives_the_arrays_and_summary_of_simulate_run(command_run, result):
    path, printed = command_run
    with np.load(path) as data:
        for name in ("t", "z", "L", "eps", "c", "Q"):
            # the same scene and seed through the same compiled program: bitwise equal
            np.testing.assert_array_equal(getattr(result, name), data[name], err_msg=name)
    assert result.eps.shape == (len(result.t), len(result.z))
    assert isinstance(result.record, RunResult)
    assert result.status == "ok" and result.scene.name == "mode"
    printed = dict(printed)
    assert printed.pop("output") == str(path)
    mine = dict(result.summary)
    assert without_timing(mine.pop("work")) == without_timing(printed.pop("work"))
    assert plain(mine) == printed
    assert result.work is result.record.work and result.work["steps"] > 0


def test_save_writes_the_file_of_simulate_run(command_run, result, tmp_path):
    path, _ = command_run
    written = result.save(tmp_path / "deeper" / "mine")  # the folder is made, .npz appended
    assert written == tmp_path / "deeper" / "mine.npz"
    with np.load(path) as theirs, np.load(written) as mine:
        assert sorted(theirs.files) == sorted(mine.files)
        for name in theirs.files:
            if name != "meta":
                np.testing.assert_array_equal(mine[name], theirs[name], err_msg=name)
        a, b = json.loads(str(mine["meta"])), json.loads(str(theirs["meta"]))
    assert without_timing(a.pop("work")) == without_timing(b.pop("work"))
    assert a == b


def test_load_result_round_trips_a_saved_result(result, tmp_path):
    back = simulate.load_result(result.save(tmp_path / "r.npz"))
    for name in ("t", "z", "L", "eps", "c", "Q"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name), err_msg=name)
    assert back.summary == result.summary  # recomputed from the file: the same numbers
    assert back.scene.to_dict() == result.scene.to_dict()
    assert back.scene.lambda_lin_m == result.scene.lambda_lin_m
    assert back.path == tmp_path / "r.npz" and "r.npz" in repr(back)
    assert (back.status, back.message, back.work) == (result.status, result.message, result.work)


def test_to_xarray_has_dims_t_z_and_the_metadata(result, tmp_path):
    ds = result.to_xarray()
    assert ds["eps"].dims == ("t", "z") and ds["L"].dims == ("t",)
    assert dict(ds.sizes) == {"t": len(result.t), "z": len(result.z)}
    np.testing.assert_array_equal(ds["eps"].values, result.eps)
    np.testing.assert_array_equal(ds["Q"].values, result.Q)
    np.testing.assert_array_equal(ds["t"].values, result.t)
    np.testing.assert_array_equal(ds["z"].values, result.z)
    assert ds["Q"].attrs["units"] == "m^3/s"
    assert ds.attrs["name"] == "mode" and ds.attrs["seed"] == 0
    assert ds.attrs["lambda_lin_m"] == result.scene.lambda_lin_m
    assert json.loads(ds.attrs["scene"]) == plain(result.scene.to_dict())
    assert json.loads(ds.attrs["summary"]) == plain(result.summary)
    # the attributes are netCDF-safe: the file is written and reads back the same
    xr = pytest.importorskip("xarray")
    ds.to_netcdf(tmp_path / "r.nc", engine="scipy")
    with xr.open_dataset(tmp_path / "r.nc", engine="scipy") as back:
        np.testing.assert_array_equal(back["eps"].values, result.eps)
        assert back.attrs["summary"] == ds.attrs["summary"]


def test_plot_draws_the_run_picture(result, tmp_path):
    fig = result.plot(tmp_path / "r.png")
    view = run_view(result._saved())
    np.testing.assert_array_equal(fig.axes[0].images[0].get_array(), result.eps[view.window].T)
    assert "mode, seed 0" in fig.texts[0].get_text()
    pixels = matplotlib.image.imread(tmp_path / "r.png")[..., :3]
    assert pixels.std() > 0.05, "blank picture"
    with pytest.raises(ValueError, match="unknown picture format") as excinfo:
        result.plot(tmp_path / "r.nope")
    one_line_error(excinfo, "r.nope")


def test_a_failed_run_is_returned_with_a_warning(monkeypatch):
    import simulate.runs.runner as runner

    scene = simulate.load_scene("mode", MODE)
    partial = RunResult(
        scene=scene,
        t=np.array([0.0, 1.0]),
        z=np.zeros(32),
        L=np.full(2, scene.tube.length_m),
        eps=np.zeros((2, 32)),
        c=np.ones((2, 32)),
        Q=np.zeros((2, 32)),
        status="failed",
        message="step size collapsed",
    )

    def fails(scene, *, progress=False):
        raise runner.RunFailed("step size collapsed", partial)

    monkeypatch.setattr(runner, "run", fails)
    with pytest.warns(RuntimeWarning, match="mode: run failed: step size collapsed"):
        r = simulate.run(scene)
    assert r.status == "failed" and r.record is partial and r.summary["status"] == "failed"


def test_an_initial_state_that_is_not_a_tube_is_a_value_error():
    with pytest.raises(ValueError, match="puts the radius through zero") as excinfo:
        simulate.run("fig3", FIG3 | {"initial.noise": 0.9})
    one_line_error(excinfo, "fig3.toml")


def test_load_result_refuses_what_is_not_a_run(tmp_path):
    text = tmp_path / "notes.npz"
    text.write_text("not a run")
    bare = tmp_path / "bare.npz"
    np.savez(bare, t=np.zeros(3))
    cases = [
        (text, "is not a run file of simulate"),
        (bare, "no 'z' array"),
        (tmp_path / "missing.npz", "no such file"),
        (tmp_path, "is a directory, not a run file"),
    ]
    for path, words in cases:
        with pytest.raises(ValueError) as excinfo:
            simulate.load_result(path)
        one_line_error(excinfo, str(path), words)


# ----------------------------------------------------------------------
# many runs
# ----------------------------------------------------------------------
@pytest.mark.full(reason="an ensemble through the pool's workers")
def test_ensemble_gives_its_index_results_summaries_and_picture(ensemble_runs, tmp_path):
    runs = ensemble_runs
    assert runs.kind == "ensemble" and len(runs) == 3 and runs.vary == {}
    assert runs.scene.to_dict() == simulate.load_scene("fig3", FIG3).to_dict()  # seed 0 both
    assert [e["seed"] for e in runs.entries] == [0, 1, 2]
    on_disk = json.loads((runs.directory / "index.json").read_text())
    assert runs.index == on_disk
    results = list(runs)
    assert [r.scene.initial.seed for r in results] == [0, 1, 2]
    rows = runs.summaries()
    for r, row, entry in zip(results, rows, runs.entries, strict=True):
        assert row["run"] == entry["run"] and row["seed"] == entry["seed"]
        # a file of every frame: the summary recomputed from it is the index's
        observables = {k: v for k, v in entry["summary"].items() if k != "work"}
        assert {k: row[k] for k in observables} == observables
        assert {k: v for k, v in plain(r.summary).items() if k != "work"} == observables
    assert runs[1].path == runs.directory / "seed-00001.npz"
    assert runs["seed-00002"].scene.initial.seed == 2
    with pytest.raises(KeyError, match="'seed-00009' is not a run"):
        runs["seed-00009"]
    counts = runs.counts()
    assert sum(counts.values()) == sum(row["pattern"] is not None for row in rows)
    assert counts == {c: sum(row["pattern"] == c for row in rows) for c in counts}
    n = sum(counts.values())
    for c, (share, low, high) in runs.shares().items():
        assert share == counts[c] / n and low <= share <= high
        assert (low == 0) == (counts[c] == 0) and (high == 1) == (counts[c] == n)
    pd = pytest.importorskip("pandas")
    frame = runs.table()
    assert isinstance(frame, pd.DataFrame) and frame.to_dict("records") == rows
    fig = runs.plot(tmp_path / "runs.png")
    assert fig.axes and matplotlib.image.imread(tmp_path / "runs.png")[..., :3].std() > 0.05
    again = simulate.load_runs(runs.directory)
    assert again.index == runs.index


@pytest.mark.full(reason="an ensemble through the pool's workers")
def test_an_ensemble_called_again_resumes_without_running(ensemble_runs, monkeypatch):
    import simulate.runs.jobs as jobs

    def no_work(*args, **kwargs):
        raise AssertionError("nothing should run: every seed is done")

    monkeypatch.setattr(jobs, "execute", no_work)
    again = simulate.ensemble("fig3", [0, 2], ensemble_runs.directory, overrides=FIG3, workers=0)
    assert again.index["runs"] == ensemble_runs.index["runs"]


@pytest.mark.full(reason="a sweep through the pool's workers")
def test_sweep_records_each_point(tmp_path):
    runs = simulate.sweep(
        "fig3", {"tube.length": [1.0, 2.0]}, tmp_path / "sweep", overrides=FIG3, workers=0
    )
    assert runs.kind == "sweep" and runs.vary == {"tube.length": [1.0, 2.0]}
    rows = runs.summaries()
    assert [row["tube.length"] for row in rows] == [1.0, 2.0]
    for r, row in zip(runs, rows, strict=True):
        lam = r.scene.lambda_lin_m
        assert r.scene.tube.length_m == pytest.approx(row["tube.length"] * lam, rel=1e-12)
        assert row["length_m"] == pytest.approx(r.scene.tube.length_m, rel=1e-12)


def test_bad_batch_input_is_refused_before_anything_runs(tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where a default directory goes
    cases = [
        (lambda: simulate.ensemble("fig3", 0), "seeds must be >= 1"),
        (lambda: simulate.ensemble("fig3", [1, -2]), "seeds must be integers >= 0"),
        (lambda: simulate.ensemble("fig3", 2, overrides={"tube.nope": 1}), "[tube] nope"),
        (lambda: simulate.ensemble("fig3", 2, overrides={"initial.seed": 1}), "initial.seed"),
        (lambda: simulate.ensemble("fig3", 2, store="some"), "--store 'some'"),
        (lambda: simulate.sweep("fig3", {}), "at least one --vary"),
        (lambda: simulate.sweep("fig3", {"tube.length": [1, -1]}), "tube.length=-1"),
    ]
    for call, words in cases:
        with pytest.raises(ValueError) as excinfo:
            call()
        one_line_error(excinfo, words)
    assert list(tmp_path.iterdir()) == [], "a refused batch left a directory behind"


def test_load_runs_refuses_a_directory_without_an_index(tmp_path):
    with pytest.raises(ValueError) as excinfo:
        simulate.load_runs(tmp_path)
    one_line_error(excinfo, str(tmp_path), "has no index.json")
    (tmp_path / "r.npz").write_bytes(b"")
    with pytest.raises(ValueError) as excinfo:
        simulate.load_runs(tmp_path / "r.npz")
    one_line_error(excinfo, "r.npz", "is a file", "load_result")


# ----------------------------------------------------------------------
# travelling waves
# ----------------------------------------------------------------------
@pytest.mark.full(reason="a travelling-wave continuation")
def test_travelling_wave_gives_the_report_of_the_command(tmp_path):
    argv = ["travelling-wave", "fig3", "--lengths", "1:2", "--quick", "--json", "--quiet"]
    proc = cli(*argv, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    theirs = json.loads(proc.stdout)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing to warn about on the paper's point
        wave = simulate.travelling_wave("fig3", lengths=(1, 2), points_per_lambda=32)
    mine = json.loads(json.dumps(wave.to_dict()))
    mine.pop("wall_s"), theirs.pop("wall_s")
    # the same start-up run and Newton iterations: equal up to BLAS round-off
    assert mine.keys() == theirs.keys()
    assert [p["n"] for p in mine["branch"]] == [p["n"] for p in theirs["branch"]]
    np.testing.assert_allclose(
        wave.speeds_m_per_s, [p["speed_m_per_s"] for p in theirs["branch"]], rtol=1e-9
    )
    np.testing.assert_allclose(
        wave.lengths_over_lambda_lin,
        [p["length_over_lambda_lin"] for p in theirs["branch"]],
        rtol=1e-12,
    )
    assert wave.lengths_over_lambda_lin[[0, -1]].tolist() == pytest.approx([1.0, 2.0])
    assert np.all(wave.amplitudes > 0) and wave.growth_rates_per_s.shape == wave.amplitudes.shape
    fig = wave.plot(tmp_path / "branch.png")
    speed = fig.axes[0].get_lines()[0]
    np.testing.assert_array_equal(speed.get_ydata(), 1e3 * wave.speeds_m_per_s)
    assert matplotlib.image.imread(tmp_path / "branch.png")[..., :3].std() > 0.05


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"lengths": (2, 1)}, ["lengths needs A < B"]),
        ({"lengths": 3}, ["lengths must be (A, B)"]),
        ({"waves": [0]}, ["waves must be integers from 1 to 64, got 0"]),
        ({"points_per_lambda": 8}, ["points_per_lambda must be an integer >= 16"]),
        ({"bisect_tol": 2}, ["bisect_tol must be in (0, 1)"]),
        ({"scene": "fig2_closed"}, ["fig2_closed", 'boundary = "periodic"', "'closed'"]),
        (
            {"overrides": {"parameters.sigma0": 15, "tube.length_m": 0.01, "run.t_end_s": 100}},
            ["fig3: the uniform state has no oscillatory instability"],
        ),
    ],
)
def test_travelling_wave_refuses_bad_input_in_one_line(kwargs, words):
    with pytest.raises(ValueError) as excinfo:
        simulate.travelling_wave(**kwargs)
    one_line_error(excinfo, *words)
