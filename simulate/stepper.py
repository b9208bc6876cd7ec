r"""One time stepper for every solver: explicit embedded Runge--Kutta, batched.

Each member of a batch has its own time and step size: a step is attempted
for all active members at once (one right-hand-side call per stage for the
whole batch), accepted or rejected member by member with the usual
error-per-unit-step norm

.. math::

    \mathrm{err}=\Big\|\frac{y_{n+1}-\hat y_{n+1}}
        {\mathrm{atol}+\mathrm{rtol}\max(|y_n|,|y_{n+1}|)}\Big\|_\mathrm{RMS},

and the step adapted by a PI controller (Gustafsson; Hairer & Wanner, *Solving
ODEs II*, IV.2).  Members that reach their final time or fail leave the batch
without stopping the others.  With ``dt`` given the stepper takes fixed steps.

The problem is not stiff at the resolutions that resolve the model (the
fastest decay rates, :math:`Dk^2` and :math:`m k^2/\eta`-limited relaxation,
are below :math:`1/\mathrm{s}` at the cut-off), so an explicit pair is the
cheapest choice; at very fine grids the step becomes stability-limited and
the controller shows it as a step size independent of ``rtol``.

Tableaux (coefficients as data, with their source):

* ``dopri5``: Dormand & Prince (1980), *J. Comput. Appl. Math.* 6, 19--26;
  order 5 with an embedded order-4 error estimate, FSAL.
* ``bs32``: Bogacki & Shampine (1989), *Appl. Math. Lett.* 2, 321--325;
  order 3 with an embedded order-2 estimate, FSAL.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Tableau", "TABLEAUX", "StepperStats", "integrate", "IntegrationResult"]


@dataclass(frozen=True)
class Tableau:
    """Butcher tableau of an explicit embedded pair (``b`` the propagated weights)."""

    name: str
    order: int
    c: tuple[float, ...]
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    b_hat: tuple[float, ...]
    fsal: bool


TABLEAUX: dict[str, Tableau] = {
    "dopri5": Tableau(
        name="dopri5",
        order=5,
        c=(0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0),
        a=(
            (),
            (1 / 5,),
            (3 / 40, 9 / 40),
            (44 / 45, -56 / 15, 32 / 9),
            (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
            (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
            (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
        ),
        b=(35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0),
        b_hat=(
            5179 / 57600,
            0.0,
            7571 / 16695,
            393 / 640,
            -92097 / 339200,
            187 / 2100,
            1 / 40,
        ),
        fsal=True,
    ),
    "bs32": Tableau(
        name="bs32",
        order=3,
        c=(0.0, 1 / 2, 3 / 4, 1.0),
        a=((), (1 / 2,), (0.0, 3 / 4), (2 / 9, 1 / 3, 4 / 9)),
        b=(2 / 9, 1 / 3, 4 / 9, 0.0),
        b_hat=(7 / 24, 1 / 4, 1 / 3, 1 / 8),
        fsal=True,
    ),
}


@dataclass
class StepperStats:
    """Work done, per member."""

    steps: np.ndarray
    rejected: np.ndarray
    nfev: int = 0  # right-hand-side calls for the whole batch
    wall_s: float = 0.0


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
    length
        Tube length at times ``t`` (shape ``(M,)`` -> ``(M, 1)``).
    dt
        Fixed step size (no error control) if given.
    check
        ``check(t, y) -> [None | reason]`` per member, called after every
        accepted step; a reason fails that member.
    progress
        Called with the smallest time reached.
    """
    tab = TABLEAUX[method]
    a = [np.asarray(row) for row in tab.a]
    b = np.asarray(tab.b)
    e = np.asarray(tab.b) - np.asarray(tab.b_hat)
    q = min(tab.order, len(tab.b_hat))  # error estimate of order q - 1
    M = y0.shape[0]
    t_save = np.asarray(t_save, dtype=float)
    n_save = len(t_save)
    frames = [[None] * n_save for _ in range(M)]
    lengths = np.full((M, n_save), np.nan)
    status = ["ok"] * M
    message = [""] * M
    stats = StepperStats(steps=np.zeros(M, dtype=int), rejected=np.zeros(M, dtype=int))
    start = _time.perf_counter()

    y = y0.astype(float).copy()
    t = np.full(M, t_save[0])
    next_save = np.ones(M, dtype=int)
    for i in range(M):
        frames[i][0] = y[i].copy()
        lengths[i, 0] = float(length(t[i : i + 1])[0, 0])
    active = np.arange(M) if n_save > 1 else np.arange(0)
    span = t_save[-1] - t_save[0]
    h = np.full(M, dt if dt is not None else (dt0 or span * 1e-4))
    err_prev = np.ones(M)
    k_first: np.ndarray | None = None  # FSAL stage for the active members

    while active.size:
        ya, ta = y[active], t[active]
        target = t_save[next_save[active]]
        ha = np.minimum(h[active], target - ta)
        La = length(ta)
        if k_first is None or k_first.shape[0] != active.size:
            k_first = rhs(ta, ya, La)
            stats.nfev += 1
        ks = [k_first]
        for s_i in range(1, len(tab.c)):
            incr = sum(a[s_i][j] * ks[j] for j in range(s_i) if a[s_i][j] != 0.0)
            ts = ta + tab.c[s_i] * ha
            ks.append(rhs(ts, ya + ha[:, None, None] * incr, length(ts)))
            stats.nfev += 1
        y_new = ya + ha[:, None, None] * sum(b[j] * ks[j] for j in range(len(ks)) if b[j] != 0.0)
        if tab.fsal:
            k_last = ks[-1]
        else:
            k_last = rhs(ta + ha, y_new, length(ta + ha))
            stats.nfev += 1

        finite = np.all(np.isfinite(y_new), axis=(1, 2))
        if dt is None:
            err_vec = ha[:, None, None] * sum(e[j] * ks[j] for j in range(len(ks)) if e[j] != 0.0)
            scale = atol + rtol * np.maximum(
                np.abs(ya), np.abs(np.where(np.isfinite(y_new), y_new, 0))
            )
            err = np.sqrt(np.mean((err_vec / scale) ** 2, axis=(1, 2)))
            err = np.where(finite, err, np.inf)
            accept = err <= 1.0
            # PI step-size control, safety 0.9, growth limited to [0.2, 5].
            with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
                fac = 0.9 * err ** (-0.7 / q) * err_prev[active] ** (0.4 / q)
            fac = np.where(np.isfinite(fac), fac, 0.2)
            fac = np.clip(fac, 0.2, 5.0)
            fac = np.where(accept, fac, np.minimum(fac, 1.0))
            h_new = np.where(ha < h[active] * (1 - 1e-12), h[active], ha) * fac
            h[active] = np.where(accept, h_new, ha * fac)
            err_prev[active] = np.where(accept, np.maximum(err, 1e-4), err_prev[active])
        else:
            accept = finite

        acc = active[accept]
        rej = active[~accept]
        stats.steps[acc] += 1
        stats.rejected[rej] += 1
        y[acc] = y_new[accept]
        t[acc] = ta[accept] + ha[accept]
        k_new = np.where(accept[:, None, None], k_last, k_first)

        failed: dict[int, str] = {}
        for idx in rej:
            if dt is not None:
                step = ha[np.searchsorted(active, idx)]
                failed[idx] = (
                    f"the fixed step dt = {step:.3g} s left the physical states (radius through "
                    f"zero or overflow) at t = {t[idx]:.6g} s; use a smaller dt_s"
                )
            elif h[idx] < dt_min * max(1.0, abs(t[idx])):
                failed[idx] = f"step size collapsed to {h[idx]:.3g} s at t = {t[idx]:.6g} s"
        if check is not None and acc.size:
            for idx, reason in zip(acc, check(t[acc], y[acc]), strict=True):
                if reason:
                    failed[idx] = reason
        # Saves: members that reached their next save time.
        reached = acc[np.isclose(t[acc], t_save[next_save[acc]], rtol=1e-12, atol=1e-12 * span)]
        for idx in reached:
            if idx in failed:
                continue
            j = next_save[idx]
            t[idx] = t_save[j]
            frames[idx][j] = y[idx].copy()
            lengths[idx, j] = float(length(t[idx : idx + 1])[0, 0])
            next_save[idx] += 1
        for idx, reason in failed.items():
            status[idx] = "failed"
            message[idx] = reason
        done = np.array([next_save[i] >= n_save or i in failed for i in active])
        keep = ~done
        k_first = k_new[keep]
        active = active[keep]
        if progress is not None:
            progress(float(t.min() if not active.size else t[active].min()))

    stats.wall_s = _time.perf_counter() - start
    N = y0.shape[-1]
    out = np.full((M, n_save, 2, N), np.nan)
    saved = np.zeros(M, dtype=int)
    for i in range(M):
        for j in range(n_save):
            if frames[i][j] is not None:
                out[i, j] = frames[i][j]
                saved[i] = j + 1
    return IntegrationResult(
        t=t_save, y=out, L=lengths, status=status, message=message, stats=stats, saved=saved
    )
