r"""Time integration by diffrax, compiled whole, batched by ``vmap``, run in chunks.

:func:`integrate` advances a batch of states ``X0`` of shape ``(M, ...)`` under
a vector field ``f(t, X, args)`` of one member, saving at ``t_save``.  Each
member has its own step size, error control, and result: a member that fails
(a radius through zero, a step size that collapses, too many steps) stops
and the others go on.

The members share ``args`` and ``t_save``, or each has its own: with
``batched_args=True`` every array leaf of ``args`` has a leading axis ``M``
(a sweep's parameter values, lengths, cut-off wavenumbers), and a ``t_save``
of shape ``(M, n_save)`` gives each member its own save times (the same count:
the chunks have one shape), so its start, end, step floor and the
controller's end are its own.  Both are static in the compiled chunk (``vmap``
maps the axis or broadcasts the shared value): the shared case is the program
it always was, and a batch of members is one more program, whatever its values.

The run is cut into *chunks* of a fixed number of save times (``chunk`` frames):
one compiled call integrates all members over one chunk, starting from where
the last one stopped (the state, the PI controller's memory and the step it
proposed), so a chunked run takes the steps of an unchunked one except that
each chunk's last step ends on the chunk's end.  Between chunks, and only
there, Python runs: the progress bar, the frames to the host, an interrupt.
Every chunk has the same shapes, so a run compiles one program whatever its
length; the first chunk starts each member with Hairer's first-step estimate
in the same program.  Observables of the state (the flux, for a run) can be
computed at every frame (``observe``) by a second, small program that maps it over
the chunk's saved states: evaluated inside diffrax's save loop it cost about
10-17 % of a Fig 3 run (fd n = 256; measured under load), and it made the chunk
program larger to compile (its StableHLO 0.37 MB, 0.27 MB without).

Methods (``[numerics] stepper``), each with its source:

* ``dopri5``: Dormand & Prince (1980), *J. Comput. Appl. Math.* 6, 19-26;
  order 5, an embedded order-4 estimate, FSAL; dense output of order 4
  (Shampine 1986).  :class:`diffrax.Dopri5`.
* ``tsit5``: Tsitouras (2011), *Comput. Math. Appl.* 62, 770-775; order 5,
  FSAL.  :class:`diffrax.Tsit5`.
* ``bs32``: Bogacki & Shampine (1989), *Appl. Math. Lett.* 2, 321-325; order
  3, an embedded order-2 estimate, FSAL; cubic Hermite dense output.
  :class:`diffrax.Bosh3`.
* ``kvaerno5``: Kværnø (2004), *BIT* 44, 489-502; implicit (ESDIRK), A- and
  L-stable, order 5, an embedded order-4 estimate, FSAL; cubic Hermite dense
  output; the Jacobian by autodiff, dense.  For stiff runs (``regularisation =
  "resolve"`` on fine grids); :mod:`simulate.engine.implicit`.

The error control is :class:`~simulate.engine.controller.FieldController`
(the size of the whole deviation sets the scale); with ``dt`` the steps are
fixed (``t0 + j dt``) and not controlled.
"""

from __future__ import annotations

import importlib
import threading
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from simulate.engine import exported
from simulate.engine.controller_state import fresh_state
from simulate.engine.jaxconfig import jax, jnp
from simulate.padding import bucket

if TYPE_CHECKING:
    import diffrax

# diffrax (with equinox, optimistix, lineax: 0.6 s) is imported where a program
# is traced, not here: a process whose programs come from the store of exported
# programs (simulate.engine.exported) runs without it.

__all__ = ["METHODS", "Method", "Integration", "integrate", "STOP"]

#: Set by a signal handler (``simulate run``'s, for SIGINT and SIGTERM) to stop every
#: solve of the process at the end of its chunk, as a Ctrl-C does.  A flag beside the
#: handler's ``KeyboardInterrupt``, because Python runs a handler between any two
#: bytecodes, finalizers included, and an exception raised in a finalizer is printed
#: and dropped ("Exception ignored in ..."): the run would go on to its end.
STOP = threading.Event()


