# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # The active tube in Python: a tutorial
#
# The model of J.-D. Julien & K. Alim, *Oscillatory fluid flow drives scaling of
# contraction wave with system size*, PNAS 2018: a fluid-filled tube whose wall
# contracts in response to a chemical that the flow carries.  This tutorial
# goes from the linear theory (`stability`) to simulations (`simulate`) for a
# parameter set of your own:
#
# 1. the most unstable wavelength λ_lin and the instability criteria;
# 2. the dispersion relation s(k);
# 3. one run and its kymograph;
# 4. a small ensemble and the shares of its pattern classes;
# 5. the travelling-wave branch and where it loses stability.
#
# Run it as a script, `python docs/tutorial.py [--quick] [--out DIR]` (`--quick`:
# short runs and a coarse branch, under a minute; without it, about two CPU-minutes,
# the ensemble on all cores; the pictures go to `DIR`, default a new temporary
# folder), or open it as a notebook with jupytext
# (`jupytext --to notebook docs/tutorial.py`, or "Open as notebook" in
# JupyterLab with the jupytext extension).  The API reference is built with
# `python -m sphinx -W -b html docs/api docs/api/_build`.

# %%
import argparse
import json
import sys
import tempfile
from pathlib import Path

import matplotlib

if "ipykernel" not in sys.modules:  # a script: draw to files only
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import simulate
import stability

parser = argparse.ArgumentParser(description="The active-tube tutorial.")
parser.add_argument("--quick", action="store_true", help="small and short everything")
parser.add_argument("--out", type=Path, default=None, help="folder for the pictures")
# parse_known_args: a notebook kernel passes arguments of its own
args, _ = parser.parse_known_args()
QUICK = args.quick
OUT = args.out or Path(tempfile.mkdtemp(prefix="active-tube-tutorial-"))
OUT.mkdir(parents=True, exist_ok=True)
print(f"pictures go to {OUT}")

# %% [markdown]
# ## 1. λ_lin and the criteria for your parameters
#
# Parameters are keywords in SI units; the others keep the paper's values
# (`stability.Parameters()` lists them).  Here: a more viscous fluid
# (μ = 2 mPa s instead of 1.5) and a weaker chemical feedback on the tension
# (ε_σ = 1.8 instead of 2).

# %%
PARAMS = {"mu": 2e-3, "eps_sigma": 1.8}
print("parameters =", json.dumps(PARAMS))
linear = stability.analyse(**PARAMS)
for key in ("lambda_lin_m", "period_s", "growth_rate_per_s", "alpha", "beta"):
    print(f"{key} = {getattr(linear, key)!r}")
print(f"unstable = {linear.unstable}, oscillatory = {linear.oscillatory}")
print(f"stationary bands [m]: {linear.stationary_bands_m}")

# %% [markdown]
# `alpha` and `beta` are the paper's two numbers: the uniform tube is unstable
# when α > 1, to an oscillatory (travelling) mode when also β > 1 + α².
# `linear.to_dict()` is what `stability lambda-lin --json` prints.

# %% [markdown]
# ## 2. The dispersion relation
#
# `stability.dispersion(k)` gives the two eigenvalues s±(k) of the linearised
# model, one row per wavenumber: Re s is the growth rate, Im s the angular
# frequency.  The fastest oscillatory mode is at k = 2π/λ_lin.

# %%
k = np.geomspace(0.05, 20, 300) * 2 * np.pi / linear.lambda_lin_m
s = stability.dispersion(k, **PARAMS)
fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6, 5), constrained_layout=True)
top.semilogx(k, s[:, 0].real, label="Re $s_+$")
top.semilogx(k, s[:, 1].real, "--", label="Re $s_-$")
top.axhline(0, color="k", lw=0.5)
top.set_ylim(-3 * linear.growth_rate_per_s, 1.5 * linear.growth_rate_per_s)
top.set_ylabel("growth rate [1/s]")
top.legend()
bottom.semilogx(k, s[:, 0].imag)
bottom.set_ylabel("frequency [rad/s]")
bottom.set_xlabel("wavenumber k [1/m]")
for ax in (top, bottom):
    ax.axvline(2 * np.pi / linear.lambda_lin_m, color="k", ls=":")
    for lam_lo, lam_hi in linear.stationary_bands_m:  # a real eigenvalue grows there
        k_hi = k[-1] if lam_lo == 0 else 2 * np.pi / lam_lo
        ax.axvspan(2 * np.pi / lam_hi, k_hi, color="0.9", zorder=0)
fig.savefig(OUT / "dispersion.png", dpi=100)
print(f"max Re s+ on the grid = {float(s[:, 0].real.max())!r}")

