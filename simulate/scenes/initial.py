r"""Initial states: the uniform equilibrium plus a perturbation of the radius.

The chemical starts at its equilibrium *concentration* :math:`c=c^*`, so
:math:`g=(1+\epsilon)^2` (the paper: "simulations started from the spatially
uniform equilibrium value for tube radius and chemical concentration").

Noise with ``noise_basis = "modes"`` is drawn on a fixed set of modes whose
shape matches the ends (Fourier modes for a periodic tube; sines for closed
ends, cosines for sealed ones, quarter-wave cosines for a flow tube), with
independent standard normal coefficients scaled so that the spatial standard
deviation of :math:`\epsilon` equals ``amplitude``.  The field is then the same
function of :math:`z/L` at every grid size, so refinement studies compare like
with like.  ``"white"`` is the paper's independent noise per grid point.

A saved state (``[initial] state = "run.npz"``) continues a run: its last
complete frame, radius and chemical, resampled to this scene's grid (spectrally
on the Fourier grid, linearly on the finite-volume one), for the same tube.

``added_noise`` (with a mode or a saved state) adds to that start noise on both
fields, :math:`\epsilon\to\epsilon+\sigma\xi_1` and :math:`c\to c+\sigma\xi_2`,
where :math:`\xi_1`, :math:`\xi_2` are drawn as the radius noise above (same
basis, unit standard deviation), one after the other from one generator seeded
by ``seed``: :math:`\xi_1` is the field a noise start of that seed would give.
A noise start on the radius alone leaves the concentration at equilibrium, so
it excites a fixed combination of the two eigenvectors of each mode; noise on
both fields excites them independently.
"""

from __future__ import annotations

import json
import math

import numpy as np

from simulate.engine.grids import SpectralGrid

__all__ = ["radius_perturbation", "added_noise", "initial_state", "saved_state", "resample"]


def _basis(boundary: str, m: int, xi: np.ndarray) -> list[np.ndarray]:
    if boundary == "periodic":
        return [np.cos(2 * np.pi * m * xi), np.sin(2 * np.pi * m * xi)]
    if boundary == "closed":
        return [np.sin(np.pi * m * xi)]
    if boundary == "sealed":
        return [np.cos(np.pi * m * xi)]
    return [np.cos(np.pi * (m - 0.5) * xi)]  # flow: free at 0, fixed at L


def radius_perturbation(initial, boundary: str, xi: np.ndarray) -> np.ndarray:
    """The strain perturbation at positions ``xi = z / L`` (a 1-D array)."""
    if initial.kind == "mode":
        return initial.amplitude * _basis(boundary, initial.mode, xi)[0]
    return _noise(np.random.default_rng(initial.seed), initial, initial.amplitude, boundary, xi)