@dataclass(frozen=True)
class Method:
    """A Runge--Kutta pair: its diffrax solver, the order ``q`` of its error
    estimate (for the controller) and the new stages per step.

    ``implicit``: the solver takes tolerances for its Newton iterations
    (``solver(rtol, atol)``; none: the controller's), and a step costs
    :data:`~simulate.engine.implicit.RHS_PER_STEP` right-hand sides and a
    Jacobian.
    """

    name: str
    source: str  # "module:attribute" of the solver's constructor, imported when used
    q: int
    stages: int
    implicit: bool = False
    rhs: int | None = None  # per attempted step, if not ``stages``

    @property
    def solver(self) -> Callable[..., diffrax.AbstractSolver]:
        """The solver's constructor."""
        module, name = self.source.split(":")
        return getattr(importlib.import_module(module), name)

    @property
    def rhs_per_step(self) -> int:
        """Right-hand sides per attempted step."""
        return self.stages if self.rhs is None else self.rhs

    def make(self, fixed: bool, rtol, atol) -> diffrax.AbstractSolver:
        """The solver; with ``fixed`` steps an implicit one gets ``rtol``, ``atol``."""
        return self.solver(rtol, atol) if self.implicit and fixed else self.solver()


METHODS: dict[str, Method] = {
    "dopri5": Method("dopri5", "diffrax:Dopri5", q=5, stages=6),
    "tsit5": Method("tsit5", "diffrax:Tsit5", q=5, stages=6),
    "bs32": Method("bs32", "diffrax:Bosh3", q=3, stages=3),
    # 14 = simulate.engine.implicit.RHS_PER_STEP (two linearisations, two chord
    # iterations of six stages; a test keeps the two equal)
    "kvaerno5": Method(
        "kvaerno5", "simulate.engine.implicit:kvaerno5", q=5, stages=6, implicit=True, rhs=14
    ),
}


@dataclass
class Integration:
    """Saved states and what happened to each member.

    ``t`` is the save times as given (``(n_save,)`` or ``(M, n_save)``); ``y``
    has shape ``(M, n_save, ...)``; frames a member did not reach are NaN.
    ``status[i]`` is ``"ok"`` or ``"failed"`` and ``message[i]`` says why;
    ``stop[i]`` is the state where a failed member stopped and ``t_stop[i]`` its time.
    ``steps``, ``rejected`` and the chosen step sizes are per member; ``nfev``
    counts right-hand sides per member from the steps (``stages`` per step, one
    per chunk start, two for the first step's estimate; an implicit method's
    per step, and ``extra["jacobians"]``, one per attempted step).  ``wall_s`` is the
    integration only, ``compile_s`` the compilation of its programs (the chunk's and
    ``observe``'s; zero when they came from this process's or the disk's cache).
    """

    t: np.ndarray
    y: np.ndarray
    status: list[str]
    message: list[str]
    saved: np.ndarray
    steps: np.ndarray
    rejected: np.ndarray
    nfev: np.ndarray
    h_min: np.ndarray
    h_max: np.ndarray
    h_mean: np.ndarray
    t_stop: np.ndarray
    stop: np.ndarray
    wall_s: float = 0.0
    compile_s: float = 0.0
    interrupted: bool = False
    extra: dict = field(default_factory=dict)


def _event(floor: float | None, fixed: bool):
    """The event that stops a member: its radius below ``floor`` somewhere, or (fixed
    steps, which cannot reject) a state that is no longer finite."""

    import diffrax

    def cond(t, y, args, **kwargs):
        stop = jnp.asarray(False)
        if floor is not None:
            stop = stop | (jnp.min(y[0]) <= floor * floor - 1.0)
        if fixed:
            stop = stop | ~jnp.isfinite(jnp.sum(y))
        return stop

    return diffrax.Event(cond)


def _controller(method: Method, rtol, atol, t_end, dtmin):
    from simulate.engine.controller import FieldController

    return FieldController(rtol, atol, q=method.q, t_end=t_end, dtmin=dtmin)


