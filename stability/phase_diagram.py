r"""Fig 1B: the phase diagram in the plane of the paper's :math:`\alpha` and :math:`\beta`.

The paper's two dimensionless groups are

.. math::

    \alpha = \frac{\sqrt{\sigma_0/\epsilon_\sigma - E}}
                  {\sqrt{16\mu D/a^{*2}} + \sqrt{2 d_c\eta/a^*}}, \qquad
    \beta = \sqrt{\frac{2\sigma_0 a^*}{\epsilon_c\eta d_c}},

with the printed boundaries :math:`\alpha = 1` (onset of instability) and
:math:`\beta = 1+\alpha^2` (onset of oscillations).  Here :math:`\alpha` is
moved by :math:`\epsilon_\sigma` and :math:`\beta` by :math:`\epsilon_c`; all
other parameters keep their given values.  To the left of :math:`\alpha=0`
(:math:`\sigma_0/\epsilon_\sigma < E`) the square root is imaginary; the
diagram continues there with the *signed* value
:math:`\operatorname{sgn}(A)\sqrt{|A|}/(\ldots)`, :math:`A=\sigma_0/\epsilon_\sigma-E`.

Each grid point is classified from the exact dispersion relation
(:func:`stability.spectrum.model_functions`) by the fastest-growing mode among
the wavelengths :math:`\lambda \ge 10\,a^*`, where lubrication theory holds:
*uniform* if its :math:`\operatorname{Re}s\le 0`, *oscillatory* if it is a
complex pair, *stationary* otherwise.  Separately, a point is flagged (hatched
in the figure) when the exact model has a real positive eigenvalue at some
:math:`\lambda < 10\,a^*` or in the limit :math:`k\to\infty`, where
:math:`s\to(\sigma_0/\epsilon_\sigma-E)/\eta`: the stationary short-wave band,
present wherever :math:`\alpha>0`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .model import SYMBOLS, Model
from .parameters import Parameters

__all__ = [
    "REGIONS",
    "PhaseDiagram",
    "alpha_beta",
    "classify",
    "compute",
    "draw",
    "plot",
    "phase_diagram",
]

#: Region codes of :attr:`PhaseDiagram.region`.
REGIONS: tuple[str, ...] = ("uniform", "stationary pattern", "oscillatory pattern")
#: Shortest wavelength, in units of a*, that counts for the classification.
LUBRICATION_MIN_WAVELENGTH = 10.0
_PAPER = Parameters()
_LOCAL = Model()


@dataclass(frozen=True)
class PhaseDiagram:
    """The classified grid.

    Attributes
    ----------
    alpha, beta
        1-D axes (signed α, β).
    region
        ``(len(beta), len(alpha))`` integer codes into :data:`REGIONS`.
    short_wave_band
        ``(len(beta), len(alpha))`` booleans: a real positive eigenvalue at
        some λ < 10 a* (or as k → ∞).
    params
        The base parameters; ``eps_sigma`` and ``eps_c`` are varied.
    coupling
        The model's coupling.
    paper_point
        (α, β) at ``params``.
    seconds
        Wall time of the computation.
    """

    alpha: np.ndarray
    beta: np.ndarray
    region: np.ndarray
    short_wave_band: np.ndarray
    params: Parameters
    coupling: str
    paper_point: tuple[float, float]
    seconds: float

    def counts(self) -> dict[str, int]:
        """Number of grid points in each region."""
        return {name: int(np.sum(self.region == i)) for i, name in enumerate(REGIONS)}

    def plot(self, path: str | Path | None = None):
        """Draw the diagram: a matplotlib Figure, or with ``path`` the files written.

        With ``path`` (``.png`` or ``.pdf``) it is :func:`plot` (both formats,
        the figure closed); without, :func:`draw` (for a notebook).
        """
        return draw(self) if path is None else plot(self, path)


def _denominator(p: Parameters) -> float:
    return math.sqrt(16 * p.mu * p.D / p.a**2) + math.sqrt(2 * p.d_c * p.eta / p.a)


def alpha_beta(p: Parameters) -> tuple[float, float]:
    """Signed α and β of the paper at ``p``."""
    A = p.sigma0 / p.eps_sigma - p.E
    return math.copysign(math.sqrt(abs(A)), A) / _denominator(p), math.sqrt(
        2 * p.sigma0 * p.a / (p.eps_c * p.eta * p.d_c)
    )


def _eps_sigma(p: Parameters, alpha: np.ndarray) -> np.ndarray:
    A = np.sign(alpha) * (alpha * _denominator(p)) ** 2
    return p.sigma0 / (p.E + A)


def _eps_c(p: Parameters, beta: np.ndarray) -> np.ndarray:
    return 2 * p.sigma0 * p.a / (p.eta * p.d_c * beta**2)


def classify(
    values: Mapping[str, float | np.ndarray],
    model: Model = _LOCAL,
    *,
    n_k: int = 240,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Classify parameter sets (arrays that broadcast together) by the exact spectrum.

    Parameters
    ----------
    values
        Every name of :data:`~stability.parameters.PARAMETER_NAMES`, as floats
        or arrays of one common broadcast shape.
    model
        The model whose dispersion relation is used.
    n_k
        Wavenumbers on each of the two log grids, :math:`k a^*\in[10^{-4}, 2\pi/10]`
        (the classification) and :math:`[2\pi/10, 10^4]` (the short-wave band).

    Returns
    -------
    region, short_wave_band
        Integer codes into :data:`REGIONS` and booleans, of the broadcast shape.
    """
    from .spectrum import model_functions

    arrays = [np.asarray(values[name], dtype=float) for name in SYMBOLS]
    shape = np.broadcast_shapes(*(v.shape for v in arrays))
    args = [v[..., None] for v in arrays]  # a trailing k axis
    a = args[list(SYMBOLS).index("a")]
    f = model_functions(model)
    ka_cut = 2 * math.pi / LUBRICATION_MIN_WAVELENGTH

    def spectrum(ka: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xx = (ka / a) ** 2
        tr = np.broadcast_to(f.trace(xx, *args), (*shape, ka.size))
        det = np.broadcast_to(f.det(xx, *args), (*shape, ka.size))
        disc = tr**2 / 4 - det
        re_top = tr / 2 + np.sqrt(np.abs(disc)) * (disc > 0)
        return re_top, disc < 0

    re_top, cplx = spectrum(np.geomspace(1e-4, ka_cut, n_k))
    i = np.argmax(re_top, axis=-1)[..., None]
    best = np.take_along_axis(re_top, i, -1)[..., 0]
    best_cplx = np.take_along_axis(cplx, i, -1)[..., 0]
    region = np.where(best <= 0, 0, np.where(best_cplx, 2, 1))

    re_short, cplx_short = spectrum(np.geomspace(ka_cut, 1e4, n_k))
    limit = np.broadcast_to(f.limit(0.0, *args), (*shape, 1))[..., 0]
    band = np.any((re_short > 0) & ~cplx_short, axis=-1) | (limit > 0)
    return region, band


def compute(
    params: Parameters = _PAPER,
    model: Model = _LOCAL,
    *,
    n_alpha: int = 150,
    n_beta: int = 150,
    alpha_range: tuple[float, float] = (-1.0, 3.0),
    beta_range: tuple[float, float] = (0.1, 15.0),
    n_k: int = 240,
) -> PhaseDiagram:
    r"""Classify an ``n_beta`` x ``n_alpha`` grid of (α, β) by the exact spectrum.

    Parameters
    ----------
    params
        Base parameters; ``eps_sigma`` and ``eps_c`` are replaced on the grid.
    model
        The model whose dispersion relation is used.
    n_alpha, n_beta
        Grid size.
    alpha_range, beta_range
        Axes limits.  α must stay above :math:`-\sqrt{E}/(\ldots)`
        (:math:`\epsilon_\sigma\to\infty`), β above 0.
    n_k
        See :func:`classify`.
    """
    start = time.perf_counter()
    alpha_min = -math.sqrt(params.E) / _denominator(params)
    if alpha_range[0] <= alpha_min:
        raise ValueError(f"alpha_range starts below {alpha_min:.3g} (eps_sigma -> infinity)")
    if beta_range[0] <= 0:
        raise ValueError("beta_range must be positive")
    alpha = np.linspace(*alpha_range, n_alpha)
    beta = np.linspace(*beta_range, n_beta)
    values: dict[str, float | np.ndarray] = params.as_dict()
    values["eps_sigma"] = _eps_sigma(params, alpha)[None, :]
    values["eps_c"] = _eps_c(params, beta)[:, None]
    region, band = classify(values, model, n_k=n_k)
    return PhaseDiagram(
        alpha=alpha,
        beta=beta,
        region=region,
        short_wave_band=band,
        params=params,
        coupling=model.coupling,
        paper_point=alpha_beta(params),
        seconds=time.perf_counter() - start,
    )


def draw(diagram: PhaseDiagram):
    """A matplotlib Figure of ``diagram`` (Fig 1B), not saved."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    colours = ["#e6e6e6", "#9ecae1", "#fdae6b"]
    fig, ax = plt.subplots(figsize=(8.0, 6.0), constrained_layout=True)
    al, be = diagram.alpha, diagram.beta
    ax.pcolormesh(
        al,
        be,
        diagram.region,
        cmap=ListedColormap(colours),
        vmin=-0.5,
        vmax=2.5,
        shading="nearest",
        rasterized=True,
    )
    plt.rcParams["hatch.color"] = "#555555"
    ax.contourf(
        al,
        be,
        diagram.short_wave_band.astype(float),
        levels=[0.5, 1.5],
        colors="none",
        hatches=["////"],
    )
    ax.contour(
        al,
        be,
        diagram.short_wave_band.astype(float),
        levels=[0.5],
        colors="#555555",
        linewidths=0.8,
    )

    a_line = np.linspace(max(al[0], 0.0), al[-1], 200)
    parabola = 1 + a_line**2
    inside = a_line >= 1
    ax.plot(a_line[inside], parabola[inside], "k-", lw=2, label=r"paper: $\beta = 1+\alpha^2$")
    ax.plot(a_line[~inside], parabola[~inside], "k:", lw=1.2)
    ax.axvline(1.0, color="k", ls="--", lw=2, label=r"paper: $\alpha = 1$")
    pa, pb = diagram.paper_point
    ax.plot(
        pa,
        pb,
        marker="*",
        ms=16,
        mfc="red",
        mec="k",
        ls="none",
        label=f"paper's parameters ($\\alpha$={pa:.2f}, $\\beta$={pb:.2f})",
    )
    ax.set_xlim(al[0], al[-1])
    ax.set_ylim(be[0], be[-1])
    ax.set_xlabel(
        r"$\alpha = \mathrm{sgn}(A)\sqrt{|A|}\,/\,(\sqrt{16\mu D/a^{*2}}"
        r" + \sqrt{2 d_c\eta/a^*})$,  $A = \sigma_0/\epsilon_\sigma - E$"
        "   (varied via $\\epsilon_\\sigma$)"
    )
    ax.set_ylabel(
        r"$\beta = \sqrt{2\sigma_0 a^*/(\epsilon_c\eta d_c)}$   (varied via $\epsilon_c$)"
    )

    p = diagram.params
    base = Parameters(eps_sigma=p.eps_sigma, eps_c=p.eps_c)
    origin = "the paper's values" if p == base else "as given"
    ax.set_title(
        f"Fig 1B from the exact dispersion relation ({diagram.coupling} coupling): "
        "fastest mode with $\\lambda \\geq 10a^*$\n"
        f"other parameters {origin}: $\\mu$={p.mu:g} Pa s, $a^*$={p.a:g} m, E={p.E:g} Pa,\n"
        f"$\\eta$={p.eta:g} Pa s, $\\sigma_0$={p.sigma0:g} Pa, D={p.D:g} m$^2$/s, "
        f"$d_c$={p.d_c:.3g} m/s",
        fontsize=8.5,
    )
    handles = [
        Patch(facecolor=c, edgecolor="k", label=n) for c, n in zip(colours, REGIONS, strict=True)
    ]
    handles.append(
        Patch(
            facecolor="white",
            edgecolor="#555555",
            hatch="////",
            label="also a stationary short-wave band,\n"
            r"$\lambda<10a^*$ ($s\to(\sigma_0/\epsilon_\sigma-E)/\eta$)",
        )
    )
    line_handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + line_handles, loc="upper left", fontsize=8, framealpha=0.92)
    return fig


def plot(diagram: PhaseDiagram, path: str | Path) -> list[Path]:
    """Draw ``diagram`` to ``path`` and to the other of PNG/PDF beside it.

    Returns the paths written.
    """
    import matplotlib

    matplotlib.use("Agg")
    from .figure_io import save_png_and_pdf

    return save_png_and_pdf(draw(diagram), Path(path))


def phase_diagram(
    path: str | Path,
    params: Parameters = _PAPER,
    model: Model = _LOCAL,
    *,
    quick: bool = False,
    n: int | None = None,
) -> tuple[PhaseDiagram, list[Path]]:
    """Compute Fig 1B and write it to ``path`` and a PDF (or PNG) beside it.

    Parameters
    ----------
    path
        Output file (``.png`` or ``.pdf``).
    params, model
        Base parameters (``eps_sigma`` and ``eps_c`` are varied) and model.
    quick
        A coarse 40 x 40 grid, for tests.
    n
        Grid points per axis (default 150, or 40 when ``quick``).
    """
    n = n if n is not None else (40 if quick else 150)
    diagram = compute(params, model, n_alpha=n, n_beta=n, n_k=80 if quick else 240)
    return diagram, plot(diagram, path)
