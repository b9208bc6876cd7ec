r"""What a run shows: wave size, period, fluxes, and the pattern class of Fig 3.

All observables are read from the last ``window`` linear periods of the
saved frames (default ten, as the paper does for the wave size).

* **Wave size** (the paper's definition): the inverse of the dominant spatial
  frequency of the power spectral density of :math:`a(z,t)`, averaged over the
  window.  Periodic tubes: the discrete Fourier modes, so the wave size is
  ``L/m``.  Other ends: a zero-padded (x8) periodogram of the mean-free profile.
  It reads a wave that fits in the tube well (a travelling wave of wavelength
  ``L/r``: within 1 % for r >= 1; a standing ``sin`` with r = 1, 1.5, 2: 15 %,
  10 %, 1 % high) but cannot see a wave longer than the tube: a half-sine
  ``sin(pi z/L)`` reads 0.90 ``L`` (not ``2L``), a half-cosine 1.6 ``L``
  (measured in ``tests/simulate/runs/test_analysis.py``).
* **Period**: the dominant temporal frequency of :math:`\epsilon`, summed over
  the tube (Hann window, the peak refined between bins).
* **Net and oscillating flow**: the time mean of :math:`Q(z,t)` averaged over
  :math:`z`, and :math:`\sqrt2` times its standard deviation in time averaged
  over :math:`z` (the amplitude of a cosine).

Pattern classes (periodic tubes), with the dominant mode ``m`` and, for mode
``j``, the directionality :math:`d_j=(P_j^+-P_j^-)/(P_j^++P_j^-)` of the power of
the complex Fourier amplitude :math:`\hat\epsilon_j(t)` at positive versus
negative temporal frequencies (:math:`|d|\to1` for a wave travelling one way,
:math:`d\to0` for a standing or counter-propagating pair):

* ``one-wave``: ``m = 1``;
* ``three-waves``: ``m = 3`` and :math:`|d_3|>0.6`;
* ``two-waves``: ``m = 2``, :math:`|d_2|>0.6` and the power of mode 1 below
  5 % of that of mode 2 (all waves alike, travelling together);
* ``two-asymmetric``: ``m = 2``, :math:`|d_2|>0.6`, mode-1 power at least 5 %
  (two unequal waves: wave size ``L/2`` but wavelength ``L``);
* ``two-antisymmetric``: ``m = 2`` and :math:`|d_2|\le0.6` (mirror-symmetric
  waves, no net flow);
* ``other``: everything else (including uniform states).

Outcomes (:func:`classify_outcome`, any state of a periodic tube), read from
the second half of the window, so that a state reached within the window counts
(a run shorter than ten periods has the whole run as its window): ``decayed``
when the largest deviation :math:`\max|\epsilon-\bar\epsilon|` there is
below :data:`DECAYED` (back to the uniform state, or never left it);
``stationary`` when the pattern does not move, the time standard deviation of
:math:`\epsilon` at every point below :data:`STATIONARY` of that deviation;
else its Fig 3 class (from the whole window).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "class_shares",
    "share_difference_interval",
    "mean_difference_interval",
    "spatial_spectrum",
    "wave_size",
    "wilson_interval",
    "dominant_period",
    "flow_stats",
    "classify_pattern",
    "classify_features",
    "classify_outcome",
    "outcome_features",
    "pattern_features",
    "PATTERNS",
    "PATTERN_WORDS",
    "OUTCOMES",
]

PATTERNS = ("one-wave", "two-waves", "three-waves", "two-antisymmetric", "two-asymmetric", "other")
#: Each class in words (the class tables of ``simulate ensemble`` and ``simulate sweep``).
PATTERN_WORDS: dict[str, str] = {
    "one-wave": "one travelling wave",
    "two-waves": "two equal waves travelling together (co-travelling)",
    "three-waves": "three waves travelling together",
    "two-antisymmetric": "two mirror-image waves, no net flow",
    "two-asymmetric": "two unequal waves travelling together",
    "other": "anything else (uniform, stationary, mixed)",
}


def spatial_spectrum(a: np.ndarray, L: float, periodic: bool) -> tuple[np.ndarray, np.ndarray]:
    """The time-averaged power spectrum that :func:`wave_size` reads.

    Returns ``(frequency, power)``: spatial frequencies [1/m] (``m/L`` for a
    periodic tube, the zero-padded periodogram's bins otherwise) and the power
    of the mean-free frames ``a`` ``(n_t, N)`` averaged over time.  The wave
    size is one over the frequency of the largest power beyond the first bin.
    """
    x = a - a.mean(axis=-1, keepdims=True)
    N = x.shape[-1]
    if periodic:
        power = (np.abs(np.fft.rfft(x, axis=-1)) ** 2).mean(axis=0)
        return np.arange(len(power)) / L, power
    pad = 8 * N
    power = (np.abs(np.fft.rfft(x, n=pad, axis=-1)) ** 2).mean(axis=0)
    return np.fft.rfftfreq(pad, d=L / (N - 1)), power


def wave_size(a: np.ndarray, L: float, periodic: bool) -> float:
    """Wave size [m] of radius frames ``a`` of shape ``(n_t, N)``."""
    freq, power = spatial_spectrum(a, L, periodic)
    j = int(np.argmax(power[1:])) + 1
    # L/m exactly for a periodic tube (1/(m/L) can differ in the last bit).
    return L / j if periodic else 1.0 / freq[j]


def dominant_period(eps: np.ndarray, dt: float) -> float | None:
    """Dominant temporal period [s] of frames ``eps`` ``(n_t, N)`` saved every ``dt``.

    Hann window in time, zero padding x16, the power summed over the tube, and
    the peak refined by a parabola through the log power of its three bins: an
    unrefined periodogram of ten periods saved at T/10 moves in bins of ~1.2 %,
    too coarse for a 0.1 % period (``figures/work_precision.py`` measures it).
    """
    x = eps - eps.mean(axis=0, keepdims=True)
    if x.shape[0] < 4 or not np.any(x):
        return None
    x = x * np.hanning(x.shape[0])[:, None]
    pad = 16 * x.shape[0]
    psd = (np.abs(np.fft.rfft(x, n=pad, axis=0)) ** 2).sum(axis=1)
    j = int(np.argmax(psd[1:-1])) + 1
    lo, mid, hi = np.log(psd[j - 1 : j + 2] + 1e-300)
    denom = lo - 2 * mid + hi
    shift = 0.5 * (lo - hi) / denom if denom < 0 else 0.0
    return float(pad * dt / (j + shift))


def flow_stats(Q: np.ndarray) -> tuple[float, float]:
    """``(net, oscillating)`` flux [m^3/s] of frames ``Q`` ``(n_t, N)``."""
    return float(Q.mean()), float(np.sqrt(2) * Q.std(axis=0).mean())


def _directionality(eps: np.ndarray, j: int) -> float:
    amp = np.fft.fft(eps, axis=-1)[:, j]
    spec = np.abs(np.fft.fft(amp - amp.mean())) ** 2
    n = len(spec)
    pos, neg = spec[1 : (n + 1) // 2].sum(), spec[n // 2 + 1 :].sum()
    total = pos + neg
    return float((pos - neg) / total) if total > 0 else 0.0


#: Thresholds of the Fig 3 classes (module docstring): the directionality above
#: which modes travel one way, and the mode-1 power (relative to mode 2) above
#: which two waves are unequal.  Choices of ours, not the paper's (its Fig S2
#: is not in our copy); ``figures/fig3_patterns.py`` measures what they change.
DIRECTIONALITY = 0.6
ASYMMETRY = 0.05


def pattern_features(eps: np.ndarray) -> dict:
    """What the Fig 3 class is read from, for frames ``eps`` ``(n_t, N)``.

    ``mode`` (dominant, 0 for a uniform state), ``directionality`` of that mode,
    and ``mode1_over_mode2`` (the power of mode 1 over that of mode 2).
    """
    x = eps - eps.mean(axis=-1, keepdims=True)
    psd = (np.abs(np.fft.rfft(x, axis=-1)) ** 2).mean(axis=0)
    if psd[1:].max() <= 1e-20:
        return {"mode": 0, "directionality": 0.0, "mode1_over_mode2": 0.0}
    m = int(np.argmax(psd[1:])) + 1
    return {
        "mode": m,
        "directionality": _directionality(x, m),
        "mode1_over_mode2": float(psd[1] / psd[2]) if len(psd) > 2 and psd[2] > 0 else np.inf,
    }


def classify_features(
    features: dict, *, directionality: float = DIRECTIONALITY, asymmetry: float = ASYMMETRY
) -> str:
    """The Fig 3 class from :func:`pattern_features` (thresholds adjustable)."""
    m, d = features["mode"], abs(features["directionality"])
    if m == 1:
        return "one-wave"
    if m == 3:
        return "three-waves" if d > directionality else "other"
    if m == 2:
        if d <= directionality:
            return "two-antisymmetric"
        return "two-waves" if features["mode1_over_mode2"] < asymmetry else "two-asymmetric"
    return "other"


#: The largest deviation from the uniform state, ``max |ε - mean ε|`` over the
#: second half of the window, below which a run has decayed: a tenth of the scenes' default noise
#: (0.01) and a fiftieth of the saturated Fig 3 patterns (``max |ε|`` ~ 0.06).  A run
#: near onset that is still growing or decaying slowly above it is classed by
#: its shape; its ``max_abs_eps`` says how far it got.
DECAYED = 1e-3
#: A pattern whose points move by less than this fraction of its deviation (the
#: time standard deviation of ε, the largest over the tube, over ``max |ε - mean ε|``)
#: is stationary; a wave travelling or standing has 1/√2 of it (0.71).
STATIONARY = 0.05

#: Every outcome :func:`classify_outcome` gives: the two still ones, then the Fig 3 classes.
OUTCOMES = ("decayed", "stationary", *PATTERNS)


def outcome_features(eps: np.ndarray) -> dict:
    """What :func:`classify_outcome` reads besides the Fig 3 features, from the
    second half of frames ``eps`` ``(n_t, N)``: ``deviation``, ``max |ε - mean ε|``
    there (the mean over the tube at each time), and ``motion``, the time
    standard deviation of ε at each point, the largest over the tube, over
    ``deviation`` (0 if none)."""
    late = eps[eps.shape[0] // 2 :]
    x = late - late.mean(axis=-1, keepdims=True)
    deviation = float(np.abs(x).max()) if x.size else 0.0
    motion = float(late.std(axis=0).max()) / deviation if deviation > 0 else 0.0
    return {"deviation": deviation, "motion": motion}


def classify_outcome(
    eps: np.ndarray, *, decayed: float = DECAYED, stationary: float = STATIONARY
) -> str:
    """The outcome of periodic-tube frames ``eps`` ``(n_t, N)``: ``"decayed"``,
    ``"stationary"`` or the Fig 3 class (module docstring; thresholds adjustable)."""
    f = outcome_features(eps)
    if f["deviation"] < decayed:
        return "decayed"
    if f["motion"] < stationary:
        return "stationary"
    return classify_pattern(eps)


def wilson_interval(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval (95 % by default) for ``k`` of ``n`` runs in a class.

    ``(0.0, 1.0)`` for ``n = 0``: no runs say nothing.
    """
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(centre - half, 0.0), min(centre + half, 1.0)


def share_difference_interval(
    k1: int, n1: int, k2: int, n2: int, z: float = 1.959963984540054
) -> tuple[float, float, float]:
    """The difference of two shares ``k1/n1 - k2/n2`` with Newcombe's hybrid score
    interval (95 % by default; Newcombe, *Stat. Med.* 17, 873 (1998), method 10).

    Each share's Wilson interval (:func:`wilson_interval`) is combined with the
    other's, so the interval stays within ``[-1, 1]`` and behaves at shares of 0
    or 1, where the Wald interval collapses.  Returns ``(difference, low, high)``;
    an empty sample says nothing (its share counts as 0 with the interval [0, 1]).
    Two samples of one population give an interval covering 0 in about 95 % of
    draws: two ensembles agree in a class when it does.
    """
    p1 = k1 / n1 if n1 else 0.0
    p2 = k2 / n2 if n2 else 0.0
    l1, u1 = wilson_interval(k1, n1, z)
    l2, u2 = wilson_interval(k2, n2, z)
    d = p1 - p2
    # the Wilson bounds equal the share at 0 or n only up to round-off
    low = d - math.hypot(max(p1 - l1, 0.0), max(u2 - p2, 0.0))
    high = d + math.hypot(max(u1 - p1, 0.0), max(p2 - l2, 0.0))
    return d, max(low, -1.0), min(high, 1.0)


def mean_difference_interval(x, y, level: float = 0.95) -> tuple[float, float, float]:
    """The difference of the means of two samples ``mean(x) - mean(y)`` with Welch's
    interval (unequal variances, the Welch-Satterthwaite degrees of freedom).

    Returns ``(difference, low, high)``; ``(difference, nan, nan)`` when a sample
    has fewer than two values or both have no spread.
    """
    from scipy.stats import t as student

    x = np.asarray(x, float)
    y = np.asarray(y, float)
    d = float(x.mean() - y.mean()) if x.size and y.size else math.nan
    if x.size < 2 or y.size < 2:
        return d, math.nan, math.nan
    vx, vy = x.var(ddof=1) / x.size, y.var(ddof=1) / y.size
    se2 = vx + vy
    if se2 == 0:
        return d, math.nan, math.nan
    df = se2**2 / (vx**2 / (x.size - 1) + vy**2 / (y.size - 1))
    half = float(student.ppf(0.5 + level / 2, df)) * math.sqrt(se2)
    return d, d - half, d + half


def class_shares(classes) -> dict[str, tuple[int, float, float, float]]:
    """``{class: (count, share, low, high)}`` over :data:`PATTERNS`: how many of the
    runs that have a class (``None`` entries are skipped) are in each, with the
    Wilson 95 % interval of the share; ``(0, 0, 0, 1)`` each when none has one."""
    known = [c for c in classes if c is not None]
    n = len(known)
    out = {}
    for name in PATTERNS:
        k = known.count(name)
        share = k / n if n else 0.0
        low, high = wilson_interval(k, n)
        # the bounds of a count of 0 or n are the share itself only up to round-off
        out[name] = (k, share, min(low, share), max(high, share))
    return out


def classify_pattern(eps: np.ndarray) -> str:
    """The Fig 3 class of periodic-tube frames ``eps`` ``(n_t, N)``.

    The rule is in the module docstring.
    """
    return classify_features(pattern_features(eps))
