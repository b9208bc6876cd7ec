"""The scene keys' reference (docs/scenes.md) is current and tells the rules' defaults;
overrides can remove a key (``--unset``, ``None``)."""

from __future__ import annotations

from pathlib import Path

import pytest

import simulate
from simulate.scenes.keys import KEYS, reference
from simulate.scenes.reading import SECTIONS, SceneError, load_scene, scene_from_dict

PAGE = Path(__file__).resolve().parents[3] / "docs" / "scenes.md"

#: What a key's default needs around it to be valid (a flux needs a flow tube, ...).
CONTEXT = {
    "flow": {"tube": {"boundary": "flow"}, "flow": {}},
    "network": {"network": {"generator": "star"}},
    "tracer": {"tracer": {}},
    ("initial", "amplitude"): {"initial": {"mode": 1}},
    ("initial", "direction"): {"initial": {"mode": 1}},
    ("initial", "added_noise"): {"initial": {"mode": 1}},
}


def test_the_committed_page_is_the_generated_one():
    assert PAGE.read_text(encoding="utf-8") == reference(), (
        "docs/scenes.md is stale: simulate scenes --keys > docs/scenes.md"
    )


def test_every_section_and_key_the_rules_accept_is_documented():
    assert set(SECTIONS) == set(KEYS)
    for section, keys in KEYS.items():
        assert SECTIONS[section] == tuple(k.name for k in keys)
        assert all(k.meaning and k.type for k in keys), section


@pytest.mark.parametrize(
    ("section", "key"),
    [(s, k.name) for s, keys in KEYS.items() for k in keys if k.default is not None],
)
def test_a_documented_default_is_the_value_an_absent_key_takes(section, key):
    default = next(k.default for k in KEYS[section] if k.name == key)
    context = CONTEXT.get((section, key), CONTEXT.get(section, {}))
    absent = scene_from_dict(context)
    given = {s: dict(t) for s, t in context.items()}
    given.setdefault(section, {})[key] = default
    assert scene_from_dict(given).to_dict() == absent.to_dict()


def test_a_wrong_default_would_be_seen():
    # the check above compares whole scenes: a default off by a little changes one
    assert (
        scene_from_dict({"numerics": {"rtol": 1.1e-5}}).to_dict() != scene_from_dict({}).to_dict()
    )


def test_unset_gives_back_the_default_and_an_emptied_section_goes():
    fig3 = load_scene("fig3")
    assert fig3.numerics.rtol == 1e-4  # the file's
    assert load_scene("fig3", ["~numerics.rtol"]).numerics.rtol == 1e-5
    grown = load_scene("fig4_growth")
    assert grown.growth is not None
    gone = load_scene("fig4_growth", ["~growth.final_length", "~growth.duration_periods"])
    assert gone.growth is None
    assert load_scene("fig3", ["~growth.final_length"]).to_dict() == fig3.to_dict()  # no-op
    with pytest.raises(SceneError, match=r"^--unset numerics: malformed override; expected"):
        load_scene("fig3", ["~numerics"])


def test_a_law_undone_from_the_command_line_drops_the_constants_it_used():
    for items in (['model.laws.activation="c"'], ["~model.laws.activation"]):
        hill = load_scene("hill", items)
        assert not dict(hill.laws.constants), items
        assert hill.laws.is_paper or dict(hill.laws.given) == {"activation": "c"}
        assert hill.period_s == load_scene("fig3").period_s  # the paper's linear theory
        assert hill.notes == (
            "[model.constants] n is used by no law after the overrides; dropped",
            "[model.constants] K is used by no law after the overrides; dropped",
        )
    # a constant the file's own laws do not use, or one an override sets, stays an error
    with pytest.raises(SceneError, match="model.constants.KK: not used by any law"):
        load_scene("hill", ['model.laws.activation="c"', "model.constants.KK=1"])
    assert load_scene("hill").notes == ()


def test_the_api_removes_a_key_given_none_and_warns_of_what_it_dropped():
    with pytest.warns(UserWarning, match=r"hill: \[model.constants\] n is used by no law"):
        scene = simulate.load_scene("hill", {"model.laws.activation": None})
    assert scene.laws.is_paper
