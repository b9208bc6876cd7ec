"""The compiled tendency and its autodiff derivatives, each against an independent computation.

On a smooth state of 48 points, for the paper's laws, both couplings and three
reduced effect sets: the tendency is the engine's right-hand side (another
implementation: ``rfft`` operators, an iterative stress solve, deviation
variables); its Jacobian and length derivative are finite differences of it;
its Bloch blocks are the restriction of the tiled state's Jacobian to the
Bloch functions (periodic derivatives only, on ``k n`` points).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from simulate.runs.solver import build_solver, solver_for
from simulate.scenes.reading import load_scene
from simulate.travelling import jacobian as jac
from simulate.travelling.bloch import bloch_space
from stability.model import EFFECTS

pytestmark = pytest.mark.full(reason="compiles the travelling-wave Jacobians of many shapes")

SCENE = load_scene("fig3", ["tube.length=1.0", 'numerics.method="spectral"'])
LAM = SCENE.lambda_lin_m
CASES = {
    "paper": ("local", EFFECTS),
    "integrated": ("integrated", EFFECTS),
    # the dispersivity a constant (no Taylor term), no advection
    "diffusion only": ("local", set(EFFECTS) - {"advection", "taylor_dispersion"}),
    # no chemical flux at all: the g equation is the reaction alone
    "no transport": ("local", set(EFFECTS) - {"advection", "diffusion", "taylor_dispersion"}),
    # linear elasticity, no softening, no stretch release
    "bare mechanics": (
        "integrated",
        set(EFFECTS) - {"nonlinear_elasticity", "strain_softening", "stretch_release"},
    ),
}


def smooth_state(disc):
    x = 2 * np.pi * np.arange(disc.n) / disc.n
    eps = 0.06 * np.sin(x) + 0.03 * np.cos(2 * x + 1.0)
    g = (1 + eps) ** 2 * (1 + 0.1 * np.cos(x + 0.3))
    return (disc.projector @ np.stack([(1 + eps) ** 2, g]).T).T


def discretisation(name):
    # the paper's grid and length for every model (the scene's lambda_lin and
    # cut-off would move with the effects)
    grid = build_solver(SCENE, 48, method="spectral")[0]
    coupling, effects = CASES[name]
    solver = solver_for(grid, SCENE.parameters, effects, coupling)
    disc = jac.discretise(solver.problem, LAM)
    return solver, disc, smooth_state(disc)


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    return discretisation(request.param)


def rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_tendency_is_the_solvers_right_hand_side(case):
    """With its Chebyshev stress solve at rtol 1e-14 (energy norm) the solver's
    right-hand side agrees to ~2e-14 of max |F| (measured, every case here); 1e-12
    leaves room for the solve's error bound."""
    solver, disc, Y = case
    F_solver = solver.with_grid(rtol=1e-14)(np.zeros(1), Y[None], np.array([[LAM]]))[0]
    assert rel(jac.tendency(disc, Y), F_solver) < 1e-12


def test_jacobian_equals_finite_differences(case):
    """Fourth-order central differences, h = 1e-3 (truncation ~h^4, round-off
    ~1e-16/h): they match the autodiff Jacobian to ~1e-12 of its norm; the
    length derivative (h = 1e-3 L) to ~1e-10 of its largest entry."""
    _, disc, Y = case
    J, dL = jac.jacobian(disc, Y)
    h = 1e-3
    J_fd = np.empty_like(J)
    for j in range(Y.size):
        e = np.zeros(Y.size)
        e[j] = h
        F = [jac.tendency(disc, Y + s * e.reshape(Y.shape)) for s in (2, 1, -1, -2)]
        J_fd[:, j] = (-F[0] + 8 * F[1] - 8 * F[2] + F[3]).ravel() / (12 * h)
    assert np.linalg.norm(J - J_fd) < 1e-10 * np.linalg.norm(J)
    hL = 1e-3 * disc.L
    F = [jac.tendency(disc, Y, disc.L + s * hL) for s in (2, 1, -1, -2)]
    assert rel(dL, (-F[0] + 8 * F[1] - 8 * F[2] + F[3]) / (12 * hL)) < 1e-8


def test_coefficient_jacobian_is_the_restricted_grid_jacobian(case):
    """On the kept basis (the padded directions of the production program),
    ``linearise`` is ``B^T J B`` of the grid Jacobian."""
    _, disc, Y = case
    n, B = disc.n, disc.basis
    J, dL = jac.jacobian(disc, Y)
    top = np.block([[B.T @ J[i : i + n, j : j + n] @ B for j in (0, n)] for i in (0, n)])
    M, dL_c = jac.linearise(disc, Y)
    assert rel(M, top) < 1e-12
    assert rel(dL_c, (dL @ B).ravel()) < 1e-12


# one coupling each; the Bloch operators do not depend on the model, and each
# tiled size is one more compilation per model
@pytest.mark.parametrize("name", ["paper", "bare mechanics"])
@pytest.mark.parametrize("k,j", [(2, 1), (3, 2)])
def test_bloch_block_is_the_restricted_tiled_jacobian(name, k, j):
    r"""The Bloch block (Bloch-shifted operators in the tangent, on one cell) is
    :math:`E^H J_{tiled} E`, with :math:`E` the Bloch modes on the ``k n``
    points of the tiled state: ``J_tiled`` commutes with the shift by one
    cell, so the Bloch class is invariant.  Round-off, ~1e-14 of the largest entry."""
    _, disc, Y = discretisation(name)
    sp = bloch_space(disc, k, j)
    M, dL = jac.linearise(disc, Y, sp.operators)
    assert dL is None
    N = k * disc.n
    tiled = jac.discretise(
        dataclasses.replace(disc.problem, grid=dataclasses.replace(disc.grid, n=N)), k * disc.L
    )
    Jt, _ = jac.jacobian(tiled, np.tile(Y, (1, k)))
    E = np.exp(2j * np.pi * np.outer(np.arange(N), sp.modes) / N) / np.sqrt(N)
    EH = E.conj().T
    restricted = np.block([[EH @ Jt[a : a + N, b : b + N] @ E for b in (0, N)] for a in (0, N)])
    assert rel(M, restricted) < 1e-12