@jax.jit(static_argnames=("f", "method", "fixed", "floor", "max_steps", "batched_args"))
def _chunk(
    X0,
    t0,
    t1,
    ts,
    args,
    rtol,
    atol,
    dt0,
    state,
    dtmin,
    *,
    f,
    method,
    fixed,
    floor,
    max_steps,
    batched_args,
):
    """One chunk for every member: saves at ``ts``, the end state and the counts.

    A member with ``dt0 <= 0`` starts here: its first step from Hairer's
    estimate (two right-hand sides), its controller state fresh.  So a run
    compiles this one program, whatever its length.  ``t0``, ``t1``, ``dtmin``
    (scalars) and ``ts`` (``(chunk,)``) are shared, or per member with a
    leading axis ``M`` (``ts`` then ``(M, chunk)``); ``args`` is per member
    with ``batched_args``.
    """
    import diffrax

    m = METHODS[method]

    def one(x0, h0, st, t0, t1, ts, dtmin, args):
        saveat = diffrax.SaveAt(ts=ts, t1=True, controller_state=not fixed)
        solver = m.make(fixed, rtol, atol)
        held = st  # fixed steps: the placeholder goes back out as it came in
        if fixed:
            ctrl, st = diffrax.ConstantStepSize(), None
        else:
            ctrl = _controller(m, rtol, atol, t1, dtmin)
            first = h0 <= 0
            h_first = ctrl.first_step(diffrax.ODETerm(f), t0, x0, args, solver.func, m.q, first)
            h0 = jnp.where(first, h_first, h0)
            st = jax.tree_util.tree_map(
                lambda new, old: jnp.where(first, new, old), fresh_state(h0), st
            )
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(f),
            solver,
            t0,
            t1,
            h0,
            x0,
            args,
            saveat=saveat,
            stepsize_controller=ctrl,
            adjoint=diffrax.ForwardMode(),
            event=_event(floor, fixed),
            max_steps=max_steps,
            throw=False,
            controller_state=st,
        )
        ys = sol.ys
        stats = (sol.stats["num_accepted_steps"], sol.stats["num_rejected_steps"])
        # The same pytree as came in: a ``None`` here (ConstantStepSize keeps no
        # state) gave the next chunk's call a leaf fewer, which an exported
        # program, fixed to its first call's structure, refused.
        new_state = held if fixed else sol.controller_state
        return ys[:-1], ys[-1], sol.ts[-1], sol.result._value, stats, new_state

    times = 0 if jnp.ndim(ts) == 2 else None  # per member, or shared
    axes = (0, 0, 0, times, times, times, times, 0 if batched_args else None)
    operands = (X0, dt0, state, t0, t1, ts, dtmin, args)
    if X0.shape[0] == 1:
        # One member: the solve itself, not its vmap.  Batching diffrax's while
        # loops was half of the tracing (1.3 of 2.9 s) and put a select around
        # every update of the loop.  The arithmetic is the same but fused
        # differently: a run alone and in a batch agree to ~1e-11, not bitwise.
        first = [
            x if axis is None else jax.tree_util.tree_map(lambda a: a[0], x)
            for x, axis in zip(operands, axes, strict=True)
        ]
        return jax.tree_util.tree_map(lambda a: jnp.asarray(a)[None], one(*first))
    return jax.vmap(one, in_axes=axes)(*operands)


@jax.jit(static_argnames=("observe", "batched_args"))
def _observe_chunk(X0, t0, ys, ts, args, *, observe, batched_args):
    """``observe`` at a chunk's start ``(X0, t0)`` and at its saves ``(ys, ts)``
    for every member: a pytree of leaves ``(M, chunk + 1, ...)``."""
    frames = jnp.concatenate([X0[:, None], ys], axis=1)
    t0 = jnp.broadcast_to(t0, (X0.shape[0],)) if jnp.ndim(t0) == 0 else t0
    times = jnp.concatenate([t0[:, None], jnp.broadcast_to(ts, ys.shape[:2])], axis=1)

    def one(frames, times, args):
        return jax.vmap(observe, in_axes=(0, 0, None))(times, frames, args)

    return jax.vmap(one, in_axes=(0, 0, 0 if batched_args else None))(frames, times, args)


#: XLA's options for a program that does not batch a solve: the older CPU
#: emitters (the MLIR fusion emitters are jaxlib 0.10's default).  Measured on
#: the Fig 3 tube, 2026-12-20: one member (fd n = 256) compiles in 1.7 s against
#: 3.0 s, spectral n = 128 in 2.0 against 3.6 s, the flux program in 0.3 against
#: 0.6 s (tests/benchmarks/bench_compile.py), and a run alone is no slower (10
#: periods, work.wall_s median of 5 in three interleaved rounds: 22.5-24.7
#: against 22.0-26.6 ms); but a batch of 8 ran up to 45 % slower per run
#: (20.8-24.5 against 16.9-20.8 ms), so a batch's solve keeps the default.
UNBATCHED_OPTIONS = {"xla_cpu_use_fusion_emitters": False}


