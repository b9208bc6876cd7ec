r"""Scenes: one TOML file that says everything about one run, validated at load time.

A scene has the sections below; every key is optional and every section too,
so an empty file is a valid scene (a periodic tube of :math:`2\lambda_{lin}`,
Gaussian noise of standard deviation 0.01 on the radius, 60 linear periods,
spectral method, 128 points).  Lengths may be given in units of the linear
wavelength :math:`\lambda_{lin}` and times in linear periods
:math:`2\pi/\omega`; both come from :func:`stability.spectrum.analyse`, computed
once per load.  The dataclasses hold SI values only.

==============  ==============================================================
section         keys (default)
==============  ==============================================================
[parameters]    the names of :class:`stability.parameters.Parameters` (paper values)
[model]         ``coupling`` ("local")
[effects]       one bool per name in :data:`stability.model.EFFECTS` (all true)
[tube]          ``length`` in λ_lin (2.0) or ``length_m``; ``boundary`` ("periodic")
[flow]          ``J_net``, ``J_osc`` in m³/s (0.0); ``omega`` ("linear" or rad/s);
                required by, and only allowed with, ``boundary = "flow"``:
                :math:`Q(0,t)=J_{net}+J_{osc}\cos\omega t`
[growth]        ``final_length`` in λ_lin or ``final_length_m``; ``duration_periods``
                or ``rate_m_per_s``: the tube grows linearly from its length
[initial]       ``noise`` (0.01) or ``mode`` with ``amplitude`` (1e-6); ``seed`` (0);
                ``noise_basis`` ("modes" or "white"); ``noise_modes`` (32)
[run]           ``periods`` (60) or ``t_end_s``; ``save_every_s`` (period/10, else t_end/600)
[numerics]      ``method`` ("spectral" if periodic, else "fd"); ``n`` (128); ``rtol`` (1e-6)
                or ``dt_s`` (fixed steps); ``atol`` (1e-9); ``stepper`` ("dopri5");
                ``regularisation`` ("cutoff" or "resolve"); ``cutoff_fraction`` (1.0)
==============  ==============================================================

Boundaries: ``"periodic"``; ``"closed"``, radius and concentration held at their
equilibrium values at both ends (the paper's Methods; fluid still passes the
ends); ``"sealed"``, zero flux of fluid and chemical at both ends; ``"flow"``,
the flux of [flow] imposed at :math:`z=0` and the radius at equilibrium at
:math:`z=L`.  Noise with ``noise_basis = "modes"`` is drawn on the first
``noise_modes`` modes of the tube, so one seed gives one physical field at
every grid size; ``"white"`` is the paper's independent noise per grid point.

Errors are :class:`SceneError`, one line naming the file and the key.
"""

from __future__ import annotations

import copy
import json
import math
import numbers
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from stability.model import COUPLINGS, EFFECTS, Model
from stability.parameters import ParameterError, Parameters
from stability.spectrum import Spectrum, analyse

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
    "Tube",
    "load_scene",
    "scene_from_dict",
    "shipped_scenes",
]

BOUNDARIES: tuple[str, ...] = ("periodic", "closed", "sealed", "flow")
METHODS: tuple[str, ...] = ("spectral", "fd")
STEPPERS: tuple[str, ...] = ("dopri5", "bs32")
REGULARISATIONS: tuple[str, ...] = ("cutoff", "resolve")
NOISE_BASES: tuple[str, ...] = ("modes", "white")

