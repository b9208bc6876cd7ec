r"""Run scenes: build the solver a scene asks for, integrate, and keep the results
(:class:`~simulate.runs.result.RunResult`).

Solvers are registered by name in :data:`SOLVERS` (``spectral``, ``fd``); both
use the same vector field (:mod:`simulate.engine.vector_field`) and the same
compiled integration (:mod:`simulate.engine.integrate`).

Growing tubes
-------------
The tube grows uniformly, :math:`L(t)=L_0+vt`: material is inserted
everywhere, so a material point keeps its relative position
:math:`\xi=z/L(t)` and the intensive fields (:math:`\epsilon`, :math:`g`) are
carried with it unchanged.  In :math:`\xi` the equations are the original
ones with :math:`\partial_z=L(t)^{-1}\partial_\xi`: the grid spacing grows
with the tube, which is exactly the paper's "changing dynamically the mesh
size".  (In the lab frame this is the original model plus the stretching flow
:math:`-(\dot L/L)\,z\,\partial_z` of the tube material; its rate
:math:`\dot L/L` is three orders of magnitude below the oscillation frequency
for the paper's protocol.)  Each time the length doubles the number of points
doubles and the fields are interpolated (spectrally on the Fourier grid,
linearly on the finite-volume grid).
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

from simulate.engine.grids import FDGrid
from simulate.engine.integrate import integrate
from simulate.engine.jaxconfig import jax
from simulate.engine.network_grid import one_blas_thread
from simulate.engine.vector_field import node_flux, tendencies
from simulate.runs.result import SUMMARY_PERIODS, RunResult, last_periods_start
from simulate.runs.sharing import save_times, shared_key
from simulate.runs.solver import RADIUS_FLOOR, SOLVERS, build_solver
from simulate.scenes.initial import initial_state, resample
from simulate.scenes.network_initial import network_initial_state, tracer_start

__all__ = [
    "SOLVERS",
    "RunResult",
    "run",
    "run_many",
    "shared_key",
    "save_times",
    "build_solver",
    "RunFailed",
]


class RunFailed(RuntimeError):
    """A run stopped early; ``result`` holds what it had computed."""

    def __init__(self, message: str, result: RunResult):
        super().__init__(message)
        self.result = result


def _differences(a, b, prefix: str = "") -> list[str]:
    """The keys (``section.key``) where two scenes' key data differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _differences(a.get(k), b.get(k), f"{prefix}{k}.")
        return out
    return [] if a == b else [prefix[:-1]]


def run(scene, *, progress: bool = False, flux_periods: float | None = None) -> RunResult:
    """Integrate ``scene`` and return its :class:`RunResult` (``flux_periods``:
    as in :func:`run_many`).

    Raises
    ------
    RunFailed
        If the run stopped early (the result up to that time is attached).
    """
    (result,) = run_many([scene], progress=progress, flux_periods=flux_periods)
    if result.status != "ok":
        raise RunFailed(result.message, result)
    return result