def _compiled(fn, *args, batched: bool = False, **static):
    """``fn(*args, **static)`` compiled, and the seconds that took: from this
    process's programs, the store of exported programs, or traced and compiled
    (:func:`simulate.engine.exported.compiled`; XLA's disk cache then supplies
    the machine code).  ``batched``: the program is a ``vmap`` of solves (it
    keeps XLA's default emitters, :data:`UNBATCHED_OPTIONS`)."""
    options = None if batched else UNBATCHED_OPTIONS
    return exported.compiled(fn, args, static, name=fn.__name__, options=options)


def integrate(
    f: Callable,
    X0,
    t_save,
    args=None,
    *,
    batched_args: bool = False,
    method: str = "dopri5",
    rtol: float = 1e-6,
    atol: float = 1e-14,
    dt: float | None = None,
    dt_min: float = 1e-9,
    radius_floor: float | None = None,
    max_steps: int = 200_000,
    chunk: int | None = None,
    observe: Callable | None = None,
    observe_from=None,
    progress: Callable[[float], None] | None = None,
) -> Integration:
    """Integrate ``dX/dt = f(t, X, args)`` for a batch, saving at ``t_save``.

    The batch is integrated as :func:`batch_size` members (the first repeated),
    so that nearby batch sizes share one compiled program; what is returned is
    the given members' alone.

    Parameters
    ----------
    f
        The vector field of one member, a pure JAX function; its identity is
        part of the compiled program (pass the same function to reuse it).
    X0
        Initial states ``(M, ...)`` at ``t_save[0]`` (each member's own first time).
    t_save
        Increasing save times, the last the final time: ``(n_save,)`` shared by
        the members, or ``(M, n_save)``, a row per member (the same count, any
        times: a member's start, end and ``dt_min`` floor are then its own).
    args
        A pytree of traced values (new values reuse the program): shared by the
        members, or with ``batched_args`` one value per member, every array leaf
        with a leading axis ``M``.
    batched_args
        Whether ``args`` is per member (``vmap`` maps its leading axis);
        static: it selects the compiled program.
    dt
        Fixed step size (no error control) if given.
    dt_min
        A step below ``dt_min * max(1, t_end)`` fails the member (its own
        ``t_end``).
    radius_floor
        If given, a member whose ``1 + X[0]`` falls to ``radius_floor**2`` or
        below somewhere stops with the message the caller writes
        (``status == "failed"``, ``message == "stopped"``).
    max_steps
        Per member and chunk; more fail the member.
    observe
        ``observe(t, X, args)`` of one member, saved with every frame (a pytree of
        arrays; in ``extra["observed"]``, shape ``(M, n_save, ...)``, NaN where not
        reached; frame 0 included).  Part of the compiled program, like ``f``.
    observe_from
        With ``observe``: a time (or one per member) before which frames need not
        be observed.  A chunk whose saves all lie before it, for every member,
        skips the observe program and its frames stay NaN in ``extra["observed"]``
        (``None`` if no chunk was observed).  Default: every frame.
    chunk
        Save times per compiled call; default :func:`chunk_size`.
    progress
        Called with the time reached after every chunk (the first member's,
        with save times per member: all members are at the same frame).

    Raises
    ------
    ValueError
        If ``t_save`` or a leaf of a batched ``args`` has not ``M`` rows.
    """
    X0 = np.asarray(X0, dtype=float)
    t_save = np.asarray(t_save, dtype=float)
    given = X0.shape[0]
    validate_members(given, t_save, args, batched_args)
    M = batch_size(given)
    if M > given:
        X0, t_save, args = _padded(X0, t_save, args, batched_args, M)
    n_save = t_save.shape[-1]
    if t_save.ndim == 2:  # each member's start and end, (M,)
        t_first, t_end = t_save[:, 0].copy(), t_save[:, -1].copy()
    else:
        t_first, t_end = float(t_save[0]), float(t_save[-1])
    t_rows = np.broadcast_to(t_save, (M, n_save))  # the host's view: a row per member
    out = np.full((M, n_save) + X0.shape[1:], np.nan)
    out[:, 0] = X0
    status, message = ["ok"] * M, [""] * M
    saved = np.ones(M, dtype=int)
    steps = np.zeros(M, dtype=int)
    rejected = np.zeros(M, dtype=int)
    starts = np.zeros(M, dtype=int)  # right-hand sides outside the steps, per member
    t_stop = np.broadcast_to(t_end, (M,)).astype(float)
    stop = X0.copy()
    fixed = dt is not None
    if chunk is None:
        chunk = chunk_size(n_save - 1, X0[0].size * M)
    res = Integration(
        t_save,
        out,
        status,
        message,
        saved,
        steps,
        rejected,
        np.zeros(M, dtype=int),
        np.full(M, np.nan),
        np.full(M, np.nan),
        np.full(M, np.nan),
        t_stop,
        stop,
    )
    if n_save < 2 or M == 0:
        return _first(res, given)
    rtol_j, atol_j = jnp.asarray(rtol), jnp.asarray(atol)
    dtmin = jnp.asarray(dt_min * np.maximum(1.0, np.abs(t_end)))
    wall = compile_s = 0.0
    live = np.ones(M, dtype=bool)
    X = X0
    if fixed:
        h = np.full(M, float(dt))
        state = jnp.zeros(M)  # unused by fixed steps; a placeholder of fixed shape
    else:
        h = np.full(M, -1.0)  # first steps from Hairer's estimate, in the chunk
        state = fresh_state(jnp.asarray(h))
    observed = None
    chunk_fn = observe_fn = None
    i0 = 0
    t_grid = t_first  # fixed steps: the time the state X is at
    # the earliest member's: a chunk is observed if any member may need it
    watch_from = None if observe_from is None else float(np.min(observe_from))
    try:
        while i0 < n_save - 1:
            i1 = min(i0 + chunk, n_save - 1)
            if fixed:  # chunks end on the step grid t_first + j dt, after their saves
                i1, on_grid = _fixed_chunk_end(t_rows, t_first, dt, i0, i1)
            ts = t_save[..., i0 + 1 : i1 + 1]
            t0, t1 = t_save[..., i0], t_save[..., i1]
            if fixed:
                t0 = t_grid  # where the last chunk's steps ended
                if on_grid is not None:
                    on_grid = on_grid if t_save.ndim == 2 else on_grid[0]
                    t1 = np.where(t1 < t_end, np.minimum(on_grid, t_end), t1)
                t_grid = t1
                # A chunk from grid point to grid point: k steps of (t1 - t0) / k, dt
                # to round-off (diffrax's steps from t0 by dt can fall an ulp short
                # of t1 and add a sliver).  Otherwise dt, the last step clipped.
                n_steps = (t1 - t0) / dt
                whole = np.abs(n_steps - np.round(n_steps)) < 1e-9
                h = np.where(whole, (t1 - t0) / np.maximum(1.0, np.round(n_steps)), dt)
                h = np.broadcast_to(h, (M,)).astype(float)
            k = ts.shape[-1]
            pad = chunk - k  # the last chunk: repeat its end (same shapes)
            ts_c = np.concatenate([ts, np.repeat(ts[..., -1:], pad, axis=-1)], -1) if pad else ts
            call_args = (
                X,
                jnp.asarray(t0),
                jnp.asarray(t1),
                jnp.asarray(ts_c),
                args,
                rtol_j,
                atol_j,
                jnp.asarray(h),
                state,
                dtmin,
            )
            static = dict(
                f=f,
                method=method,
                fixed=fixed,
                floor=radius_floor,
                max_steps=max_steps,
                batched_args=batched_args,
            )
            if chunk_fn is None:
                chunk_fn, spent = _compiled(_chunk, *call_args, batched=M > 1, **static)
                compile_s += spent
            t_clock = _time.perf_counter()
            X_start = call_args[0]
            ys, y_end, t_last, result, (acc, rej), state = chunk_fn(*call_args)
            watch = observe is not None and (
                observe_from is None or float(np.max(t_save[..., i1])) >= watch_from
            )
            if watch:  # at the chunk's start and its saves
                obs_args = (X_start, call_args[1], ys, call_args[3], args)
                if observe_fn is None:  # the chunk's time is integration, not compilation
                    jax.block_until_ready(ys)
                    wall += _time.perf_counter() - t_clock
                    observe_fn, spent = _compiled(
                        _observe_chunk, *obs_args, observe=observe, batched_args=batched_args
                    )
                    compile_s += spent
                    t_clock = _time.perf_counter()
                obs = jax.tree_util.tree_map(np.asarray, observe_fn(*obs_args))
            ys, y_end, t_last, result = (np.asarray(a) for a in (ys, y_end, t_last, result))
            if watch:
                if observed is None:  # the start of the first observed chunk is frame i0
                    observed = jax.tree_util.tree_map(
                        lambda o, at=i0: _frames(o[:, 0], n_save, at), obs
                    )
                obs = jax.tree_util.tree_map(lambda o: o[:, 1:], obs)
            acc, rej = np.asarray(acc), np.asarray(rej)
            wall += _time.perf_counter() - t_clock
            starts += 1  # the solver's first stage
            if not fixed:  # Hairer's two, only where a member starts
                starts += 2 * (h <= 0)  # the dt0 this chunk was given
            starts += METHODS[method].implicit  # an implicit one's: two chord iterations
            ok_frames = np.isfinite(ys[:, :k].reshape(M, k, -1)).all(axis=-1)
            for i in np.flatnonzero(live):
                steps[i] += acc[i]
                rejected[i] += rej[i]
                good = result[i] == 0
                n_ok = k if good else int(np.argmin(ok_frames[i])) if not ok_frames[i].all() else k
                out[i, i0 + 1 : i0 + 1 + n_ok] = ys[i, :n_ok]
                if watch:
                    for o_all, o in zip(
                        jax.tree_util.tree_leaves(observed),
                        jax.tree_util.tree_leaves(obs),
                        strict=True,
                    ):
                        o_all[i, i0 + 1 : i0 + 1 + n_ok] = o[i, :n_ok]
                saved[i] = i0 + 1 + n_ok
                if not good:
                    live[i] = False
                    status[i] = "failed"
                    message[i] = _failure(int(result[i]), fixed)
                    last = i0 + n_ok  # the last frame saved
                    reached = np.isfinite(t_last[i]) and np.isfinite(y_end[i]).all()
                    t_stop[i] = float(t_last[i]) if reached else float(t_rows[i, last])
                    stop[i] = y_end[i] if reached else out[i, last]
            if not fixed:
                h = np.asarray(state[5])
            # a stopped member rides along at the uniform state (a few cheap steps)
            X = np.where(live[(slice(None),) + (None,) * (X0.ndim - 1)], y_end, 0.0)
            if not fixed:
                h = np.where(live, h, t_end - t_first)
            i0 = i1
            if progress is not None:
                progress(float(t_rows[0, i1]))
            if STOP.is_set():
                raise KeyboardInterrupt
            if not live.any():
                break
    except KeyboardInterrupt:
        res.interrupted = True
    res.wall_s, res.compile_s = wall, compile_s
    res.extra["observed"] = observed
    if not fixed:
        _, h_min, h_max, h_sum, count, *_ = state
        h_min, h_max, h_sum, count = (np.asarray(a) for a in (h_min, h_max, h_sum, count))
        chose = count > 0
        res.h_min = np.where(chose, h_min, np.nan)
        res.h_max = np.where(chose, h_max, np.nan)
        res.h_mean = np.where(chose, h_sum / np.maximum(count, 1), np.nan)
    else:
        res.h_min = res.h_max = res.h_mean = np.full(M, float(dt))
    m = METHODS[method]
    res.nfev = m.rhs_per_step * (steps + rejected) + starts
    if m.implicit:  # one dense Jacobian per attempted step
        res.extra["jacobians"] = steps + rejected
    return _first(res, given)


