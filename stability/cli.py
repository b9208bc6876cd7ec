"""The ``stability`` command: λ_lin, ω, the criteria, the dispersion relation and Fig 1B.

::

    stability report                       # readable summary at the paper's parameters
    stability lambda-lin --json            # machine-readable
    stability criteria --symbolic          # the derived expressions (sympy)
    stability dispersion --k 884,2000      # s_±(k), k in 1/m
    stability dispersion --plot disp.png   # ... and its picture
    stability phase-diagram -o figures/fig1b_phase_diagram.png

Every subcommand takes ``--param NAME=VALUE`` (repeatable, SI units),
``--coupling {local,integrated}`` and ``--json``.  Bad input is a one-line
error on stderr and exit status 2.  Heavy imports (sympy, scipy, matplotlib)
happen inside the subcommands so that start-up stays short; derived
expressions come from the disk cache of :mod:`stability.cache`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import textwrap
from typing import Any

from . import identities
from . import text as txt
from .api import Analysis
from .parameters import (
    PARAMETER_NAMES,
    PARAMETER_UNITS,
    ParameterError,
    Parameters,
    parse_assignments,
)
from .pipes import quiet_on_closed_pipe

__all__ = ["main"]

_PROG = "stability"


class UsageError(ValueError):
    """Bad command-line input other than a parameter; the message names it."""


# ----------------------------------------------------------------------
# Input
# ----------------------------------------------------------------------
def _inputs(args: argparse.Namespace):
    """``(parameters, model)`` from ``--scene``, ``--param`` and ``--coupling``."""
    given = parse_assignments(args.param)
    if args.scene is None:
        from .model import Model

        return Parameters.from_mapping(given), Model(coupling=args.coupling or "local")
    from .api import resolve

    try:
        return resolve(args.coupling, args.scene, **given)
    except ParameterError:
        raise
    except ValueError as exc:  # simulate's SceneError: the file or override and the key
        raise UsageError(str(exc)) from None


def parse_wavenumbers(items: list[str]) -> list[float]:
    """``["884", "1e3,2e3"]`` -> floats; each must be finite and positive."""
    out = []
    for item in items:
        for text in item.split(","):
            text = text.strip()
            if not text:
                raise UsageError(f"--k {item!r} has an empty value")
            try:
                value = float(text)
            except ValueError:
                raise UsageError(f"--k value {text!r} is not a number") from None
            if not math.isfinite(value) or value <= 0:
                raise UsageError(f"--k value {text!r} must be finite and positive (1/m)")
            out.append(value)
    return out


# ----------------------------------------------------------------------
# Shared output
# ----------------------------------------------------------------------
def _other(model):
    """``model`` with the other coupling, or ``None`` if its laws do not allow it
    (a variant's activation law is written in ``c`` or ``g``, one coupling's variable)."""
    from .laws import LawError
    from .model import Model

    other = "integrated" if model.coupling == "local" else "local"
    try:
        return Model(coupling=other, effects=model.effects, laws=model.laws)
    except LawError:
        return None


def _payload(params: Parameters, spectrum) -> dict[str, Any]:
    """The JSON every subcommand prints: the spectrum, the parameters.

    ``lambda_lin_m`` is null unless an oscillatory mode grows (``reason`` says
    why); ``lambda_lin_closed_form_m`` is the derived closed form wherever it
    is real.
    """
    return Analysis.from_spectrum(params, spectrum).to_dict()


def _analyse(params: Parameters, model):
    from .spectrum import analyse

    return analyse(params, model)


def _emit(args: argparse.Namespace, payload: dict[str, Any], lines: list[str]) -> None:
    if args.json:
        json.dump(payload, sys.stdout, indent=2, default=float)
        sys.stdout.write("\n")
    else:
        sys.stdout.write("\n".join(lines) + "\n")


# ----------------------------------------------------------------------
# Subcommands
# ----------------------------------------------------------------------
def cmd_report(args: argparse.Namespace, params: Parameters) -> int:
    model = args.model
    sp_ = _analyse(params, model)
    other_model = _other(model)
    other = None if other_model is None else _analyse(params, other_model)
    payload = _payload(params, sp_)
    if other is not None:
        payload["other_coupling"] = _payload(params, other)
    if not model.laws.is_paper:
        payload["laws"] = dict(model.laws.given)
        payload["constants"] = dict(model.laws.constants)
    default = Parameters()
    lines = [
        f"Active tube: linear stability of the uniform state ({model.coupling} coupling)",
        "",
        "Parameters (SI)",
    ]
    for name in PARAMETER_NAMES:
        value = getattr(params, name)
        mark = "" if value == getattr(default, name) else "   (changed)"
        unit, meaning = PARAMETER_UNITS[name]
        lines.append(f"  {name:<10}= {value:<12.6g} {unit:<6} {meaning}{mark}")
    if not model.laws.is_paper:
        lines += ["", "Model variant (laws that differ from the paper's)"]
        lines += txt.variant_lines(model, sp_)
    lines += ["", "Criteria (paper's closed form, and exact from the dispersion relation)"]
    lines += txt.criteria_lines(sp_, params, model)
    lines += ["", "Most unstable wavelength lambda_lin"] + txt.lambda_lines(sp_)
    lines += ["", "Fastest oscillatory mode"]
    if sp_.oscillatory:
        lines.append(f"  growth rate              {sp_.growth_rate_per_s:.4g} 1/s")
        lines.append(
            f"  omega                    {sp_.omega_rad_per_s:.4g} rad/s"
            f"  (closed form {txt.fmt(sp_.omega_closed_form_rad_per_s)})"
        )
        lines.append(f"  period                   {sp_.period_s:.4g} s")
    else:
        lines.append(f"  none: {sp_.reason}")
    lines += ["", "Stationary band (a positive real eigenvalue)", txt.band_lines(sp_, params)]
    if other is None:
        var = "c" if model.coupling == "local" else "g"
        lines += ["", "The other coupling: not derived; the variant's activation law is written"]
        lines += [f"  in {var}, the variable of the {model.coupling} coupling"]
        _emit(args, payload, lines)
        return 0
    name = "C = pi a^2 c, as printed" if other.coupling == "integrated" else "the local c"
    lines += ["", f"The other coupling ({other.coupling}: stress proportional to {name}) predicts"]
    lines += textwrap.wrap(
        txt.verdict(other, params), 96, initial_indent="  ", subsequent_indent="  "
    )
    if model.coupling == "integrated":
        lines.append("  The local coupling is the one that reproduces the paper's closed forms.")
    elif not other.oscillatory:
        lines.append(
            "  It does not reproduce the paper's lambda_lin and omega; the local coupling does."
        )
    _emit(args, payload, lines)
    return 0


def cmd_lambda_lin(args: argparse.Namespace, params: Parameters) -> int:
    sp_ = _analyse(params, args.model)
    payload = _payload(params, sp_)
    lines = [f"lambda_lin ({args.model.coupling} coupling)"] + txt.lambda_lines(sp_)
    if sp_.oscillatory:
        lines.append(
            f"  growth rate {sp_.growth_rate_per_s:.4g} 1/s, omega {sp_.omega_rad_per_s:.4g}"
            f" rad/s, period {sp_.period_s:.4g} s"
        )
    if args.symbolic:
        exprs = identities.lambda_lin_expressions(args.model)
        payload["symbolic"] = _symbolic_payload(exprs)
        lines += _symbolic_lines(exprs)
    _emit(args, payload, lines)
    return 0


def cmd_criteria(args: argparse.Namespace, params: Parameters) -> int:
    sp_ = _analyse(params, args.model)
    payload = _payload(params, sp_)
    lines = [f"Criteria ({args.model.coupling} coupling)"] + txt.criteria_lines(
        sp_, params, args.model
    )
    if args.symbolic:
        exprs = identities.criteria_expressions(args.model)
        payload["symbolic"] = _symbolic_payload(exprs)
        lines += _symbolic_lines(exprs)
    _emit(args, payload, lines)
    return 0


def cmd_dispersion(args: argparse.Namespace, params: Parameters) -> int:
    import numpy as np

    ks = parse_wavenumbers(args.k) if args.k else list(np.geomspace(1e-3, 10, 13) / params.a)
    from .spectrum import eigenvalues

    sp_ = _analyse(params, args.model)
    s = eigenvalues(params, np.array(ks), args.model)
    payload = _payload(params, sp_)
    payload["k_per_m"] = [float(v) for v in ks]
    payload["wavelength_m"] = [2 * math.pi / v for v in ks]
    payload["s_real"] = [[float(s[0, i].real), float(s[1, i].real)] for i in range(len(ks))]
    payload["s_imag"] = [[float(s[0, i].imag), float(s[1, i].imag)] for i in range(len(ks))]
    lines = [
        f"Dispersion relation s_+-(k) ({args.model.coupling} coupling); s in 1/s",
        f"  {'k [1/m]':>11} {'lambda [mm]':>12} {'Re s+':>12} {'Im s+':>12}"
        f" {'Re s-':>12} {'Im s-':>12}",
    ]
    for i, kv in enumerate(ks):
        lines.append(
            f"  {kv:>11.5g} {2e3 * math.pi / kv:>12.5g} {s[0, i].real:>12.4e}"
            f" {s[0, i].imag:>12.4e} {s[1, i].real:>12.4e} {s[1, i].imag:>12.4e}"
        )
    if args.plot:
        payload["plot"] = str(_plot_dispersion(args.plot, params, args.model, args.k))
        lines.append(f"wrote {args.plot}")
    _emit(args, payload, lines)
    return 0


def _plot_dispersion(path: str, params: Parameters, model, given: list[str]):
    """Draw s_+-(k) at the given wavenumbers, or on a fine grid, to ``path``."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    from .dispersion_plot import DEFAULT_KA, draw_dispersion
    from .figure_io import save_figure
    from .spectrum import eigenvalues

    ks = np.array(parse_wavenumbers(given)) if given else DEFAULT_KA / params.a
    s = eigenvalues(params, ks, model).T
    analysis = Analysis.from_spectrum(params, _analyse(params, model))
    try:
        return save_figure(draw_dispersion(ks, s, analysis), path)
    except ValueError as exc:
        raise UsageError(f"--plot {exc}") from None


