r"""The travelling-wave tendency, written once in ``jax.numpy``, and its derivatives by autodiff.

The travelling-wave solver (:mod:`simulate.travelling.waves`) needs the
tendency of the spectral solver's semi-discrete model on a periodic
:class:`simulate.engine.grids.SpectralGrid` and its derivatives: the Jacobian
(Newton, the moving-frame spectra), :math:`\partial F/\partial L` (the
amplitude-parametrised stage) and the Bloch blocks of k-wave states.  All come
from one function, :func:`_tendency`: the equations of
:mod:`simulate.engine.terms` with the grid's operators, :math:`D` the spectral
derivative (the Nyquist mode without derivative), :math:`\Pi` the grid's
projection (``grid.mask(L)``: the 2/3 rule and the cut-off), and a direct
Cholesky solve of :math:`\mathcal L=c-\partial_z m\,\partial_z` on the Fourier
coefficients (so Newton solves the discrete equations exactly; the solver's
Chebyshev iteration matches them to its tolerance).  With
:math:`\epsilon=\sqrt A-1`, :math:`\tilde c=g/A`:

.. math::

    \sigma=\mathcal L^{-1}(cP),\quad q=-m\,D\sigma,\quad
    \dot A=-\Pi Dq,\quad
    \dot g=\Pi\big[R-D\big(\tilde c\,q-\mathcal D(q^2/A)\,A\,D\tilde c\big)\big].

**Derivatives by forward-mode autodiff** (:func:`linearise`: ``jax.jvp`` along
each kept basis column and along :math:`L`, mapped with ``jax.vmap``).  The
pointwise terms, whatever laws the model's :class:`~simulate.engine.terms.Terms`
carry, are differentiated by JAX, so a model variant's Jacobian is right by
construction.  The linear operators are ``custom_jvp`` maps and the elliptic
solve's derivative is the implicit one,
:math:`\delta\sigma=\mathcal L^{-1}\big(\delta b-\delta c\,\sigma+D(\delta m\,D\sigma)\big)`,
a second solve with the same operator (the derivative of the Cholesky factor
is never formed).

**Bloch blocks.**  The perturbation may live in another :class:`Space` than the
state: on :math:`\delta y(z+\ell)=e^{i\theta}\delta y(z)` of a state of period
:math:`\ell` the pointwise factors are the state's and every linear operator
acts through the shifted wavenumbers.  So the ``custom_jvp`` rules apply the
tangent's space, and the same ``jax.jvp`` gives the Bloch block on the ``n``
points of one cell (the state complex, its imaginary part zero, to carry
complex tangents), not on the ``k n`` of the tiled state
(:mod:`simulate.travelling.bloch`; the tests check it against the restriction of the
tiled state's Jacobian and its spectrum against the dense tiled one).

**Why not the engine's vector field.**  :func:`simulate.engine.vector_field.tendencies`
is the same model (the two agree to ~2e-14 of max ``|F|`` with its stress solve
at rtol 1e-14: ``tests/simulate/travelling/test_autodiff.py``), but its
``rfft`` operators take real fields only (no Bloch shift), and FFTs fix a
compiled program to the grid size.

**Compilation.**  The operators are dense matrices passed as traced arrays
(:class:`Space`), padded from ``n`` points to a ladder of sizes
(:func:`padded_size`, steps of 1.25): a continuation meets a new ``n`` at
almost every point, and a program per ``n`` (as FFTs need) cost more in
compilation than the whole computation (1 -> 3 lambda_lin at 64 points per
lambda_lin: 16 s cold, 5 s from the disk cache, against 0.6 s for the numpy
code before).  So there is one program per padded
size, per model (effects and coupling, static in the
:class:`~simulate.engine.vector_field.Problem`) and per kind (tendency,
periodic or Bloch linearisation, whose number of directions is padded too);
parameters and lengths are traced values, and compiled programs are cached on
disk (:mod:`simulate.engine.jaxconfig`).

**Accuracy.**  Against a 30-digit evaluation of the same discrete tendency
(mpmath, a smooth state) it is exact to 1e-14 (64 points) and 5.4e-14 (256
points) of max ``|F|``; the numpy version it replaced reached 3.3e-14 and
6.4e-13 (its Fourier basis from unreduced phases, :func:`_real_fourier`).

The moving frame (:math:`J+cD`, its spectrum without the neutral modes) is
:mod:`simulate.travelling.moving_frame`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from simulate.engine.jaxconfig import jax, jnp
from simulate.engine.terms import Terms
from simulate.engine.vector_field import Problem

__all__ = [
    "Discretisation",
    "discretise",
    "discretise_like",
    "transfer",
    "basis_modes",
    "Space",
    "padded_size",
    "padded_space",
    "periodic_space",
    "tendency",
    "flux",
    "linearise",
    "jacobian",
]


@dataclass(frozen=True)
class Discretisation:
    """The operators of one periodic spectral grid at one tube length.

    Attributes
    ----------
    problem
        The engine's :class:`~simulate.engine.vector_field.Problem` of the
        scene's spectral solver: its grid, its model (effects, coupling: static)
        and its parameters (traced values, so a new parameter set reuses the
        compiled programs).  Its length fields are not used.
    n, L
        Grid points and tube length [m].
    modes
        The kept mode numbers (``grid.mask(L)``), ``0`` first.
    basis
        Orthonormal real Fourier basis of the kept modes, ``(n, K)`` with
        ``K = 2 len(modes) - 1``: the constant, then ``cos, sin`` per mode.
    space
        The periodic perturbations as a :class:`Space` (what the compiled
        tendency and its derivatives act on).
    """

    problem: Problem
    n: int
    L: float
    modes: np.ndarray
    basis: np.ndarray
    space: Space

    @property
    def terms(self) -> Terms:
        """The model's pointwise terms (numpy-capable: the parameters are floats)."""
        return self.problem.terms()

    @property
    def grid(self):
        """The solver's grid (its ``mask`` rule builds the masks of tiled and Bloch problems)."""
        return self.problem.grid

    @property
    def projector(self) -> np.ndarray:
        return self.basis @ self.basis.T

    @property
    def size(self) -> int:
        """Number of kept real coefficients per field."""
        return self.basis.shape[1]

    def wavenumbers(self) -> np.ndarray:
        """Wavenumber [1/m] of each basis column (0 for the constant)."""
        return 2 * math.pi * basis_modes(self.modes) / self.L

    def coefficient_derivative(self) -> np.ndarray:
        """``d/dz`` on the kept coefficients of one field, ``(K, K)`` (exact)."""
        return _real_fourier(self.n, self.modes)[1] / self.L


