"""The Python API of ``stability``: the same numbers as the command line, and its refusals."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import stability
from stability.cli import main
from stability.model import Model
from stability.parameters import Parameters
from stability.phase_diagram import compute
from stability.spectrum import analyse as spectrum_of
from stability.spectrum import eigenvalues
from tests import commands


def _cli_json(capsys, *args: str) -> dict:
    assert main([*args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _plain(value):
    """``value`` as it comes back from JSON (tuples become lists)."""
    return json.loads(json.dumps(value, default=float))


@pytest.mark.parametrize(
    ("keywords", "argv"),
    [
        ({}, []),
        ({"mu": 2e-3, "sigma0": 25.0}, ["--param", "mu=2e-3", "--param", "sigma0=25"]),
        ({"sigma0": 15.0}, ["--param", "sigma0=15"]),  # stable: lambda_lin is None
        ({"coupling": "integrated"}, ["--coupling", "integrated"]),
    ],
)
def test_analyse_is_lambda_lin_json(capsys, keywords, argv):
    result = stability.analyse(**keywords)
    assert _plain(result.to_dict()) == _cli_json(capsys, "lambda-lin", *argv)


def test_analysis_is_frozen_and_carries_its_parameters():
    result = stability.analyse(mu=2e-3)
    assert isinstance(result, stability.Analysis)
    assert result.parameters == Parameters(mu=2e-3)
    assert result.lambda_lin_m == result.lambda_lin_closed_form_m  # oscillatory here
    assert result.period_s == pytest.approx(2 * math.pi / result.omega_rad_per_s)
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.lambda_lin_m = 1.0


def test_dispersion_shape_order_and_the_cli(capsys):
    k = np.array([884.0, 2000.0, 1e5])
    s = stability.dispersion(k, mu=2e-3)
    assert s.shape == (3, 2) and s.dtype == complex
    np.testing.assert_array_equal(s, eigenvalues(Parameters(mu=2e-3), k, Model()).T)
    d = _cli_json(capsys, "dispersion", "--k", "884,2000,1e5", "--param", "mu=2e-3")
    np.testing.assert_array_equal(s.real, d["s_real"])
    np.testing.assert_array_equal(s.imag, d["s_imag"])
    # At the fastest oscillatory mode s_+ is the growth rate + i omega of analyse.
    r = stability.analyse()
    top = stability.dispersion(2 * math.pi / r.lambda_max_m)[0, 0]
    assert top == pytest.approx(complex(r.growth_rate_per_s, r.omega_rad_per_s), rel=1e-9)
    assert stability.dispersion(884.0).shape == (1, 2)  # a number is one wavenumber


@pytest.mark.parametrize(
    ("call", "named"),
    [
        (lambda: stability.analyse(foo=1.0), "'foo'"),
        (lambda: stability.analyse(mu=-1.0), "'mu'"),
        (lambda: stability.analyse(E=math.nan), "'E'"),
        (lambda: stability.analyse(eta="soft"), "'eta'"),
        (lambda: stability.analyse(coupling="global"), "'global'"),
        (lambda: stability.analyse(sigma0=1e300, eps_sigma=1e-300), "overflow"),
        (lambda: stability.dispersion([1.0, -2.0]), "k[1]"),
        (lambda: stability.dispersion([[1.0]]), "one-dimensional"),
        (lambda: stability.dispersion("many"), "k must be"),
        (lambda: stability.dispersion([1.0], kappa=-1), "'kappa'"),
        (lambda: stability.compute_phase_diagram(n=1), "n must be"),
        (lambda: stability.compute_phase_diagram(D=0), "'D'"),
    ],
)
def test_bad_input_is_a_value_error_naming_it(call, named):
    with pytest.raises(ValueError) as info:
        call()
    assert named in str(info.value) and "\n" not in str(info.value)


def test_scene_file_parameters_coupling_and_effects(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(
        "[parameters]\nmu = 2e-3\nsigma0 = 25\n[model]\ncoupling = 'local'\n"
        "[effects]\ntaylor_dispersion = false\n[tube]\nlength_m = 0.02\n[run]\nt_end_s = 1e3\n"
    )  # a stationary instability: no lambda_lin or period to give lengths and times in
    params = Parameters(mu=2e-3, sigma0=25.0)
    model = Model(effects=Model().effects - {"taylor_dispersion"})
    expected = spectrum_of(params, model)
    got = stability.analyse(scene=scene)
    assert got.lambda_lin_closed_form_m == expected.lambda_lin_m
    assert got.period_s == expected.period_s
    # Keywords override the scene's parameters; coupling its coupling.
    assert stability.analyse(scene=scene, mu=1.5e-3).parameters.mu == 1.5e-3
    assert stability.analyse(scene=str(scene), coupling="integrated").coupling == "integrated"
    k = [884.0]
    np.testing.assert_array_equal(
        stability.dispersion(k, scene=scene), eigenvalues(params, k, model).T
    )


def test_scene_data_is_what_simulate_reads(tmp_path):
    """λ_lin of a scene is the one ``simulate`` sets lengths with (the same file, read twice)."""
    from simulate.scenes.reading import load_scene

    scene = tmp_path / "scene.toml"
    scene.write_text("[parameters]\nmu = 2e-3\n[effects]\ntaylor_dispersion = false\n")
    loaded = load_scene(scene)
    assert stability.analyse(scene=scene).lambda_lin_m == loaded.lambda_lin_m
    assert stability.analyse(scene=loaded.to_dict()).period_s == loaded.period_s


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ("[parameters]\nnu = 1\n", "'nu'"),
        ("[parameters]\nmu = 0\n", "'mu'"),
        ("[model]\ncoupling = 'both'\n", '"both"'),
        ("[effects]\nmagic = true\n", "magic"),
        ("[effects]\ndiffusion = 1\n", "diffusion"),
        ("parameters = 3\n", "[parameters]"),
        ("not toml [", "not valid TOML"),
    ],
)
def test_bad_scene_names_the_file_and_the_key(tmp_path, text, named):
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    with pytest.raises(ValueError) as info:
        stability.analyse(scene=scene)
    message = str(info.value)
    assert named in message and "\n" not in message
    assert "bad.toml" in message


def test_missing_scene_is_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="nowhere.toml"):
        stability.analyse(scene=tmp_path / "nowhere.toml")


def test_phase_diagram_returns_its_data_and_draws_it(tmp_path):
    d = stability.compute_phase_diagram(quick=True, mu=2e-3)
    ref = compute(Parameters(mu=2e-3), Model(), n_alpha=40, n_beta=40, n_k=80)
    np.testing.assert_array_equal(d.region, ref.region)
    np.testing.assert_array_equal(d.short_wave_band, ref.short_wave_band)
    assert sum(d.counts().values()) == 1600
    fig = d.plot()
    fig.canvas.draw()
    pixels = np.asarray(fig.canvas.buffer_rgba())[..., :3]
    assert pixels.std() > 10  # not blank
    written = d.plot(tmp_path / "pd.png")
    assert [p.suffix for p in written] == [".png", ".pdf"] and all(
        p.stat().st_size for p in written
    )


def test_import_stability_stays_light():
    """``stability report`` starts by importing the package: no matplotlib, scipy, simulate."""
    code = (
        "import sys, stability; "
        "print([m for m in ('matplotlib', 'scipy', 'simulate', 'jax') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_docstring_examples_hold():
    import doctest

    import stability.api

    result = doctest.testmod(stability.api, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted >= 5


def test_stability_and_simulate_accept_and_refuse_the_same_scenes(tmp_path):
    from simulate.scenes.reading import SceneError, load_scene

    assert stability.analyse(scene="hill").period_s == load_scene("hill").period_s  # a name
    for text in ('[tube]\nboundary = "close"\n', "[numerics]\nn = 4\n", "[tube]\nlenght = 2\n"):
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        with pytest.raises(SceneError) as by_simulate:
            load_scene(bad)
        with pytest.raises(ValueError) as by_stability:
            stability.analyse(scene=bad)
        assert str(by_stability.value) == str(by_simulate.value)


def test_the_theory_never_imports_simulate_or_jax():
    # a fresh process: importing stability and analysing (no scene) loads neither
    code = (
        "import sys, stability\n"
        "stability.analyse(mu=2e-3); stability.dispersion([884.0])\n"
        "import stability.model, stability.linear, stability.spectrum, stability.closed_forms\n"
        "import stability.phase_diagram, stability.laws, stability.identities, stability.cli\n"
        "import stability.network\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('simulate', 'jax', 'jaxlib'))\n"
        "print(bad)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["lambda-lin", "--param", "mu=-1"], "parameter 'mu' must be positive, got -1.0"),
        (["report", "--param", "muu=1"], "unknown parameter 'muu'; known: mu, a, E,"),
        (["report", "--scene", "no-such-scene"], "no-such-scene"),
    ],
)
def test_the_command_refuses_bad_input_in_one_line_with_exit_2(argv, message):
    r = commands.stability(*argv)
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.splitlines()) == 1 and message in r.stderr, r.stderr
    assert r.stderr.startswith("stability: error: ")
