"""The rules a scene obeys: each section's keys, types, ranges and units.

:func:`build` turns TOML-like data into a validated :class:`~simulate.scenes.reading.Scene`;
every violation is a :class:`~simulate.scenes.reading.SceneError` whose one-line
message names the file and the key.  Loading (files, shipped scenes,
overrides on the command line) is in :mod:`simulate.scenes.reading`.
"""

from __future__ import annotations

import json
import math
import numbers
import tomllib
from collections.abc import Sequence
from pathlib import Path

from simulate.scenes.reading import (
    _ALTERNATIVES,
    BOUNDARIES,
    METHODS,
    NOISE_BASES,
    REGULARISATIONS,
    SECTIONS,
    STEPPERS,
    Flow,
    Growth,
    Initial,
    Numerics,
    Run,
    Scene,
    SceneError,
    Tube,
    _one_line,
)
from stability.laws import LawError
from stability.model import COUPLINGS, EFFECTS, Model, model_from_table
from stability.parameters import ParameterError, Parameters
from stability.spectrum import Spectrum
from stability.spectrum import analyse_stored as analyse  # a scene's numbers, kept on disk

__all__ = ["build"]


def _apply_overrides(data: dict, overrides: Sequence[str], where: str) -> dict:
    replaced: dict[str, dict] = {}
    for item in overrides:
        path, sep, text = item.partition("=")
        section, dot, key = path.strip().partition(".")
        sub, _, law = key.partition(".")
        if section == "model" and sub in ("laws", "constants") and law:
            # model.laws.NAME / model.constants.NAME: one level deeper.
            section, key = f"model.{sub}", law
        if not (sep and dot and section and key) or "." in key:
            raise SceneError(f"{where}: malformed override {item!r}; expected section.key=VALUE")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        if section.startswith("model."):
            table = data.setdefault("model", {})
            table = table.setdefault(section.split(".")[1], {}) if isinstance(table, dict) else None
        else:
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


def _model(m: _Table, params: Parameters, coupling: str, effects: frozenset[str]) -> Model:
    """The scene's :class:`Model`: its coupling, effects and ``[model.laws]``."""
    try:
        return model_from_table(m.table, coupling, effects, params.as_dict())
    except LawError as exc:
        raise SceneError(f"{m.where}: {exc}") from None


