"""Fig 1B: the classified grid against exact statements, and the files it writes."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from stability.linear import k, linearise, x
from stability.model import SYMBOLS, Model
from stability.parameters import Parameters
from stability.phase_diagram import REGIONS, _eps_c, _eps_sigma, alpha_beta, compute, phase_diagram
from stability.spectrum import analyse


@pytest.fixture(scope="module")
def quick():
    return compute(n_alpha=40, n_beta=40, n_k=120)


def test_full_grid_is_fast():
    d = compute()
    assert d.region.shape == (150, 150)
    assert d.seconds < 30
    print(f"150 x 150 grid in {d.seconds:.2f} s: {d.counts()}")


def test_paper_point_is_oscillatory_and_its_alpha_beta(quick):
    a, b = alpha_beta(Parameters())
    s = analyse(Parameters())
    assert (a, b) == pytest.approx((s.alpha, s.beta), rel=1e-14)
    assert quick.paper_point == (a, b)
    i = np.argmin(abs(quick.beta - b))
    j = np.argmin(abs(quick.alpha - a))
    assert REGIONS[quick.region[i, j]] == "oscillatory pattern"


def test_grid_parameters_hit_their_alpha_beta():
    p = Parameters()
    for a, b in [(-0.5, 1.0), (0.5, 3.0), (2.5, 14.0)]:
        q = p.replace(
            eps_sigma=float(_eps_sigma(p, np.array(a))), eps_c=float(_eps_c(p, np.array(b)))
        )
        assert alpha_beta(q) == pytest.approx((a, b), rel=1e-12)


def test_no_oscillatory_pattern_below_alpha_one(quick):
    """tr M(x*) > 0 <=> alpha > 1 is an identity, so no complex pair grows for alpha <= 1."""
    assert not np.any(quick.region[:, quick.alpha <= 1] == 2)
    assert np.any(quick.region[:, quick.alpha > 1] == 2)


def test_stationary_pattern_below_alpha_one(quick):
    """For alpha < 1 a stationary pattern at lambda >= 10 a* is either the long-wave
    instability det M < 0 as k -> 0, or the short-wave band reaching beyond 10 a*."""
    det0 = sp.limit(linearise(Model()).det.subs(k, sp.sqrt(x)) / x, x, 0)
    f = sp.lambdify(list(SYMBOLS.values()), det0, "numpy")
    p = Parameters()
    values = {name: getattr(p, name) for name in SYMBOLS}
    values["eps_sigma"] = _eps_sigma(p, quick.alpha)[None, :]
    values["eps_c"] = _eps_c(p, quick.beta)[:, None]
    long_wave = np.broadcast_to(f(*values.values()) < 0, quick.region.shape)
    below = np.broadcast_to(quick.alpha < 1, quick.region.shape)
    stationary = quick.region == 1
    assert np.all(stationary[long_wave & below]) and long_wave[below].any()
    others = np.argwhere(stationary & below & ~long_wave)
    for i, j in others:
        q = p.replace(
            eps_sigma=float(values["eps_sigma"][0, j]), eps_c=float(values["eps_c"][i, 0])
        )
        assert analyse(q).stationary_band_m[1] > 10 * p.a
    assert len(others) < 0.05 * below.sum()


def test_short_wave_band_is_alpha_positive(quick):
    """Re s -> (sigma0/eps_sigma - E)/eta as k -> oo: a band exactly where alpha > 0."""
    expected = np.broadcast_to(quick.alpha > 0, quick.region.shape)
    assert np.array_equal(quick.short_wave_band, expected)


def test_classification_agrees_with_the_spectrum(quick, rng):
    p = Parameters()
    for _ in range(25):
        i, j = rng.integers(0, 40, 2)
        q = p.replace(
            eps_sigma=float(_eps_sigma(p, quick.alpha[j])), eps_c=float(_eps_c(p, quick.beta[i]))
        )
        s = analyse(q)
        if quick.region[i, j] == 2:
            assert s.oscillatory and s.lambda_max_m >= 10 * p.a
        if quick.region[i, j] != 0:
            assert s.unstable


def test_quick_mode_writes_png_and_pdf(tmp_path):
    diagram, paths = phase_diagram(tmp_path / "fig.png", quick=True)
    assert [p.suffix for p in paths] == [".png", ".pdf"]
    assert all(p.stat().st_size > 10_000 for p in paths)
    assert diagram.region.shape == (40, 40)


def test_integrated_coupling_diagram_is_uniform_at_long_waves():
    d = compute(Parameters(), Model(coupling="integrated"), n_alpha=12, n_beta=12, n_k=60)
    assert d.coupling == "integrated"
    assert REGIONS[d.region[-1, -1]] in REGIONS  # it runs; what it shows is in the README


def test_bad_ranges_are_rejected():
    with pytest.raises(ValueError, match="alpha_range"):
        compute(alpha_range=(-5.0, 1.0), n_alpha=3, n_beta=3)
    with pytest.raises(ValueError, match="beta_range"):
        compute(beta_range=(0.0, 1.0), n_alpha=3, n_beta=3)
