r"""Travelling waves of the periodic tube as steady states of the moving frame.

A wave :math:`y(z,t)=Y(z-ct)` of the semi-discrete model :math:`\dot y=F(y)`
(:mod:`simulate.travelling.jacobian`, the spectral solver's right-hand side) solves

.. math::

    F(Y)+c\,DY+\mu\,e_V=0,\qquad \langle u_{ref},Y-Y_{ref}\rangle=0,\qquad
    \overline{A}=V,

with :math:`Y` restricted to the modes the solver keeps (``grid.mask(L)``, so
:math:`\Pi F=F`), :math:`e_V` the constant in the :math:`A` equation and
:math:`\mu` its Lagrange multiplier (the model conserves volume, so the mean
of the :math:`A` equation vanishes identically and :math:`\mu` comes out
zero), :math:`u_{ref}=DY_{ref}` the translation mode of a reference wave (the
phase condition).  The unknowns are the real Fourier coefficients of
:math:`A` and :math:`g`, the speed through :math:`\tilde c=c/L` and :math:`\mu`;
Newton's method uses the exact Jacobian and :math:`\partial F/\partial L` of
:func:`simulate.travelling.jacobian.linearise` (forward-mode autodiff of the tendency).
With ``amplitude`` given instead, the length is the unknown and the phase is
pinned by :math:`\operatorname{Im}\hat A_1=0`, :math:`\operatorname{Re}\hat A_1=`
amplitude (the wave's cosine amplitude of mode 1), which follows the branch to
where it joins the uniform state.

Stability: the moving-frame Jacobian :math:`J+cD` on the kept coefficients.
Its row of :math:`\overline A` is zero (volume conservation), so dropping that
row and column removes the volume mode exactly; the translation mode
:math:`DY` is an eigenvector with eigenvalue zero, removed by restricting to
its orthogonal complement :math:`W` (:math:`W^T(J+cD)W` has the spectrum of the
quotient).  Neither is found by discarding small eigenvalues.

Command line: ``simulate travelling-wave [SCENE] --lengths 1:10 --json``
(see :func:`configure`); the continuation is :mod:`simulate.travelling.continuation`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from simulate.travelling.jacobian import (
    Discretisation,
    discretise,
    discretise_like,
    flux,
    linearise,
    tendency,
    transfer,
)
from simulate.travelling.moving_frame import (
    Stability,
    linear_travelling_mode,
    mode_content,
    spectrum,
)

__all__ = [
    "Wave",
    "NewtonFailed",
    "newton",
    "Stability",
    "stability",
    "mode_content",
    "linear_travelling_mode",
    "start_from_simulation",
    "transfer",
]


class NewtonFailed(RuntimeError):
    """Newton's method did not converge; ``history`` holds the residuals."""

    def __init__(self, message: str, history: list[float]):
        super().__init__(message)
        self.history = history


@dataclass(frozen=True)
class Wave:
    """A travelling wave ``Y(z - c t)`` on one discretisation.

    ``coeffs`` ``(2, K)`` are the kept real Fourier coefficients of ``A`` and
    ``g`` (``disc.basis``); ``c`` the speed [m/s]; ``mu`` the volume multiplier
    (zero at a solution); ``history`` the relative residual per Newton iterate.
    """

    disc: Discretisation
    coeffs: np.ndarray
    c: float
    mu: float = 0.0
    history: tuple[float, ...] = field(default=())

    @property
    def L(self) -> float:
        return self.disc.L

    @property
    def Y(self) -> np.ndarray:
        """The state ``(A, g)`` on the grid, ``(2, n)``."""
        return self.coeffs @ self.disc.basis.T

    @property
    def eps(self) -> np.ndarray:
        return np.sqrt(self.Y[0]) - 1

    @property
    def amplitude(self) -> float:
        """Half the peak-to-peak radius strain ε on the grid."""
        e = self.eps
        return float(e.max() - e.min()) / 2

    @property
    def period_s(self) -> float:
        return self.L / abs(self.c)

    @property
    def net_flow_m3_per_s(self) -> float:
        """Time-mean volume flux through a cross-section (the mean of ``Q`` over the wave)."""
        a = self.disc.terms.params.a
        return float(math.pi * a**2 * flux(self.disc, self.Y).mean())

    def residual(self) -> float:
        """``max |F(Y) + c dY/dz|`` relative to ``max |c dY/dz|``."""
        adv = self.c * (self.coeffs @ self.disc.coefficient_derivative().T) @ self.disc.basis.T
        return float(np.abs(tendency(self.disc, self.Y) + adv).max() / np.abs(adv).max())


