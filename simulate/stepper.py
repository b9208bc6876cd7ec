r"""One time stepper for every solver: explicit embedded Runge--Kutta, batched, dense output.

Each member of a batch has its own time and step size: a step is attempted
for all running members at once (one right-hand-side call per stage for the
whole batch), accepted or rejected member by member with the usual
error-per-unit-step norm

.. math::

    \mathrm{err}=\Big\|\frac{y_{n+1}-\hat y_{n+1}}
        {\mathrm{atol}+\mathrm{rtol}\max(|y_n|,|y_{n+1}|)}\Big\|_\mathrm{RMS},

and the step adapted by the PI controller of Hairer's DOPRI5 code
(Hairer, Nørsett & Wanner, *Solving ODEs I*, II.4; Hairer & Wanner, *Solving
ODEs II*, IV.2): :math:`h_{n+1}=h_n\,\mathrm{fac}`,
:math:`\mathrm{fac}=0.9\,\mathrm{err}_n^{-1/q+0.75\beta}\,\mathrm{err}_{n-1}^{\beta}`,
limited to [0.2, 10], never growing right after a rejection; the first step
from Hairer's starting-step algorithm (*Solving ODEs I*, II.4, p. 169).

Steps are not clipped to the save times: the saved states come from each
pair's continuous extension (dense output) on the accepted step that covers
them; only the last step is clipped to the final time, which is therefore hit
exactly (growth segments in :mod:`simulate.run` rely on this).  Members that
reach their final time or fail leave the batch without stopping the others.
With ``dt`` given the stepper takes exactly fixed steps :math:`t_0+j\,dt`
(the last one clipped to the final time), without error control; saves in
between are interpolated in the same way, so a save that is not on the step
grid has the interpolant's order (4 for ``dopri5``, 3 for ``bs32``), not the
pair's.

The problem is not stiff at the resolutions that resolve the model (the
fastest decay rates, :math:`Dk^2` and :math:`m k^2/\eta`-limited relaxation,
are below :math:`1/\mathrm{s}` at the cut-off), so an explicit pair is the
cheapest choice; at very fine grids the step becomes stability-limited and
the controller shows it as a step size independent of ``rtol``.

The pairs, their continuous extensions and their sources: :mod:`simulate.tableaux`.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .tableaux import TABLEAUX, Tableau, combine, dense_output

__all__ = [
    "Tableau",
    "TABLEAUX",
    "StepperStats",
    "StepFailure",
    "integrate",
    "IntegrationResult",
    "initial_step",
]


# Step-size factor limits and safety factor of Hairer's DOPRI5.
_SAFE, _FAC_MIN, _FAC_MAX = 0.9, 0.2, 10.0


@dataclass
class StepperStats:
    """Work done, per member.

    ``h_min``, ``h_max`` and ``h_sum`` (with ``h_count``) are over the accepted
    steps that the controller chose, not the last one that lands on the end
    time: a step size that does not move with ``rtol`` is set by stability.
    """

    steps: np.ndarray
    rejected: np.ndarray
    nfev: int = 0  # right-hand-side calls for the whole batch
    wall_s: float = 0.0
    h_min: np.ndarray = field(default_factory=lambda: np.zeros(0))
    h_max: np.ndarray = field(default_factory=lambda: np.zeros(0))
    h_sum: np.ndarray = field(default_factory=lambda: np.zeros(0))
    h_count: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))


@dataclass
class IntegrationResult:
    """Saved states and what happened to each member.

    ``y`` has shape ``(M, n_save, 2, N)``; frames a member did not reach are NaN.
    ``status[i]`` is ``"ok"`` or ``"failed"``, ``message[i]`` says why.
    """

    t: np.ndarray
    y: np.ndarray
    L: np.ndarray
    status: list[str]
    message: list[str]
    stats: StepperStats
    saved: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))


class StepFailure(Exception):
    """Raised by a ``check`` callback for members whose state is unphysical."""


def _rms(x: np.ndarray) -> np.ndarray:
    """Root mean square over all but the batch axis."""
    flat = x.reshape(x.shape[0], -1)
    return np.sqrt(np.einsum("ij,ij->i", flat, flat) / flat.shape[1])


def _bcast(v: np.ndarray) -> np.ndarray:
    return v[:, None, None]


def initial_step(rhs, t0, y0, f0, length, order, rtol, atol, h_max):
    """Hairer's starting step (*Solving ODEs I*, II.4, p. 169), per member.

    Returns ``h`` of shape ``(M,)``; costs one right-hand-side call.
    """
    scale = atol + rtol * np.abs(y0)
    d0, d1 = _rms(y0 / scale), _rms(f0 / scale)
    h0 = np.where((d0 > 1e-5) & (d1 > 1e-5), 0.01 * d0 / np.where(d1 > 0, d1, 1.0), 1e-6)
    h0 = np.minimum(h0, h_max)
    y1 = y0 + _bcast(h0) * f0
    f1 = rhs(t0 + h0, y1, length(t0 + h0))
    d2 = _rms((f1 - f0) / scale) / h0
    dmax = np.maximum(d1, d2)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        h1 = np.where(
            dmax > 1e-15, (0.01 / dmax) ** (1.0 / (order + 1)), np.maximum(1e-6, h0 * 1e-3)
        )
    h1 = np.where(np.isfinite(h1), h1, h0 * 1e-3)
    return np.minimum(np.minimum(100 * h0, h1), h_max)


def integrate(
    rhs: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    y0: np.ndarray,
    t_save: np.ndarray,
    *,
    length: Callable[[np.ndarray], np.ndarray],
    method: str = "dopri5",
    rtol: float = 1e-6,
    atol: float = 1e-9,
    dt: float | None = None,
    dt0: float | None = None,
    dt_min: float = 1e-9,
    check: Callable[[np.ndarray, np.ndarray], list[str | None]] | None = None,
    progress: Callable[[float], None] | None = None,
) -> IntegrationResult:
    """Integrate ``dy/dt = rhs(t, y, L(t))`` for a batch, saving at ``t_save``.

    Parameters
    ----------
    rhs
        Batched right-hand side; ``t`` has shape ``(M,)``, ``y`` ``(M, 2, N)``,
        ``L`` ``(M, 1)``.
    y0
        Initial states ``(M, 2, N)`` at ``t_save[0]``.
    t_save
        Increasing save times; the last is the final time.
    length
        Tube length at times ``t`` (shape ``(M,)`` -> ``(M, 1)``).
    dt
        Fixed step size (no error control) if given.
    dt0
        First step size; default: Hairer's starting-step estimate.
    check
        ``check(t, y) -> [None | reason]`` per member, called after every
        accepted step; a reason fails that member.
    progress
        Called with the smallest time reached.
    """
    tab = TABLEAUX[method]
    a = [np.asarray(row) for row in tab.a]
    b = tab.b
    e = tuple(bj - bh for bj, bh in zip(tab.b, tab.b_hat, strict=True))
    q = min(tab.order, len(tab.b_hat))  # error estimate of order q - 1
    expo = 1.0 / q - 0.75 * tab.beta
    M = y0.shape[0]
    t_save = np.asarray(t_save, dtype=float)
    n_save = len(t_save)
    t_first, t_end = t_save[0], t_save[-1]
    span = t_end - t_first
    tiny = 1e-12 * max(span, abs(t_end), 1e-300)
    out = np.full((M, n_save) + y0.shape[1:], np.nan)
    out[:, 0] = y0
    lengths = np.full((M, n_save), np.nan)
    lengths[:, 0] = length(np.full(M, t_first))[:, 0]
    next_save = np.ones(M, dtype=int)  # per member, the next frame to write
    status = ["ok"] * M
    message = [""] * M
    stats = StepperStats(
        steps=np.zeros(M, dtype=int),
        rejected=np.zeros(M, dtype=int),
        h_min=np.full(M, np.inf),
        h_max=np.zeros(M),
        h_sum=np.zeros(M),
        h_count=np.zeros(M, dtype=int),
    )
    start = _time.perf_counter()

    # The working set: compact arrays of the running members, global indices ``idx``.
    idx = np.arange(M) if n_save > 1 else np.arange(0)
    y = np.array(y0[idx], dtype=float)
    t = np.full(idx.size, t_first)
    f = rhs(t, y, length(t)) if idx.size else y.copy()
    stats.nfev += 1 if idx.size else 0
    if dt is not None:
        h = np.full(idx.size, float(dt))
        n_fixed = np.zeros(idx.size, dtype=np.int64)  # fixed steps taken
    elif dt0 is not None:
        h = np.full(idx.size, min(float(dt0), span))
    elif idx.size:
        h = initial_step(rhs, t, y, f, length, tab.order, rtol, atol, span)
        stats.nfev += 1
    else:
        h = np.zeros(0)
    err_prev = np.full(idx.size, 1e-4)
    was_rejected = np.zeros(idx.size, dtype=bool)
    t_save_inf = np.append(t_save, np.inf)  # the next save time; inf: all saved
    t_next = t_save_inf[next_save[idx]]

    while idx.size:
        if dt is not None:
            t_new = t_first + (n_fixed + 1) * dt
            chosen = t_new < t_end - tiny  # not the last step, clipped to the end time
            t_new = np.where(chosen, t_new, t_end)
            ha = t_new - t
        else:
            # As DOPRI5: stretch the step by up to 1 % rather than leave a sliver.
            ha = np.where(t + 1.01 * h >= t_end - tiny, t_end - t, h)
        chosen = ha == h  # not stretched or clipped to the end time
        hb = _bcast(ha)
        ks = [f]
        for s_i in range(1, len(tab.c)):
            incr = combine(a[s_i], ks)
            incr *= hb
            incr += y
            ts = t + tab.c[s_i] * ha
            ks.append(rhs(ts, incr, length(ts)))
            stats.nfev += 1
        if tab.fsal:
            y_new = incr  # the last stage is evaluated at the propagated solution
            f_new = ks[-1]
        else:
            y_new = combine(b, ks)
            y_new *= hb
            y_new += y
            f_new = rhs(t + ha, y_new, length(t + ha))
            stats.nfev += 1

        if dt is None:
            err_vec = combine(e, ks)
            err_vec *= hb
            # A non-finite stage makes err NaN (it propagates), which rejects.
            with np.errstate(invalid="ignore", over="ignore"):
                scale = np.abs(y_new)
                np.maximum(scale, np.abs(y), out=scale)
                scale *= rtol
                scale += atol
                err_vec /= scale
                err = _rms(err_vec)
            err[~np.isfinite(err)] = np.inf
            accept = err <= 1.0
            all_accepted = bool(accept.all())
            with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
                fac11 = err**expo  # inf for a non-finite step: fac -> _FAC_MIN
                fac = (_SAFE * err_prev**tab.beta) / fac11
            np.clip(fac, _FAC_MIN, _FAC_MAX, out=fac)
            if was_rejected.any():
                fac = np.where(was_rejected, np.minimum(fac, 1.0), fac)
            # A clipped last step keeps the unclipped h for the controller's base.
            h_acc = np.maximum(h, ha) * fac
            if all_accepted:
                h = h_acc
                err_prev = np.maximum(err, 1e-4)
            else:
                with np.errstate(divide="ignore"):
                    fac_rej = np.clip(_SAFE / fac11, _FAC_MIN, 1.0)
                h = np.where(accept, h_acc, ha * fac_rej)
                err_prev = np.where(accept, np.maximum(err, 1e-4), err_prev)
            was_rejected = ~accept
        else:
            accept = np.isfinite(y_new.reshape(idx.size, -1).sum(axis=1))
            all_accepted = bool(accept.all())
        if all_accepted:
            stats.steps[idx] += 1
        else:
            stats.steps[idx[accept]] += 1
            stats.rejected[idx[~accept]] += 1
        took = accept & chosen
        if took.any():
            g, hs = idx[took], ha[took]
            stats.h_min[g] = np.minimum(stats.h_min[g], hs)
            stats.h_max[g] = np.maximum(stats.h_max[g], hs)
            stats.h_sum[g] += hs
            stats.h_count[g] += 1

        failed: dict[int, str] = {}  # working-set row -> reason
        for row in () if all_accepted else np.flatnonzero(~accept):
            if dt is not None:
                failed[row] = (
                    f"the fixed step dt = {ha[row]:.3g} s left the physical states (radius through "
                    f"zero or overflow) at t = {t[row]:.6g} s; use a smaller dt_s"
                )
            elif h[row] < dt_min * max(1.0, abs(t[row])):
                failed[row] = f"step size collapsed to {h[row]:.3g} s at t = {t[row]:.6g} s"
        t_old, y_old = t, y
        t_acc = np.where(ha >= t_end - t - tiny, t_end, t + ha)
        if all_accepted:
            t, y, f = t_acc, y_new, f_new
        else:
            t = np.where(accept, t_acc, t)
            y = np.where(_bcast(accept), y_new, y)
            f = np.where(_bcast(accept), f_new, f)
        if dt is not None:
            n_fixed = n_fixed + accept
        acc_rows = np.flatnonzero(accept)
        if check is not None and acc_rows.size:
            sub = slice(None) if all_accepted else acc_rows
            for row, reason in zip(acc_rows, check(t[sub], y[sub]), strict=True):
                if reason:
                    failed[row] = reason

        # Saves: every save time the accepted step covers, from the dense output.
        ok = accept
        if failed:
            ok = accept.copy()
            ok[list(failed)] = False
        while True:
            hit = t_next <= t + tiny  # t_next is inf once a member has saved everything
            if not all_accepted or failed:
                hit &= ok
            if not hit.any():
                break
            ns = next_save[idx]
            rows = slice(None) if hit.all() else np.flatnonzero(hit)
            theta = (t_next[rows] - t_old[rows]) / ha[rows]
            at_end = theta >= 1 - 1e-12
            if at_end.all():
                val = y[rows]
            else:
                val = dense_output(
                    tab,
                    theta,
                    ha[rows],
                    y_old[rows],
                    y[rows],
                    [k[rows] for k in ks],
                    f[rows],
                )
                if at_end.any():
                    val[at_end] = y[rows][at_end]
            g = idx[rows]
            out[g, ns[rows]] = val
            lengths[g, ns[rows]] = length(t_next[rows])[:, 0]
            next_save[g] += 1
            t_next[rows] = t_save_inf[next_save[g]]

        for row, reason in failed.items():
            status[idx[row]] = "failed"
            message[idx[row]] = reason
        done = np.isinf(t_next)
        if failed:
            done[list(failed)] = True
        if done.any():
            keep = ~done
            idx, t, y, f, h = idx[keep], t[keep], y[keep], f[keep], h[keep]
            err_prev, was_rejected, t_next = err_prev[keep], was_rejected[keep], t_next[keep]
            if dt is not None:
                n_fixed = n_fixed[keep]
        if progress is not None:
            progress(float(t.min()) if idx.size else float(t_end))

    stats.wall_s = _time.perf_counter() - start
    saved = np.minimum(next_save, n_save)
    return IntegrationResult(
        t=t_save, y=out, L=lengths, status=status, message=message, stats=stats, saved=saved
    )