def cmd_phase_diagram(args: argparse.Namespace, params: Parameters) -> int:
    if args.n is not None and args.n < 2:
        raise UsageError(f"--n {args.n} must be at least 2")
    if not args.output.lower().endswith((".png", ".pdf")):
        raise UsageError(f"--output {args.output!r} must end in .png or .pdf")
    from .phase_diagram import phase_diagram

    try:
        diagram, paths = phase_diagram(args.output, params, args.model, quick=args.quick, n=args.n)
    except OSError as exc:
        raise UsageError(f"cannot write {args.output!r}: {exc.strerror or exc}") from None
    payload = _payload(params, _analyse(params, args.model))
    payload.update(
        files=[str(p) for p in paths],
        seconds=diagram.seconds,
        counts=diagram.counts(),
        grid=list(diagram.region.shape),
        paper_point=list(diagram.paper_point),
    )
    lines = [
        f"wrote {', '.join(str(p) for p in paths)} in {diagram.seconds:.2f} s",
        "  grid points: " + ", ".join(f"{k} {v}" for k, v in diagram.counts().items()),
    ]
    _emit(args, payload, lines)
    return 0


# ----------------------------------------------------------------------
# Symbolic output
# ----------------------------------------------------------------------
def _symbolic_payload(exprs: dict) -> dict[str, Any]:
    import sympy as sp

    out: dict[str, Any] = {
        name: None if e is None else {"latex": sp.latex(e), "sympy": sp.sstr(e)}
        for name, e in exprs.items()
    }
    out["symbols"] = {str(symbol): meaning for symbol, meaning in symbol_legend(exprs).items()}
    return out


