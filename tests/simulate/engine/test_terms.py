"""The solvers' right-hand side against the sympy statement of the model.

The sympy model (``stability.model``) gives two residuals in jet form.  The
solver's tendencies on smooth periodic fields, with every derivative taken
spectrally, must make both vanish: to round-off for the spectral grid (fields
with a few modes on 128 points, so the 2/3 truncation removes only
exponentially small tails) and at second order for finite volumes.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from simulate.engine.grids import FDGrid, SpectralGrid
from simulate.engine.jaxconfig import jax
from simulate.engine.terms import assemble
from simulate.engine.vector_field import tendencies
from simulate.runs.solver import solver_for
from stability.laws import Laws
from stability.model import EFFECTS, Model
from stability.parameters import Parameters
from tests.tiers import fast_first

PARAMS = Parameters()
L = 7e-3


def fields(y):
    return np.sqrt(y[..., 0, :]) - 1.0, y[..., 1, :]


def smooth_state(grid, L=L):
    z = grid.nodes(np.array([L]))[0]
    x = 2 * np.pi * z / L
    eps = 0.06 * np.sin(x) + 0.03 * np.cos(2 * x + 1.0) + 0.01 * np.sin(3 * x + 0.4)
    g = (1 + eps) ** 2 * (1 + 0.1 * np.cos(x + 0.3) - 0.05 * np.sin(2 * x))
    return np.stack([(1 + eps) ** 2, g])[None]


def spectral_jets(f, L, order, keep=16):
    # Only the modes that carry the fields (their tendencies decay below 1e-8
    # by mode 10): the elliptic solve leaves a ~1e-11 floor in the high modes,
    # which five derivatives would amplify far above round-off.
    n = f.shape[-1]
    ik = 2j * np.pi * np.fft.rfftfreq(n, d=1.0 / n) / L
    ik[-1] = 0
    spec = np.fft.rfft(f)
    spec[keep + 1 :] = 0
    return [np.fft.irfft(spec * ik**j, n=n) for j in range(order + 1)]


def residuals(model, grid, y, dy):
    eps, g = fields(y)
    eps, g = eps[0], g[0]
    w = dy[0, 0] / (2 * (1 + eps))
    jets = {}
    for j, f in enumerate(spectral_jets(eps, L, 5)):
        jets[f"e{j}"] = f
    for j, f in enumerate(spectral_jets(g, L, 3)):
        jets[f"g{j}"] = f
    for j, f in enumerate(spectral_jets(w, L, 2)):
        jets[f"w{j}"] = f
    jets["gt"] = dy[0, 1]
    vol, chem = model.lambdify_residuals()(PARAMS, jets)
    return np.max(np.abs(vol)) / np.max(np.abs(2 * (1 + eps) * w)), np.max(np.abs(chem)) / np.max(
        np.abs(dy[0, 1])
    )


EFFECT_SETS = [frozenset(EFFECTS)] + [frozenset(EFFECTS) - {e} for e in EFFECTS]
EFFECT_SETS += [frozenset({"advection"}), frozenset({"diffusion", "taylor_dispersion"})]


@pytest.mark.parametrize("coupling", ["local", "integrated"])
@pytest.mark.parametrize(
    "effects",
    fast_first(EFFECT_SETS, 1, "a program per effect set"),
    ids=lambda e: "+".join(sorted(e)) or "none",
)
def test_spectral_rhs_satisfies_sympy_model(coupling, effects):
    grid = SpectralGrid(64, rtol=1e-14)
    rhs = solver_for(grid, PARAMS, effects, coupling)
    y = smooth_state(grid)
    dy = rhs(np.zeros(1), y, np.array([[L]]))
    rv, rc = residuals(Model(coupling=coupling, effects=effects), grid, y, dy)
    # Measured floor: 4e-7 (n = 64) and 3e-7 (n = 128), set by the tails of the
    # elliptic solution beyond the modes kept for the jets, not by the algebra:
    # the smallest term (Taylor dispersion) is ~1e-3 of the chemical tendency,
    # so any wrong or missing term shows far above this bound.
    assert rv < 2e-6 and rc < 2e-6


VARIANT_LAWS = [
    ("local", {"activation": "c**n / (K**n + c**n) * (1 + K**n)"}, {"n": 2.0, "K": 0.8}),
    ("integrated", {"activation": "tanh(g)/tanh(1)"}, {}),
    ("local", {"softening": "exp(-eps/eps_sigma)", "release": "sqrt(1 + 2*eps/eps_c)"}, {}),
    ("local", {"elastic": "E*eps + kappa*eps**3 + 50*eps**2"}, {}),
]


@pytest.mark.parametrize(
    "coupling,laws,constants",
    fast_first(VARIANT_LAWS, 1, "a program per variant"),
    ids=lambda v: str(v)[:30],
)
def test_spectral_rhs_of_a_variant_satisfies_its_sympy_model(coupling, laws, constants):
    # The generated terms of a variant against the same variant's residuals,
    # derived by sympy from its laws by another route (the paper's variables).
    model = Model(coupling=coupling, laws=Laws.from_tables(laws, constants, coupling))
    grid = SpectralGrid(64, rtol=1e-14)
    rhs = solver_for(grid, PARAMS, model.effects, coupling, laws=model.laws)
    y = smooth_state(grid)
    dy = rhs(np.zeros(1), y, np.array([[L]]))
    rv, rc = residuals(model, grid, y, dy)
    # The floor of the test above (tails of the elliptic solution), measured up to
    # 2.4e-6 here (tanh activation); a wrong term shows at the 1e-3 checked below.
    assert rv < 1e-5 and rc < 1e-5
    # and the variant's tendency is not the paper's (so the check has teeth)
    paper = solver_for(grid, PARAMS, model.effects, coupling)(np.zeros(1), y, np.array([[L]]))
    assert np.abs(paper - dy).max() > 1e-3 * np.abs(dy).max()


@pytest.mark.full(reason="a ladder of grids, one program each")
def test_finite_volume_rhs_converges_at_second_order():
    model = Model()
    errors = []
    for n in (64, 128, 256):
        fd = FDGrid(n, "periodic")
        y = smooth_state(fd)
        dy = solver_for(fd, PARAMS)(np.zeros(1), y, np.array([[L]]))
        errors.append(max(residuals(model, fd, y, dy)))
    slopes = -np.diff(np.log(errors)) / np.log(2)
    assert np.all(slopes > 1.8), (errors, slopes)


def test_switched_off_effect_is_not_evaluated():
    # A term that is off is absent from the assembled pieces: the dispersivity
    # is None without diffusion and Taylor dispersion, and the stress has one
    # piece fewer without the cubic term.
    off = assemble(PARAMS, set(EFFECTS) - {"diffusion", "taylor_dispersion"})
    assert off.dispersivity is None
    eps = np.linspace(-0.1, 0.1, 5)
    no_kappa = assemble(PARAMS, set(EFFECTS) - {"nonlinear_elasticity"})
    with_kappa = assemble(PARAMS)
    diff = with_kappa.stress(eps, np.ones(5)) - no_kappa.stress(eps, np.ones(5))
    np.testing.assert_allclose(diff, PARAMS.kappa * eps**3, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("boundary", ["periodic", "sealed"])
def test_discrete_balances_close(boundary, rng):
    # Volume: the A tendency sums to zero; chemical: the g tendency sums to the
    # reaction (the fluxes telescope), both to round-off.
    grid = SpectralGrid(64) if boundary == "periodic" else FDGrid(64, boundary)
    terms = assemble(PARAMS)
    z = grid.nodes(np.array([L]))[0]
    eps = 0.05 * np.cos(2 * np.pi * z / L) + 0.002 * rng.standard_normal(z.size)
    g = 1 + 0.1 * np.sin(2 * np.pi * z / L) + 0.002 * rng.standard_normal(z.size)
    y = np.stack([(1 + eps) ** 2, g])[None]
    if boundary == "periodic":
        y = np.asarray(grid.project(y, L))
    dy = solver_for(grid, PARAMS)(np.zeros(1), y, np.array([[L]]))
    w = np.ones(grid.size)
    if boundary != "periodic":
        w[0] = w[-1] = 0.5  # trapezoid weights of the half cells
    e2, g2 = fields(y)
    R = terms.reaction(e2[0], g2[0])
    if boundary == "periodic":
        R = np.asarray(grid.project(R, L))
    assert abs(np.sum(w * dy[0, 0])) < 1e-12 * np.sum(w * np.abs(dy[0, 0]))
    assert abs(np.sum(w * (dy[0, 1] - R))) < 1e-12 * np.sum(w * np.abs(dy[0, 1]))


def _operations(jaxpr) -> int:
    """The equations of ``jaxpr``, those of the programs it calls counted in (the
    right-hand side is one ``jit`` of its own inside ``tendencies``)."""
    count = 0
    for eqn in jaxpr.eqns:
        count += 1
        for param in eqn.params.values():
            inner = getattr(param, "jaxpr", param)  # a ClosedJaxpr's, or a Jaxpr
            if hasattr(inner, "eqns"):
                count += _operations(inner)
    return count


@pytest.mark.parametrize("effect", sorted(EFFECTS))
def test_a_switched_off_effect_is_not_in_the_compiled_program(effect):
    # The effects select the traced program: without one, the right-hand side
    # has fewer operations (a term multiplied by zero would have as many).
    grid = FDGrid(16, "periodic")
    X = np.zeros((2, 16))

    def size(effects):
        problem = solver_for(grid, PARAMS, effects).problem
        return _operations(jax.make_jaxpr(tendencies)(0.0, X, problem).jaxpr)

    assert size(set(EFFECTS) - {effect}) < size(EFFECTS)


def test_effect_combinations_cover_every_switch():
    for e in EFFECTS:
        assert any(e not in s for s in EFFECT_SETS)
    assert len(set(itertools.chain.from_iterable(EFFECT_SETS))) == len(EFFECTS)
