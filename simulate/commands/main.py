"""The ``simulate`` command: run a scene and summarise it.

::

    simulate run SCENE [-o PATH] [--force] [--set SECTION.KEY=VALUE ...] [--json] [--quiet]
    simulate scenes
    simulate ensemble | sweep | travelling-wave ...   (see --help of each)

``SCENE`` is a TOML file or the name of a shipped scene (``simulate scenes``
lists them).  Exit status: 0 on success, 2 for bad input (a one-line message
naming the culprit), 1 when a run fails (what it had computed is written), 141
when the reader of the output has gone (``| head -1``: quietly, as Unix tools).

The output is checked before the run starts: an ``-o`` that cannot be
written is bad input, and so is an existing file unless ``--force`` is given
(a run never writes over the ``[initial] state`` it starts from, even then).
It is written atomically (a ``.part`` file beside it, then renamed; without
``--force`` linked into place, so that a file that appeared during the run is
not replaced either).  Should writing still fail at the end (the disk filled, the
folder went away), the result is saved in the working directory or the
temporary directory instead, and the one-line message says where.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import functools
import importlib
import json
import os
import signal
import sys
import tempfile
from pathlib import Path

from simulate.scenes.overrides import add_override_arguments

__all__ = ["main", "COMMANDS"]

#: Subcommands that live in their own modules: ``name -> (module, help)``.  Each
#: module has ``configure(parser)`` (adds its arguments) and ``main(args) -> int``;
#: it is imported only when its command runs.
COMMANDS: dict[str, tuple[str, str]] = {
    "ensemble": ("simulate.runs.ensemble", "many independent runs of one scene (seeds)"),
    "sweep": ("simulate.runs.sweep", "runs over a grid of scene values"),
    "travelling-wave": ("simulate.commands.travelling", "travelling waves in L or a parameter"),
    "plot": ("simulate.plots.run", "draw a run file or an ensemble/sweep directory"),
}


def _parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; only ``command``'s module (if any) is imported."""
    p = argparse.ArgumentParser(
        prog="simulate", description=__doc__.split("\n\n")[0].replace("``", "")
    )
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one scene")
    r.add_argument("scene", help="a scene file, or the name of a shipped scene")
    r.add_argument(
        "-o", "--output", help="the .npz to write (default: beside the scene, or ./NAME.npz)"
    )
    r.add_argument("--force", action="store_true", help="replace the output file if it exists")
    add_override_arguments(r)
    r.add_argument("--json", action="store_true", help="print the summary as JSON")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    sc = sub.add_parser("scenes", help="list the shipped scenes, or every scene key")
    sc.add_argument(
        "--keys",
        action="store_true",
        help="print every scene key with its type, unit, default and meaning (docs/scenes.md)",
    )
    for name, (module, text) in COMMANDS.items():
        q = sub.add_parser(name, help=text)
        q.set_defaults(module=module)
        if name == command:
            try:
                importlib.import_module(module).configure(q)
            except ModuleNotFoundError:
                pass
    return p


class OutputError(ValueError):
    """The output cannot be written (one line naming the path)."""


def _output_path(scene, given: str | None) -> Path:
    if given:
        path = Path(given)
        if path.is_dir():
            raise OutputError(f"-o {given}: is a directory; give the .npz file to write")
        # numpy's savez appends .npz to any other name: write there, and say so
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")
    src = Path(scene.source)
    if src.suffix == ".toml" and src.exists() and src.parent.name != "scenes":
        return src.with_suffix(".npz")
    return Path.cwd() / f"{scene.name}.npz"


def refuse_existing(path: Path, *, force: bool, state: str | None = None) -> None:
    """Refuse, before any work, to replace an existing ``path`` without ``force``,
    and always to write over ``state``, the saved run a run starts from.

    Raises
    ------
    OutputError
        One line naming the file and the option.
    """
    if state is not None and _same_file(path, Path(state)):
        raise OutputError(
            f"-o {path}: is this run's [initial] state; write the continued run to another file"
        )
    if path.exists() and not force:
        raise OutputError(f"-o {path}: exists; pass --force to replace it, or give another -o")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist
        return a.resolve() == b.resolve()


def check_writable(path: Path) -> None:
    """Refuse, before any work, an output that cannot be written.

    The folder need not exist (it is made at the end), but its nearest
    existing ancestor must be a folder this process may write in; an existing
    folder is tried with a real file, which also catches read-only mounts.

    Raises
    ------
    OutputError
        Naming the part of ``path`` that is in the way.
    """
    if path.is_dir():
        raise OutputError(f"-o {path}: is a directory")
    parent = path.parent
    while not parent.exists():
        if parent == parent.parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"-o {path}: {parent} is a file, not a directory")
    if parent != path.parent:
        if not os.access(parent, os.W_OK | os.X_OK):
            raise OutputError(f"-o {path}: cannot create folders in {parent}")
        return
    try:
        with tempfile.TemporaryFile(dir=parent, prefix=".simulate-probe-"):
            pass
    except OSError as exc:
        raise OutputError(f"-o {path}: cannot write in {parent} ({_text(exc)})") from None