def run_many(
    scenes, *, progress: bool = False, flux_periods: float | None = None
) -> list[RunResult]:
    """Integrate scenes with equal :func:`shared_key` as one batch.

    The engine advances all members in one compiled call per chunk
    (:func:`simulate.engine.integrate.integrate`, ``vmap`` over the members),
    each with its own step size and error control, so every member meets its
    tolerance; a member that fails stops and its result (``status ==
    "failed"``) holds what it had computed.  Members that differ only in
    ``[initial]`` share one problem and one set of save times (the program of
    an ensemble); members that differ in traced values too (a sweep's points:
    parameters, length, run length, cut-off) each get their own
    (``batched_args``, and save times per member when they differ), and each
    member's initial state is made on its own grid, as its run alone would be.
    A batch takes as many steps as its slowest member: the cheap members ride
    along, masked, so a batch of very different costs costs its slowest.

    In each result's ``work``, ``steps``, ``rejected``, ``nfev`` (right-hand
    sides) and the chosen step sizes are the member's own; ``wall_s`` (the
    integration) and ``compile_s`` (compiling its programs, 0 when cached) are
    the batch's, shared by ``batch_size`` members.

    ``flux_periods``: the flux ``Q`` is needed only at the frames of the last
    ``flux_periods`` linear periods of each run (at least the ten
    :meth:`~simulate.runs.result.RunResult.summary` reads; an ensemble that stores
    ``last:K`` asks for K), so earlier chunks skip the flux program (a batch of 8
    Fig 3 members over 200 periods: 2.41 against 2.64 s) and their ``Q`` is NaN.  A member that
    stops early has the fluxes of its own last ``flux_periods`` computed
    afterwards.  Every other field is as without it.  Ignored with growth.

    Raises
    ------
    ValueError
        If the scenes differ in what a batch shares (:func:`shared_key`); the
        message names the keys.
    InitialStateError
        If a member's initial state is invalid (nothing is run).
    """
    scenes = list(scenes)
    if not scenes:
        return []
    _check_shared(scenes)
    scene = scenes[0]
    M = len(scenes)
    nu, tube = scene.numerics, scene.tube
    growth = scene.growth
    # members with values of their own (a sweep's points); never with growth
    own = len({_member_values(sc) for sc in scenes}) > 1
    t_rows = [save_times(sc) for sc in scenes]
    t_save = t_rows[0]
    per_member_t = own and any(not np.array_equal(t, t_save) for t in t_rows)
    lengths = [_length_law(sc) for sc in scenes]

    # Segments between refinements (one segment without growth).
    bounds = [0.0]
    sizes = [nu.n]
    if growth is not None:
        L_seg = tube.length_m
        while 2 * L_seg < growth.final_length_m:
            L_seg *= 2
            bounds.append((L_seg - tube.length_m) / growth.rate_m_per_s)
            sizes.append(sizes[-1] * 2)
    bounds.append(math.inf)

    bar = _progress_bar(scene, M, float(t_save[-1])) if progress else None
    if growth is not None:
        flux_periods = None
    flux_from = None
    if flux_periods is not None:
        flux_periods = max(flux_periods, SUMMARY_PERIODS)  # what summary() reads
        flux_from = np.array(
            [_window_start(sc, t, flux_periods) for sc, t in zip(scenes, t_rows, strict=True)]
        )

    frames: list[list[np.ndarray]] = [[] for _ in range(M)]
    fluxes: list[list[np.ndarray]] = [[] for _ in range(M)]  # q at the nodes, per frame
    # the stress solve's iterations at the saved frames, summed, and the frames
    solve_its, solve_frames = np.zeros(M), np.zeros(M, dtype=int)
    times: list[list[float]] = [[] for _ in range(M)]
    status, message = ["ok"] * M, [""] * M
    work = [
        {"steps": 0, "rejected": 0, "nfev": 0, "wall_s": 0.0, "compile_s": 0.0, "batch_size": M}
        for _ in range(M)
    ]
    # the step sizes the controller chose, over all segments (the clipped last step aside)
    h_min, h_max = np.full(M, np.inf), np.zeros(M)
    h_sum, h_count = np.zeros(M), np.zeros(M)
    live = list(range(M))  # members still running, in the order of ``y``
    y = None
    grid = None
    spectral = nu.method == "spectral"
    periodic = tube is not None and tube.boundary == "periodic"
    for seg, n in enumerate(sizes):
        if own:
            built = [build_solver(sc, n) for sc in scenes]
            problem = _stacked([solver.problem for _, solver in built])
        else:
            built = [build_solver(scene, n)] * M
            problem = built[0][1].problem
        grid = built[0][0]
        t0 = bounds[seg]
        if y is None:  # each member on its own grid (its own cut-off), as alone
            y = np.concatenate(
                [
                    _initial_state(sc, g, solver)
                    for sc, (g, solver) in zip(scenes, built, strict=True)
                ]
            )
        else:
            y = resample(y, n, spectral, periodic)
        if per_member_t:  # no growth: one segment, each member's own saves
            seg_t = np.stack(t_rows)
        else:
            inside = t_save[(t_save > t0) & (t_save <= bounds[seg + 1])]
            seg_t = np.concatenate([[t0], inside])
            if t0 < bounds[seg + 1] < t_save[-1]:
                seg_t = np.concatenate([seg_t, [bounds[seg + 1]]])
        if seg_t.shape[-1] < 2:
            continue
        with one_blas_thread(grid):
            res = integrate(
                tendencies,
                y - 1.0,
                seg_t,
                problem,
                batched_args=own,
                method=nu.stepper,
                rtol=nu.rtol,
                atol=nu.atol,
                dt=nu.dt_s,  # without it, the first step from Hairer's estimate
                radius_floor=RADIUS_FLOOR,
                observe=node_flux,
                observe_from=flux_from,
                progress=None if bar is None else lambda t: bar.update(_periods(scene, t) - bar.n),
            )
        chose = np.isfinite(res.h_mean)
        h_min[live] = np.where(chose, np.fmin(h_min[live], res.h_min), h_min[live])
        h_max[live] = np.where(chose, np.fmax(h_max[live], res.h_max), h_max[live])
        h_sum[live] += np.where(chose, res.h_mean * res.steps, 0.0)
        h_count[live] += np.where(chose, res.steps, 0)
        survivors = []
        for row, i in enumerate(live):
            work[i]["steps"] += int(res.steps[row])
            work[i]["rejected"] += int(res.rejected[row])
            work[i]["nfev"] += int(res.nfev[row])
            work[i]["wall_s"] += res.wall_s
            work[i]["compile_s"] += res.compile_s
            saved = int(res.saved[row])
            row_t = seg_t[row] if seg_t.ndim == 2 else seg_t
            keep = np.isin(row_t[:saved], t_rows[i])
            keep[0] = seg == 0
            q, its = _observed(res)
            for j in np.flatnonzero(keep):
                frames[i].append(1.0 + res.y[row, j])
                fluxes[i].append(q[row, j])
                times[i].append(row_t[j])
            solve_its[i] += float(np.nansum(its[row, :saved]))
            solve_frames[i] += int(np.isfinite(its[row, :saved]).sum())
            if res.status[row] != "ok":
                status[i] = "failed"
                message[i] = _failure_message(res, row, grid, lengths[i], nu, built[i][1].layout)
            elif res.interrupted:
                status[i], message[i] = (
                    "interrupted",
                    f"interrupted at t = {row_t[saved - 1]:.6g} s",
                )
            else:
                survivors.append((row, saved))
        live = [live[row] for row, _ in survivors]
        if not live or res.interrupted:
            break
        y = np.stack([1.0 + res.y[row, saved - 1] for row, saved in survivors])
    if bar is not None:
        bar.close()
    if flux_periods is not None:
        for i, sc in enumerate(scenes):
            if status[i] != "ok" and times[i]:
                _fill_fluxes(built[i][1], sc, frames[i], fluxes[i], times[i], flux_periods)
    results = []
    for i, sc in enumerate(scenes):
        chose = h_count[i] > 0
        work[i] |= {
            "dt_min_s": float(h_min[i]) if chose else None,
            "dt_mean_s": float(h_sum[i] / h_count[i]) if chose else None,
            "dt_max_s": float(h_max[i]) if chose else None,
        }
        count = solve_frames[i]
        work[i]["solve_iterations"] = float(solve_its[i] / count) if count else 0.0
        results.append(
            _result(
                sc,
                grid,
                lengths[i],
                frames[i],
                fluxes[i],
                times[i],
                status[i],
                message[i],
                work[i],
                built[i][1].layout,
            )  # fmt: skip
        )
    return results


