r"""The growing-tube runs behind Figs 4 and S3: one spec per run, run in a process pool,
reduced to a small JSON record per run (``runs/fig4/NAME.json``) so that a rerun resumes.

A record holds the run's summary (:mod:`simulate.runs.analysis`, last ten periods),
flow speeds, and per linear period the length, the dominant mode and the
deviation from a travelling wave (:func:`tw_residual`), from which
:func:`split_of` reads where a single wave splits and into how many.
"""

from __future__ import annotations

import json
import math
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

#: Initial length (λ_lin) and points there.
L0, N0 = 0.2, 8
#: The continuation's L_lim and branch end (docs/travelling_waves.md), λ_lin.
L_LIM_CONTINUATION = 6.254321
BRANCH_END = 8.834396
#: Growth rate of the long-wave instability past L_lim [1/s per λ_lin] (same source).
SIGMA_SLOPE = 1.7e-3
#: Fourier modes in the travelling-wave residual.
RESIDUAL_MODES = 16

TRAVELLING = ("initial.mode=1", "initial.amplitude=0.01", "initial.direction=1")


def rate_final_length(rate: float, l_lim: float = L_LIM_CONTINUATION, cap: float = 9.5) -> float:
    """Where to stop growing for the L_lim runs: past the expected split.

    The delay of a slow passage through an instability whose growth rate rises
    like σ'(L − L_lim) is ΔL = sqrt(2 v ln(A/δ) / σ'); with ln(A/δ) = 30 (from
    round-off to a visible split) 1.5 times that past ``l_lim``, at most ``cap``
    (λ_lin; the rate in λ_lin per period of 98.84 s).
    """
    v = rate / 98.84
    return float(min(cap, l_lim + 1.5 * math.sqrt(2 * v * 30 / SIGMA_SLOPE)))


def spec(
    kind: str,
    boundary: str,
    final: float,
    rate: float,
    tail: float,
    seed: int,
    extra: tuple[str, ...] = (),
    tag: str = "",
    l0: float = L0,
    n0: int = N0,
) -> dict:
    """One run: its name, scene and overrides (lengths in λ_lin, times in periods);
    ``l0``, ``n0``: the initial length and points, for cut-offs that remove mode 1 at L0."""
    scene = "fig4_growth" if boundary == "periodic" else "fig4_growth_closed"
    duration = (final - l0) / rate
    sets = [f"tube.length={l0}", f"growth.final_length={final!r}",
            f"growth.duration_periods={duration!r}", f"run.periods={duration + tail!r}",
            f"numerics.n={n0}", f"initial.seed={seed}", *extra]  # fmt: skip
    name = f"{kind}-{boundary}-L{final:.4g}-r{rate:g}-s{seed}" + (f"-{tag}" if tag else "")
    return {
        "name": name,
        "kind": kind,
        "boundary": boundary,
        "scene": scene,
        "sets": sets,
        "final": final,
        "rate": rate,
        "seed": seed,
        "cost": duration + tail,
    }


def tw_residual(eps: np.ndarray, modes: int = RESIDUAL_MODES) -> float:
    """Relative deviation of periodic frames ``eps`` ``(n_t, N)`` from a travelling wave.

    A travelling wave f(z − ct) has Fourier amplitudes f̂_m e^{−imkct}, so
    ψ_m = ε̂_m (ε̂_1/|ε̂_1|)^{−m} is constant in time; the residual is the
    root-mean-square of ψ about a linear trend in time (the slow change of the
    wave as the tube grows), over that of ψ.  A perturbation whose frequency is
    not the wave's (the critical mode of the splitting) shows in it linearly.
    """
    e = np.fft.rfft(eps - eps.mean(axis=1, keepdims=True), axis=1)[:, 1 : modes + 1]
    phase = e[:, :1] / np.maximum(np.abs(e[:, :1]), 1e-300)
    psi = e * np.conj(phase) ** np.arange(1, e.shape[1] + 1)
    tt = np.arange(len(psi)) - (len(psi) - 1) / 2
    basis = np.stack([np.ones_like(tt), tt], axis=1)
    coef, *_ = np.linalg.lstsq(basis, psi, rcond=None)
    res = psi - basis @ coef
    den = np.sqrt((np.abs(psi) ** 2).sum())
    return float(np.sqrt((np.abs(res) ** 2).sum()) / den) if den > 0 else float("nan")


