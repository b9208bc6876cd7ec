"""The command ``simulate travelling-wave``: the branch, L_lim, the k-wave bands.

``simulate travelling-wave [SCENE] --lengths A:B [--waves 1,2,3] --json``
continues the one-wave branch over ``A:B`` λ_lin (from a start-up run at
``max(A, 1)`` λ_lin, down to ``A`` first when ``A < 1``), bisects its loss of
stability and, for each ``K`` of ``--waves``, the band of wave sizes where
the K-wave state (the wave of length ``L/K`` repeated) is stable in a tube of
length ``L`` (:mod:`simulate.travelling.multiwave`).

``simulate travelling-wave [SCENE] --vary parameters.NAME=A:B [--length X] --json``
continues it instead in the parameter ``NAME`` from ``A`` (a start-up run there)
towards ``B`` at the fixed length ``X`` λ_lin (of the scene as given; default its
``[tube]`` length), to its end if it ends before ``B``, and reports the end against
the values where the tube's uniform state turns neutral, mode by mode
(:mod:`simulate.travelling.parameter_continuation`).  Bad input: one line on stderr
and exit 2; a failure (no convergence): exit 1.
"""

from __future__ import annotations

import math
import sys

from simulate.scenes.overrides import add_override_arguments

__all__ = ["configure", "main"]