def _initial_state(scene, grid, solver) -> np.ndarray:
    """A member's absolute start ``(1, 2, N)`` on its own grid (``(1, 3, N)`` with a
    tracer, its row ``1 + A theta``)."""
    if scene.network is not None:
        y = network_initial_state(scene.initial, scene, solver)
    else:
        y = initial_state(scene.initial, scene.tube.boundary, grid, scene.tube.length_m, solver)
    if scene.tracer is None:
        return y
    theta = tracer_start(scene, grid, solver.layout)
    return np.concatenate([y, 1.0 + y[:, :1] * theta], axis=1)


def _window_start(scene, t: np.ndarray, periods: float) -> float:
    """The first time of a run's last ``periods`` linear periods (as the summary
    and :class:`~simulate.runs.store.Storage` reckon them), a save earlier."""
    step = t[1] - t[0] if len(t) > 1 else 0.0
    return last_periods_start(scene, t, periods) - step


def _observed(res):
    """``(q, iterations)`` at every frame of ``res``, NaN where not observed."""
    if res.extra["observed"] is not None:
        return res.extra["observed"]
    # no chunk reached the flux window (every member stopped before it)
    return np.full(res.y.shape[:2] + res.y.shape[-1:], np.nan), np.full(res.y.shape[:2], np.nan)


