r"""The nonlinear phase diagram (issue 14 §1): which pattern the simulations reach, where.

What it shows
    The plane of Fig 1B, α (moved by ``eps_sigma``) against β (moved by
    ``eps_c``), every other parameter at the paper's value, on a grid of
    32 x 32 points over the figure's window (α from -1 to 3, β from 0.1 to 15),
    8 seeds per point.  At each point a periodic tube of length 2 λ_f, where
    λ_f is the wavelength of the fastest-growing kept mode (λ ≥ 10 a*, the
    modes Fig 1B classifies by; 2 λ_lin of the paper's point where none grows),
    is started from noise 0.01 on its kept modes and run for 200 periods of
    that mode (2·10⁴ s where it is not oscillatory).  Top left: the dominant
    outcome as colour, its share as shade (pale: a split vote); the outcomes
    are ``decayed`` (back to uniform), ``stationary`` (a pattern that does not
    move) and the Fig 3 classes (:func:`simulate.runs.analysis.classify_outcome`),
    and ``failed`` for a run that stopped (a radius through zero).  The other
    panels: the median wave size over λ_f, the median max|ε| and the median
    oscillating flux of the runs that did not decay (white: all decayed).  Over
    each: the linear boundaries of Fig 1B (grey, from the exact dispersion
    relation) and the paper's α = 1 and β = 1 + α² (black).

Runs
    Finite volumes, ``n = 128`` at every point (64 points per λ_f on the
    oscillatory points: one compiled program for the whole map), the
    regularisation cut at the lubrication limit (``cutoff_fraction`` set so that
    the kept modes are λ ≥ 10 a*, the modes λ_f is chosen from; where the model
    has no stationary short-wave band, α ≤ 0, nothing is cut and nothing
    grows).  The runs go through :func:`simulate.runs.jobs.run_batch` (the sweep
    machinery): the eight seeds of a point are integrated together as one
    batch, the points are spread over the workers, each run's summary is stored
    in ``DIR/index.json`` as it ends (``--store summary``: no frames), and a
    killed map restarts where it stopped.  Each run in the JSON has its full
    scene as ``simulate run`` records it, so any point can be rerun.

Command
    ``nice -n 10 python figures/nonlinear_phase_diagram.py [--grid 32] [--seeds 8]
    [--workers 2 | --scheduler ADDRESS] [--runs DIR]`` runs the map into
    ``runs/nonlinear_phase_diagram`` and writes ``nonlinear_phase_diagram.png``,
    ``.pdf`` and ``.json`` beside this script; ``--plot-only`` redraws from the
    JSON; ``--quick`` (4 x 4 points, 2 seeds, 10 periods, ``n = 32``) checks the
    plumbing for the tests.

Runtime
    See ``docs/figures.md``, *The nonlinear phase diagram* (the measured rate,
    runs per second, and the wall time of the map); ``--quick``: about 20 s.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from figure_cli import data_path, figure_parser, require_data, write_data  # noqa: E402

#: Fig 1B's window (stability.phase_diagram.compute's defaults).
ALPHA_RANGE = (-1.0, 3.0)
BETA_RANGE = (0.1, 15.0)
#: Linear periods per run where the fastest kept mode is oscillatory, and the
#: fixed run length where it is not [s] (the issue's 200 periods and 2e4 s).
PERIODS = 200.0
STILL_S = 2e4
#: At most this long [s]: 200 periods diverge where the fastest mode's frequency
#: falls to zero (on the 32 x 32 grid the longest period is 453 s, so it never binds).
MAX_T_END_S = 2e5
#: Grid points at every point of the map: one program for all.
N = 128
#: Save interval: a tenth of the period, or 1/511 of a run without one.  The
#: summary's window is then the whole run, 512 frames, whose periodogram
#: (padded x16: a power of two) is a fast FFT; 601 frames (the scenes' default
#: 600 intervals, 601 is prime) took 0.5 s of a 1 s batch of eight.
FRAMES_PER_PERIOD = 10
STILL_FRAMES = 511


@dataclass(frozen=True)
class LinearPoint:
    """One point of the map and what the dispersion relation says there (SI).

    ``kind`` is the fastest-growing mode's among λ ≥ 10 a*: ``"oscillatory"``,
    ``"stationary"`` or ``"none"`` (nothing grows); ``lambda_f_m`` its wavelength
    (None for ``"none"``), ``growth_per_s`` its growth rate, ``period_s`` its
    period (oscillatory only).  ``length_m``, ``t_end_s``, ``save_every_s``,
    ``noise_modes`` and ``cutoff_fraction`` (None: no cut) make its scene.
    """

    alpha: float
    beta: float
    eps_sigma: float
    eps_c: float
    kind: str
    lambda_f_m: float | None
    growth_per_s: float
    period_s: float | None
    length_m: float
    t_end_s: float
    save_every_s: float
    noise_modes: int
    cutoff_fraction: float | None


def axes(grid: int) -> tuple[np.ndarray, np.ndarray]:
    """The α and β values of a ``grid`` x ``grid`` map over Fig 1B's window."""
    return np.linspace(*ALPHA_RANGE, grid), np.linspace(*BETA_RANGE, grid)


