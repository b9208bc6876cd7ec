"""The network engine against the network's linear theory.

* The engine's Jacobian at the uniform state is the linearised finite-volume
  scheme of :mod:`stability.network.discrete` (assembled there by hand from the
  sympy linearisation), to round-off, on a network with a cycle, unequal radii,
  a closed, a flow and two bag ends.
* A run started from a network mode (``[initial] mode = 1``, amplitude 1e-6)
  grows and oscillates at that mode's rate and frequency: its amplitude,
  projected on the mode by the scheme's left eigenvector (so that whatever else
  the start holds is filtered out), follows :math:`e^{st}` of the scheme's
  eigenvalue to the integration's tolerance, and the scheme's eigenvalue is the
  continuum's (:func:`stability.network_modes`) to the finite volumes' error.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

import simulate
from simulate.engine.jaxconfig import jax, jnp
from simulate.engine.network_grid import network_grid, padded_lengths
from simulate.engine.vector_field import Problem, tendencies, values
from stability.model import Model
from stability.network import network_from_graph
from stability.network.discrete import fv_layout, fv_pencil
from stability.parameters import Parameters

P = Parameters()
LAM = 7.1099e-3


@pytest.mark.full(reason="an autodiff Jacobian of the network engine (10 s)")
def test_the_engines_jacobian_is_the_linearised_scheme():
    G = nx.MultiGraph()
    for u, v, L, a in [("a", "b", 0.8, 100e-6), ("b", "c", 1.1, 70e-6), ("c", "a", 0.65, 130e-6),
                       ("a", "p", 0.7, 90e-6), ("b", "q", 0.45, 110e-6), ("c", "r", 0.5, 80e-6),
                       ("c", "t", 0.4, 100e-6)]:  # fmt: skip
        G.add_edge(u, v, length=L, radius=a)
    G.nodes["p"]["end"] = "closed"
    G.nodes["q"].update(end="bag", volume=2e-9, stiffness=5.0, viscosity=100.0)
    G.nodes["r"].update(end="bag", volume=1e-9, stiffness=20.0, viscosity=300.0, active=True)
    G.nodes["t"]["end"] = "flow"
    net = network_from_graph(G, length_unit_m=LAM, default_radius_m=P.a)
    cells = [6, 7, 5, 4, 3, 4, 3]
    grid, layout = network_grid(net, cells, a=P.a)
    L0 = jnp.asarray(padded_lengths(net, grid.n_edges))
    effects = tuple(sorted(Model().effects))
    problem = Problem(grid=grid, params=values(P), L0=L0, effects=effects, coupling="local")
    J = np.asarray(jax.jacfwd(lambda X: tendencies(0.0, X, problem))(jnp.zeros((2, layout.size))))
    theirs = fv_layout(net, cells)
    expected = fv_pencil(theirs, P, Model()).jacobian()
    # their free points (held nodes dropped) in the engine's state
    index = np.array([q if q < theirs.n_interior else layout.node_offset + q - theirs.n_interior
                      for q in theirs.free])  # fmt: skip
    ours = np.block([[J[r][:, c][np.ix_(index, index)] for c in (0, 1)] for r in (0, 1)])
    assert np.abs(ours - expected).max() < 1e-12 * np.abs(expected).max()


CYCLE = """
[network]
edges = [
  { from = "a", to = "b", length = 0.8, radius = 90e-6 },
  { from = "b", to = "c", length = 0.6, radius = 120e-6 },
  { from = "c", to = "a", length = 0.7 },
  { from = "c", to = "d", length = 0.5, radius = 80e-6 },
]
"""


def mode_rate(record, near: complex) -> tuple[complex, complex]:
    """``(scheme, measured)``: the scheme's eigenvalue nearest ``near`` and the run's
    rate on it, the projection of its deviation on that eigenvalue's left
    eigenvector fitted by exp(s t)."""
    sc = record.scene
    theirs = fv_layout(sc.network, sc.numerics.cells)
    J = fv_pencil(theirs, sc.parameters, sc.model).jacobian()
    s, left = np.linalg.eig(J.T)  # left eigenvectors of J
    j = int(np.argmin(np.abs(s - near)))
    # the deviation (A - 1, g - 1) at the free points, in the scheme's order
    A = (1 + np.concatenate([record.eps, record.node_eps], axis=1)) ** 2
    g = np.concatenate([record.c, record.node_c], axis=1) * A
    X = np.concatenate([(A - 1)[:, theirs.free], (g - 1)[:, theirs.free]], axis=1)
    a = X @ left[:, j]
    t = record.t
    fit = np.polyfit(t, np.log(np.abs(a)), 1)[0], np.polyfit(t, np.unwrap(np.angle(a)), 1)[0]
    return complex(s[j]), complex(fit[0], fit[1])


@pytest.mark.parametrize("text", [None, CYCLE], ids=["star", "cycle"])
def test_a_network_mode_grows_at_the_theorys_rate_and_frequency(tmp_path, text):
    path = tmp_path / "net.toml"
    if text is None:  # the shipped star: three tubes of unequal radii
        path = "star"
    else:
        path.write_text(text)
    r = simulate.run(path, {"initial.mode": 1, "initial.amplitude": 1e-6, "run.periods": 6,
                            "numerics.rtol": 1e-8})  # fmt: skip
    import stability

    s_exact = stability.network_modes(r.scene.network, params=P, count=1)[0].s
    scheme, measured = mode_rate(r.record, s_exact)
    # the run follows the scheme's eigenvalue to the integration's accuracy: rtol 1e-8
    # relative to the deviation gives 1e-8 (cycle) and 8e-8 (star) of s over six
    # periods (measured 2026-12-22); the mode's own nonlinearity at amplitude 1e-6
    # grown e^4-fold is below that
    assert abs(measured - scheme) < 1e-6 * abs(scheme)
    # and the scheme's eigenvalue is the continuum's to the finite volumes' error at 64
    # cells per lambda_lin: measured 1.4e-4 (star) and 2e-5 (cycle) of the growth rate,
    # 1.3e-5 and 5.4e-5 of |s| in the frequency, each growing at 32 cells (3.1e-4,
    # 4.2e-4; 5.3e-5, 1.8e-4)
    assert abs(scheme.real - s_exact.real) < 2e-3 * abs(s_exact.real)
    assert abs(scheme.imag - s_exact.imag) < 5e-4 * abs(s_exact)