def batch_size(members: int) -> int:
    r"""The batch ``members`` are integrated as: the least size at least ``members``
    of the form :math:`2^k` or :math:`3 \cdot 2^k` (1, 2, 3, 4, 6, 8, 12, 16, 24, ...).

    Every batch size is a compiled program of its own (3-8 s to compile a Fig 3
    batch), so batch sizes that differ by a few share one: an ensemble's
    batches of 8 and 7 (300 seeds) are one program, and so are a sweep's merged
    batches of 5 and 6.  The extra members, copies of the first, cost under half
    as much again (17 in 24: 41 %; 7 in 8: 14 %), against a compile saved.
    """
    return bucket(members)


def _padded(X0: np.ndarray, t_save: np.ndarray, args, batched_args: bool, M: int):
    """``X0``, per-member ``t_save`` and batched ``args`` of ``M`` members: the given
    ones, then copies of the first (which fail or finish as it does)."""

    def pad(a):
        a = np.asarray(a)
        return np.concatenate([a, np.repeat(a[:1], M - a.shape[0], axis=0)])

    if t_save.ndim == 2:
        t_save = pad(t_save)
    if batched_args:
        args = jax.tree_util.tree_map(pad, args)
    return pad(X0), t_save, args


def _first(res: Integration, M: int) -> Integration:
    """``res`` of its first ``M`` members (the batch's padding dropped)."""
    if res.y.shape[0] == M:
        return res

    def cut(a):
        return a[:M]

    return replace(
        res,
        t=res.t[:M] if res.t.ndim == 2 else res.t,
        **{name: cut(getattr(res, name)) for name in _PER_MEMBER},
        extra={key: jax.tree_util.tree_map(cut, value) for key, value in res.extra.items()},
    )