#: The keys each section accepts.
SECTIONS: dict[str, tuple[str, ...]] = {
    "parameters": (),  # checked by Parameters
    "model": ("coupling",),
    "effects": EFFECTS,
    "tube": ("length", "length_m", "boundary"),
    "flow": ("J_net", "J_osc", "omega"),
    "growth": ("final_length", "final_length_m", "duration_periods", "rate_m_per_s"),
    "initial": ("noise", "mode", "amplitude", "direction", "seed", "noise_basis", "noise_modes"),
    "run": ("periods", "t_end_s", "save_every_s"),
    "numerics": (
        "method",
        "n",
        "rtol",
        "atol",
        "dt_s",
        "stepper",
        "regularisation",
        "cutoff_fraction",
    ),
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
    ("initial", "noise"): ("mode", "amplitude", "direction"),
    ("initial", "mode"): ("noise",),
    ("initial", "amplitude"): ("noise",),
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
    """

    kind: str
    amplitude: float
    mode: int
    seed: int
    noise_basis: str
    noise_modes: int
    direction: int = 0


@dataclass(frozen=True)
class Run:
    """End time and save interval of a run (s)."""

    t_end_s: float
    save_every_s: float


@dataclass(frozen=True)
class Numerics:
    """Discretisation and time stepping; ``dt_s`` is None for error-controlled steps."""

    method: str
    n: int
    rtol: float
    atol: float
    dt_s: float | None
    stepper: str
    regularisation: str
    cutoff_fraction: float


@dataclass(frozen=True)
class Scene:
    """A validated scene, all SI, with the linear-theory numbers it was resolved with."""

    name: str
    source: str
    parameters: Parameters
    coupling: str
    effects: frozenset[str]
    tube: Tube
    flow: Flow | None
    growth: Growth | None
    initial: Initial
    run: Run
    numerics: Numerics
    lambda_lin_m: float | None
    period_s: float | None
    omega_rad_per_s: float | None
    band_edge_k_per_m: float | None

    @property
    def model(self) -> Model:
        """The :class:`stability.model.Model` of this scene."""
        return Model(coupling=self.coupling, effects=self.effects)

    def to_dict(self) -> dict:
        """The scene as plain TOML-like data in SI keys, every default filled in.

        :func:`scene_from_dict` turns it back into an equal scene (given the same
        ``source``); it is JSON-serialisable.
        """
        i, nu = self.initial, self.numerics
        if i.kind == "noise":
            initial: dict = {"noise": i.amplitude}
        else:
            initial = {"mode": i.mode, "amplitude": i.amplitude, "direction": i.direction}
        initial |= {"seed": i.seed, "noise_basis": i.noise_basis, "noise_modes": i.noise_modes}
        numerics: dict = {"method": nu.method, "n": nu.n}
        numerics |= {"rtol": nu.rtol} if nu.dt_s is None else {"dt_s": nu.dt_s}
        numerics |= {
            "atol": nu.atol,
            "stepper": nu.stepper,
            "regularisation": nu.regularisation,
            "cutoff_fraction": nu.cutoff_fraction,
        }
        out: dict = {
            "parameters": self.parameters.as_dict(),
            "model": {"coupling": self.coupling},
            "effects": {e: e in self.effects for e in EFFECTS},
            "tube": {"length_m": self.tube.length_m, "boundary": self.tube.boundary},
        }
        if self.flow is not None:
            f = self.flow
            out["flow"] = {"J_net": f.J_net, "J_osc": f.J_osc, "omega": f.omega_rad_per_s}
        if self.growth is not None:
            g = self.growth
            out["growth"] = {"final_length_m": g.final_length_m, "rate_m_per_s": g.rate_m_per_s}
        out["initial"] = initial
        out["run"] = {"t_end_s": self.run.t_end_s, "save_every_s": self.run.save_every_s}
        out["numerics"] = numerics
        return out


# ----------------------------------------------------------------------
# Loading
# ----------------------------------------------------------------------
# Beside this module, not importlib.resources.files("simulate"): when a test tree
# has a ``simulate/`` folder without ``__init__.py`` on sys.path, ``simulate``
# becomes a namespace package and files() answers that folder instead.
SCENES_DIR = Path(__file__).resolve().parent / "scenes"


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
    return _build(data, str(path), where, overrides)


def scene_from_dict(
    data: Mapping, source: str = "<dict>", *, overrides: Sequence[str] = ()
) -> Scene:
    """Validate a scene given as TOML-like data (as :meth:`Scene.to_dict` returns).

    ``source`` names the scene in error messages and gives :attr:`Scene.name`.
    """
    return _build(copy.deepcopy(dict(data)), source, source, overrides)


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


def _apply_overrides(data: dict, overrides: Sequence[str], where: str) -> dict:
    replaced: dict[str, dict] = {}
    for item in overrides:
        path, sep, text = item.partition("=")
        section, dot, key = path.strip().partition(".")
        if not (sep and dot and section and key) or "." in key:
            raise SceneError(f"{where}: malformed override {item!r}; expected section.key=VALUE")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        table = data.setdefault(section, {})
        if not isinstance(table, dict):
            raise SceneError(f"{where}: [{section}] must be a table, got {_fmt(table)}")
        mine = replaced.setdefault(section, {})
        for other in _ALTERNATIVES.get((section, key), ()):
            if other not in mine:
                table.pop(other, None)
        table[key] = mine[key] = value
    return data


# ----------------------------------------------------------------------
# Validation
# ----------------------------------------------------------------------
def _fmt(value: object) -> str:
    """A value as TOML would spell it, for messages."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, numbers.Integral):
        return repr(int(value))
    return repr(float(value)) if isinstance(value, numbers.Real) else str(value)


class _Table:
    """Typed access to one section, with messages naming the file and the key."""

    def __init__(self, where: str, section: str, table: dict) -> None:
        self.where, self.section, self.table = where, section, table
        for key in table:
            if key not in SECTIONS[section]:
                raise self.error(
                    f"unknown key [{section}] {key}; known: {', '.join(SECTIONS[section])}",
                    plain=True,
                )

    def error(self, text: str, *, plain: bool = False) -> SceneError:
        return SceneError(
            f"{self.where}: {text}" if plain else f"{self.where}: [{self.section}] {text}"
        )

    def has(self, key: str) -> bool:
        return key in self.table

    def one_of(self, first: str, second: str) -> str | None:
        """Which of two exclusive keys is given (None if neither)."""
        if first in self.table and second in self.table:
            raise self.error(f"{first} and {second} are both given; give one of them")
        return first if first in self.table else second if second in self.table else None

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        low: float | None = None,
        strict: bool = True,
    ) -> float:
        value = self.table.get(key, default)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise self.error(f"{key} must be a number, got {_fmt(value)}")
        if not math.isfinite(value):
            raise self.error(f"{key} must be finite, got {_fmt(value)}")
        if low is not None and (value <= low if strict else value < low):
            raise self.error(f"{key} must be {'>' if strict else '>='} {low:g}, got {_fmt(value)}")
        return float(value)

    def integer(self, key: str, default: int, *, low: int) -> int:
        value = self.table.get(key, default)
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise self.error(f"{key} must be an integer, got {_fmt(value)}")
        if value < low:
            raise self.error(f"{key} must be >= {low}, got {_fmt(value)}")
        return int(value)

    def choice(self, key: str, default: str, choices: Sequence[str]) -> str:
        value = self.table.get(key, default)
        if not isinstance(value, str) or value not in choices:
            known = ", ".join(json.dumps(c) for c in choices)
            raise self.error(f"{key} must be one of {known}, got {_fmt(value)}")
        return value

    def boolean(self, key: str, default: bool) -> bool:
        value = self.table.get(key, default)
        if not isinstance(value, bool):
            raise self.error(f"{key} must be true or false, got {_fmt(value)}")
        return value


