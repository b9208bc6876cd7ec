"""Simulation against the linear theory of ``stability``, convergence, conservation.

Growth rate and frequency are read from the complex Fourier amplitude of the
simulated mode by Prony's method (two exponentials, least squares), which
separates the pair ``s, conj(s)`` exactly; the tolerance is relative to
``|s|`` (0.5 % spectral, 2 % finite volumes, as the issue asks; measured
errors are ~1e-8 and ~1e-5).
"""

from __future__ import annotations

import numpy as np
import pytest

from simulate.engine.grids import FDGrid, SpectralGrid
from simulate.engine.integrate import METHODS
from simulate.runs.runner import build_solver, run
from simulate.runs.solver import solver_for
from simulate.scenes.reading import load_scene
from stability.laws import Laws
from stability.model import Model
from stability.parameters import Parameters
from stability.spectrum import analyse, eigenvalues
from tests.tiers import fast_first

from .linear import mode_one_propagator, mode_one_residual

P = Parameters()
SPEC = analyse(P)
LAM, T = SPEC.lambda_lin_m, SPEC.period_s


def prony(x: np.ndarray, dt: float) -> np.ndarray:
    rows = np.stack([x[1:-1], x[:-2]], axis=1)
    c = np.linalg.lstsq(rows, x[2:], rcond=None)[0]
    return np.log(np.roots([1, -c[0], -c[1]]).astype(complex)) / dt


def mode_run(grid, L, mode, periods=1.5, rtol=1e-10, model=None, period=None):
    model = model or Model()
    solver = solver_for(grid, P, model.effects, model.coupling, laws=model.laws)
    T = period or globals()["T"]
    z = grid.nodes(np.array([L]))
    eps = 1e-6 * np.cos(2 * np.pi * mode * z / L)
    y0 = np.stack([(1 + eps) ** 2, (1 + eps) ** 2], axis=1)
    ts = np.linspace(0, periods * T, 121)
    res = solver.integrate(y0, ts, L=L, rtol=rtol, atol=1e-30)
    e = np.sqrt(res.y[0, :, 0]) - 1
    return prony(np.fft.rfft(e, axis=-1)[:, mode], ts[1] - ts[0])


# (mode, L / lambda_lin): the most unstable mode, its harmonic, a long wave, and a
# short stable one (lambda = 0.05 lambda_lin, Re s < 0).
CASES = [(1, 1.0), (2, 2.0), (1, 3.0), (1, 0.05)]


@pytest.mark.parametrize("kind,tol", [("spectral", 5e-3), ("fd", 2e-2)])
@pytest.mark.parametrize("mode,Lf", CASES)
def test_mode_grows_and_oscillates_as_the_dispersion_relation(kind, tol, mode, Lf):
    L = Lf * LAM
    grid = SpectralGrid(32, rtol=1e-13) if kind == "spectral" else FDGrid(48, "periodic")

    def by_imag(s):  # the pair differs in Im s; their real parts may tie
        return s[np.argsort(s.imag + 1e-3 * s.real)]

    sim = by_imag(mode_run(grid, L, mode))
    theory = by_imag(eigenvalues(P, np.array([2 * np.pi * mode / L]))[:, 0])
    if Lf == 0.05:
        assert theory.real.max() < 0  # the stable case really is stable
    err = np.abs(sim - theory) / np.abs(theory)
    assert np.all(err < tol), (sim, theory)


# Variants (issue 12): the Hill activation changes det M only, "1.2*c" the trace
# too (σ0 -> 1.2 σ0), a stiffer cubic elastic law changes nothing linear but runs
# the generated terms; each at the variant's own λ_lin and period.
VARIANTS = [
    ({"activation": "c**n / (K**n + c**n) * (1 + K**n)"}, {"n": 2.0, "K": 0.8}),
    ({"activation": "1.2*c"}, {}),
    ({"release": "exp(eps/eps_c)", "elastic": "E*eps + 3*kappa*eps**3"}, {}),
]


