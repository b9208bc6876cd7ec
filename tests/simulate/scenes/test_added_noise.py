"""``[initial] added_noise``: noise on both fields on top of a mode or a saved state."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.runs.runner import run
from simulate.runs.solver import build_solver
from simulate.scenes.initial import (
    InitialStateError,
    added_noise,
    initial_state,
    radius_perturbation,
)
from simulate.scenes.reading import SceneError, load_scene, scene_from_dict

# Few noise modes, so that every one is kept by the cut-off band and the 2/3 rule
# of the mode scene's grid (128 points on 1 lambda_lin): the start is then the mode
# plus the noise exactly, and the tests can compare fields point by point.
FEW = ["initial.noise_modes=4"]


def _fields(scene):
    """(eps, c, xi) of the initial state of ``scene`` on its grid."""
    grid, solver = build_solver(scene)
    L = scene.tube.length_m
    y = initial_state(scene.initial, scene.tube.boundary, grid, L, solver)[0]
    return np.sqrt(y[0]) - 1.0, y[1] / y[0], grid.nodes(np.array([L]))[0] / L


@pytest.mark.parametrize("direction", [0, 1])
def test_added_noise_is_the_mode_plus_noise_on_both_fields(direction):
    plain = load_scene("mode", [*FEW, f"initial.direction={direction}"])
    noisy = load_scene("mode", [*FEW, f"initial.direction={direction}", "initial.added_noise=1e-3"])
    assert noisy.initial.kind == "mode" and noisy.initial.added_noise == 1e-3
    e0, c0, xi = _fields(plain)
    e1, c1, _ = _fields(noisy)
    d_eps, d_c = added_noise(noisy.initial, "periodic", xi)
    # the projection onto the kept modes is linear in A - 1 and g - 1, and every
    # mode here is kept: what remains is FFT round-off on fields of size 1
    np.testing.assert_allclose(e1 - e0, d_eps, rtol=0, atol=1e-13)
    np.testing.assert_allclose(c1 - c0, d_c, rtol=0, atol=1e-13)
    # each field has the requested standard deviation (exact for the mode basis)
    assert np.std(d_eps) == pytest.approx(1e-3, rel=1e-12)
    assert np.std(d_c) == pytest.approx(1e-3, rel=1e-12)
    # and they are independent draws, not one field twice
    assert abs(np.corrcoef(d_eps, d_c)[0, 1]) < 0.9


def test_the_radius_noise_is_what_a_noise_start_of_the_seed_gives():
    noisy = load_scene("mode", [*FEW, "initial.added_noise=0.02", "initial.seed=7"])
    start = load_scene("mode", [*FEW, "initial.noise=0.02", "initial.seed=7"])
    xi = np.linspace(0, 1, 50, endpoint=False)
    d_eps, _ = added_noise(noisy.initial, "periodic", xi)
    np.testing.assert_array_equal(d_eps, radius_perturbation(start.initial, "periodic", xi))


def test_seeds_give_different_noise_and_zero_gives_none():
    xi = np.linspace(0, 1, 50, endpoint=False)
    a, b = (
        added_noise(
            load_scene("mode", [*FEW, "initial.added_noise=0.01", f"initial.seed={s}"]).initial,
            "periodic",
            xi,
        )
        for s in (0, 1)
    )
    assert np.abs(a[0] - b[0]).max() > 1e-3 and np.abs(a[1] - b[1]).max() > 1e-3
    zero = load_scene("mode", FEW).initial
    assert zero.added_noise == 0.0
    assert all(np.all(f == 0) for f in added_noise(zero, "periodic", xi))


@pytest.mark.parametrize("boundary", ["closed", "sealed"])
def test_added_noise_respects_held_ends(boundary):
    # closed ends hold the radius and the concentration: both noises vanish there
    sc = load_scene(
        "mode",
        [*FEW, f'tube.boundary="{boundary}"', 'numerics.method="fd"', "initial.added_noise=0.01"],
    )
    e, c, _ = _fields(sc)
    if boundary == "closed":
        assert abs(e[0]) < 1e-14 and abs(e[-1]) < 1e-14
        assert abs(c[0] - 1) < 1e-14 and abs(c[-1] - 1) < 1e-14
    else:  # sealed: the cosine basis moves the ends too
        assert abs(c[0] - 1) > 1e-5


def test_added_noise_round_trips_and_is_absent_when_zero():
    sc = load_scene("mode", [*FEW, "initial.added_noise=0.005", "initial.seed=3"])
    data = sc.to_dict()
    assert data["initial"]["added_noise"] == 0.005
    assert scene_from_dict(data, sc.source) == sc
    # a scene without it records no key, so indices written before it still match
    assert "added_noise" not in load_scene("mode").to_dict()["initial"]


def test_an_override_of_noise_replaces_added_noise_too():
    # a noise start is the whole start: --set initial.noise on a scene whose file
    # has a mode with added noise drops both, as it drops the mode
    data = {"initial": {"mode": 1, "amplitude": 1e-3, "added_noise": 0.005, "noise_modes": 4}}
    sc = scene_from_dict(data, overrides=["initial.noise=0.01"])
    assert (sc.initial.kind, sc.initial.added_noise) == ("noise", 0.0)


@pytest.mark.parametrize(
    "sets, words",
    [
        (["initial.added_noise=0.01"], "added_noise needs mode or state"),
        (["initial.mode=1", "initial.added_noise=-0.1"], "added_noise must be >= 0, got -0.1"),
        (["initial.mode=1", "initial.added_noise=1.5"], "added_noise must be < 1"),
        (["initial.mode=1", "initial.added_noise=true"], "added_noise must be a number"),
        (
            ["initial.mode=1", "initial.added_noise=0.01", "numerics.n=32"],
            r"noise_modes = 32 \(noise_basis = \"modes\"\) is not resolved by n = 32",
        ),
    ],
)
def test_bad_added_noise_is_a_one_line_scene_error(sets, words):
    # a value's own error names the override that set it, a rule across keys the file
    who = r"^(fig3\.toml|--set initial\.added_noise=\S+): \[initial\] "
    with pytest.raises(SceneError, match=who + words) as info:
        load_scene("fig3", sets)
    assert "\n" not in str(info.value)


def test_added_noise_that_empties_the_chemical_is_refused():
    sc = load_scene("mode", [*FEW, "initial.added_noise=0.9"])
    with pytest.raises(InitialStateError, match="through zero"):
        _fields(sc)


def test_added_noise_on_a_saved_state(tmp_path):
    base = ['numerics.method="fd"', "numerics.n=64", "initial.noise_modes=8"]
    first = run(load_scene("fig3", [*base, "run.periods=0.5"]))
    saved = first.save(tmp_path / "first.npz")
    sets = [*base, f'initial.state="{saved}"', "initial.added_noise=1e-3", "initial.seed=4"]
    sc = load_scene("fig3", sets)
    assert (sc.initial.kind, sc.initial.added_noise) == ("state", 1e-3)
    assert scene_from_dict(sc.to_dict(), sc.source) == sc
    e, c, xi = _fields(sc)
    d_eps, d_c = added_noise(sc.initial, "periodic", xi)
    # eight noise modes on 64 finite volumes are all kept by the cut-off band, so
    # the start is the saved frame plus the noise, to round-off
    np.testing.assert_allclose(e, first.eps[-1] + d_eps, rtol=0, atol=1e-13)
    np.testing.assert_allclose(c, first.c[-1] + d_c, rtol=0, atol=1e-13)
