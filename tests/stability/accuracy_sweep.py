"""How far the paper's closed forms are from the exact dispersion relation.

A seeded sweep: every parameter log-uniform in ``[p/factor, p*factor]`` around
the paper's value ``p``.  For each sample it compares

* the printed prediction of an oscillatory pattern, α > 1 and β > 1 + α², with
  three exact statements: (i) the trace maximum x* is unstable and a complex
  pair (α > 1 and ω²(x*) > 0; the printed criterion is its D → 0 limit),
  (ii) some oscillatory mode grows (``Spectrum.oscillatory``, the CLI's
  ``oscillatory``), (iii) the fastest mode with λ ≥ 10 a* is oscillatory
  (the Fig 1B classification);
* the printed instability criterion α > 1 with an exact instability at
  λ ≥ 10 a* (Fig 1B: not uniform) and at any k (``Spectrum.unstable``);
* the printed approximation π sqrt(a η) (D/(μE))^(1/4) with the exact
  λ_max, where an oscillatory mode grows.

Run ``python -m tests.stability.accuracy_sweep`` to print the numbers that
``tests/stability/test_accuracy.py`` asserts.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from stability.model import Model
from stability.parameters import PARAMETER_NAMES, Parameters
from stability.phase_diagram import classify
from stability.spectrum import analyse

SEED = 20181001
N_SAMPLES = 4000
FACTOR = 10.0


@dataclass(frozen=True)
class SweepResult:
    """Fractions of the samples (and worst/median relative errors)."""

    n: int
    seed: int
    factor: float
    printed_oscillatory: float
    wrong_vs_x_star_complex: float
    wrong_vs_oscillatory_mode_grows: float
    false_negative_vs_oscillatory_mode_grows: float
    wrong_vs_fastest_mode_oscillatory: float
    wrong_instability_vs_lubrication_range: float
    wrong_instability_vs_any_k: float
    approx_worst_rel_error: float
    approx_median_rel_error: float
    approx_worst_rel_error_where_paper_formula_exact: float
    printed_lambda_off_fraction: float
    printed_lambda_off_fraction_where_printed_oscillatory: float
    approx_with_A_worst_rel_error: float

    def as_dict(self) -> dict:
        return asdict(self)


def sample(n: int = N_SAMPLES, seed: int = SEED, factor: float = FACTOR) -> np.ndarray:
    """``(n, len(PARAMETER_NAMES))`` log-uniform samples around the paper's values."""
    rng = np.random.default_rng(seed)
    base = np.array([getattr(Parameters(), name) for name in PARAMETER_NAMES])
    return base * factor ** rng.uniform(-1.0, 1.0, (n, base.size))


def _same(a: float | None, b: float | None, rtol: float = 1e-5) -> bool:
    return a is not None and b is not None and abs(a / b - 1) <= rtol


def sweep(n: int = N_SAMPLES, seed: int = SEED, factor: float = FACTOR) -> SweepResult:
    """Run the sweep (about 1 ms per sample)."""
    X = sample(n, seed, factor)
    params = [Parameters(**dict(zip(PARAMETER_NAMES, map(float, row), strict=True))) for row in X]
    spectra = [analyse(p) for p in params]
    region, _ = classify({name: X[:, i] for i, name in enumerate(PARAMETER_NAMES)}, Model())

    def flags(pred) -> np.ndarray:
        return np.array([bool(pred(s)) for s in spectra])

    printed = flags(lambda s: s.paper_unstable and s.paper_oscillatory)
    x_star = flags(lambda s: s.paper_unstable and s.omega_closed_form_rad_per_s is not None)
    grows = flags(lambda s: s.oscillatory)
    unstable_paper = flags(lambda s: s.paper_unstable)
    unstable_any = flags(lambda s: s.unstable)

    osc = [i for i, s in enumerate(spectra) if s.oscillatory]
    # Where the derivation applies: the fastest oscillatory mode is the trace maximum x*.
    applies = [i for i in osc if _same(spectra[i].lambda_max_m, spectra[i].lambda_lin_m)]

    def approx_error(i: int) -> float:
        return abs(spectra[i].lambda_lin_approx_m / spectra[i].lambda_max_m - 1)

    def approx_with_A_error(i: int) -> float:
        # sigma0/eps_sigma - E in place of the paper's "~ E": isolates the mu D << ... step.
        p = params[i]
        A = p.sigma0 / p.eps_sigma - p.E
        lam = math.pi * math.sqrt(p.a * p.eta) * (p.D / (p.mu * A)) ** 0.25
        return abs(lam / spectra[i].lambda_max_m - 1)

    err = np.array([approx_error(i) for i in osc])
    off = np.array([not _same(spectra[i].lambda_lin_paper_m, spectra[i].lambda_max_m) for i in osc])
    return SweepResult(
        n=n,
        seed=seed,
        factor=factor,
        printed_oscillatory=float(printed.mean()),
        wrong_vs_x_star_complex=float(np.mean(printed != x_star)),
        wrong_vs_oscillatory_mode_grows=float(np.mean(printed != grows)),
        false_negative_vs_oscillatory_mode_grows=float(np.mean(~printed & grows)),
        wrong_vs_fastest_mode_oscillatory=float(np.mean(printed != (region == 2))),
        wrong_instability_vs_lubrication_range=float(np.mean(unstable_paper != (region != 0))),
        wrong_instability_vs_any_k=float(np.mean(unstable_paper != unstable_any)),
        approx_worst_rel_error=float(err.max()),
        approx_median_rel_error=float(np.median(err)),
        approx_worst_rel_error_where_paper_formula_exact=max(approx_error(i) for i in applies),
        approx_with_A_worst_rel_error=max(approx_with_A_error(i) for i in applies),
        printed_lambda_off_fraction=float(off.mean()),
        printed_lambda_off_fraction_where_printed_oscillatory=float(off[printed[osc]].mean()),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--n", type=int, default=N_SAMPLES)
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--factor", type=float, default=FACTOR)
    args = parser.parse_args(argv)
    result = sweep(args.n, args.seed, args.factor)
    print(json.dumps(result.as_dict(), indent=2))
    f = result.wrong_vs_oscillatory_mode_grows
    se = math.sqrt(f * (1 - f) / args.n)
    print(f"# binomial standard error of a fraction near {f:.3f}: {se:.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
