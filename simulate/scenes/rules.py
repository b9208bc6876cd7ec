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
    Tracer,
    Tube,
    _one_line,
)
from stability.laws import LawError, names_in
from stability.model import COUPLINGS, EFFECTS, Model, model_from_table
from stability.parameters import ParameterError, Parameters
from stability.spectrum import Spectrum
from stability.spectrum import analyse_stored as analyse  # a scene's numbers, kept on disk

__all__ = ["build"]


def _apply_overrides(data: dict, overrides: Sequence[str], where: str) -> tuple[dict, dict]:
    """``data`` with ``overrides`` applied, and who set what.

    An item is ``section.key=VALUE`` (VALUE read as TOML, else a bare string)
    or ``~section.key``, which removes the key (``--unset``).  Returns the data
    and ``{(section, key): label}`` for every key an override set or removed,
    ``label`` the override as the command line spells it (``--set tube.length=3``),
    for messages that blame the override rather than the file.
    """
    replaced: dict[str, dict] = {}
    labels: dict[tuple[str, str], str] = {}
    for item in overrides:
        unset = item.startswith("~")
        path, sep, text = (item[1:], "", "") if unset else item.partition("=")
        label = f"--unset {path.strip()}" if unset else f"--set {item.strip()}"
        section, dot, key = path.strip().partition(".")
        sub, _, law = key.partition(".")
        if section == "model" and sub in ("laws", "constants") and law:
            # model.laws.NAME / model.constants.NAME: one level deeper.
            section, key = f"model.{sub}", law
        if not ((sep or unset) and dot and section and key) or "." in key or (unset and "=" in key):
            expected = "SECTION.KEY" if unset else "SECTION.KEY=VALUE"
            raise SceneError(f"{label}: malformed override; expected {expected}")
        labels[section, key] = label
        if unset:
            _unset(data, section, key)
            replaced.get(section, {}).pop(key, None)
            continue
        if section.startswith("model."):
            table = data.setdefault("model", {})
            table = table.setdefault(section.split(".")[1], {}) if isinstance(table, dict) else None
        else:
            table = data.setdefault(section, {})
        if not isinstance(table, dict):
            raise SceneError(f"{label}: [{section}] must be a table, got {_fmt(table)}")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        mine = replaced.setdefault(section, {})
        for other in _ALTERNATIVES.get((section, key), ()):
            if other not in mine:
                table.pop(other, None)
        table[key] = mine[key] = value
    return data, labels


def _unset(data: dict, section: str, key: str) -> None:
    """Remove ``key`` of ``section`` (``model.laws``: a table of ``[model]``); a
    section left empty goes too, so that unsetting all of ``[growth]`` removes the growth."""
    outer, _, inner = section.partition(".")
    table = data.get(outer)
    if inner and isinstance(table, dict):
        table = table.get(inner)
    if not isinstance(table, dict):
        return
    table.pop(key, None)
    if not inner and not table:
        del data[outer]


def _blame(labels: dict, section: str, key: str | None = None) -> str | None:
    """The override that set ``key`` of ``section`` (any key of it when None)."""
    if key is not None:
        return labels.get((section, key))
    return next((lab for (sec, _), lab in labels.items() if sec.partition(".")[0] == section), None)