class _Units:
    """λ_lin and the linear period of one parameter set, or why they are missing."""

    def __init__(self, spectrum: Spectrum | None, reason: str) -> None:
        self.lambda_lin_m = spectrum.lambda_lin_m if spectrum else None
        self.period_s = spectrum.period_s if spectrum else None
        self.omega = spectrum.omega_rad_per_s if spectrum else None
        self.band_edge = spectrum.stationary_band_edge_k_per_m if spectrum else None
        self.reason = (spectrum.reason if spectrum else None) or reason or "no reason given"

    def length(self, t: _Table, key: str, value: float) -> float:
        if self.lambda_lin_m is None:
            raise t.error(
                f"{_said(t, key, value)} is in units of lambda_lin, which these "
                f"parameters do not have ({self.reason}); give {key}_m"
            )
        return value * self.lambda_lin_m

    def time(self, t: _Table, key: str, value: float, instead: str) -> float:
        if self.period_s is None:
            raise t.error(
                f"{_said(t, key, value)} is in units of the linear period, which these "
                f"parameters do not have ({self.reason}); give {instead}"
            )
        return value * self.period_s


def _said(t: _Table, key: str, value: float) -> str:
    return f"{key} = {value:g}" if t.has(key) else f"{key} (default {value:g})"


def _spectrum(params: Parameters, model: Model) -> tuple[Spectrum | None, str]:
    try:
        return analyse(params, model), ""
    except RuntimeError as exc:  # the derivation does not cover this model
        return None, f"the linear spectrum cannot be computed: {_one_line(exc)}"


