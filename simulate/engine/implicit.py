r"""The implicit stepper: Kvaerno's ESDIRK 5(4), its Newton test in the controller's norm.

``stepper = "kvaerno5"`` is :class:`diffrax.Kvaerno5` (Kværnø 2004, *BIT* 44,
489-502): seven stages, the first explicit (FSAL), six implicit with the one
diagonal :math:`\gamma=0.26`, A- and L-stable and stiffly accurate, order 5 with
an embedded order-4 estimate, cubic Hermite dense output.  Each implicit stage
solves, for its stage derivative :math:`f_i`,

.. math::

    f_i = f\bigl(t_i,\;Y_i\bigr),\qquad Y_i = \tilde Y_i + \gamma h f_i,

with :math:`\tilde Y_i` the explicit part of the stage, by chord iterations
(:class:`diffrax.VeryChord`): the matrix :math:`I-\gamma h J` is formed once per
step (at the first implicit stage's predictor), :math:`J=\partial f/\partial X`
by forward-mode autodiff (``jax.linearize``, then :math:`2n` tangents at once:
a dense :math:`2n\times2n` matrix) and LU-factorised, and every iteration costs
one right-hand side and one pair of triangular solves.  The memory is
:math:`8(2n)^2` bytes per member (32 MB at n = 1024) and the factorisation
:math:`\tfrac23(2n)^3` flops: that, not the step count, sets the cost on fine
grids (``figures/cost_scaling.py``).

The Newton test
    diffrax's chord iteration stops when the estimated remaining error of the
    iterate, :math:`\|\Delta\|\,\rho/(1-\rho)` (:math:`\rho` the contraction
    rate), falls below ``kappa`` = 0.01 in the norm
    ``norm(Δf / (atol + rtol |f|))`` -- point by point, relative to the stage
    *derivative*, with the tolerances the step-size controller hands it
    (:func:`diffrax.with_stepsize_controller_tols` copies the controller's
    ``rtol``, ``atol`` and ``norm`` into the root finder when the solve starts).
    That is the pointwise scale :mod:`simulate.engine.controller` replaced: where
    :math:`f` crosses zero it asks for digits nobody needs, and with the scenes'
    ``atol`` = 1e-16 a zero stage derivative (the uniform state) can never
    converge.  :class:`FieldChord` measures the correction where the
    controller measures the step's error, on the state: the stage's correction
    :math:`\Delta Y_i=\gamma h\,\Delta f_i` per unit of the RMS size of the stage
    state,

    .. math::

        \frac{\|\gamma h\,\Delta f_i\|_\mathrm{RMS}}
             {\mathrm{atol}+\mathrm{rtol}\,\|Y_i\|_\mathrm{RMS}},

    so the iteration stops when its remaining change of the stage is below 1 %
    of what the controller accepts as the step's error (``kappa``), whatever
    the size of the perturbation or of :math:`h`; a correction at round-off
    (:data:`ROUND_OFF` of the stage) counts as converged.  :math:`\gamma`, :math:`h` and
    :math:`\tilde Y_i` are read from the arguments diffrax passes the root
    finder (``(stage, γ, vf, prod, t_i, Ỹ_i, args, h)``, the layout of its
    ``_implicit_relation_f``, checked when traced).  With fixed steps there is no
    controller to copy from: the run's ``rtol`` and ``atol`` are given directly.

What is counted
    diffrax's chord iteration takes exactly two iterations per stage: after the
    second it has either converged (the estimated remaining error below
    ``kappa``) or it reports a divergence and the step is rejected (``y_error``
    infinite).  So a step costs a fixed number of right-hand sides,
    :data:`RHS_PER_STEP` = 14: two linearisations (diffrax's at the step's start,
    for the explicit first stage, whose matrix is the identity and is written
    down here rather than formed; and the one whose Jacobian serves the six
    implicit stages) and two chord iterations per implicit stage.  A chunk's
    first step also evaluates the explicit stage by two iterations (two more
    right-hand sides; again after a rejected first step, which ``nfev`` misses).
    A host-callback count in ``tests/simulate/engine/test_implicit.py`` checks
    this.  The Jacobian, one per attempted step (``Integration.extra["jacobians"]``),
    is :math:`2n` tangent evaluations, each about a right-hand side's cost, not
    counted in ``nfev``.

Why no IMEX (``KenCarp4``) split
    The stiffness on fine grids is the mechanics: the volume flux
    :math:`q=-m\,\partial_z\sigma` from the stress solve, nonlinear in the radius
    and driven by the concentration through the active stress, plus the
    chemical's dispersion.  An implicit part holding those terms couples both
    fields through the nonlocal stress solve, so its Jacobian is the same dense
    :math:`2n\times2n` matrix; the explicit remainder (the reaction) is the cheap
    part.  A split would halve nothing and would need the sympy-generated terms
    cut in two, which the engine does not do.
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import lineax as lx
import optimistix as optx

# the chord iteration's state: one stored version of diffrax's, checked by the tests
from diffrax._root_finder._verychord import _VeryChordState

from simulate.engine.jaxconfig import jax, jnp

__all__ = ["FieldChord", "kvaerno5", "RHS_PER_STEP", "IMPLICIT_STAGES"]

#: Kvaerno5's implicit stages (its first is explicit and FSAL).
IMPLICIT_STAGES = 6
#: Right-hand sides of one attempted step: two linearisations, two chord iterations
#: per implicit stage.
RHS_PER_STEP = 2 + 2 * IMPLICIT_STAGES
#: A stage correction this small against the stage's RMS size is round-off.
ROUND_OFF = 1e-13


class FieldChord(diffrax.VeryChord):
    """:class:`diffrax.VeryChord` whose convergence test is the step-size
    controller's: the stage correction :math:`\\gamma h\\,\\Delta f_i` per unit of
    ``atol + rtol * norm(Y_i)`` (module docstring)."""

    def init(self, fn, y, args, options, f_struct, aux_struct, tags):
        """diffrax's state, except that the identity (the Jacobian of the explicit
        first stage, zero diagonal, which diffrax forms at the start of every step)
        is not materialised and factorised: its LU factors are written down."""
        if "init_state" in options:
            return super().init(fn, y, args, options, f_struct, aux_struct, tags)
        jac = lx.linearise(lx.JacobianLinearOperator(_NoAux(fn), y, args, tags=tags))
        shape = eqx.filter_eval_shape(self.linear_solver.init, jac, {})
        arrays, static = eqx.partition(shape, lambda x: isinstance(x, jax.ShapeDtypeStruct))
        n = sum(x.size for x in jax.tree_util.tree_leaves(y))

        def factorised():  # I - γ h J, materialised and factorised
            return eqx.filter(self.linear_solver.init(jac, {}), eqx.is_array)

        def identity():  # LU = I, no pivoting
            return jax.tree_util.tree_map(
                lambda x: (
                    jnp.eye(n, dtype=x.dtype) if x.ndim == 2 else jnp.arange(n, dtype=x.dtype)
                ),
                arrays,
            )

        if [x.shape for x in jax.tree_util.tree_leaves(arrays)] == [(n, n), (n,)]:  # LU
            linear = jax.lax.cond(args[1] == 0, identity, factorised)
        else:  # another solver lineax chose (a 1 x 1 system is diagonal): as diffrax
            linear = factorised()
        return _VeryChordState(
            linear_state=(jac, eqx.combine(jax.lax.stop_gradient(linear), static)),
            diff=jax.tree_util.tree_map(lambda x: jnp.full(x.shape, jnp.inf, x.dtype), y),
            diffsize=jnp.array(jnp.inf, dtype=y.dtype),
            diffsize_prev=jnp.array(1.0, dtype=y.dtype),
            result=optx.RESULTS.successful,
            step=jnp.array(0),
        )

    def step(self, fn, y, args, options, state, tags):
        new_y, new_state, aux = super().step(fn, y, args, options, state, tags)
        if len(args) != 8:  # diffrax's (stage, diagonal, vf, prod, t_i, Ỹ_i, args, control)
            raise TypeError(f"unexpected implicit-stage arguments from diffrax: {len(args)}")
        _, diagonal, _, prod, _, y_partial, _, control = args
        change = self.norm(diagonal * prod(new_state.diff, control))
        size = self.norm(y_partial + diagonal * prod(new_y, control))  # the stage's
        # a correction at round-off has converged (diffrax's `small`); else the rate
        # of two round-off corrections, noise, can read as a divergence
        scaled = jnp.where(change <= ROUND_OFF * size, 0.0, change / (self.atol + self.rtol * size))
        return new_y, eqx.tree_at(lambda s: s.diffsize, new_state, scaled), aux


class _NoAux(eqx.Module):
    fn: object

    def __call__(self, y, args):
        return self.fn(y, args)[0]


def kvaerno5(rtol=None, atol=None) -> diffrax.Kvaerno5:
    """:class:`diffrax.Kvaerno5` with :class:`FieldChord`: its tolerances the
    step-size controller's (``rtol is None``), or the given ones (fixed steps)."""
    if rtol is None:
        chord = diffrax.with_stepsize_controller_tols(FieldChord)()
    else:
        chord = FieldChord(rtol=rtol, atol=atol, norm=optx.rms_norm)
    return diffrax.Kvaerno5(root_finder=chord)
