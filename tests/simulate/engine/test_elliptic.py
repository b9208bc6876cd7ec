"""The elliptic solves of the right-hand side against dense linear algebra.

The spectral grid's stress solve is a preconditioned Chebyshev iteration whose
iteration count is fixed in advance from eigenvalue bounds
(:func:`simulate.engine.elliptic.chebyshev`).  Those bounds must be true bounds, or the
iteration amplifies what lies outside them; so the tests check the bounds
against the generalised eigenvalues of the dense operators, and the promised
energy-norm accuracy against a dense solve, over random tubes.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import eigh, solve

from simulate.engine.elliptic import chebyshev_iterations, solve_cyclic_spd, solve_tridiagonal
from simulate.engine.grids import SpectralGrid
from simulate.engine.jaxconfig import jax, jnp

L = 0.0142  # m, the Fig 3 tube


@jax.jit
def _batch_solve(grid, c, m, f, L):
    return jax.vmap(lambda ci, mi, fi: grid.solve_stress(ci, mi, fi, L))(c, m, f)


def solve_stress(grid, c, m, f, L=L):
    """The grid's stress solve for a batch ``(M, n)``: ``(s, iterations per member)``."""
    s, its = _batch_solve(grid, jnp.asarray(c), jnp.asarray(m), jnp.asarray(f), float(L))
    return np.asarray(s), np.asarray(its)


def _coefficients(seed: int, n: int, members: int, deformation: float):
    """``c`` and ``m`` of tubes with a smooth random deformation of that size."""
    rng = np.random.default_rng(seed)
    z = np.arange(n) / n
    eps = np.zeros((members, n))
    for k in range(1, 6):
        a, b = rng.normal(size=(2, members, 1))
        eps += a * np.cos(2 * np.pi * k * z) + b * np.sin(2 * np.pi * k * z)
    eps *= deformation / np.abs(eps).max(axis=-1, keepdims=True)
    c = 2 * (1 + eps) / 1e3  # 2 (1 + eps) / eta
    m = 1e-4**2 / (8 * 1e-3) * (1 + eps) ** 4  # a^2 (1 + eps)^4 / 8 mu
    return c, m, rng


def _dense(grid: SpectralGrid, c: np.ndarray, m: np.ndarray, Ls: np.ndarray):
    """The collocation operator c s - d/dz(m ds/dz) and the preconditioner
    (mean coefficients) of one member as dense matrices, column by column."""
    n = grid.n
    eye = np.eye(n)

    def op(cc, mm):
        Lf = float(np.asarray(Ls).ravel()[0])
        return cc * eye - np.asarray(grid.grad(mm * np.asarray(grid.grad(eye, Lf)), Lf))

    # row i of op(eye) is the operator applied to the unit vector e_i: column i
    return op(c[None, :], m[None, :]).T, op(c.mean(), m.mean()).T


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.sampled_from([16, 32, 64]),
    deformation=st.floats(0.0, 0.4),
    length=st.floats(0.05, 20.0),
)
def test_the_bounds_hold_the_generalised_eigenvalues(seed, n, deformation, length):
    """Every eigenvalue of M^-1 A lies in [min, max] of c/mean(c) and m/mean(m),
    the Nyquist mode included (without a derivative in both)."""
    grid = SpectralGrid(n)
    Ls = np.array([[length * L]])
    c, m, _ = _coefficients(seed, n, 1, deformation)
    A, M = _dense(grid, c[0], m[0], Ls)
    lam = eigh(A, M, eigvals_only=True)
    ratios = np.concatenate([c[0] / c[0].mean(), m[0] / m[0].mean()])
    slack = 1e-14 * np.linalg.cond(M)  # round-off of the dense eigensolver
    assert lam.min() >= ratios.min() * (1 - slack)
    assert lam.max() <= ratios.max() * (1 + slack)