def _build(data: dict, source: str, where: str, overrides: Sequence[str]) -> Scene:
    data = _apply_overrides(data, overrides, where)
    for name, table in data.items():
        if name not in SECTIONS:
            raise SceneError(
                f"{where}: unknown section [{name}]; known: "
                + ", ".join(f"[{s}]" for s in SECTIONS)
            )
        if not isinstance(table, dict):
            raise SceneError(f"{where}: [{name}] must be a table, got {_fmt(table)}")
    s = {name: data.get(name, {}) for name in SECTIONS}

    try:
        params = Parameters.from_mapping(s["parameters"])
    except ParameterError as exc:
        raise SceneError(f"{where}: [parameters] {_one_line(exc)}") from None
    t = _Table(where, "model", s["model"])
    coupling = t.choice("coupling", "local", COUPLINGS)
    t = _Table(where, "effects", s["effects"])
    effects = frozenset(e for e in EFFECTS if t.boolean(e, True))
    units = _Units(*_spectrum(params, Model(coupling=coupling, effects=effects)))

    tube, flow = _tube_and_flow(where, s, units, has_flow="flow" in data)
    growth = (
        _growth(_Table(where, "growth", s["growth"]), tube, units) if "growth" in data else None
    )
    run = _run(_Table(where, "run", s["run"]), units)
    numerics = _numerics(_Table(where, "numerics", s["numerics"]), tube, run)
    initial = _initial(_Table(where, "initial", s["initial"]), numerics)
    return Scene(
        name=Path(source).stem,
        source=source,
        parameters=params,
        coupling=coupling,
        effects=effects,
        tube=tube,
        flow=flow,
        growth=growth,
        initial=initial,
        run=run,
        numerics=numerics,
        lambda_lin_m=units.lambda_lin_m,
        period_s=units.period_s,
        omega_rad_per_s=units.omega,
        band_edge_k_per_m=units.band_edge,
    )


def _tube_and_flow(
    where: str, s: dict, units: _Units, *, has_flow: bool
) -> tuple[Tube, Flow | None]:
    t = _Table(where, "tube", s["tube"])
    boundary = t.choice("boundary", "periodic", BOUNDARIES)
    if t.one_of("length", "length_m") == "length_m":
        length_m = t.number("length_m", low=0)
    else:
        length_m = units.length(t, "length", t.number("length", 2.0, low=0))
    tube = Tube(length_m=length_m, boundary=boundary)
    if boundary == "flow" and not has_flow:
        raise t.error('boundary = "flow" needs a [flow] section')
    if not has_flow:
        return tube, None
    f = _Table(where, "flow", s["flow"])
    if boundary != "flow":
        raise f.error(f'needs boundary = "flow" in [tube], got {_fmt(boundary)}')
    omega = f.table.get("omega", "linear")
    if omega == "linear":
        if units.omega is None:
            raise f.error(
                f'omega = "linear" needs an oscillatory linear mode ({units.reason}); '
                "give omega in rad/s"
            )
        omega_rad = units.omega
    else:
        if isinstance(omega, str):
            raise f.error(f'omega must be "linear" or a number in rad/s, got {_fmt(omega)}')
        omega_rad = f.number("omega", low=0, strict=False)
    return tube, Flow(
        J_net=f.number("J_net", 0.0), J_osc=f.number("J_osc", 0.0), omega_rad_per_s=omega_rad
    )


