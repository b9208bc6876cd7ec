"""The noise study of Fig 4 (its panel D) and the statistics of the Fig 4 seeds.

The single travelling wave, grown noise-free to ``study.start`` (6 λ_lin: stable,
below the continuation's L_lim = 6.254 λ_lin), is saved (:func:`base_spec`); from
that state plus noise of several amplitudes on both fields (``[initial] state``
with ``added_noise``) the tube grows on to ``study.final`` (:func:`study_specs`), so
the perturbation that seeds the split is set rather than left to the integration
error.  :func:`distributions` counts the waves per final length over the seeds of
the Fig 4 runs and per amplitude over the study.  ``fig4_growth.py`` runs it all.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from growth_runs import L_LIM_CONTINUATION, TRAVELLING, spec

__all__ = [
    "added_noise_of",
    "base_spec",
    "delay_vs_noise",
    "distributions",
    "plot_noise_study",
    "study_row",
    "study_specs",
    "waves_table",
]


def base_spec(proto: dict, runs: Path) -> dict:
    """The noise study's start: the travelling wave (no noise) grown to
    ``study.start`` at the Fig 4 rate, 5 periods on, its last period saved."""
    st = proto["study"]
    s = spec("base", "periodic", st["start"], proto["rate"], 5, 0, TRAVELLING)
    return s | {"state": str((runs / f"{s['name']}.npz").resolve())}


def study_specs(proto: dict, base: dict) -> list[dict]:
    """From the saved wave at ``study.start``: grown on to ``study.final`` with noise
    of each amplitude (``seeds`` seeds each) on both fields, and once without."""
    st = proto["study"]
    n = st["n"]
    out = []
    for amp in [0.0, *st["amplitudes"]]:
        extra = (f'initial.state="{base["state"]}"', f"initial.added_noise={amp!r}",
                 f"initial.noise_modes={st['noise_modes']}")  # fmt: skip
        for seed in range(st["seeds"] if amp else 1):
            out.append(spec("noise", "periodic", st["final"], proto["rate"], st["tail"], seed,
                            extra, f"an{amp:g}", l0=st["start"], n0=n))  # fmt: skip
    return out


def added_noise_of(s: dict) -> float:
    """The ``initial.added_noise`` of a spec (0 without)."""
    for item in s["sets"]:
        key, _, value = item.partition("=")
        if key == "initial.added_noise":
            return float(value)
    return 0.0


def waves_table(rows: list[dict], key: str) -> dict:
    """``{str(n): count}`` of the values ``key`` over ``rows`` (None left out), sorted."""
    values = [r[key] for r in rows if r.get(key) is not None]
    return {str(v): values.count(v) for v in sorted(set(values))}


def distributions(runs: list[dict], study: list[dict]) -> dict:
    """The statistics of the seeds: per periodic final length the number of waves at
    the end (and the share of single waves, Wilson 95 %); the number of waves after
    the split over the Fig 4 runs that split; per amplitude of the study the same
    and the split length."""
    from simulate import wilson_interval

    per_length = []
    periodic = [r for r in runs if r["boundary"] == "periodic" and r["status"] == "ok"]
    for L in sorted({r["final_length_over_lambda_lin"] for r in periodic}):
        pts = [r for r in periodic if r["final_length_over_lambda_lin"] == L]
        one = sum(r["n_waves"] == 1 for r in pts)
        per_length.append({
            "final_length_over_lambda_lin": L, "runs": len(pts), "one_wave": one,
            "one_wave_wilson95": list(wilson_interval(one, len(pts))),
            "n_waves": waves_table(pts, "n_waves"),
            "split": sum(r["split"] is not None for r in pts),
            "n_waves_after_split": waves_table([r["split"] or {} for r in pts], "n_waves_after"),
        })  # fmt: skip
    amps = []
    ok = [r for r in study if r["status"] == "ok"]
    for a in sorted({r["added_noise"] for r in ok}):
        pts = [r for r in ok if r["added_noise"] == a]
        Ls = [r["L_split_over_lambda_lin"] for r in pts if r["L_split_over_lambda_lin"]]
        amps.append({
            "added_noise": a, "runs": len(pts), "split": len(Ls),
            "L_split_median": float(np.median(Ls)) if Ls else None,
            "L_split_min": min(Ls, default=None), "L_split_max": max(Ls, default=None),
            "n_waves_after_split": waves_table(pts, "n_waves_after"),
            "n_waves_final": waves_table(pts, "n_waves"),
        })  # fmt: skip
    splits = [r["split"] for r in periodic if r["split"]]
    by_seed: dict[str, dict] = {}
    for r in ok:
        if r["added_noise"]:
            by_seed.setdefault(str(r["seed"]), {})[f"{r['added_noise']:g}"] = r["n_waves_after"]
    small = [{a: n for a, n in v.items() if float(a) <= LINEAR_NOISE} for v in by_seed.values()]
    return {
        "periodic_by_length": per_length,
        "fig4_n_waves_after_split": waves_table(splits, "n_waves_after"),
        "study_by_amplitude": amps,
        "study_by_seed": by_seed,
        "seeds_with_one_count_up_to_linear_noise": sum(len(set(v.values())) == 1 for v in small),
    }


#: The largest added noise the slow-passage law is fitted to (:func:`delay_vs_noise`):
#: with 1e-2 the wave splits 0.2-0.6 λ_lin past L_lim, sooner than the law's linear
#: growth from that level gives (it assumes a small perturbation near L_lim).
LINEAR_NOISE = 1e-3


def delay_vs_noise(study: list[dict], rate: float, period_s: float) -> dict | None:
    r"""The slow-passage law fitted to the noise study: the delay past L_lim of a
    perturbation of size δ growing at :math:`\sigma'(L-L_{lim})` is
    :math:`\Delta L^2 = (2v/\sigma')\ln(A/\delta)`, so :math:`\Delta L^2` is linear in
    :math:`\ln\delta` with slope :math:`-2v/\sigma'`.

    Least squares of (L_split − L_lim)² on ln δ over the runs with
    0 < δ <= :data:`LINEAR_NOISE` (``rate`` in λ_lin per period of ``period_s``);
    returns the slope, ``sigma_prime_per_s_per_lambda`` = −2v/slope and its
    standard error (propagated from the slope's), or None with fewer than three
    runs at two amplitudes.
    """
    pts = [
        (r["added_noise"], r["L_split_over_lambda_lin"])
        for r in study
        if r["status"] == "ok" and r["L_split_over_lambda_lin"]
        and 0 < r["added_noise"] <= LINEAR_NOISE
    ]  # fmt: skip
    if len(pts) < 3 or len({a for a, _ in pts}) < 2:
        return None
    delta, L = np.array(pts).T
    x, y = np.log(delta), (L - L_LIM_CONTINUATION) ** 2
    A = np.stack([np.ones_like(x), x], axis=1)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    dof = len(x) - 2
    s2 = float(np.sum((y - A @ coef) ** 2) / dof) if dof > 0 else float("nan")
    se = float(np.sqrt(s2 * np.linalg.inv(A.T @ A)[1, 1]))
    v = rate / period_s  # λ_lin per second
    sigma = -2 * v / coef[1]
    return {
        "runs": len(x),
        "slope_per_ln_noise": float(coef[1]),
        "slope_se": se,
        "sigma_prime_per_s_per_lambda": float(sigma),
        "sigma_prime_se": float(abs(sigma) * se / abs(coef[1])),
        "largest_noise": LINEAR_NOISE,
    }


def study_row(rec: dict) -> dict:
    """The figure JSON's entry of one noise-study run."""
    s, split = rec["spec"], rec.get("split") or {}
    return {
        "name": s["name"],
        "seed": s["seed"],
        "added_noise": added_noise_of(s),
        "start_length_over_lambda_lin": float(next(x for x in s["sets"] if x.startswith(
            "tube.length=")).partition("=")[2]),
        "final_length_over_lambda_lin": s["final"],
        "status": rec["status"],
        "message": rec.get("message"),
        "L_split_over_lambda_lin": split.get("L_split_over_lambda_lin"),
        "first_mode_after": split.get("first_mode"),
        "n_waves_after": split.get("n_waves_after"),
        "n_waves": rec.get("n_waves"),
        "wave_size_over_lambda_lin": rec.get("wave_size_over_lambda_lin"),
        "wall_s": rec.get("wall_s"),
    }  # fmt: skip


def plot_noise_study(ax, data: dict) -> None:
    """Panel D: the number of waves after the split against the noise added to the
    saved wave (marker area: the share of that amplitude's runs), and the Fig 4
    runs' own splits beside it."""
    study = [r for r in data.get("noise_study", []) if r["status"] == "ok"]
    st = data["protocol"].get("study", {})
    floor = min([r["added_noise"] for r in study if r["added_noise"]] or [1e-5]) / 10
    for d in data.get("statistics", {}).get("study_by_amplitude", []):
        x = d["added_noise"] or floor
        for n, count in d["n_waves_after_split"].items():
            ax.scatter(x, int(n), s=240 * count / d["runs"], color="C0", alpha=0.7)
            ax.annotate(str(count), (x, int(n)), fontsize=7, xytext=(6, -3),
                        textcoords="offset points")  # fmt: skip
    fig4 = data.get("statistics", {}).get("fig4_n_waves_after_split", {})
    total = sum(fig4.values())
    for n, count in fig4.items():
        ax.scatter(floor / 10, int(n), s=240 * count / total, color="C3", marker="s", alpha=0.7)
        ax.annotate(str(count), (floor / 10, int(n)), fontsize=7, xytext=(6, -3),
                    textcoords="offset points")  # fmt: skip
    ax.set_xscale("log")
    ticks = [floor / 10, floor] + sorted({r["added_noise"] for r in study if r["added_noise"]})
    ax.set_xticks(ticks)
    ax.set_xticklabels(["Fig 4\n(A)", "none"] + [f"{t:g}" for t in ticks[2:]], fontsize=7)
    ax.set_xlabel(
        f"noise added on ε and c to the wave at {st.get('start', '?')} λ_lin [standard deviation]"
    )
    ax.set_ylabel("waves after the split")
    ax.set_title(
        f"D  grown on from {st.get('start', '?')} to {st.get('final', '?')} λ_lin "
        "(number: runs; red: the Fig 4 runs of A)",
        fontsize=9,
    )
