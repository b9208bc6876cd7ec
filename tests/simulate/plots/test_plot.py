"""``simulate plot``: each picture is written, is not blank, and holds the run's data.

Most runs here are synthetic ``.npz`` files in the format of
``RunResult.save`` (travelling and standing sines with a known class and wave
size), so the tests do not depend on the engine; one small real run checks
that the picture's window, class and wave size are those of the run's summary.
"""

from __future__ import annotations

import json
import subprocess
import sys

import matplotlib.image
import numpy as np
import pytest

import stability
from simulate.commands.main import main
from simulate.plots.batch import batch_counts, draw_batch
from simulate.plots.run import PlotError, draw_run, read_run, run_view
from simulate.runs.analysis import spatial_spectrum
from stability.model import EFFECTS

LINEAR = stability.analyse()
T, LAMBDA = LINEAR.period_s, LINEAR.lambda_lin_m
N_T = 151  # 15 periods saved at T/10: the window is the last 101 frames
WINDOW = slice(N_T - 101, N_T)


def write_run(path, *, m=2, travelling=True, boundary="periodic", seed=0, status="ok"):
    """A run file of a sine of mode ``m`` in a tube of 2 λ_lin (wave size 2 λ_lin / m)."""
    L = 2 * LAMBDA
    N = 32
    t = np.arange(N_T) * T / 10
    z = np.arange(N) * L / N
    phase = 2 * np.pi * m * z[None, :] / L
    omega_t = 2 * np.pi * t[:, None] / T
    eps = 0.01 * (np.sin(phase - omega_t) if travelling else np.sin(phase) * np.cos(omega_t))
    eps = eps * (1 + 0.5 * t[:, None] / t[-1])  # growing, so the window matters
    scene = {
        "parameters": stability.Parameters().as_dict(),
        "model": {"coupling": "local"},
        "effects": dict.fromkeys(EFFECTS, True),
        "tube": {"length_m": L, "boundary": boundary},
        "initial": {"seed": seed},
    }
    meta = {"scene": scene, "name": "synthetic", "seed": seed, "status": status, "message": ""}
    np.savez_compressed(
        path,
        t=t,
        z=z,
        L=np.full(N_T, L),
        eps=eps,
        c=1 + eps,
        Q=1e-12 * np.cos(phase - omega_t),
        meta=json.dumps(meta),
    )
    return path


def not_blank(path) -> None:
    pixels = matplotlib.image.imread(path)[..., :3]
    assert pixels.std() > 0.05, f"{path} is blank"


@pytest.mark.parametrize(
    ("m", "travelling", "pattern"),
    [(2, True, "two-waves"), (1, True, "one-wave"), (2, False, "two-antisymmetric")],
)
def test_run_picture_holds_the_window_class_and_wave_size(tmp_path, m, travelling, pattern):
    run = read_run(write_run(tmp_path / "r.npz", m=m, travelling=travelling, seed=7))
    view = run_view(run)
    assert view.window == WINDOW and view.pattern == pattern
    assert view.wave_size_m == pytest.approx(2 * LAMBDA / m, rel=1e-12)
    fig = draw_run(run)
    kymo, _, flux, spec = fig.axes  # the colour bar is the second
    np.testing.assert_array_equal(kymo.images[0].get_array(), run.eps[WINDOW].T)
    a = run.scene["parameters"]["a"] * (1 + run.eps[WINDOW])
    freq, power = spatial_spectrum(a, run.L[-1], True)
    np.testing.assert_array_equal(spec.get_lines()[0].get_ydata(), power[1:])
    assert spec.get_lines()[1].get_xdata()[0] == pytest.approx(1e-3 / view.wave_size_m)
    np.testing.assert_array_equal(flux.get_lines()[0].get_ydata(), run.Q[:, 16])
    title = fig.texts[0].get_text()
    assert "synthetic, seed 7" in title and pattern in title
    assert f"= {2 / m:.3g} $\\lambda_{{lin}}$" in title


def test_a_closed_tube_has_no_class_and_a_failed_run_says_so(tmp_path):
    run = read_run(write_run(tmp_path / "r.npz", boundary="closed", status="failed"))
    assert run_view(run).pattern is None
    title = draw_run(run).texts[0].get_text()
    assert "no class (not periodic)" in title and "run failed" in title


@pytest.mark.full(reason="a run and a subprocess")
def test_the_window_class_and_wave_size_are_the_summarys(tmp_path):
    """One small real run: the picture reads what ``simulate run`` summarised."""
    out = tmp_path / "mode.npz"
    argv = ["run", "mode", "--set", "run.periods=2", "--set", "numerics.n=32"]
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "simulate.commands.main",
            *argv,
            "--quiet",
            "--json",
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    view = run_view(read_run(out))
    assert view.wave_size_m == summary["wave_size_m"] and view.pattern == summary["pattern"]
    assert main(["plot", str(out)]) == 0
    not_blank(tmp_path / "mode.png")