def _fill_fluxes(solver, scene, frames, fluxes, times, periods: float) -> None:
    """The fluxes a member that stopped early lacks in its own last ``periods``."""
    t = np.asarray(times)
    start = _window_start(scene, t, periods)
    need = [j for j in range(len(t)) if t[j] >= start and not np.isfinite(fluxes[j]).all()]
    if need:
        q = solver.node_flux(t[need], np.stack([frames[j] for j in need]))
        for j, row in zip(need, q, strict=True):
            fluxes[j] = row


def _check_shared(scenes) -> None:
    """Refuse scenes whose :func:`shared_key` differs, naming the keys.

    Raises
    ------
    ValueError
        If two scenes differ in what a batch shares.
    """
    keys = [shared_key(sc) for sc in scenes]
    other = next((j for j, k in enumerate(keys) if k != keys[0]), None)
    if other is None:
        return
    diff = _differences(json.loads(keys[0]), json.loads(keys[other]))
    raise ValueError(
        f"run_many: scenes 0 and {other} differ in {', '.join(diff)}, which the members "
        "of a batch share (shared_key: what selects the compiled program, the frame "
        "count, and with growth the whole tube and run); run them in separate batches"
    )


def _member_values(scene) -> str:
    """Everything of ``scene`` but ``[initial]``: equal for all members of an
    ensemble, different between a sweep's points."""
    data = scene.to_dict()
    data.pop("initial", None)
    return json.dumps(data, sort_keys=True, default=str)


def _length_law(scene):
    """``L(t)`` of ``scene`` as a column ``(len(t), 1)``."""
    L0, growth = scene.length_m, scene.growth

    def length(t):
        t = np.asarray(t, dtype=float).reshape(-1, 1)
        if growth is None:
            return np.full_like(t, L0)
        return np.minimum(L0 + growth.rate_m_per_s * t, growth.final_length_m)

    return length


def _stacked(problems):
    """The members' :class:`~simulate.engine.vector_field.Problem` as one, every
    leaf with a leading axis ``M``.

    The finite-volume grid's static ``cutoff`` switch (whether the projection
    runs) must be one for all: on when any member's cut removes a mode.  For a
    member whose cut removes nothing the projection is then the identity up to
    round-off (its ``k_cut`` lies above every mode the transform keeps).
    """
    if isinstance(problems[0].grid, FDGrid):
        cut = any(p.grid.cutoff for p in problems)
        problems = [
            dataclasses.replace(p, grid=dataclasses.replace(p.grid, cutoff=cut)) for p in problems
        ]
    # each leaf keeps its kind: a network grid's wiring is integer indices
    return jax.tree_util.tree_map(
        lambda *leaves: np.stack(
            [np.asarray(v) * 1.0 if _real(v) else np.asarray(v) for v in leaves]
        ),
        *problems,  # fmt: skip
    )


def _real(v) -> bool:
    """Whether a problem's leaf is a real value (not an index array)."""
    return not np.issubdtype(np.asarray(v).dtype, np.integer)


def _periods(scene, t: float) -> float:
    return t / scene.period_s if scene.period_s else t


