r"""Work-precision diagrams: error against wall time and against RHS calls (issue 5 §1).

What it shows
    For each solver (spectral periodic; finite volumes periodic, closed, flow:
    the shipped scenes ``fig3``, ``fig2_closed``, ``fig5_flow``) and each stepper
    setting (an ``rtol`` sweep of ``dopri5`` and ``bs32`` with ``atol = 1e-3 rtol``,
    a fixed-``dt`` sweep, an ``n`` sweep), log-log, the error of

    (a) the growth rate :math:`\operatorname{Re}s` and the angular frequency
        :math:`\operatorname{Im}s` of one linear mode (scene ``mode``: L = λ_lin,
        mode 1, amplitude 1e-4, 2 periods, 17 frames) against the exact
        dispersion relation (:func:`stability.dispersion`), read from
        the mode's Fourier amplitude by Prony's method (as
        ``tests/simulate/engine/test_theory.py``).  The amplitude is 1e-4, the
        numpy engine's protocol (its error control was relative to the state
        :math:`A\approx1`, so smaller modes needed far tighter ``rtol``); the
        engine's control is relative to the deviation, so the amplitude no longer
        sets the stepper's error, only the mode's nonlinear shift, about 1e-5 in
        the growth rate (measured in the JSON: ``linear_floor``);
    (b) ε(z, t) after 10 periods of a nonlinear run from noise (relative L2 at
        the coarse nodes): the temporal error at n = 128 against the same n at
        ``rtol`` = 1e-11, and the spatial error of an ``n`` sweep (at ``rtol``
        1e-10) against a finer grid (spectral 384, finite volumes 2048);
    (c) what users read from a saturated pattern after 60 periods: the period
        (:func:`simulate.dominant_period`, refined between bins), the
        net and oscillating flux and max|ε| (``simulate.Result.summary``,
        :mod:`simulate.runs.analysis`) and the wave size (discrete: right or wrong),
        against a tight reference of the same physics (the wave size of a
        periodic tube is L/m, exact or off by a factor; with other ends it is
        the peak of a zero-padded periodogram, in steps of about 3 %) (spectral 256 for the
        periodic tube, finite volumes 1024 for closed and flow ends, ``rtol``
        1e-10; the ``n`` sweep at ``rtol`` 1e-6, where the temporal error of these
        observables is already below 1e-4).  Where the reference's net flux is below a tenth of its
        oscillating flux (closed and flow ends: no net flow), the net-flux error
        is divided by the oscillating flux instead.

    Seeds: 5 for the periodic tube (a one-wave pattern, net flow 5e-14 m³/s),
    0 otherwise; noise on 16 modes (the scenes' 32 do not fit on the coarse
    grids of the ``n`` sweep), so one seed is one field at every n.  The
    save interval is the scenes' (T/10) in (c) and the end time in (b); saves
    are read from the steps' dense output, so they do not shorten the steps.

Command
    ``python figures/work_precision.py`` runs everything (``--repeat 3`` runs
    per setting; the wall time is the median of ``run()``), writes
    ``work_precision.json`` (every run, machine, load, seeds, the commit of
    ``simulate/``) and draws ``work_precision.png``/``.pdf``; ``--plot-only``
    redraws from the JSON; ``--quick`` (small grids, few settings, 1 repeat)
    checks the plumbing for the tests.  ``--only b`` runs some studies and keeps
    the others from the JSON (if its protocol is the same); each study records
    its own wall time, machine, load and commit.

Runtime
    Full: see ``total_wall_s`` in the JSON (about 4 min on the 2-core
    machine, compiling included).  ``--quick``: about 15 s with its programs
    on disk.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from figure_cli import (  # noqa: E402  (beside this script)
    data_path,
    figure_parser,
    positive_int,
    read_data,
    require_data,
    write_data,
)
from work_precision_report import plot, table  # noqa: E402  (beside this script)

#: solver -> (scene, overrides)
SOLVERS: dict[str, tuple[str, tuple[str, ...]]] = {
    "spectral": ("fig3", ('numerics.method="spectral"', "initial.seed=5")),
    "fd-periodic": ("fig3", ('numerics.method="fd"', "initial.seed=5")),
    "fd-closed": ("fig2_closed", ("initial.seed=0",)),
    "fd-flow": ("fig5_flow", ("initial.seed=0",)),
}
LINEAR_SOLVERS = ("spectral", "fd-periodic")  # Fourier modes are eigenmodes only there
AMPLITUDE = 1e-4
NOISE_MODES = 16
OBSERVABLES = ("period", "net_flux", "osc_flux", "max_abs_eps", "wave_size")


def protocol(quick: bool) -> dict:
    """The settings of every study; ``quick`` for the tests."""
    if quick:
        return {
            "repeat": 1,
            "a": {
                "n": {"spectral": 16, "fd-periodic": 32},
                "rtol": {"dopri5": [1e-4, 1e-6, 1e-8], "bs32": [1e-4, 1e-6]},
                "dt_per_period": {"dopri5": [8, 16]},
                "n_sweep": {"fd-periodic": [16, 32]},
                "n_rtol": 1e-9,
            },
            "b": {
                "solvers": ["fd-periodic", "fd-closed"],
                "periods": 3,
                "n": 32,
                "noise_modes": 8,
                "rtol": {"dopri5": [1e-4, 1e-6, 1e-8]},
                "dt_per_period": {},
                "ref_rtol": 1e-10,
                "n_sweep": {"fd-periodic": [32, 64], "fd-closed": [32, 64]},
                "n_ref": {"fd-periodic": 128, "fd-closed": 128},
                "n_rtol": 1e-9,
            },
            "c": None,
        }
    return {
        "repeat": 3,
        "a": {
            "n": {"spectral": 32, "fd-periodic": 128},
            "rtol": {
                "dopri5": [10.0**-k for k in range(3, 12)],
                "bs32": [10.0**-k for k in range(3, 10)],
            },
            "dt_per_period": {"dopri5": [8, 16, 32, 64, 128, 256], "bs32": [16, 32, 64, 128, 256]},
            "n_sweep": {"fd-periodic": [16, 32, 64, 128, 256, 512]},
            "n_rtol": 1e-11,
        },
        "b": {
            "solvers": list(SOLVERS),
            "periods": 10,
            "n": 128,
            "noise_modes": NOISE_MODES,
            "rtol": {
                "dopri5": [10.0**-k for k in range(3, 10)],
                "bs32": [10.0**-k for k in range(3, 7)],
            },
            "dt_per_period": {"dopri5": [10, 20, 40, 80]},
            "ref_rtol": 1e-11,
            "n_sweep": {
                "spectral": [64, 128, 192],
                "fd-periodic": [64, 128, 256, 512, 1024],
                "fd-closed": [64, 128, 256, 512, 1024],
                "fd-flow": [64, 128, 256, 512, 1024],
            },
            "n_ref": {"spectral": 384, "fd-periodic": 2048, "fd-closed": 2048, "fd-flow": 2048},
            "n_rtol": 1e-10,
        },
        "c": {
            "solvers": list(SOLVERS),
            "periods": 60,
            "n": 128,
            "noise_modes": NOISE_MODES,
            "rtol": {"dopri5": [1e-4, 1e-5, 1e-6, 1e-7, 1e-8], "bs32": [1e-4, 1e-5]},
            "n_sweep": {
                "spectral": [96, 192],
                "fd-periodic": [64, 256, 512],
                "fd-closed": [64, 256, 512],
                "fd-flow": [64, 256, 512],
            },
            "n_rtol": 1e-6,
            # the reference of each solver: (solver, n, rtol); periodic tubes share one
            "ref": {
                "spectral": ("spectral", 256, 1e-10),
                "fd-periodic": ("spectral", 256, 1e-10),
                "fd-closed": ("fd-closed", 1024, 1e-10),
                "fd-flow": ("fd-flow", 1024, 1e-10),
            },
        },
    }


def _scene(solver: str, setting: dict, extra: tuple[str, ...]):
    """The scene of ``solver`` with one stepper ``setting`` and ``extra`` overrides."""
    from simulate import load_scene

    name, base = SOLVERS[solver]
    return load_scene(name, list(base) + list(extra) + _overrides(setting))


def timed(scene, repeat: int, tick=None) -> tuple[object | None, dict]:
    """Run ``scene`` ``repeat`` times; the last result (None if it failed) and the work."""
    import warnings

    import simulate

    walls, result, status, message = [], None, "ok", ""
    for _ in range(repeat):
        start = time.perf_counter()
        with warnings.catch_warnings():  # a stopped run is recorded as failed, not warned about
            warnings.simplefilter("ignore", RuntimeWarning)
            result = simulate.run(scene)  # its summary is computed later, outside the timing
        walls.append(time.perf_counter() - start)
        if result.status != "ok":
            result, status, message = None, "failed", result.message
        if tick:
            tick()
        if result is None:
            break
    work = dict(result.work) if result is not None else {}
    work |= {"wall_s": statistics.median(walls), "walls_s": walls, "status": status}
    return result, work | ({"message": message} if message else {})


def prony(x: np.ndarray, dt: float) -> np.ndarray:
    """The two exponents of ``x(t_j)`` sampled every ``dt`` (least squares)."""
    rows = np.stack([x[1:-1], x[:-2]], axis=1)
    c = np.linalg.lstsq(rows, x[2:], rcond=None)[0]
    return np.log(np.roots([1, -c[0], -c[1]]).astype(complex)) / dt


def _settings(study: dict, solver: str, n: int) -> list[dict]:
    """Every (family, setting) of a study for one solver at its default n."""
    from simulate import load_scene

    T = load_scene("fig3").period_s
    out = []
    for stepper, rtols in study["rtol"].items():
        out += [{"family": f"{stepper} rtol", "stepper": stepper, "n": n, "rtol": r} for r in rtols]
    for stepper, per in study.get("dt_per_period", {}).items():
        out += [{"family": f"{stepper} dt", "stepper": stepper, "n": n, "dt": T / k} for k in per]
    for m in study.get("n_sweep", {}).get(solver, []):
        out.append({"family": "n sweep", "stepper": "dopri5", "n": m, "rtol": study["n_rtol"]})
    return out


# ----------------------------------------------------------------------------- studies
def study_linear(proto: dict, tick) -> dict:
    """(a) growth rate and frequency of one mode against the dispersion relation."""
    from stability import dispersion

    p = proto["a"]
    out = {"records": [], "amplitude": AMPLITUDE}
    for solver in LINEAR_SOLVERS:
        for s in _settings(p, solver, p["n"][solver]):
            out["records"].append(_linear_run(solver, s, proto["repeat"], tick, dispersion))
        # the nonlinear shift at the amplitude used: the same tight run at half the amplitude
        tight = {"stepper": "dopri5", "n": p["n"][solver], "rtol": 1e-11}
        a1 = _linear_run(solver, tight, 1, tick, dispersion, raw=True)
        a2 = _linear_run(solver, tight, 1, tick, dispersion, raw=True, amplitude=AMPLITUDE / 2)
        # a shift ~ amplitude^2: the shift at AMPLITUDE is 4/3 of the difference
        out.setdefault("linear_floor", {})[solver] = {
            "growth_rate": float(abs(a1.real - a2.real) / abs(a1.real) * 4 / 3),
            "frequency": float(abs(a1.imag - a2.imag) / abs(a1.imag) * 4 / 3),
        }
    return out


def _linear_run(solver, s, repeat, tick, dispersion, *, raw=False, amplitude=AMPLITUDE):
    """One setting of (a): the record (or, with ``raw``, the measured exponent)."""
    from simulate import load_scene

    T = load_scene("fig3").period_s
    method = "spectral" if solver == "spectral" else "fd"
    extra = [
        f'numerics.method="{method}"',
        f"initial.amplitude={amplitude!r}",
        f"run.t_end_s={2 * T!r}",
        f"run.save_every_s={T / 8!r}",
    ]
    sc = load_scene("mode", _overrides(s) + extra)
    res, work = timed(sc, repeat, tick)
    rec = {"solver": solver, **s, **work, "err_growth_rate": None, "err_frequency": None}
    if res is None:
        return None if raw else rec
    # the mode's complex amplitude holds s and conj(s) of the standing wave: take Im s > 0
    roots = prony(np.fft.rfft(res.eps, axis=-1)[:, 1], res.t[1] - res.t[0])
    sim = roots[np.argmax(roots.imag)]
    if raw:
        return sim
    th = dispersion(2 * np.pi / sc.tube.length_m, **sc.parameters.as_dict())[0]  # s_+, s_-
    th = th[np.argmax(th.imag)]
    rec |= {"s_sim": [sim.real, sim.imag], "s_theory": [th.real, th.imag]}
    rec["err_growth_rate"] = float(abs(sim.real - th.real) / abs(th.real))
    rec["err_frequency"] = float(abs(sim.imag - th.imag) / abs(th.imag))
    return rec


def _overrides(s: dict) -> list[str]:
    sets = [f"numerics.n={s['n']}", f'numerics.stepper="{s["stepper"]}"']
    if s.get("dt") is not None:
        return sets + [f"numerics.dt_s={s['dt']!r}"]
    return sets + [f"numerics.rtol={s['rtol']!r}", f"numerics.atol={1e-3 * s['rtol']!r}"]


def study_field(proto: dict, tick) -> dict:
    """(b) relative L2 error of eps after ``periods`` periods: temporal and spatial."""
    from simulate import load_scene

    p = proto["b"]
    T = load_scene("fig3").period_s
    t_end = p["periods"] * T
    extra = (
        f"run.t_end_s={t_end!r}",
        f"run.save_every_s={t_end!r}",
        f"initial.noise_modes={p['noise_modes']}",
    )
    out = {"records": [], "references": {}}
    for solver in p["solvers"]:
        refs = {}
        for key, n, rtol in (
            ("time", p["n"], p["ref_rtol"]),
            ("space", p["n_ref"][solver], p["n_rtol"]),
        ):
            res, work = timed(
                _scene(solver, {"stepper": "dopri5", "n": n, "rtol": rtol}, extra), 1, tick
            )
            refs[key] = res
            out["references"][f"{solver} {key}"] = {"n": n, "rtol": rtol, **work}
        for s in _settings(p, solver, p["n"]):
            res, work = timed(_scene(solver, s, extra), proto["repeat"], tick)
            rec = {"solver": solver, **s, **work, "err_eps": None}
            if res is not None:
                ref = refs["space" if s["family"] == "n sweep" else "time"]
                rec["err_eps"] = _rel_l2(res, ref)
            out["records"].append(rec)
    return out


def _rel_l2(res, ref) -> float:
    """Relative L2 distance of the last frames at the nodes of ``res`` (a subset of ``ref``'s)."""
    e, r = res.eps[-1], ref.eps[-1]
    step = (len(r) - (0 if _periodic(res) else 1)) // (len(e) - (0 if _periodic(res) else 1))
    r = r[::step]
    assert r.shape == e.shape and np.allclose(ref.z[::step], res.z), "nodes do not nest"
    return float(np.sqrt(np.mean((e - r) ** 2) / np.mean(r**2)))


def _periodic(res) -> bool:
    return res.scene.tube.boundary == "periodic"


def observables(res) -> dict:
    """Period, fluxes, max|eps| and wave size of the last periods of a run."""
    from simulate import dominant_period

    s = res.summary
    T = res.scene.period_s
    dt = res.t[1] - res.t[0]
    return {
        "period": dominant_period(res.eps[-int(round(30 * T / dt)) :], dt),
        "period_summary": s["period_s"],
        "net_flux": s["net_flow_m3_per_s"],
        "osc_flux": s["osc_flow_m3_per_s"],
        "max_abs_eps": s["max_abs_eps"],
        "wave_size": s["wave_size_over_lambda_lin"],
        "pattern": s["pattern"],
    }


def study_observables(proto: dict, tick) -> dict:
    """(c) observables of the saturated pattern against a tight reference."""
    p = proto["c"]
    extra = (f"run.periods={p['periods']}", f"initial.noise_modes={p['noise_modes']}")
    out = {"records": [], "references": {}}
    ref_obs = {}
    for solver in p["solvers"]:
        rs, rn, rr = p["ref"][solver]
        key = f"{rs} n={rn} rtol={rr:g}"
        if key not in ref_obs:
            res, work = timed(
                _scene(rs, {"stepper": "dopri5", "n": rn, "rtol": rr}, extra), 1, tick
            )
            ref_obs[key] = observables(res)
            out["references"][key] = {**work, **ref_obs[key]}
        ref = ref_obs[key]
        for s in _settings(p, solver, p["n"]):
            res, work = timed(_scene(solver, s, extra), proto["repeat"], tick)
            rec = {"solver": solver, **s, **work, "reference": key}
            if res is not None:
                obs = observables(res)
                rec["values"] = obs
                rec |= {f"err_{k}": v for k, v in errors(obs, ref).items()}
            out["records"].append(rec)
    return out


def errors(obs: dict, ref: dict) -> dict:
    """Relative errors of the observables (net flux: over |net| or, if |net| < osc/10, osc)."""
    out = {}
    for k in ("period", "osc_flux", "max_abs_eps"):
        out[k] = abs(obs[k] - ref[k]) / abs(ref[k]) if None not in (obs[k], ref[k]) else None
    scale = (
        abs(ref["net_flux"]) if abs(ref["net_flux"]) >= 0.1 * ref["osc_flux"] else ref["osc_flux"]
    )
    out["net_flux"] = abs(obs["net_flux"] - ref["net_flux"]) / scale
    out["wave_size"] = abs(obs["wave_size"] / ref["wave_size"] - 1)
    return out


def _count(proto: dict, only: set[str]) -> int:
    n = 0
    if "a" in only:
        for solver in LINEAR_SOLVERS:
            n += len(_settings(proto["a"], solver, 0)) * proto["repeat"] + 2
    for key in ("b", "c"):
        if key in only and proto[key]:
            for solver in proto[key]["solvers"]:
                n += len(_settings(proto[key], solver, 0)) * proto["repeat"] + (
                    2 if key == "b" else 1
                )
    return n


def simulate_all(proto: dict, only: set[str], progress: bool, previous: dict | None) -> dict:
    """Run the studies in ``only``; the others are kept from ``previous`` (same protocol)."""
    from tqdm import tqdm

    from simulate import code_commit, machine

    data = {"protocol": proto}
    if previous and previous.get("protocol") == json.loads(json.dumps(proto)):
        data |= {k: previous[k] for k in "abc" if k in previous and k not in only}
    bar = tqdm(total=_count(proto, only), unit="run", disable=not progress)
    tick = lambda: bar.update(1)  # noqa: E731
    runners = {"a": study_linear, "b": study_field, "c": study_observables}
    for key in "abc":
        if key in only and proto[key]:
            start, before = time.perf_counter(), machine()
            data[key] = runners[key](proto, tick)
            data[key] |= {
                "wall_s": time.perf_counter() - start,
                "machine_start": before,
                "machine_end": machine(),
                "simulate_commit": code_commit(),
            }
    bar.close()
    data["total_wall_s"] = sum(data[k]["wall_s"] for k in "abc" if k in data)
    return data


def main(argv: list[str] | None = None) -> int:
    """Measure (unless ``--plot-only``), write the JSON, draw the figure, print the table."""
    parser = figure_parser(__doc__, HERE / "work_precision.png", quick="small grids, few settings")
    parser.add_argument("--repeat", type=positive_int, default=None, help="runs per setting (3)")
    parser.add_argument("--only", default="abc", help="studies to run: any of a, b, c")
    args = parser.parse_args(argv)
    only = set(args.only.replace(",", ""))
    if not only <= set("abc"):
        parser.error(f"--only takes letters of a, b, c, got {args.only!r}")
    path = data_path(args.output)
    if args.plot_only:
        data = require_data(path)
    else:
        proto = protocol(args.quick)
        if args.repeat:
            proto["repeat"] = args.repeat
        data = simulate_all(proto, only, not args.quiet, read_data(path) or None)
        write_data(path, data)
    paths = plot(data, args.output)
    print(table(data))
    print(f"wrote {', '.join(map(str, paths))} and {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
