"""Physical parameters of the active tube, with the paper's values as defaults.

All values are SI.  The names are the public ones: they are used on the
command line (``--param NAME=VALUE``), in scene files (``[parameters]``) and in
Python (``Parameters(mu=...)``).

=========  ===========================================  ===================
name       meaning                                      paper (Methods)
=========  ===========================================  ===================
mu         cytoplasm viscosity [Pa s]                   1.5e-3
a          equilibrium tube radius a* [m]               100e-6
E          effective elastic modulus [Pa]               10
eta        effective wall viscosity [Pa s]              E x 24 s = 240
kappa      non-linear elasticity [Pa]                   100 E = 1000
sigma0     active tension at equilibrium [Pa]           3 E = 30
D          diffusivity of the chemical [m^2/s]          3.33e-10
d_c        capture rate [m/s]                           a*/(2 x 96 s)
eps_c      stretch scale of chemical release [-]        0.3
eps_sigma  stretch scale of fibre overlap [-]           2
=========  ===========================================  ===================
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

__all__ = [
    "PARAMETER_NAMES",
    "PARAMETER_UNITS",
    "ParameterError",
    "Parameters",
    "parse_assignments",
]


class ParameterError(ValueError):
    """A parameter name or value is not acceptable; the message names it."""


@dataclass(frozen=True)
class Parameters:
    """Parameters of the model (SI units); defaults are the paper's values."""

    mu: float = 1.5e-3
    a: float = 100e-6
    E: float = 10.0
    eta: float = 240.0
    kappa: float = 1000.0
    sigma0: float = 30.0
    D: float = 3.33e-10
    d_c: float = 100e-6 / (2 * 96.0)
    eps_c: float = 0.3
    eps_sigma: float = 2.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"parameter {f.name!r} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ParameterError(f"parameter {f.name!r} must be finite, got {value!r}")
            # kappa = 0 switches the cubic term off and is allowed; all else must be > 0.
            if f.name == "kappa" and value < 0:
                raise ParameterError(f"parameter 'kappa' must be >= 0, got {value!r}")
            if f.name != "kappa" and value <= 0:
                raise ParameterError(f"parameter {f.name!r} must be positive, got {value!r}")
            object.__setattr__(self, f.name, float(value))

    def replace(self, **changes: float) -> Parameters:
        """Return a copy with ``changes`` applied (validated like the constructor)."""
        unknown = set(changes) - set(PARAMETER_NAMES)
        if unknown:
            raise ParameterError(_unknown_message(sorted(unknown)[0]))
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        """The parameters as a plain ``{name: value}`` dict."""
        return dataclasses.asdict(self)

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> Parameters:
        """Build from a mapping, rejecting unknown names; omitted ones take defaults."""
        for name in values:
            if name not in PARAMETER_NAMES:
                raise ParameterError(_unknown_message(name))
        return cls(**values)  # type: ignore[arg-type]


PARAMETER_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Parameters))

#: The unit and meaning of each parameter (``stability report``'s table, the scene keys' page).
PARAMETER_UNITS: dict[str, tuple[str, str]] = {
    "mu": ("Pa s", "cytoplasm viscosity"),
    "a": ("m", "equilibrium radius a*"),
    "E": ("Pa", "elastic modulus"),
    "eta": ("Pa s", "wall viscosity"),
    "kappa": ("Pa", "non-linear elasticity"),
    "sigma0": ("Pa", "active tension"),
    "D": ("m^2/s", "diffusivity"),
    "d_c": ("m/s", "capture rate"),
    "eps_c": ("-", "stretch scale of release"),
    "eps_sigma": ("-", "stretch scale of fibre overlap"),
}


def _unknown_message(name: str) -> str:
    return f"unknown parameter {name!r}; known: {', '.join(PARAMETER_NAMES)}"


def parse_assignments(items: list[str] | tuple[str, ...]) -> dict[str, float]:
    """Parse ``["NAME=VALUE", ...]`` into a dict of floats.

    Raises
    ------
    ParameterError
        For a malformed item, an unknown name or a value that is not a number.
    """
    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name or not text.strip():
            raise ParameterError(f"malformed --param {item!r}; expected NAME=VALUE")
        if name not in PARAMETER_NAMES:
            raise ParameterError(_unknown_message(name))
        try:
            out[name] = float(text)
        except ValueError:
            raise ParameterError(
                f"parameter {name!r} must be a number, got {text.strip()!r}"
            ) from None
    return out
