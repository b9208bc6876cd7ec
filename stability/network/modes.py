r"""The network's long-wave modes, exact, with their shapes: :func:`network_modes`.

A mode is :math:`(\hat\epsilon,\hat c)(z)\,e^{st}` on every edge, with ``s`` an
eigenvalue of the vertex matrix :math:`M(s)` (:mod:`stability.network.secular`).
The *long-wave* modes are the network's continuation of the tube's oscillatory
branch, the complex pair through :math:`\lambda_{lin}`; each is reported once,
with :math:`\operatorname{Im}s>0` (its conjugate is a mode too: the physical
perturbation is :math:`\operatorname{Re}[\hat\epsilon(z)e^{st}]`).

How they are found:

1. the linearised finite-volume scheme of the engine
   (:mod:`stability.network.discrete`, about 24 points per :math:`\lambda_{lin}`)
   gives guesses: its eigenpairs nearest the tube's fastest mode, by
   shift-invert Arnoldi, enough of them that every mode growing faster than
   the ``count``-th lies inside the searched disc (checked against the tube's
   branches :math:`s_+(k)` at every radius of the network);
2. Newton's method on :math:`M(s)v=0` from each guess, its eigenvector
   interpolated to the nodes, in the order of the guesses' growth, until
   ``count`` modes are found and the next guess grows slower than the last
   found by more than the guesses' error;
3. eigenpairs that converged to one eigenvalue with parallel vectors (one mode
   found twice, one missed) are replaced by every eigenpair Beyn's contour
   method finds on a circle around their guesses.

Flow ends: the linear theory is about the uniform state without imposed flux,
so a ``flow`` node is a sealed end here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..model import Model
from ..parameters import Parameters
from .discrete import DiscreteModes, discrete_modes, fv_layout
from .edge import edge_operator
from .graph import Network
from .secular import SecularProblem, beyn, refine, secular_problem
from .shape import NetworkMode, mode_of

__all__ = ["NetworkMode", "network_modes"]

#: Points per wavelength of the fastest tube mode in the finite-volume guesses.
GUESS_POINTS_PER_WAVELENGTH = 24
_KL_REDO = 2.8  # a converged s whose pieces exceed this |k| l is solved again, finer


# ----------------------------------------------------------------------
# Input
# ----------------------------------------------------------------------
def _resolve(network, params, coupling, model, count) -> tuple[Parameters, Model, int]:
    if not isinstance(network, Network):
        raise ValueError(
            "network must be a stability.network.Network (see network_from_graph), got "
            f"{type(network).__name__}"
        )
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
        raise ValueError(f"count must be an integer >= 1, got {count!r}")
    if params is None:
        params = Parameters()
    elif isinstance(params, Mapping):
        params = Parameters.from_mapping(params)
    elif not isinstance(params, Parameters):
        raise ValueError(f"params must be Parameters or a mapping, got {type(params).__name__}")
    if model is None:
        model = Model(coupling=coupling)
    elif not isinstance(model, Model):
        raise ValueError(f"model must be a stability.Model, got {type(model).__name__}")
    return params, model, int(count)


def network_modes(
    network: Network,
    *,
    params: Parameters | Mapping | None = None,
    coupling: str = "local",
    model: Model | None = None,
    count: int = 10,
) -> list[NetworkMode]:
    """The ``count`` fastest-growing long-wave modes of ``network``, exact.

    Parameters
    ----------
    network
        A :class:`~stability.network.Network` (lengths and radii in m).
    params
        :class:`~stability.parameters.Parameters` or a mapping of them (SI; the
        paper's by default).  The parameter ``a`` is only a unit here: each
        edge has its own radius.
    coupling
        ``"local"`` (default) or ``"integrated"``; ignored if ``model`` is given.
    model
        The :class:`~stability.model.Model` (effects, laws), e.g. a scene's.
    count
        How many modes (fewer if the network has fewer oscillatory modes).

    Returns
    -------
    list of NetworkMode
        Sorted by growth rate, fastest first; a degenerate mode appears as often
        as its multiplicity, with independent shapes.

    Raises
    ------
    ValueError
        For a bad argument (named), or a model without diffusion.

    Examples
    --------
    >>> import networkx as nx
    >>> from stability.network import network_from_graph
    >>> G = nx.star_graph(3)  # a centre and three sealed leaves
    >>> for (u, v), L in zip(G.edges, (6e-3, 9e-3, 4e-3)):
    ...     G.edges[u, v]["length_m"] = L
    >>> modes = network_modes(network_from_graph(G, default_radius_m=100e-6), count=3)
    >>> [round(m.period_s, 1) for m in modes]  # doctest: +SKIP
    """
    import scipy.sparse.linalg  # noqa: F401  (loads scipy's BLAS: threadpool_limits sees it)
    from threadpoolctl import threadpool_limits

    params, model, count = _resolve(network, params, coupling, model, count)
    edge_operator(model)  # refuses a model without diffusion, before any work
    branches = _tube_branches(network, params, model)
    if branches is None:
        return []
    # Small dense blocks and Arnoldi's orthogonalisation: BLAS threads only contend
    # (ARPACK on 2 busy cores: 0.39 s with one thread, 13.9 s with two; measured).
    with threadpool_limits(limits=1, user_api="blas"):
        guesses = _guesses(network, params, model, count, branches)
        if not len(guesses.s):  # no complex pair at the network's wavenumbers
            return []
        return _refine_all(network, params, model, count, guesses)


# ----------------------------------------------------------------------
# The tube's branches at each radius, and the guesses
# ----------------------------------------------------------------------
@dataclass(frozen=True)
class _Branches:
    arcs: np.ndarray  # s_+(k) on the complex-pair region of every distinct radius
    peaks: np.ndarray  # the fastest tube mode of each distinct radius
    wavelength: float  # the shortest fastest-mode wavelength over the radii


def _tube_branches(network, params, model) -> _Branches | None:
    from ..spectrum import eigenvalues

    arcs, peaks, wavelengths = [], [], []
    for a in np.unique(np.asarray(network.radii_m)):
        k = np.geomspace(1e-5, 10.0, 1500) / a
        s = eigenvalues(params.replace(a=float(a)), k, model)[0]
        pair = np.abs(s.imag) > 1e-12 * np.abs(s)
        if not pair.any():
            continue
        i = np.argmax(np.where(pair, s.real, -np.inf))
        arcs.append(s[pair])
        peaks.append(s[i])
        wavelengths.append(2 * math.pi / k[i])
    if not arcs:
        return None
    return _Branches(np.concatenate(arcs), np.asarray(peaks), min(wavelengths))


#: Finite-volume eigenpairs asked for per shift, beyond twice the modes wanted.
_EXTRA = 8
_MAX_SHIFTS = 16


def _guesses(network, params, model, count, branches: _Branches) -> DiscreteModes:
    """Finite-volume eigenpairs with Im s > 0, fastest first: enough of them that
    every mode growing faster than the ``count``-th lies in a searched disc.

    Each shift-invert solve returns the eigenvalues nearest its shift, a disc;
    the part of the tube's branches (every radius) growing faster than the
    ``count``-th eigenvalue found so far must lie in the discs, else the next
    shift is that part's fastest point.  The first shift is the fastest tube mode
    of all the radii.
    """
    # the fastest tube mode's wavelength, or the network's size when that is longer
    dz = min(branches.wavelength, network.total_length_m) / GUESS_POINTS_PER_WAVELENGTH
    cells = [max(4, math.ceil(L / dz)) for L in network.lengths_m]
    layout = fv_layout(network, cells)
    n_max = 2 * len(layout.free) - 2
    n_ev = min(2 * count + _EXTRA, n_max)
    shift = complex(branches.peaks[np.argmax(branches.peaks.real)])
    s_all, V_all, discs = [], [], []
    while True:
        dm = discrete_modes(layout, params, model, count=n_ev, shift=shift)
        reach = np.inf if n_ev >= n_max else float(np.max(np.abs(dm.s - shift)))
        discs.append((shift, reach))
        for j in np.flatnonzero(dm.s.imag > 1e-9 * np.abs(dm.s)):
            vec = np.concatenate([dm.A_hat[j], dm.g_hat[j], dm.sigma_hat[j] / params.E])
            vec = vec / np.linalg.norm(vec)
            # found before (by another shift) if in the span of the vectors kept at
            # this eigenvalue: a multiple one comes back in another basis
            same = [
                v for s, v in zip(s_all, V_all, strict=True) if abs(dm.s[j] - s) < 1e-9 * abs(s)
            ]
            if not same or np.linalg.matrix_rank(np.stack([*same, vec]), tol=1e-6) > len(same):
                s_all.append(dm.s[j])
                V_all.append(vec)
        growth = np.sort(np.real(s_all))[::-1]
        threshold = growth[count - 1] if len(growth) >= count else -np.inf
        wanted = branches.arcs[branches.arcs.real >= threshold]
        covered = np.zeros(len(wanted), dtype=bool)
        for c, r in discs:
            covered |= np.abs(wanted - c) <= 0.9 * r
        if covered.all() or len(discs) >= _MAX_SHIFTS:
            break
        rest = wanted[~covered]
        shift = complex(rest[np.argmax(rest.real)])
    order = np.argsort(-np.real(s_all))
    n = layout.size
    V = np.asarray(V_all).reshape(-1, 3 * n)[order]
    return DiscreteModes(
        s=np.asarray(s_all)[order],
        A_hat=V[:, :n],
        g_hat=V[:, n : 2 * n],
        sigma_hat=V[:, 2 * n :] * params.E,
        layout=layout,
    )


def _start_vector(problem: SecularProblem, guesses: DiscreteModes, i: int) -> np.ndarray:
    """The guess's ``(sigma / E, c)`` at the pieces' free nodes (linear interpolation
    along each edge to the points that cut it)."""
    lay, pieces, net = guesses.layout, problem.pieces, problem.network
    sigma = guesses.sigma_hat[i] / problem.params.E
    c = guesses.g_hat[i] - guesses.A_hat[i]
    u = np.zeros((pieces.n_nodes, 2), complex)
    n_int = lay.n_interior
    u[: net.n_nodes, 0] = sigma[n_int:]
    u[: net.n_nodes, 1] = c[n_int:]
    cut = np.flatnonzero(np.diff(pieces.edge) == 0) + 1  # pieces starting at a cut point
    for e in np.unique(pieces.edge[cut]):
        mine = cut[pieces.edge[cut] == e]
        z = pieces.z0[mine]
        for col, values in enumerate((sigma, c)):
            zz, f = lay.profile(values, e)
            u[pieces.start[mine], col] = np.interp(z, zz, f.real) + 1j * np.interp(z, zz, f.imag)
    return u[~pieces.dirichlet].ravel()


def _refine_all(
    network, params, model, count, guesses: DiscreteModes, also=()
) -> list[NetworkMode]:
    op = edge_operator(model)
    radii = np.asarray(network.radii_m)

    def k_max(values) -> np.ndarray:
        x = [np.abs(np.linalg.eigvals(op.X_at(s, params, radii))).max(axis=-1) for s in values]
        return 1.1 * np.sqrt(np.max(x, axis=0))

    top = [*guesses.s[: count + 8], *also]
    problem = secular_problem(network, params, model, k_max=k_max(top))
    accepted: list[tuple[complex, np.ndarray, float, int]] = []  # (s, v, residual, guess)
    error = 0.0
    for i, s_h in enumerate(guesses.s):
        if len(accepted) >= count:
            # one eigenpair found twice counts once: separate before counting
            accepted = _separate(problem, accepted, guesses, error)
        if len(accepted) >= count:
            growth = sorted((a[0].real for a in accepted), reverse=True)[count - 1]
            if s_h.real < growth - 2 * error - 1e-12 * abs(s_h):
                break
        r = refine(problem, s_h, _start_vector(problem, guesses, i))
        if not (r.converged and r.residual < 1e-8 and r.s.imag > 0):
            continue
        if problem.kl(r.s) > _KL_REDO:  # the pieces are too long at this s: cut finer
            return _refine_all(network, params, model, count, guesses, (*also, r.s))
        accepted.append((r.s, r.v, r.residual, i))
        error = max(error, abs(r.s - s_h))
    accepted = _separate(problem, accepted, guesses, error)
    accepted.sort(key=lambda a: -a[0].real)
    return [
        mode_of(problem, s, v, residual=res, discrete_s=guesses.s[g])
        for s, v, res, g in accepted[:count]
    ]


def _separate(problem, accepted, guesses, error):
    """Replace eigenpairs found twice (same ``s``, parallel vectors) by every
    eigenpair on a circle around their guesses (:func:`beyn`)."""
    out, done = [], set()
    for i, found in enumerate(accepted):
        if i in done:
            continue
        s = found[0]
        group = [j for j in range(len(accepted)) if abs(accepted[j][0] - s) < 1e-8 * abs(s)]
        done.update(group)
        vectors = np.stack([accepted[j][1] / np.linalg.norm(accepted[j][1]) for j in group])
        rank = np.linalg.matrix_rank(vectors, tol=1e-6)
        if rank == len(group):
            out.extend(accepted[j] for j in group)
            continue
        around = [guesses.s[accepted[j][3]] for j in group] + [s]
        center = complex(np.mean(around))
        others = [a[0] for a in accepted if abs(a[0] - s) >= 1e-8 * abs(s)]
        radius = max(np.max(np.abs(np.asarray(around) - center)) * 1.5, 4 * error)
        if others:
            radius = min(radius, 0.5 * np.min(np.abs(np.asarray(others) - center)))
        rng = np.random.default_rng(0)
        for s_b, v_b in beyn(problem, center, radius, probes=len(group) + 4, rng=rng):
            r = refine(problem, s_b, v_b)
            if r.converged and r.residual < 1e-8 and r.s.imag > 0:
                out.append((r.s, r.v, r.residual, accepted[group[0]][3]))
    return out