def _growth(g: _Table, tube: Tube, units: _Units) -> Growth:
    which = g.one_of("final_length", "final_length_m")
    if which is None:
        raise g.error("needs final_length (in lambda_lin) or final_length_m")
    final = g.number(which, low=0)
    if which == "final_length":
        final = units.length(g, "final_length", final)
    if final <= tube.length_m:
        raise g.error(
            f"{which} = {_fmt(g.table[which])} must exceed the initial length {tube.length_m:.6g} m"
        )
    which = g.one_of("duration_periods", "rate_m_per_s")
    if which is None:
        raise g.error("needs duration_periods or rate_m_per_s")
    if which == "rate_m_per_s":
        rate = g.number("rate_m_per_s", low=0)
    else:
        duration = g.number("duration_periods", low=0)
        rate = (final - tube.length_m) / units.time(g, which, duration, "rate_m_per_s")
    return Growth(final_length_m=final, rate_m_per_s=rate)


def _run(r: _Table, units: _Units) -> Run:
    if r.one_of("periods", "t_end_s") == "t_end_s":
        t_end = r.number("t_end_s", low=0)
    else:
        t_end = units.time(r, "periods", r.number("periods", 60.0, low=0), "t_end_s")
    default = min(units.period_s / 10, t_end) if units.period_s else t_end / 600
    save = r.number("save_every_s", default, low=0)
    if save > t_end:
        raise r.error(f"save_every_s must be <= t_end_s = {t_end:.6g}, got {_fmt(save)}")
    return Run(t_end_s=t_end, save_every_s=save)


def _numerics(nu: _Table, tube: Tube, run: Run) -> Numerics:
    periodic = tube.boundary == "periodic"
    method = nu.choice("method", "spectral" if periodic else "fd", METHODS)
    if method == "spectral" and not periodic:
        raise nu.error(
            f'method = "spectral" needs boundary = "periodic", got {_fmt(tube.boundary)}'
        )
    n = nu.integer("n", 128, low=8)
    if method == "spectral" and n % 2:
        raise nu.error(f'n must be even for method = "spectral", got {n}')
    dt = None
    if nu.one_of("rtol", "dt_s") == "dt_s":
        dt = nu.number("dt_s", low=0)
        if dt > run.t_end_s:
            raise nu.error(f"dt_s must be <= t_end_s = {run.t_end_s:.6g}, got {_fmt(dt)}")
    rtol = nu.number("rtol", 1e-6, low=0)
    if rtol >= 1:
        raise nu.error(f"rtol must be < 1, got {_fmt(rtol)}")
    return Numerics(
        method=method,
        n=n,
        rtol=rtol,
        atol=nu.number("atol", 1e-9, low=0),
        dt_s=dt,
        stepper=nu.choice("stepper", "dopri5", STEPPERS),
        regularisation=nu.choice("regularisation", "cutoff", REGULARISATIONS),
        cutoff_fraction=nu.number("cutoff_fraction", 1.0, low=0),
    )


def _initial(i: _Table, numerics: Numerics) -> Initial:
    n = numerics.n
    which = i.one_of("noise", "mode")
    basis = i.choice("noise_basis", "modes", NOISE_BASES)
    count = i.integer("noise_modes", 32, low=1)
    seed = i.integer("seed", 0, low=0)
    if which == "mode":
        mode = i.integer("mode", 1, low=1)
        if 2 * mode >= n:
            raise i.error(f"mode = {mode} is not resolved by n = {n} points; needs n > {2 * mode}")
        amplitude = i.number("amplitude", 1e-6)
        if not 0 < abs(amplitude) < 1:
            raise i.error(f"amplitude must satisfy 0 < |amplitude| < 1, got {_fmt(amplitude)}")
        direction = i.integer("direction", 0, low=-1)
        if direction not in (-1, 0, 1):
            raise i.error(f"direction must be -1, 0 or 1, got {direction}")
        return Initial("mode", amplitude, mode, seed, basis, count, direction)
    if i.has("direction"):
        raise i.error("direction needs mode; noise has no direction")
    if i.has("amplitude"):
        raise i.error("amplitude needs mode; the standard deviation of noise is set by noise")
    noise = i.number("noise", 0.01, low=0, strict=False)
    if noise >= 1:
        raise i.error(f"noise must be < 1 (a standard deviation of the strain), got {_fmt(noise)}")
    if basis == "modes" and 2 * count >= n:
        raise i.error(
            f'noise_modes = {count} (noise_basis = "modes") is not resolved by '
            f"n = {n} points; needs n > {2 * count} or fewer noise_modes"
        )
    return Initial("noise", noise, 0, seed, basis, count)
