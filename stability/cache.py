"""On-disk cache of derived sympy expressions.

Deriving the dispersion relation takes a few seconds of sympy; the command line
must answer in well under that.  Derived expressions are stored as
``sympy.srepr`` strings in ``$ACTIVE_TUBE_CACHE`` (default
``~/.cache/active-tube``), keyed by the model, the sympy version and a hash of
the source files that derive them, so any change to the derivation invalidates
the cache.  A corrupt or unwritable cache is ignored: the expressions are then
derived again.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Callable

import sympy as sp

__all__ = ["cached_expressions", "cache_dir"]

_SOURCES = ("model.py", "linear.py", "closed_forms.py", "spectrum.py", "cache.py")


def cache_dir() -> Path:
    root = os.environ.get("ACTIVE_TUBE_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "active-tube"


def _source_hash() -> str:
    h = hashlib.sha256(sp.__version__.encode())
    here = Path(__file__).parent
    for name in _SOURCES:
        h.update((here / name).read_bytes())
    return h.hexdigest()[:16]


def cached_expressions(
    key: str, derive: Callable[[], dict[str, sp.Expr | None]]
) -> dict[str, sp.Expr | None]:
    """Return ``derive()``, from the cache when an entry for ``key`` exists."""
    path = cache_dir() / f"{key}-{_source_hash()}.json"
    try:
        raw = json.loads(path.read_text())
        return {name: (None if text is None else sp.sympify(text)) for name, text in raw.items()}
    except (OSError, ValueError, SyntaxError, TypeError, sp.SympifyError):
        pass
    exprs = derive()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps({n: (None if e is None else sp.srepr(e)) for n, e in exprs.items()}))
        tmp.replace(path)
    except OSError:
        pass
    return exprs