def _drop_unused_constants(data: dict, labels: dict) -> list[str]:
    """Remove the file's ``[model.constants]`` that no law uses once an override
    has changed the laws; one note per constant dropped.

    ``--set model.laws.activation='"c"'`` on the Hill scene leaves its ``n`` and
    ``K`` unused: they belonged to the law replaced, so they go (with a note)
    instead of failing.  A constant that an override sets, or that the file's own
    laws leave unused, is still an error (a typo).
    """
    if not any(section == "model.laws" for section, _ in labels):
        return []
    model = data.get("model")
    if not isinstance(model, dict):
        return []
    laws, constants = model.get("laws", {}), model.get("constants", {})
    if not (isinstance(laws, dict) and isinstance(constants, dict)):
        return []
    used = set().union(*(names_in(text) for text in laws.values() if isinstance(text, str)))
    notes = []
    for name in [c for c in constants if c not in used and ("model.constants", c) not in labels]:
        del constants[name]
        notes.append(f"[model.constants] {name} is used by no law after the overrides; dropped")
    return notes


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

    def __init__(self, where: str, section: str, table: dict, labels: dict | None = None) -> None:
        self.where, self.section, self.table = where, section, table
        self.labels = labels or {}
        for key in table:
            if key not in SECTIONS[section]:
                raise self.error(
                    f"unknown key [{section}] {key}; known: {', '.join(SECTIONS[section])}",
                    plain=True,
                    key=key,
                )

    def error(self, text: str, *, plain: bool = False, key: str | None = None) -> SceneError:
        """A one-line error naming the file, or the override that set ``key``."""
        who = (key is not None and _blame(self.labels, self.section, key)) or self.where
        return SceneError(f"{who}: {text}" if plain else f"{who}: [{self.section}] {text}")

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
            raise self.error(f"{key} must be a number, got {_fmt(value)}", key=key)
        if not math.isfinite(value):
            raise self.error(f"{key} must be finite, got {_fmt(value)}", key=key)
        if low is not None and (value <= low if strict else value < low):
            raise self.error(
                f"{key} must be {'>' if strict else '>='} {low:g}, got {_fmt(value)}", key=key
            )
        return float(value)

    def integer(self, key: str, default: int, *, low: int) -> int:
        value = self.table.get(key, default)
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise self.error(f"{key} must be an integer, got {_fmt(value)}", key=key)
        if value < low:
            raise self.error(f"{key} must be >= {low}, got {_fmt(value)}", key=key)
        return int(value)

    def choice(self, key: str, default: str, choices: Sequence[str]) -> str:
        value = self.table.get(key, default)
        if not isinstance(value, str) or value not in choices:
            known = ", ".join(json.dumps(c) for c in choices)
            raise self.error(f"{key} must be one of {known}, got {_fmt(value)}", key=key)
        return value

    def boolean(self, key: str, default: bool) -> bool:
        value = self.table.get(key, default)
        if not isinstance(value, bool):
            raise self.error(f"{key} must be true or false, got {_fmt(value)}", key=key)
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
        key = str(exc).partition(":")[0]  # model.laws.NAME or model.constants.NAME
        section, _, name = key.rpartition(".")
        # a law that names a constant an override removed blames the removal
        gone = [lab for (sec, k), lab in m.labels.items() if sec == "model.constants"
                and lab.startswith("--unset") and f"unknown name {k!r}" in str(exc)]  # fmt: skip
        who = _blame(m.labels, section, name) or next(iter(gone), None) or m.where
        raise SceneError(f"{who}: {exc}") from None


