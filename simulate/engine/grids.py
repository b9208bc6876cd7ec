r"""Grids: where the fields live, how they are differentiated, how the tube ends act.

Both grids give :mod:`simulate.engine.vector_field` the same small interface,
on the fields of one tube (shape ``(..., N)``, the tube length ``L`` a scalar;
the engine maps over the members of a batch with :func:`jax.vmap`):

``to_faces(f)``, ``grad(f, L)``, ``face_mean(fn, f)``, ``parameters(where, params)``,
``stress_flux(c, m_faces, P, L, q_left)``, ``tendencies(q, R, F, L, q_left,
chem_left)``, ``project(f, L)``, ``has_inflow``, ``at_inflow(f)``,
``point_flux(q, q_left)``, and on the host ``nodes(L)`` and ``mask(L)``.
(:class:`simulate.engine.network_grid.NetworkGrid` gives the same interface
on a graph of tubes.)

* :class:`SpectralGrid` -- periodic, Fourier pseudo-spectral.  Faces are the
  nodes; derivatives are exact for band-limited fields.  Tendencies are
  de-aliased by the 2/3 rule.
* :class:`FDGrid` -- second-order finite volumes on a staggered grid: the
  fields at the nodes, fluxes at the faces half-way between them.  Ends:
  ``periodic``; ``closed`` (radius and concentration held at equilibrium at both
  ends, as in the paper's Methods; fluid may still cross them); ``sealed``
  (zero flux of fluid and chemical at both ends); ``flow`` (the volume flux
  :math:`Q(t)` imposed at :math:`z=0`, inflowing fluid at equilibrium
  concentration; radius and concentration at equilibrium at :math:`z=L`).
  End nodes with a flux condition get half cells.

The *cut-off* regularisation removes from the tendencies every wavenumber
above ``k_cut`` (the edge of the stationary short-wave band of the linear
theory); on the finite-volume grid the projection uses the even/odd extension
that matches each end's condition, so it keeps the boundary values and the
volume integral.

The grids are JAX pytrees: the sizes and kinds (``n``, ``boundary``,
``dealias``, ``cutoff``) are static and select the compiled program, while
``k_cut`` and the stress solve's ``rtol`` are traced values, so a new parameter
set (which moves ``k_cut``) runs the same compiled code.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from simulate.engine.elliptic import chebyshev, solve_cyclic_spd, solve_tridiagonal
from simulate.engine.jaxconfig import jax, jnp

__all__ = ["SpectralGrid", "FDGrid", "BOUNDARIES"]

BOUNDARIES = ("periodic", "closed", "sealed", "flow")


def _mode_numbers(n: int) -> np.ndarray:
    return np.arange(n // 2 + 1, dtype=float)


def _pytree(cls, data: tuple[str, ...]):
    meta = tuple(f.name for f in dataclasses.fields(cls) if f.name not in data)
    return jax.tree_util.register_dataclass(cls, data_fields=list(data), meta_fields=list(meta))


@dataclass(frozen=True)
class SpectralGrid:
    """Periodic Fourier grid of ``n`` points (``n`` even).

    ``rtol`` is the relative error of each stress solve in the operator's
    energy norm (:func:`simulate.engine.elliptic.chebyshev`).
    """

    n: int
    k_cut: float = math.inf
    dealias: bool = True
    rtol: float = 1e-10
    boundary: str = "periodic"

    def __post_init__(self) -> None:
        if self.n % 2:
            raise ValueError(f"the spectral grid needs an even n, got {self.n}")

    @property
    def size(self) -> int:
        return self.n

    @property
    def periodic(self) -> bool:
        return True

    fixed_left = fixed_right = False

    # -- on the host ---------------------------------------------------------
    def nodes(self, L) -> np.ndarray:
        """Node positions ``(M, N)`` for lengths ``L`` (any shape with ``M`` entries)."""
        return np.asarray(L, dtype=float).reshape(-1, 1) * np.arange(self.n) / self.n

    def wavenumbers(self, L) -> np.ndarray:
        return 2 * math.pi * _mode_numbers(self.n) / np.asarray(L, dtype=float).reshape(-1, 1)

    def mask(self, L) -> np.ndarray:
        """The kept modes ``(M, n // 2 + 1)`` at lengths ``L`` (the 2/3 rule, the cut-off)."""
        m = _mode_numbers(self.n)
        keep = np.ones((np.size(L), m.size), dtype=bool)
        if self.dealias:
            keep &= m <= self.n // 3
        return keep & (self.wavenumbers(L) <= float(self.k_cut))

    # -- compiled ------------------------------------------------------------
    def _ik(self, L):
        unit = 2j * math.pi * _mode_numbers(self.n)
        unit[-1] = 0.0  # the Nyquist mode has no derivative
        return jnp.asarray(unit) / L

    def _keep(self, L):
        m = _mode_numbers(self.n)
        static = m <= self.n // 3 if self.dealias else np.ones(m.size, dtype=bool)
        return jnp.asarray(static) & (2 * math.pi * jnp.asarray(m) / L <= self.k_cut)

    def _irfft(self, f_hat):
        return jnp.fft.irfft(f_hat, n=self.n)

    def to_faces(self, f):
        return f

    def face_mean(self, fn, f):
        """``fn`` of the field ``f`` where fluxes live (the nodes)."""
        return fn(f)

    def parameters(self, where: str, params):
        """The parameters at the points or the faces: the same everywhere on a tube."""
        return params

    has_inflow = False

    def point_flux(self, q, q_left=None):
        """The volume flux at the nodes (where it is computed)."""
        return q

    def grad(self, f, L):
        return self._irfft(jnp.fft.rfft(f) * self._ik(L))

    def project(self, f, L):
        """Remove the masked modes of ``f`` (shape ``(..., n)``)."""
        return self._irfft(jnp.fft.rfft(f) * self._keep(L))

    def _solve_hat(self, c, m, rhs_hat, L):
        r"""The ``rfft`` of the stress from that of the right-hand side, and the count.

        Chebyshev iteration preconditioned by the operator with the
        coefficients replaced by their means, which is diagonal in Fourier
        space; its Rayleigh quotient against the operator lies between the
        smallest and the largest of ``c/mean(c)`` and ``m/mean(m)``: exact
        bounds, so the count is known before the loop.  Each iteration is one
        inverse and one forward transform, of two rows each.  The start is the
        preconditioner's solution, whose residual is at most ``1 - lo/hi`` of
        the right-hand side.

        The solve is a ``custom_linear_solve``: its derivative is the implicit
        one, :math:`\dot\sigma=\mathcal L^{-1}(\dot f-\dot{\mathcal L}\sigma)`, whatever
        the iteration count (which changes with the state, and is 0 at the
        uniform state), so autodiff Jacobians are those of the exact solve.
        """
        ik = self._ik(L)
        cm = jnp.stack([c, m])

        def apply(s_hat):
            real = self._irfft(jnp.stack([s_hat, ik * s_hat]))  # s and ds/dz
            back = jnp.fft.rfft(real * cm)  # c s and m ds/dz
            return back[0] - ik * back[1]

        # the symbol from the operator's own derivative (no k^2 for the Nyquist mode);
        # only the preconditioner and the bounds: constants for the derivative
        k2 = ik.imag**2
        c0, m0 = jax.lax.stop_gradient((c, m))
        c_mean, m_mean = c0.mean(), m0.mean()
        symbol = c_mean + m_mean * k2
        c_ratio, m_ratio = c0 / c_mean, m0 / m_mean
        bounds = (
            jnp.minimum(c_ratio.min(), m_ratio.min()),
            jnp.maximum(c_ratio.max(), m_ratio.max()),
        )
        weights = np.full(self.n // 2 + 1, 2.0)
        weights[0] = weights[-1] = 1.0  # the mean and the Nyquist mode count once
        rtol = jax.lax.stop_gradient(self.rtol)

        def dot(u, v):  # the real-space inner product by Parseval (up to a factor n)
            return jnp.sum(weights * (u.real * v.real + u.imag * v.imag))

        def precondition(r):
            return r / symbol

        def solve(matvec, b):
            return chebyshev(matvec, b, precondition(b), precondition, bounds, rtol=rtol, dot=dot)

        return jax.lax.custom_linear_solve(apply, rhs_hat, solve, has_aux=True)

    def solve_stress(self, c, m, rhs, L):
        """``(s, iterations)`` with ``c s - d/dz(m ds/dz) = rhs``."""
        s_hat, its = self._solve_hat(c, m, jnp.fft.rfft(rhs), L)
        return self._irfft(s_hat), its

    def stress_flux(self, c, m, P, L, q_left=None):
        """The stress, the volume flux ``q = -m ds/dz`` at the nodes (``m`` there),
        and the count."""
        s_hat, its = self._solve_hat(c, m, jnp.fft.rfft(c * P), L)
        sigma, ds = self._irfft(jnp.stack([s_hat, self._ik(L) * s_hat]))
        return sigma, -m * ds, its

    def tendencies(self, q, R, F, L, q_left=None, chem_left=None):
        """``project([-dq/dz, R - dF/dz])`` in Fourier space (one transform pair)."""
        X = jnp.fft.rfft(jnp.stack([q, R] if F is None else [q, R, F]))
        ik = self._ik(L)
        dg = X[1] if F is None else X[1] - ik * X[2]
        return self._irfft(jnp.stack([-ik * X[0], dg]) * self._keep(L))


@dataclass(frozen=True)
class FDGrid:
    """Second-order staggered finite-volume grid with ``n`` cells.

    ``periodic``: ``n`` nodes; otherwise ``n + 1`` nodes including both ends.
    ``cutoff`` says whether the cut-off projection runs at all (static: a grid
    whose Nyquist wavenumber lies below ``k_cut`` skips its two transforms).
    """

    n: int
    boundary: str = "closed"
    k_cut: float = math.inf
    cutoff: bool = False

    def __post_init__(self) -> None:
        if self.boundary not in BOUNDARIES:
            known = ", ".join(BOUNDARIES)
            raise ValueError(f"unknown boundary {self.boundary!r}; known: {known}")

    @property
    def periodic(self) -> bool:
        return self.boundary == "periodic"

    @property
    def size(self) -> int:
        return self.n if self.periodic else self.n + 1

    @property
    def fixed_left(self) -> bool:
        return self.boundary == "closed"

    @property
    def fixed_right(self) -> bool:
        return self.boundary in ("closed", "flow")

    # -- on the host ---------------------------------------------------------
    def nodes(self, L) -> np.ndarray:
        return np.asarray(L, dtype=float).reshape(-1, 1) * np.arange(self.size) / self.n

    def extension_factor(self) -> int:
        """The period of the extension used by the cut-off, in tube lengths."""
        if self.periodic:
            return 1
        return 2 if self.fixed_left == self.fixed_right else 4

    def removes_modes(self, L: float, k_cut: float) -> bool:
        """Whether the cut-off removes any mode of this grid at length ``L``."""
        factor = self.extension_factor()
        k_max = 2 * math.pi * (factor * self.n // 2) / (factor * L)
        return k_max > k_cut

    # -- compiled ------------------------------------------------------------
    def _dz(self, L):
        return L / self.n

    def to_faces(self, f):
        if self.periodic:
            return 0.5 * (f + jnp.roll(f, -1, axis=-1))
        return 0.5 * (f[..., 1:] + f[..., :-1])

    def face_mean(self, fn, f):
        """The mean over each face's two nodes of ``fn`` of the field ``f``."""
        return self.to_faces(fn(f))

    def parameters(self, where: str, params):
        """The parameters at the nodes or the faces: the same everywhere on a tube."""
        return params

    @property
    def has_inflow(self) -> bool:
        """Whether a flux is imposed (at ``z = 0``)."""
        return self.boundary == "flow"

    def at_inflow(self, f):
        """``f`` where the imposed flux enters: the first node."""
        return f[..., 0]

    def point_flux(self, q, q_left=None):
        """The face fluxes ``q`` at the nodes: the two faces' mean inside; at the ends
        the imposed inflow, the end face's flux at a held end, zero at a sealed one."""
        if self.periodic:
            return 0.5 * (q + jnp.roll(q, 1))
        inner = 0.5 * (q[1:] + q[:-1])
        if q_left is not None:
            first = q_left
        else:
            first = q[0] if self.fixed_left else jnp.zeros(())
        last = q[-1] if self.fixed_right else jnp.zeros(())
        return jnp.concatenate([first[None], inner, last[None]])

    def grad(self, f, L):
        if self.periodic:
            return (jnp.roll(f, -1, axis=-1) - f) / self._dz(L)
        return (f[..., 1:] - f[..., :-1]) / self._dz(L)

    def div(self, F, L, left=None, right=None):
        """Divergence at the nodes of face fluxes ``F``; ``left``/``right`` are the
        fluxes through the ends (ignored at fixed ends, zero if ``None``)."""
        dz = self._dz(L)
        if self.periodic:
            return (F - jnp.roll(F, 1, axis=-1)) / dz
        inner = (F[..., 1:] - F[..., :-1]) / dz
        zero = jnp.zeros(F.shape[:-1] + (1,), F.dtype)
        if self.fixed_left:
            first = zero
        else:
            into = 0.0 if left is None else left
            first = ((F[..., 0] - into) / (0.5 * dz))[..., None]
        if self.fixed_right:
            last = zero
        else:
            out = 0.0 if right is None else right
            last = ((out - F[..., -1]) / (0.5 * dz))[..., None]
        return jnp.concatenate([first, inner, last], axis=-1)

    def _solve(self, c, m_faces, rhs, L, q_left=None):
        """``c s - d/dz(m ds/dz) = rhs`` with the ends' conditions.

        At a fixed end the radius does not move, so ``c s = rhs`` there; at a
        flux end the half cell balances the imposed flux ``q_left`` (zero for
        ``sealed``).
        """
        dz = self._dz(L)
        mf = m_faces / (dz * dz)
        if self.periodic:
            return solve_cyclic_spd(c + mf + jnp.roll(mf, 1), -mf, rhs)
        zero = jnp.zeros(1)
        inner_lower, inner_upper = -mf[:-1], -mf[1:]
        diag = c + jnp.concatenate([zero, mf[:-1] + mf[1:], zero])
        if self.fixed_left:  # row 0 reads c s = rhs
            upper0 = zero
        else:
            upper0 = -2 * mf[:1]
            diag = diag.at[0].add(2 * mf[0])
            if q_left is not None:
                rhs = rhs.at[0].add(2 * q_left / dz)
        if self.fixed_right:
            lower_last = zero
        else:
            lower_last = -2 * mf[-1:]
            diag = diag.at[-1].add(2 * mf[-1])
        lower = jnp.concatenate([zero, inner_lower, lower_last])
        upper = jnp.concatenate([upper0, inner_upper, zero])
        return solve_tridiagonal(lower, diag, upper, rhs)

    def solve_stress(self, c, m, rhs, L, q_left=None):
        """``(s, 0)``: the stress, and no iterations (a direct solve)."""
        return self._solve(c, self.to_faces(m), rhs, L, q_left), jnp.asarray(0)

    def stress_flux(self, c, m_faces, P, L, q_left=None):
        """The stress at the nodes, the volume flux ``q = -m ds/dz`` on the faces
        (``m_faces`` the mobility there, :meth:`face_mean`), 0."""
        sigma = self._solve(c, m_faces, c * P, L, q_left)
        return sigma, -m_faces * self.grad(sigma, L), jnp.asarray(0)

    def tendencies(self, q, R, F, L, q_left=None, chem_left=None):
        """``[-dq/dz, R - dF/dz]``, projected (the cut-off), the fixed ends held."""
        dA = -self.div(q, L, left=q_left)
        dg = R if F is None else R - self.div(F, L, left=chem_left)
        return self.hold_ends(self.project(jnp.stack([dA, dg]), L))

    def hold_ends(self, dy):
        """Zero the tendencies of fixed end nodes."""
        if self.fixed_left:
            dy = dy.at[..., 0].set(0.0)
        if self.fixed_right:
            dy = dy.at[..., -1].set(0.0)
        return dy

    # -- the cut-off projection -------------------------------------------------
    def _extend(self, f):
        """Periodic extension matching the ends: odd about a fixed end, even about a
        flux end."""
        if self.periodic:
            return f
        inner = f[..., 1:-1][..., ::-1]
        s_left = -1.0 if self.fixed_left else 1.0
        s_right = -1.0 if self.fixed_right else 1.0
        if s_left == s_right:  # closed or sealed: period 2L
            return jnp.concatenate([f, s_right * inner], axis=-1)
        # flow: odd about L (the first half period), even about 0: f(4L - z) = f(z)
        half = jnp.concatenate([f, s_right * inner], axis=-1)  # z in [0, 2L)
        return jnp.concatenate([half, -f[..., :1], half[..., 1:][..., ::-1]], axis=-1)

    def project(self, f, L):
        if not self.cutoff:
            return f
        factor = self.extension_factor()
        n_ext = factor * self.n
        scale = 2 * math.pi / (factor * L)
        ext = self._extend(f)
        if ext.shape[:-1] != (2,):
            k = scale * jnp.asarray(_mode_numbers(n_ext))
            out = jnp.fft.irfft(jnp.fft.rfft(ext) * (k <= self.k_cut), n=n_ext)
            return out[..., : self.size]
        # The tendencies' two rows as one complex signal: the projection is a real
        # operator, P(a + ib) = Pa + iPb, and one complex transform pair costs less
        # than the real pair of two rows (at n = 256: 4.9 against 7.1 us, and a Fig 3
        # run 9 % faster; measured 2026-12-20).
        k = scale * jnp.asarray(np.abs(np.fft.fftfreq(n_ext, 1.0 / n_ext)))
        z = jnp.fft.ifft(jnp.fft.fft(jax.lax.complex(ext[0], ext[1])) * (k <= self.k_cut))
        return jnp.stack([z.real, z.imag])[..., : self.size]


SpectralGrid = _pytree(SpectralGrid, ("k_cut", "rtol"))
FDGrid = _pytree(FDGrid, ("k_cut",))