def history(r, lam: float, period: float) -> dict:
    """Per linear period: L/λ_lin, the dominant mode (L over the wave size) and, for
    periodic tubes, the travelling-wave residual."""
    from simulate import wave_size

    periodic = r.scene.tube.boundary == "periodic"
    dt = r.t[1] - r.t[0]
    per = max(2, int(round(period / dt)))
    ok = int(np.sum(np.all(np.isfinite(r.eps), axis=1)))
    Ls, modes, resid = [], [], []
    for e in range(per, ok + 1, per):
        win = r.eps[e - per : e]
        L = float(r.L[e - 1])
        size = wave_size(1 + win, L, periodic)
        Ls.append(round(L / lam, 5))
        modes.append(int(round(L / size)) if periodic else round(L / size, 3))
        if periodic:
            resid.append(float(f"{tw_residual(win):.4g}"))
    return {"L_over_lambda_lin": Ls, "mode": modes, "tw_residual": resid if periodic else None}


def split_of(h: dict, settle: int = 10) -> dict | None:
    """Where the single wave first stops being dominant, and into how many waves.

    ``n_waves_after``: the first dominant mode after the split that lasts
    ``settle`` periods (else the last one).
    """
    modes, Ls = h["mode"], h["L_over_lambda_lin"]
    if 1 not in modes:
        return None
    start = modes.index(1)
    for j in range(start, len(modes)):
        if modes[j] != 1:
            after = modes[-1]
            for k in range(j, len(modes) - settle + 1):
                if len(set(modes[k : k + settle])) == 1:
                    after = modes[k]
                    break
            return {
                "L_split_over_lambda_lin": Ls[j],
                "first_mode": modes[j],
                "n_waves_after": after,
                "period_index": j,
            }
    return None


def run_one(s: dict) -> dict:
    """Run one spec (in a worker process) and reduce it to a JSON-able record."""
    return run_group([s])[0]


def run_group(specs: list[dict]) -> list[dict]:
    """Run specs whose scenes differ only in ``[initial]`` (seeds, added noise) as one
    batch (:func:`simulate.runs.runner.run_many`: one compiled integration for all,
    each member with its own steps and error control); their records, in order.

    A record's ``wall_s`` is its share of the batch's wall time, ``batch_size`` the
    number of members.  A run that stopped early is recorded with its status.  A
    spec with a ``"state"`` path also saves its last period there (an ``.npz`` that
    ``[initial] state`` reads: the start of a continued run).
    """
    import simulate
    from simulate.api.result import Result
    from simulate.runs.runner import run_many
    from simulate.runs.store import Storage

    t0 = time.perf_counter()
    scenes = [simulate.load_scene(s["scene"], s["sets"]) for s in specs]
    results = run_many(scenes)
    wall = round((time.perf_counter() - t0) / len(specs), 2)
    for s, r in zip(specs, results, strict=True):
        if s.get("state") and r.status == "ok":
            path = Path(s["state"])
            part = path.with_name(path.name + ".part.npz")
            Storage.parse("last:1").trim(r).save(part)
            part.replace(path)
    return [
        _record(s, sc, Result(r), wall, len(specs))
        for s, sc, r in zip(specs, scenes, results, strict=True)
    ]