def build(
    data: dict, source: str, where: str, overrides: Sequence[str], *, check_files: bool = True
) -> Scene:
    """The validated :class:`Scene` of ``data`` with ``overrides`` applied.

    ``check_files=False`` (a scene recorded with a run's results) does not ask
    that an ``[initial] state`` file still exist, unless an override names it:
    the run it started from may have been moved or removed since.
    """
    data, labels = _apply_overrides(data, overrides, where)
    notes = _drop_unused_constants(data, labels)
    for name, table in data.items():
        if name not in SECTIONS:
            raise SceneError(
                f"{_blame(labels, name) or where}: unknown section [{name}]; known: "
                + ", ".join(f"[{s}]" for s in SECTIONS)
            )
        if not isinstance(table, dict):
            raise SceneError(f"{where}: [{name}] must be a table, got {_fmt(table)}")
    s = {name: data.get(name, {}) for name in SECTIONS}

    def table(name: str) -> _Table:
        return _Table(where, name, s[name], labels)

    try:
        params = Parameters.from_mapping(s["parameters"])
    except ParameterError as exc:
        named = [k for (sec, k) in labels if sec == "parameters" and repr(k) in str(exc)]
        who = labels["parameters", named[0]] if named else where
        raise SceneError(f"{who}: [parameters] {_one_line(exc)}") from None
    m = table("model")
    coupling = m.choice("coupling", "local", COUPLINGS)
    t = table("effects")
    effects = frozenset(e for e in EFFECTS if t.boolean(e, True))
    model = _model(m, params, coupling, effects)
    units = _Units(*_spectrum(params, model))

    network = None
    if "network" in data:
        if "tube" in data:
            raise SceneError(f"{where}: [tube] and [network] are both given; give one")
        network, flow = _network_and_flow(where, s, units, params, source, "flow" in data, labels)
        tube = None
        if "growth" in data:
            raise SceneError(f"{where}: [growth] is a tube's; a network does not grow")
        growth = None
    else:
        tube, flow = _tube_and_flow(table, units, has_flow="flow" in data)
        growth = _growth(table("growth"), tube, units) if "growth" in data else None
    run = _run(table("run"), units)
    nu = table("numerics")
    if network is None:
        numerics = _numerics(nu, tube, run, units)
    else:
        numerics = _network_numerics(nu, network, run, units, params, model)
    check_state = check_files or ("initial", "state") in labels
    initial = _initial(table("initial"), numerics, network is not None, check_state)
    tracer = None
    if "tracer" in data:
        tracer = _tracer(table("tracer"), params, units, tube, network)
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
        network=network,
        tracer=tracer,
        notes=tuple(notes),
    )


def _tube_and_flow(table, units: _Units, *, has_flow: bool) -> tuple[Tube, Flow | None]:
    t = table("tube")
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
    f = table("flow")
    if boundary != "flow":
        raise f.error(f'needs boundary = "flow" in [tube], got {_fmt(boundary)}')
    return tube, _flow(f, units)


def _network_and_flow(
    where: str,
    s: dict,
    units: _Units,
    params: Parameters,
    source: str,
    has_flow: bool,
    labels: dict,
):
    """The scene's :class:`~stability.network.Network` and its ``[flow]`` (needed by,
    and only allowed with, a ``"flow"`` end)."""
    from simulate.scenes.network import bag_defaults, build_network

    path = Path(source)
    base = path.parent if path.is_file() else Path.cwd()
    table = s["network"]
    if not isinstance(table, dict):
        raise SceneError(f"{where}: [network] must be a table, got {_fmt(table)}")
    network = build_network(
        table, where, lambda_lin_m=units.lambda_lin_m, a=params.a, base_dir=base,
        reason=units.reason, bags=bag_defaults(params, units.lambda_lin_m),
    )  # fmt: skip
    flows = [network.nodes[i] for i in network.nodes_of_kind("flow")]
    if flows and not has_flow:
        raise SceneError(f'{where}: [network] node {flows[0]}: end = "flow" needs a [flow] section')
    if not has_flow:
        return network, None
    f = _Table(where, "flow", s["flow"], labels)  # an override's error names the override
    if not flows:
        raise f.error('needs a node with end = "flow" in [network]')
    return network, _flow(f, units)


def _flow(f: _Table, units: _Units) -> Flow:
    omega = f.table.get("omega", "linear")
    if omega == "linear":
        if units.omega is None:
            raise f.error(
                f'omega = "linear" needs an oscillatory linear mode ({units.reason}); '
                "give omega in rad/s",
                key="omega",
            )
        omega_rad = units.omega
    else:
        if isinstance(omega, str):
            raise f.error(
                f'omega must be "linear" or a number in rad/s, got {_fmt(omega)}', key="omega"
            )
        omega_rad = f.number("omega", low=0, strict=False)
    return Flow(
        J_net=f.number("J_net", 0.0), J_osc=f.number("J_osc", 0.0), omega_rad_per_s=omega_rad
    )


#: A tracer's default peak concentration: small, so that the error control (relative
#: to the size of the whole state) stays set by the wall's deviation; the tracer is
#: passive and linear, so its fields scale with the peak.
TRACER_PEAK = 1e-3