def fastest_kept_mode(params) -> tuple[float, complex]:
    """``(k, s)``: the wavenumber [1/m] of the largest Re s over λ ≥ 10 a* and its
    eigenvalue, from the exact dispersion relation (a log grid of 400 points,
    refined by bounded Brent between the neighbours of its best point)."""
    from scipy.optimize import minimize_scalar

    from stability.phase_diagram import LUBRICATION_MIN_WAVELENGTH
    from stability.spectrum import eigenvalues

    a = params.a
    k_max = 2 * math.pi / (LUBRICATION_MIN_WAVELENGTH * a)
    k = np.geomspace(1e-4 / a, k_max, 400)

    def top(kk):
        s = eigenvalues(params, np.atleast_1d(kk))
        return s[np.argmax(s.real, axis=0), np.arange(s.shape[1])]

    s = top(k)
    i = int(np.argmax(s.real))
    if 0 < i < len(k) - 1:
        res = minimize_scalar(
            lambda lk: -float(top(math.exp(lk)).real[0]),
            bounds=(math.log(k[i - 1]), math.log(k[i + 1])),
            method="bounded",
            options={"xatol": 1e-10},
        )
        if -res.fun > s.real[i]:
            return math.exp(res.x), complex(top(math.exp(res.x))[0])
    return float(k[i]), complex(s[i])