def _amplitude_index(disc: Discretisation) -> int:
    if len(disc.modes) < 2 or disc.modes[1] != 1:
        raise ValueError("mode 1 is not kept")
    return 1


def newton(
    disc: Discretisation,
    coeffs: np.ndarray,
    c: float,
    *,
    volume: float = 1.0,
    reference: np.ndarray | None = None,
    amplitude: float | None = None,
    tol: float = 1e-11,
    maxiter: int = 12,
) -> Wave:
    """Solve for a travelling wave from the guess ``(coeffs, c)``.

    Parameters
    ----------
    disc
        The discretisation (its ``L`` is the length, or the first guess of it
        with ``amplitude``).
    coeffs, c
        Guess: kept coefficients ``(2, K)`` and speed [m/s].
    volume
        The fixed mean of ``A``.
    reference
        Coefficients of the reference wave of the phase condition (default:
        the guess).  Ignored with ``amplitude``.
    amplitude
        If given, the cosine amplitude of mode 1 of ``A`` is fixed to it, the
        sine amplitude to zero, and the length is solved for.
    tol
        Converged when the relative residual (the residual over the size of
        the advection term ``|c dY/dz|``) is below ``tol``.

    Raises
    ------
    NewtonFailed
        No convergence in ``maxiter`` iterations, or a non-physical iterate.
    """
    K, n = disc.size, disc.n
    D1c = disc.coefficient_derivative() * disc.L  # unit length
    free = amplitude is not None
    ref = coeffs if reference is None else reference
    u = (D1c @ ref.T).T.ravel()
    u = u / np.linalg.norm(u)
    ia = _amplitude_index(disc) if free else 0
    w1 = math.sqrt(n / 2)  # coefficient of a unit cosine amplitude

    x = np.concatenate([coeffs.ravel(), [c / disc.L, 0.0]] + ([[disc.L]] if free else []))

    def unpack(x):
        a = x[: 2 * K].reshape(2, K)
        L = x[-1] if free else disc.L
        return a, x[2 * K], x[2 * K + 1], L

    def residual(x):
        a, ct, mu, L = unpack(x)
        Y = a @ disc.basis.T
        if np.any(Y[0] <= 0) or not np.all(np.isfinite(Y)):
            return None, None
        r = (disc.basis.T @ tendency(disc, Y, L).T).T + ct * (D1c @ a.T).T
        r[0, 0] += mu
        scale = np.linalg.norm(ct * (D1c @ a.T).T)
        extra = [a[0, 0] / math.sqrt(n) - volume]
        if free:
            extra += [a[0, ia + 1] / w1, a[0, ia] / w1 - amplitude]
        else:
            extra += [u @ (a - ref).ravel()]
        return np.concatenate([r.ravel(), extra]), scale

    history: list[float] = []
    r, scale = residual(x)
    for _ in range(maxiter + 1):
        if r is None:
            raise NewtonFailed("a Newton iterate left the physical states (A <= 0)", history)
        rel = float(np.linalg.norm(r) / max(scale, 1e-300))
        history.append(rel)
        if rel < tol:
            a, ct, mu, L = unpack(x)
            d = disc if not free else discretise_like(disc, L)
            return Wave(d, a, float(ct * L), float(mu), tuple(history))
        if len(history) > maxiter:
            break
        a, ct, mu, L = unpack(x)
        Y = a @ disc.basis.T
        d = disc if not free else discretise_like(disc, L)
        top, dF_dL = linearise(d, Y)  # on the kept coefficients, by autodiff
        top += np.kron(np.eye(2), D1c) * ct
        cols = [(D1c @ a.T).T.ravel(), np.eye(2 * K)[0]]
        if free:
            cols.append(dF_dL)
        M = np.zeros((x.size, x.size))
        M[: 2 * K, : 2 * K] = top
        for j, col in enumerate(cols):
            M[: 2 * K, 2 * K + j] = col
        M[2 * K, 0] = 1 / math.sqrt(n)
        if free:
            M[2 * K + 1, ia + 1] = 1 / w1
            M[2 * K + 2, ia] = 1 / w1
        else:
            M[2 * K + 1, : 2 * K] = u
        dx = np.linalg.solve(M, -r)
        step = 1.0
        for _ in range(8):  # backtracking keeps iterates physical and the residual falling
            r_new, s_new = residual(x + step * dx)
            if r_new is not None and np.linalg.norm(r_new) / s_new < max(rel, 1e-300) * (
                1 - 0.1 * step
            ):
                break
            step /= 2
        else:
            raise NewtonFailed("no decrease of the residual along the Newton direction", history)
        x = x + step * dx
        r, scale = r_new, s_new
    raise NewtonFailed(
        f"Newton did not converge in {maxiter} iterations (residual {history[-1]:.2e})", history
    )