#: The fields of :class:`Integration` with a row per member (``t`` has one only
#: when each member has its own save times).
_PER_MEMBER = ("y", "status", "message", "saved", "steps", "rejected", "nfev",
               "h_min", "h_max", "h_mean", "t_stop", "stop")  # fmt: skip


def validate_members(M: int, t_save: np.ndarray, args, batched_args: bool) -> None:
    """Check that per-member ``t_save`` and ``args`` have one row per member.

    Raises
    ------
    ValueError
        Naming the argument and the shapes.
    """
    if t_save.ndim not in (1, 2) or (t_save.ndim == 2 and t_save.shape[0] != M):
        raise ValueError(
            f"t_save: expected (n_save,) or ({M}, n_save) for {M} members, got {t_save.shape}"
        )
    if batched_args:
        for path, leaf in jax.tree_util.tree_leaves_with_path(args):
            shape = jnp.shape(leaf)
            if not shape or shape[0] != M:
                name = jax.tree_util.keystr(path)
                raise ValueError(
                    f"args{name}: batched_args needs a leading axis of {M} members, got {shape}"
                )


def _frames(first: np.ndarray, n_save: int, at: int = 0) -> np.ndarray:
    """An array for one observable at every save, NaN but frame ``at``."""
    out = np.full((first.shape[0], n_save) + first.shape[1:], np.nan)
    out[:, at] = np.asarray(first)
    return out


