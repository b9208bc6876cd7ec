"""``stability network SCENE``: the linear modes of a network scene.

::

    stability network star.toml              # the leading modes, the short-wave band
    stability network star.toml --json       # {"modes": [{"growth": ..., "omega": ...}, ...], ...}
    stability network star.toml --count 20

The scene is read by ``simulate``'s scene loader (imported here only); what
follows is :func:`report`, a plain function of the network, the parameters and
the model.  Bad input is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

__all__ = ["add_parser", "read_scene", "report"]

DEFAULT_COUNT = 10


def add_parser(subparsers) -> None:
    """Add the ``network`` subcommand to ``stability``'s subparsers."""
    p = subparsers.add_parser(
        "network",
        help="the linear modes of a network scene",
        description="The fastest-growing long-wave modes of a network of tubes (exact "
        "linear theory), the short-wave band of its edges, and how its ends are treated.",
    )
    p.add_argument("scene_file", metavar="SCENE", help="a scene file with a [network] section")
    p.add_argument(
        "--count",
        type=int,
        default=DEFAULT_COUNT,
        help=f"how many modes, fastest first (default {DEFAULT_COUNT})",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    # stability's common options do not apply: the scene holds parameters and model
    p.set_defaults(run=command, param=[], scene=None, coupling=None)


def command(args: argparse.Namespace, params) -> int:
    """Run the subcommand (``params``, stability's defaults, are unused: the scene's
    parameters are analysed).  Bad input: one line on stderr, exit status 2 (said
    here, not by raising ``stability.cli``'s error: under ``python -m stability.cli``
    that module is ``__main__`` and a second import would define another class)."""
    try:
        if args.count < 1:
            raise ValueError(f"--count must be at least 1, got {args.count}")
        network, parameters, model = read_scene(args.scene_file)
        payload, lines = report(network, parameters, model, count=args.count)
    except ValueError as exc:  # SceneError, NetworkError, ParameterError, LawError
        print(f"stability: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    text = json.dumps(payload, indent=2) if args.json else "\n".join(lines)
    try:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
    except BrokenPipeError:  # `| head`: the reader has what it wanted
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115  (no flush error at exit)
    return 0


def read_scene(path: str):
    """``(network, parameters, model)`` of a network scene file.

    Raises
    ------
    ValueError
        If the file is not a valid scene, or has no network.
    """
    from simulate.scenes.reading import load_scene

    scene = load_scene(path)
    network = getattr(scene, "network", None)
    if network is None:
        raise ValueError(f"{path}: not a network scene (it has no [network] section)")
    return network, scene.parameters, scene.model


def report(network, parameters, model, *, count: int = DEFAULT_COUNT) -> tuple[dict, list[str]]:
    """The JSON payload and the text lines of ``stability network``.

    ``payload["modes"]`` lists the long-wave modes, fastest first: ``growth``
    [1/s], ``omega`` [rad/s], ``period_s``, ``edges`` (the edges holding at
    least 1 % of the mode: index, name, share, largest first) and ``residual``.
    """
    from .bands import short_wave_bands
    from .modes import network_modes

    modes = network_modes(network, params=parameters, model=model, count=count)
    bands = short_wave_bands(network, parameters, model)
    flow = [str(network.nodes[i]) for i in network.nodes_of_kind("flow")]
    payload = {
        "modes": [
            {
                "growth": m.growth_per_s,
                "omega": m.omega_rad_per_s,
                "period_s": m.period_s,
                "edges": [
                    {"edge": e, "name": network.edge_name(e), "share": share}
                    for e, share in m.main_edges(0.01)
                ],
                "residual": m.residual,
            }
            for m in modes
        ],
        "short_wave_band": [
            {
                "radius_m": b.radius_m,
                "edges": list(b.edges),
                "lambda_below_m": b.lambda_below_m,
                "growth_limit_per_s": b.growth_limit_per_s,
                "stationary_bands_m": [list(x) for x in b.stationary_bands_m],
            }
            for b in bands
        ],
        "flow_ends": {"nodes": flow, "treated_as": "sealed"},
        "network": {
            "edges": network.n_edges,
            "nodes": network.n_nodes,
            "total_length_m": network.total_length_m,
        },
        "coupling": model.coupling,
    }
    lines = [
        f"Network: {network.n_edges} edges, {network.n_nodes} nodes, total length "
        f"{network.total_length_m * 1e3:.4g} mm ({model.coupling} coupling)",
        "",
        "Long-wave modes (the oscillatory branch), fastest first",
    ]
    if modes:
        lines.append(
            f"  {'#':>3} {'growth [1/s]':>13} {'omega [rad/s]':>14} {'period [s]':>11}"
            "   lives on (share of the mode)"
        )
        for j, m in enumerate(modes, 1):
            where = ", ".join(f"{network.edge_name(e)} {share:.0%}" for e, share in m.main_edges())
            lines.append(
                f"  {j:>3} {m.growth_per_s:>13.5g} {m.omega_rad_per_s:>14.5g}"
                f" {m.period_s:>11.5g}   {where}"
            )
    else:
        lines.append("  none: the tube's dispersion relation has no complex pair at these radii")
    lines += ["", "Short-wave band (a real growth rate > 0 at a few radii, beyond lubrication)"]
    for b in bands:
        names = _edge_list(network, b.edges)
        if b.lambda_below_m is None:
            lines.append(f"  radius {b.radius_m * 1e6:.4g} um ({names}): none reaching k -> oo")
        else:
            lines.append(
                f"  radius {b.radius_m * 1e6:.4g} um ({names}): lambda < "
                f"{b.lambda_below_m * 1e3:.5g} mm; Re s -> {b.growth_limit_per_s:.4g} 1/s"
                " as k -> oo"
            )
    lines.append("")
    if flow:
        lines.append(
            f"Flow ends ({', '.join(flow)}) are treated as sealed: the linear theory is about the"
            " uniform state, without imposed flux (J = 0)"
        )
    else:
        lines.append("Flow ends: none")
    return payload, lines


def _edge_list(network, edges, most: int = 6) -> str:
    names = [network.edge_name(e) for e in edges[:most]]
    more = len(edges) - most
    if more > 0:
        names.append(f"and {more} more")
    word = "edge" if len(edges) == 1 else "edges"
    return f"{word} {', '.join(names)}"
