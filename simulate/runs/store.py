"""The output directory of an ensemble or sweep: ``index.json`` and the run files.

Every file is written atomically (a ``.part`` file in the same directory,
fsync, :func:`os.replace`, fsync of the directory), so a kill at any moment
leaves either the old file or the new one, never half a file under the final
name.  The index records each stored file's size and SHA-256
(:func:`file_record`); :func:`check_file` compares them with the disk, so a
file truncated or lost after the fact is noticed on resume and its run made
again.  :func:`read_index` refuses a directory whose index holds another scene
or another sweep grid, naming the first difference; :func:`exclusive` makes
the command that holds it the only writer of the directory.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import time
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from simulate import filelock
from simulate.runs.result import last_periods_start
from simulate.scenes.reading import Scene

__all__ = [
    "INDEX",
    "LOCK",
    "LOCK_WAIT_S",
    "PART",
    "EnsembleError",
    "Storage",
    "StoreFailed",
    "check_file",
    "exclusive",
    "file_record",
    "one_line",
    "plain",
    "read_index",
    "recorded_scene",
    "remove_parts",
    "stored_as",
    "write_atomic",
    "write_index",
]

#: The index file inside the output directory.
INDEX = "index.json"
#: The lock file inside the output directory (holds the writer's pid).
LOCK = ".lock"
#: The suffix of a file being written; never counted as a result.
PART = ".part"
#: How long a command waits for another writer of its directory before
#: refusing [s]: long enough for a killed command's workers to be gone.
LOCK_WAIT_S = 10.0


class EnsembleError(ValueError):
    """Bad input to an ensemble or sweep (one line)."""


class StoreFailed(RuntimeError):
    """Writing into the output directory failed partway (one line; what was
    stored before is kept and indexed)."""


# ----------------------------------------------------------------------
# What a run's file keeps
# ----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Storage:
    """What each run of a batch stores besides its index entry (which always
    holds the summary, computed from the whole run).

    ``keep`` is ``"all"`` (every saved frame), ``"last"`` (the frames of the
    last ``periods`` linear periods: what the summary and a kymograph of the
    end of the run read) or ``"summary"`` (no file).  Spelled ``all``,
    ``last:K`` and ``summary`` (:meth:`parse`, ``str``).
    """

    keep: str = "all"
    periods: float | None = None

    @classmethod
    def parse(cls, spec: Storage | str) -> Storage:
        """``"all"``, ``"summary"`` or ``"last:K"`` (K > 0 periods) as a :class:`Storage`.

        Raises
        ------
        EnsembleError
            For anything else (the message quotes it).
        """
        if isinstance(spec, Storage):
            return spec
        text = str(spec).strip()
        if text in ("all", "summary"):
            return cls(text)
        head, _, tail = text.partition(":")
        try:
            periods = float(tail)
        except ValueError:
            periods = math.nan
        if head != "last" or not (math.isfinite(periods) and periods > 0):
            raise EnsembleError(
                f"--store {spec!r}: expected all, summary or last:K (K > 0 periods)"
            )
        return cls("last", int(periods) if periods.is_integer() else periods)

    def __str__(self) -> str:
        return f"last:{self.periods:g}" if self.keep == "last" else self.keep

    def covers(self, other: Storage) -> bool:
        """Whether a file stored as ``self`` holds everything ``other`` asks for."""
        if other.keep == "summary" or self.keep == "all":
            return True
        return self.keep == other.keep == "last" and self.periods >= other.periods

    def flux_periods(self) -> float | None:
        """The last periods of a run whose fluxes are stored (``None``: every
        frame's; :func:`~simulate.runs.runner.run_many` adds the summary's)."""
        if self.keep == "all":
            return None
        return 0.0 if self.keep == "summary" else self.periods

    def trim(self, result):
        """``result`` with only the frames to store (a copy; None for ``summary``).

        The period is the scene's linear period, or, for a scene without one,
        a tenth of the run (as in :meth:`~simulate.runs.result.RunResult.summary`).
        """
        if self.keep == "summary":
            return None
        t = result.t
        if self.keep == "all" or len(t) < 2:
            return result
        first = int(np.searchsorted(t, last_periods_start(result.scene, t, self.periods)))
        first = min(first, len(t) - 2)
        cut = slice(first, None)
        nodes = {}  # a network's node values and a tracer, frame by frame too
        for name in ("node_eps", "node_c", "tracer", "node_tracer"):
            if getattr(result, name) is not None:
                nodes[name] = getattr(result, name)[cut]
        return dataclasses.replace(
            result,
            t=t[cut],
            L=result.L[cut],
            eps=result.eps[cut],
            c=result.c[cut],
            Q=result.Q[cut],
            **nodes,
        )


def stored_as(entry: Mapping) -> Storage:
    """What ``entry``'s run stored (entries older than :class:`Storage` stored all)."""
    return Storage.parse(entry.get("stored", "all"))


# ----------------------------------------------------------------------
# The index
# ----------------------------------------------------------------------
def recorded_scene(scene: Scene) -> dict:
    data = plain(scene.to_dict())
    data["initial"].pop("seed", None)
    return data


