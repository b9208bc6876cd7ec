"""The compiled tendency and its autodiff Jacobians against the hand-derived ones.

Both live in :mod:`simulate.travelling.jacobian` until the hand-derived chain
rule is deleted: on a smooth state of 48 points, for the paper's laws, both
couplings and several effect sets, the compiled tendency, its Jacobian, its
length derivative and the Bloch blocks equal the dense numpy ones.
"""

from __future__ import annotations

import numpy as np
import pytest

from simulate.runs.solver import build_solver, solver_for
from simulate.scenes.reading import load_scene
from simulate.travelling import jacobian as jac
from simulate.travelling.bloch import bloch_space
from stability.model import EFFECTS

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


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    # the paper's grid and length for every model (the scene's lambda_lin and
    # cut-off would move with the effects)
    grid = build_solver(SCENE, 48, method="spectral")[0]
    coupling, effects = CASES[request.param]
    solver = solver_for(grid, SCENE.parameters, effects, coupling)
    disc = jac.discretise(solver.problem, LAM)
    return disc, smooth_state(disc)


def rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_compiled_tendency_equals_the_dense_one(case):
    """Round-off only: the two differ in how the operators are applied (FFTs
    against dense matrices), ~1e-14 of max |F| on 48 points."""
    disc, Y = case
    assert rel(jac.autodiff_tendency(disc, Y), jac.tendency(disc, Y)) < 1e-12


def test_autodiff_jacobian_equals_the_hand_derived_one(case):
    """The forward-mode Jacobian of the compiled tendency is the hand-derived
    chain rule to round-off (~1e-14 of the largest entry).  The length
    derivative is compared with today's complex step in L: the two differ by
    ~6e-13, and each is 3e-13 from a 45-digit reference (mpmath, central
    difference in L, 64 points), hence 1e-11."""
    disc, Y = case
    J, dL = jac.autodiff_jacobian(disc, Y)
    assert rel(J, jac.jacobian(disc, Y)) < 1e-12
    assert rel(dL, jac.length_derivative(disc, Y)) < 1e-11


def test_coefficient_jacobian_is_the_restricted_grid_jacobian(case):
    """On the kept basis, ``linearise`` is ``B^T J B`` of the hand-derived grid Jacobian."""
    disc, Y = case
    n, B = disc.n, disc.basis
    Jo = jac.jacobian(disc, Y)
    top = np.block([[B.T @ Jo[i : i + n, j : j + n] @ B for j in (0, n)] for i in (0, n)])
    M, dL = jac.linearise(disc, Y)
    assert rel(M, top) < 1e-12
    assert rel(dL, (jac.length_derivative(disc, Y) @ B).ravel()) < 1e-11


@pytest.mark.parametrize("k,j", [(2, 1), (3, 1), (3, 2), (5, 2)])
def test_autodiff_bloch_block_equals_the_hand_derived_one(case, k, j):
    """The Bloch block (the derivative with Bloch-shifted operators in the
    tangent) is today's Bloch chain rule, ``B^H J_theta B``, to round-off."""
    disc, Y = case
    n = disc.n
    sp = bloch_space(disc, k, j)
    Jo = jac.jacobian(disc, Y, sp.operators)
    B, BH = sp.basis, sp.basis.conj().T
    old = np.block([[BH @ Jo[a : a + n, b : b + n] @ B for b in (0, n)] for a in (0, n)])
    M, dL = jac.linearise(disc, Y, B, jac.cell_space(disc.grid, disc.L, k, j))
    assert dL is None
    assert rel(M, old) < 1e-12