def configure(parser) -> None:
    """Arguments of ``simulate travelling-wave``."""
    parser.description = (
        "Continue the one-wave travelling-wave branch of a periodic tube in length, with its "
        "stability; report where it loses stability (L_lim), where it ends, and the bands of "
        "wave size where K-wave states are stable (--waves); or, with --vary, continue it in "
        "a parameter at a fixed length and report where it ends against the tube's linear onset."
    )
    parser.add_argument(
        "scene", nargs="?", default="fig3", help="scene for parameters and numerics (fig3)"
    )
    add_override_arguments(parser)
    parser.add_argument(
        "--lengths",
        default=None,
        metavar="A:B",
        help="lengths in lambda_lin (1:10); A < 1 also follows the branch down to A",
    )
    parser.add_argument(
        "--vary",
        default=None,
        metavar="parameters.NAME=A:B",
        help="continue in this parameter from A towards B at a fixed length instead "
        "(e.g. parameters.eps_sigma=2:2.6, which moves the paper's alpha through 1)",
    )
    parser.add_argument(
        "--length",
        type=float,
        default=None,
        metavar="X",
        help="with --vary: the tube length in lambda_lin (default: the scene's)",
    )
    parser.add_argument(
        "--waves",
        default=None,
        metavar="K[,K...]",
        help="also the stability bands of these K-wave states (e.g. 1,2,3; 24 ~ a long tube)",
    )
    parser.add_argument(
        "--points-per-lambda", type=int, default=None, metavar="N", help="grid (64; 32 --quick)"
    )
    parser.add_argument(
        "--start-periods", type=float, default=20.0, help="start-up run, linear periods (20)"
    )
    parser.add_argument(
        "--bisect-tol",
        type=float,
        default=1e-4,
        metavar="TOL",
        help="L_lim bracket, lambda_lin (1e-4)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="coarse grid (32 points per lambda_lin)"
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("-o", "--output", help="also write the JSON result to this file")
    parser.add_argument("--force", action="store_true", help="replace -o if it exists")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


class _BadInput(ValueError):
    pass


def _lengths(text: str) -> tuple[float, float]:
    try:
        a, b = (float(x) for x in text.split(":"))
    except ValueError:
        raise _BadInput(f"--lengths must be A:B in lambda_lin, got {text!r}") from None
    if not (0 < a < b and math.isfinite(b)):
        raise _BadInput(f"--lengths needs 0 < A < B, got {text!r}")
    return a, b


def _waves(text: str | None) -> list[int]:
    if text is None:
        return []
    try:
        ks = [int(x) for x in text.split(",")]
    except ValueError:
        raise _BadInput(f"--waves must be positive integers K[,K...], got {text!r}") from None
    if not ks or min(ks) < 1 or max(ks) > 64:
        raise _BadInput(f"--waves needs integers from 1 to 64, got {text!r}")
    return sorted(set(ks))


def _vary(text: str) -> tuple[str, float, float]:
    """``parameters.NAME=A:B`` as ``(NAME, A, B)``."""
    from stability.parameters import PARAMETER_NAMES

    key, sep, spec = (part.strip() for part in text.partition("="))
    section, dot, name = key.partition(".")
    if not (sep and dot) or section != "parameters" or name not in PARAMETER_NAMES:
        raise _BadInput(
            f"--vary {text!r}: expected parameters.NAME=A:B with NAME one of "
            f"{', '.join(PARAMETER_NAMES)}"
        )
    try:
        a, b = (float(x) for x in spec.split(":"))
    except ValueError:
        raise _BadInput(f"--vary {text!r}: A:B must be two numbers") from None
    if not (math.isfinite(a) and math.isfinite(b)) or a == b:
        raise _BadInput(f"--vary {text!r}: needs finite A != B")
    return name, a, b


def _points_per_lambda(args) -> int:
    """``--points-per-lambda`` (64, 32 with ``--quick``); ``--start-periods`` checked too."""
    ppl = args.points_per_lambda or (32 if args.quick else 64)
    if ppl < 16:
        raise _BadInput(f"--points-per-lambda must be at least 16, got {ppl}")
    if not args.start_periods > 0:
        raise _BadInput(f"--start-periods must be positive, got {args.start_periods}")
    return ppl


def _periodic_scene(name, overrides):
    """The scene, refused in one line unless it is a periodic tube with a lambda_lin."""
    from simulate.scenes.reading import load_scene

    scene = load_scene(name, overrides)
    for note in scene.notes:
        print(f"simulate travelling-wave: note: {note}", file=sys.stderr)
    if scene.network is not None:
        raise _BadInput(f"{scene.name}: travelling waves are a tube's; this scene is a network")
    if scene.tube.boundary != "periodic":
        raise _BadInput(
            f'{scene.name}: travelling waves need [tube] boundary = "periodic", '
            f"got {scene.tube.boundary!r}"
        )
    if scene.lambda_lin_m is None:
        raise _BadInput(
            f"{scene.name}: the uniform state has no oscillatory instability (no lambda_lin)"
        )
    return scene


def _check_output(args) -> None:
    """Refuse, before any work, an ``-o`` that cannot be written or that exists
    (without ``--force``)."""
    from pathlib import Path

    from simulate.commands.main import OutputError, check_writable, refuse_existing

    if args.output is None:
        return
    try:
        check_writable(Path(args.output))
        refuse_existing(Path(args.output), force=args.force)
    except OutputError as exc:
        raise _BadInput(str(exc)) from None


def _write(args, text: str) -> int:
    """The JSON result to ``-o``, atomically (its folder made if missing); the exit
    status: 0, or 1 with one line on stderr if the write failed (the result is
    still printed)."""
    from pathlib import Path

    from simulate.runs.store import one_line, write_atomic

    if args.output is None:
        return 0
    path = Path(args.output)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, (text + "\n").encode())
    except OSError as exc:
        print(f"simulate travelling-wave: error: cannot write {path}: {one_line(exc)}",
              file=sys.stderr)  # fmt: skip
        return 1
    return 0


def main(args) -> int:
    """Run ``simulate travelling-wave``; 0 on success, 2 for bad input, 1 on failure."""
    if args.vary is not None:
        return _main_vary(args)
    if args.length is not None:
        print("simulate travelling-wave: error: --length goes with --vary", file=sys.stderr)
        return 2
    args.lengths = args.lengths or "1:10"
    return _main_lengths(args)


