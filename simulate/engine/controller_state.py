"""The layout of :class:`~simulate.engine.controller.FieldController`'s state.

Numbers only, without diffrax: the host loop of :func:`simulate.engine.integrate.integrate`
makes a run's first state with it, and a process whose program comes from the
store of exported programs (:mod:`simulate.engine.exported`) never imports
diffrax (0.6 s of a ``simulate run``).
"""

from __future__ import annotations

from simulate.engine.jaxconfig import jnp

__all__ = ["fresh_state"]


def fresh_state(h):
    """The state of a :class:`FieldController` that has taken no step, its first
    step ``h`` (any shape: one state per entry).

    ``(PI memory, smallest, largest and summed chosen step, their count, the
    step proposed next, whether the last step was rejected)``.  Hairer's DOPRI5
    starts the PI memory at err = 1e-4 (diffrax at 1): the second step then
    grows by 0.69 less, which avoids early rejections.
    """
    zero = jnp.zeros_like(h)
    no = jnp.zeros(jnp.shape(h), bool)
    pid = (1e4 + zero, 1.0 + zero, no)  # (1/err_n, 1/err_n-1, at dtmin)
    return pid, jnp.inf + zero, zero, zero, jnp.zeros(jnp.shape(h), int), h, no