def _record(s: dict, sc, r, wall: float, members: int) -> dict:
    """The JSON-able record of spec ``s``, its scene ``sc`` and result ``r``."""
    lam, T, a = sc.lambda_lin_m, sc.period_s, sc.parameters.a
    out = {
        "spec": s,
        "status": r.status,
        "message": r.message,
        "code": _code_version(),
        "wall_s": wall,
        "batch_size": members,
        "work": r.work,
        "lambda_lin_m": lam,
        "period_s": T,
        "mu_Pa_s": sc.parameters.mu,
    }
    if len(r.t) < 20:
        return out
    summ = r.summary
    h = history(r, lam, T)
    w = min(len(r.t), int(round(10 * T / (r.t[1] - r.t[0]))) + 1)
    speed = r.Q[-w:] / (math.pi * (a * (1 + r.eps[-w:])) ** 2) * 1e6  # µm/s
    area = math.pi * a**2
    return out | {
        "wave_size_over_lambda_lin": summ["wave_size_over_lambda_lin"],
        "n_waves": int(round(summ["length_m"] / summ["wave_size_m"])), "pattern": summ["pattern"],
        "period_s_measured": summ["period_s"], "max_abs_eps": summ["max_abs_eps"],
        "osc_speed_um_per_s": summ["osc_flow_m3_per_s"] / area * 1e6,
        "net_speed_um_per_s": summ["net_flow_m3_per_s"] / area * 1e6,
        "max_speed_um_per_s": float(np.abs(speed).max()),
        "p99_speed_um_per_s": float(np.percentile(np.abs(speed), 99)),
        "history": h, "split": split_of(h) if s["boundary"] == "periodic" else None}  # fmt: skip


def _code_version() -> str:
    """The commit, and whether ``simulate/`` differed from it (others edit it concurrently)."""
    import subprocess

    def git(*a):
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True).stdout.strip()

    dirty = git("status", "--porcelain", "simulate")
    return git("rev-parse", "--short", "HEAD") + (" +dirty simulate/" if dirty else "")


def _same_spec(a: dict | None, b: dict, rel: float = 1e-9) -> bool:
    """Specs equal up to float round-off (final lengths come from tables that are
    regenerated: a change of 1e-11 must not rerun a 10-minute run)."""

    def close(x, y):
        if isinstance(x, float) or isinstance(y, float):
            return isinstance(x, int | float) and math.isclose(x, y, rel_tol=rel)
        return x == y

    def values(sets):
        out = []
        for item in sets:
            key, _, text = item.partition("=")
            try:
                out.append((key, float(text)))
            except ValueError:
                out.append((key, text))
        return out

    if not a or set(a) != set(b):
        return False
    for k in b:
        if k == "sets":
            va, vb = values(a[k]), values(b[k])
            if len(va) != len(vb) or any(
                ka != kb or not close(xa, xb) for (ka, xa), (kb, xb) in zip(va, vb, strict=True)
            ):
                return False
        elif k != "name" and not close(a[k], b[k]):
            return False
    return True


#: At most this many runs are integrated as one batch (:func:`run_group`): eight
#: seeds of one length are one batch, a larger group is split so both cores work.
MAX_MEMBERS = 8


def groups(specs: list[dict], size: int = MAX_MEMBERS) -> list[list[dict]]:
    """``specs`` in batches of at most ``size`` whose scenes differ only in ``[initial]``
    (the same scene and the same overrides but the ``initial.*`` ones), costliest first."""
    by_key: dict[tuple, list[dict]] = {}
    for s in specs:
        rest = tuple(x for x in s["sets"] if not x.startswith("initial."))
        by_key.setdefault((s["scene"], rest), []).append(s)
    out = [g[i : i + size] for g in by_key.values() for i in range(0, len(g), size)]
    return sorted(out, key=lambda g: -sum(s["cost"] for s in g))


