r"""Step-size control of the deviation from the uniform state, per member.

diffrax's :class:`~diffrax.PIDController` measures the error point by point,
:math:`\|e_i/(\mathrm{atol}+\mathrm{rtol}|y_i|)\|`.  For a field that
oscillates about zero that is the wrong scale (it is tiny where the field
crosses zero), and for the absolute state :math:`A\approx1` it made every
perturbation small against 1: a mode of amplitude :math:`10^{-6}` came out 64 %
wrong at the default tolerance of the numpy engine, silently.

:class:`FieldController` scales the error by the size of the whole field
instead (Söderlind's choice, and OrdinaryDiffEq.jl's):

.. math::

    \mathrm{err}=\frac{\|e\|_\mathrm{RMS}}
        {\mathrm{atol}+\mathrm{rtol}\max(\|X_n\|_\mathrm{RMS},\|X_{n+1}\|_\mathrm{RMS})},

with :math:`X` the deviation from the uniform state, so ``rtol`` is relative
to the perturbation whatever its size.  It then hands the scaled error to a
PI controller (``PIDController`` with unit ``atol`` and zero ``rtol``; the
gains of Hairer's DOPRI5 code, *Solving ODEs I*, II.4), and it keeps what a
run reports about its steps: the smallest, largest and mean step the
controller chose (the last step of a solve, clipped to the end, aside) and the
step it proposes next, which starts the next chunk of a run where this one
stopped.  The first step comes from Hairer's starting-step algorithm
(*Solving ODEs I*, II.4, p. 169) in the same norm.
"""

from __future__ import annotations

from collections.abc import Callable

import diffrax
import optimistix as optx

from simulate.engine.controller_state import fresh_state
from simulate.engine.jaxconfig import jax, jnp

__all__ = ["FieldController", "fresh_state", "pi_gains"]


def pi_gains(q: float, beta: float = 0.08) -> tuple[float, float]:
    """``(pcoeff, icoeff)`` of diffrax's PID for Hairer's PI controller.

    ``beta = 0.08`` (DOPRI5's default is 0.04): on the Fig 3 tube the step is
    near its stability limit during the first periods, and 0.04 let it
    oscillate about it (44 rejections in 306 attempts over 10 periods at rtol
    1e-6, against 12 in 301 with 0.08; measured 2026-12-16).

    Hairer:
    :math:`h_{n+1}=h_n\\,0.9\\,\\mathrm{err}_n^{-1/q+0.75\\beta}\\mathrm{err}_{n-1}^{\\beta}`;
    diffrax: :math:`h_{n+1}=h_n\\,0.9\\,\\mathrm{err}_n^{-(p+i)/q}\\mathrm{err}_{n-1}^{p/q}`
    with the error order ``q``.
    """
    p = beta * q
    return p, 1.0 - 0.75 * beta * q - p


def _rms(x):
    return jnp.sqrt(jnp.mean(x * x))