def _tracer(t: _Table, params: Parameters, units: _Units, tube, network) -> Tracer:
    """``[tracer]``: a passive tracer's diffusivity, start and inflow."""
    D = t.number("D", params.D, low=0)
    peak = t.number("peak", TRACER_PEAK, low=0)
    inflow = t.number("inflow", 0.0, low=0, strict=False)
    if t.one_of("width", "width_m") == "width_m":
        width = t.number("width_m", low=0)
    else:
        width = units.length(t, "width", t.number("width", 0.25, low=0))
    if network is not None:
        for key in ("position", "position_m"):
            if t.has(key):
                raise t.error(f"{key} is a tube's; a network's tracer starts at a node")
        node = t.table.get("node", str(network.nodes[0]))
        if str(node) not in map(str, network.nodes):
            raise t.error(f"node = {_fmt(node)} is not a node of the network")
        return Tracer(D, peak, width, inflow, node=str(node))
    if t.has("node"):
        raise t.error("node is a network's; a tube's tracer starts at position")
    if t.one_of("position", "position_m") == "position_m":
        position = t.number("position_m", low=0, strict=False)
    elif t.has("position"):
        position = units.length(t, "position", t.number("position", low=0, strict=False))
    else:
        position = tube.length_m / 2
    if position > tube.length_m:
        raise t.error(
            f"position {position:.6g} m lies beyond the tube's length {tube.length_m:.6g} m"
        )
    return Tracer(D, peak, width, inflow, position_m=position)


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
    dt, rtol = _stepping(nu, run)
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


#: The default resolution of a network: cells per lambda_lin on an edge of radius a
#: (scaled on the others by their band edge, :func:`simulate.scenes.network.edge_cells`).
#: The finite-volume operator has no mode in the short-wave band while 2 / dz stays
#: below the band's edge, 86.7 cells per lambda_lin at the paper's parameters; 64 keeps
#: a margin (26 %) and is 1.4e-2 from the model's converged run on the Fig 3 tube,
#: where the tube's default (128 cells with the cut-off) is 5e-3 (docs/networks.md).
CELLS_PER_LAMBDA = 64
#: The fewest cells per lambda_lin a network's default may fall to (where the band
#: edge is close): below it, lambda_lin itself is badly resolved.
MIN_CELLS_PER_LAMBDA = 16


def _stepping(nu: _Table, run: Run) -> tuple[float | None, float]:
    """``(dt_s, rtol)`` of ``[numerics]``: fixed steps (``dt_s``) or the tolerance."""
    dt = None
    if nu.one_of("rtol", "dt_s") == "dt_s":
        dt = nu.number("dt_s", low=0)
        if dt > run.t_end_s:
            raise nu.error(f"dt_s must be <= t_end_s = {run.t_end_s:.6g}, got {_fmt(dt)}")
    rtol = nu.number("rtol", 1e-5, low=0)
    if rtol >= 1:
        raise nu.error(f"rtol must be < 1, got {_fmt(rtol)}")
    return dt, rtol