@pytest.mark.full(reason="a ladder of grids and tolerances")
@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.sampled_from([16, 32, 64]),
    deformation=st.floats(0.01, 0.4),
    rtol=st.sampled_from([1e-3, 1e-6, 1e-10]),
    members=st.integers(1, 4),
)
def test_the_solve_meets_its_energy_norm_tolerance(seed, n, deformation, rtol, members):
    """|s - s_exact|_A <= rtol |s_exact|_A for every member of a batch, from the
    start the solve uses (the preconditioner's solution).  The bound is nearly tight
    (0.96 rtol was the worst of 4000 draws), and the dense reference, refined
    once, is good to about 1e-13: hence the 10 % allowance."""
    grid = SpectralGrid(n, rtol=rtol)
    Ls = np.full((members, 1), L)
    c, m, rng = _coefficients(seed, n, members, deformation)
    f = c * (1 + rng.normal(0, 0.1, (members, n)))
    s, _ = solve_stress(grid, c, m, f)
    for j in range(members):
        A, _ = _dense(grid, c[j], m[j], Ls[j : j + 1])
        exact = _dense_solve(A, f[j])
        e = s[j] - exact
        assert np.sqrt(e @ A @ e) <= 1.1 * rtol * np.sqrt(exact @ A @ exact)


def _dense_solve(A, f):
    """Cholesky and one step of iterative refinement."""
    x = solve(A, f, assume_a="pos")
    return x + solve(A, f - A @ x, assume_a="pos")


def test_uniform_coefficients_take_no_iteration_and_are_exact():
    # the start (the preconditioner's solution) is then the answer
    grid = SpectralGrid(32, rtol=1e-12)
    c, m = np.full((1, 32), 2e-3), np.full((1, 32), 1.25e-6)
    f = np.cos(2 * np.pi * np.arange(32) / 32)[None] + 3.0
    s, its = solve_stress(grid, c, m, f)
    assert its.tolist() == [0]
    k = 2 * np.pi / L
    np.testing.assert_allclose(
        s[0], 3.0 / 2e-3 + (f[0] - 3.0) / (2e-3 + 1.25e-6 * k * k), rtol=1e-12
    )


def test_the_iteration_count_follows_the_bound():
    assert chebyshev_iterations(1.6, 1e-3, 1e-3) > 0  # the bound carries sqrt(kappa)
    assert chebyshev_iterations(1.6, 1e-12, 1e-6) == 0
    # halving the tolerance's exponent roughly halves the count
    k6, k12 = chebyshev_iterations(1.6, 1.0, 1e-6), chebyshev_iterations(1.6, 1.0, 1e-12)
    assert 1.8 < k12 / k6 < 2.1
    assert chebyshev_iterations(1.0, 1.0, 1e-12) == 1


@pytest.mark.parametrize("members", [1, 3])
def test_tridiagonal_solves_against_dense(members):
    rng = np.random.default_rng(1)
    n = 12
    lo, up = rng.normal(size=(2, members, n))
    diag = 4 + rng.random((members, n))
    rhs = rng.normal(size=(members, n))
    x = np.asarray(jax.vmap(solve_tridiagonal)(lo, diag, up, rhs))
    for j in range(members):
        T = np.diag(diag[j]) + np.diag(lo[j, 1:], -1) + np.diag(up[j, :-1], 1)
        np.testing.assert_allclose(T @ x[j], rhs[j], atol=1e-12)

    # symmetric positive definite cyclic: off[:, i] couples i and i+1 (mod n)
    off = -rng.random((members, n))
    spd = 2.5 + rng.random((members, n))
    x = np.asarray(jax.vmap(solve_cyclic_spd)(spd, off, rhs))
    for j in range(members):
        T = np.diag(spd[j])
        for i in range(n):
            T[i, (i + 1) % n] = T[(i + 1) % n, i] = off[j, i]
        np.testing.assert_allclose(T @ x[j], rhs[j], atol=1e-12)