def _symbolic_lines(exprs: dict) -> list[str]:
    import sympy as sp

    lines = [""]
    for name, e in exprs.items():
        lines.append(f"{name}:")
        body = "  (does not exist for this model)" if e is None else sp.pretty(e, num_columns=100)
        lines += ["  " + row for row in body.splitlines()] + [""]
    lines.append("where")
    for symbol, meaning in symbol_legend(exprs).items():
        lines.append(f"  {sp.pretty(symbol):<6} {meaning}")
    return lines


def symbol_legend(exprs: dict) -> dict:
    """Each symbol of ``exprs``, with what it stands for (name, unit, option)."""
    from .model import SYMBOLS

    names = {symbol: name for name, symbol in SYMBOLS.items()}
    used = set().union(*(e.free_symbols for e in exprs.values() if e is not None))
    out = {}
    for symbol in sorted(used, key=str):
        if symbol in names:
            unit, meaning = PARAMETER_UNITS[names[symbol]]
            text = f"{meaning} [{unit}] (--param {names[symbol]})"
        elif str(symbol) == "A":
            text = "sigma0/eps_sigma - E [Pa], the net destabilising stress (> 0 for instability)"
        else:
            text = str(symbol)
        out[symbol] = text
    return out


# ----------------------------------------------------------------------
# Parser
# ----------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``stability``."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help=f"set a parameter (SI), repeatable; names: {', '.join(PARAMETER_NAMES)}",
    )
    common.add_argument(
        "--coupling",
        choices=("local", "integrated"),
        default=None,
        help="contractile stress proportional to the local c (default, reproduces"
        " the paper's closed forms) or to the integrated C (as printed)",
    )
    common.add_argument(
        "--scene",
        metavar="SCENE",
        help="take parameters, coupling, effects and model laws ([model.laws]) from a"
        " scene file or a shipped scene (simulate scenes); --param and --coupling override it",
    )
    common.add_argument("--json", action="store_true", help="machine-readable output")

    parser = argparse.ArgumentParser(
        prog=_PROG, description="Linear stability of the active tube (Julien & Alim, PNAS 2018)."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sub.add_parser("report", parents=[common], help="readable summary").set_defaults(run=cmd_report)
    for name, run, what in (
        ("lambda-lin", cmd_lambda_lin, "the most unstable wavelength"),
        ("criteria", cmd_criteria, "the instability and oscillation criteria"),
    ):
        p = sub.add_parser(name, parents=[common], help=what)
        p.add_argument(
            "--symbolic", action="store_true", help="also print the derived sympy expressions"
        )
        p.set_defaults(run=run)
    p = sub.add_parser("dispersion", parents=[common], help="the eigenvalues s_+-(k)")
    p.add_argument(
        "--k",
        action="append",
        default=[],
        metavar="K",
        help="wavenumber in 1/m; repeatable or a comma list (default: a log grid)",
    )
    p.add_argument(
        "--plot",
        metavar="FILE",
        help="also draw Re s and Im s against k to FILE (.png, .pdf, .svg, ...),"
        " lambda_lin and the stationary band marked",
    )
    p.set_defaults(run=cmd_dispersion)
    p = sub.add_parser("phase-diagram", parents=[common], help="Fig 1B (PNG and PDF)")
    p.add_argument(
        "-o",
        "--output",
        default="figures/fig1b_phase_diagram.png",
        help="output path; the other of .png/.pdf is written beside it",
    )
    p.add_argument("--quick", action="store_true", help="a coarse 40x40 grid")
    p.add_argument("--n", type=int, default=None, help="grid points per axis (default 150)")
    p.set_defaults(run=cmd_phase_diagram)
    from .network.cli import add_parser as add_network_parser

    add_network_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``stability``; returns the exit status (2 for bad input, 141 when the
    output's reader has gone: :mod:`stability.pipes`)."""
    return quiet_on_closed_pipe(lambda: _main(argv))


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    try:
        params, args.model = _inputs(args)
        import numpy as np

        with np.errstate(over="raise"):
            return args.run(args, params)
    except (ParameterError, UsageError) as exc:
        message = str(exc)
    except (FloatingPointError, OverflowError) as exc:
        message = (
            f"the --param values overflow floating point in the dispersion relation ({exc});"
            " use physically sized values"
        )
    print(f"{_PROG}: error: {message}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