def test_cli_writes_a_run_picture(tmp_path, capsys):
    run = write_run(tmp_path / "r.npz")
    assert main(["plot", str(run), "-o", str(tmp_path / "pic.pdf")]) == 0
    assert (tmp_path / "pic.pdf").read_bytes().startswith(b"%PDF")
    assert main(["plot", str(run)]) == 0  # default: beside the run
    assert capsys.readouterr().out.splitlines()[-1] == f"wrote {tmp_path / 'r.png'}"
    not_blank(tmp_path / "r.png")


def write_batch(directory, kind="ensemble", boundary="periodic"):
    """An index over four runs of known class and one failed run."""
    directory.mkdir()
    design = [(1, True), (2, True), (2, True), (2, False)]
    runs = []
    for i, (m, travelling) in enumerate(design):
        name = f"seed-{i:05d}"
        run = read_run(write_run(directory / f"{name}.npz", m=m, travelling=travelling, seed=i))
        view = run_view(run)
        summary = {
            "pattern": view.pattern,
            "wave_size_m": view.wave_size_m,
            "wave_size_over_lambda_lin": view.wave_size_m / LAMBDA,
        }
        values = {"tube.length": float(i + 1)} if kind == "sweep" else {}
        runs.append(
            {"run": name, "file": f"{name}.npz", "seed": i, "values": values, "status": "ok"}
            | {"message": "", "wall_s": 0.1, "summary": summary}
        )
    failed = {"run": "seed-00004", "file": None, "seed": 4, "values": {}, "status": "failed"}
    runs.append(failed | {"message": "blew up", "wall_s": 0.1, "summary": None})
    vary = {"tube.length": [1.0, 2.0, 3.0, 4.0]} if kind == "sweep" else {}
    index = {"kind": kind, "source": "/x/fig3.toml", "scene": {}, "overrides": [], "vary": vary}
    (directory / "index.json").write_text(json.dumps(index | {"runs": runs}))
    return directory


def test_ensemble_picture_holds_the_class_counts_and_kymographs(tmp_path):
    directory = write_batch(tmp_path / "ens")
    counts = batch_counts(json.loads((directory / "index.json").read_text()))
    assert counts == {
        "one-wave": 1,
        "two-waves": 2,
        "three-waves": 0,
        "two-antisymmetric": 1,
        "two-asymmetric": 0,
        "other": 0,
    }
    fig = draw_batch(directory)
    classes, sizes = fig.axes[:2]
    heights = [bar.get_height() for bar in classes.patches]
    assert heights == [counts[name] / 4 for name in counts]
    assert [t.get_text() for t in classes.texts] == [str(v) for v in counts.values()]
    assert sum(bar.get_height() for bar in sizes.patches) == 4  # a histogram of 4 runs
    shown = [ax for ax in fig.axes if ax.images]
    assert len(shown) == 3
    for ax in shown:
        name = ax.get_title().split(":")[0]  # "seed-00001: two-waves"
        run = read_run(directory / f"{name}.npz")
        np.testing.assert_array_equal(ax.images[0].get_array(), run.eps[run_view(run).window].T)
    assert "5 runs, 4 ok, 1 failed" in fig.texts[0].get_text()


def test_sweep_picture_has_wave_size_against_the_swept_value(tmp_path, capsys):
    directory = write_batch(tmp_path / "sweep", kind="sweep")
    fig = draw_batch(directory)
    points = fig.axes[1].get_lines()[0]
    np.testing.assert_array_equal(points.get_xdata(), [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(points.get_ydata(), [2.0, 1.0, 1.0, 1.0], rtol=1e-12)
    assert fig.axes[1].get_xlabel() == "tube.length [lambda_lin]"
    assert main(["plot", str(directory)]) == 0
    not_blank(tmp_path / "sweep.png")  # default: DIR.png beside DIR


def _bad_inputs(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not a run\n")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    np.save(tmp_path / "single.npy", np.zeros(3))
    (tmp_path / "empty").mkdir()
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "index.json").write_text("{")
    run = write_run(tmp_path / "r.npz")
    return [
        ([str(text)], "not a run file"),
        ([str(tmp_path / "other.npz")], "no 't' array"),
        ([str(tmp_path / "single.npy")], "not an .npz archive"),
        ([str(tmp_path / "missing.npz")], "no such file"),
        ([str(tmp_path / "empty")], "has no index.json"),
        ([str(tmp_path / "broken")], "is not an ensemble or sweep index"),
        ([str(run), "-o", str(tmp_path / "r.xyz")], "unknown picture format"),
    ]


def test_bad_input_is_one_line_naming_the_file_exit_2(tmp_path, capsys):
    for argv, said in _bad_inputs(tmp_path):
        assert main(["plot", *argv]) == 2, argv
        err = capsys.readouterr().err
        assert said in err and len(err.strip().splitlines()) == 1, err
        assert argv[-1].split("/")[-1] in err


@pytest.mark.full(reason="a subprocess")
def test_bad_input_through_a_subprocess(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not a run\n")
    proc = subprocess.run(
        [sys.executable, "-m", "simulate.commands.main", "plot", str(text)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert (
        proc.stderr.strip() == f"simulate: error: {str(text)!r} is not a run file of simulate"
        " (not an .npz archive)"
    )


def test_plot_error_is_a_value_error():
    assert issubclass(PlotError, ValueError)
