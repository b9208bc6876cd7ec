"""The implicit stepper (``kvaerno5``): order, stiffness, the linear tube, the counts.

* Fixed steps on the linear problem :math:`y'=-\\lambda(y-\\cos t)-\\sin t`
  (:math:`y=\\cos t+(y_0-1)e^{-\\lambda t}`), :math:`\\lambda=1`: the error at
  :math:`t=1` falls as :math:`h^5`.
* Adaptive steps on the same problem at :math:`\\lambda=10^4` (the same compiled
  program: :math:`\\lambda` is a traced argument): a few dozen steps where an
  explicit method's stability bound (:math:`h\\lambda\\le3.3` for dopri5) needs
  thousands, within the tolerance; the right-hand sides counted by a host
  callback are the reported ``nfev`` (plus two per rejected first step, which
  ``nfev`` misses: :mod:`simulate.engine.implicit`).
* On the tube without the cut-off (finite volumes, n = 48) small modes of
  amplitude 1e-6 and 1e-9 at the scenes' default tolerances are the exact
  linear solution :math:`e^{Jt}X_0` (J by autodiff, as in ``test_theory.py``):
  the Newton test, like the step control, is relative to the perturbation.

Each compiled configuration of the implicit stepper costs 10-50 s here (three).
"""

from __future__ import annotations

import numpy as np
import pytest

from simulate.engine.integrate import METHODS, integrate
from simulate.engine.jaxconfig import jax, jnp
from simulate.runs.runner import build_solver
from simulate.scenes.reading import STEPPERS, load_scene, scene_from_dict

from .linear import mode_one_propagator, mode_one_residual

pytestmark = pytest.mark.full(reason="the implicit steppers' programs")

CALLS: list[int] = []


def counted(t, y, lam):
    """The linear test problem, each evaluation counted on the host."""
    jax.debug.callback(lambda: CALLS.append(1))
    return -lam * (y - jnp.cos(t)) - jnp.sin(t)


def exact(t, lam, y0=2.0):
    return np.cos(t) + (y0 - 1.0) * np.exp(-lam * t)


def test_order_five_on_a_linear_problem():
    y0 = np.array([[2.0]])
    hs = np.array([0.2, 0.1, 0.05])
    errs = []
    for h in hs:
        # fixed steps: the chord's tolerances are the run's (no controller to copy)
        res = integrate(counted, y0, np.array([0.0, 1.0]), jnp.asarray(1.0), method="kvaerno5",
                        dt=h, rtol=1e-12, atol=1e-14)  # fmt: skip
        assert res.status == ["ok"], res.message
        errs.append(abs(res.y[0, -1, 0] - exact(1.0, 1.0)))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert abs(slope - METHODS["kvaerno5"].q) < 0.5, (slope, errs)


def test_a_stiff_problem_takes_few_steps_and_its_calls_are_counted():
    y0 = np.array([[2.0]])
    ts = np.linspace(0.0, 2.0, 5)
    lam, rtol = 1e4, 1e-6
    CALLS.clear()
    res = integrate(counted, y0, ts, jnp.asarray(lam), method="kvaerno5", rtol=rtol, atol=1e-12)
    jax.effects_barrier()
    assert res.status == ["ok"]
    assert res.steps[0] < 100  # dopri5: 2 * 1e4 / 3.3 = 6000 at least
    assert np.abs(res.y[0, :, 0] - exact(ts, lam)).max() < 30 * rtol
    assert res.nfev[0] <= len(CALLS) <= res.nfev[0] + 2 * res.rejected[0], (
        res.nfev,
        len(CALLS),
        res.steps,
        res.rejected,
    )
    np.testing.assert_array_equal(res.extra["jacobians"], res.steps + res.rejected)


def test_small_modes_without_the_cutoff_are_the_exact_linear_solution():
    sc = load_scene(
        "mode",
        ['numerics.method="fd"', 'numerics.regularisation="resolve"', "numerics.n=48"]
        + ['numerics.stepper="kvaerno5"', "numerics.rtol=1e-5", "numerics.atol=1e-16"],
    )
    grid, solver = build_solver(sc)
    L = sc.tube.length_m
    x = 2 * np.pi * grid.nodes(np.array([L]))[0] / L
    amplitudes = np.array([1e-6, 1e-9])
    eps = amplitudes[:, None] * np.cos(x)
    y0 = np.stack([(1 + eps) ** 2, (1 + eps) ** 2], axis=1)  # (M, 2, N)
    t_end = 3 * sc.period_s
    res = solver.integrate(y0, np.array([0.0, t_end]), L=L, method="kvaerno5", rtol=1e-5,
                           atol=1e-16)  # fmt: skip
    assert res.status == ["ok", "ok"]
    J = solver.jacobian(np.ones((2, grid.size)), L)
    # mode 1 (cos, sin of A and g) is invariant under the circulant operators
    assert mode_one_residual(J, x) < 1e-9
    propagator = mode_one_propagator(J, x, t_end)
    for i in range(2):
        X0 = (y0[i] - 1.0).reshape(-1)
        X = propagator @ X0
        got = (res.y[i, -1] - 1.0).reshape(-1)
        err = np.linalg.norm(got - X) / np.linalg.norm(X)
        assert err < 1e-3, (amplitudes[i], err)


def test_the_scene_reader_knows_the_implicit_stepper():
    assert set(STEPPERS) == set(METHODS)
    assert scene_from_dict({"numerics": {"stepper": "kvaerno5"}}).numerics.stepper == "kvaerno5"
    with pytest.raises(ValueError, match='"kvaerno5"'):
        scene_from_dict({"numerics": {"stepper": "radau5"}})


def test_the_method_table_counts_the_implicit_steps_as_the_solver_does():
    from simulate.engine.implicit import RHS_PER_STEP

    assert METHODS["kvaerno5"].rhs_per_step == RHS_PER_STEP