def _network_numerics(
    nu: _Table, network, run: Run, units: _Units, params: Parameters, model: Model
) -> Numerics:
    """``[numerics]`` of a network: finite volumes, cells per lambda_lin, no cut-off
    projection (the resolution stays below every edge's short-wave band)."""
    from simulate.scenes.network import edge_cells
    from stability.spectrum import analyse as analyse_at

    method = nu.choice("method", "fd", METHODS)
    if method != "fd":
        raise nu.error(f'method = {_fmt(method)} is a tube\'s; a network takes "fd"')
    if nu.has("n"):
        raise nu.error("n is a tube's number of cells; a network takes cells_per_lambda")
    if units.lambda_lin_m is None:
        raise nu.error(
            f"a network's cells are counted per lambda_lin, which these parameters do not "
            f"have ({units.reason})"
        )
    regularisation = nu.choice("regularisation", "cutoff", REGULARISATIONS)
    fraction = nu.number("cutoff_fraction", 1.0, low=0)
    edges: dict = {}

    def band_edge(a):
        """The band edge at radius ``a`` (``None``: the parameter's)."""
        if a not in edges:
            p = params if a is None else params.replace(a=a)
            edges[a] = analyse_at(p, model).stationary_band_edge_k_per_m
        return edges[a]

    k_ref = band_edge(None)
    limit = None
    if k_ref is not None and regularisation == "cutoff":
        # 2 / dz below the cut on an edge of radius a: the finite-volume grid's own cut-off
        limit = fraction * k_ref * units.lambda_lin_m / 2
    if limit is not None and 0.9 * limit < MIN_CELLS_PER_LAMBDA:
        raise nu.error(
            f"the stationary band of these parameters starts at a wavelength of "
            f"{2 * math.pi / (fraction * k_ref) / units.lambda_lin_m:.3g} lambda_lin, so any "
            f"grid of {MIN_CELLS_PER_LAMBDA} or more cells per lambda_lin resolves it (a network "
            'has no cut-off projection); give regularisation = "resolve" to run it anyway'
        )
    default = CELLS_PER_LAMBDA if limit is None else min(CELLS_PER_LAMBDA, 0.9 * limit)
    cells_per_lambda = nu.number("cells_per_lambda", default, low=0)
    cells = edge_cells(network, cells_per_lambda, units.lambda_lin_m, band_edge)
    if limit is not None:
        for e, (n, L, a) in enumerate(zip(cells, network.lengths_m, network.radii_m, strict=True)):
            k = band_edge(a)
            if k is None or 2 * n / L <= fraction * k:
                continue
            what = (
                f"cells_per_lambda = {cells_per_lambda:g}"
                if nu.has("cells_per_lambda")
                else f"its {n} cells"
            )
            if n == 2:
                raise nu.error(
                    f"edge {network.edge_name(e)} ({L / units.lambda_lin_m:.4g} lambda_lin) is "
                    f"too short for the grid: two cells resolve the short-wave band (edge "
                    f"{fraction * k:.4g} 1/m at radius {a:g} m); it needs a length of at "
                    f"least {4 / (fraction * k) / units.lambda_lin_m:.4g} lambda_lin, or "
                    'regularisation = "resolve"'
                )
            raise nu.error(
                f"{what} resolves the short-wave band on edge {network.edge_name(e)} "
                f"(2/dz = {2 * n / L:.4g} 1/m above the band edge {fraction * k:.4g} 1/m); "
                f"give at most cells_per_lambda = {0.9 * limit:.0f}, or "
                'regularisation = "resolve"'
            )
    dt, rtol = _stepping(nu, run)
    return Numerics(
        method="fd",
        n=sum(cells),
        rtol=rtol,
        atol=nu.number("atol", 1e-16, low=0),
        dt_s=dt,
        stepper=nu.choice("stepper", "dopri5", STEPPERS),
        regularisation=regularisation,
        cutoff_fraction=fraction,
        cells_per_lambda=cells_per_lambda,
        cells=cells,
    )


def _initial(
    i: _Table, numerics: Numerics, network: bool = False, check_state: bool = True
) -> Initial:
    # a network's noise modes and its grid are counted per two lambda_lin (the Fig 3 tube)
    n = 2 * numerics.cells_per_lambda if network else numerics.n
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
        if check_state and not Path(path).is_file():
            raise i.error(f"state = {path!r}: no such file", key="state")
        return Initial("state", 0.0, 0, seed, basis, count, 0, state=path, added_noise=added)
    which = i.one_of("noise", "mode")
    if which == "mode":
        mode = i.integer("mode", 1, low=1)
        if not network and 2 * mode >= n:
            raise i.error(f"mode = {mode} is not resolved by n = {n} points; needs n > {2 * mode}")
        amplitude = i.number("amplitude", 1e-6)
        if not 0 < abs(amplitude) < 1:
            raise i.error(f"amplitude must satisfy 0 < |amplitude| < 1, got {_fmt(amplitude)}")
        direction = i.integer("direction", 0, low=-1)
        if direction not in (-1, 0, 1):
            raise i.error(f"direction must be -1, 0 or 1, got {direction}")
        if direction and network:
            raise i.error("direction needs a periodic tube; a network's mode j is its own shape")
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
