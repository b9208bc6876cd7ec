"""The edge operator in junction variables, derived from the tube's linearisation."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from stability.model import SYMBOLS, Model
from stability.network.edge import edge_operator, point_coefficients
from stability.parameters import Parameters
from stability.spectrum import analyse, eigenvalues


@pytest.mark.parametrize("coupling", ["local", "integrated"])
def test_the_squared_wavenumbers_of_X_are_the_tube_s_dispersion_relation(coupling):
    """At s = s_+-(k) of the tube (any radius), k^2 is an eigenvalue of X(s)."""
    model = Model(coupling=coupling)
    op = edge_operator(model)
    rng = np.random.default_rng(3)
    for a in (60e-6, 100e-6, 170e-6):
        params = Parameters(a=a)
        k = rng.uniform(50, 5000, 6)
        s = eigenvalues(params, k, model)  # (2, 6)
        for branch in range(2):
            X = op.X_at(s[branch], params, a)
            x = np.linalg.eigvals(X)
            closest = np.min(np.abs(x - k[:, None] ** 2), axis=1)
            np.testing.assert_array_less(closest, 1e-9 * k**2)


def test_the_fluxes_are_the_volume_flux_and_advection_plus_diffusion():
    """Phi = -F u': q = -(a^2/8 mu) sigma' and the chemical's q - D c'."""
    op = edge_operator(Model())
    S = SYMBOLS
    m0 = S["a"] ** 2 / (8 * S["mu"])
    assert (op.F - sp.Matrix([[m0, 0], [m0, S["D"]]])).applyfunc(sp.simplify) == sp.zeros(2, 2)
    no_advection = edge_operator(Model(effects=Model().effects - {"advection"}))
    assert (no_advection.F - sp.diag(m0, S["D"])).applyfunc(sp.simplify) == sp.zeros(2, 2)


def test_X_has_its_pole_at_the_short_wave_limit_of_the_growth_rate():
    params = Parameters()
    op = edge_operator(Model())
    assert op.pole_at(params) == pytest.approx(analyse(params).growth_rate_limit_per_s, rel=1e-14)


def test_the_finite_volume_coefficients_are_the_pointwise_pieces_linearised():
    params = Parameters()
    pc = point_coefficients(Model(), params)
    E, s0, es = params.E, params.sigma0, params.eps_sigma
    # local coupling: P = E eps + kappa eps^3 + sigma0 g/(1+eps)^2 (1 - eps/eps_sigma)
    assert pc.P_eps == pytest.approx(E - 2 * s0 - s0 / es)
    assert pc.P_g == pytest.approx(s0)
    assert pc.c0 == pytest.approx(2 / params.eta)
    r = 2 * params.d_c / params.a
    R_eps, R_g = pc.reaction([params.a])
    assert R_g[0] == pytest.approx(-r) and R_eps[0] == pytest.approx(r * (2 + 1 / params.eps_c))


def test_a_model_without_diffusion_is_refused():
    with pytest.raises(ValueError, match="needs the diffusion effect"):
        edge_operator(Model(effects=Model().effects - {"diffusion"}))
