"""The ``simulate`` command: run a scene and summarise it.

::

    simulate run SCENE [-o PATH] [--set SECTION.KEY=VALUE ...] [--json] [--quiet]
    simulate scenes
    simulate ensemble | sweep | travelling-wave ...   (see --help of each)

``SCENE`` is a TOML file or the name of a shipped scene (``simulate scenes``
lists them).  Exit status: 0 on success, 2 for bad input (a one-line message
naming the culprit), 1 when a run fails (what it had computed is written).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

__all__ = ["main", "COMMANDS"]

#: Subcommands that live in their own modules: ``name -> (module, help)``.  Each
#: module has ``configure(parser)`` (adds its arguments) and ``main(args) -> int``;
#: it is imported only when its command runs.
COMMANDS: dict[str, tuple[str, str]] = {
    "ensemble": ("simulate.ensemble", "many independent runs of one scene (seeds)"),
    "sweep": ("simulate.sweep", "runs over a grid of scene values"),
    "travelling-wave": ("simulate.travelling", "travelling waves continued in tube length"),
    "plot": ("simulate.plot", "draw a run file or an ensemble/sweep directory"),
}


def _parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; only ``command``'s module (if any) is imported."""
    p = argparse.ArgumentParser(prog="simulate", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one scene")
    r.add_argument("scene", help="a scene file, or the name of a shipped scene")
    r.add_argument(
        "-o", "--output", help="the .npz to write (default: beside the scene, or ./NAME.npz)"
    )
    r.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE"
    )
    r.add_argument("--json", action="store_true", help="print the summary as JSON")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    sub.add_parser("scenes", help="list the shipped scenes")
    for name, (module, text) in COMMANDS.items():
        q = sub.add_parser(name, help=text)
        q.set_defaults(module=module)
        if name == command:
            try:
                importlib.import_module(module).configure(q)
            except ModuleNotFoundError:
                pass
    return p


def _output_path(scene, given: str | None) -> Path:
    if given:
        return Path(given)
    src = Path(scene.source)
    if src.suffix == ".toml" and src.exists() and src.parent.name != "scenes":
        return src.with_suffix(".npz")
    return Path.cwd() / f"{scene.name}.npz"


def _print_summary(summary: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary, indent=2))
        return
    for key, value in summary.items():
        if key == "work":
            value = ", ".join(
                f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in value.items()
            )
        print(f"{key:>28}: {value}")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser(argv[0] if argv else None).parse_args(argv)
    from .scene import SceneError, load_scene, shipped_scenes

    if getattr(args, "module", None):
        try:
            module = importlib.import_module(args.module)
        except ModuleNotFoundError:
            print(f"simulate: error: {args.command} is not built yet", file=sys.stderr)
            return 2
        return int(module.main(args))

    if args.command == "scenes":
        print("\n".join(shipped_scenes()))
        return 0
    try:
        scene = load_scene(args.scene, args.overrides)
    except SceneError as exc:
        print(f"simulate: error: {exc}", file=sys.stderr)
        return 2
    from .initial import InitialStateError
    from .run import RunFailed, run

    out = _output_path(scene, args.output)
    try:
        result = run(scene, progress=not args.quiet)
        code = 0
    except InitialStateError as exc:
        print(f"simulate: error: {Path(scene.source).name}: {exc}", file=sys.stderr)
        return 2
    except RunFailed as exc:
        result = exc.result
        print(f"simulate: run failed: {exc}; wrote what it had computed to {out}", file=sys.stderr)
        code = 1
    except KeyboardInterrupt:  # pragma: no cover - interactive
        print("simulate: interrupted", file=sys.stderr)
        return 130
    result.save(out)
    summary = result.summary()
    summary["output"] = str(out)
    _print_summary(summary, args.json)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