def test_the_solve_tolerance_is_small_against_the_integration_error(monkeypatch):
    """The run's stress-solve tolerance (1e-3 of the step tolerance, relative to
    the deviation from the uniform stress) moves eps(10 T) by a small fraction of
    the time integration's own error.  Measured (n = 64, rtol 1e-5): 0.03 %; a
    solve as loose as the step tolerance moves it by 4 %, and fails the 2 % bound."""
    import simulate.runs.runner as R
    import simulate.runs.solver as S
    from simulate.scenes.reading import load_scene

    def eps_end(rtol):
        scene = load_scene(
            "fig3",
            ["run.periods=10", "numerics.n=64", "initial.noise_modes=16", f"numerics.rtol={rtol}"],
        )
        return R.run(scene).eps[-1]

    loose, reference = eps_end(1e-5), eps_end(1e-10)
    default = S.SOLVERS["spectral"]

    def exact_solves(scene, n, k_cut):
        return dataclasses.replace(default(scene, n, k_cut), rtol=1e-15)

    monkeypatch.setitem(S.SOLVERS, "spectral", exact_solves)
    tight_solve = eps_end(1e-5)
    integration = np.linalg.norm(loose - reference)
    assert np.linalg.norm(loose - tight_solve) < 0.02 * integration


def test_a_member_far_outside_a_tube_gets_nan_and_does_not_hold_up_the_batch():
    """Coefficients varying by 1e8 (a radius of 1 % of its neighbours') would need
    thousands of iterations: that member gets NaN (a failed stage for the
    stepper), the other is solved to its tolerance with the usual count."""
    n = 32
    grid = SpectralGrid(n, rtol=1e-10)
    c, m, rng = _coefficients(3, n, 2, 0.1)
    m[1, 5] *= 1e-8
    f = c * (1 + rng.normal(0, 0.1, (2, n)))
    s, its = solve_stress(grid, c, m, f)
    assert np.isnan(s[1]).all() and np.isfinite(s[0]).all()
    assert its[1] == 0 and its[0] < 60
    A, _ = _dense(grid, c[0], m[0], L)
    exact = _dense_solve(A, f[0])
    e = s[0] - exact
    assert np.sqrt(e @ A @ e) <= 1.1e-10 * np.sqrt(exact @ A @ exact)


@pytest.mark.parametrize("bad", ["zero mobility", "negative mobility", "nan right-hand side"])
def test_a_non_physical_member_gets_nan_not_a_wrong_answer(bad):
    n = 16
    grid = SpectralGrid(n, rtol=1e-10)
    c, m, rng = _coefficients(4, n, 2, 0.1)
    f = c * (1 + rng.normal(0, 0.1, (2, n)))
    if bad == "zero mobility":
        m[1, 3] = 0.0
    elif bad == "negative mobility":
        m[1, 3] = -m[1, 3]
    else:
        f[1, 3] = np.nan
    s, _ = solve_stress(grid, c, m, f)
    assert np.isnan(s[1]).all() and np.isfinite(s[0]).all()


@pytest.mark.full(reason="a batch of its own shape")
def test_a_failed_member_does_not_change_another_in_its_batch():
    """Under vmap the members share every loop: a member whose state is far outside
    a tube (NaN tendencies) leaves its neighbour's tendencies bitwise as alone."""
    from simulate.runs.solver import solver_for
    from stability.parameters import Parameters

    n = 32
    solver = solver_for(SpectralGrid(n, rtol=1e-10), Parameters())
    z = np.arange(n) / n
    healthy = 1 + 0.05 * np.sin(2 * np.pi * z)
    collapsed = healthy.copy()
    collapsed[5] = 0.12  # a radius of 0.12 a*: far outside the solve's bounds
    y = np.stack([np.stack([a * a, a * a]) for a in (healthy, collapsed)])
    Ls = np.full((2, 1), L)
    both = solver(np.zeros(2), y, Ls)
    alone = solver(np.zeros(1), y[:1], Ls[:1])
    assert np.isnan(both[1]).all()
    np.testing.assert_array_equal(both[0], alone[0])
