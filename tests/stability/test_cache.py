"""The shipped pre-derived expressions are those a fresh derivation gives."""

from __future__ import annotations

import json

import sympy as sp

from stability import cache
from stability.model import COUPLINGS, Model
from stability.spectrum import cache_key, derived_expressions


def test_shipped_derivations_are_current():
    # Stale files (the derivation's sources changed) fail here: run
    # `python -m stability.cache` to regenerate them.
    for coupling in COUPLINGS:
        model = Model(coupling=coupling)
        path = cache.SHIPPED / f"{cache_key(model)}-{cache._source_hash()}.json"
        assert path.exists(), f"{path.name} missing: run python -m stability.cache"
        shipped = json.loads(path.read_text())
        fresh = derived_expressions(model)
        assert set(shipped) == set(fresh)
        for name, expr in fresh.items():
            if expr is None:
                assert shipped[name] is None
            else:
                assert sp.simplify(sp.sympify(shipped[name]) - expr) == 0, name


def test_a_corrupt_user_cache_is_ignored(tmp_path, monkeypatch):
    monkeypatch.setenv("ACTIVE_TUBE_CACHE", str(tmp_path))
    calls = []
    key = "test-key"
    (tmp_path / f"{key}-{cache._source_hash()}.json").write_text("{not json")
    out = cache.cached_expressions(key, lambda: calls.append(1) or {"a": sp.Integer(3)})
    assert out == {"a": 3} and calls == [1]
    again = cache.cached_expressions(key, lambda: calls.append(1) or {"a": sp.Integer(4)})
    assert again == {"a": 3} and calls == [1]  # the rewritten entry is read back