class FieldController(diffrax.AbstractAdaptiveStepSizeController):
    """Error per unit of the deviation's RMS size, then Hairer's PI control.

    Parameters
    ----------
    rtol, atol
        The tolerances (traced values).
    q
        The order of the error estimate (5 for ``dopri5`` and ``tsit5``, 3 for ``bs32``).
    t_end
        The end of the solve: its last, clipped step does not count as chosen.
    dtmin
        A step below this fails the member (``dt_min_reached``).
    """

    rtol: float
    atol: float
    t_end: float
    dtmin: float
    pid: diffrax.PIDController
    norm: Callable  # optx.rms_norm; an implicit solver's Newton test reads it

    def __init__(self, rtol, atol, *, q: float, t_end, dtmin):
        self.rtol = rtol
        self.atol = atol
        self.t_end = t_end
        self.dtmin = dtmin
        # set here: a class-level function would be bound, norm(x) calling rms_norm(self, x)
        self.norm = optx.rms_norm
        pcoeff, icoeff = pi_gains(q)
        self.pid = diffrax.PIDController(
            rtol=0.0,
            atol=1.0,
            pcoeff=pcoeff,
            icoeff=icoeff,
            error_order=q,
            dtmin=None,
        )

    def wrap(self, direction):
        return self

    def _scale(self, y0, y1):
        y1 = jnp.where(jnp.isfinite(y1), y1, y0)
        return self.atol + self.rtol * jnp.maximum(_rms(y0), _rms(y1))

    def first_step(self, terms, t0, y0, args, func, q, needed=True):
        """Hairer's starting step in this controller's norm (two right-hand sides).

        ``needed`` (a traced bool): where false, neither right-hand side is
        evaluated and the value returned is meaningless.  A chunk asks for the
        step of every member but uses it only for those starting there.
        """
        scale = self.atol + self.rtol * _rms(y0)
        d0 = _rms(y0) / scale

        def guess(d1):
            small = (d0 < 1e-5) | (d1 < 1e-5)
            return jnp.where(small, 1e-6, 0.01 * d0 / jnp.where(small, 1.0, d1))

        def evaluate(carry):
            # pass 0: f0 = f(t0, y0) and the first guess h0; pass 1: f(t0 + h0, y0 + h0 f0).
            # One right-hand side in a loop, not two in line: it is compiled once
            # (a Fig 3 chunk's XLA compile ~10 % shorter), and runs only where needed.
            k, f0, h0, d1, d2 = carry
            first = k == 0
            h = jnp.where(first, 0.0, h0)
            f = func(terms, t0 + h, y0 + h * f0, args)
            size = _rms(f) / scale
            return (
                k + 1,
                jnp.where(first, f, f0),
                jnp.where(first, guess(size), h0),
                jnp.where(first, size, d1),
                jnp.where(first, d2, _rms(f - f0) / scale / h0),
            )

        zero = jnp.zeros((), dtype=jnp.result_type(y0))
        passes = jnp.where(needed, 2, 0)
        _, _, h0, d1, d2 = jax.lax.while_loop(
            lambda carry: carry[0] < passes,
            evaluate,
            (jnp.asarray(0), jnp.zeros_like(y0), zero + 1.0, zero, zero),
        )
        dmax = jnp.maximum(d1, d2)
        h1 = jnp.where(dmax > 1e-15, (0.01 / dmax) ** (1.0 / (q + 1)), jnp.maximum(1e-6, 1e-3 * h0))
        h = jnp.minimum(100 * h0, jnp.where(jnp.isfinite(h1), h1, 1e-3 * h0))
        return jnp.minimum(h, self.t_end - t0)

    def init(self, terms, t0, t1, y0, dt0, args, func, error_order):
        if dt0 is None:
            dt0 = jax.lax.stop_gradient(
                self.first_step(terms, t0, y0, args, func, self.pid.error_order)
            )
        return t0 + dt0, fresh_state(jnp.asarray(dt0))

    def adapt_step_size(self, t0, t1, y0, y1_candidate, args, y_error, error_order, state):
        pid_state, h_min, h_max, h_sum, count, _, was_rejected = state
        scale = self._scale(y0, y1_candidate)
        scaled = jnp.where(jnp.isfinite(y_error), y_error / scale, jnp.inf)
        keep, t0n, t1n, jump, pid_state, result = self.pid.adapt_step_size(
            t0, t1, y0, y1_candidate, args, scaled, error_order, pid_state
        )
        h = t1 - t0
        # Hairer: no growth on the step right after a rejection (diffrax allows it,
        # which on the Fig 3 tube rejected every 30th step)
        t1n = jnp.where(keep & was_rejected, jnp.minimum(t1n, t0n + h), t1n)
        chosen = keep & (t1 < self.t_end)  # the step clipped to the end is not chosen
        h_min = jnp.where(chosen, jnp.minimum(h_min, h), h_min)
        h_max = jnp.where(chosen, jnp.maximum(h_max, h), h_max)
        h_sum = jnp.where(chosen, h_sum + h, h_sum)
        count = count + jnp.where(chosen, 1, 0)
        # after the last step, clipped to the end, the step the controller wanted
        # before the clip: the next chunk goes on as an unchunked solve would
        proposed = jnp.where(keep & ~chosen, state[5], t1n - t0n)
        result = diffrax.RESULTS.where(
            proposed < self.dtmin, diffrax.RESULTS.dt_min_reached, result
        )
        state = (pid_state, h_min, h_max, h_sum, count, proposed, ~keep)
        return keep, t0n, t1n, jump, state, result
