r"""Grid refinement of the saturated patterns, with and without the cut-off regularisation.

What it shows
    The linear theory has a stationary short-wave band: for wavelengths below
    0.258 mm (:math:`k>k_c=2.44\times10^4` /m) a real eigenvalue is positive and
    :math:`\operatorname{Re}s\to(\sigma_0/\epsilon_\sigma-E)/\eta=0.0208` /s as
    :math:`k\to\infty`.  A grid that represents such wavenumbers (second-order
    finite volumes: :math:`k_\mathrm{eff}\le2/\Delta z`; the de-aliased spectral
    grid: :math:`k\le2\pi(n/3)/L`) grows them.  For each scene, method, grid
    size ``n``, regularisation (``resolve``: the raw model; ``cutoff``: every
    wavenumber above ``cutoff_fraction`` x :math:`k_c` projected out) and seed
    the script runs 60 linear periods and records the observables of
    :meth:`simulate.run.RunResult.summary` (wave size, Fig 3 pattern class,
    max|ε| over the last ten periods, period, net and oscillating flux) plus a
    finer period (Hann-windowed, zero-padded periodogram of the last 30 periods,
    peak refined by a parabola: resolution ~0.1 s instead of the summary's
    ~1.2 s bins).

    Runs: the Fig 3 scene (periodic, L = 2 λ_lin) with finite volumes at
    n = 128, 256, 512 (both modes) and 1024 (cut-off), spectral at n = 128, 256
    (both modes) and 192 (cut-off); the Fig 2 closed scene (L = 3 λ_lin,
    the Methods' closed ends) and the same tube sealed, finite volumes at
    n = 128, 256, 512 (both modes); ``cutoff_fraction`` 0.5 and 2 at n = 512
    (finite volumes, Fig 3).  Seeds 0, 1, 2 everywhere (noise on 32 fixed
    Fourier/sine/cosine modes, so one seed is one physical initial field at
    every n).

    The figure (``regularisation.png``): wave size, max|ε|, period and
    oscillating flux against n for both modes; the deviation of each
    observable from the converged reference (spectral n = 256, cut-off) against
    n; the spatial power spectrum of the saturated states; and kymographs of ε
    for the Fig 3 scene at n = 256 (finite volumes), ``resolve`` against
    ``cutoff``.  The tables printed at the end (Markdown) are the ones in
    ``docs/numerics.md``.

Command
    ``python figures/regularisation.py`` runs everything (two worker
    processes) and writes ``regularisation.json`` (every run),
    ``regularisation_kymographs.npz`` (the two kymographs) and
    ``regularisation.png`` next to this script; ``--plot-only`` redraws from
    those files; ``--quick`` is a small version of everything (n = 96, 128;
    one seed; 12 periods; n > 64 since the noise lives on 32 modes) for tests;
    ``--out DIR`` writes elsewhere; ``--workers N`` (default 2).

Runtime
    About 10 minutes on two cores (2 workers, 78 runs; measured 584 s on a
    shared machine); ``--quick`` about 8 s; ``--plot-only`` about 3 s.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from simulate.provenance import machine  # noqa: E402

HERE = Path(__file__).resolve().parent

#: Observables compared across grids (keys of a run record).
OBSERVABLES = ("wave_size_over_lambda_lin", "max_abs_eps", "period_fine_s", "osc_flow_m3_per_s")


# ----------------------------------------------------------------------
# The runs
# ----------------------------------------------------------------------
def _job(
    scene: str,
    boundary: str,
    method: str,
    n: int,
    reg: str,
    seed: int,
    fraction: float = 1.0,
    periods: float = 60.0,
    kymograph: bool = False,
) -> dict:
    return {
        "scene": scene,
        "boundary": boundary,
        "method": method,
        "n": n,
        "regularisation": reg,
        "cutoff_fraction": fraction,
        "seed": seed,
        "periods": periods,
        "kymograph": kymograph,
    }


def jobs(quick: bool = False) -> list[dict]:
    """Every run of the study (a list of job dicts)."""
    if quick:
        P, seeds = 12.0, (0,)
        fig3_fd, fig3_sp, fig3_cut_only, bounded = (96, 128), (96,), (), (96,)
        fractions, n_frac, kymo_n = (0.5, 2.0), 128, 128
    else:
        P, seeds = 60.0, (0, 1, 2)
        fig3_fd, fig3_sp, bounded = (128, 256, 512), (128, 256), (128, 256, 512)
        fig3_cut_only = (("fd", 1024), ("spectral", 192))
        fractions, n_frac, kymo_n = (0.5, 2.0), 512, 256
    out = []
    for seed in seeds:
        for reg in ("resolve", "cutoff"):
            for n in fig3_fd:
                kymo = seed == 0 and n == kymo_n
                out.append(_job("fig3", "periodic", "fd", n, reg, seed, periods=P, kymograph=kymo))
            for n in fig3_sp:
                out.append(_job("fig3", "periodic", "spectral", n, reg, seed, periods=P))
            for boundary in ("closed", "sealed"):
                for n in bounded:
                    out.append(_job("fig2_closed", boundary, "fd", n, reg, seed, periods=P))
        for method, n in fig3_cut_only:
            out.append(_job("fig3", "periodic", method, n, "cutoff", seed, periods=P))
        for fraction in fractions:
            out.append(_job("fig3", "periodic", "fd", n_frac, "cutoff", seed, fraction, periods=P))
    return out


def _cost(job: dict) -> float:
    """Rough relative cost, to start the expensive runs first."""
    n = job["n"] * (1.5 if job["scene"] == "fig2_closed" else 1.0)
    per = 3.0 if job["method"] == "spectral" else 1.0
    return per * n ** (1.3 if job["regularisation"] == "resolve" else 1.0) * job["periods"]


def overrides(job: dict) -> list[str]:
    return [
        f'tube.boundary="{job["boundary"]}"',
        f'numerics.method="{job["method"]}"',
        f"numerics.n={job['n']}",
        f'numerics.regularisation="{job["regularisation"]}"',
        f"numerics.cutoff_fraction={job['cutoff_fraction']}",
        f"initial.seed={job['seed']}",
        f"run.periods={job['periods']}",
    ]


def spatial_psd(eps: np.ndarray, periodic: bool) -> list[float]:
    """Mean spatial power spectrum of frames ``eps`` ``(n_t, N)`` (mode numbers of L)."""
    x = eps - eps.mean(axis=-1, keepdims=True)
    if not periodic:  # odd extension about both ends: the closed/sealed tube as a period 2L
        x = np.concatenate([x, -x[:, -2:0:-1]], axis=-1)
    psd = (np.abs(np.fft.rfft(x, axis=-1)) ** 2).mean(axis=0) / x.shape[-1] ** 2
    return [float(v) for v in psd]


def run_job(job: dict) -> dict:
    """Run one job; the record holds the job, the summary and the extras."""
    from simulate.analysis import dominant_period
    from simulate.run import RunFailed, run
    from simulate.scene import load_scene

    scene = load_scene(job["scene"], overrides(job))
    start = time.perf_counter()
    try:
        result = run(scene)
    except RunFailed as exc:
        result = exc.result
    wall = time.perf_counter() - start
    record = dict(job)
    try:
        summary = result.summary()
    except ValueError as exc:  # no finite frame at all
        summary = {"status": result.status, "message": f"{result.message}; summary: {exc}"}
    record.update({k: v for k, v in summary.items()})
    record["wall_s"] = wall
    ok = np.all(np.isfinite(result.eps), axis=1)
    eps = result.eps[ok]
    dt = result.t[1] - result.t[0]
    period = scene.period_s
    record["lambda_lin_m"] = scene.lambda_lin_m
    record["k_cut_per_m"] = (
        None
        if job["regularisation"] == "resolve"
        else job["cutoff_fraction"] * scene.band_edge_k_per_m
    )
    record["period_fine_s"] = (
        dominant_period(eps[-int(round(30 * period / dt)) :], dt) if len(eps) > 20 else None
    )
    last = eps[-int(round(10 * period / dt)) - 1 :]
    record["min_eps"] = float(last.min()) if len(last) else None
    if job["seed"] == 0:
        record["psd"] = spatial_psd(last, job["boundary"] == "periodic")
    if job["kymograph"]:
        record["_kymo"] = {
            "t": result.t[::2],
            "z": result.z,
            "eps": result.eps[::2].astype(np.float32),
        }
    return record


def run_all(job_list: list[dict], workers: int) -> list[dict]:
    order = sorted(range(len(job_list)), key=lambda i: -_cost(job_list[i]))
    records: list[dict | None] = [None] * len(job_list)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {i: pool.submit(run_job, job_list[i]) for i in order}
        for done, i in enumerate(order, 1):
            records[i] = futures[i].result()
            r = records[i]
            print(
                f"[{done:3d}/{len(order)}] {r['scene']:11s} {r['boundary']:8s} {r['method']:8s} "
                f"n={r['n']:4d} {r['regularisation']:7s} f={r['cutoff_fraction']:g} "
                f"seed={r['seed']} "
                f"{r.get('pattern') or '-':17s} size={_fmt(r.get('wave_size_over_lambda_lin'))} "
                f"max|eps|={_fmt(r.get('max_abs_eps'))} T={_fmt(r.get('period_fine_s'))} "
                f"({r['wall_s']:.1f} s)",
                flush=True,
            )
    return records  # type: ignore[return-value]


def _fmt(v, digits: int = 4) -> str:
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
        sizes = ", ".join(_fmt(r.get("wave_size_over_lambda_lin"), 3) for r in rs)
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
                f"{_fmt(r.get('wave_size_over_lambda_lin'), 3)} vs "
                f"{_fmt(b.get('wave_size_over_lambda_lin'), 3)} | "
                f"{_fmt(r.get('max_abs_eps'))} vs {_fmt(b.get('max_abs_eps'))} | "
                f"{_fmt(r.get('period_fine_s'))} vs {_fmt(b.get('period_fine_s'))} | "
                f"{_fmt(r.get('osc_flow_m3_per_s'), 3)} vs {_fmt(b.get('osc_flow_m3_per_s'), 3)} | "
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


# ----------------------------------------------------------------------
def _split_kymographs(records: list[dict]) -> dict:
    kymo = {}
    for r in records:
        k = r.pop("_kymo", None)
        if k is not None:
            kymo[r["regularisation"]] = dict(k, n=r["n"])
    return kymo


def save_kymographs(kymo: dict, path: Path) -> None:
    arrays = {}
    for reg, k in kymo.items():
        for name in ("t", "z", "eps"):
            arrays[f"{reg}_{name}"] = k[name]
        arrays[f"{reg}_n"] = np.array(k["n"])
    np.savez_compressed(path, **arrays)


def load_kymographs(path: Path) -> dict:
    if not path.exists():
        return {}
    data = np.load(path)
    regs = {name.split("_", 1)[0] for name in data.files}
    return {
        reg: {
            "t": data[f"{reg}_t"],
            "z": data[f"{reg}_z"],
            "eps": data[f"{reg}_eps"],
            "n": int(data[f"{reg}_n"]),
        }
        for reg in regs
    }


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


def main(argv: list[str] | None = None) -> int:
    """Run the study (or redraw it) and write the JSON, the kymographs and the PNG."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument(
        "--quick", action="store_true", help="a small version (n = 96, 128; 12 periods)"
    )
    parser.add_argument(
        "--plot-only", action="store_true", help="redraw from the JSON and the .npz"
    )
    parser.add_argument("--out", type=Path, default=HERE, help="directory for the outputs")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    stem = "regularisation_quick" if args.quick else "regularisation"
    json_path = args.out / f"{stem}.json"
    kymo_path = args.out / f"{stem}_kymographs.npz"
    png_path = args.out / f"{stem}.png"
    if args.plot_only:
        records = json.loads(json_path.read_text())["runs"]
        kymo = load_kymographs(kymo_path)
    else:
        start = time.perf_counter()
        records = run_all(jobs(args.quick), args.workers)
        kymo = _split_kymographs(records)
        meta = machine() | {
            "wall_s": time.perf_counter() - start,
            "workers": args.workers,
            "command": "python figures/regularisation.py" + (" --quick" if args.quick else ""),
        }
        json_path.write_text(
            json.dumps({"meta": meta, "runs": records}, indent=1, default=_json_default)
        )
        save_kymographs(kymo, kymo_path)
        print(f"wrote {json_path} and {kymo_path} ({meta['wall_s']:.0f} s)")
    plot(records, kymo, png_path)
    print(report(records))
    print(f"wrote {png_path}")
    return 0


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


if __name__ == "__main__":
    raise SystemExit(main())
