r"""The one-wave branch continued in tube length, its stability and its end.

Three stages, each on the travelling-wave solver of :mod:`simulate.travelling.waves`:

1. **Natural-parameter continuation in** :math:`L` (up from the start, and
   first down to ``L_min`` when that is given) with step control: a secant
   predictor in :math:`(Y(z/L), c/L)` from the last two points, Newton as
   corrector, the step multiplied by 1.5 after an easy correction (at most
   three iterations) and halved after a failure (no convergence, or collapse
   onto the uniform state).  The grid has a fixed number of points per
   :math:`\lambda_{lin}` (``n`` even), so it is refined as :math:`L` grows;
   each point's kept modes are the solver's (``grid.mask(L)``).
2. **The branch end.**  When the step has collapsed or the amplitude has
   fallen below a tenth of its largest value, the branch is followed in the
   amplitude :math:`\alpha` of mode 1 of :math:`A` instead, with :math:`L` an
   unknown, for :math:`\alpha` decreasing geometrically; this passes folds in
   :math:`L`.  Near the Hopf point where the wave joins the uniform state,
   :math:`L(\alpha)=L_{end}+b\alpha^2+O(\alpha^4)`: a fit in :math:`\alpha^2`
   gives :math:`L_{end}`, to compare with the linear neutral point of mode 1
   (both ends: the long one where mode 1 of :math:`L` leaves the unstable
   band at small wavenumbers, the short one at large wavenumbers).
3. **Loss of stability.**  The first sign change of the leading growth rate
   (neutral modes removed) between two branch points is bisected at fixed
   ``n`` down to ``bisect_tol`` :math:`\lambda_{lin}`.

What goes unstable, and the JSON report, are :mod:`simulate.travelling.branch_report`;
the multi-wave states' stability along the branch :mod:`simulate.travelling.multiwave`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from simulate.travelling.jacobian import Discretisation, discretise
from simulate.travelling.waves import (
    NewtonFailed,
    Stability,
    Wave,
    discretise_like,
    newton,
    shift,
    stability,
    transfer,
)

__all__ = [
    "Options",
    "Point",
    "Branch",
    "continue_branch",
    "grid_size",
    "discretisation",
    "critical",
    "linear_neutral_length",
    "report",
    "solve_at",
]

# the report of a branch lives in branch_report (re-exported here)


@dataclass(frozen=True)
class Options:
    """Continuation settings; lengths in units of λ_lin."""

    points_per_lambda: int = 64
    step: float = 0.1
    step_min: float = 2e-3
    step_max: float = 0.25
    bisect_tol: float = 1e-4
    alpha_ratio: float = 0.7
    alpha_stop: float = 0.02  # of the amplitude where the end stage starts
    tol: float = 1e-11


@dataclass(frozen=True)
class Point:
    """One solution on the branch with its leading moving-frame eigenvalues."""

    wave: Wave
    stab: Stability
    stage: str  # "length", "amplitude" or "bisection"

    @property
    def L(self) -> float:
        return self.wave.L

    @property
    def growth(self) -> float:
        """Leading growth rate of long-wave perturbations [1/s]."""
        return float(self.stab.leading_long.real)

    @property
    def growth_all(self) -> float:
        """Leading growth rate over every kept mode [1/s]."""
        return float(self.stab.leading.real)

    @property
    def alpha(self) -> float:
        """The amplitude of mode 1 of ``A`` (|Â_1| as a cosine amplitude)."""
        a = self.wave.coeffs[0, 1:3] * math.sqrt(2 / self.wave.disc.n)
        return float(np.hypot(*a))

    def as_dict(self, lam: float) -> dict:
        w = self.wave
        return {
            "length_over_lambda_lin": w.L / lam,
            "n": w.disc.n,
            "stage": self.stage,
            "speed_m_per_s": w.c,
            "period_s": w.period_s,
            "amplitude": w.amplitude,
            "net_flow_m3_per_s": w.net_flow_m3_per_s,
            "leading_growth_rate_per_s": self.growth,
            "leading_growth_rate_all_modes_per_s": self.growth_all,
            "leading_eigenvalues_per_s": [
                [float(s.real), float(s.imag)]
                for s in self.stab.eigenvalues[self.stab.long_wave][:4]
            ],
        }


@dataclass
class Branch:
    """The branch as computed, its end and where it loses stability."""

    points: list[Point]
    lam: float
    end_L: float | None = None
    end_error: float | None = None
    folds: list[float] = field(default_factory=list)
    loss: Point | None = None
    loss_bracket: tuple[float, float] | None = None
    loss_all: Point | None = None
    loss_all_bracket: tuple[float, float] | None = None
    wall_s: dict = field(default_factory=dict)
    note: str = ""
    low_end_L: float | None = None
    low_end_error: float | None = None
    bands: list = field(
        default_factory=list
    )  # multi-wave stability (simulate.travelling.multiwave)


def grid_size(L: float, lam: float, points_per_lambda: int) -> int:
    """Even grid size with at least ``points_per_lambda`` points per λ_lin (and 32 in all)."""
    return max(32, 2 * math.ceil(points_per_lambda * L / lam / 2))


def discretisation(scene, L: float, n: int) -> Discretisation:
    """The dense operators of the scene's spectral solver with ``n`` points at ``L``."""
    from simulate.runs.runner import build_solver

    grid, solver = build_solver(scene, n, method="spectral")
    return discretise(solver.problem, L)


