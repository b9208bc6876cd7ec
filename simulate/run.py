r"""Run scenes: build the solver a scene asks for, integrate, and keep the results
(:class:`~simulate.result.RunResult`).

Solvers are registered by name in :data:`SOLVERS` (``spectral``, ``fd``); both
use the same :class:`~simulate.rhs.RightHandSide` and the same stepper.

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

import json
import math

import numpy as np

from .grids import FDGrid, SpectralGrid
from .initial import initial_state, resample
from .result import RunResult
from .rhs import RightHandSide, fields
from .stepper import integrate
from .terms import assemble

__all__ = ["SOLVERS", "RunResult", "run", "run_many", "batch_key", "build_solver", "RunFailed"]


def _spectral(scene, n: int, k_cut: float):
    # The stress solve's energy-norm error at 1e-5 of the step tolerance: on the
    # Fig 3 run (n = 128) the solve then moves eps(10 T) by at most 5 % of the
    # integration error at rtol 1e-4 ... 1e-6 (mostly through the accepted steps it
    # shifts) and by 1e-4 of it at rtol 1e-8 (tests/simulate/test_elliptic.py).  The
    # floor is near the solve's round-off (about 1e-11 in the energy norm).
    return SpectralGrid(n, k_cut=k_cut, rtol=max(1e-5 * scene.numerics.rtol, 1e-13))


def _fd(scene, n: int, k_cut: float):
    return FDGrid(n, boundary=scene.tube.boundary, k_cut=k_cut)


#: Grid constructors by ``[numerics] method``.
SOLVERS = {"spectral": _spectral, "fd": _fd}


class RunFailed(RuntimeError):
    """A run stopped early; ``result`` holds what it had computed."""

    def __init__(self, message: str, result: RunResult):
        super().__init__(message)
        self.result = result


def _k_cut(scene) -> float:
    nu = scene.numerics
    if nu.regularisation == "resolve" or scene.band_edge_k_per_m is None:
        return math.inf
    return nu.cutoff_fraction * scene.band_edge_k_per_m


def build_solver(scene, n: int | None = None):
    """``(grid, rhs)`` for ``scene`` with ``n`` points (default: the scene's)."""
    grid = SOLVERS[scene.numerics.method](scene, n or scene.numerics.n, _k_cut(scene))
    terms = assemble(scene.parameters, scene.effects, scene.coupling)
    inflow = None
    if scene.tube.boundary == "flow":
        f, area = scene.flow, math.pi * scene.parameters.a**2

        def inflow(t):
            return (f.J_net + f.J_osc * np.cos(f.omega_rad_per_s * np.asarray(t))) / area

    return grid, RightHandSide(terms, grid, inflow)


#: A radius below this fraction of a* counts as zero: the error control would
#: otherwise shrink the step towards the singularity until it gives up.
RADIUS_FLOOR = 1e-3


def _check(grid, L_of_t):
    def check(t, y):
        # one vectorised test for the batch; a message only for members that fail
        low = ~(y[:, 0] > RADIUS_FLOOR**2)
        out: list[str | None] = [None] * y.shape[0]
        for i in np.flatnonzero(low.any(axis=1)):
            j = int(np.argmax(low[i]))
            z = float(grid.nodes(L_of_t(t[i : i + 1]))[0, j])
            where = f"at z = {z:.4g} m, t = {t[i]:.6g} s"
            out[i] = f"radius reached zero (a < {RADIUS_FLOOR:g} a*) {where}"
        return out

    return check


def batch_key(scene) -> str:
    """What must be equal for scenes to be integrated as one batch.

    Everything but the ``[initial]`` section: the members of a batch share the
    solver, the tube (and its growth) and the save times, and differ only in
    their initial states (seeds, noise, modes).
    """
    data = scene.to_dict()
    data.pop("initial", None)
    return json.dumps(data, sort_keys=True, default=str)


def run(scene, *, progress: bool = False) -> RunResult:
    """Integrate ``scene`` and return its :class:`RunResult`.

    Raises
    ------
    RunFailed
        If the run stopped early (the result up to that time is attached).
    """
    (result,) = run_many([scene], progress=progress)
    if result.status != "ok":
        raise RunFailed(result.message, result)
    return result


def run_many(scenes, *, progress: bool = False) -> list[RunResult]:
    """Integrate scenes that differ only in ``[initial]`` as one batch.

    The stepper advances all members as one array (one right-hand-side call
    per stage for the batch), each with its own step size and error control,
    so every member meets its tolerance; a member that fails leaves the batch
    and its result (``status == "failed"``) holds what it had computed.

    In each result's ``work``, ``steps`` and ``rejected`` are the member's own;
    ``nfev`` (right-hand-side calls) and ``wall_s`` are the batch's, shared by
    ``batch_size`` members.

    Raises
    ------
    ValueError
        If the scenes differ in more than ``[initial]`` (see :func:`batch_key`).
    InitialStateError
        If a member's initial state is invalid (nothing is run).
    """
    scenes = list(scenes)
    if not scenes:
        return []
    if len({batch_key(sc) for sc in scenes}) > 1:
        raise ValueError("run_many: the scenes differ in more than [initial]")
    scene = scenes[0]
    M = len(scenes)
    nu, tube = scene.numerics, scene.tube
    L0 = tube.length_m
    growth = scene.growth
    t_save = np.arange(
        0.0, scene.run.t_end_s + 0.5 * scene.run.save_every_s, scene.run.save_every_s
    )
    t_save[-1] = min(t_save[-1], scene.run.t_end_s)

    def length(t):
        t = np.asarray(t, dtype=float).reshape(-1, 1)
        if growth is None:
            return np.full_like(t, L0)
        return np.minimum(L0 + growth.rate_m_per_s * t, growth.final_length_m)

    # Segments between refinements (one segment without growth).
    bounds = [0.0]
    sizes = [nu.n]
    if growth is not None:
        L_seg = L0
        while 2 * L_seg < growth.final_length_m:
            L_seg *= 2
            bounds.append((L_seg - L0) / growth.rate_m_per_s)
            sizes.append(sizes[-1] * 2)
    bounds.append(math.inf)

    bar = None
    if progress:
        from tqdm import tqdm

        desc = scene.name if M == 1 else f"{scene.name} x{M}"
        bar = tqdm(total=float(t_save[-1]), unit="s", desc=desc, leave=False)

    def report(tmin):
        if bar is not None:
            bar.update(tmin - bar.n)

    frames: list[list[np.ndarray]] = [[] for _ in range(M)]
    times: list[list[float]] = [[] for _ in range(M)]
    status, message = ["ok"] * M, [""] * M
    work = [
        {"steps": 0, "rejected": 0, "nfev": 0, "wall_s": 0.0, "batch_size": M} for _ in range(M)
    ]
    # the step sizes the controller chose, over all segments (the clipped last step aside)
    h_min, h_max = np.full(M, np.inf), np.zeros(M)
    h_sum, h_count = np.zeros(M), np.zeros(M, dtype=int)
    live = list(range(M))  # members still running, in the order of ``y``
    y = None
    grid = rhs = None
    spectral = nu.method == "spectral"
    periodic = tube.boundary == "periodic"
    for seg, n in enumerate(sizes):
        grid, rhs = build_solver(scene, n)
        t0 = bounds[seg]
        if y is None:
            y = np.concatenate(
                [initial_state(sc.initial, tube.boundary, grid, L0, rhs) for sc in scenes]
            )
        else:
            y = resample(y, n, spectral, periodic)
        inside = t_save[(t_save > t0) & (t_save <= bounds[seg + 1])]
        seg_t = np.concatenate([[t0], inside])
        if t0 < bounds[seg + 1] < t_save[-1]:
            seg_t = np.concatenate([seg_t, [bounds[seg + 1]]])
        if len(seg_t) < 2:
            continue
        res = integrate(
            rhs,
            y,
            seg_t,
            length=length,
            method=nu.stepper,
            rtol=nu.rtol,
            atol=nu.atol,
            dt=nu.dt_s,  # without it, the first step from Hairer's estimate
            check=_check(grid, length),
            progress=report,
        )
        st = res.stats
        h_min[live] = np.minimum(h_min[live], st.h_min)
        h_max[live] = np.maximum(h_max[live], st.h_max)
        h_sum[live] += st.h_sum
        h_count[live] += st.h_count
        survivors = []
        for row, i in enumerate(live):
            work[i]["steps"] += int(st.steps[row])
            work[i]["rejected"] += int(st.rejected[row])
            work[i]["nfev"] += int(st.nfev)
            work[i]["wall_s"] += st.wall_s
            saved = int(res.saved[row])
            keep = np.isin(seg_t[:saved], t_save)
            keep[0] = seg == 0
            for j in np.flatnonzero(keep):
                frames[i].append(res.y[row, j])
                times[i].append(seg_t[j])
            if res.status[row] != "ok":
                status[i], message[i] = "failed", res.message[row]
            else:
                survivors.append((row, saved))
        live = [live[row] for row, _ in survivors]
        if not live:
            break
        y = np.stack([res.y[row, saved - 1] for row, saved in survivors])
    if bar is not None:
        bar.close()
    # iterations of the spectral stress solve, summed over the batch's calls
    solve_iterations = int(getattr(grid, "iterations", 0))
    results = []
    for i, sc in enumerate(scenes):
        work[i]["solve_iterations"] = solve_iterations
        chose = h_count[i] > 0
        work[i] |= {
            "dt_min_s": float(h_min[i]) if chose else None,
            "dt_mean_s": float(h_sum[i] / h_count[i]) if chose else None,
            "dt_max_s": float(h_max[i]) if chose else None,
        }
        results.append(
            _result(sc, grid, rhs, length, frames[i], times[i], status[i], message[i], work[i])
        )
    return results


def _result(scene, grid, rhs, length, frames, times, status, message, work) -> RunResult:
    """One member's :class:`RunResult`: everything on the final grid, fluxes from the saves."""
    spectral = scene.numerics.method == "spectral"
    periodic = scene.tube.boundary == "periodic"
    N = grid.size
    stack = np.stack(
        [resample(f, grid.n, spectral, periodic) if f.shape[-1] != N else f for f in frames]
    )
    t = np.asarray(times)
    Ls = length(t)
    Q = _node_flux(rhs, grid, t, stack, Ls) * (math.pi * scene.parameters.a**2)
    eps, g = fields(stack)
    return RunResult(
        scene=scene,
        t=t,
        z=grid.nodes(Ls[-1:])[0],
        L=Ls[:, 0],
        eps=eps,
        c=g / (1 + eps) ** 2,
        Q=Q,
        status=status,
        message=message,
        work=work,
    )


def _node_flux(rhs, grid, t, y, L, chunk: int = 256):
    """Volume flux per reference area at the nodes (faces averaged) of frames
    ``y`` ``(F, 2, N)`` at times ``t`` ``(F,)`` and lengths ``L`` ``(F, 1)``.

    The frames go through the right-hand side's batched flux ``chunk`` at a
    time: one call per frame cost ~0.18 s (FD) and ~1.3 s (spectral) for the
    2001 frames of a 200-period run, as much as the run's share of a batch of
    300; batched it is 5-9 times cheaper (measured 2026-12-13).
    """
    parts, lefts = [], []
    for i in range(0, len(t), chunk):
        _, qi, q_left = rhs.stress_and_flux(t[i : i + chunk], y[i : i + chunk], L[i : i + chunk])
        parts.append(qi)
        lefts.append(q_left)
    q = np.concatenate(parts)
    if not isinstance(grid, FDGrid):
        return q
    if grid.periodic:
        return 0.5 * (q + np.roll(q, 1, axis=-1))
    out = np.empty((len(t), grid.size))
    out[:, 1:-1] = 0.5 * (q[:, 1:] + q[:, :-1])
    if lefts[0] is not None:
        out[:, 0] = np.concatenate(lefts)  # the imposed inflow
    else:
        out[:, 0] = q[:, 0] if grid.fixed_left else 0.0
    out[:, -1] = q[:, -1] if grid.fixed_right else 0.0
    return out
