"""Every scene key, section by section: its type, unit, default and meaning.

The one list of what a scene may say: :data:`simulate.scenes.reading.SECTIONS`
(the keys each section accepts) is read from :data:`KEYS`, and so is the
reference page ``docs/scenes.md`` (``simulate scenes --keys``, which
:func:`reference` writes; a test keeps the page current and checks each
default given here against the scene rules).  A new section is a new entry of
:data:`KEYS`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

from simulate.scenes.network import GENERATOR_KEYS
from stability.model import EFFECTS
from stability.network import BAG_KEYS, END_KINDS
from stability.parameters import PARAMETER_NAMES, PARAMETER_UNITS, Parameters

__all__ = ["EFFECT_MEANINGS", "KEYS", "Key", "reference"]


@dataclass(frozen=True)
class Key:
    """One scene key.

    ``default`` is the value an absent key takes, as TOML data (None: no
    default, the key is optional or required as ``meaning`` says), or
    ``default_text`` where the default is computed from other keys.
    """

    name: str
    type: str
    unit: str
    meaning: str
    default: object = None
    default_text: str = ""

    @property
    def shown_default(self) -> str:
        """The default as the reference shows it (Markdown)."""
        if self.default_text:
            return self.default_text
        if self.default is None:
            return "-"
        if isinstance(self.default, bool):
            return "`true`" if self.default else "`false`"
        text = json.dumps(self.default) if isinstance(self.default, str) else repr(self.default)
        return f"`{text}`"


_PAPER = Parameters()

#: A generator key's kind (simulate.scenes.network.GENERATOR_KEYS) as a type and unit.
_GENERATOR_TYPES = {
    "int": ("integer", ""),
    "number": ("number", "-"),
    "length": ("number", "lambda_lin"),
    "radius": ("number", "m"),
}


def _generator_keys() -> dict[str, list[tuple[str, tuple]]]:
    """Each generator parameter with the generators that take it, and their defaults."""
    out: dict[str, list] = {}
    for generator, keys in GENERATOR_KEYS.items():
        for name, spec in keys.items():
            out.setdefault(name, []).append((generator, spec))
    return out


#: What each effect switch turns off when false.
EFFECT_MEANINGS: dict[str, str] = {
    "advection": "the chemical is carried by the mean flow",
    "diffusion": "molecular diffusion of the chemical (D)",
    "taylor_dispersion": "Taylor dispersion of the chemical by the Poiseuille flow",
    "stretch_release": "the chemical's release grows with the stretch (1 + eps/eps_c)",
    "strain_softening": "the contractile stress softens with the stretch (1 - eps/eps_sigma)",
    "nonlinear_elasticity": "the cubic elastic stress (kappa eps^3)",
}

_BOUNDARY = (
    '"periodic"; "closed" (radius and concentration held at equilibrium at both ends, '
    'fluid passes: the paper\'s Methods); "sealed" (no flux of fluid or chemical); '
    '"flow" (the flux of [flow] imposed at z = 0, the radius at equilibrium at z = L)'
)

#: The keys of each section, in the order the reference lists them.
KEYS: dict[str, tuple[Key, ...]] = {
    "parameters": tuple(
        Key(
            name,
            "number",
            PARAMETER_UNITS[name][0],
            PARAMETER_UNITS[name][1],
            getattr(_PAPER, name),
        )
        for name in PARAMETER_NAMES
    ),
    "model": (
        Key(
            "coupling",
            "string",
            "",
            'the contractile stress follows the local concentration c ("local", which '
            'reproduces the paper\'s closed forms) or the integrated amount ("integrated")',
            "local",
        ),
        Key(
            "laws",
            "table",
            "",
            "[model.laws]: laws that replace the paper's (elastic, activation, softening, "
            "release), each an expression string",
            default_text="the paper's laws",
        ),
        Key(
            "constants",
            "table",
            "",
            "[model.constants]: numbers the laws use by name",
            default_text="none",
        ),
    ),
    "effects": tuple(Key(name, "bool", "", EFFECT_MEANINGS[name], True) for name in EFFECTS),
    "tube": (
        Key("length", "number", "lambda_lin", "the (initial) tube length", 2.0),
        Key("length_m", "number", "m", "the (initial) tube length, instead of length"),
        Key("boundary", "string", "", _BOUNDARY, "periodic"),
    ),
    "network": (
        Key(
            "edges",
            "list of tables",
            "",
            "a network instead of [tube]: { from = NODE, to = NODE, length = ... } per tube "
            "(length in lambda_lin, or length_m; radius in m, default a)",
        ),
        Key("file", "string", "", "a GraphML or node-link JSON file, beside the scene"),
        Key(
            "generator",
            "string",
            "",
            "a generated network: " + ", ".join(f'"{g}"' for g in GENERATOR_KEYS),
        ),
        Key(
            "nodes",
            "table of tables",
            "",
            "[network.nodes.NAME]: end (" + ", ".join(f'"{e}"' for e in END_KINDS) + "), "
            "xy (in lambda_lin) or xy_m, and a bag's " + ", ".join(BAG_KEYS),
        ),
        Key("leaves", "string", "", "the end of every degree-one node without a table", "sealed"),
        *(
            Key(
                name,
                _GENERATOR_TYPES[kinds[0][1][0]][0],
                _GENERATOR_TYPES[kinds[0][1][0]][1],
                "a parameter of the generator " + ", ".join(g for g, _ in kinds),
                default_text="; ".join(
                    f"{g}: {d if d is not None else '-'}" for g, (_, d) in kinds
                ),
            )
            for name, kinds in _generator_keys().items()
        ),
    ),
    "flow": (
        Key(
            "J_net",
            "number",
            "m^3/s",
            'net flux imposed at z = 0 (only with boundary = "flow", which needs [flow])',
            0.0,
        ),
        Key("J_osc", "number", "m^3/s", "amplitude of the oscillating imposed flux", 0.0),
        Key(
            "omega",
            "number or string",
            "rad/s",
            'angular frequency of the oscillating flux; "linear": the linear theory\'s',
            "linear",
        ),
    ),
    "growth": (
        Key(
            "final_length",
            "number",
            "lambda_lin",
            "the tube grows linearly from [tube] length to this (or final_length_m)",
        ),
        Key("final_length_m", "number", "m", "the final length, instead of final_length"),
        Key(
            "duration_periods",
            "number",
            "linear periods",
            "how long the growth takes (or rate_m_per_s)",
        ),
        Key("rate_m_per_s", "number", "m/s", "the growth rate, instead of duration_periods"),
    ),
    "initial": (
        Key(
            "noise",
            "number",
            "-",
            "standard deviation of Gaussian noise on the radius strain eps (the paper's start)",
            0.01,
        ),
        Key("mode", "integer", "", "start from this one mode instead of noise (1: wavelength L)"),
        Key("amplitude", "number", "-", "the mode's amplitude in eps", 1e-6),
        Key(
            "direction",
            "integer",
            "",
            "0: a cosine of the radius (standing); +1 or -1: the linear mode travelling "
            "towards +z or -z (periodic tubes)",
            0,
        ),
        Key(
            "state",
            "string",
            "",
            "start from the last complete frame of a saved run (the path of its .npz), "
            "instead of noise or a mode",
        ),
        Key("seed", "integer", "", "seed of every random draw", 0),
        Key(
            "noise_basis",
            "string",
            "",
            '"modes": noise on the first noise_modes modes of the tube (the same field at '
            'every grid size); "white": independent per grid point',
            "modes",
        ),
        Key("noise_modes", "integer", "", "modes the noise is drawn on", 32),
        Key(
            "added_noise",
            "number",
            "-",
            "with mode or state: noise of this standard deviation added on eps and on c",
            0.0,
        ),
    ),
    "run": (
        Key("periods", "number", "linear periods", "how long the run is", 60.0),
        Key("t_end_s", "number", "s", "how long the run is, instead of periods"),
        Key(
            "save_every_s",
            "number",
            "s",
            "interval between saved frames",
            default_text="a linear period / 10 (else t_end_s / 600)",
        ),
    ),
    "tracer": (
        Key(
            "D",
            "number",
            "m^2/s",
            "a passive tracer carried by the flow, simulated only when [tracer] is given: "
            "its diffusivity",
            default_text="the parameter D",
        ),
        Key(
            "node", "string", "", "a network's tracer starts at this node", default_text="its first"
        ),
        Key(
            "position",
            "number",
            "lambda_lin",
            "a tube's tracer starts around this distance from z = 0",
            default_text="the middle",
        ),
        Key("position_m", "number", "m", "the start's position, instead of position"),
        Key("width", "number", "lambda_lin", "standard deviation of the Gaussian start", 0.25),
        Key("width_m", "number", "m", "the start's width, instead of width"),
        Key("peak", "number", "-", "the start's peak concentration", 1e-3),
        Key("inflow", "number", "-", "the concentration of fluid a flow end lets in", 0.0),
    ),
    "numerics": (
        Key(
            "method",
            "string",
            "",
            '"fd" (finite volumes) or "spectral" (Fourier, periodic tubes only)',
            "fd",
        ),
        Key(
            "n",
            "integer",
            "",
            "grid points (at the initial length of a growing tube, doubling as it doubles)",
            default_text="128 per lambda_lin of the tube, at least 128",
        ),
        Key(
            "rtol",
            "number",
            "-",
            "relative tolerance of the step control, relative to the deviation from the "
            "uniform state",
            1e-5,
        ),
        Key("atol", "number", "-", "absolute tolerance of the step control", 1e-16),
        Key("dt_s", "number", "s", "fixed steps of this size instead of the step control"),
        Key(
            "stepper",
            "string",
            "",
            '"dopri5", "tsit5", "bs32" (explicit pairs) or "kvaerno5" (implicit)',
            "dopri5",
        ),
        Key(
            "regularisation",
            "string",
            "",
            '"cutoff": wavenumbers beyond the stationary band\'s edge are projected out; '
            '"resolve": none (the model as printed)',
            "cutoff",
        ),
        Key(
            "cutoff_fraction",
            "number",
            "-",
            "the cut-off wavenumber as a fraction of the band's edge",
            1.0,
        ),
        Key(
            "cells_per_lambda",
            "number",
            "1/lambda_lin",
            "a network's grid: cells per lambda_lin on an edge of radius a (instead of n)",
            default_text="64, fewer where the cut-off needs",
        ),
    ),
}


def reference() -> str:
    """The scene keys' page (``docs/scenes.md``): one table per section."""
    lines = [
        "# Scene keys",
        "",
        "<!-- generated by `simulate scenes --keys` from simulate/scenes/keys.py; do not edit -->",
        "",
        "A scene is a TOML file of the sections below; every key and every section is "
        "optional (an empty file is a periodic tube of 2 lambda_lin started from noise). "
        "Lengths in `lambda_lin` and times in "
        "`linear periods` are in units of the scene's own linear theory (`stability "
        "lambda-lin` for its parameters). Keys that say the same thing another way "
        "(`length`, `length_m`) exclude each other.",
        "",
        "On the command line, `--set SECTION.KEY=VALUE` changes a key (VALUE is TOML: "
        "`--set numerics.method='\"spectral\"'`; a law's or constant's key is "
        "`model.laws.NAME`, `model.constants.NAME`) and `--unset SECTION.KEY` removes one, "
        "so that it takes its default. In Python the overrides are "
        '`{"SECTION.KEY": value}`, with `None` to remove a key.',
        "",
    ]
    for section, keys in KEYS.items():
        lines += [f"## [{section}]", "", "| key | type | unit | default | meaning |"]
        lines += ["|---|---|---|---|---|"]
        for k in keys:
            cells = (f"`{k.name}`", k.type, k.unit, k.shown_default, k.meaning)
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
        lines.append("")
    return "\n".join(lines)