def added_noise(initial, boundary: str, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(d_eps, d_c)``: the ``added_noise`` of ``initial`` at ``xi = z / L``, each of
    standard deviation ``initial.added_noise`` (zeros when it is 0)."""
    sigma = getattr(initial, "added_noise", 0.0)
    if not sigma:
        return np.zeros_like(xi), np.zeros_like(xi)
    rng = np.random.default_rng(initial.seed)
    d_eps = _noise(rng, initial, sigma, boundary, xi)
    return d_eps, _noise(rng, initial, sigma, boundary, xi)


def _noise(rng, initial, amplitude: float, boundary: str, xi: np.ndarray) -> np.ndarray:
    """One field of noise of standard deviation ``amplitude`` drawn from ``rng``, in
    ``initial.noise_basis`` (on ``initial.noise_modes`` modes)."""
    if initial.noise_basis == "white":
        eps = rng.normal(0.0, amplitude, xi.shape)
        if boundary in ("closed",):
            eps[0] = eps[-1] = 0.0
        elif boundary == "flow":
            eps[-1] = 0.0
        return eps
    eps = np.zeros_like(xi)
    variance = 0.0
    for m in range(1, initial.noise_modes + 1):
        for shape in _basis(boundary, m, xi):
            coef = rng.normal()
            eps += coef * shape
            variance += coef**2 / 2  # each basis function has mean square 1/2
    return eps * (amplitude / np.sqrt(variance))


class InitialStateError(ValueError):
    """The requested perturbation is not a tube (the radius goes through zero)."""


def travelling_mode(
    rhs, grid, L: float, mode: int, direction: int
) -> tuple[np.ndarray, np.ndarray]:
    r"""``(eps, g - 1)`` of unit radius amplitude for the linear mode ``mode`` that
    travels towards ``direction * z``, on ``grid``.

    The 2x2 matrix of the linear dynamics of that Fourier mode is measured from
    the solver's own right-hand side (responses to cosine perturbations of
    :math:`\epsilon` and of :math:`g` of size 1e-7), so the mode is that of the
    discretisation.  A mode :math:`e^{ikz+st}` travels towards :math:`-z` if
    :math:`\operatorname{Im}s>0`.
    """
    z = grid.nodes(np.array([L]))[0]
    wave = np.cos(2 * np.pi * mode * z / L)
    delta = 1e-7
    Ls = np.array([[L]])
    columns = []
    for field in (0, 1):
        eps = delta * wave if field == 0 else np.zeros_like(z)
        g = (1 + eps) ** 2 + (delta * wave if field == 1 else 0.0)
        dy = rhs(np.zeros(1), np.stack([(1 + eps) ** 2, g])[None], Ls)[0]
        deps = dy[0] / (2 * (1 + eps))
        columns.append([np.fft.rfft(deps)[mode], np.fft.rfft(dy[1] - 2 * (1 + eps) * deps)[mode]])
    # response of mode m per unit cosine: rfft of cos has n/2 in mode m; the
    # g tendency is taken at fixed concentration so columns are in (eps, g - A)
    Mm = np.array(columns).T / (delta * len(z) / 2)
    s, v = np.linalg.eig(Mm)
    j = int(np.argmin(direction * s.imag))  # +z needs Im s < 0
    vec = v[:, j] / v[0, j]
    phase = np.exp(2j * np.pi * mode * z / L)
    return np.real(vec[0] * phase), np.real(vec[1] * phase)


def initial_state(initial, boundary: str, grid, L: float, rhs=None) -> np.ndarray:
    """State ``(1, 2, N)`` on ``grid`` for a tube of length ``L``.

    ``rhs`` (the solver's right-hand side) is needed for a travelling mode only.

    Raises
    ------
    InitialStateError
        If the perturbation, or its projection onto the kept modes, puts the
        radius through zero somewhere (rather than folding it to ``|1 + eps|``).
    """
    xi = grid.nodes(np.array([L]))[0] / L
    if initial.kind == "state":
        y = saved_state(initial.state, boundary, grid, L)
        if getattr(initial, "added_noise", 0.0):
            y = _with_added_noise(y, initial, boundary, xi)
        return _project(grid, y, L)
    direction = getattr(initial, "direction", 0)
    if direction and boundary != "periodic":
        raise InitialStateError("[initial] direction needs a periodic tube")
    if direction:
        eps, dc = travelling_mode(rhs, grid, L, initial.mode, direction)
        eps, dc = initial.amplitude * eps, initial.amplitude * dc
    else:
        eps = radius_perturbation(initial, boundary, xi)
        dc = 0.0
    what = (
        f"[initial] {'noise' if initial.kind == 'noise' else 'amplitude'} = {initial.amplitude:g}"
    )
    d_eps, d_c = added_noise(initial, boundary, xi)
    if getattr(initial, "added_noise", 0.0):
        eps, dc = eps + d_eps, dc + d_c
        what += f" with added_noise = {initial.added_noise:g}"
        if np.min(1 + dc) <= 0:
            j = int(np.argmin(dc))
            raise InitialStateError(
                f"{what} puts the concentration through zero at z = {xi[j] * L:.4g} m "
                f"(c / c* = {1 + dc[j]:.3g}); use a smaller added_noise"
            )
    if np.min(1 + eps) <= 0:
        j = int(np.argmin(eps))
        raise InitialStateError(
            f"{what} puts the radius through zero at z = {xi[j] * L:.4g} m "
            f"(1 + eps = {1 + eps[j]:.3g}); use a smaller amplitude"
        )
    A = (1 + eps) ** 2
    y = _project(grid, np.stack([A, A * (1 + dc)])[None], L)
    if np.min(y[:, 0]) <= 0:
        j = int(np.argmin(y[0, 0]))
        raise InitialStateError(
            f"{what}: its projection onto the kept modes puts the radius through zero at "
            f"z = {xi[j] * L:.4g} m; use a smaller amplitude"
        )
    return y


def _with_added_noise(y: np.ndarray, initial, boundary: str, xi: np.ndarray) -> np.ndarray:
    """The state ``y`` ``(1, 2, N)`` with ``initial``'s added noise on ε and on c."""
    A, g = y[0]
    eps, c = np.sqrt(A) - 1.0, g / A
    d_eps, d_c = added_noise(initial, boundary, xi)
    eps, c = eps + d_eps, c + d_c
    if np.min(1 + eps) <= 0 or np.min(c) <= 0:
        raise InitialStateError(
            f"[initial] added_noise = {initial.added_noise:g} puts the radius or the "
            f"concentration of the saved state through zero; use a smaller added_noise"
        )
    A = (1 + eps) ** 2
    return np.stack([A, c * A])[None]


def saved_state(path: str, boundary: str, grid, L: float) -> np.ndarray:
    """The last complete frame of the run saved at ``path``, as a state ``(1, 2, N)``
    on ``grid`` (resampled if the run had another number of points).

    Raises
    ------
    InitialStateError
        If the file is not a run's ``.npz``, or its tube differs (length, ends).
    """
    what = f"[initial] state = {path!r}"
    try:
        with np.load(path) as data:
            eps, c, L_saved = data["eps"], data["c"], data["L"]
            meta = json.loads(str(data["meta"]))
    except (OSError, ValueError, KeyError) as exc:
        raise InitialStateError(f"{what}: not a saved run ({_one_line(exc)})") from None
    saved_boundary = meta.get("scene", {}).get("tube", {}).get("boundary")
    if saved_boundary != boundary:
        raise InitialStateError(f"{what}: saved from a {saved_boundary} tube, not {boundary}")
    ok = np.flatnonzero(np.all(np.isfinite(eps), axis=1) & np.all(np.isfinite(c), axis=1))
    if not ok.size:
        raise InitialStateError(f"{what}: the run has no complete frame")
    j = ok[-1]
    if not math.isclose(float(L_saved[j]), L, rel_tol=1e-9):
        raise InitialStateError(
            f"{what}: its tube is {float(L_saved[j]):.6g} m long, this scene's {L:.6g} m"
        )
    A = (1 + eps[j]) ** 2
    y = np.stack([A, c[j] * A])[None]
    if y.shape[-1] != grid.size:
        periodic = boundary == "periodic"
        y = resample(y, grid.n, isinstance(grid, SpectralGrid), periodic)
    return y


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _project(grid, y: np.ndarray, L: float) -> np.ndarray:
    """Remove from the initial state the modes the dynamics cannot hold (the
    cut-off band).  The deviation from equilibrium is projected, not the state:
    it vanishes at held ends, so its odd extension is continuous there and the
    truncated series does not ring."""
    out = 1.0 + np.asarray(grid.project(y - 1.0, float(L)))
    if getattr(grid, "fixed_left", False):
        out[..., 0] = 1.0
    if getattr(grid, "fixed_right", False):
        out[..., -1] = 1.0
    return out


def resample(y: np.ndarray, n_new: int, spectral: bool, periodic: bool) -> np.ndarray:
    """Fields ``(..., N)`` on a grid of ``n_new`` points of the same tube."""
    N = y.shape[-1]
    if spectral:
        spec = np.fft.rfft(y, axis=-1)
        out = np.zeros(y.shape[:-1] + (n_new // 2 + 1,), dtype=complex)
        out[..., : spec.shape[-1]] = spec
        if N % 2 == 0 and n_new > N:
            out[..., N // 2] *= 0.5  # split the old Nyquist mode between +/- frequencies
        return np.fft.irfft(out, n=n_new, axis=-1) * (n_new / N)
    xi_old = np.arange(N) / (N if periodic else N - 1)
    size_new = n_new if periodic else n_new + 1
    xi_new = np.arange(size_new) / (n_new if periodic else n_new)
    if periodic:
        ext = np.concatenate([y, y[..., :1]], axis=-1)
        xi_old = np.arange(N + 1) / N
        return np.stack([np.interp(xi_new, xi_old, row) for row in ext.reshape(-1, N + 1)]).reshape(
            y.shape[:-1] + (size_new,)
        )
    return np.stack([np.interp(xi_new, xi_old, row) for row in y.reshape(-1, N)]).reshape(
        y.shape[:-1] + (size_new,)
    )