def _predict(points: list[Point], disc: Discretisation) -> tuple[np.ndarray, float]:
    """Secant predictor in ``L`` from the last two points, on ``disc``."""
    p1 = points[-1]
    a1, c1 = transfer(p1.wave.coeffs, p1.wave.disc, disc), p1.wave.c / p1.L
    if len(points) < 2 or points[-2].L == p1.L:
        return a1, c1 * disc.L
    p0 = points[-2]
    a0, c0 = transfer(p0.wave.coeffs, p0.wave.disc, disc), p0.wave.c / p0.L
    t = (disc.L - p1.L) / (p1.L - p0.L)
    return a1 + t * (a1 - a0), (c1 + t * (c1 - c0)) * disc.L


def solve_at(scene, points: list[Point], L: float, n: int, opts: Options = Options()) -> Wave:
    """The wave at length ``L`` on ``n`` points by Newton from the secant predictor
    of ``points`` (branch points near ``L``); fails onto the uniform state too."""
    disc = discretisation(scene, L, n)
    a, c = _predict(points, disc)
    w = newton(disc, a, c, tol=opts.tol, maxiter=8)
    if w.amplitude < 0.3 * points[-1].wave.amplitude:
        raise NewtonFailed("converged onto the uniform state", list(w.history))
    return w


def continue_branch(
    scene,
    start: Wave,
    L_max: float,
    opts: Options = Options(),
    *,
    L_min: float | None = None,
    progress: bool = False,
) -> Branch:
    """Follow the branch through ``start`` to ``L_max`` [m] or to its end (and
    first down to ``L_min`` or to its short end, when ``L_min`` is given), then
    bisect its first loss of stability (see the module docstring).  The
    points are in order of the branch, from its short side."""
    lam = scene.lambda_lin_m
    t0 = time.perf_counter()
    first = newton(start.disc, start.coeffs, start.c, tol=opts.tol)
    points = [Point(first, stability(first), "length")]
    bar = None
    span = L_max / lam - first.L / lam + (0 if L_min is None else max(first.L - L_min, 0) / lam)
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(span, 3), unit="λ_lin", desc="continuation", leave=False)
    branch = Branch(points, lam)
    if L_min is not None and L_min < first.L:
        down = [points[0]]
        if not _march(scene, down, L_min, opts, bar):
            t1 = time.perf_counter()
            low = _follow_to_end(scene, down, opts)
            branch.low_end_L, branch.low_end_error = low[1], low[2]
            branch.folds += low[3]
            branch.note += low[4]
            branch.wall_s["low_end"] = time.perf_counter() - t1
        points[:] = down[::-1]
    if not _march(scene, points, L_max, opts, bar):
        t1 = time.perf_counter()
        _, branch.end_L, branch.end_error, folds, note = _follow_to_end(scene, points, opts)
        branch.folds += folds
        branch.note += note
        branch.wall_s["end"] = time.perf_counter() - t1
    else:
        branch.note += f"the branch reaches L_max = {L_max / lam:.3g} lambda_lin"
    branch.wall_s["length"] = (
        time.perf_counter()
        - t0
        - branch.wall_s.get("end", 0.0)
        - (branch.wall_s.get("low_end", 0.0))
    )
    if bar is not None:
        bar.close()
    t2 = time.perf_counter()
    branch.loss, branch.loss_bracket = _bisect_loss(scene, branch, opts, "growth")
    branch.wall_s["bisection"] = time.perf_counter() - t2
    t3 = time.perf_counter()
    branch.loss_all, branch.loss_all_bracket = _bisect_loss(scene, branch, opts, "growth_all")
    branch.wall_s["bisection_all_modes"] = time.perf_counter() - t3
    branch.wall_s["total"] = time.perf_counter() - t0
    return branch


