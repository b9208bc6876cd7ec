"""Tables and the figure of the regularisation study, from its records.

Read by ``figures/regularisation.py`` (which runs the study); kept apart so
that the running script stays one idea long.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: Observables compared across grids (keys of a run record).
OBSERVABLES = ("wave_size_over_lambda_lin", "max_abs_eps", "period_fine_s", "osc_flow_m3_per_s")


def fmt(v, digits: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


# ----------------------------------------------------------------------
# Reading the results
# ----------------------------------------------------------------------
def _key(r: dict) -> tuple:
    return (
        r["scene"],
        r["boundary"],
        r["method"],
        r["n"],
        r["regularisation"],
        r["cutoff_fraction"],
    )


def groups(records: list[dict]) -> dict[tuple, list[dict]]:
    out: dict[tuple, list[dict]] = {}
    for r in records:
        out.setdefault(_key(r), []).append(r)
    for v in out.values():
        v.sort(key=lambda r: r["seed"])
    return dict(
        sorted(
            out.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2], kv[0][4], kv[0][5], kv[0][3])
        )
    )


def _values(rs: list[dict], key: str) -> list[float]:
    return [r[key] for r in rs if r.get(key) is not None]


def _stat(rs: list[dict], key: str, digits: int = 4) -> str:
    v = _values(rs, key)
    if not v:
        return "-"
    if len(v) == 1:
        return f"{v[0]:.{digits}g}"
    return f"{np.mean(v):.{digits}g} ± {np.std(v):.1g}"


def table_refinement(records: list[dict]) -> str:
    """Markdown: one row per (scene, ends, method, n, mode, fraction), seeds pooled."""
    rows = [
        "| scene | ends | method | n | regularisation | patterns (seeds) | wave size / λ_lin | "
        "max\\|ε\\| | period [s] | osc. flux [m³/s] | net flux [m³/s] | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (scene, boundary, method, n, reg, frac), rs in groups(records).items():
        mode = reg if reg == "resolve" else f"cutoff x{frac:g}"
        pats = ", ".join((r.get("pattern") or "-") for r in rs) if boundary == "periodic" else "-"
        sizes = ", ".join(fmt(r.get("wave_size_over_lambda_lin"), 3) for r in rs)
        status = ", ".join(sorted({r.get("status", "?") for r in rs}))
        rows.append(
            f"| {scene} | {boundary} | {method} | {n} | {mode} | {pats} | {sizes} | "
            f"{_stat(rs, 'max_abs_eps')} | {_stat(rs, 'period_fine_s')} | "
            f"{_stat(rs, 'osc_flow_m3_per_s', 3)} | {_stat(rs, 'net_flow_m3_per_s', 2)} | "
            f"{status} |"
        )
    return "\n".join(rows)


def _find(records: list[dict], **sel) -> list[dict]:
    return sorted(
        (r for r in records if all(r.get(k) == v for k, v in sel.items())), key=lambda r: r["seed"]
    )


def _rel(a, b) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return abs(a - b) / abs(b)


def table_cutoff_effect(records: list[dict]) -> str:
    """Markdown: how much the observables move with the cut-off where the grid does not reach
    the band (n = 128 FD and spectral: cutoff vs resolve) and with ``cutoff_fraction`` at the
    finest FD grid of the fraction study (0.5 and 2 vs 1)."""
    rows = [
        "| comparison | seed | pattern | wave size / λ_lin | max\\|ε\\| | period [s] | osc. flux "
        "| rel. change max\\|ε\\| | rel. change period | rel. change osc. flux |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    fig3 = _find(records, scene="fig3")
    n_min = min((r["n"] for r in fig3 if r["method"] == "fd"), default=None)
    comparisons = []
    for method in ("fd", "spectral"):
        ns = sorted({r["n"] for r in fig3 if r["method"] == method})
        if not ns:
            continue
        n0 = ns[0]
        comparisons.append(
            (
                f"{method} n={n0}: cutoff vs resolve",
                _find(
                    records,
                    scene="fig3",
                    method=method,
                    n=n0,
                    regularisation="cutoff",
                    cutoff_fraction=1.0,
                ),
                _find(records, scene="fig3", method=method, n=n0, regularisation="resolve"),
            )
        )
    fracs = sorted({r["cutoff_fraction"] for r in fig3 if r["cutoff_fraction"] != 1.0})
    n_frac = max((r["n"] for r in fig3 if r["cutoff_fraction"] != 1.0), default=n_min)
    for f in fracs:
        comparisons.append(
            (
                f"fd n={n_frac}: cutoff x{f:g} vs x1",
                _find(
                    records,
                    scene="fig3",
                    method="fd",
                    n=n_frac,
                    regularisation="cutoff",
                    cutoff_fraction=f,
                ),
                _find(
                    records,
                    scene="fig3",
                    method="fd",
                    n=n_frac,
                    regularisation="cutoff",
                    cutoff_fraction=1.0,
                ),
            )
        )
    for label, new, ref in comparisons:
        by_seed = {r["seed"]: r for r in ref}
        for r in new:
            b = by_seed.get(r["seed"])
            if b is None:
                continue
            changes = [
                _rel(r.get(k), b.get(k))
                for k in ("max_abs_eps", "period_fine_s", "osc_flow_m3_per_s")
            ]
            rows.append(
                f"| {label} | {r['seed']} | {r.get('pattern')} vs {b.get('pattern')} | "
                f"{fmt(r.get('wave_size_over_lambda_lin'), 3)} vs "
                f"{fmt(b.get('wave_size_over_lambda_lin'), 3)} | "
                f"{fmt(r.get('max_abs_eps'))} vs {fmt(b.get('max_abs_eps'))} | "
                f"{fmt(r.get('period_fine_s'))} vs {fmt(b.get('period_fine_s'))} | "
                f"{fmt(r.get('osc_flow_m3_per_s'), 3)} vs {fmt(b.get('osc_flow_m3_per_s'), 3)} | "
                + " | ".join("-" if c is None else f"{c:.1e}" for c in changes)
                + " |"
            )
    return "\n".join(rows)


def reference(records: list[dict]) -> dict[int, dict]:
    """Per seed, the finest cut-off run of the Fig 3 scene (spectral if there is one)."""
    cut = _find(records, scene="fig3", regularisation="cutoff", cutoff_fraction=1.0)
    best: dict[int, dict] = {}
    for r in cut:
        rank = (r["method"] == "spectral", r["n"])
        old = best.get(r["seed"])
        if old is None or rank > (old["method"] == "spectral", old["n"]):
            best[r["seed"]] = r
    return best


def convergence(records: list[dict]) -> dict[tuple[str, int], dict[str, list[float]]]:
    """Relative deviation of each observable from :func:`reference`, per (method, n), cut-off."""
    ref = reference(records)
    out: dict[tuple[str, int], dict[str, list[float]]] = {}
    for r in _find(records, scene="fig3", regularisation="cutoff", cutoff_fraction=1.0):
        b = ref.get(r["seed"])
        if b is None or b is r:
            continue
        d = out.setdefault((r["method"], r["n"]), {k: [] for k in OBSERVABLES})
        for k in OBSERVABLES:
            c = _rel(r.get(k), b.get(k))
            if c is not None:
                d[k].append(c)
    return dict(sorted(out.items()))


def table_convergence(records: list[dict]) -> str:
    ref = reference(records)
    if not ref:
        return "(no reference)"
    r0 = next(iter(ref.values()))
    rows = [
        f"Reference: {r0['method']} n = {r0['n']}, cutoff (per seed). "
        "Largest relative deviation over the seeds:",
        "",
        "| method | n | wave size | max\\|ε\\| | period | osc. flux |",
        "|---|---|---|---|---|---|",
    ]
    for (method, n), d in convergence(records).items():
        cells = ["-" if not d[k] else f"{max(d[k]):.1e}" for k in OBSERVABLES]
        rows.append(f"| {method} | {n} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


# ----------------------------------------------------------------------
# The figure
# ----------------------------------------------------------------------
STYLE = {
    ("fd", "resolve"): dict(color="tab:red", marker="o", ls="--"),
    ("fd", "cutoff"): dict(color="tab:blue", marker="o", ls="-"),
    ("spectral", "resolve"): dict(color="tab:orange", marker="s", ls="--"),
    ("spectral", "cutoff"): dict(color="tab:cyan", marker="s", ls="-"),
}


def plot(records: list[dict], kymo: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(15, 12), layout="constrained")
    top, middle, bottom = fig.subfigures(3, 1, height_ratios=[1, 1, 1.1])
    top_axes = top.subplots(1, 4)
    mid_axes = middle.subplots(1, 2)
    bottom_axes = bottom.subplots(1, 2)
    panels = [
        ("wave_size_over_lambda_lin", "wave size / λ_lin", True),
        ("max_abs_eps", "max |ε| (last 10 periods)", False),
        ("period_fine_s", "period [s] (frozen runs left out)", False),
        ("osc_flow_m3_per_s", "oscillating flux [m³/s]", True),
    ]
    scenes = [
        ("fig3", "periodic", "Fig 3, periodic, L = 2 λ_lin"),
        ("fig2_closed", "closed", "closed, L = 3 λ_lin"),
        ("fig2_closed", "sealed", "sealed, L = 3 λ_lin"),
    ]
    markers = {"periodic": 1.0, "closed": 0.97, "sealed": 1.03}
    frozen = 2 * float(np.median(_values(records, "period_fine_s") or [np.inf]))
    for col, (key, label, logy) in enumerate(panels):
        ax = top_axes[col]
        for scene, boundary, _title in scenes:
            for (method, reg), st in STYLE.items():
                rs = _find(
                    records,
                    scene=scene,
                    boundary=boundary,
                    method=method,
                    regularisation=reg,
                    cutoff_fraction=1.0,
                )
                if not rs:
                    continue
                ns = sorted({r["n"] for r in rs})
                vals = [_values([r for r in rs if r["n"] == n], key) for n in ns]
                if key == "period_fine_s":  # a frozen pattern has no period (PSD peak at f -> 0)
                    vals = [[v for v in vs if v < frozen] for vs in vals]
                keep = [i for i, v in enumerate(vals) if v]
                if not keep:
                    continue
                x = np.array([ns[i] for i in keep], float) * markers[boundary]
                mean = np.array([np.mean(vals[i]) for i in keep])
                lo = mean - np.array([np.min(vals[i]) for i in keep])
                hi = np.array([np.max(vals[i]) for i in keep]) - mean
                kw = dict(st)
                kw["alpha"] = 1.0 if boundary == "periodic" else 0.55
                kw["mfc"] = kw["color"] if boundary != "sealed" else "white"
                lab = f"{method} {reg}" + ("" if boundary == "periodic" else f" ({boundary})")
                ax.errorbar(x, mean, yerr=[lo, hi], capsize=2, label=lab, ms=4, **kw)
        ax.set_xscale("log", base=2)
        if logy:
            ax.set_yscale("log")
        ax.set_xlabel("n")
        ax.set_title(label, fontsize=10)
        if col == 0:
            ax.legend(fontsize=6, ncol=2)
    top.suptitle(
        "observables against n (mean over seeds, bars min-max); filled: Fig 3 periodic, "
        "faint: closed, open: sealed (L = 3 λ_lin)",
        fontsize=9,
    )

    # Convergence under cut-off.
    ax = mid_axes[0]
    conv = convergence(records)
    names = {
        "wave_size_over_lambda_lin": "wave size",
        "max_abs_eps": "max|ε|",
        "period_fine_s": "period",
        "osc_flow_m3_per_s": "osc. flux",
    }
    colors = dict(zip(OBSERVABLES, ["k", "tab:blue", "tab:green", "tab:purple"], strict=True))
    for method, mk in (("fd", "o-"), ("spectral", "s--")):
        ns = sorted(n for (m, n) in conv if m == method)
        for k in OBSERVABLES:
            y = [max(conv[(method, n)][k]) if conv[(method, n)][k] else np.nan for n in ns]
            y = np.maximum(y, 1e-7)
            if ns:
                ax.plot(ns, y, mk, color=colors[k], label=f"{names[k]} ({method})", ms=4)
    ns = np.array([128, 1024])
    ax.plot(ns, 2e-2 * (ns / 128.0) ** -2, ":", color="gray", label="n⁻²")
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("n")
    ax.set_ylabel("max over seeds of |obs − ref| / |ref|")
    ref = reference(records)
    if ref:
        r0 = next(iter(ref.values()))
        ax.set_title(
            f"cut-off: deviation from {r0['method']} n = {r0['n']}, Fig 3 scene (1e-7: equal)",
            fontsize=10,
        )
    ax.legend(fontsize=6, ncol=3)

    # Spatial spectra of the saturated states (seed 0).
    ax = mid_axes[1]
    for r in _find(records, scene="fig3", seed=0, cutoff_fraction=1.0):
        if "psd" not in r:
            continue
        psd = np.asarray(r["psd"])
        m = np.arange(len(psd))
        k = 2 * math.pi * m / (2 * r["lambda_lin_m"])
        st = STYLE[(r["method"], r["regularisation"])]
        lw = 0.6 + 0.4 * math.log2(r["n"] / 64)
        ax.semilogy(
            k[1:],
            psd[1:] + 1e-30,
            color=st["color"],
            ls=st["ls"],
            lw=lw * 0.6,
            label=f"{r['method']} n={r['n']} {r['regularisation']}",
        )
    kc = next(
        (r["k_cut_per_m"] for r in records if r.get("k_cut_per_m") and r["cutoff_fraction"] == 1.0),
        None,
    )
    if kc:
        ax.axvline(kc, color="k", lw=0.8)
        ax.text(kc, 1e-3, " band edge k_c", fontsize=7)
    ax.set_ylim(1e-22, 1e-1)
    ax.set_xlabel("k [1/m]")
    ax.set_ylabel("spatial power of ε (last 10 periods)")
    ax.set_title("spatial spectra of the saturated states, Fig 3 scene, seed 0", fontsize=10)
    ax.legend(fontsize=6, ncol=2)

    # Kymographs.
    for col, reg in enumerate(("resolve", "cutoff")):
        ax = bottom_axes[col]
        if reg not in kymo:
            ax.set_axis_off()
            continue
        t, z, eps = kymo[reg]["t"], kymo[reg]["z"], kymo[reg]["eps"]
        lim = float(np.nanmax(np.abs(eps)))
        im = ax.pcolormesh(
            z * 1e3,
            t / 60,
            eps,
            cmap="RdBu_r",
            vmin=-lim,
            vmax=lim,
            shading="auto",
            rasterized=True,
        )
        bottom.colorbar(im, ax=ax, label="ε")
        ax.set_xlabel("z [mm]")
        ax.set_ylabel("t [min]")
        ax.set_title(
            f"ε(z, t), Fig 3 scene, finite volumes n = {kymo[reg]['n']}, {reg}, seed 0", fontsize=10
        )
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def report(records: list[dict]) -> str:
    return "\n\n".join(
        [
            "### Refinement (seeds pooled)",
            table_refinement(records),
            "### Effect of the cut-off",
            table_cutoff_effect(records),
            "### Convergence under the cut-off",
            table_convergence(records),
        ]
    )