@pytest.mark.parametrize(
    "kind,tol", fast_first([("fd", 2e-2), ("spectral", 5e-3)], 1, "a variant's spectral program")
)
@pytest.mark.parametrize(
    "laws,constants",
    fast_first(VARIANTS, 1, "a derivation and programs per variant"),
    ids=["hill", "1.2c", "release+elastic"],
)
def test_a_variants_mode_grows_and_oscillates_at_its_derived_rate(kind, tol, laws, constants):
    model = Model(laws=Laws.from_tables(laws, constants))
    spec = analyse(P, model)
    L = spec.lambda_lin_m
    grid = SpectralGrid(32, rtol=1e-13) if kind == "spectral" else FDGrid(48, "periodic")
    sim = mode_run(grid, L, 1, model=model, period=spec.period_s)
    theory = eigenvalues(P, np.array([2 * np.pi / L]), model)[:, 0]
    sim, theory = sim[np.argsort(sim.imag)], theory[np.argsort(theory.imag)]
    assert np.all(np.abs(sim - theory) / np.abs(theory) < tol), (sim, theory)
    # and the variant is not the paper's model where its laws change det M
    if "activation" in laws:
        paper = eigenvalues(P, np.array([2 * np.pi / L]))[:, 0]
        assert np.abs(paper - theory).max() > 10 * tol * np.abs(theory).max()


@pytest.mark.full(reason="convergence orders of every stepper: many grids and steps")
def test_stepper_orders():
    # Fixed steps on a single growing mode: fitted slopes of error against dt.
    L = LAM
    grid = SpectralGrid(16, rtol=1e-14)
    solver = solver_for(grid, P)
    z = grid.nodes(np.array([L]))
    eps = 1e-2 * np.cos(2 * np.pi * z / L)
    y0 = np.stack([(1 + eps) ** 2, (1 + eps) ** 2], axis=1)
    ts = np.array([0.0, 2 * T])
    ref = solver.integrate(y0, ts, L=L, rtol=1e-12, atol=1e-16).y[0, -1]
    for name, method in METHODS.items():
        errs = []
        dts = [2 * T / 64, 2 * T / 96, 2 * T / 128]
        for dt in dts:
            y = solver.integrate(y0, ts, L=L, method=name, dt=dt).y[0, -1]
            errs.append(np.abs(y - ref).max())
        slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
        # measured: 4.6 (dopri5, still rising towards 5), 5.0 (tsit5) and 2.9 (bs32)
        assert abs(slope - method.q) < 0.6, (name, slope, errs)


@pytest.mark.full(reason="a ladder of grids, one program each")
def test_spectral_converges_exponentially_and_fd_at_second_order():
    # A nonlinear (eps ~ 5 %) smooth state, 0.3 periods: error against n = 128.
    L = LAM

    def final(grid):
        solver = solver_for(grid, P)
        z = grid.nodes(np.array([L]))
        x = 2 * np.pi * z / L
        eps = 0.05 * np.cos(x) + 0.02 * np.sin(2 * x)
        y0 = np.stack([(1 + eps) ** 2, (1 + eps) ** 2], axis=1)
        y = solver.integrate(y0, np.array([0, 0.3 * T]), L=L, rtol=1e-11, atol=1e-14).y[0, -1]
        return np.fft.rfft(y[0])[:8] / grid.size

    ref = final(SpectralGrid(128, rtol=1e-14))
    spec = [np.abs(final(SpectralGrid(n, rtol=1e-14)) - ref).max() for n in (16, 32)]
    # exponential: doubling n cuts the error 1000-fold, an order above 10, much
    # faster than any low power (one program per n: no third grid)
    assert spec[1] < 1e-3 * spec[0], spec
    fd = [np.abs(final(FDGrid(n, "periodic")) - ref).max() for n in (32, 64, 128)]
    slopes = -np.diff(np.log(fd)) / np.log(2)
    assert np.all((slopes > 1.8) & (slopes < 2.3)), (fd, slopes)