def run_all(specs: list[dict], runs: Path, *, workers: int, progress: bool) -> list[dict]:
    """Every spec's record, from ``runs/NAME.json`` when it exists for the same spec,
    else computed (batched by :func:`groups`, longest first) and stored as it finishes."""
    runs.mkdir(parents=True, exist_ok=True)
    done, todo = {}, []
    for s in specs:
        f = runs / f"{s['name']}.json"
        if f.is_file():
            rec = json.loads(f.read_text())
            saved = not s.get("state") or Path(s["state"]).is_file()
            if _same_spec(rec.get("spec"), s) and rec.get("status") == "ok" and saved:
                done[s["name"]] = rec
                continue
        todo.append(s)
    if todo:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), desc="growing tubes", disable=not progress)
        with ProcessPoolExecutor(max_workers=max(1, workers)) as pool:
            futures = {pool.submit(run_group, g): g for g in groups(todo)}
            for fut in as_completed(futures):
                group = futures[fut]
                try:
                    recs = fut.result()
                except Exception as exc:  # recorded, the others go on
                    message = f"{type(exc).__name__}: {exc}"
                    recs = [{"spec": s, "status": "failed", "message": message} for s in group]
                for s, rec in zip(group, recs, strict=True):
                    tmp = runs / f".{s['name']}.json.tmp"
                    tmp.write_text(json.dumps(rec) + "\n")
                    tmp.replace(runs / f"{s['name']}.json")
                    done[s["name"]] = rec
                bar.update(len(group))
        bar.close()
    return [done[s["name"]] for s in specs]


def rate_row(rec: dict) -> dict:
    """One L_lim-against-rate entry, with its history thinned to at most 400 points."""
    s, h = rec["spec"], rec.get("history") or {}
    split = rec.get("split") or {}
    step = max(1, len(h.get("mode", [])) // 400)
    return {
        "name": s["name"],
        "growth_rate_lambda_per_period": s["rate"],
        "mu_Pa_s": rec.get("mu_Pa_s"),
        "final_length_over_lambda_lin": s["final"],
        "status": rec["status"],
        "L_split_over_lambda_lin": split.get("L_split_over_lambda_lin"),
        "n_waves_after": split.get("n_waves_after"),
        "first_mode_after": split.get("first_mode"),
        "split_during_growth": (split.get("L_split_over_lambda_lin") or math.inf) < s["final"],
        "residual_min_at_over_lambda_lin": _residual_min(h),
        "wall_s": rec.get("wall_s"),
        "history": {k: (v[::step] if v else v) for k, v in h.items()},
    }


def _residual_min(h: dict) -> float | None:
    """L where the travelling-wave residual is smallest, over L > 2 λ_lin before the split."""
    r, L, m = h.get("tw_residual"), h.get("L_over_lambda_lin"), h.get("mode")
    if not r:
        return None
    idx = [i for i in range(len(r)) if L[i] > 2 and m[i] == 1 and math.isfinite(r[i])]
    stop = next((i for i in range(len(m)) if L[i] > 2 and m[i] != 1), len(m))
    idx = [i for i in idx if i < stop]
    return L[min(idx, key=lambda i: r[i])] if idx else None


def delay_fit(rows: list[dict]) -> dict | None:
    """Least squares of L_split = L_lim + C rate^(1/2) over splits during growth."""
    pts = [
        (r["growth_rate_lambda_per_period"], r["L_split_over_lambda_lin"])
        for r in rows
        if r["L_split_over_lambda_lin"] is not None and r["split_during_growth"]
    ]
    if len(pts) < 3:
        return None
    v, L = np.array(pts).T
    A = np.stack([np.ones_like(v), np.sqrt(v)], axis=1)
    coef, res, *_ = np.linalg.lstsq(A, L, rcond=None)
    dof = len(v) - 2
    s2 = float(np.sum((L - A @ coef) ** 2) / dof) if dof > 0 else float("nan")
    cov = s2 * np.linalg.inv(A.T @ A)
    free = np.polyfit(np.log(v), np.log(np.maximum(L - L_LIM_CONTINUATION, 1e-9)), 1)
    return {
        "L_lim_intercept": float(coef[0]),
        "L_lim_intercept_se": float(np.sqrt(cov[0, 0])),
        "C_per_sqrt_rate": float(coef[1]),
        "C_se": float(np.sqrt(cov[1, 1])),
        "exponent_of_L_split_minus_continuation": float(free[0]),
        "points": len(v),
    }