def build(data: dict, source: str, where: str, overrides: Sequence[str]) -> Scene:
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
    m = _Table(where, "model", s["model"])
    coupling = m.choice("coupling", "local", COUPLINGS)
    t = _Table(where, "effects", s["effects"])
    effects = frozenset(e for e in EFFECTS if t.boolean(e, True))
    model = _model(m, params, coupling, effects)
    units = _Units(*_spectrum(params, model))

    tube, flow = _tube_and_flow(where, s, units, has_flow="flow" in data)
    growth = (
        _growth(_Table(where, "growth", s["growth"]), tube, units) if "growth" in data else None
    )
    run = _run(_Table(where, "run", s["run"]), units)
    numerics = _numerics(_Table(where, "numerics", s["numerics"]), tube, run, units)
    initial = _initial(_Table(where, "initial", s["initial"]), numerics)
    return Scene(
        name=Path(source).stem,
        source=source,
        parameters=params,
        coupling=coupling,
        effects=effects,
        laws=model.laws,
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


#: The default resolution: finite-volume cells per lambda_lin.  On the Fig 3 tube
#: (L = 2 lambda_lin, 10 periods from a mode-3 start) n = 256 is 5.1e-3 from the
#: model's converged run, n = 128 1.4e-2 (second order), the spectral solver at
#: n = 128 1.3e-2 and at n = 192 5e-5 (its 2/3 rule then holds the cut-off band),
#: and fd n = 256 costs 0.04 s per 10 periods against spectral n = 192's 0.10 s
#: (docs/numerics.md, "Defaults").
POINTS_PER_LAMBDA = 128
#: Below this many points per lambda_lin an explicit n gets a warning: the
#: finite-volume error of eps is then above ~5 %.
MIN_POINTS_PER_LAMBDA = 32


def default_n(length_m: float, lambda_lin_m: float | None) -> int:
    """:data:`POINTS_PER_LAMBDA` per lambda_lin of the tube (even), at least 128
    (the default noise's 32 modes need more than 64); 128 where the parameters
    have no lambda_lin."""
    if not lambda_lin_m:
        return 128
    return max(128, 2 * math.ceil(POINTS_PER_LAMBDA * length_m / lambda_lin_m / 2))


def _numerics(nu: _Table, tube: Tube, run: Run, units: _Units) -> Numerics:
    periodic = tube.boundary == "periodic"
    method = nu.choice("method", "fd", METHODS)
    if method == "spectral" and not periodic:
        raise nu.error(
            f'method = "spectral" needs boundary = "periodic", got {_fmt(tube.boundary)}'
        )
    n = nu.integer("n", default_n(tube.length_m, units.lambda_lin_m), low=8)
    if method == "spectral" and n % 2:
        raise nu.error(f'n must be even for method = "spectral", got {n}')
    dt = None
    if nu.one_of("rtol", "dt_s") == "dt_s":
        dt = nu.number("dt_s", low=0)
        if dt > run.t_end_s:
            raise nu.error(f"dt_s must be <= t_end_s = {run.t_end_s:.6g}, got {_fmt(dt)}")
    rtol = nu.number("rtol", 1e-5, low=0)
    if rtol >= 1:
        raise nu.error(f"rtol must be < 1, got {_fmt(rtol)}")
    return Numerics(
        method=method,
        n=n,
        rtol=rtol,
        atol=nu.number("atol", 1e-16, low=0),
        dt_s=dt,
        stepper=nu.choice("stepper", "dopri5", STEPPERS),
        regularisation=nu.choice("regularisation", "cutoff", REGULARISATIONS),
        cutoff_fraction=nu.number("cutoff_fraction", 1.0, low=0),
    )


def _initial(i: _Table, numerics: Numerics) -> Initial:
    n = numerics.n
    basis = i.choice("noise_basis", "modes", NOISE_BASES)
    count = i.integer("noise_modes", 32, low=1)
    seed = i.integer("seed", 0, low=0)
    added = _added_noise(i, n, basis, count)
    if i.has("state"):
        for other in ("noise", "mode", "amplitude", "direction"):
            if i.has(other):
                raise i.error(f"state and {other} are both given; a saved state is the whole start")
        path = i.table["state"]
        if not isinstance(path, str) or not path:
            raise i.error(f"state must be the path of a run's .npz, got {_fmt(path)}")
        if not Path(path).is_file():
            raise i.error(f"state = {path!r}: no such file")
        return Initial("state", 0.0, 0, seed, basis, count, 0, state=path, added_noise=added)
    which = i.one_of("noise", "mode")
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
        return Initial("mode", amplitude, mode, seed, basis, count, direction, added_noise=added)
    if i.has("added_noise"):
        raise i.error(
            "added_noise needs mode or state (it is noise on top of them); "
            "a noise start is set by noise"
        )
    if i.has("direction"):
        raise i.error("direction needs mode; noise has no direction")
    if i.has("amplitude"):
        raise i.error("amplitude needs mode; the standard deviation of noise is set by noise")
    noise = i.number("noise", 0.01, low=0, strict=False)
    if noise >= 1:
        raise i.error(f"noise must be < 1 (a standard deviation of the strain), got {_fmt(noise)}")
    _check_noise_modes(i, n, basis, count)
    return Initial("noise", noise, 0, seed, basis, count)


def _added_noise(i: _Table, n: int, basis: str, count: int) -> float:
    """``[initial] added_noise`` (0 when absent): a standard deviation in [0, 1)."""
    if not i.has("added_noise"):
        return 0.0
    added = i.number("added_noise", low=0, strict=False)
    if added >= 1:
        raise i.error(
            f"added_noise must be < 1 (a standard deviation of the strain and of c), "
            f"got {_fmt(added)}"
        )
    _check_noise_modes(i, n, basis, count)
    return added


def _check_noise_modes(i: _Table, n: int, basis: str, count: int) -> None:
    """Noise on ``count`` modes needs more than ``2 count`` points."""
    if basis == "modes" and 2 * count >= n:
        raise i.error(
            f'noise_modes = {count} (noise_basis = "modes") is not resolved by '
            f"n = {n} points; needs n > {2 * count} or fewer noise_modes"
        )