@pytest.mark.full(reason="ten periods on the default grids, autodiff Jacobian")
@pytest.mark.parametrize("method", ["spectral", "fd"])
@pytest.mark.parametrize("amplitude", [1e-6, 1e-9])
def test_a_small_mode_at_default_settings_is_the_exact_linear_solution(method, amplitude):
    """The error control scales with the perturbation: at the scenes' default
    tolerances a mode of amplitude 1e-6 or 1e-9 comes out as the linear solution
    ``exp(J t) X0`` of the discretised system (J, the right-hand side's Jacobian
    at the uniform state, by autodiff) to 1e-3 after 10 periods (measured
    2026-12-20 at rtol 1e-5: 2.4e-5 for 1e-9, 1.4e-4 for 1e-6, which is the
    mode's nonlinearity: the same at 3e-5; at 1e-4, 2.6-2.7e-4 for both).  The
    numpy engine, whose control was relative to A = (a/a*)^2 ~ 1, had 64 % (1e-6)
    and 2000x (1e-9) errors here."""
    sc = load_scene(
        "mode",
        [f'numerics.method="{method}"', f"initial.amplitude={amplitude}", "run.periods=10"]
        + ["numerics.rtol=1e-5", "numerics.atol=1e-16"],  # the defaults, over the file's
    )
    r = run(sc)
    grid, solver = build_solver(sc)
    L = sc.tube.length_m
    J = solver.jacobian(np.ones((2, grid.size)), L)
    A0 = (1 + r.eps[0]) ** 2
    X0 = np.concatenate([A0 - 1, r.c[0] * A0 - 1])
    # exp(J t) on mode 1, an invariant subspace of the periodic grid's operators
    x = 2 * np.pi * grid.nodes(np.array([L]))[0] / L
    assert mode_one_residual(J, x) < 1e-9
    X = mode_one_propagator(J, x, r.t[-1]) @ X0
    u = X[: grid.size]
    eps_linear = u / (1 + np.sqrt(1 + u))
    err = np.linalg.norm(r.eps[-1] - eps_linear) / np.linalg.norm(eps_linear)
    assert err < 1e-3, err


@pytest.mark.parametrize("method", fast_first(["fd", "spectral"], 1, "the fig3 scene's programs"))
def test_volume_is_conserved_to_round_off_in_periodic_tubes(method):
    sc = load_scene("fig3", [f"numerics.method={method!r}".replace("'", '"'), "run.periods=5"])
    summary = run(sc).summary()
    assert abs(summary["volume_drift"]) < 1e-13


CLOSED_FINDING = (
    "with the Methods' closed ends (radius and concentration held, flux free) seeds 0-2 "
    "give wave sizes 0.90, 1.51, 1.51 lambda_lin after 60 periods (median 1.51), not within "
    "25 %; with sealed ends (no flux) 0.69, 1.01, 1.10 (median 1.01).  These three seeds "
    "are not representative at 60 periods: over 20 seeds x 8 lengths >= 1.5 lambda_lin "
    "(figures/fig2_wave_size.py --periods 60) 61 % of closed and 69 % of sealed runs are "
    "within 25 % of lambda_lin (Fisher p = 0.13), and both reach 2.4 lambda_lin.  The "
    "difference is settled at 200 periods (figures/fig2_wave_size.json): sealed 99 % "
    "[97, 100], closed 71 % [64, 78] (Fisher p = 2e-14), closed waves longer (median 1.14 "
    "against 0.98, at most 1.69): sealed ends converge to the paper's bound, closed ends "
    "more slowly and less often (seeds 0-2 at L = 3.05 reach 0.88, 1.02, 1.02 by then)"
)


