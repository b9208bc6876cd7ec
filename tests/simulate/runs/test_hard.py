r"""Numerically hard cases (issue 3, section 6); every test is marked ``hard``.

Each case either stays bounded (finite fields, the balance it must keep) or
stops with a clear error, exit status 1 and the fields it had computed; never
NaN fields silently.  The cases:

* a grid that resolves the stationary short-wave band (finite volumes, n = 256
  on the Fig 3 tube: :math:`2/\Delta z=3.6\times10^4>k_c=2.44\times10^4` /m):
  under the cut-off the pattern is the n = 128 one; with ``resolve`` the band
  takes over (the raw model's frozen zig-zag, documented here);
* just above onset (the paper's :math:`\alpha=1.01`, reached by
  :math:`\epsilon_\sigma`): a single mode grows at the linear rate, noise
  stays small and grows no faster than the fastest linear mode;
* strong nonlinearity: :math:`\kappa=10^4` (saturation amplitude scales as
  :math:`\kappa^{-1/2}`), and the Fig 5 flow tube with ten times its
  :math:`J_{osc}` (volume balance against the imposed flux);
* a long tube (10 λ_lin, sealed, finite volumes);
* the radius approaching zero (:math:`\kappa=0`: nothing bounds the
  deformation) and huge initial amplitudes, through ``simulate run``.

Measured numbers (2-core machine) are in ``docs/numerics.md``; the whole module
runs in about 35 s on an idle 2-core machine (under a minute when shared).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from simulate.runs.runner import run
from simulate.scenes.initial import radius_perturbation
from simulate.scenes.reading import load_scene
from stability.parameters import Parameters
from stability.spectrum import analyse, eigenvalues
from tests.timeouts import HUNG_S

pytestmark = [
    pytest.mark.full(reason="numerically hard cases: fine grids, long runs (pytest -m hard)"),
    pytest.mark.hard,
]

FD = 'numerics.method="fd"'


def _run(name: str, *overrides: str):
    return run(load_scene(name, list(overrides)))


def _finite(result) -> bool:
    return bool(
        np.all(np.isfinite(result.eps))
        and np.all(np.isfinite(result.c))
        and np.all(np.isfinite(result.Q))
    )


def simulate(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "simulate.commands.main", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=HUNG_S,
    )


# ----------------------------------------------------------------------
# A grid fine enough for the short-wave band
# ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def fig3_fd():
    """Fig 3 scene (periodic, 2 lambda_lin, 60 periods, seed 0), finite volumes."""
    runs = {
        (128, "cutoff"): _run("fig3", FD, "numerics.n=128"),
        (256, "cutoff"): _run("fig3", FD, "numerics.n=256"),
        (256, "resolve"): _run("fig3", FD, "numerics.n=256", 'numerics.regularisation="resolve"'),
    }
    return {key: (r, r.summary()) for key, r in runs.items()}


def test_fine_grid_resolves_the_band():
    sc = load_scene("fig3", [FD, "numerics.n=256"])
    dz = sc.tube.length_m / 256
    assert 2 / dz > sc.band_edge_k_per_m > 2 / (2 * dz)  # n = 256 reaches the band, 128 does not


def test_cutoff_pattern_does_not_change_with_the_grid(fig3_fd):
    (r1, coarse), (r2, fine) = fig3_fd[(128, "cutoff")], fig3_fd[(256, "cutoff")]
    assert _finite(r1) and _finite(r2)
    assert coarse["pattern"] == fine["pattern"] == "two-antisymmetric"
    assert coarse["wave_size_over_lambda_lin"] == fine["wave_size_over_lambda_lin"] == 1.0
    # measured 0.06158 and 0.06178
    assert abs(fine["max_abs_eps"] - coarse["max_abs_eps"]) < 0.01 * coarse["max_abs_eps"]
    assert abs(fine["volume_drift"]) < 1e-12


def test_resolve_shows_the_raw_zigzag(fig3_fd):
    # The raw model on a grid that holds the band: a frozen zig-zag two cells wide
    # (measured: wave size 0.0159 lambda_lin = L/126, max|eps| 0.065), bounded.
    r, s = fig3_fd[(256, "resolve")]
    sc = r.scene
    dz = sc.tube.length_m / 256
    assert _finite(r) and s["status"] == "ok"
    assert s["pattern"] == "other"
    assert s["wave_size_m"] < 3 * dz
    assert s["wave_size_m"] < analyse(sc.parameters).stationary_band_m[1]  # inside the band
    assert s["max_abs_eps"] < 0.1
    # the cut-off run of the same grid does not have it
    assert fig3_fd[(256, "cutoff")][1]["wave_size_m"] > 50 * dz


def test_sealed_tube_under_cutoff_converges_on_a_grid_that_holds_the_band():
    # L = 3 lambda_lin, sealed ends: n = 512 has 2/dz = 4.8e4 > k_c; seed 0, 60 periods.
    # Measured: wave size 0.691 / 0.687 lambda_lin, max|eps| 0.06073 / 0.06057 (n = 128 / 512).
    coarse, fine = (
        _run("fig2_closed", 'tube.boundary="sealed"', f"numerics.n={n}").summary()
        for n in (128, 512)
    )
    assert abs(fine["wave_size_m"] - coarse["wave_size_m"]) < 0.02 * coarse["wave_size_m"]
    assert abs(fine["max_abs_eps"] - coarse["max_abs_eps"]) < 0.01 * coarse["max_abs_eps"]
    assert abs(fine["volume_drift"]) < 1e-12


@pytest.mark.parametrize(
    "boundary",
    [
        "sealed",
        "closed",
        "flow",
    ],
)
def test_initial_state_under_cutoff_is_the_requested_field(boundary):
    from simulate.runs.runner import build_solver
    from simulate.scenes.initial import initial_state

    name = "fig5_flow" if boundary == "flow" else "fig2_closed"
    sets = ["numerics.n=1024"] + ([] if boundary == "flow" else [f'tube.boundary="{boundary}"'])
    sc = load_scene(name, sets)
    grid, _ = build_solver(sc)
    y = initial_state(sc.initial, boundary, grid, sc.tube.length_m)
    xi = grid.nodes(np.array([sc.tube.length_m]))[0] / sc.tube.length_m
    wanted = radius_perturbation(sc.initial, boundary, xi)  # 32 modes, far below the cut-off
    np.testing.assert_allclose(np.sqrt(y[0, 0]) - 1, wanted, atol=1e-3)


# ----------------------------------------------------------------------
# Just above onset: alpha = 1.01
# ----------------------------------------------------------------------
def _onset_eps_sigma(alpha: float = 1.01) -> float:
    p = Parameters()
    b = math.sqrt(16 * p.mu * p.D / p.a**2) + math.sqrt(2 * p.d_c * p.eta / p.a)
    return p.sigma0 / (p.E + (alpha * b) ** 2)


ONSET = f"parameters.eps_sigma={_onset_eps_sigma():.17g}"


def test_onset_parameters_have_alpha_1_01():
    spec = analyse(Parameters(eps_sigma=_onset_eps_sigma()))
    assert abs(spec.alpha - 1.01) < 1e-12 and spec.oscillatory
    assert 0 < spec.growth_rate_per_s < 2e-4  # 1.07e-4 /s: 40 times slower than the paper's


def _prony(x: np.ndarray, dt: float) -> np.ndarray:
    """The two exponents of ``x`` (a sampled sum of two exponentials)."""
    rows = np.stack([x[1:-1], x[:-2]], axis=1)
    c = np.linalg.lstsq(rows, x[2:], rcond=None)[0]
    return np.log(np.roots([1, -c[0], -c[1]]).astype(complex)) / dt


def test_onset_mode_grows_at_the_linear_rate():
    # One mode at lambda_lin of the onset parameters, spectral (the rate is 1.7e-3 of |s|,
    # so the scheme's error on s must be far smaller), 10 periods.
    r = _run(
        "mode",
        ONSET,
        "initial.amplitude=1e-4",
        "run.periods=10",
        "numerics.n=32",
        "numerics.rtol=1e-10",
        "numerics.atol=1e-14",
    )
    assert _finite(r)
    amp = np.fft.rfft(r.eps, axis=-1)[:, 1]
    s_sim = _prony(amp, r.t[1] - r.t[0])
    s_sim = s_sim[np.argmax(s_sim.imag)]
    k = 2 * np.pi / r.scene.tube.length_m
    s_th = eigenvalues(r.scene.parameters, np.array([k]))[:, 0]
    s_th = s_th[np.argmax(s_th.imag)]
    assert s_th.real > 0
    assert abs(s_sim.real - s_th.real) < 0.02 * s_th.real, (s_sim, s_th)
    assert abs(s_sim.imag - s_th.imag) < 1e-3 * s_th.imag


def test_onset_noise_stays_small_and_grows_no_faster_than_linear():
    r = _run("fig3", ONSET, FD, "run.periods=40")
    assert _finite(r) and r.status == "ok"
    spec = analyse(r.scene.parameters)
    rms = np.sqrt(np.mean(r.eps**2, axis=1))
    i, j = len(rms) // 2, len(rms) - 1
    bound = math.exp(spec.growth_rate_per_s * (r.t[j] - r.t[i]))
    assert rms[j] / rms[i] < 1.05 * bound, (rms[i], rms[j], bound)
    assert np.abs(r.eps).max() < 0.05


# ----------------------------------------------------------------------
# Strong nonlinearity
# ----------------------------------------------------------------------
def test_large_kappa_is_bounded_and_saturates_as_kappa_to_the_minus_half(fig3_fd):
    r = _run("fig3", FD, "parameters.kappa=1e4", "run.periods=30")
    s = r.summary()
    assert _finite(r) and s["status"] == "ok"
    assert abs(s["volume_drift"]) < 1e-12
    ref = fig3_fd[(128, "cutoff")][1]["max_abs_eps"]  # kappa = 1e3
    ratio = s["max_abs_eps"] / ref  # measured 0.019 / 0.0616 = 0.31
    assert abs(ratio - 10**-0.5) < 0.06, ratio


def test_flow_tube_with_ten_times_the_oscillating_flux_keeps_its_volume_balance():
    sc = load_scene("fig5_flow", ["flow.J_osc=2e-12", "run.periods=30", "run.save_every_s=2.0"])
    r = run(sc)
    assert _finite(r) and r.status == "ok"
    assert np.abs(r.eps).max() < 0.5  # measured 0.10
    np.testing.assert_allclose(
        r.Q[:, 0], sc.flow.J_osc * np.cos(sc.flow.omega_rad_per_s * r.t), rtol=1e-12, atol=1e-26
    )
    # Volume of the finite-volume cells (half cells at the ends) against the fluxes through
    # z = 0 (imposed) and through the last face before the held end.
    n = r.eps.shape[1] - 1
    w = np.ones(n + 1)
    w[[0, -1]] = 0.5
    V = math.pi * sc.parameters.a**2 * (sc.tube.length_m / n) * ((1 + r.eps) ** 2 * w).sum(axis=1)
    rate = r.Q[:, 0] - r.Q[:, -1]
    inflow = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(r.t))])
    exchanged = np.trapezoid(np.abs(r.Q[:, 0]), r.t)
    assert np.abs(V - V[0] - inflow).max() < 1e-4 * exchanged  # measured 1.5e-5


# ----------------------------------------------------------------------
# A long tube
# ----------------------------------------------------------------------
def test_long_sealed_tube_is_bounded_and_conserves_volume():
    # 10 lambda_lin with the Fig 3 spacing (n = 640), 20 periods.
    r = _run(
        "fig2_closed",
        'tube.boundary="sealed"',
        "tube.length=10.0",
        "numerics.n=640",
        "run.periods=20",
    )
    s = r.summary()
    assert _finite(r) and s["status"] == "ok"
    assert s["max_abs_eps"] < 0.1  # measured 0.065: saturated, like the short tubes
    w = np.ones(r.eps.shape[1])
    w[[0, -1]] = 0.5
    V = ((1 + r.eps) ** 2 * w).sum(axis=1)
    assert np.abs(V / V[0] - 1).max() < 1e-12
    assert np.all(r.Q[:, [0, -1]] == 0.0)


# ----------------------------------------------------------------------
# The radius approaching zero
# ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def collapse(tmp_path_factory):
    """kappa = 0 and no cubic term: nothing bounds the deformation (fig3, FD)."""
    cwd = tmp_path_factory.mktemp("collapse")
    out = cwd / "k0.npz"
    p = simulate(
        "run",
        "fig3",
        "--quiet",
        "--json",
        "--set",
        FD,
        "--set",
        "parameters.kappa=0",
        "--set",
        "effects.nonlinear_elasticity=false",
        "-o",
        str(out),
        cwd=cwd,
    )
    return p, out


def test_radius_to_zero_stops_with_status_1_and_writes_finite_fields(collapse):
    p, out = collapse
    assert p.returncode == 1, p.stderr
    assert "Traceback" not in p.stderr and "run failed" in p.stderr
    data = np.load(out)
    meta = json.loads(str(data["meta"]))
    assert meta["status"] == "failed" and meta["message"]
    for name in ("eps", "c", "Q", "t"):
        assert np.all(np.isfinite(data[name])), name
    # what was computed: up to the failure (measured t = 989.8 s of 5930 s) with the
    # radius already down to a/a* = 0.05
    assert 0 < data["t"][-1] < load_scene("fig3").run.t_end_s
    assert data["eps"].min() < -0.5
    summary = json.loads(p.stdout)
    assert summary["status"] == "failed"


def test_radius_to_zero_message_names_the_cause(collapse):
    p, _ = collapse
    message = json.loads(p.stdout)["message"]
    assert "radius" in message and "z =" in message and "t =" in message, message


def test_huge_initial_noise_fails_cleanly(tmp_path):
    out = tmp_path / "big.npz"
    p = simulate(
        "run",
        "fig3",
        "--quiet",
        "--json",
        "--set",
        FD,
        "--set",
        "initial.noise=0.4",
        "--set",
        "run.periods=2",
        "-o",
        str(out),
        cwd=tmp_path,
    )
    assert "Traceback" not in p.stderr, p.stderr[-2000:]
    assert p.returncode in (1, 2)
    if out.exists():
        assert np.all(np.isfinite(np.load(out)["eps"]))
    assert "radius" in p.stderr


def test_initial_radius_through_zero_is_refused_not_folded(tmp_path):
    sets = [FD, "initial.noise=0.5", 'numerics.regularisation="resolve"', "run.periods=0.2"]
    sc = load_scene("fig3", sets)
    xi = np.arange(sc.numerics.n) / sc.numerics.n
    assert radius_perturbation(sc.initial, "periodic", xi).min() < -1  # the draw goes through zero
    out = tmp_path / "fold.npz"
    args = [a for s in sets for a in ("--set", s)]
    p = simulate("run", "fig3", "--quiet", *args, "-o", str(out), cwd=tmp_path)
    assert p.returncode in (1, 2) and "radius" in p.stderr and "Traceback" not in p.stderr


def test_large_single_mode_amplitude_is_bounded_or_stops_cleanly(tmp_path):
    # One mode of amplitude 0.9 (a/a* down to 0.1 at t = 0), default kappa.
    out = tmp_path / "big_mode.npz"
    p = simulate(
        "run",
        "fig3",
        "--quiet",
        "--json",
        "--set",
        FD,
        "--set",
        "initial.mode=2",
        "--set",
        "initial.amplitude=0.9",
        "--set",
        "run.periods=10",
        "-o",
        str(out),
        cwd=tmp_path,
    )
    assert "Traceback" not in p.stderr
    assert p.returncode in (0, 1), p.stderr
    data = np.load(out)
    assert np.all(np.isfinite(data["eps"])) and np.all(np.isfinite(data["Q"]))
    assert data["eps"].min() > -1
    if p.returncode == 0:
        assert np.abs(data["eps"][-10:]).max() < 0.5
    else:
        assert "run failed" in p.stderr
