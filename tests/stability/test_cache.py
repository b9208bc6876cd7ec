"""The shipped pre-derived expressions are those a fresh derivation gives; a stored
analysis (`analyse_stored`) is the analysis, read back exactly."""

from __future__ import annotations

import json

import numpy as np
import sympy as sp

from stability import cache
from stability.derivations import cache_key, derived_expressions
from stability.model import COUPLINGS, Model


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


def test_a_stored_analysis_is_the_analysis_and_is_read_back(tmp_path, monkeypatch, rng):
    from stability import spectrum
    from stability.parameters import Parameters

    monkeypatch.setenv("ACTIVE_TUBE_CACHE", str(tmp_path))
    cases = [(Parameters(), Model())]  # oscillatory, with a stationary short-wave band
    for _ in range(3):  # around the paper's point: every kind of spectrum the scenes meet
        scale = np.exp(rng.uniform(-0.7, 0.7, 3))
        p = Parameters(eps_sigma=0.0125 * scale[0], eps_c=0.02 * scale[1], D=1e-9 * scale[2])
        cases.append((p, Model(coupling=str(rng.choice(COUPLINGS)))))
    fresh = [spectrum.analyse(p, m) for p, m in cases]
    stored = [spectrum.analyse_stored(p, m) for p, m in cases]  # computed, then written
    assert stored == fresh  # every field, exactly
    assert len(list((tmp_path / "spectra").glob("*.json"))) == len(cases)

    def refuse(*args):
        raise AssertionError("analysed again")

    monkeypatch.setattr(spectrum, "analyse", refuse)
    assert [spectrum.analyse_stored(p, m) for p, m in cases] == fresh  # read back exactly
    # a corrupt entry is computed afresh (and rewritten)
    monkeypatch.undo()
    monkeypatch.setenv("ACTIVE_TUBE_CACHE", str(tmp_path))
    for i, entry in enumerate(sorted((tmp_path / "spectra").glob("*.json"))):
        entry.write_text(('{"alpha": ', "{}", "[1, 2]")[i % 3])  # cut short, or valid but wrong
    assert [spectrum.analyse_stored(p, m) for p, m in cases] == fresh
    # another analysing code (or numpy, scipy) is another entry: not read, analysed
    calls = []
    analyse = spectrum.analyse
    monkeypatch.setattr(spectrum, "analyse", lambda p, m: calls.append(1) or analyse(p, m))
    monkeypatch.setattr(spectrum, "_analysis_fingerprint", lambda: "other code")
    assert spectrum.analyse_stored(*cases[0]) == fresh[0] and calls == [1]
    assert len(list((tmp_path / "spectra").glob("*.json"))) == len(cases) + 1