@pytest.mark.full(reason="three 60-period nonlinear runs")
@pytest.mark.parametrize(
    "boundary",
    ["sealed", pytest.param("closed", marks=pytest.mark.xfail(strict=True, reason=CLOSED_FINDING))],
)
def test_bounded_tube_wave_size_near_lambda_lin(boundary):
    # L = 3 lambda_lin, 60 periods, saturated pattern: median over three seeds.  The
    # closed case fails for these seeds (strict xfail: it must go on failing); what
    # 20 seeds at 60 and at 200 periods say about it is in CLOSED_FINDING.
    sizes = []
    for seed in range(3):
        sc = load_scene("fig2_closed", [f"initial.seed={seed}", f'tube.boundary="{boundary}"'])
        sizes.append(run(sc).summary()["wave_size_over_lambda_lin"])
    assert abs(np.median(sizes) - 1) < 0.25, sizes


@pytest.mark.full(reason="the travelling start's own programs")
@pytest.mark.parametrize("direction", [1, -1])
def test_travelling_mode_start_travels_and_grows_at_the_linear_rate(direction):
    sc = load_scene("mode", [f"initial.direction={direction}", "run.periods=2"])
    r = run(sc)
    amp = np.fft.rfft(r.eps, axis=-1)[:, 1]
    # a single eigenmode: |amplitude| grows as exp(Re s t) with no beating ...
    rate = np.polyfit(r.t, np.log(np.abs(amp)), 1)[0]
    assert rate == pytest.approx(SPEC.growth_rate_per_s, rel=5e-3)
    # ... and its phase turns at -direction * omega (cos(kz - omega t) travels to +z)
    turn = np.polyfit(r.t, np.unwrap(np.angle(amp)), 1)[0]
    assert turn == pytest.approx(-direction * SPEC.omega_rad_per_s, rel=5e-3)


# Bounded ends: a small mode of each end's basis (simulate.scenes.initial) grows and
# oscillates at the dispersion relation's s(k) at that end's wavenumber: k = pi m / L
# for sealed ends (no flux, cos) and the Methods' closed ends (held, sin); k = pi (m -
# 1/2) / L for an imposed-flow end with no flow (free at 0, held at L).
ENDS = [
    ("sealed", "fig2_closed", lambda m: np.pi * m, lambda m, xi: np.cos(np.pi * m * xi)),
    ("closed", "fig2_closed", lambda m: np.pi * m, lambda m, xi: np.sin(np.pi * m * xi)),
    (
        "flow",
        "fig5_flow",
        lambda m: np.pi * (m - 0.5),
        lambda m, xi: np.cos(np.pi * (m - 0.5) * xi),
    ),
]


@pytest.mark.parametrize("boundary,scene,k_L,shape", ENDS, ids=[e[0] for e in ENDS])
def test_a_bounded_tubes_mode_grows_and_oscillates_as_the_dispersion_relation(
    boundary, scene, k_L, shape
):
    # measured 2026-12-22: 7.8e-6 (sealed), 7.9e-6 (closed), 5.2e-6 (flow) of |s|, the
    # second-order discretisation's error for this long wave at 48 cells per lambda_lin
    # (the solver's rtol 1e-8 is far below); 1e-4 leaves ten times that
    m, Lf = 1, 2.0
    sc = load_scene(
        scene,
        [f'tube.boundary="{boundary}"', f"tube.length={Lf}", f"initial.mode={m}"]
        + ["initial.amplitude=1e-6", "~initial.noise", "~initial.seed", "run.periods=1.5"]
        + ["numerics.n=96"]
        + ["numerics.rtol=1e-8", f"run.save_every_s={T / 80}"]
        + (["flow.J_net=0", "flow.J_osc=0"] if boundary == "flow" else []),
    )
    r = run(sc)
    L = sc.tube.length_m
    b = shape(m, r.z / L)
    amplitude = r.eps @ b / (b @ b)
    sim = prony(amplitude, r.t[1] - r.t[0])
    theory = eigenvalues(P, np.array([k_L(m) / L]))[:, 0]
    sim, theory = sim[np.argsort(sim.imag)], theory[np.argsort(theory.imag)]
    err = np.abs(sim - theory) / np.abs(theory)
    assert np.all(err < 1e-4), (sim, theory)