def _march(scene, points: list[Point], L_target: float, opts: Options, bar) -> bool:
    """Stage 1 from ``points[-1]`` towards ``L_target`` (up or down), appending;
    ``True`` if it got there, ``False`` if the step collapsed or the amplitude
    fell below a tenth of its largest value (the branch's end is near)."""
    lam = scene.lambda_lin_m
    sign = 1.0 if L_target > points[-1].L else -1.0
    step, L = opts.step * lam, points[-1].L
    top = max(p.wave.amplitude for p in points)
    while sign * (L_target - L) > 1e-12 * L_target:
        L_try = L + sign * min(step, sign * (L_target - L))
        try:
            w = solve_at(scene, points, L_try, grid_size(L_try, lam, opts.points_per_lambda), opts)
        except NewtonFailed:
            step /= 2
            if step < opts.step_min * lam:
                return False
            continue
        points.append(Point(w, stability(w), "length"))
        if bar is not None:
            bar.update(round(abs(L_try - L) / lam, 6))
        L = L_try
        top = max(top, w.amplitude)
        if len(w.history) <= 4:
            step = min(1.5 * step, opts.step_max * lam)
        if w.amplitude < 0.1 * top:
            return False
    return True


def _pinned(wave: Wave) -> np.ndarray:
    """The wave's coefficients moved so that mode 1 of ``A`` is a positive cosine."""
    theta = math.atan2(wave.coeffs[0, 2], wave.coeffs[0, 1])
    return shift(wave, -theta * wave.L / (2 * math.pi))


def _follow_to_end(scene, points: list[Point], opts: Options):
    """Stage 2: continuation in the mode-1 amplitude from ``points[-1]`` down to
    ``alpha_stop``, appending to ``points``; ``(points, L_end, error, folds, note)``."""
    last = points[-1]
    disc = last.wave.disc
    a, c = _pinned(last.wave), last.wave.c
    alpha0 = last.alpha
    alpha = alpha0 * opts.alpha_ratio
    hist: list[tuple[float, np.ndarray, float, float]] = [(alpha0, a, c / last.L, last.L)]
    note = ""
    while alpha > opts.alpha_stop * alpha0:
        if len(hist) >= 2:  # secant in alpha
            (al0, a0, c0, L0), (al1, a1, c1, L1) = hist[-2], hist[-1]
            t = (alpha - al1) / (al1 - al0)
            a, ct, L = a1 + t * (a1 - a0), c1 + t * (c1 - c0), L1 + t * (L1 - L0)
        else:
            a, ct, L = hist[-1][1], hist[-1][2], hist[-1][3]
        try:
            w = newton(discretise_like(disc, L), a, ct * L, amplitude=alpha, tol=opts.tol)
        except NewtonFailed as exc:
            note = f"the amplitude continuation stopped at alpha = {alpha:.3g}: {exc}; "
            break
        points.append(Point(w, stability(w), "amplitude"))
        hist.append((alpha, w.coeffs, w.c / w.L, w.L))
        alpha *= opts.alpha_ratio
    al = np.array([h[0] for h in hist])
    Ls = np.array([h[3] for h in hist])
    dL = np.diff(Ls)
    folds = [float(Ls[i + 1]) for i in range(len(dL) - 1) if dL[i] * dL[i + 1] < 0]
    end = error = None
    if len(hist) >= 4 and al[-1] < 0.2 * alpha0:
        x = al[-4:] ** 2
        quad = np.polyfit(x, Ls[-4:], 2)[-1]
        lin = np.polyfit(x[-3:], Ls[-3:], 1)[-1]
        end, error = float(quad), float(abs(quad - lin))
    return points, end, error, folds, note


def _bisect_loss(scene, branch: Branch, opts: Options, rate: str):
    """Stage 3: bisect the first ``rate <= 0 < rate`` along the branch (``rate``
    is ``"growth"``, long waves, or ``"growth_all"``); ``(point, bracket)``."""
    pts = branch.points
    lam = branch.lam
    g = [getattr(p, rate) for p in pts]
    idx = next(
        (i for i in range(len(pts) - 1) if g[i] <= 0 < g[i + 1] and pts[i + 1].L > pts[i].L),
        None,
    )
    if idx is None:
        return None, None
    lo, hi = pts[idx], pts[idx + 1]
    n = lo.wave.disc.n
    while hi.L - lo.L > opts.bisect_tol * lam:
        L = 0.5 * (lo.L + hi.L)
        w = solve_at(scene, [lo, hi] if hi.L != lo.L else [lo], L, n, opts)
        p = Point(w, stability(w), "bisection")
        if getattr(p, rate) > 0:
            hi = p
        else:
            lo = p
    return hi, (lo.L, hi.L)


from simulate.travelling.branch_report import critical, linear_neutral_length, report  # noqa: E402
