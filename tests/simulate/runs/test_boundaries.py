"""The ends do what their names say: held values, zero flux, imposed flux."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.runs.runner import run
from simulate.scenes.reading import load_scene


@pytest.mark.full(reason="a nonlinear run (the fast tier has the closed mode)")
def test_closed_ends_hold_radius_and_concentration():
    r = run(load_scene("fig2_closed", ["run.periods=5"]))
    assert np.all(r.eps[:, [0, -1]] == 0.0)
    np.testing.assert_allclose(r.c[:, [0, -1]], 1.0, rtol=0, atol=1e-15)
    assert np.abs(r.eps).max() > 1e-3  # something happened inside


@pytest.mark.full(reason="a nonlinear run (the fast tier has the sealed mode)")
def test_sealed_ends_have_no_flux_and_conserve_volume():
    r = run(load_scene("fig2_closed", ["run.periods=5", 'tube.boundary="sealed"']))
    assert np.all(r.Q[:, [0, -1]] == 0.0)
    assert abs(r.summary()["volume_drift"]) < 1e-12


@pytest.mark.full(
    reason="the imposed-flow tube's nonlinear run (the fast tier has its mode: test_theory.py)"
)
def test_flow_end_imposes_the_flux_and_holds_the_far_end():
    sc = load_scene("fig5_flow", ["run.periods=3", "flow.J_net=5e-14"])
    r = run(sc)
    f = sc.flow
    expected = f.J_net + f.J_osc * np.cos(f.omega_rad_per_s * r.t)
    np.testing.assert_allclose(r.Q[:, 0], expected, rtol=1e-12, atol=1e-27)
    assert np.all(r.eps[:, -1] == 0.0)
    # the volume changes by the imposed inflow minus the outflow at z = L
    A = (1 + r.eps) ** 2
    dz = r.z[1] - r.z[0]
    volume = np.pi * sc.parameters.a**2 * dz * (A[:, 1:-1].sum(axis=1) + 0.5 * (A[:, 0] + A[:, -1]))
    assert np.all(np.isfinite(volume)) and np.ptp(volume) > 0