def linear_point(alpha: float, beta: float, *, quick: bool = False) -> LinearPoint:
    """The map's point at (α, β): the parameters, λ_f, and the run it gets."""
    from stability.parameters import Parameters
    from stability.phase_diagram import LUBRICATION_MIN_WAVELENGTH, _eps_c, _eps_sigma
    from stability.spectrum import analyse

    paper = Parameters()
    eps_sigma = float(_eps_sigma(paper, np.asarray(alpha)))
    eps_c = float(_eps_c(paper, np.asarray(beta)))
    params = paper.replace(eps_sigma=eps_sigma, eps_c=eps_c)
    k, s = fastest_kept_mode(params)
    if s.real <= 0:
        kind, lam, period = "none", None, None
        length = 2 * analyse(paper).lambda_lin_m
    else:
        kind = "oscillatory" if abs(s.imag) > 0 else "stationary"
        lam = 2 * math.pi / k
        period = 2 * math.pi / abs(s.imag) if kind == "oscillatory" else None
        length = 2 * lam
    periods, still, n = (10.0, 1e3, 32) if quick else (PERIODS, STILL_S, N)
    if period is not None:
        t_end, save = min(periods * period, MAX_T_END_S), period / FRAMES_PER_PERIOD
    else:
        t_end = still
        save = t_end / STILL_FRAMES
    lub = LUBRICATION_MIN_WAVELENGTH * params.a
    kept = int(length / lub * (1 + 1e-12))  # modes m with L/m >= 10 a*
    edge = analyse(params).stationary_band_edge_k_per_m
    return LinearPoint(
        alpha=float(alpha),
        beta=float(beta),
        eps_sigma=eps_sigma,
        eps_c=eps_c,
        kind=kind,
        lambda_f_m=lam,
        growth_per_s=float(s.real),
        period_s=period,
        length_m=length,
        t_end_s=t_end,
        save_every_s=save,
        noise_modes=max(1, min(kept, 32, n // 2 - 1)),
        cutoff_fraction=None if edge is None else 2 * math.pi / lub / edge,
    )


def point_overrides(point: LinearPoint) -> list[str]:
    """The scene overrides of ``point`` (beyond the map's shared ones)."""
    out = [
        f"parameters.eps_sigma={float(point.eps_sigma)!r}",
        f"parameters.eps_c={float(point.eps_c)!r}",
        f"tube.length_m={float(point.length_m)!r}",
        f"run.t_end_s={float(point.t_end_s)!r}",
        f"run.save_every_s={float(point.save_every_s)!r}",
        f"initial.noise_modes={point.noise_modes}",
    ]
    if point.cutoff_fraction is not None:
        out.append(f"numerics.cutoff_fraction={float(point.cutoff_fraction)!r}")
    return out


def shared_overrides(quick: bool) -> list[str]:
    """The overrides every run of the map has, on scene ``fig3`` (each point then
    sets its own ``noise_modes``: these make the shared scene valid)."""
    n = 32 if quick else N
    return [
        'numerics.method="fd"',
        f"numerics.n={n}",
        # the map was computed at the default rtol (fig3.toml has since loosened its own)
        "numerics.rtol=1e-5",
        "initial.noise=0.01",
        f"initial.noise_modes={min(32, n // 2 - 1)}",
    ]


def map_batch(points: list[LinearPoint], seeds: list[int], quick: bool):
    """The :class:`simulate.runs.jobs.Batch` of the map: one job per point and seed,
    named ``point-IIII-seed-SSSSS``; a job's ``values`` are every key its point sets
    (so a resumed map reruns a point whose scene has changed)."""
    from simulate.runs.jobs import Batch, Job, scene_base

    shared = shared_overrides(quick)
    base, source = scene_base("fig3", shared)
    jobs = []
    for i, point in enumerate(points):
        sets = point_overrides(point)
        values = tuple((item.partition("=")[0], _number(item)) for item in sets)
        jobs += [Job(f"point-{i:04d}-seed-{s:05d}", s, tuple(sets), values) for s in seeds]
    alpha = sorted({p.alpha for p in points})
    beta = sorted({p.beta for p in points})
    return Batch("sweep", base, source, tuple(jobs), tuple(shared), {"alpha": alpha, "beta": beta})


def _number(item: str) -> float:
    return float(item.partition("=")[2])


def collect(batch, entries: list[dict], points: list[LinearPoint]) -> list[dict]:
    """Per point: its linear data, the share of each outcome, the medians, its runs."""
    from simulate.runs.analysis import OUTCOMES
    from simulate.scenes.reading import scene_from_dict

    by_run = {e["run"]: e for e in entries}
    jobs: dict[str, list] = {}
    for job in batch.jobs:
        jobs.setdefault(job.run.partition("-seed-")[0], []).append(job)
    out = []
    for i, point in enumerate(points):
        runs = []
        for job in jobs[f"point-{i:04d}"]:
            e = by_run[job.run]
            s = e.get("summary") or {}
            ok = e["status"] == "ok" and s
            size = s.get("wave_size_m") if ok else None
            scene = scene_from_dict(batch.base, batch.source, overrides=batch.job_overrides(job))
            runs.append(
                {
                    "seed": job.seed,
                    "status": e["status"],
                    "message": e.get("message", ""),
                    "pattern": s.get("outcome") if ok else "failed",
                    "wave_size_over_lambda_lin": s.get("wave_size_over_lambda_lin"),
                    "wave_size_over_lambda_f": size / point.lambda_f_m
                    if size and point.lambda_f_m
                    else None,
                    "max_abs_eps": s.get("max_abs_eps"),
                    "osc_flow_m3_per_s": s.get("osc_flow_m3_per_s"),
                    "period_s": s.get("period_s"),
                    "wall_s": e.get("wall_s"),
                    "scene": scene.to_dict(),
                }
            )
        names = [*OUTCOMES, "failed"]
        counts = {name: sum(r["pattern"] == name for r in runs) for name in names}
        dominant = max(names, key=lambda name: counts[name])  # ties: the first in OUTCOMES
        # the medians are the patterns': a decayed run has none (and where there is
        # no linear period its summary's window is the whole run, so its max|eps|
        # is the initial noise's)
        moving = [r for r in runs if r["pattern"] not in ("decayed", "failed")]
        out.append(
            asdict(point)
            | {
                "shares": {name: counts[name] / len(runs) for name in names},
                "dominant": dominant,
                "dominant_share": counts[dominant] / len(runs),
                "median_wave_size_over_lambda_f": _median(
                    r["wave_size_over_lambda_f"] for r in moving
                ),
                "median_max_abs_eps": _median(r["max_abs_eps"] for r in moving),
                "median_osc_flow_m3_per_s": _median(r["osc_flow_m3_per_s"] for r in moving),
                "runs": runs,
            }
        )
    return out


def _median(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(statistics.median(values)) if values else None


def _done(runs_dir: Path) -> set[str]:
    """The runs already ``ok`` in ``runs_dir`` (a resumed map's, not rerun)."""
    import json

    try:
        index = json.loads((Path(runs_dir) / "index.json").read_text())
    except (OSError, ValueError):
        return set()
    return {e["run"] for e in index.get("runs", []) if e.get("status") == "ok"}


def run_map(args) -> dict:
    """Run (or resume) the map of ``args`` and return the figure's data."""
    from simulate.runs.jobs import run_batch
    from simulate.runs.provenance import code_commit, machine

    alpha, beta = axes(args.grid)
    points = [linear_point(a, b, quick=args.quick) for b in beta for a in alpha]
    seeds = list(range(args.seeds))
    batch = map_batch(points, seeds, args.quick)
    runs_dir = args.runs or ROOT / "runs" / (
        "nonlinear_phase_diagram_quick" if args.quick else "nonlinear_phase_diagram"
    )
    info = machine()
    done = _done(runs_dir)
    start = time.perf_counter()
    entries = run_batch(
        batch,
        runs_dir,
        workers=None if args.scheduler else args.workers,
        scheduler=args.scheduler,
        store="summary",
        progress=not args.quiet,
    )
    wall = time.perf_counter() - start
    fresh = [e for e in entries if e["run"] not in done]
    return {
        "grid": args.grid,
        "seeds": seeds,
        "alpha": alpha.tolist(),
        "beta": beta.tolist(),
        "runs_dir": str(runs_dir),
        "shared_overrides": list(batch.overrides),
        "base_scene": batch.source,
        "settings": {
            "periods": 10.0 if args.quick else PERIODS,
            "still_s": 1e3 if args.quick else STILL_S,
            "max_t_end_s": MAX_T_END_S,
            "n": 32 if args.quick else N,
            "noise": 0.01,
            "kept": "lambda >= 10 a*",
        },
        "timing": {
            "wall_s": wall,
            "runs": len(entries),
            "runs_this_session": len(fresh),
            "runs_per_s": len(fresh) / wall if fresh else None,
            "run_wall_s_sum": float(sum(e.get("wall_s") or 0.0 for e in fresh)),
            "workers": args.workers if not args.scheduler else None,
            "scheduler": args.scheduler,
            "machine": info,
            "code": code_commit(),
        },
        "points": collect(batch, entries, points),
    }


# ----------------------------------------------------------------------
# What the map says against the linear theory (docs/figures.md quotes it)
# ----------------------------------------------------------------------
#: The Fig 3 classes that are waves (``other`` is not: no class fits it).
WAVES = ("one-wave", "two-waves", "three-waves", "two-antisymmetric", "two-asymmetric")


def _category(outcome: str) -> str:
    return "wave" if outcome in WAVES else outcome


def summarise(data: dict) -> dict:
    """The map against the linear theory: the outcomes of the runs by the point's
    linear kind; per α, the lowest β where waves dominate against Fig 1B's
    oscillatory boundary and the paper's β = 1 + α²; the wave sizes; the paper's point."""
    from collections import Counter

    from stability.parameters import Parameters
    from stability.phase_diagram import alpha_beta, compute

    points = data["points"]
    out: dict = {"by_linear_kind": {}}
    for kind in ("none", "stationary", "oscillatory"):
        runs = [r for p in points if p["kind"] == kind for r in p["runs"]]
        if not runs:
            continue
        cats = Counter(_category(r["pattern"]) for r in runs)
        out["by_linear_kind"][kind] = {
            "points": sum(p["kind"] == kind for p in points),
            "runs": len(runs),
            "shares": {k: v / len(runs) for k, v in sorted(cats.items())},
            "outcomes": dict(sorted(Counter(r["pattern"] for r in runs).items())),
        }
    # the map's own alpha values (the same linspace), beta every 0.0075
    lin = compute(n_alpha=data["grid"], n_beta=2000, alpha_range=ALPHA_RANGE, beta_range=BETA_RANGE)
    columns = []
    for a in data["alpha"]:
        col = sorted((p for p in points if p["alpha"] == a), key=lambda p: p["beta"])
        j = int(np.argmin(np.abs(lin.alpha - a)))
        osc = np.flatnonzero(lin.region[:, j] == 2)
        waves = [p["beta"] for p in col if _category(p["dominant"]) == "wave"]
        still = [p["beta"] for p in col if p["dominant"] == "stationary"]
        columns.append(
            {
                "alpha": a,
                "linear_oscillatory_from_beta": float(lin.beta[osc[0]]) if osc.size else None,
                "paper_beta": 1 + a * a if a >= 1 else None,
                "waves_dominate_from_beta": min(waves) if waves else None,
                "stationary_dominates_up_to_beta": max(still) if still else None,
            }
        )
    out["columns"] = columns
    sizes: dict = {}
    for kind in ("stationary", "oscillatory"):
        v = np.array(
            [p["median_wave_size_over_lambda_f"] for p in points if p["kind"] == kind] + [np.nan],
            dtype=float,
        )
        v = v[np.isfinite(v)]
        per_run = np.array(
            [
                r["wave_size_over_lambda_f"]
                for p in points
                if p["kind"] == kind
                for r in p["runs"]
                if r["wave_size_over_lambda_f"] is not None
            ]
            + [np.nan]
        )
        per_run = per_run[np.isfinite(per_run)]
        sizes[kind] = {
            "points": int(v.size),
            "median_at_lambda_f": int(np.sum(np.isclose(v, 1.0))),
            "median_at_2_lambda_f": int(np.sum(np.isclose(v, 2.0))),
            "runs": int(per_run.size),
            "run_shares": {
                label: float(np.mean(np.isclose(per_run, x))) if per_run.size else None
                for label, x in (("2/3", 2 / 3), ("1", 1.0), ("2", 2.0))
            },
        }
    out["wave_size_over_lambda_f"] = sizes
    pa, pb = alpha_beta(Parameters())
    span = (ALPHA_RANGE[1] - ALPHA_RANGE[0], BETA_RANGE[1] - BETA_RANGE[0])
    near = min(
        points, key=lambda p: ((p["alpha"] - pa) / span[0]) ** 2 + ((p["beta"] - pb) / span[1]) ** 2
    )
    out["nearest_the_paper_point"] = {
        "alpha": near["alpha"],
        "beta": near["beta"],
        "shares": {k: v for k, v in near["shares"].items() if v},
        "median_wave_size_over_lambda_f": near["median_wave_size_over_lambda_f"],
        "median_max_abs_eps": near["median_max_abs_eps"],
    }
    below = [p for p in points if p["alpha"] < 1 and p["dominant"] == "stationary"]
    out["stationary_below_alpha_1"] = {
        "points": len(below),
        "smallest_alpha": min((p["alpha"] for p in below), default=None),
    }
    return out


# ----------------------------------------------------------------------
# The drawing
# ----------------------------------------------------------------------
#: A colour per outcome (the dominant one's, shaded by its share).
COLOURS = {
    "decayed": "#bdbdbd",
    "stationary": "#3182bd",
    "one-wave": "#e6550d",
    "two-waves": "#31a354",
    "three-waves": "#756bb1",
    "two-antisymmetric": "#fdae6b",
    "two-asymmetric": "#a1d99b",
    "other": "#636363",
    "failed": "#000000",
}


def _overlay(ax, lin) -> None:
    """Fig 1B's linear boundaries (grey, from ``lin``, a
    :class:`stability.phase_diagram.PhaseDiagram`) and the paper's lines and point."""
    from stability.parameters import Parameters
    from stability.phase_diagram import alpha_beta

    ax.contour(lin.alpha, lin.beta, lin.region, levels=[0.5, 1.5], colors="0.35", linewidths=1.2)
    a = np.linspace(max(ALPHA_RANGE[0], 0.0), ALPHA_RANGE[1], 200)
    inside = a >= 1
    ax.plot(a[inside], 1 + a[inside] ** 2, "k-", lw=1.5, label=r"paper: $\beta=1+\alpha^2$")
    ax.axvline(1.0, color="k", ls="--", lw=1.5, label=r"paper: $\alpha=1$")
    pa, pb = alpha_beta(Parameters())
    ax.plot(pa, pb, "*", ms=12, mfc="red", mec="k", ls="none", label="paper's point")
    ax.set_xlim(*ALPHA_RANGE)
    ax.set_ylim(*BETA_RANGE)
    ax.set_xlabel(r"$\alpha$ (via $\epsilon_\sigma$)")
    ax.set_ylabel(r"$\beta$ (via $\epsilon_c$)")


def _field(data: dict, key: str) -> np.ndarray:
    g = data["grid"]
    values = [p[key] if p[key] is not None else np.nan for p in data["points"]]
    return np.array(values, dtype=float).reshape(g, g)


def draw(data: dict):
    """The figure (a matplotlib Figure) from the map's data."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, to_rgb
    from matplotlib.patches import Patch

    from stability.phase_diagram import compute

    g = data["grid"]
    al, be = np.array(data["alpha"]), np.array(data["beta"])
    lin = compute(n_alpha=200, n_beta=200, alpha_range=ALPHA_RANGE, beta_range=BETA_RANGE)
    fig, axs = plt.subplots(2, 2, figsize=(13, 10.5), constrained_layout=True)
    rgb = np.ones((g, g, 3))
    for idx, p in enumerate(data["points"]):
        colour = np.array(to_rgb(COLOURS[p["dominant"]]))
        share = p["dominant_share"]
        rgb[idx // g, idx % g] = 1 - share * (1 - colour)  # a split vote is pale
    ax = axs[0, 0]
    ax.imshow(
        rgb,
        origin="lower",
        aspect="auto",
        extent=(
            al[0] - (al[1] - al[0]) / 2,
            al[-1] + (al[1] - al[0]) / 2,
            be[0] - (be[1] - be[0]) / 2,
            be[-1] + (be[1] - be[0]) / 2,
        ),
        interpolation="nearest",
    )
    _overlay(ax, lin)
    found = sorted({p["dominant"] for p in data["points"]}, key=list(COLOURS).index)
    handles = [Patch(color=COLOURS[n], label=n) for n in found]
    lines, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + lines, fontsize=7, loc="upper left", framealpha=0.9)
    seeds = len(data["seeds"])
    ax.set_title(
        f"dominant outcome of {seeds} seeds (shade: its share); grey: Fig 1B's linear boundaries",
        fontsize=9,
    )
    panels = [
        (axs[0, 1], "median_wave_size_over_lambda_f", "median wave size / λ_f", None, "viridis"),
        (axs[1, 0], "median_max_abs_eps", "median max|ε|", "log", "magma"),
        (axs[1, 1], "median_osc_flow_m3_per_s", "median oscillating flux [m³/s]", "log", "cividis"),
    ]
    for ax, key, label, scale, cmap in panels:
        z = _field(data, key)
        norm = None
        if scale == "log":
            positive = z[np.isfinite(z) & (z > 0)]
            if positive.size:
                norm = LogNorm(vmin=max(positive.min(), positive.max() * 1e-8), vmax=positive.max())
            z = np.where(z > 0, z, np.nan)
        mesh = ax.pcolormesh(al, be, z, shading="nearest", cmap=cmap, norm=norm, rasterized=True)
        fig.colorbar(mesh, ax=ax, label=label)
        _overlay(ax, lin)
        ax.set_title(label, fontsize=9)
    t = data["timing"]
    fig.suptitle(
        f"Nonlinear phase diagram: {g} x {g} points, {seeds} seeds, periodic tube of 2 λ_f, "
        f"noise 0.01, {data['settings']['periods']:g} periods "
        f"({data['settings']['still_s']:g} s without an oscillatory mode); "
        f"{t['runs']} runs",
        fontsize=10,
    )
    return fig


def plot(data: dict, path: Path) -> list[Path]:
    """Write the figure to ``path`` and the other of PNG/PDF beside it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = draw(data)
    paths = []
    for suffix in (".png", ".pdf"):
        target = path.with_suffix(suffix)
        fig.savefig(target, dpi=130)
        paths.append(target)
    plt.close(fig)
    return paths


def main(argv: list[str] | None = None) -> int:
    """Run the map (or resume it), write its JSON, draw it."""
    from figure_cli import positive_int

    parser = figure_parser(
        __doc__,
        HERE / "nonlinear_phase_diagram.png",
        quick="4 x 4 points, 2 seeds, 10 periods, n = 32: the plumbing, for the tests",
        runs="the map's run directory (default runs/nonlinear_phase_diagram)",
        workers=True,
        scheduler=True,
    )
    parser.add_argument("--grid", type=positive_int, default=None, help="points per axis (32)")
    parser.add_argument("--seeds", type=positive_int, default=None, help="seeds per point (8)")
    args = parser.parse_args(argv)
    args.grid = args.grid or (4 if args.quick else 32)
    args.seeds = args.seeds or (2 if args.quick else 8)
    out = data_path(args.output)
    if args.plot_only:
        data = require_data(out)
        if "summary" not in data:  # a map written before the summary was kept
            data["summary"] = summarise(data)
            write_data(out, data, indent=None)
    else:
        from simulate.runs.store import EnsembleError
        from simulate.scenes.reading import SceneError

        try:
            data = run_map(args)
        except (EnsembleError, SceneError, OSError) as exc:
            print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
            return 2
        data["summary"] = summarise(data)
        write_data(out, data, indent=None)
    paths = plot(data, Path(args.output))
    t = data["timing"]
    print(
        f"wrote {', '.join(map(str, [*paths, out]))}; {t['runs']} runs, "
        f"{t['wall_s']:.1f} s this session"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
