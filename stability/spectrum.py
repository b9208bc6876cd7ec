r"""Numbers from the exact dispersion relation, for one parameter set.

The eigenvalues :math:`s_\pm(k)` of :math:`M(k)` are evaluated from the
lambdified trace and determinant derived in :mod:`stability.linear`.  The
searches run over :math:`k a^*\in[10^{-4},10^{4}]` on a logarithmic grid and
are then refined: maxima by bounded Brent iteration inside the bracketing grid
cell, band edges by bisection on the predicate that defines them, so the
results do not depend on the grid beyond round-off.  The limit
:math:`k\to\infty` is taken by sympy (``det/tr`` for the branch that stays
finite while :math:`\operatorname{tr}M\to-\infty`).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass
from functools import cache
from pathlib import Path

import numpy as np
import sympy as sp

from .cache import _source_hash, cache_dir, cached_expressions
from .closed_forms import printed
from .derivations import cache_key, derived_expressions
from .linear import x
from .model import SYMBOLS, Model
from .parameters import Parameters

__all__ = ["Spectrum", "analyse", "analyse_stored", "eigenvalues", "model_functions"]

_GRID = np.logspace(-4, 4, 4001)  # k a*
#: The paper's model with the local coupling (frozen, so safe as a default).
DEFAULT_MODEL = Model()


@dataclass(frozen=True)
class _Functions:
    trace: object
    det: object
    limit: object
    lambda_lin: object | None
    omega: object | None
    alpha: object
    beta: object
    lambda_lin_paper: object
    lambda_lin_approx: object


@cache
def model_functions(model: Model) -> _Functions:
    """Lambdified trace, determinant, limits and closed forms for ``model``."""
    ex = cached_expressions(cache_key(model), lambda: derived_expressions(model))
    args = [x, *SYMBOLS.values()]
    lam = lambda e: None if e is None else sp.lambdify(args, e, "numpy")  # noqa: E731
    p = printed()
    return _Functions(
        trace=lam(ex["trace"]),
        det=lam(ex["det"]),
        limit=lam(ex["limit"]),
        lambda_lin=lam(ex["lambda_lin"]),
        omega=lam(ex["omega"]),
        alpha=lam(p.alpha),
        beta=lam(p.beta),
        lambda_lin_paper=lam(p.lambda_lin),
        lambda_lin_approx=lam(p.lambda_lin_approx),
    )


def _values(params: Parameters) -> list[float]:
    return [getattr(params, name) for name in SYMBOLS]


def eigenvalues(params: Parameters, kk, model: Model = DEFAULT_MODEL) -> np.ndarray:
    """The two eigenvalues :math:`s_\\pm(k)` (shape ``(2, *k.shape)``, complex)."""
    f = model_functions(model)
    xx = np.asarray(kk, dtype=float) ** 2
    v = _values(params)
    tr = np.asarray(f.trace(xx, *v), dtype=float)
    det = np.asarray(f.det(xx, *v), dtype=float)
    disc = np.sqrt((tr**2 / 4 - det).astype(complex))
    return np.stack([tr / 2 + disc, tr / 2 - disc])


@dataclass(frozen=True)
class Spectrum:
    """What the dispersion relation says about one parameter set.

    All lengths in m, rates in 1/s.  ``None`` where a quantity does not exist
    (for example no λ_lin for a stable tube); ``reason`` then says why.
    ``lambda_lin_m`` is the closed form derived for this model,
    ``lambda_lin_paper_m`` the paper's printed one, ``lambda_max_m`` the exact
    wavelength of the fastest-growing oscillatory mode.  ``stationary_bands_m``
    lists every wavelength interval with a positive real eigenvalue (0 as the
    lower end: the band reaches k -> oo), ``stationary_band_m`` is the first of
    them, and ``stationary_band_edge_k_per_m`` the lower k-edge of the band
    that reaches k -> oo (what ``simulate``'s cut-off removes), or None.
    """

    coupling: str
    alpha: float
    beta: float
    paper_unstable: bool
    paper_oscillatory: bool
    lambda_lin_m: float | None
    lambda_lin_paper_m: float | None
    lambda_lin_approx_m: float | None
    lambda_max_m: float | None
    growth_rate_per_s: float | None
    omega_rad_per_s: float | None
    period_s: float | None
    omega_closed_form_rad_per_s: float | None
    sup_growth_rate_per_s: float
    growth_rate_limit_per_s: float
    stationary_band_m: tuple[float, float] | None
    stationary_bands_m: tuple[tuple[float, float], ...]
    stationary_band_edge_k_per_m: float | None
    unstable: bool
    oscillatory: bool
    reason: str | None

    def as_dict(self) -> dict:
        return asdict(self)


def analyse_stored(params: Parameters, model: Model = DEFAULT_MODEL) -> Spectrum:
    """:func:`analyse`, its numbers kept in ``$ACTIVE_TUBE_CACHE/spectra``.

    Every process that builds a scene analyses its parameters: each ``simulate``
    command and each pool worker.  The first analysis of a process imports
    ``scipy.optimize`` and lambdifies the model (0.5 s of a 2.6 s ``simulate run``);
    a later process with the same parameters and model reads the numbers instead.
    The key holds the model (:func:`cache_key`), every parameter's value and
    :func:`_analysis_fingerprint` (the code and the libraries that computed it), so
    an entry never outlives what computed it.  A missing, corrupt or unwritable
    entry is computed afresh.  (Not :func:`analyse` itself: the phase diagram
    analyses thousands of parameter sets once each.)
    """
    values = sorted(params.as_dict().items())
    text = json.dumps([cache_key(model), values, _analysis_fingerprint()])
    path = cache_dir() / "spectra" / f"{hashlib.sha256(text.encode()).hexdigest()[:32]}.json"
    try:
        return _spectrum_from(json.loads(path.read_text()))
    except (OSError, ValueError, TypeError, KeyError):  # missing, corrupt or truncated
        pass
    spectrum = analyse(params, model)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(spectrum.as_dict()))  # floats as repr: read back exactly
        tmp.replace(path)
    except OSError:
        pass
    return spectrum


@cache
def _analysis_fingerprint() -> str:
    """What the analysis depends on beyond the model and the parameters: the
    derivation's sources (:func:`stability.cache._source_hash`), this module's own
    (its searches), and numpy's and scipy's versions."""
    import scipy  # the package only (its submodules load lazily): for the version

    here = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]
    return f"{_source_hash()}-{here}-numpy{np.__version__}-scipy{scipy.__version__}"


def _spectrum_from(data: dict) -> Spectrum:
    """A :class:`Spectrum` from its ``as_dict`` read back from JSON (lists to tuples)."""
    band = data["stationary_band_m"]
    data["stationary_band_m"] = None if band is None else tuple(band)
    data["stationary_bands_m"] = tuple(tuple(b) for b in data["stationary_bands_m"])
    return Spectrum(**data)


def _finite_or_none(value) -> float | None:
    try:
        v = complex(value)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(v.real) and abs(v.imag) <= 1e-12 * max(1.0, abs(v.real))):
        return None
    return v.real


def _bisect(pred, lo: float, hi: float, iters: int = 80) -> float:
    """The point in ``[lo, hi]`` (log scale) where ``pred`` changes value."""
    p_lo = pred(lo)
    for _ in range(iters):
        mid = math.sqrt(lo * hi)
        if pred(mid) == p_lo:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def analyse(params: Parameters, model: Model = DEFAULT_MODEL) -> Spectrum:
    """Analyse the dispersion relation of ``model`` at ``params``."""
    from scipy.optimize import minimize_scalar  # deferred: 0.3 s of import for the CLI

    f = model_functions(model)
    v = _values(params)
    a = params.a
    kk = _GRID / a

    def tr(kv):
        return np.asarray(f.trace(np.asarray(kv) ** 2, *v), dtype=float)

    def det(kv):
        return np.asarray(f.det(np.asarray(kv) ** 2, *v), dtype=float)

    def complex_pair(kv):
        return bool(tr(kv) ** 2 / 4 - det(kv) < 0)

    def real_positive(kv):
        T, Dt = float(tr(kv)), float(det(kv))
        return T**2 / 4 - Dt >= 0 and T / 2 + math.sqrt(T**2 / 4 - Dt) > 0

    T, Dt = tr(kk), det(kk)
    disc = T**2 / 4 - Dt
    cplx = disc < 0
    re_max = np.where(cplx, T / 2, T / 2 + np.sqrt(np.abs(disc)))
    limit = float(f.limit(0.0, *v))

    # Fastest oscillatory mode: maximise tr/2 over the complex-pair region.
    lambda_max = growth = omega = None
    if cplx.any():
        i = int(np.argmax(np.where(cplx, T, -np.inf)))
        lo, hi = kk[max(i - 1, 0)], kk[min(i + 1, len(kk) - 1)]
        # The +inf penalty outside the complex region makes Brent's parabolic
        # step inf - inf; scipy then falls back to golden section, so the NaN is benign.
        with np.errstate(invalid="ignore"):
            res = minimize_scalar(
                lambda lk: -float(tr(math.exp(lk))) if complex_pair(math.exp(lk)) else math.inf,
                bounds=(math.log(lo), math.log(hi)),
                method="bounded",
                options={"xatol": 1e-12},
            )
        kstar = math.exp(res.x) if complex_pair(math.exp(res.x)) else kk[i]
        growth = float(tr(kstar)) / 2
        omega = math.sqrt(float(det(kstar)) - float(tr(kstar)) ** 2 / 4)
        lambda_max = 2 * math.pi / kstar
    oscillatory = growth is not None and growth > 0

    # Stationary bands: every interval of k where a real eigenvalue is > 0,
    # edges refined by bisection.  ``band`` (the JSON's stationary_band_m) is
    # the first one in k, ``bands`` all of them, as wavelength intervals.
    rp = (~cplx) & (T / 2 + np.sqrt(np.abs(disc)) > 0)
    bands: list[tuple[float, float]] = []
    edge = None
    if rp.any():
        idx = np.flatnonzero(rp)
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        for run in runs:
            first, last = run[0], run[-1]
            k_lo = kk[0] if first == 0 else _bisect(real_positive, kk[first - 1], kk[first])
            if last == len(kk) - 1 and limit > 0:
                k_hi = math.inf
            else:
                k_hi = _bisect(real_positive, kk[last], kk[min(last + 1, len(kk) - 1)])
            bands.append((0.0 if k_hi == math.inf else 2 * math.pi / k_hi, 2 * math.pi / k_lo))
        if bands[-1][0] == 0.0:  # a short-wave band reaching k -> oo
            edge = 2 * math.pi / bands[-1][1]
    band = bands[0] if bands else None

    sup = max(float(np.max(re_max)), limit)
    unstable = sup > 0
    # Closed forms outside their domain (a negative square root) evaluate to NaN -> None.
    with np.errstate(invalid="ignore", divide="ignore"):
        lam_lin = _finite_or_none(f.lambda_lin(0.0, *v)) if f.lambda_lin else None
        if lam_lin is not None and lam_lin <= 0:
            lam_lin = None
        omega_cf = _finite_or_none(f.omega(0.0, *v)) if f.omega else None
        alpha = _finite_or_none(f.alpha(0.0, *v))
        beta = float(f.beta(0.0, *v))
        paper = _finite_or_none(f.lambda_lin_paper(0.0, *v))
        approx = _finite_or_none(f.lambda_lin_approx(0.0, *v))

    reason = None
    if not oscillatory:
        if not unstable:
            reason = "the uniform state is linearly stable: Re s(k) <= 0 for every k"
        else:
            reason = (
                "no oscillatory mode grows: the instability is stationary (real eigenvalues only)"
            )
    if lam_lin is None and reason is None:
        reason = "the closed form for lambda_lin does not exist at these parameters"
    return Spectrum(
        coupling=model.coupling,
        alpha=alpha if alpha is not None else 0.0,
        beta=beta,
        paper_unstable=alpha is not None and alpha > 1,
        paper_oscillatory=alpha is not None and beta > 1 + alpha**2,
        lambda_lin_m=lam_lin,
        lambda_lin_paper_m=paper,
        lambda_lin_approx_m=approx,
        lambda_max_m=lambda_max if oscillatory else None,
        growth_rate_per_s=growth if oscillatory else None,
        omega_rad_per_s=omega if oscillatory else None,
        period_s=2 * math.pi / omega if oscillatory else None,
        omega_closed_form_rad_per_s=omega_cf,
        sup_growth_rate_per_s=sup,
        growth_rate_limit_per_s=limit,
        stationary_band_m=band,
        stationary_bands_m=tuple(bands),
        stationary_band_edge_k_per_m=edge,
        unstable=unstable,
        oscillatory=oscillatory,
        reason=reason,
    )
