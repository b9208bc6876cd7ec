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

Every function also takes ``scene=``: a scene file, the name of a shipped
scene (``"hill"``), or a scene's data as a mapping (as ``simulate`` records it
in a run's ``meta``).  Scenes are read by ``simulate``'s reader
(:func:`simulate.scenes.reading.load_scene`), so that both commands accept the
same scenes and refuse the same mistakes; it is imported only when a scene is
given.  The theory (:mod:`stability.model`, :mod:`stability.linear`,
:mod:`stability.spectrum`, :mod:`stability.closed_forms`,
:mod:`stability.phase_diagram`, ...) never imports ``simulate`` or JAX.
Keywords override the scene's parameters; ``coupling`` overrides its coupling.

Bad input raises :class:`ValueError` (:class:`~stability.parameters.ParameterError`
for parameters) whose one-line message names the parameter, argument or file.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from .laws import LawError
from .model import COUPLINGS, Model, model_from_table
from .parameters import Parameters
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


def _scene(scene: str | Path | Mapping):
    """The validated ``simulate`` scene of a file, shipped name or mapping."""
    # simulate's reader and rules, imported here only: the theory does not need them
    from simulate.scenes.reading import load_scene, scene_from_dict

    if isinstance(scene, Mapping):
        return scene_from_dict(scene, "scene")
    if isinstance(scene, str | Path):
        return load_scene(scene)
    raise ValueError(
        f"scene must be a path, a shipped scene's name or a mapping, got {type(scene).__name__}"
    )


def resolve(
    coupling: str | None = None, scene: str | Path | Mapping | None = None, **params: float
) -> tuple[Parameters, Model]:
    """The validated parameters and model that the other functions analyse.

    Parameters
    ----------
    coupling
        ``"local"`` or ``"integrated"``; default: the scene's, else ``"local"``.
    scene
        A scene file, a shipped scene's name, or scene data: its parameters,
        coupling, effects and laws.
    **params
        Parameter values (SI), overriding the scene's; see
        :class:`~stability.parameters.Parameters` for the names.

    Raises
    ------
    ValueError
        For an unknown or non-physical parameter, an unknown coupling or a bad
        scene (a :class:`~simulate.scenes.reading.SceneError` naming the file and
        the key); the message names it.
    """
    parameters = Parameters.from_mapping(params)  # the keywords' own errors first
    if scene is None:
        if coupling is not None and coupling not in COUPLINGS:
            raise ValueError(f"unknown coupling {coupling!r}; known: {', '.join(COUPLINGS)}")
        return parameters, Model(coupling=coupling or "local")
    # The scene as written obeys every rule of simulate's; the keywords and the
    # coupling then change the theory's input only (the scene need not be runnable
    # with them: a stable parameter set has no linear period to time a run in).
    loaded = _scene(scene)
    if not params and coupling in (None, loaded.coupling):
        return loaded.parameters, loaded.model
    parameters = loaded.parameters.replace(**params)
    laws = {"laws": dict(loaded.laws.given), "constants": dict(loaded.laws.constants)}
    chosen = coupling or loaded.coupling
    if chosen not in COUPLINGS:
        raise ValueError(f"unknown coupling {chosen!r}; known: {', '.join(COUPLINGS)}")
    try:
        model = model_from_table(laws, chosen, loaded.effects, parameters.as_dict())
    except LawError as exc:
        raise ValueError(f"{loaded.name}: {exc}") from None
    return parameters, model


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
