"""Scenes: shipped files, defaults, units, overrides, the round trip and every error."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

import simulate.scenes.reading as scene_module
import simulate.scenes.rules as scene_rules
from simulate.scenes.reading import (
    SECTIONS,
    STEPPERS,
    Scene,
    SceneError,
    load_scene,
    scene_from_dict,
    shipped_scenes,
)
from stability.model import EFFECTS, Model
from stability.parameters import Parameters
from stability.spectrum import analyse

SPEC = analyse(Parameters())
LAM = SPEC.lambda_lin_m
T = SPEC.period_s
STABLE = "[parameters]\nsigma0 = 1.0\n"  # linearly stable: no lambda_lin, no period
SHIPPED = (
    "fig2_closed",
    "fig2_periodic",
    "fig3",
    "fig4_growth",
    "fig4_growth_closed",
    "fig5_flow",
    "mode",
)


def write(tmp_path: Path, text: str, name: str = "x.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# ----------------------------------------------------------------------
# Shipped scenes
# ----------------------------------------------------------------------
def test_the_paper_scenes_are_shipped():
    assert set(SHIPPED) <= set(shipped_scenes())


@pytest.mark.parametrize("name", shipped_scenes())
def test_every_shipped_scene_loads_and_says_what_it_is(name):
    scene = load_scene(name)
    assert scene.name == name
    assert Path(scene.source).name == f"{name}.toml"
    header = Path(scene.source).read_text().splitlines()[0]
    kinds = ("Fig", "Theory", "variant", "Network")
    assert header.startswith("# ") and any(w in header for w in kinds)
    assert load_scene(scene.source) == scene  # by path too


def test_fig3():
    s = load_scene("fig3")
    assert s.tube.boundary == "periodic"
    assert s.tube.length_m == pytest.approx(2 * LAM, rel=1e-12)
    assert (s.initial.kind, s.initial.amplitude) == ("noise", 0.01)
    assert (s.numerics.method, s.numerics.n) == ("fd", 256)  # the defaults
    assert s.run.t_end_s == pytest.approx(60 * T, rel=1e-12)
    assert s.flow is None and s.growth is None


def test_fig2_closed_and_periodic():
    closed, periodic = load_scene("fig2_closed"), load_scene("fig2_periodic")
    assert (closed.tube.boundary, closed.numerics.method) == ("closed", "fd")
    assert (periodic.tube.boundary, periodic.numerics.method) == ("periodic", "spectral")
    for s in (closed, periodic):
        assert s.tube.length_m == pytest.approx(3 * LAM, rel=1e-12)
        assert s.run.t_end_s == pytest.approx(60 * T, rel=1e-12)


@pytest.mark.parametrize(
    ("name", "boundary", "method"),
    [("fig4_growth", "periodic", "spectral"), ("fig4_growth_closed", "closed", "fd")],
)
def test_fig4_growth(name, boundary, method):
    s = load_scene(name)
    assert (s.tube.boundary, s.numerics.method, s.numerics.n) == (boundary, method, 8)
    assert s.tube.length_m == pytest.approx(0.2 * LAM, rel=1e-12)
    assert s.growth.final_length_m == pytest.approx(8 * LAM, rel=1e-12)
    assert s.growth.rate_m_per_s == pytest.approx(0.02 * LAM / T, rel=1e-12)
    assert s.run.t_end_s == pytest.approx(590 * T, rel=1e-12)


def test_fig5_flow():
    s = load_scene("fig5_flow")
    assert (s.tube.boundary, s.numerics.method) == ("flow", "fd")
    assert s.tube.length_m == pytest.approx(3 * LAM, rel=1e-12)
    assert (s.flow.J_net, s.flow.J_osc) == (0.0, 2e-13)
    assert s.flow.omega_rad_per_s == SPEC.omega_rad_per_s


def test_mode():
    s = load_scene("mode")
    assert s.tube.length_m == pytest.approx(LAM, rel=1e-12)
    assert (s.initial.kind, s.initial.mode, s.initial.amplitude) == ("mode", 1, 1e-6)
    assert s.run.t_end_s == pytest.approx(3 * T, rel=1e-12)


def test_a_bare_name_with_toml_suffix_finds_the_shipped_scene():
    assert load_scene("fig3.toml") == load_scene("fig3")


# ----------------------------------------------------------------------
# Defaults and units
# ----------------------------------------------------------------------
def test_an_empty_file_is_the_default_scene(tmp_path):
    s = load_scene(write(tmp_path, ""))
    assert s.name == "x" and s.source == str(tmp_path / "x.toml")
    assert s == dataclasses.replace(scene_from_dict({}), name="x", source=s.source)
    assert s.parameters == Parameters()
    assert (s.coupling, s.effects) == ("local", frozenset(EFFECTS))
    assert s.model == Model()
    assert s.tube.boundary == "periodic"
    assert s.tube.length_m == pytest.approx(2 * LAM, rel=1e-12)
    assert (s.flow, s.growth) == (None, None)
    assert s.initial == scene_module.Initial("noise", 0.01, 0, 0, "modes", 32)
    assert s.run.t_end_s == pytest.approx(60 * T, rel=1e-12)
    assert s.run.save_every_s == pytest.approx(T / 10, rel=1e-12)
    # finite volumes at 128 points per lambda_lin; tolerances relative to the deviation
    assert s.numerics == scene_module.Numerics(
        "fd", 256, 1e-5, 1e-16, None, "dopri5", "cutoff", 1.0
    )
    assert (s.lambda_lin_m, s.period_s, s.omega_rad_per_s) == (LAM, T, SPEC.omega_rad_per_s)
    assert s.band_edge_k_per_m == SPEC.stationary_band_edge_k_per_m
    assert "dopri5" in STEPPERS


def test_scenes_are_frozen():
    s = scene_from_dict({})
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.tube = None  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.numerics.n = 4  # type: ignore[misc]


@pytest.mark.parametrize("boundary", ["closed", "sealed", "flow"])
def test_ends_that_are_not_periodic_default_to_finite_differences(boundary):
    data = {"tube": {"boundary": boundary}}
    if boundary == "flow":
        data["flow"] = {}
    s = scene_from_dict(data)
    assert s.numerics.method == "fd"
    if boundary == "flow":
        assert s.flow == scene_module.Flow(0.0, 0.0, SPEC.omega_rad_per_s)


def test_lengths_in_lambda_lin_and_in_metres():
    assert scene_from_dict({"tube": {"length": 2.0}}).tube.length_m == 2.0 * LAM
    assert scene_from_dict({"tube": {"length": 3}}).tube.length_m == 3 * LAM  # int is a float
    assert scene_from_dict({"tube": {"length_m": 0.0142}}).tube.length_m == 0.0142
    g = scene_from_dict({"growth": {"final_length_m": 0.05, "rate_m_per_s": 1e-6}}).growth
    assert (g.final_length_m, g.rate_m_per_s) == (0.05, 1e-6)


def test_times_in_periods_and_in_seconds():
    run = scene_from_dict({"run": {"periods": 3}}).run
    assert run.t_end_s == 3 * T and run.save_every_s == pytest.approx(T / 10)
    run = scene_from_dict({"run": {"t_end_s": 5.0}}).run
    assert run.t_end_s == 5.0 and run.save_every_s == 5.0  # T / 10 clipped to t_end
    run = scene_from_dict({"run": {"t_end_s": 1000, "save_every_s": 2}}).run
    assert (run.t_end_s, run.save_every_s) == (1000.0, 2.0)
    g = scene_from_dict({"growth": {"final_length": 4, "duration_periods": 100}}).growth
    assert g.final_length_m == 4 * LAM
    assert g.rate_m_per_s == pytest.approx(2 * LAM / (100 * T), rel=1e-12)


def test_flow_omega_as_a_number():
    s = scene_from_dict({"tube": {"boundary": "flow"}, "flow": {"J_net": 1e-13, "omega": 0.1}})
    assert s.flow == scene_module.Flow(1e-13, 0.0, 0.1)


def test_stable_parameters_load_in_si_units(tmp_path):
    s = load_scene(write(tmp_path, STABLE + "[tube]\nlength_m = 0.01\n[run]\nt_end_s = 600\n"))
    assert (s.lambda_lin_m, s.period_s, s.omega_rad_per_s, s.band_edge_k_per_m) == (None,) * 4
    assert s.run.save_every_s == pytest.approx(1.0)  # t_end / 600 without a period


def test_effects_and_coupling():
    s = scene_from_dict(
        {"effects": {"nonlinear_elasticity": False}, "model": {"coupling": "local"}}
    )
    assert s.effects == frozenset(EFFECTS) - {"nonlinear_elasticity"}
    assert s.model == Model(coupling="local", effects=s.effects)


def test_fixed_steps_and_modes():
    s = scene_from_dict({"numerics": {"dt_s": 0.5, "stepper": "bs32", "n": 66}})
    assert (s.numerics.dt_s, s.numerics.rtol, s.numerics.stepper) == (0.5, 1e-5, "bs32")
    s = scene_from_dict({"initial": {"mode": 3, "seed": 4}, "numerics": {"n": 32}})
    assert (s.initial.kind, s.initial.mode, s.initial.amplitude, s.initial.seed) == (
        "mode",
        3,
        1e-6,
        4,
    )
    s = scene_from_dict({"initial": {"noise": 0.02, "noise_basis": "white"}, "numerics": {"n": 8}})
    assert (s.initial.kind, s.initial.amplitude, s.initial.noise_basis) == ("noise", 0.02, "white")


def test_the_spectrum_is_computed_once_per_load(monkeypatch):
    calls = []

    def counting(params, model):
        calls.append(model)
        return analyse(params, model)

    monkeypatch.setattr(scene_rules, "analyse", counting)
    load_scene("fig4_growth")
    assert len(calls) == 1


# ----------------------------------------------------------------------
# Overrides
# ----------------------------------------------------------------------
def test_overrides_are_parsed_as_toml_or_as_bare_strings():
    s = load_scene("fig3", ["numerics.n=256", "initial.seed = 7"])
    assert (s.numerics.n, s.initial.seed) == (256, 7)
    s = load_scene("fig3", ["tube.boundary=closed", "numerics.method=fd", "numerics.rtol=1e-8"])
    assert (s.tube.boundary, s.numerics.method, s.numerics.rtol) == ("closed", "fd", 1e-8)
    s = load_scene("fig3", ['tube.boundary="sealed"', "numerics.method='fd'"])
    assert s.tube.boundary == "sealed"
    s = load_scene("fig3", ["parameters.mu=3e-3", "effects.advection=false"])
    assert s.parameters.mu == 3e-3 and "advection" not in s.effects


def test_an_override_replaces_the_alternative_forms_in_the_file():
    s = load_scene("fig3", ["tube.length_m=0.01", "run.t_end_s=100", "numerics.dt_s=0.1"])
    assert (s.tube.length_m, s.run.t_end_s, s.numerics.dt_s) == (0.01, 100.0, 0.1)
    s = load_scene("fig3", ["initial.mode=2"])
    assert (s.initial.kind, s.initial.mode) == ("mode", 2)
    s = load_scene("mode", ["initial.noise=0.01"])
    assert (s.initial.kind, s.initial.amplitude) == ("noise", 0.01)


def test_overrides_that_conflict_with_each_other_are_refused():
    with pytest.raises(SceneError, match=r"fig3\.toml: \[tube\] length and length_m"):
        load_scene("fig3", ["tube.length=1", "tube.length_m=0.01"])


def test_overrides_on_a_dict_and_new_sections():
    s = scene_from_dict({}, overrides=["growth.final_length=3", "growth.duration_periods=10"])
    assert s.growth.final_length_m == 3 * LAM


@pytest.mark.parametrize("item", ["numerics.n", "n=3", "=3", "numerics.=3", "a.b.c=1"])
def test_malformed_overrides(item):
    with pytest.raises(
        SceneError, match=r"malformed override; expected SECTION\.KEY=VALUE$"
    ) as err:
        load_scene("fig3", [item])
    assert str(err.value).startswith(f"--set {item}: ")


# ----------------------------------------------------------------------
# Round trip
# ----------------------------------------------------------------------
ROUND_TRIP = [
    {},
    {"parameters": {"mu": 3e-3, "kappa": 0}, "effects": {"taylor_dispersion": False}},
    {"tube": {"boundary": "flow", "length_m": 0.02}, "flow": {"J_osc": 1e-13, "omega": 0.05}},
    {"tube": {"boundary": "sealed"}, "numerics": {"dt_s": 0.25, "n": 65, "atol": 1e-12}},
    {"initial": {"mode": 2, "amplitude": -1e-4, "seed": 3}, "run": {"periods": 2.5}},
    {
        "growth": {"final_length": 3, "rate_m_per_s": 2e-7},
        "numerics": {"regularisation": "resolve"},
    },
    {"initial": {"noise": 0, "noise_basis": "white"}, "numerics": {"cutoff_fraction": 0.5}},
]


def _round_trip(scene: Scene) -> Scene:
    data = json.loads(json.dumps(scene.to_dict()))  # JSON-serialisable, exactly
    return scene_from_dict(data, source=scene.source)


@pytest.mark.parametrize("name", shipped_scenes())
def test_round_trip_of_shipped_scenes(name):
    scene = load_scene(name)
    assert _round_trip(scene) == scene


@pytest.mark.parametrize("data", ROUND_TRIP)
def test_round_trip(data):
    scene = scene_from_dict(data, source="case.toml")
    assert _round_trip(scene) == scene


def test_to_dict_is_fully_resolved_and_in_si():
    d = load_scene("fig4_growth").to_dict()
    assert set(d) <= set(SECTIONS)
    assert set(d["parameters"]) == set(Parameters().as_dict())
    assert set(d["effects"]) == set(EFFECTS)
    assert set(d["tube"]) == {"length_m", "boundary"}
    assert set(d["growth"]) == {"final_length_m", "rate_m_per_s"}
    assert set(d["run"]) == {"t_end_s", "save_every_s"}
    # a tube's numerics: every key but dt_s and the network's cells_per_lambda
    assert set(d["numerics"]) == set(SECTIONS["numerics"]) - {"dt_s", "cells_per_lambda"}
    for section, table in d.items():
        assert set(table) <= set(SECTIONS[section]) or section == "parameters"
    flow = load_scene("fig5_flow").to_dict()["flow"]
    assert flow["omega"] == SPEC.omega_rad_per_s  # "linear" resolved to rad/s


# ----------------------------------------------------------------------
# Errors: one line, naming the file and the key
# ----------------------------------------------------------------------
ERRORS = [
    # structure
    ("[lenght]\n", "unknown section [lenght]"),
    ("tube = 3\n", "[tube] must be a table, got 3"),
    ("[tube]\nlenght = 2\n", "unknown key [tube] lenght"),
    ("[tube]\nlength = 2\n[tube.x]\ny = 1\n", "unknown key [tube] x"),
    ("[effects]\nwind = true\n", "unknown key [effects] wind"),
    # types
    ('[tube]\nlength = "2"\n', '[tube] length must be a number, got "2"'),
    ("[tube]\nlength = true\n", "[tube] length must be a number, got true"),
    ("[tube]\nlength = nan\n", "[tube] length must be finite"),
    ("[tube]\nboundary = 3\n", "[tube] boundary must be one of"),
    (
        '[tube]\nboundary = "open"\n',
        '[tube] boundary must be one of "periodic", "closed", "sealed"',
    ),
    ("[numerics]\nn = 128.0\n", "[numerics] n must be an integer, got 128.0"),
    ("[numerics]\nn = true\n", "[numerics] n must be an integer, got true"),
    ("[effects]\nadvection = 1\n", "[effects] advection must be true or false, got 1"),
    ('[model]\ncoupling = "global"\n', "[model] coupling must be one of"),
    ('[numerics]\nstepper = "euler"\n', "[numerics] stepper must be one of"),
    ('[numerics]\nmethod = "fem"\n', "[numerics] method must be one of"),
    ('[numerics]\nregularisation = "none"\n', "[numerics] regularisation must be one of"),
    ('[initial]\nnoise_basis = "pink"\n', "[initial] noise_basis must be one of"),
    ("[initial]\nseed = 1.5\n", "[initial] seed must be an integer"),
    ("[initial]\nmode = [1]\n", "[initial] mode must be an integer"),
    # impossible values
    ("[tube]\nlength = -1\n", "[tube] length must be > 0, got -1"),
    ("[tube]\nlength_m = 0\n", "[tube] length_m must be > 0, got 0"),
    ("[numerics]\nn = 4\n", "[numerics] n must be >= 8, got 4"),
    ('[numerics]\nmethod = "spectral"\nn = 127\n', "[numerics] n must be even"),
    ("[numerics]\nrtol = 0\n", "[numerics] rtol must be > 0"),
    ("[numerics]\nrtol = 1.5\n", "[numerics] rtol must be < 1"),
    ("[numerics]\natol = -1e-9\n", "[numerics] atol must be > 0"),
    ("[numerics]\ndt_s = 0\n", "[numerics] dt_s must be > 0"),
    ("[run]\nt_end_s = 10\n[numerics]\ndt_s = 20\n", "[numerics] dt_s must be <= t_end_s"),
    ("[numerics]\ncutoff_fraction = 0\n", "[numerics] cutoff_fraction must be > 0"),
    ("[run]\nperiods = 0\n", "[run] periods must be > 0"),
    ("[run]\nt_end_s = -5\n", "[run] t_end_s must be > 0"),
    ("[run]\nt_end_s = 10\nsave_every_s = 20\n", "[run] save_every_s must be <= t_end_s"),
    ("[run]\nsave_every_s = 0\n", "[run] save_every_s must be > 0"),
    ("[initial]\nnoise = -0.01\n", "[initial] noise must be >= 0"),
    ("[initial]\nnoise = 1.5\n", "[initial] noise must be < 1"),
    ("[initial]\nseed = -1\n", "[initial] seed must be >= 0"),
    ("[initial]\nmode = 0\n", "[initial] mode must be >= 1"),
    ("[initial]\nmode = 128\n", "[initial] mode = 128 is not resolved by n = 256"),
    ("[initial]\nmode = 1\namplitude = 0\n", "[initial] amplitude must satisfy"),
    ("[initial]\nnoise_modes = 0\n", "[initial] noise_modes must be >= 1"),
    ("[initial]\nnoise_modes = 128\n", "[initial] noise_modes = 128"),
    ("[numerics]\nn = 64\n", '[initial] noise_modes = 32 (noise_basis = "modes") is not resolved'),
    ("[initial]\namplitude = 0.01\n", "[initial] amplitude needs mode"),
    ('[tube]\nboundary = "flow"\n[flow]\nomega = -1\n', "[flow] omega must be >= 0"),
    ('[tube]\nboundary = "flow"\n[flow]\nomega = "fast"\n', '[flow] omega must be "linear"'),
    ('[tube]\nboundary = "flow"\n[flow]\nJ_osc = inf\n', "[flow] J_osc must be finite"),
    ('[tube]\nboundary = "flow"\n[flow]\nJ_net = "a"\n', "[flow] J_net must be a number"),
    (
        "[growth]\nfinal_length = 1.0\nduration_periods = 9\n",
        "[growth] final_length = 1.0 must exceed",
    ),
    ("[growth]\nfinal_length_m = 1e-3\nrate_m_per_s = 1\n", "[growth] final_length_m = 0.001 must"),
    ("[growth]\nduration_periods = 9\n", "[growth] needs final_length"),
    ("[growth]\nfinal_length = 3\n", "[growth] needs duration_periods or rate_m_per_s"),
    ("[growth]\nfinal_length = 3\nrate_m_per_s = 0\n", "[growth] rate_m_per_s must be > 0"),
    (
        "[growth]\nfinal_length = 3\nduration_periods = -1\n",
        "[growth] duration_periods must be > 0",
    ),
    # combinations
    (
        '[tube]\nboundary = "closed"\n[numerics]\nmethod = "spectral"\n',
        '[numerics] method = "spectral" needs boundary = "periodic", got "closed"',
    ),
    ("[flow]\nJ_osc = 1e-13\n", '[flow] needs boundary = "flow" in [tube], got "periodic"'),
    (
        '[tube]\nboundary = "closed"\n[flow]\n',
        '[flow] needs boundary = "flow" in [tube], got "closed"',
    ),
    ('[tube]\nboundary = "flow"\n', '[tube] boundary = "flow" needs a [flow] section'),
    ("[tube]\nlength = 2\nlength_m = 0.01\n", "[tube] length and length_m are both given"),
    ("[run]\nperiods = 2\nt_end_s = 9\n", "[run] periods and t_end_s are both given"),
    ("[numerics]\nrtol = 1e-6\ndt_s = 0.1\n", "[numerics] rtol and dt_s are both given"),
    ("[initial]\nnoise = 0.01\nmode = 1\n", "[initial] noise and mode are both given"),
    (
        "[growth]\nfinal_length = 3\nfinal_length_m = 0.1\nrate_m_per_s = 1e-6\n",
        "[growth] final_length and final_length_m are both given",
    ),
    (
        "[growth]\nfinal_length = 3\nduration_periods = 9\nrate_m_per_s = 1e-6\n",
        "[growth] duration_periods and rate_m_per_s are both given",
    ),
    # units the linear theory cannot give
    (STABLE, "[tube] length (default 2) is in units of lambda_lin"),
    (STABLE + "[tube]\nlength = 3\n", "[tube] length = 3 is in units of lambda_lin"),
    (STABLE + "[tube]\nlength_m = 0.01\n", "[run] periods (default 60) is in units of the linear"),
    (
        STABLE + "[tube]\nlength_m = 0.01\n[run]\nt_end_s = 9\n[growth]\nfinal_length = 2\n",
        "[growth] final_length = 2 is in units of lambda_lin",
    ),
    (
        STABLE + '[tube]\nlength_m = 0.01\nboundary = "flow"\n[flow]\n[run]\nt_end_s = 9\n',
        '[flow] omega = "linear" needs an oscillatory linear mode',
    ),
    # parameters, checked by Parameters
    ("[parameters]\nmu2 = 1\n", "[parameters] unknown parameter 'mu2'"),
    ("[parameters]\nmu = -1\n", "[parameters] parameter 'mu' must be positive"),
    ('[parameters]\nmu = "thick"\n', "[parameters] parameter 'mu' must be a number"),
    ("[parameters]\nE = true\n", "[parameters] parameter 'E' must be a number"),
    # not TOML
    ("[tube\nlength = 2\n", "not valid TOML: "),
    ("[tube]\nlength = \n", "not valid TOML: "),
    ("[tube]\nlength = 2\nlength = 3\n", "not valid TOML: "),
]


@pytest.mark.parametrize(("text", "fragment"), ERRORS, ids=[e[1][:50] for e in ERRORS])
def test_errors_name_the_file_and_the_key(tmp_path, text, fragment):
    path = write(tmp_path, text)
    with pytest.raises(SceneError) as err:
        load_scene(path)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    assert fragment in message


def test_the_reason_of_a_missing_unit_comes_from_the_spectrum(tmp_path):
    path = write(tmp_path, STABLE)
    with pytest.raises(SceneError, match="linearly stable") as err:
        load_scene(path)
    assert analyse(Parameters(sigma0=1.0)).reason in str(err.value)


def test_periods_need_an_oscillatory_mode_even_when_lambda_lin_exists(tmp_path):
    # Without stretch-activated release the instability is stationary: lambda_lin
    # exists, the period does not.
    path = write(tmp_path, "[effects]\nstretch_release = false\n")
    with pytest.raises(SceneError, match=r"\[run\] periods \(default 60\).*stationary"):
        load_scene(path)
    s = load_scene(path, ["run.t_end_s=100"])
    assert s.lambda_lin_m is not None and s.period_s is None
    assert s.tube.length_m == 2 * s.lambda_lin_m
    assert s.run.save_every_s == pytest.approx(100 / 600)


def test_not_utf8(tmp_path):
    path = tmp_path / "x.toml"
    path.write_bytes(b"[tube]\nboundary = '\xff'\n")
    with pytest.raises(SceneError, match=r"x\.toml: not valid TOML: not UTF-8"):
        load_scene(path)


@pytest.mark.parametrize("source", ["foo", "foo.toml", "no/such/fig3.toml"])
def test_missing_scene(source):
    with pytest.raises(SceneError) as err:
        load_scene(source)
    message = str(err.value)
    assert message.startswith(f"no scene file or shipped scene named {source!r}")
    assert "fig3" in message and "\n" not in message


def test_a_directory_is_not_a_scene(tmp_path):
    with pytest.raises(SceneError, match="no scene file or shipped scene named"):
        load_scene(tmp_path)


def test_dict_errors_name_the_source():
    with pytest.raises(SceneError, match=r"^run\.json: \[tube\] length must be > 0, got -1$"):
        scene_from_dict({"tube": {"length": -1}}, source="run.json")
    with pytest.raises(SceneError, match=r"^<dict>: unknown key \[run\] period;"):
        scene_from_dict({"run": {"period": 1}})


def test_override_errors_name_the_override_and_the_key():
    with pytest.raises(
        SceneError, match=r"^--set numerics.n=4: \[numerics\] n must be >= 8, got 4$"
    ):
        load_scene("fig3", ["numerics.n=4"])
    with pytest.raises(SceneError, match=r'^fig3\.toml: \[numerics\] method = "spectral" needs'):
        load_scene("fig3", ['numerics.method="spectral"', "tube.boundary=closed"])
    with pytest.raises(SceneError, match=r"^--set numerics.N=4: unknown key \[numerics\] N;"):
        load_scene("fig3", ["numerics.N=4"])
    with pytest.raises(
        SceneError, match=r"^--set paramters.mu=2e-3: unknown section \[paramters\];"
    ):
        load_scene("fig3", ["paramters.mu=2e-3"])
    with pytest.raises(SceneError, match=r"^--set parameters.muu=1: \[parameters\] unknown"):
        load_scene("fig3", ["parameters.muu=1"])
    with pytest.raises(SceneError, match=r"^--set model.constants.KK=1: model.constants.KK: not"):
        load_scene("hill", ["model.constants.KK=1"])
    with pytest.raises(SceneError, match=r"^--unset model.constants.K: model.laws.activation: "):
        load_scene("hill", ["~model.constants.K"])
    with pytest.raises(SceneError, match=r"^fig3\.toml: \[initial\] noise and mode"):
        load_scene("fig3", ["initial.mode=1", "initial.noise=0.02"])


def test_scene_error_is_a_value_error():
    assert issubclass(SceneError, ValueError)
    assert math.isfinite(load_scene("fig3").run.t_end_s)


def test_numpy_scalars_are_numbers_and_come_back_as_python_ones():
    import numpy as np

    s = scene_from_dict({"numerics": {"n": np.int64(256)}, "tube": {"length": np.float64(1.5)}})
    assert type(s.numerics.n) is int and s.numerics.n == 256
    assert s.tube.length_m == 1.5 * LAM
    json.dumps(s.to_dict())


def test_a_model_the_linear_theory_cannot_handle_loads_in_si_units_only(tmp_path):
    # Without diffusion the derivation of the spectrum has no k -> oo branch.
    path = write(tmp_path, "[effects]\ndiffusion = false\n")
    with pytest.raises(SceneError, match=r"\[tube\] length .* cannot be computed"):
        load_scene(path)
    s = load_scene(path, ["tube.length_m=0.01", "run.t_end_s=60"])
    assert "diffusion" not in s.effects
    assert (s.lambda_lin_m, s.period_s, s.omega_rad_per_s, s.band_edge_k_per_m) == (None,) * 4


@pytest.mark.parametrize("length,n", [(2.0, 256), (0.2, 128), (7.0, 896)])
def test_the_default_resolution_follows_the_tube(length, n):
    s = scene_from_dict({"tube": {"length": length}})
    assert s.numerics.n == n and s.resolution_warning is None


def test_a_coarse_explicit_grid_is_warned_about_in_one_line():
    s = scene_from_dict({"tube": {"length": 20.0}, "numerics": {"n": 128}})
    assert "6.4 points per lambda_lin" in s.resolution_warning
    assert "\n" not in s.resolution_warning
    assert (
        scene_from_dict({"tube": {"length": 2.0}, "numerics": {"n": 66}}).resolution_warning is None
    )


# ----------------------------------------------------------------------
# Model variants ([model.laws], issue 12)
# ----------------------------------------------------------------------
def test_a_variant_scene_records_its_laws_and_round_trips():
    hill = load_scene("hill")
    assert dict(hill.laws.given) == {"activation": "c**n / (K**n + c**n) * (1 + K**n)"}
    assert hill.lambda_lin_m == pytest.approx(LAM, rel=1e-12)  # f(1) = 1 keeps the trace
    assert hill.period_s > 1.1 * T  # f'(1) = 0.78 lowers ω
    data = hill.to_dict()
    assert data["model"]["constants"] == {"K": 0.8, "n": 2.0}
    assert scene_from_dict(data, hill.source) == hill
    assert "laws" not in load_scene("fig3").to_dict()["model"]  # the paper's: unchanged


@pytest.mark.full(reason="derives a variant's theory")
def test_laws_and_constants_can_be_overridden():
    s = load_scene("hill", ["model.constants.n=3", 'model.laws.release="exp(eps/eps_c)"'])
    assert dict(s.laws.constants)["n"] == 3
    assert dict(s.laws.given)["release"] == "exp(eps/eps_c)"


@pytest.mark.parametrize(
    "toml,message",
    [
        ('[model.laws]\nactivation = "os.system(1)"\n', "model.laws.activation: call of"),
        ('[model.laws]\nactivation = "c*x"\n', "model.laws.activation: unknown name 'x'"),
        ('[model.laws]\nrelease = "1 + eps + 1"\n', "model.laws.release: must equal 1"),
        ('[model.laws]\nsoftening = "1/eps"\n', "model.laws.softening: its value is not finite"),
        ("[model]\nlaws = 3\n", "model.laws: must be a table"),
        ("[model.constants]\nK = 1.0\n", "model.constants.K: not used by any law"),
        (
            '[effects]\nstretch_release = false\n[model.laws]\nrelease = "1 + eps"\n',
            "model.laws.release: replaces the stretch_release term, which is switched off",
        ),
    ],
)
def test_a_bad_law_is_one_line_naming_file_and_key(tmp_path, toml, message):
    path = tmp_path / "bad.toml"
    path.write_text(toml)
    with pytest.raises(SceneError) as info:
        load_scene(str(path))
    assert str(path) in str(info.value) and message in str(info.value)
    assert "\n" not in str(info.value)
