"""On-disk cache of derived sympy expressions.

Deriving the dispersion relation takes about two seconds of sympy; the command
line must answer in well under that.  Derived expressions are stored as
``sympy.srepr`` strings, keyed by the model, the sympy version and a hash of
the source files that derive them, so any change to the derivation invalidates
them.  They are looked up in ``$ACTIVE_TUBE_CACHE`` (default
``~/.cache/active-tube``), then among the files shipped in
``stability/derived/`` for the default models (regenerate those with
``python -m stability.cache``; a test fails when they are stale).  A corrupt or
unwritable cache is ignored: the expressions are then derived again.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path

import sympy as sp

__all__ = ["cached_expressions", "cache_dir", "SHIPPED", "build_shipped"]

#: Shipped pre-derived expressions (package data).
SHIPPED = Path(__file__).parent / "derived"

_SOURCES = ("model.py", "laws.py", "linear.py", "closed_forms.py", "derivations.py", "cache.py")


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
    name = f"{key}-{_source_hash()}.json"
    path = cache_dir() / name
    for candidate in (path, SHIPPED / name):
        try:
            raw = json.loads(candidate.read_text())
            return {n: (None if text is None else sp.sympify(text)) for n, text in raw.items()}
        except (OSError, ValueError, SyntaxError, TypeError, sp.SympifyError):
            pass
    exprs = derive()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(_serialise(exprs))
        tmp.replace(path)
    except OSError:
        pass
    return exprs


def _serialise(exprs: dict[str, sp.Expr | None]) -> str:
    return json.dumps({n: (None if e is None else sp.srepr(e)) for n, e in exprs.items()}, indent=0)


def build_shipped() -> list[Path]:
    """Derive the default models afresh and write ``stability/derived/`` (old files removed)."""
    from .derivations import cache_key, derived_expressions
    from .model import COUPLINGS, Model

    SHIPPED.mkdir(exist_ok=True)
    for old in SHIPPED.glob("*.json"):
        old.unlink()
    written = []
    for coupling in COUPLINGS:
        model = Model(coupling=coupling)
        path = SHIPPED / f"{cache_key(model)}-{_source_hash()}.json"
        path.write_text(_serialise(derived_expressions(model)))
        written.append(path)
    return written


if __name__ == "__main__":
    for p in build_shipped():
        print(p)
