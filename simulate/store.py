"""The output directory of an ensemble or sweep: ``index.json`` and the run files.

The index is rewritten atomically after every run, so an interrupted batch
leaves a consistent directory; :func:`read_index` refuses a directory whose
index holds another scene or another sweep grid, naming the first difference.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .scene import Scene

__all__ = [
    "INDEX",
    "EnsembleError",
    "read_index",
    "recorded_scene",
    "write_atomic",
    "write_index",
    "plain",
    "one_line",
]

#: The index file inside the output directory.
INDEX = "index.json"


class EnsembleError(ValueError):
    """Bad input to an ensemble or sweep (one line)."""


# The index and the files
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


def write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(data)
    os.replace(tmp, path)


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