def save_result(result, path: Path, *, overwrite: bool = True) -> Path:
    """Write ``result`` to ``path`` atomically (its folder made if missing).

    Without ``overwrite`` an existing ``path`` is never replaced, not even one
    that appeared while the run computed: the finished file is hard-linked
    into place, which fails with :class:`FileExistsError` if the name exists.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part.npz")  # .npz: numpy keeps the name
    try:
        result.save(tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        if overwrite:
            os.replace(tmp, path)
        else:
            _link_new(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return path


def _link_new(tmp: Path, path: Path) -> None:
    """Move ``tmp`` to the new name ``path``; FileExistsError if it is taken."""
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise
    except OSError:  # a file system without hard links: check, then rename
        if path.exists():
            raise FileExistsError(errno.EEXIST, "File exists", str(path)) from None
        os.replace(tmp, path)
        return
    tmp.unlink()


def save_elsewhere(result, name: str) -> Path | None:
    """Save ``result`` as a new file in the working or the temporary directory
    (the first that takes it); None if neither does."""
    for folder in (Path.cwd(), Path(tempfile.gettempdir())):
        try:
            fd, where = tempfile.mkstemp(prefix=f"{name}-", suffix=".npz", dir=folder)
            os.close(fd)
            return save_result(result, Path(where))
        except OSError:
            continue
    return None


def _text(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _print_summary(summary: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary, indent=2))
        return
    for key, value in summary.items():
        if key == "pattern" and value is None:
            value = "none (the Fig 3 classes are for periodic tubes)"
        elif key == "work":
            value = ", ".join(
                f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in value.items()
            )
        print(f"{key:>28}: {value}")


def _interrupt(stop, signum, frame):
    # the flag stops the engine at its chunk's end even where the exception below
    # is raised inside a finalizer, which prints and drops it
    stop.set()
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Run ``simulate``; the exit status of the module docstring (141 when the
    output's reader has gone: :mod:`stability.pipes`)."""
    from stability.pipes import quiet_on_closed_pipe

    return quiet_on_closed_pipe(lambda: _main(argv))


def _main(argv: list[str] | None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser(argv[0] if argv else None).parse_args(argv)
    from simulate.scenes.reading import SceneError, load_scene, shipped_scenes

    if getattr(args, "module", None):
        try:
            module = importlib.import_module(args.module)
        except ModuleNotFoundError:
            print(f"simulate: error: {args.command} is not built yet", file=sys.stderr)
            return 2
        return int(module.main(args))

    if args.command == "scenes":
        if args.keys:
            from simulate.scenes.keys import reference

            print(reference(), end="")
        else:
            print("\n".join(shipped_scenes()))
        return 0
    try:
        scene = load_scene(args.scene, args.overrides)
    except SceneError as exc:
        print(f"simulate: error: {exc}", file=sys.stderr)
        return 2
    for note in scene.notes:
        print(f"simulate: note: {note}", file=sys.stderr)
    if scene.resolution_warning:
        print(f"simulate: warning: {scene.resolution_warning}", file=sys.stderr)
    from simulate.runs.runner import RunFailed, run
    from simulate.scenes.initial import InitialStateError

    try:
        out = _output_path(scene, args.output)
        check_writable(out)
        refuse_existing(out, force=args.force, state=scene.initial.state)
    except OutputError as exc:
        print(f"simulate: error: {exc}", file=sys.stderr)
        return 2
    failure = None
    # Ctrl-C and SIGTERM (a cluster's time limit): the engine stops at the end of
    # its chunk and the run keeps what it had computed (status "interrupted")
    from simulate.engine.integrate import STOP

    STOP.clear()  # an earlier interrupted run in this process (main() called in-process)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, functools.partial(_interrupt, STOP))
    try:
        result = run(scene, progress=not args.quiet)
    except InitialStateError as exc:
        print(f"simulate: error: {Path(scene.source).name}: {exc}", file=sys.stderr)
        return 2
    except RunFailed as exc:
        result, failure = exc.result, exc
    except KeyboardInterrupt:  # pragma: no cover - before the engine started
        print("simulate: interrupted before the run started; nothing written", file=sys.stderr)
        return 130
    saved = _save(result, out, scene.name, overwrite=args.force)
    if result.status == "interrupted":
        where = f"wrote what it had computed to {saved}" if saved else "could not save it"
        hint = f"; continue it with --set 'initial.state=\"{saved}\"'" if saved else ""
        print(f"simulate: {result.message}; {where}{hint}", file=sys.stderr)
        return 130
    if failure is not None:
        where = f"wrote what it had computed to {saved}" if saved else "could not save it"
        print(f"simulate: run failed: {failure}; {where}", file=sys.stderr)
    if saved is None:
        return 1
    summary = result.summary()
    summary["output"] = str(saved)
    _print_summary(summary, args.json)
    return 0 if failure is None and saved == out else 1


def _save(result, out: Path, name: str, *, overwrite: bool) -> Path | None:
    """Save ``result`` to ``out``, or if that fails (one line on stderr) to a
    new file where it can be found; the path written, None if none was."""
    try:
        return save_result(result, out, overwrite=overwrite)
    except OSError as exc:
        elsewhere = save_elsewhere(result, name)
        where = f"saved it to {elsewhere} instead" if elsewhere else "could not save it anywhere"
        print(
            f"simulate: error: cannot write {out}: {_text(exc)}; the run is done, {where}",
            file=sys.stderr,
        )
        return elsewhere


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
