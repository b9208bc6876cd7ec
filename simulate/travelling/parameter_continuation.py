r"""The one-wave branch continued in a model parameter at a fixed tube length.

The parameter :math:`p` is one of the scene's ``[parameters]`` (``eps_sigma``,
which moves the paper's :math:`\alpha`, is the one of issue 14 §2); the tube
length :math:`L` [m] and the grid size ``n`` stay fixed, and at each value the
scene is rebuilt with it, so that the kept modes, λ_lin and the cut-off are those
``simulate run --set parameters.NAME=VALUE`` would use.  Two stages, each on the
travelling-wave solver of :mod:`simulate.travelling.waves`:

1. **Natural-parameter continuation** from the start towards the target: a
   secant predictor in :math:`(Y, c)` against :math:`p` from the last two
   points, Newton as corrector, the step multiplied by 1.5 after an easy
   correction (at most three iterations) and halved after a failure (no
   convergence, or collapse onto the uniform state), down to ``step_min`` of
   the range.
2. **The branch end.**  When the step has collapsed or the amplitude has
   fallen below a tenth of its largest value, the branch is parametrised by the
   amplitude :math:`a_1` of mode 1 of :math:`A` instead: for :math:`a_1`
   decreasing geometrically, :math:`p` is the root of
   :math:`L(a_1;p)-L`, where :math:`L(a_1;p)` is the length of the wave of
   amplitude :math:`a_1` at :math:`p` (Newton with the amplitude fixed and the
   length unknown), found by the secant method; the wave is then polished at
   the length :math:`L` exactly.  Parametrised by the amplitude, the branch
   passes a fold in :math:`p`.  Near the Hopf point where it joins the uniform
   state, :math:`p(a_1)=p_{end}+b\,a_1^2+O(a_1^4)`: a fit in :math:`a_1^2` gives
   :math:`p_{end}`, to compare with the value where mode 1 of the uniform state
   turns neutral at :math:`L`
   (:func:`simulate.travelling.branch_report.linear_neutral_value`).

Character of the end: with :math:`s_1(p)` the growth rate of mode 1 of the
uniform state, the branch near its end lies where mode 1 grows
(**supercritical**) if :math:`b\,s_1'(p_{end})>0`, and where it decays
(**subcritical**: it must turn back at a fold, and waves coexist with a stable
mode 1) if :math:`b\,s_1'(p_{end})<0`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from simulate.travelling.continuation import Point, _pinned, discretisation
from simulate.travelling.waves import NewtonFailed, Wave, newton, stability, transfer

__all__ = [
    "ParameterOptions",
    "ParameterBranch",
    "continue_in_parameter",
    "scene_at",
]


@dataclass(frozen=True)
class ParameterOptions:
    """Settings of the continuation in a parameter; steps as fractions of the range."""

    step: float = 0.02
    step_min: float = 2e-4
    step_max: float = 0.1
    amplitude_ratio: float = 0.7
    amplitude_stop: float = 0.02  # of the mode-1 amplitude where the end stage starts
    tol: float = 1e-11
    # |L(a_1; p) - L| / L of the end stage's root: above the floor Newton's tolerance puts on L
    length_tol: float = 1e-9


@dataclass
class ParameterBranch:
    """The branch in parameter ``name`` at length ``L`` [m]: its points (in order of
    the branch, from the start) with their parameter values, and its end."""

    name: str
    L: float
    n: int
    points: list[Point]
    values: list[float]
    end_value: float | None = None
    end_error: float | None = None
    end_curvature: float | None = None  # b of p = p_end + b a_1^2
    folds: list[float] = field(default_factory=list)
    reached: bool = False
    note: str = ""
    wall_s: dict = field(default_factory=dict)


def scene_at(scene, name: str, value: float):
    """``scene`` with parameter ``name`` (``"eps_sigma"``) set to ``value``, rebuilt as
    ``simulate run --set parameters.NAME=VALUE`` would (its length in metres kept)."""
    from simulate.scenes.reading import scene_from_dict

    return scene_from_dict(
        scene.to_dict(), scene.source, overrides=[f"parameters.{name}={float(value)!r}"]
    )


def continue_in_parameter(
    scene,
    start: Wave,
    name: str,
    target: float,
    opts: ParameterOptions = ParameterOptions(),
    *,
    progress: bool = False,
) -> ParameterBranch:
    """Follow the one-wave branch through ``start`` (a guess of the wave at the
    scene's value of ``name``, on its discretisation) towards ``target``, or to
    its end (see the module docstring).

    Raises
    ------
    NewtonFailed
        If the start does not converge.
    """
    t0 = time.perf_counter()
    p0 = float(getattr(scene.parameters, name))
    first = newton(start.disc, start.coeffs, start.c, tol=opts.tol)
    branch = ParameterBranch(
        name, first.L, first.disc.n, [Point(first, stability(first), "parameter")], [p0]
    )
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=1.0, unit="range", desc=f"continuation in {name}", leave=False)
    try:
        branch.reached = _march(scene, branch, target, opts, bar)
    finally:
        if bar is not None:
            bar.close()
    branch.wall_s["parameter"] = time.perf_counter() - t0
    if branch.reached:
        branch.note += f"the branch reaches {name} = {target:g}"
    else:
        t1 = time.perf_counter()
        _follow_to_end(scene, branch, opts)
        branch.wall_s["end"] = time.perf_counter() - t1
    values = np.array(branch.values)
    dv = np.diff(values)
    branch.folds = [float(values[i + 1]) for i in range(len(dv) - 1) if dv[i] * dv[i + 1] < 0]
    branch.wall_s["total"] = time.perf_counter() - t0
    return branch


def _solve(scene, name, value, branch: ParameterBranch, opts: ParameterOptions) -> Wave:
    """The wave at ``value`` by Newton from the secant predictor of the last two points."""
    disc = discretisation(scene_at(scene, name, value), branch.L, branch.n)
    p1, v1 = branch.points[-1], branch.values[-1]
    a1, c1 = transfer(p1.wave.coeffs, p1.wave.disc, disc), p1.wave.c
    a, c = a1, c1
    if len(branch.points) >= 2 and branch.values[-2] != v1:
        p0, v0 = branch.points[-2], branch.values[-2]
        a0 = transfer(p0.wave.coeffs, p0.wave.disc, disc)
        t = (value - v1) / (v1 - v0)
        a, c = a1 + t * (a1 - a0), c1 + t * (c1 - p0.wave.c)
    w = newton(disc, a, c, tol=opts.tol, maxiter=8)
    if w.amplitude < 0.3 * p1.wave.amplitude:
        raise NewtonFailed("converged onto the uniform state", list(w.history))
    return w


def _march(scene, branch: ParameterBranch, target: float, opts, bar) -> bool:
    """Stage 1 towards ``target``, appending; ``True`` if it got there."""
    p_start = branch.values[0]
    span = abs(target - p_start)
    sign = 1.0 if target > p_start else -1.0
    step, p = opts.step * span, p_start
    top = branch.points[0].wave.amplitude
    while sign * (target - p) > 1e-12 * max(abs(target), span):
        p_try = p + sign * min(step, abs(target - p))
        try:
            w = _solve(scene, branch.name, p_try, branch, opts)
        except NewtonFailed:
            step /= 2
            if step < opts.step_min * span:
                return False
            continue
        branch.points.append(Point(w, stability(w), "parameter"))
        branch.values.append(p_try)
        if bar is not None:
            bar.update(abs(p_try - p) / span)
        p = p_try
        top = max(top, w.amplitude)
        if len(w.history) <= 4:
            step = min(1.5 * step, opts.step_max * span)
        if w.amplitude < 0.1 * top:
            return False
    return True


def _length_at(scene, name, value, L, n, guess, alpha, tol) -> Wave:
    """The wave of mode-1 amplitude ``alpha`` at parameter ``value``, its length free."""
    a, c = guess
    disc = discretisation(scene_at(scene, name, value), L, n)
    return newton(disc, a, c, amplitude=alpha, tol=tol)


def _follow_to_end(scene, branch: ParameterBranch, opts: ParameterOptions) -> None:
    """Stage 2: the amplitude from the last point down to ``amplitude_stop`` of it,
    the parameter the unknown; appends to ``branch`` and fits its end."""
    name, L, n = branch.name, branch.L, branch.n
    last = branch.points[-1]
    alpha0 = last.alpha
    hist = [(alpha0, _pinned(last.wave), last.wave.c, branch.values[-1])]
    span = abs(branch.values[-1] - branch.values[0]) or abs(branch.values[-1]) or 1.0
    alpha = alpha0 * opts.amplitude_ratio
    while alpha > opts.amplitude_stop * alpha0:
        if len(hist) >= 2:  # secant in the amplitude
            (al0, a0, c0, v0), (al1, a1, c1, v1) = hist[-2], hist[-1]
            t = (alpha - al1) / (al1 - al0)
            guess, value = (a1 + t * (a1 - a0), c1 + t * (c1 - c0)), v1 + t * (v1 - v0)
        else:
            guess, value = (hist[-1][1], hist[-1][2]), hist[-1][3]
        try:
            wave, value = _root(scene, name, L, n, guess, alpha, value, 1e-3 * span, opts)
        except NewtonFailed as exc:
            branch.note += f"the amplitude stage stopped at amplitude {alpha:.3g}: {exc}; "
            break
        # polished at the length L exactly (the root leaves |L(a_1; p) - L| ~ length_tol L)
        disc = discretisation(scene_at(scene, name, value), L, n)
        try:
            w = newton(disc, transfer(wave.coeffs, wave.disc, disc), wave.c, tol=opts.tol)
        except NewtonFailed as exc:
            branch.note += f"the polish at amplitude {alpha:.3g} failed: {exc}; "
            break
        branch.points.append(Point(w, stability(w), "amplitude"))
        branch.values.append(value)
        hist.append((alpha, wave.coeffs, wave.c, value))
        alpha *= opts.amplitude_ratio
    al = np.array([h[0] for h in hist])
    vs = np.array([h[3] for h in hist])
    if len(hist) >= 4 and al[-1] < 0.2 * alpha0:
        x = al[-4:] ** 2
        quad = np.polyfit(x, vs[-4:], 2)
        lin = np.polyfit(x[-3:], vs[-3:], 1)
        branch.end_value = float(quad[-1])
        branch.end_error = float(abs(quad[-1] - lin[-1]))
        branch.end_curvature = float(lin[0])
    else:
        branch.note += "too few amplitude levels to fit the branch end; "


def _root(scene, name, L, n, guess, alpha, value, delta, opts):
    """``(wave, p)``: the secant method on ``L(alpha; p) - L`` from ``value`` and
    ``value + delta``; each evaluation is Newton with the amplitude fixed."""
    xs, fs, waves = [], [], []
    x = value
    for _ in range(16):
        w = _length_at(scene, name, x, L, n, guess, alpha, opts.tol)
        f = (w.L - L) / L
        xs.append(x)
        fs.append(f)
        waves.append(w)
        if abs(f) < opts.length_tol:
            return w, x
        guess = (w.coeffs, w.c)  # the same kept modes at every length: same basis
        if len(xs) < 2:
            x = x + delta
        else:
            if fs[-1] == fs[-2]:
                break
            x = xs[-1] - fs[-1] * (xs[-1] - xs[-2]) / (fs[-1] - fs[-2])
    raise NewtonFailed(
        f"no parameter value gives the length L at this amplitude "
        f"(|L(a)/L - 1| = {abs(fs[-1]):.2e} after {len(fs)} tries)",
        [abs(f) for f in fs],
    )