# %% [markdown]
# ## 3. One run and its kymograph
#
# A scene says everything about a run (`simulate.shipped_scenes()` lists the
# shipped ones).  `fig3` is a periodic tube of 2 λ_lin started from noise;
# overrides change its keys, here your parameters.  Lengths in the scene are in
# units of λ_lin, so the tube is 2 λ_lin of *your* parameters.

# %%
overrides = {f"parameters.{name}": value for name, value in PARAMS.items()}
if QUICK:  # 12 periods on 32 points per λ_lin: the plumbing, not converged
    overrides |= {"run.periods": 12, "numerics.n": 64, "initial.noise_modes": 8}
scene = simulate.load_scene("fig3", overrides)
print(f"tube of {scene.tube.length_m * 1e3:.3g} mm, {scene.run.t_end_s:.4g} s")
result = simulate.run(scene)
print(result)
for key in ("wave_size_m", "wave_size_over_lambda_lin", "period_s", "pattern", "max_abs_eps"):
    print(f"run {key} = {result.summary[key]!r}")
result.plot(OUT / "run.png")
result.save(OUT / "run.npz", overwrite=True)  # `simulate run -o`; simulate.load_result reads it

# %% [markdown]
# `result.t`, `result.z` and `result.eps` (shape `(len(t), len(z))`) are numpy
# arrays; `result.to_xarray()` gives them as an `xarray.Dataset` with the
# metadata as attributes (`pip install 'active-tube[xarray]'`).

# %% [markdown]
# ## 4. A small ensemble and its pattern classes
#
# The same scene with several seeds of the initial noise.  The runs are stored
# in a directory as they finish (`simulate ensemble`'s format: rerunning resumes).
# The pattern classes are the five of the paper's Fig 3 (and "other").

# %%
seeds = 4 if QUICK else 16
runs = simulate.ensemble(scene, seeds, OUT / "ensemble", workers=0 if QUICK else None)
print(runs)
for name, (share, low, high) in runs.shares().items():
    print(f"{name:>18}: {share:5.0%}  (95 % interval {low:.0%} to {high:.0%})")
for row in runs.summaries():
    print(row["run"], row["pattern"], f"wave size {row['wave_size_over_lambda_lin']:.3g} λ_lin")
runs.plot(OUT / "ensemble.png")

# %% [markdown]
# ## 5. A model variant: your own constitutive law
#
# The model is stated once, in sympy, from four laws (`elastic`, `activation`,
# `softening`, `release`); a scene may replace any of them in `[model.laws]`,
# with constants of its own in `[model.constants]`.  The shipped `hill` scene
# activates the contractile stress by a Hill function of the concentration,
# `c**n / (K**n + c**n) * (1 + K**n)` with n = 2, K = 0.8.  The theory is derived
# for the variant, and the simulation runs terms generated from the same laws.

# %%
quick = {"run.periods": 12, "numerics.n": 64, "initial.noise_modes": 8}
hill = simulate.load_scene("hill", quick if QUICK else None)
variant = stability.analyse(scene=hill.source)
paper = stability.analyse()
print(f"laws: {dict(hill.laws.given)}, constants {dict(hill.laws.constants)}")
lam = (paper.lambda_lin_m * 1e3, variant.lambda_lin_m * 1e3)
print(f"lambda_lin: paper {lam[0]:.4f} mm, variant {lam[1]:.4f} mm")
print(f"period: paper {paper.period_s:.2f} s, variant {variant.period_s:.2f} s")
hill_run = simulate.run(hill)
summary = hill_run.summary
print(f"variant run: pattern {summary['pattern']}, period {summary['period_s']:.1f} s")

# %% [markdown]
# Only the activation's value and slope at the uniform state enter the linear
# matrix; here f(1) = 1 keeps its trace (so λ_lin) and f'(1) = 0.78 lowers the
# frequency.  `stability report --scene simulate/scenes/hill.toml` says which of
# the paper's printed formulas still apply.

# %% [markdown]
# ## 6. The travelling-wave branch
#
# A one-wave travelling state exists over a range of tube lengths; continued
# in L with its stability in the moving frame, it loses stability at L_lim
# (the paper measures 6.6 λ_lin for its parameters), beyond which the wave
# splits.

# %%
wave = simulate.travelling_wave(
    "fig3",
    overrides,
    lengths=(1, 3) if QUICK else (1, 10),
    points_per_lambda=32 if QUICK else 64,
)
print(wave)
print(f"L_lim / λ_lin = {wave.report['L_lim_over_lambda_lin']}")
wave.plot(OUT / "branch.png")
print(f"wrote {', '.join(sorted(p.name for p in OUT.glob('*.png')))} in {OUT}")