def _progress_bar(scene, M: int, t_end: float):
    """A bar that counts linear periods (seconds for a scene with none)."""
    from tqdm import tqdm

    desc = scene.name if M == 1 else f"{scene.name} x{M}"
    unit = "periods" if scene.period_s else "s"
    total = _periods(scene, t_end)
    fmt = "{l_bar}{bar}| {n:.0f}/{total:.0f} " + unit + " [{elapsed}<{remaining}, {rate_fmt}]"
    return tqdm(total=total, desc=desc, unit=unit[:-1], bar_format=fmt, leave=False)


def _failure_message(res, row: int, grid, length, nu, layout=None) -> str:
    """The one-line cause of a member's failure, for its result and the index."""
    t = float(res.t_stop[row])
    kind = res.message[row]
    if kind == "radius":
        A = 1.0 + res.stop[row][0]
        j = int(np.argmin(A))
        if layout is not None:
            return f"radius reached zero (a < {RADIUS_FLOOR:g} a*) {layout.where(j)}, t = {t:.6g} s"
        z = float(grid.nodes(length(np.array([t])))[0, j])
        return f"radius reached zero (a < {RADIUS_FLOOR:g} a*) at z = {z:.4g} m, t = {t:.6g} s"
    if kind == "fixed step":
        return (
            f"the fixed step dt = {nu.dt_s:.3g} s left the physical states (radius through "
            f"zero or overflow) at t = {t:.6g} s; use a smaller dt_s"
        )
    if kind == "step size collapsed":
        return f"step size collapsed below {1e-9 * max(1.0, t):.3g} s at t = {t:.6g} s"
    return f"{kind} at t = {t:.6g} s"


def _result(scene, grid, length, frames, fluxes, times, status, message, work, layout=None):
    """One member's :class:`RunResult`: everything on the final grid (a growing
    tube's earlier frames and fluxes resampled to it)."""
    if layout is not None:
        return _network_result(scene, layout, frames, fluxes, times, status, message, work)
    spectral = scene.numerics.method == "spectral"
    periodic = scene.tube.boundary == "periodic"
    N = grid.size

    def on_final(f):
        return resample(f, grid.n, spectral, periodic) if f.shape[-1] != N else f

    stack = np.stack([on_final(f) for f in frames])
    q = np.stack([on_final(f) for f in fluxes])
    t = np.asarray(times)
    Ls = length(t)
    eps = np.sqrt(stack[:, 0]) - 1.0
    tracer = {"tracer": (stack[:, 2] - 1.0) / stack[:, 0]} if stack.shape[1] == 3 else {}
    return RunResult(
        scene=scene,
        t=t,
        z=grid.nodes(Ls[-1:])[0],
        L=Ls[:, 0],
        eps=eps,
        c=stack[:, 1] / (1 + eps) ** 2,
        Q=q * (math.pi * scene.parameters.a**2),
        status=status,
        message=message,
        work=work,
        **tracer,
    )


def _network_result(scene, layout, frames, fluxes, times, status, message, work) -> RunResult:
    """A network member's :class:`RunResult`: the cells of all edges in edge order,
    the node values apart, the flux in m^3/s."""
    stack = np.stack(frames)
    t = np.asarray(times)
    cells_A, nodes_A = layout.split(stack[:, 0])
    cells_g, nodes_g = layout.split(stack[:, 1])
    eps, node_eps = np.sqrt(cells_A) - 1.0, np.sqrt(nodes_A) - 1.0
    q_cells, _ = layout.split(np.stack(fluxes))
    area = math.pi * np.asarray(scene.network.radii_m)[layout.edge] ** 2
    tracer = {}
    if stack.shape[1] == 3:
        cells_h, nodes_h = layout.split(stack[:, 2] - 1.0)
        tracer = {"tracer": cells_h / cells_A, "node_tracer": nodes_h / nodes_A}
    return RunResult(
        scene=scene,
        t=t,
        z=layout.z,
        L=np.full(len(t), scene.network.total_length_m),
        eps=eps,
        c=cells_g / (1 + eps) ** 2,
        Q=q_cells * area,
        status=status,
        message=message,
        work=work,
        edge=layout.edge,
        node_eps=node_eps,
        node_c=nodes_g / (1 + node_eps) ** 2,
        **tracer,
    )