def _main_lengths(args) -> int:
    """The continuation in length (``--lengths``)."""
    import json
    import sys
    import time

    from simulate.scenes.reading import SceneError
    from simulate.travelling.branch_report import report
    from simulate.travelling.continuation import Options, continue_branch, grid_size
    from simulate.travelling.multiwave import stability_band
    from simulate.travelling.waves import NewtonFailed, start_from_simulation

    prog = "simulate travelling-wave"
    try:
        a, b = _lengths(args.lengths)
        waves = _waves(args.waves)
        ppl = _points_per_lambda(args)
        if not 0 < args.bisect_tol < 1:
            raise _BadInput(f"--bisect-tol must be in (0, 1), got {args.bisect_tol}")
        scene = _periodic_scene(args.scene, args.overrides)
        _check_output(args)
    except (SceneError, _BadInput) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    lam = scene.lambda_lin_m
    opts = Options(points_per_lambda=ppl, bisect_tol=args.bisect_tol)
    start_at = min(max(a, 1.0), b) * lam  # the start-up run needs a wave that grows fast
    from threadpoolctl import threadpool_limits

    try:
        # one BLAS thread: dense LAPACK of these sizes gains nothing from more,
        # and on a shared 2-core machine threads cost 10-40x
        with threadpool_limits(1):
            t0 = time.perf_counter()
            start = start_from_simulation(
                scene, start_at, grid_size(start_at, lam, ppl), periods=args.start_periods
            )
            t_start = time.perf_counter() - t0
            branch = continue_branch(
                scene,
                start,
                b * lam,
                opts,
                L_min=a * lam if a * lam < start_at else None,
                progress=not args.quiet,
            )
            branch.wall_s["start_run"] = t_start
            for k in waves:
                branch.bands.append(stability_band(scene, branch, k, opts, progress=not args.quiet))
                branch.wall_s[f"waves_{k}"] = branch.bands[-1].wall_s
            out = report(branch, scene, opts)
    except (NewtonFailed, RuntimeError) as exc:
        print(f"{prog}: failed: {exc}", file=sys.stderr)
        return 1
    text = json.dumps(out, indent=2)
    status = _write(args, text)
    if args.json:
        print(text)
    else:
        for key, value in out.items():
            if key not in ("branch", "waves"):
                print(f"{key:>42}: {value}")
        for band in out.get("waves", []):
            print(
                f"{band['waves']:>2}-wave state stable for wave sizes "
                f"{band['stable_wave_size_over_lambda_lin']} lambda_lin "
                f"(tube lengths {band['stable_length_over_lambda_lin']})"
            )
        print(f"{'branch':>42}: {len(out['branch'])} points")
    return status


def _main_vary(args) -> int:
    """The continuation in a parameter (``--vary``)."""
    import json
    import time

    from simulate.scenes.reading import SceneError, load_scene
    from simulate.travelling.branch_report import parameter_report
    from simulate.travelling.continuation import grid_size
    from simulate.travelling.parameter_continuation import continue_in_parameter, scene_at
    from simulate.travelling.waves import NewtonFailed, start_from_simulation

    prog = "simulate travelling-wave"
    try:
        if args.lengths is not None or args.waves is not None:
            raise _BadInput(
                "--vary continues at one length: give --length, not --lengths or --waves"
            )
        name, a, b = _vary(args.vary)
        ppl = _points_per_lambda(args)
        if args.length is not None and not (0 < args.length and math.isfinite(args.length)):
            raise _BadInput(f"--length must be positive, got {args.length}")
        given = _periodic_scene(args.scene, args.overrides)
        lam = given.lambda_lin_m
        L = given.tube.length_m if args.length is None else args.length * lam
        placed = load_scene(args.scene, [*args.overrides, f"tube.length_m={L!r}"])
        try:
            start_scene, _ = scene_at(placed, name, a), scene_at(placed, name, b)
        except SceneError as exc:
            raise _BadInput(f"--vary {args.vary}: {exc}") from None
        if start_scene.period_s is None:
            raise _BadInput(
                f"--vary {args.vary}: at {name} = {a:g} no oscillatory mode grows "
                "(start where the wave exists)"
            )
        _check_output(args)
    except (SceneError, _BadInput) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    from threadpoolctl import threadpool_limits

    n = grid_size(L, lam, ppl)
    try:
        with threadpool_limits(1):  # as for --lengths
            t0 = time.perf_counter()
            start = start_from_simulation(start_scene, L, n, periods=args.start_periods)
            t_start = time.perf_counter() - t0
            branch = continue_in_parameter(start_scene, start, name, b, progress=not args.quiet)
            branch.wall_s["start_run"] = t_start
            out = parameter_report(branch, start_scene, b)
    except (NewtonFailed, RuntimeError) as exc:
        print(f"{prog}: failed: {exc}", file=sys.stderr)
        return 1
    out["length_over_lambda_lin"] = L / lam  # in the scene's lambda_lin as given
    text = json.dumps(out, indent=2)
    status = _write(args, text)
    if args.json:
        print(text)
    else:
        for key, value in out.items():
            if key != "branch":
                print(f"{key:>32}: {value}")
        print(f"{'branch':>32}: {len(out['branch'])} points")
    return status