#: Save times per compiled call: runs of any length share one program; 64 frames
#: (6.4 periods at the scenes' save interval) keep a chunk's clipped last step
#: below 1 % of the steps and the Python between chunks below 1 % of the time.
CHUNK = 64


def _fixed_chunk_end(t_rows, t_first, dt: float, i0: int, i1: int):
    """``(i1, ends)``: the last save of a fixed-step chunk and, per member, the grid
    point ``t_first + j dt`` the chunk ends on, the first at or after that save.

    The chunk's steps end there, so the next chunk starts on the grid and the
    steps are those of one solve.  That needs no save of the next chunk before
    the end: ``i1`` is the last save in ``(i0, i1]`` (the last of all, or one
    whose grid point comes before the save after it, for every member).  If
    there is none (more saves inside one step than a chunk holds), ``ends`` is
    ``None``: the chunk ends on its last save, with a shortened step, and the
    next chunk's last step returns to the grid.
    """
    n_save = t_rows.shape[-1]
    first = np.broadcast_to(t_first, t_rows.shape[:1])
    for j in range(i1, i0, -1):
        t = t_rows[:, j]
        steps = (t - first) / dt
        # a save on the grid to round-off (3 * 0.1 is not 0.3) is the grid point
        on = np.abs(steps - np.round(steps)) < 1e-9
        end = np.where(on, t, first + np.ceil(steps) * dt)
        if j == n_save - 1 or bool(np.all(end < t_rows[:, j + 1])):
            return j, end
    return i1, None


def chunk_size(frames: int, values_per_frame: int, budget_bytes: float = 32e6) -> int:
    """Save times per chunk: :data:`CHUNK` whatever the run's length (a shorter run
    pads its one chunk: one program for every length), at most what fits in
    ``budget_bytes`` (a power of two)."""
    want = CHUNK
    fits = max(1, int(budget_bytes // (8 * max(1, values_per_frame))))
    return max(1, min(want, 1 << (fits.bit_length() - 1)))


def _failure(code: int, fixed: bool) -> str:
    import diffrax

    if code == int(diffrax.RESULTS.event_occurred._value):
        return "fixed step" if fixed else "radius"
    if code == int(diffrax.RESULTS.max_steps_reached._value):
        return "too many steps"
    if code == int(diffrax.RESULTS.dt_min_reached._value):
        return "step size collapsed"
    if code == int(diffrax.RESULTS.nonlinear_divergence._value):  # fixed implicit steps
        return "Newton iterations did not converge"
    return f"diffrax result {code}"
