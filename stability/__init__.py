"""Linear stability of the active tube of Julien & Alim (PNAS 2018).

The Python API, with the parameters as keywords (SI units, the paper's values
by default)::

    import stability

    r = stability.analyse(mu=2e-3)            # what `stability lambda-lin --json` prints
    r.lambda_lin_m, r.period_s, r.to_dict()
    s = stability.dispersion([884.0, 2e3])    # s_+-(k), shape (len(k), 2), 1/s
    d = stability.compute_phase_diagram(quick=True)
    d.counts(); d.plot("fig1b.png")           # Fig 1B: its data, and its picture
    modes = stability.network_modes(network)  # a network's long-wave modes (stability.network)

Each also takes ``coupling="integrated"`` and ``scene="my_scene.toml"``.
The modules below hold the work: :mod:`stability.model` (the equations in
sympy), :mod:`stability.linear`, :mod:`stability.closed_forms`,
:mod:`stability.spectrum`, :mod:`stability.phase_diagram`, :mod:`stability.cli`.
"""

# Keep this import light: no matplotlib or scipy here (``stability report`` and
# every ``simulate`` command import this package first).
from .api import Analysis, analyse, compute_phase_diagram, dispersion
from .model import Model
from .parameters import PARAMETER_NAMES, ParameterError, Parameters
from .phase_diagram import PhaseDiagram

__all__ = [
    "PARAMETER_NAMES",
    "Analysis",
    "Model",
    "NetworkMode",
    "ParameterError",
    "Parameters",
    "PhaseDiagram",
    "analyse",
    "compute_phase_diagram",
    "dispersion",
    "network_modes",
]


def __getattr__(name: str):
    # The network spectrum imports scipy: loaded when first asked for (PEP 562).
    if name in ("network_modes", "NetworkMode"):
        from . import network

        return getattr(network, name)
    raise AttributeError(f"module 'stability' has no attribute {name!r}")
