"""The sympy eigenvalues of M(k) agree with numpy's on the lambdified matrix."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from stability.linear import k, linearise
from stability.model import SYMBOLS, Model
from stability.spectrum import eigenvalues

from .strategies import parameters


@pytest.fixture(scope="module", params=["local", "integrated"])
def lambdified(request):
    lin = linearise(Model(coupling=request.param))
    args = [k, *SYMBOLS.values()]
    M = sp.lambdify(args, lin.M, "numpy")
    s = sp.lambdify(args, sp.Matrix(lin.eigenvalues), "numpy")
    return request.param, M, s


def _sorted(values: np.ndarray) -> np.ndarray:
    return np.array(sorted(values, key=lambda z: (round(z.real, 12), z.imag)))


@settings(max_examples=60, deadline=None)
@given(p=parameters(), ka=st.floats(1e-3, 1e2))
def test_sympy_eigenvalues_equal_numpy_eigvals(lambdified, p, ka):
    coupling, M_fn, s_fn = lambdified
    kk = ka / p.a
    values = [getattr(p, name) for name in SYMBOLS]
    M = np.array(M_fn(kk, *values), dtype=float)
    # Complex arguments, so that sqrt of a negative discriminant is imaginary, not NaN.
    ours = np.asarray(s_fn(kk + 0j, *[complex(v) for v in values]), dtype=complex).ravel()
    theirs = np.linalg.eigvals(M)
    scale = np.linalg.norm(M)
    assert np.allclose(_sorted(ours), _sorted(theirs), rtol=0, atol=1e-10 * scale), coupling
    # The vectorised path used by the searches and the phase diagram agrees too.
    fast = eigenvalues(p, np.array([kk]), Model(coupling=coupling))[:, 0]
    assert np.allclose(_sorted(fast), _sorted(theirs), rtol=0, atol=1e-10 * scale)


def test_uniform_state_is_a_steady_state():
    for coupling in ("local", "integrated"):
        lin = linearise(Model(coupling=coupling))
        assert all(sp.simplify(r) == 0 for r in lin.uniform_residual)
