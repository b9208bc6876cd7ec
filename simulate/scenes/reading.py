r"""Scenes: one TOML file that says everything about one run, validated at load time.

Every key is optional and every section too, so an empty file is a valid
scene (a periodic tube of :math:`2\lambda_{lin}`, from noise).  Lengths may be
given in units of the linear wavelength :math:`\lambda_{lin}` and times in linear periods
:math:`2\pi/\omega`; both come from :func:`stability.spectrum.analyse`, computed
once per load.  The dataclasses hold SI values only.

The sections are ``[parameters]``, ``[model]`` (with the tables ``[model.laws]``
and ``[model.constants]``), ``[effects]``, ``[tube]`` or ``[network]``, ``[flow]``,
``[growth]``, ``[initial]``, ``[run]``, ``[tracer]`` and ``[numerics]``; every key
with its type, unit, default and meaning is in :data:`simulate.scenes.keys.KEYS`
(the page ``docs/scenes.md``, printed by ``simulate scenes --keys``).

Boundaries: ``"periodic"``; ``"closed"``, radius and concentration held at their
equilibrium values at both ends (the paper's Methods; fluid still passes the
ends); ``"sealed"``, zero flux of fluid and chemical at both ends; ``"flow"``,
the flux of [flow] imposed at :math:`z=0` and the radius at equilibrium at
:math:`z=L`.  Noise with ``noise_basis = "modes"`` is drawn on the first
``noise_modes`` modes of the tube, so one seed gives one physical field at
every grid size; ``"white"`` is the paper's independent noise per grid point.
A ``noise`` start perturbs the radius only (the paper's start); ``added_noise``
perturbs both fields of a ``mode`` or ``state`` start, so that a deterministic
start (a travelling mode) is given a random spectrum to grow from.

Errors are :class:`SceneError`, one line naming the file (or the override) and the key.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from simulate.scenes.keys import KEYS
from simulate.scenes.network import network_table
from stability.laws import PAPER_LAWS, Laws
from stability.model import EFFECTS, Model
from stability.network import Network
from stability.parameters import Parameters

__all__ = [
    "BOUNDARIES",
    "METHODS",
    "NOISE_BASES",
    "REGULARISATIONS",
    "SCENES_DIR",
    "SECTIONS",
    "STEPPERS",
    "Flow",
    "Growth",
    "Initial",
    "Numerics",
    "Run",
    "Scene",
    "SceneError",
    "Tracer",
    "Tube",
    "load_scene",
    "scene_from_dict",
    "shipped_scenes",
]

BOUNDARIES: tuple[str, ...] = ("periodic", "closed", "sealed", "flow")
METHODS: tuple[str, ...] = ("spectral", "fd")
STEPPERS: tuple[str, ...] = ("dopri5", "tsit5", "bs32", "kvaerno5")
REGULARISATIONS: tuple[str, ...] = ("cutoff", "resolve")
NOISE_BASES: tuple[str, ...] = ("modes", "white")

#: The keys each section accepts (their types, units, defaults: :data:`simulate.scenes.keys.KEYS`).
SECTIONS: dict[str, tuple[str, ...]] = {
    section: tuple(k.name for k in keys) for section, keys in KEYS.items()
}

# Keys that say the same thing another way: an override of one drops the others
# from the file, so ``--set tube.length_m=0.01`` works on a scene giving ``length``.
_ALTERNATIVES: dict[tuple[str, str], tuple[str, ...]] = {
    ("tube", "length"): ("length_m",),
    ("tube", "length_m"): ("length",),
    ("growth", "final_length"): ("final_length_m",),
    ("growth", "final_length_m"): ("final_length",),
    ("growth", "duration_periods"): ("rate_m_per_s",),
    ("growth", "rate_m_per_s"): ("duration_periods",),
    ("initial", "noise"): ("mode", "amplitude", "direction", "state", "added_noise"),
    ("initial", "mode"): ("noise", "state"),
    ("initial", "amplitude"): ("noise", "state"),
    ("initial", "state"): ("noise", "mode", "amplitude", "direction"),
    ("tracer", "position"): ("position_m",),
    ("tracer", "position_m"): ("position",),
    ("tracer", "width"): ("width_m",),
    ("tracer", "width_m"): ("width",),
    ("run", "periods"): ("t_end_s",),
    ("run", "t_end_s"): ("periods",),
    ("numerics", "rtol"): ("dt_s",),
    ("numerics", "dt_s"): ("rtol",),
}


class SceneError(ValueError):
    """A scene cannot be loaded; the one-line message names the file and the key."""


@dataclass(frozen=True)
class Tube:
    """The tube: its (initial) length in m and its boundary condition."""

    length_m: float
    boundary: str


@dataclass(frozen=True)
class Flow:
    """The flux imposed at z = 0: :math:`J_{net}+J_{osc}\\cos\\omega t` (m³/s, rad/s)."""

    J_net: float
    J_osc: float
    omega_rad_per_s: float


@dataclass(frozen=True)
class Growth:
    """Linear growth of the tube from its initial length to ``final_length_m``."""

    final_length_m: float
    rate_m_per_s: float


@dataclass(frozen=True)
class Initial:
    """The initial perturbation of the radius strain ε (the chemical starts uniform).

    ``kind`` is ``"noise"`` (``amplitude`` is the standard deviation, ``mode`` is
    0) or ``"mode"`` (one mode number ``mode`` of ``amplitude``).  ``noise_basis``
    and ``noise_modes`` only matter for noise.  ``direction`` (mode only,
    periodic tubes): 0 for a cosine of the radius (a standing wave, which the
    mirror symmetry keeps for a long time), +1 or -1 for the linear mode that
    travels towards +z or -z (radius and chemical from its eigenvector).
    ``"state"``: the last complete frame of a saved run (``state``, the path of
    its ``.npz``, relative to the working directory), radius and chemical,
    resampled to this scene's grid: a run continued (its clock starts again at 0).
    ``added_noise`` (mode and state only): the standard deviation of noise added
    on top to ε and to the concentration c (independent draws from ``seed``, ε
    first, in ``noise_basis`` on ``noise_modes`` modes), 0 for none.
    """

    kind: str
    amplitude: float
    mode: int
    seed: int
    noise_basis: str
    noise_modes: int
    direction: int = 0
    state: str | None = None
    added_noise: float = 0.0


@dataclass(frozen=True)
class Tracer:
    """A passive tracer carried by the flow (:mod:`stability.tracer`): its diffusivity
    [m^2/s], its start (a Gaussian bump of ``peak`` and standard deviation
    ``width_m`` in the distance along the tube or the network from ``position_m`` on
    a tube or from the node ``node`` of a network) and the concentration of the
    fluid that a flow end lets in."""

    D: float
    peak: float
    width_m: float
    inflow: float = 0.0
    position_m: float | None = None
    node: str | None = None


@dataclass(frozen=True)
class Run:
    """End time and save interval of a run (s)."""

    t_end_s: float
    save_every_s: float


@dataclass(frozen=True)
class Numerics:
    """Discretisation and time stepping; ``dt_s`` is None for error-controlled steps.

    On a network ``n`` is the number of cells of all edges, from ``cells_per_lambda``
    (cells per lambda_lin on an edge of radius ``a``; None for a tube) and
    ``cells``, the cells of each edge.
    """

    method: str
    n: int
    rtol: float
    atol: float
    dt_s: float | None
    stepper: str
    regularisation: str
    cutoff_fraction: float
    cells_per_lambda: float | None = None
    cells: tuple[int, ...] | None = None


@dataclass(frozen=True)
class Scene:
    """A validated scene, all SI, with the linear-theory numbers it was resolved with."""

    name: str
    source: str
    parameters: Parameters
    coupling: str
    effects: frozenset[str]
    tube: Tube | None
    flow: Flow | None
    growth: Growth | None
    initial: Initial
    run: Run
    numerics: Numerics
    lambda_lin_m: float | None
    period_s: float | None
    omega_rad_per_s: float | None
    band_edge_k_per_m: float | None
    laws: Laws = PAPER_LAWS
    network: Network | None = None
    tracer: Tracer | None = None
    #: What loading changed on its own, one line each (printed as notes by the commands).
    notes: tuple[str, ...] = field(default=(), compare=False)

    @property
    def is_network(self) -> bool:
        """Whether this scene is a network of tubes (``[network]``) rather than one tube."""
        return self.network is not None

    @property
    def length_m(self) -> float:
        """The tube's (initial) length, or a network's total length [m]."""
        return self.network.total_length_m if self.network is not None else self.tube.length_m

    @property
    def resolution_warning(self) -> str | None:
        """One line if ``[numerics] n`` gives fewer points per λ_lin than the
        convergence study needs (:data:`simulate.scenes.rules.MIN_POINTS_PER_LAMBDA`)."""
        from simulate.scenes.rules import MIN_POINTS_PER_LAMBDA

        if not self.lambda_lin_m:
            return None
        if self.network is not None:
            cells = self.numerics.cells_per_lambda
            if cells >= MIN_POINTS_PER_LAMBDA:
                return None
            return (
                f"{self.name}: [numerics] cells_per_lambda = {cells:g} is below the "
                f"{MIN_POINTS_PER_LAMBDA} the convergence study needs (errors of eps above "
                "~5 %)"
            )
        cells = self.numerics.n * self.lambda_lin_m / self.tube.length_m
        if cells >= MIN_POINTS_PER_LAMBDA:
            return None
        return (
            f"{self.name}: [numerics] n = {self.numerics.n} is {cells:.1f} points per "
            f"lambda_lin on this tube, below the {MIN_POINTS_PER_LAMBDA} the convergence "
            f"study needs (errors of eps above ~5 %); the default follows the tube"
        )

    @property
    def model(self) -> Model:
        """The :class:`stability.model.Model` of this scene."""
        return Model(coupling=self.coupling, effects=self.effects, laws=self.laws)

    def to_dict(self) -> dict:
        """The scene as plain TOML-like data in SI keys, every default filled in.

        :func:`scene_from_dict` turns it back into an equal scene (given the same
        ``source``); it is JSON-serialisable.
        """
        i, nu = self.initial, self.numerics
        if i.kind == "noise":
            initial: dict = {"noise": i.amplitude}
        elif i.kind == "state":
            initial = {"state": i.state}
        else:
            initial = {"mode": i.mode, "amplitude": i.amplitude, "direction": i.direction}
        initial |= {"seed": i.seed, "noise_basis": i.noise_basis, "noise_modes": i.noise_modes}
        if i.added_noise:  # absent when 0, so indices recorded before the key still match
            initial["added_noise"] = i.added_noise
        numerics: dict = {"method": nu.method}
        if self.network is None:
            numerics["n"] = nu.n
        else:
            numerics["cells_per_lambda"] = nu.cells_per_lambda
        numerics |= {"rtol": nu.rtol} if nu.dt_s is None else {"dt_s": nu.dt_s}
        numerics |= {
            "atol": nu.atol,
            "stepper": nu.stepper,
            "regularisation": nu.regularisation,
            "cutoff_fraction": nu.cutoff_fraction,
        }
        out: dict = {
            "parameters": self.parameters.as_dict(),
            "model": {"coupling": self.coupling} | _laws_tables(self.laws),
            "effects": {e: e in self.effects for e in EFFECTS},
        }
        if self.network is not None:
            out["network"] = network_table(self.network)
        else:
            out["tube"] = {"length_m": self.tube.length_m, "boundary": self.tube.boundary}
        if self.flow is not None:
            f = self.flow
            out["flow"] = {"J_net": f.J_net, "J_osc": f.J_osc, "omega": f.omega_rad_per_s}
        if self.growth is not None:
            g = self.growth
            out["growth"] = {"final_length_m": g.final_length_m, "rate_m_per_s": g.rate_m_per_s}
        if self.tracer is not None:
            tr = self.tracer
            out["tracer"] = {"D": tr.D, "peak": tr.peak, "width_m": tr.width_m, "inflow": tr.inflow}
            out["tracer"] |= (
                {"node": tr.node} if tr.node is not None else {"position_m": tr.position_m}
            )
        out["initial"] = initial
        out["run"] = {"t_end_s": self.run.t_end_s, "save_every_s": self.run.save_every_s}
        out["numerics"] = numerics
        return out


def _laws_tables(laws: Laws) -> dict:
    """``laws`` as the ``[model]`` keys that give it (none for the paper's laws)."""
    if laws.is_paper:
        return {}
    return {"laws": dict(laws.given), "constants": dict(laws.constants)}


# ----------------------------------------------------------------------
# Loading
# ----------------------------------------------------------------------
# Beside this module, not importlib.resources.files("simulate"): when a test tree
# has a ``simulate/`` folder without ``__init__.py`` on sys.path, ``simulate``
# becomes a namespace package and files() answers that folder instead.
SCENES_DIR = Path(__file__).resolve().parent


def shipped_scenes() -> tuple[str, ...]:
    """Names of the scenes shipped in ``simulate/scenes/``."""
    return tuple(sorted(p.stem for p in SCENES_DIR.glob("*.toml")))


def load_scene(source: str | Path, overrides: Sequence[str] = ()) -> Scene:
    """Load and validate a scene.

    Parameters
    ----------
    source
        A path to a TOML file, or the bare name of a shipped scene (``"fig3"``).
    overrides
        ``"section.key=VALUE"`` items applied before validation; VALUE is read as
        a TOML value, else taken as a bare string.  An override replaces the
        file's value and its alternative forms (``length`` for ``length_m``, ...).
        ``"~section.key"`` removes a key (``--unset``).  An error in a key an
        override set names the override (``--set tube.length=-1: ...``).  Once an
        override changes ``[model.laws]``, the file's constants that no law uses
        any more are dropped, each with a line in :attr:`Scene.notes`.

    Raises
    ------
    SceneError
        For a missing file, invalid TOML or any invalid key.
    """
    path = Path(source)
    where = str(source)
    if not path.is_file():
        name = str(source).removesuffix(".toml")
        if "/" in name or "\\" in name or name not in shipped_scenes():
            raise SceneError(
                f"no scene file or shipped scene named {str(source)!r}; "
                f"shipped: {', '.join(shipped_scenes())}"
            )
        path = SCENES_DIR / f"{name}.toml"
        where = path.name
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{where}: not valid TOML: {_one_line(exc)}") from None
    except UnicodeDecodeError as exc:
        raise SceneError(f"{where}: not valid TOML: not UTF-8 ({exc.reason})") from None
    except OSError as exc:
        raise SceneError(f"{where}: cannot read: {exc.strerror}") from None
    from simulate.scenes.rules import build

    return build(data, str(path), where, overrides)


def scene_from_dict(
    data: Mapping, source: str = "<dict>", *, overrides: Sequence[str] = ()
) -> Scene:
    """Validate a scene given as TOML-like data (as :meth:`Scene.to_dict` returns).

    ``source`` names the scene in error messages and gives :attr:`Scene.name`.
    An ``[initial] state`` file need not exist any more (the data may be a run's
    record, made where the file was), unless an override sets it.
    """
    from simulate.scenes.rules import build

    return build(copy.deepcopy(dict(data)), source, source, overrides, check_files=False)


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())