def stability(wave: Wave, **options) -> Stability:
    """:func:`simulate.travelling.moving_frame.spectrum` of ``wave`` (options passed on)."""
    return spectrum(wave.disc, wave.coeffs, wave.c, **options)


def shift(wave: Wave, dz: float) -> np.ndarray:
    """Coefficients of the wave moved by ``dz`` towards ``+z`` (``Y(z - dz)``)."""
    a = wave.coeffs.copy()
    for j, m in enumerate(wave.disc.modes[1:]):
        th = 2 * math.pi * m * dz / wave.L
        cs, sn = a[:, 1 + 2 * j].copy(), a[:, 2 + 2 * j].copy()
        a[:, 1 + 2 * j] = cs * math.cos(th) - sn * math.sin(th)
        a[:, 2 + 2 * j] = cs * math.sin(th) + sn * math.cos(th)
    return a


def start_from_simulation(
    scene,
    L: float,
    n: int,
    *,
    periods: float = 30.0,
    amplitude: float = 0.01,
    direction: int = 1,
) -> Wave:
    """A first guess of the one-wave solution at length ``L`` from a short run.

    The run starts from the linear travelling mode 1 (radius amplitude
    ``amplitude``; a cosine would start a standing wave, which the mirror
    symmetry keeps for a long time), uses the scene's solver and tolerances,
    and lasts ``periods`` linear periods.  The speed is read from the phase
    drift of mode 1 over the last tenth of a period.  Not converged: pass it
    to :func:`newton`.
    """
    from simulate.runs.runner import build_solver

    grid, solver = build_solver(scene, n, method="spectral")
    disc = discretise(solver.problem, L)
    mode, _ = linear_travelling_mode(disc, 1, direction)
    Y0 = disc.projector @ (1.0 + 2 * amplitude * mode).T
    period = scene.period_s or 100.0
    t_end = periods * period
    ts = np.array([0.0, t_end - period / 10, t_end])
    nu = scene.numerics
    res = solver.integrate(Y0.T[None], ts, L=L, method=nu.stepper, rtol=nu.rtol, atol=nu.atol)
    if res.status[0] != "ok":
        raise RuntimeError(f"the start-up run failed: {res.message[0]}")
    Y1, Y2 = res.y[0, 1], res.y[0, 2]
    p1, p2 = np.fft.rfft(Y1[0])[1], np.fft.rfft(Y2[0])[1]
    dphi = np.angle(p2 / p1)  # A(z - ct): mode 1 turns by -k c dt
    c = -dphi * L / (2 * math.pi * (ts[2] - ts[1]))
    coeffs = disc.basis.T @ Y2.T
    return Wave(disc, coeffs.T, float(c))
