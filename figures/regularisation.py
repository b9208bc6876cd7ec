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
    :meth:`simulate.runs.runner.RunResult.summary` (wave size, Fig 3 pattern class,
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
    34 s on two quiet cores (2 workers, 78 runs, programs compiled as they
    come; 584 s on the numpy engine under load); ``--quick`` about 8 s;
    ``--plot-only`` about 3 s.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from simulate import machine  # noqa: E402

HERE = Path(__file__).resolve().parent

from figure_cli import require_data, write_data  # noqa: E402  (beside this script)
from regularisation_report import fmt, plot, report  # noqa: E402  (beside this script)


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
        "numerics.rtol=1e-5",  # the default, over fig3.toml's own (the study's runs)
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
    import warnings

    import simulate
    from simulate import dominant_period

    scene = simulate.load_scene(job["scene"], overrides(job))
    start = time.perf_counter()
    with warnings.catch_warnings():  # a stopped run is a data point here: its status is recorded
        warnings.simplefilter("ignore", RuntimeWarning)
        result = simulate.run(scene)
    wall = time.perf_counter() - start
    record = dict(job)
    record.update(result.summary)  # a run too short to summarise: status and message only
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
                f"{r.get('pattern') or '-':17s} size={fmt(r.get('wave_size_over_lambda_lin'))} "
                f"max|eps|={fmt(r.get('max_abs_eps'))} T={fmt(r.get('period_fine_s'))} "
                f"({r['wall_s']:.1f} s)",
                flush=True,
            )
    return records  # type: ignore[return-value]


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
        records = require_data(json_path)["runs"]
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
        write_data(json_path, {"meta": meta, "runs": records})
        save_kymographs(kymo, kymo_path)
        print(f"wrote {json_path} and {kymo_path} ({meta['wall_s']:.0f} s)")
    plot(records, kymo, png_path)
    print(report(records))
    print(f"wrote {png_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
