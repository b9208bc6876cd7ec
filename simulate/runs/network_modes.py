r"""A network run on the network's spatial modes: which of them its state is made of.

On a network of equal radii the long-wave modes of the linear theory
(:func:`stability.network_modes`) have the shapes of the Kirchhoff Laplacian's
eigenfunctions, :math:`-\psi_j''=k_j^2\psi_j` on every edge, continuous at the
nodes with zero net derivative (``docs/networks.md``), and grow at the tube's
rate :math:`s_+(k_j)`.  Those shapes are real and orthogonal, so a run's strain
is split without ambiguity,

.. math::

    \tilde\epsilon(x,t)=\sum_jb_j(t)\,\psi_j(x),\qquad
    b_j(t)=\langle\psi_j,\tilde\epsilon(t)\rangle_w,

with :math:`\langle f,g\rangle_w=\sum_pw_pf_pg_p` the volume-weighted sum over the
run's points (:func:`~simulate.runs.network_analysis.point_volumes`) and
:math:`\tilde\epsilon` the strain less its weighted mean (the strain itself on a
network with ``closed`` nodes, where the uniform state is no mode).

:func:`laplacian_modes` gives the :math:`\psi_j` of the run's own points: the
finite-volume Laplacian of the engine's grid
(:class:`stability.network.discrete.FVLayout`: conductance :math:`a_e^2/\Delta z`
between neighbours, volume :math:`w_p`), a symmetric generalised eigenproblem
solved whole, so the basis is complete and :math:`\sum_j\text{share}_j=1`; its
:math:`k_j` converge to :func:`stability.network.kirchhoff_wavenumbers` as
:math:`\Delta z^2` (tested).  With unequal radii the weights make it the
Laplacian of the chemical's diffusion (:math:`\sum_ea_e^2\partial\psi=0` at a
node), whose eigenfunctions approximate the linear modes' shapes; the exact
modes there are not orthogonal (a least-squares fit by them is ill-conditioned:
condition numbers of 10^3 to 10^5 at 40 to 80 modes, shares far above 1,
measured), so they are not used as the basis.  ``closed`` nodes are zero
(Dirichlet); other ends, as in the spectrum, are sealed.

Each mode's **share** is :math:`\langle b_j^2\rangle_t/\langle\|\tilde\epsilon\|_w^2\rangle_t`.
Two dominant modes (largest shares) oscillating at one frequency have the phase
lag :math:`\Delta=\arg\hat b_1(\omega)\overline{\hat b_2(\omega)}` of their
amplitudes' Fourier coefficients at the run's dominant frequency :math:`\omega`;
its **quadrature** :math:`|\sin\Delta|` is 1 when they are a quarter period apart
(the lag Dionne, Jensen & Ronellenfitsch found best for transport in their
network model) and 0 in phase or antiphase (a real shape's sign is arbitrary).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simulate.runs.network_analysis import point_volumes

__all__ = ["ModeProjection", "laplacian_modes", "project_onto_modes"]


@dataclass(frozen=True, eq=False)
class ModeProjection:
    """A run's frames on the network's Laplacian eigenmodes (see the module docstring).

    Attributes
    ----------
    k_per_m
        Each mode's wavenumber :math:`k_j` [1/m], ascending (the uniform mode,
        ``k = 0``, left out: the strain is taken less its mean).
    t
        The frames' times [s].
    amplitudes
        :math:`b_j(t)`, shape ``(n_t, modes)``.
    shares
        Each mode's share of the frames' norm; they sum to 1.
    growth_per_s
        The linear growth rate of each mode, :math:`\\max\\operatorname{Re}s(k_j)`
        of the tube at the reference radius (exact for equal radii), or None.
    """

    k_per_m: np.ndarray
    t: np.ndarray
    amplitudes: np.ndarray
    shares: np.ndarray
    growth_per_s: np.ndarray | None = None

    @property
    def dominant(self) -> int:
        """The index of the mode of largest share."""
        return int(np.argmax(self.shares))

    @property
    def wavelengths_m(self) -> np.ndarray:
        """:math:`2\\pi/k_j` [m]."""
        return 2 * math.pi / self.k_per_m

    @property
    def growth_rank(self) -> int | None:
        """How many modes grow faster than the dominant one (0: it is the fastest)."""
        if self.growth_per_s is None:
            return None
        return int(np.sum(self.growth_per_s > self.growth_per_s[self.dominant]))

    def share_between(self, k_low: float = 0.0, k_high: float = math.inf) -> float:
        """The share of the modes with ``k_low <= k < k_high`` [1/m]."""
        inside = (self.k_per_m >= k_low) & (self.k_per_m < k_high)
        return float(self.shares[inside].sum())

    @property
    def quadrature(self) -> float:
        """:math:`|\\sin\\Delta|` of the two largest shares' phase lag at the dominant
        frequency (1: a quarter period apart, 0: in phase or antiphase); NaN for
        fewer than two modes or frames without oscillation."""
        if len(self.shares) < 2 or len(self.t) < 3:
            return math.nan
        first, second = np.argsort(self.shares)[::-1][:2]
        b = self.amplitudes[:, [first, second]]
        spectrum = np.fft.rfft(b - b.mean(axis=0), axis=0)
        power = np.sum(np.abs(spectrum[1:]) ** 2, axis=1)
        if not np.any(power > 0):
            return math.nan
        peak = 1 + int(np.argmax(power))  # the dominant frequency of the two
        return float(abs(math.sin(np.angle(spectrum[peak, 0] * np.conj(spectrum[peak, 1])))))

    def to_dict(self) -> dict:
        """The numbers (no frames) as plain JSON-ready values."""
        growth = None if self.growth_per_s is None else self.growth_per_s.tolist()
        return {
            "k_per_m": self.k_per_m.tolist(),
            "shares": self.shares.tolist(),
            "growth_per_s": growth,
            "dominant": self.dominant,
            "dominant_k_per_m": float(self.k_per_m[self.dominant]),
            "growth_rank": self.growth_rank,
            "quadrature": self.quadrature,
        }


def laplacian_modes(network, cells, a: float) -> tuple[np.ndarray, np.ndarray]:
    """The finite-volume Laplacian's eigenmodes on a run's points.

    Parameters
    ----------
    network, cells
        The run's :class:`~stability.network.Network` and cells per edge.
    a
        The reference radius [m] (the weights' unit).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The wavenumbers :math:`k_j` [1/m], ascending, and the modes ``(modes,
        points)`` (cells in edge order, then nodes), orthonormal in the volume
        weights and zero at ``closed`` nodes, the uniform mode included first
        when there is no closed node.
    """
    from scipy.linalg import eigh

    from stability.network.discrete import fv_layout

    layout = fv_layout(network, cells)  # the engine's points, in a run's order
    rho2 = (np.asarray(network.radii_m) / a) ** 2
    K = layout.stiffness(rho2).toarray()  # conductance a_e^2 / dz between neighbours
    w = layout.volumes(a)
    f = layout.free  # Dirichlet at closed nodes
    mu, vecs = eigh(K[np.ix_(f, f)], np.diag(w[f]), check_finite=False)
    modes = np.zeros((len(mu), layout.size))
    modes[:, f] = vecs.T  # eigh normalises to vecs^T W vecs = 1
    return np.sqrt(np.clip(mu, 0.0, None)), modes


def project_onto_modes(network, cells, a: float, eps_cells, eps_nodes, t, *,
                       growth=None) -> ModeProjection:  # fmt: skip
    """Split network frames over the network's Laplacian eigenmodes.

    Parameters
    ----------
    network, cells, a
        The run's :class:`~stability.network.Network`, cells per edge and
        reference radius [m].
    eps_cells, eps_nodes
        The strain ``(n_t, cells)`` (edge order) and ``(n_t, nodes)``.
    t
        The frames' times [s], evenly spaced.
    growth
        A function of the wavenumbers [1/m] giving each mode's linear growth
        rate [1/s], or None.

    Returns
    -------
    ModeProjection

    Raises
    ------
    ValueError
        If the frames do not match the network's points.
    """
    eps = np.concatenate([eps_cells, eps_nodes], axis=1)
    w = np.concatenate(point_volumes(network, cells, a))
    if eps.shape[1] != len(w):
        raise ValueError(
            f"project_onto_modes: the frames have {eps.shape[1]} points, the network "
            f"with these cells {len(w)}"
        )
    k, psi = laplacian_modes(network, cells, a)
    x = eps
    if not network.nodes_of_kind("closed"):  # the uniform mode: the mean, taken out
        k, psi = k[1:], psi[1:]
        x = eps - (eps @ w / w.sum())[:, None]
    b = (x * w) @ psi.T  # (n_t, modes)
    total = np.mean(np.sum(w * x**2, axis=1))
    shares = np.mean(b**2, axis=0) / total if total > 0 else np.zeros(len(k))
    return ModeProjection(
        k_per_m=k,
        t=np.asarray(t),
        amplitudes=b,
        shares=shares,
        growth_per_s=None if growth is None else np.asarray(growth(k), float),
    )
