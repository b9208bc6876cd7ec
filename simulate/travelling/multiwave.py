r"""Where the k-wave states are stable: bands of wave size along the one-wave branch.

The k-wave state of a tube of length :math:`L` is the one-wave wave of length
:math:`\ell=L/k` repeated (:func:`simulate.travelling.bloch.tile`), so every point of
the one-wave branch at :math:`\ell` is also a k-wave state at :math:`k\ell`.
Its stability there is the union of the Bloch blocks
:math:`\theta_j=2\pi j/k` (:func:`simulate.travelling.bloch.bloch_spectrum`); block 0 is
the one-wave spectrum already on the branch.  Along the branch the leading
long-wave growth rate of the k-wave state changes sign where the state gains
stability (going up in :math:`\ell`: the *short end*, below which waves merge)
and where it loses it (the *long end*, above which waves split); each change
is bisected in :math:`\ell` at fixed ``n`` as the one-wave :math:`L_{lim}` is.
A large k (24, say) samples :math:`\theta` finely enough to stand for an
unbounded tube, where every :math:`\theta` is allowed: its band is the band
of wave sizes stable in any long tube.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from simulate.travelling.bloch import bloch_spectrum
from simulate.travelling.branch_report import critical_of
from simulate.travelling.continuation import Branch, Options, Point, solve_at
from simulate.travelling.moving_frame import Stability
from simulate.travelling.waves import stability

__all__ = ["Edge", "Band", "k_wave_spectrum", "stability_band"]


@dataclass
class Edge:
    """One change of stability of the k-wave state along the branch.

    ``side`` is ``"short"`` (stable above, unstable below) or ``"long"``
    (stable below, unstable above); ``bracket`` the wave lengths ``l`` [m]
    that bracket it; ``critical`` what goes unstable just beyond it
    (:func:`simulate.travelling.branch_report.critical_of` on the k-wave spectrum, mode
    numbers of ``L = k l``, with the Bloch block).
    """

    side: str
    bracket: tuple[float, float]
    critical: dict

    @property
    def wave_length(self) -> float:
        return 0.5 * (self.bracket[0] + self.bracket[1])


@dataclass
class Band:
    """The stability of the k-wave state along a branch.

    ``wave_lengths`` [m] and ``growth`` [1/s] (leading long-wave rate of the
    k-wave state) and ``block`` (its Bloch index) per branch point; ``edges``
    the bisected changes; ``stable`` the intervals of ``l`` [m] where it is
    stable, ends at the edges or at the branch's computed ends.
    """

    k: int
    wave_lengths: list[float]
    growth: list[float]
    block: list[int]
    edges: list[Edge] = field(default_factory=list)
    stable: list[tuple[float, float]] = field(default_factory=list)
    wall_s: float = 0.0

    def as_dict(self, lam: float) -> dict:
        """JSON form; lengths in λ_lin, both as wave size ``l`` and tube ``L = k l``."""

        def edge(e: Edge) -> dict:
            return {
                "side": e.side,
                "wave_size_over_lambda_lin": e.wave_length / lam,
                "length_over_lambda_lin": self.k * e.wave_length / lam,
                "bracket_wave_size_over_lambda_lin": [b / lam for b in e.bracket],
                "critical": e.critical,
            }

        return {
            "waves": self.k,
            "stable_wave_size_over_lambda_lin": [[a / lam, b / lam] for a, b in self.stable],
            "stable_length_over_lambda_lin": [
                [self.k * a / lam, self.k * b / lam] for a, b in self.stable
            ],
            "edges": [edge(e) for e in self.edges],
            "wall_s": self.wall_s,
            "along_branch": [
                {"wave_size_over_lambda_lin": x / lam, "growth_rate_per_s": g, "block": j}
                for x, g, j in zip(self.wave_lengths, self.growth, self.block, strict=True)
            ],
        }


def k_wave_spectrum(point: Point, k: int, **options) -> Stability:
    """The spectrum of the k-wave state made of ``point``'s wave (block 0 reused)."""
    if k == 1:
        return point.stab
    return bloch_spectrum(point.wave, k, one_wave=point.stab, **options)


def _rate(st: Stability) -> tuple[float, int]:
    i = np.flatnonzero(st.long_wave)
    if not i.size:
        return -np.inf, -1
    return float(st.eigenvalues[i[0]].real), int(st.block[i[0]]) if st.block is not None else 0


def stability_band(
    scene, branch: Branch, k: int, opts: Options | None = None, *, progress: bool = False
) -> Band:
    """The wave sizes ``l`` along ``branch`` where the k-wave state is stable to
    long-wave perturbations of period ``k l``, its edges bisected to
    ``opts.bisect_tol`` λ_lin (see the module docstring)."""
    t0 = time.perf_counter()
    opts = opts or Options()
    lam = branch.lam
    pts = [p for p in branch.points if p.stage != "bisection"]
    it = pts
    if progress:
        from tqdm import tqdm

        it = tqdm(pts, desc=f"{k}-wave stability", unit="point", leave=False)
    rates = [_rate(k_wave_spectrum(p, k)) for p in it]
    g = [r[0] for r in rates]
    band = Band(k, [p.L for p in pts], g, [r[1] for r in rates])
    for i in range(len(pts) - 1):
        a, b = pts[i], pts[i + 1]
        if b.L <= a.L or (g[i] <= 0) == (g[i + 1] <= 0):
            continue
        side = "long" if g[i] <= 0 else "short"
        lo, hi = a, b  # lo on the stable side for "long", unstable for "short"
        st_hi = None
        n = a.wave.disc.n
        while hi.L - lo.L > opts.bisect_tol * lam:
            L = 0.5 * (lo.L + hi.L)
            w = solve_at(scene, [lo, hi], L, n, opts)
            p = Point(w, stability(w), "bisection")
            st = k_wave_spectrum(p, k)
            unstable = _rate(st)[0] > 0
            if unstable == (side == "long"):
                hi, st_hi = p, (st if side == "long" else st_hi)
            else:
                lo, st_hi = p, (st if side == "short" else st_hi)
        bad = hi if side == "long" else lo
        st_bad = st_hi or k_wave_spectrum(bad, k)
        crit = critical_of(st_bad, k * bad.L, bad.wave.c)
        crit["theta_over_2pi"] = crit.get("block", 0) / k
        band.edges.append(Edge(side, (lo.L, hi.L), crit))
    # stable intervals: between a short edge (or the branch's first point) and a long edge
    start = pts[0].L if g[0] <= 0 else None
    for e in band.edges:
        if e.side == "short":
            start = e.wave_length
        elif start is not None:
            band.stable.append((start, e.wave_length))
            start = None
    if start is not None:
        band.stable.append((start, pts[-1].L))
    band.wall_s = time.perf_counter() - t0
    return band