def read_index(out: Path, kind: str, scene: dict, vary: dict) -> dict[str, dict]:
    path = out / INDEX
    if not path.is_file():
        return {}
    try:
        index = json.loads(path.read_text(encoding="utf-8"))
        runs = {e["run"]: e for e in index["runs"]}
        old_kind, old_scene, old_vary = index["kind"], index["scene"], index.get("vary", {})
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise EnsembleError(
            f"{path} is not an index this command can resume ({one_line(exc)}); "
            "move it away or use another -o DIR"
        ) from None
    if old_scene != scene:
        raise EnsembleError(
            f"{path} was made from a different scene ({_difference(old_scene, scene)}); "
            "use another -o DIR"
        )
    if old_kind != kind or old_vary != vary:
        raise EnsembleError(
            f"{path} holds a {old_kind} over {old_vary or 'seeds'}, not this {kind} over "
            f"{vary or 'seeds'}; use another -o DIR"
        )
    return runs


def _difference(old: object, new: object, where: str = "") -> str:
    """The first place two JSON values differ, as ``key: OLD there, NEW here``."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(old.keys() | new.keys()):
            if key not in old or key not in new or old[key] != new[key]:
                return _difference(old.get(key, _ABSENT), new.get(key, _ABSENT), f"{where}.{key}")
    spell = ["absent" if v is _ABSENT else json.dumps(v) for v in (old, new)]
    return f"{where.lstrip('.')}: {spell[0]} there, {spell[1]} here"


_ABSENT = object()


def write_index(out: Path, header: dict, entries: dict[str, dict]) -> None:
    index = header | {"runs": [entries[k] for k in sorted(entries)]}
    write_atomic(out / INDEX, (json.dumps(index, indent=1) + "\n").encode("utf-8"))


# ----------------------------------------------------------------------
# Files: atomic writes, and their size and checksum
# ----------------------------------------------------------------------
def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that ``path`` is never seen half written.

    The bytes go to ``path + ".part"`` beside it (the same file system, so the
    rename is atomic), are flushed to the disk, and replace ``path``; the
    directory is synced so that the rename itself survives a crash.  On an
    error the ``.part`` file is removed and the error raised.
    """
    tmp = path.with_name(path.name + PART)
    try:
        with open(tmp, "wb") as f:
            _write_bytes(f, data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(path.parent)


def _write_bytes(f, data: bytes) -> None:
    # One place where bytes reach the disk: the fault-injection tests slow it
    # down or make it fail (tests/simulate/runs/test_reliability.py).
    f.write(data)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # not possible everywhere (Windows); the rename is done anyway
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def file_record(data: bytes) -> dict:
    """The index fields that identify a file's content: ``bytes`` and ``sha256``."""
    return {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def check_file(path: Path, entry: Mapping) -> str | None:
    """Why the file of ``entry`` at ``path`` is not the one recorded, or None if it is.

    An entry from before sizes and checksums were recorded is checked by the
    CRCs of the ``.npz`` (a zip archive) instead.
    """
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        return "missing"
    except OSError as exc:
        return f"unreadable ({one_line(exc)})"
    if "sha256" not in entry:
        try:
            with zipfile.ZipFile(path) as z:
                bad = z.testzip()
        except (OSError, zipfile.BadZipFile, EOFError) as exc:
            return f"corrupt ({one_line(exc)})"
        return None if bad is None else f"corrupt ({bad} fails its CRC)"
    if size != entry.get("bytes"):
        return f"corrupt ({size} bytes on disk, {entry.get('bytes')} recorded)"
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            while block := f.read(1 << 20):
                digest.update(block)
    except OSError as exc:
        return f"unreadable ({one_line(exc)})"
    if digest.hexdigest() != entry["sha256"]:
        return "corrupt (its SHA-256 differs from the one recorded)"
    return None


def remove_parts(out: Path) -> None:
    """Remove the ``.part`` files a killed writer left (call with the lock held)."""
    for path in out.glob(f"*{PART}"):
        with contextlib.suppress(OSError):
            path.unlink()


# ----------------------------------------------------------------------
# One writer per directory
# ----------------------------------------------------------------------
@contextlib.contextmanager
def exclusive(out: Path, *, wait_s: float | None = None) -> Iterator[None]:
    """Hold ``out/.lock`` while the body runs: one writer per directory.

    The lock is ``flock``'s, which the kernel drops when its holder dies
    however it dies (SIGKILL included): a rerun after a kill never finds a
    stale lock, and two commands started on one directory cannot both write.
    Processes forked while it is held share it, so a straggling worker of a
    killed command would also keep a rerun out; that is why waiting
    ``wait_s`` (default :data:`LOCK_WAIT_S`) for it before refusing is enough.

    Raises
    ------
    EnsembleError
        If another process holds the lock for longer than ``wait_s``.
    """
    if not filelock.available():  # pragma: no cover - not POSIX: no lock
        yield
        return
    path = out / LOCK
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        deadline = time.monotonic() + (LOCK_WAIT_S if wait_s is None else wait_s)
        if not filelock.lock_by(fd, deadline, poll_s=0.1):
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "?"
            raise EnsembleError(
                f"{out} is being written by another command (pid {holder}); "
                "wait for it to end or use another -o DIR"
            )
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        yield
    finally:
        os.close(fd)  # releases the lock


# ----------------------------------------------------------------------
# JSON and messages
# ----------------------------------------------------------------------
def plain(value: object) -> object:
    """``value`` as strict JSON data: numpy scalars unwrapped, NaN and inf as None."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())
