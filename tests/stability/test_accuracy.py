"""How often the printed criteria give the wrong answer, and how wrong the approximation is.

The numbers come from :mod:`tests.stability.accuracy_sweep` (4000 seeded samples,
each parameter log-uniform within a factor 10 of the paper's value); the recorded
values below are what ``python -m tests.stability.accuracy_sweep`` prints.  The
binomial standard error of a fraction of about 0.15 is 0.006.
"""

from __future__ import annotations

import json

import pytest

from .accuracy_sweep import sweep

#: Measured with the default sweep (n=4000, seed=20181001, factor=10).
RECORDED = {
    "printed_oscillatory": 0.19025,
    "wrong_vs_x_star_complex": 0.011,
    "wrong_vs_oscillatory_mode_grows": 0.153,
    "wrong_vs_fastest_mode_oscillatory": 0.04625,
    "wrong_instability_vs_lubrication_range": 0.036,
    "approx_worst_rel_error": 3.217,
    "approx_with_A_worst_rel_error": 0.1845,
}


@pytest.fixture(scope="module")
def result():
    return sweep()


def test_sweep_is_reproducible():
    assert sweep(n=300) == sweep(n=300)


@pytest.mark.full(reason="a sweep of random parameter sets")
def test_printed_onset_criterion_wrong_answer_fraction(result, record_property):
    r = result.as_dict()
    print(json.dumps(r, indent=2))
    for name, value in r.items():
        record_property(name, value)
    # Every comparison reproduces the recorded value to round-off in the classification.
    for name, value in RECORDED.items():
        assert r[name] == pytest.approx(value, rel=0.02, abs=5e-4), name
    # The printed criterion misses growing oscillatory modes (almost only false negatives:
    # an oscillatory mode at the edge of a stationary band grows where it says none does) ...
    assert 0.10 < result.wrong_vs_oscillatory_mode_grows < 0.20
    assert (
        result.wrong_vs_oscillatory_mode_grows - result.false_negative_vs_oscillatory_mode_grows
        < 0.001
    )
    # ... but is a good account of its own target, a growing complex pair at x*: it is that
    # statement's D -> 0 limit, wrong in about 1 % of the samples.
    assert result.wrong_vs_x_star_complex < 0.02
    assert result.wrong_vs_fastest_mode_oscillatory < 0.06
    assert result.wrong_instability_vs_lubrication_range < 0.05


@pytest.mark.full(reason="a sweep of random parameter sets")
def test_lambda_lin_approximation_error(result):
    # Where the printed lambda_lin is exact, the approximation pi sqrt(a eta) (D/(mu E))^(1/4)
    # is off by up to a factor 4 (it assumes sigma0/eps_sigma - E ~ E); with
    # sigma0/eps_sigma - E in place of E the remaining (mu D << ...) error is below 20 %.
    assert 2.5 < result.approx_worst_rel_error_where_paper_formula_exact < 4.0
    assert result.approx_with_A_worst_rel_error < 0.2
    # Where the paper predicts oscillations, its lambda_lin is the exact argmax in ~94 %.
    assert result.printed_lambda_off_fraction_where_printed_oscillatory < 0.07
