r"""The Python entry points: :func:`analyse`, :func:`dispersion`, :func:`compute_phase_diagram`.

Thin wrappers over :mod:`stability.spectrum` and :mod:`stability.phase_diagram`
that take the parameters as keywords, the way the command line takes
``--param NAME=VALUE``::

    >>> import stability
    >>> r = stability.analyse(mu=2e-3)
    >>> round(r.lambda_lin_m * 1e3, 2)       # mm
    6.62
    >>> stability.dispersion([884.0, 2000.0]).shape
    (2, 2)

Every function also takes ``scene=``, the path of a ``simulate`` scene file
(or its data as a mapping, as ``simulate`` records it in a run's ``meta``):
its ``[parameters]``, ``[model] coupling`` and ``[effects]`` are read with
:mod:`tomllib`, nothing else, so that this package never imports ``simulate``.
Keywords override the scene's parameters; ``coupling`` overrides its coupling.

Bad input raises :class:`ValueError` (:class:`~stability.parameters.ParameterError`
for parameters) whose one-line message names the parameter, argument or file.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from .laws import LawError
from .model import COUPLINGS, EFFECTS, Model, model_from_table
from .parameters import ParameterError, Parameters
from .spectrum import Spectrum

__all__ = ["Analysis", "analyse", "compute_phase_diagram", "dispersion", "resolve"]


@dataclass(frozen=True)
class Analysis(Spectrum):
    """What ``stability lambda-lin --json`` reports, as a frozen object.

    The attributes of :class:`~stability.spectrum.Spectrum` (lengths in m,
    rates in 1/s, ``None`` where a quantity does not exist and ``reason`` then
    says why), with one difference and three additions:

    * ``lambda_lin_m`` is ``None`` unless an oscillatory mode grows (the
      closed form is then in ``lambda_lin_closed_form_m``, wherever it is real);
    * ``lambda_lin_closed_form_m``: the closed form derived for the model;
    * ``effective_stiffness_Pa``: :math:`-\\eta\\lim_{k\\to\\infty}s(k)`, positive
      when the short waves are damped;
    * ``parameters``: the :class:`~stability.parameters.Parameters` analysed.

    :meth:`to_dict` is the JSON of ``stability lambda-lin --json``.
    """

    lambda_lin_closed_form_m: float | None
    effective_stiffness_Pa: float
    parameters: Parameters

    @classmethod
    def from_spectrum(cls, params: Parameters, spectrum: Spectrum) -> Analysis:
        """The analysis of ``params`` from their :class:`~stability.spectrum.Spectrum`."""
        values = {f.name: getattr(spectrum, f.name) for f in fields(Spectrum)}
        values["lambda_lin_closed_form_m"] = spectrum.lambda_lin_m
        if not spectrum.oscillatory:
            values["lambda_lin_m"] = None
        values["effective_stiffness_Pa"] = -params.eta * spectrum.growth_rate_limit_per_s
        values["parameters"] = params
        return cls(**values)

    def to_dict(self) -> dict:
        """Plain data: the keys of ``stability lambda-lin --json``, bands as tuples."""
        return asdict(self)


def _read_scene(scene: str | Path | Mapping) -> tuple[dict, Mapping, frozenset[str], str]:
    """``(parameters, [model] table, effects, where)`` of a scene file or scene data."""
    if isinstance(scene, Mapping):
        data, where = scene, "scene"
    elif isinstance(scene, str | Path):
        path = Path(scene)
        where = str(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except OSError as exc:
            raise ValueError(f"scene {where!r}: cannot read it ({exc.strerror or exc})") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"scene {where!r} is not TOML: {exc}") from None
    else:
        raise ValueError(f"scene must be a path or a mapping, got {type(scene).__name__}")

    def table(name: str) -> Mapping:
        value = data.get(name, {})
        if not isinstance(value, Mapping):
            raise ValueError(f"scene {where!r}: [{name}] must be a table")
        return value

    params = dict(table("parameters"))
    model = table("model")
    effects = table("effects")
    for name, on in effects.items():
        if name not in EFFECTS:
            raise ValueError(
                f"scene {where!r}: unknown effect {name!r}; known: {', '.join(EFFECTS)}"
            )
        if not isinstance(on, bool):
            raise ValueError(f"scene {where!r}: [effects] {name} must be true or false, got {on!r}")
    chosen = frozenset(e for e in EFFECTS if effects.get(e, True))
    return params, model, chosen, where


def resolve(
    coupling: str | None = None, scene: str | Path | Mapping | None = None, **params: float
) -> tuple[Parameters, Model]:
    """The validated parameters and model that the other functions analyse.

    Parameters
    ----------
    coupling
        ``"local"`` or ``"integrated"``; default: the scene's, else ``"local"``.
    scene
        A scene file (or scene data): its parameters, coupling and effects.
    **params
        Parameter values (SI), overriding the scene's; see
        :class:`~stability.parameters.Parameters` for the names.

    Raises
    ------
    ValueError
        For an unknown or non-physical parameter, an unknown coupling or a bad
        scene; the message names it.
    """
    base: dict = {}
    if scene is None:
        parameters = Parameters.from_mapping(params)
        return parameters, Model(coupling=coupling or "local")
    base, table, effects, where = _read_scene(scene)
    try:
        Parameters.from_mapping(base)
    except ParameterError as exc:
        raise ParameterError(f"scene {where!r}: [parameters] {exc}") from None
    parameters = Parameters.from_mapping(base | params)
    chosen = coupling if coupling is not None else table.get("coupling") or "local"
    if chosen not in COUPLINGS:
        known = ", ".join(COUPLINGS)
        raise ValueError(
            f"scene {where!r}: [model] coupling must be one of {known}, got {chosen!r}"
        )
    try:
        return parameters, model_from_table(table, chosen, effects, parameters.as_dict())
    except LawError as exc:
        raise ValueError(f"scene {where!r}: {exc}") from None


def analyse(
    *, coupling: str | None = None, scene: str | Path | Mapping | None = None, **params: float
) -> Analysis:
    """λ_lin, the fastest oscillatory mode, the criteria and the bands of one parameter set.

    Parameters
    ----------
    coupling
        ``"local"`` (default; reproduces the paper's closed forms) or
        ``"integrated"``; default: the scene's, else ``"local"``.
    scene
        A scene file (or scene data) to take parameters, coupling and effects from.
    **params
        Parameter values in SI units (``mu=2e-3``), overriding the scene's;
        the others take the paper's values.

    Returns
    -------
    Analysis
        A frozen result; ``Analysis.to_dict()`` is ``stability lambda-lin --json``.

    Raises
    ------
    ValueError
        For an unknown or non-physical parameter (named in the message), an
        unknown coupling, or a scene that cannot be read.

    Examples
    --------
    >>> r = analyse(sigma0=15)
    >>> r.unstable, r.lambda_lin_m
    (False, None)
    """
    from .spectrum import analyse as spectrum_of

    parameters, model = resolve(coupling, scene, **params)
    with np.errstate(over="raise"):
        try:
            spectrum = spectrum_of(parameters, model)
        except (FloatingPointError, OverflowError) as exc:
            raise ValueError(
                f"the parameters overflow floating point in the dispersion relation ({exc});"
                " use physically sized values"
            ) from None
    return Analysis.from_spectrum(parameters, spectrum)


def _wavenumbers(k: object) -> np.ndarray:
    try:
        kk = np.asarray(k, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"k must be an array of numbers (1/m), got {k!r}") from None
    if kk.ndim == 0:
        kk = kk[None]
    if kk.ndim != 1:
        raise ValueError(f"k must be one-dimensional, got shape {kk.shape}")
    bad = ~(np.isfinite(kk) & (kk > 0))
    if bad.any():
        raise ValueError(
            f"k must be finite and positive (1/m), got k[{np.argmax(bad)}] = {kk[np.argmax(bad)]!r}"
        )
    return kk


def dispersion(
    k: object,
    *,
    coupling: str | None = None,
    scene: str | Path | Mapping | None = None,
    **params: float,
) -> np.ndarray:
    r"""The two eigenvalues :math:`s_\pm(k)` of the linearised model, in 1/s.

    Parameters
    ----------
    k
        Wavenumbers in 1/m (a 1-D array or a number), finite and positive.
    coupling, scene, **params
        As for :func:`analyse`.

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(len(k), 2)``: column 0 is
        :math:`s_+=\operatorname{tr}/2+\sqrt{\operatorname{tr}^2/4-\det}`,
        column 1 is :math:`s_-`.  Where they are a complex pair,
        ``s[:, 0].imag`` is the angular frequency (positive).

    Raises
    ------
    ValueError
        For bad ``k`` or parameters; the message names them.
    """
    from .spectrum import eigenvalues

    kk = _wavenumbers(k)
    parameters, model = resolve(coupling, scene, **params)
    with np.errstate(over="raise"):
        try:
            return eigenvalues(parameters, kk, model).T.copy()
        except (FloatingPointError, OverflowError) as exc:
            raise ValueError(
                f"the parameters overflow floating point in the dispersion relation ({exc})"
            ) from None


def compute_phase_diagram(
    *,
    coupling: str | None = None,
    scene: str | Path | Mapping | None = None,
    n: int | None = None,
    quick: bool = False,
    alpha_range: tuple[float, float] = (-1.0, 3.0),
    beta_range: tuple[float, float] = (0.1, 15.0),
    **params: float,
):
    r"""Fig 1B's data: the (α, β) plane classified by the exact spectrum.

    ``eps_sigma`` and ``eps_c`` are varied to move α and β; the other
    parameters are those given (the paper's by default).  Draw the result with
    its :meth:`~stability.phase_diagram.PhaseDiagram.plot`.

    Parameters
    ----------
    coupling, scene, **params
        As for :func:`analyse`.
    n
        Grid points per axis, at least 2 (default 150, or 40 when ``quick``).
    quick
        A coarse grid, in wavenumbers too: ``stability phase-diagram --quick``.
    alpha_range, beta_range
        Axis limits.

    Returns
    -------
    stability.phase_diagram.PhaseDiagram
        The grid: ``alpha``, ``beta``, ``region`` (codes into
        :data:`stability.phase_diagram.REGIONS`), ``short_wave_band``, ``counts()``.

    Examples
    --------
    >>> d = compute_phase_diagram(quick=True)
    >>> fig = d.plot()                 # a matplotlib Figure
    >>> d.plot("fig1b.png")            # or files: fig1b.png and fig1b.pdf  # doctest: +SKIP
    """
    from .phase_diagram import compute

    n = (40 if quick else 150) if n is None else n
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise ValueError(f"n must be an integer >= 2, got {n!r}")
    parameters, model = resolve(coupling, scene, **params)
    n_k = 80 if quick else 240  # as stability.phase_diagram.phase_diagram
    return compute(
        parameters,
        model,
        n_alpha=int(n),
        n_beta=int(n),
        alpha_range=alpha_range,
        beta_range=beta_range,
        n_k=n_k,
    )