def basis_modes(modes: np.ndarray) -> np.ndarray:
    """The mode number of each basis column: ``0, m1, m1, m2, m2, ...``."""
    return np.concatenate([[0], np.repeat(np.asarray(modes[1:]), 2)]).astype(float)


def discretise(problem: Problem, L: float) -> Discretisation:
    """The operators of ``problem.grid`` (a periodic ``SpectralGrid``) at length ``L``.

    ``problem`` is the scene's spectral solver's (``build_solver(scene, n,
    method="spectral")[1].problem``).
    """
    grid = problem.grid
    n = grid.n
    keep = grid.mask(np.array([L]))[0]
    modes = np.flatnonzero(keep)
    if modes[0] != 0 or modes[-1] >= n / 2:
        raise ValueError("the mask must keep the mean and no Nyquist mode")
    basis, _ = _real_fourier(n, modes)
    return Discretisation(problem, n, float(L), modes, basis, periodic_space(grid, L))


def _real_fourier(n: int, modes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal ``[1, cos, sin, ...]`` of ``modes`` (``0`` first) on ``n`` points,
    and ``d/dz`` on those coefficients for unit length."""
    cols = [np.full(n, 1 / math.sqrt(n))]
    K1 = np.zeros((2 * len(modes) - 1,) * 2)
    for j, m in enumerate(modes[1:]):
        # the phase m i / n reduced exactly to [0, 1): cos(2 pi m i / n) computed
        # from its unreduced argument (up to ~n) is off by ~n x 1e-16
        x = (int(m) * np.arange(n)) % n / n
        cols += [
            math.sqrt(2 / n) * np.cos(2 * math.pi * x),
            math.sqrt(2 / n) * np.sin(2 * math.pi * x),
        ]
        K1[2 + 2 * j, 1 + 2 * j] = -2 * math.pi * m  # d/dz cos = -k sin
        K1[1 + 2 * j, 2 + 2 * j] = 2 * math.pi * m  # d/dz sin = k cos
    return np.stack(cols, axis=1), K1


def discretise_like(disc: Discretisation, L: float) -> Discretisation:
    """``disc`` at another length with the same grid and kept modes."""
    return dataclasses.replace(disc, L=float(L))


def _physical(disc: Discretisation) -> np.ndarray:
    """Factor from basis coefficients to the amplitudes of ``1, cos, sin``."""
    w = np.full(disc.size, math.sqrt(2 / disc.n))
    w[0] = 1 / math.sqrt(disc.n)
    return w


def transfer(coeffs: np.ndarray, old: Discretisation, new: Discretisation) -> np.ndarray:
    """Coefficients ``(2, K_old)`` of ``old`` as the same function of ``z/L`` on
    ``new``: amplitudes copied by mode number, modes ``new`` lacks dropped."""
    amp = coeffs * _physical(old)
    index = {int(m): j for j, m in enumerate(old.modes)}
    out = np.zeros((coeffs.shape[0], new.size))
    out[:, 0] = amp[:, 0]
    for j, m in enumerate(new.modes[1:]):
        if int(m) in index:
            i = index[int(m)]
            out[:, 1 + 2 * j : 3 + 2 * j] = amp[:, 2 * i - 1 : 2 * i + 1]
    return out / _physical(new)


# -- the compiled tendency and its derivatives by automatic differentiation -----------


@dataclass(frozen=True)
class Space:
    r"""The grid functions of one cell of ``n`` points that a tendency or its
    derivative acts on: periodic ones, or the Bloch functions
    :math:`f(z+\ell)=e^{i\theta}f(z)` of a state of period :math:`\ell`.

    ``Phi`` ``(N, N)`` is a unitary basis of the cell's values (periodic: the
    real Fourier basis, constant, ``cos, sin`` of modes ``1 .. n/2-1``,
    Nyquist; Bloch: :math:`e^{2\pi i m_r i/(kn)}/\sqrt n`), ``d/dz`` in it for
    unit cell length is ``K a = kscale * a[kperm]`` and ``keep`` (0 or 1)
    says which columns the solver keeps.  Every array is padded from ``n`` to
    ``N`` (:func:`padded_size`): ``Phi`` by the identity, ``kscale`` and
    ``keep`` by zeros, so the padded points are inert and one compiled
    program serves every ``n`` up to ``N``.
    """

    Phi: object
    kperm: object
    kscale: object
    keep: object


Space = jax.tree_util.register_dataclass(
    Space, data_fields=["Phi", "kperm", "kscale", "keep"], meta_fields=[]
)


def padded_size(n: int) -> int:
    """The compiled size for ``n`` points: 32, 40, 50, 64, 80, 100, ... (x1.25, even).

    A new size costs a compilation (~1-2 s per program, then cached on disk),
    a padded point at most ~2x the dense work (``(1.25)^3``)."""
    N = 32
    while N < n:
        N = 2 * math.ceil(1.25 * N / 2)
    return N


def padded_space(Phi, kperm, kscale, keep) -> Space:
    """A :class:`Space` from its ``n``-point arrays (numpy), padded to :func:`padded_size`."""
    n = Phi.shape[0]
    N = padded_size(n)
    P = np.eye(N, dtype=Phi.dtype)
    P[:n, :n] = Phi
    pad = np.zeros(N - n)
    return Space(
        jnp.asarray(P),
        jnp.asarray(np.concatenate([kperm, np.arange(n, N)])),
        jnp.asarray(np.concatenate([kscale, pad])),
        jnp.asarray(np.concatenate([np.asarray(keep, float), pad])),
    )


def periodic_space(grid, L: float) -> Space:
    """The periodic perturbations of ``grid`` at length ``L``: the real Fourier
    basis, ``d/dz`` exchanging ``cos m`` and ``sin m``, the kept modes."""
    n = grid.n
    Phi, K1 = _real_fourier(n, np.arange(n // 2))
    nyquist = (-1.0) ** np.arange(n)[:, None] / math.sqrt(n)
    kperm = np.arange(n)
    kperm[1:-1] += np.tile([1, -1], n // 2 - 1)  # cos m <-> sin m
    kscale = np.zeros(n)
    kscale[1:-1] = K1[np.arange(1, n - 1), kperm[1:-1]]
    modes = np.flatnonzero(grid.mask(np.array([L]))[0])
    keep = np.zeros(n)
    keep[np.concatenate([[0], 2 * modes[1:] - 1, 2 * modes[1:]])] = 1.0
    return padded_space(np.concatenate([Phi, nyquist], axis=1), kperm, kscale, keep)


def _mm(a, b):
    """``a @ b``, a complex product as real ones: XLA's complex matrix product
    on the CPU is ~14x its real one (measured, 310 x 310 by 310 x 417), not 4x."""
    if not jnp.iscomplexobj(a) and not jnp.iscomplexobj(b):
        return a @ b
    if not jnp.iscomplexobj(b):
        return jax.lax.complex(a.real @ b, a.imag @ b)
    if not jnp.iscomplexobj(a):
        return jax.lax.complex(a @ b.real, a @ b.imag)
    return jax.lax.complex(a.real @ b.real - a.imag @ b.imag, a.real @ b.imag + a.imag @ b.real)


def _apply(kind: str, space: Space, f):
    """Of grid functions ``f`` ``(..., N)``: ``d/dz`` (unit length, on the grid)
    or the kept coefficients (``keep * Phi^H f``)."""
    a = _mm(f, jnp.conj(space.Phi))
    if kind == "derivative":
        return _mm(space.kscale * a[..., space.kperm], space.Phi.T)
    return space.keep * a


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _linear(kind: str, state: Space, tangent: Space | None, f):
    r""":func:`_apply` in the state's space, whose derivative acts in ``tangent``'s
    (``None``: the state's, plain automatic differentiation of a linear map).

    A Bloch ``tangent`` makes the Jacobian the Bloch block: on
    :math:`\delta y(z+\ell)=e^{i\theta}\delta y(z)` every linear operator acts
    through the shifted wavenumbers, every pointwise factor is the state's.
    """
    return _apply(kind, state, f)


@_linear.defjvp
def _linear_jvp(kind, primals, tangents):
    state, tangent, f = primals
    return _apply(kind, state, f), _apply(kind, tangent or state, tangents[2])


def _stress_operator(space: Space, c, m):
    r"""The Cholesky factor of :math:`\Phi^Hc\,\Phi+G^Hm\,G`, :math:`G=\Phi K`: the
    elliptic operator :math:`c-\partial_z m\,\partial_z` (unit length) on the
    basis coefficients, Hermitian; and ``G``.

    Formed there, the mean mode (stress ~30 Pa) never meets the derivative
    terms (``kscale[0] = 0``): formed on the grid, their round-off (entries
    ~1e3 per s) times that mean would put a floor of ~1e-10 on the tendencies.
    The coefficients' imaginary parts (zero: a Bloch run carries a complex
    state) are dropped.
    """
    Phi = space.Phi
    G = Phi[:, space.kperm] * space.kscale[space.kperm]  # Phi K (kperm is an involution)
    c, m = jnp.real(c)[:, None], jnp.real(m)[:, None]
    return jax.scipy.linalg.cho_factor(_mm(jnp.conj(Phi).T, c * Phi) + _mm(jnp.conj(G).T, m * G)), G


@jax.custom_jvp
def _stress_slope(state: Space, tangent: Space | None, c, m, b):
    r"""``d sigma / dz`` (unit length) of the elliptic solve :math:`\mathcal L\sigma=b`,
    :math:`\mathcal L=c-\partial_z m\,\partial_z`, by Cholesky (exact for the
    discrete equations).  Its derivative is the implicit one in ``tangent``'s
    space (``None``: the state's), :math:`\delta\sigma=\mathcal L^{-1}\big(\delta b
    -\delta c\,\sigma+\partial_z(\delta m\,\partial_z\sigma)\big)`: one more
    solve, never the derivative of the factor."""
    factor, G = _stress_operator(state, c, m)
    return _mm(G, jax.scipy.linalg.cho_solve(factor, _mm(b, jnp.conj(state.Phi))))


@_stress_slope.defjvp
def _stress_slope_jvp(primals, tangents):
    state, tangent, c, m, b = primals
    _, _, dc, dm, db = tangents
    factor, G = _stress_operator(state, c, m)
    s_hat = jax.scipy.linalg.cho_solve(factor, _mm(b, jnp.conj(state.Phi)))
    sigma, s_z = _mm(state.Phi, s_hat), _mm(G, s_hat)
    if tangent is not None:  # a Bloch tangent: the operator of its wavenumbers
        factor, G = _stress_operator(tangent, c, m)
    Phi = state.Phi if tangent is None else tangent.Phi
    # on the coefficients Phi^H d/dz = -G^H (d/dz is anti-Hermitian)
    rhs = _mm(db - dc * sigma, jnp.conj(Phi)) - _mm(dm * s_z, jnp.conj(G))
    return s_z, _mm(jax.scipy.linalg.cho_solve(factor, rhs), G.T)


def _tendency(T: Terms, Y, L, state: Space, tangent: Space | None = None):
    """``(kept coefficients of dY/dt, q)`` of the state ``Y = (A, g)`` ``(2, N)``
    of a tube of length ``L`` (the equations of :mod:`simulate.engine.terms`)."""
    A, g = Y[0], Y[1]
    eps = jnp.sqrt(A) - 1
    P, m, c = T.stress(eps, g), T.mobility(eps), T.viscous(eps)
    q = -m * _stress_slope(state, tangent, c, m / L**2, c * P) / L

    def dz(f):
        return _linear("derivative", state, tangent, f) / L

    dA = -dz(q)
    dg = T.reaction(eps, g)
    F = None
    if T.advects:
        F = (g / A) * q
    if T.dispersivity is not None:
        dispersive = T.dispersivity(q * q / A) * A * dz(g / A)
        F = -dispersive if F is None else F - dispersive
    if F is not None:
        dg = dg - dz(F)
    return _linear("coefficients", state, tangent, jnp.stack([dA, dg])), q


@jax.jit
def _evaluate(problem: Problem, space: Space, Y, L):
    return _tendency(problem.terms(), Y, L, space)


@jax.jit
def _directional(problem: Problem, state: Space, tangent: Space | None, Y, L, V, dL):
    """The derivatives of the tendency along the directions ``(V[i], dL[i])`` in ``(Y, L)``,
    the perturbations in ``tangent``'s space (``None``: the state's)."""
    T = problem.terms()

    def f(y, length):
        return _tendency(T, y, length, state, tangent)[0]

    return jax.vmap(lambda v, dl: jax.jvp(f, (Y, L), (v, dl))[1])(V, dL)


def _model(disc: Discretisation) -> Problem:
    """The problem without its grid: the compiled programs depend on the model
    (static) and the padded size, not on the grid's ``n``."""
    return dataclasses.replace(disc.problem, grid=None)


def _pad(disc: Discretisation, Y: np.ndarray, dtype=float) -> jax.Array:
    """The state ``(2, n)`` on the padded points (the uniform state on the padding)."""
    N = disc.space.Phi.shape[0]
    out = np.ones((2, N), dtype)
    out[:, : disc.n] = Y
    return jnp.asarray(out)


def tendency(disc: Discretisation, Y: np.ndarray, L: float | None = None) -> np.ndarray:
    """``dY/dt`` of the state ``Y = (A, g)`` ``(2, n)``; ``L`` defaults to ``disc.L``."""
    a, _ = _evaluate(_model(disc), disc.space, _pad(disc, Y), disc.L if L is None else L)
    return np.asarray(a)[:, _kept(disc.space)] @ disc.basis.T


def flux(disc: Discretisation, Y: np.ndarray) -> np.ndarray:
    """Volume flux per reference area ``q = Q / (pi a*^2)`` at the nodes [m/s]."""
    return np.asarray(_evaluate(_model(disc), disc.space, _pad(disc, Y), disc.L)[1])[: disc.n]


def _kept(space: Space) -> np.ndarray:
    return np.flatnonzero(np.asarray(space.keep))


def _linearised(disc: Discretisation, Y: np.ndarray, space: Space, V: np.ndarray) -> np.ndarray:
    """The tangent coefficients ``(m, 2, N)`` along the grid directions ``V``
    ``(m, 2, n)`` and, last, along ``L``; the count of directions is padded to
    one set by the padded size."""
    N = space.Phi.shape[0]
    width = 4 * (N // 3) + 4 if disc.grid.dealias else 2 * N  # the most kept, both fields
    width = width if len(V) <= width else 2 * N
    bloch = np.iscomplexobj(space.Phi)
    dtype = complex if bloch else float
    W = np.zeros((width + 1, 2, N), dtype)
    W[: len(V), :, : disc.n] = V
    dL = np.zeros(width + 1)
    dL[-1] = 0.0 if bloch else 1.0  # a Bloch tangent has no length to move
    tangent = space if bloch else None
    out = _directional(_model(disc), disc.space, tangent, _pad(disc, Y, dtype), disc.L, W, dL)
    out = np.asarray(out)
    return np.concatenate([out[: len(V)], out[-1:]])


def linearise(
    disc: Discretisation, Y: np.ndarray, space: Space | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    """The Jacobian of the tendency at the real state ``Y`` ``(2, n)`` on the kept
    coefficients, and its derivative in ``L``, by forward-mode autodiff.

    ``space`` is the perturbations' (default: periodic, ``disc.space``, whose
    kept columns are ``disc.basis``); a Bloch space
    (:func:`simulate.travelling.bloch.bloch_space`) gives the Bloch block of
    the tiled state on the kept columns of its basis.
    Returns ``M`` ``(2K, 2K)``, rows and columns ``(A, g)`` by kept column, and
    ``dL`` ``(2K,)`` at fixed kept modes (``None`` for a Bloch space).
    """
    sp = disc.space if space is None else space
    kept = _kept(sp)
    K, n = kept.size, disc.n
    cols = np.asarray(sp.Phi)[:n, kept].T  # the kept columns on the grid
    V = np.zeros((2 * K, 2, n), cols.dtype)
    V[:K, 0] = cols
    V[K:, 1] = cols
    out = _linearised(disc, Y, sp, V)
    M = out[:-1][:, :, kept].reshape(2 * K, 2 * K).T
    return M, (None if np.iscomplexobj(cols) else out[-1][:, kept].ravel())


def jacobian(disc: Discretisation, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Jacobian ``d tendency / dY`` on the grid values, ``(2n, 2n)`` (rows and
    columns ``A_0..A_{n-1}, g_0..g_{n-1}``), and ``d tendency / dL``, ``(2, n)``."""
    n = disc.n
    out = _linearised(disc, Y, disc.space, np.eye(2 * n).reshape(2 * n, 2, n))
    kept = _kept(disc.space)
    grid = out[:, :, kept] @ disc.basis.T  # (2n + 1, 2, n)
    return grid[:-1].reshape(2 * n, 2 * n).T, grid[-1]
