"""The numbers users read come from one place: each one quoted in the README, the
docs and the scenes' comments is checked here against what produced it (the
linear theory, the committed figure data ``figures/*.json``, the scene files,
the scene rules), and user-facing text names no issue or process.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import stability
from simulate.runs.ensemble import report_lines
from simulate.scenes.keys import KEYS
from simulate.scenes.reading import SCENES_DIR, load_scene
from simulate.scenes.rules import POINTS_PER_LAMBDA

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
DOCS = {p.name: p.read_text(encoding="utf-8") for p in (ROOT / "docs").glob("*.md")}


def figure(name: str) -> dict:
    return json.loads((ROOT / "figures" / f"{name}.json").read_text(encoding="utf-8"))


def pct(share: float) -> str:
    return f"{100 * share:.0f} %"


def interval(bounds) -> str:
    return f"[{100 * bounds[0]:.0f}, {100 * bounds[1]:.0f}]"


def test_the_linear_theorys_numbers():
    r = stability.analyse()
    band = r.stationary_bands_m[0][1]
    for text in (
        f"λ_lin = {r.lambda_lin_m * 1e3:.2f} mm",
        f"α = {r.alpha:.3f} > 1",
        f"β = {r.beta:.2f} > 1 + α²",
        f"period of {r.period_s:.1f} s",
        f"Below {band * 1e3:.3f} mm ({band / r.parameters.a:.1f} radii)",
        f"to {r.growth_rate_limit_per_s:.4f} /s",
    ):
        assert text in README, text
    assert round(r.growth_rate_limit_per_s / r.growth_rate_per_s) == 4  # "four times faster"
    assert "four times faster than the oscillatory mode" in README
    assert not stability.analyse(coupling="integrated").unstable  # "linearly stable"


def test_the_travelling_waves_numbers():
    t = figure("travelling_waves")
    one = t["waves"][0]["stable_wave_size_over_lambda_lin"][0]
    assert f"L_lim = {t['L_lim_over_lambda_lin']:.3f} λ_lin" in README
    assert f"measures {t['paper_L_lim_over_lambda_lin']:g} from growing tubes" in README
    assert f"span {one[0]:.2f}–{one[1]:.2f} λ_lin" in README
    assert (
        f"--lengths 1:10 --json   # L_lim = {t['L_lim_over_lambda_lin']:.3f} lambda_lin" in README
    )


def test_the_closed_ends_numbers():
    b = figure("fig2_wave_size")["boundaries"]
    closed, sealed = b["closed"]["at_lambda_lin_L_ge_1.5"], b["sealed"]["at_lambda_lin_L_ge_1.5"]
    text = f"{pct(closed['share'])} {interval(closed['wilson95'])} of tubes longer than 1.5 λ_lin"
    assert text in README.replace("\n    ", " ")
    assert f"sealed ends, {pct(sealed['share'])} {interval(sealed['wilson95'])}" in README.replace(
        "\n    ", " "
    )
    assert closed["runs"] == sealed["runs"] == 160 and "(160 runs each" in README
    results = DOCS["results.md"]
    assert f"**{pct(closed['share'])} {interval(closed['wilson95'])}**" in results
    assert f"**{pct(sealed['share'])} {interval(sealed['wilson95'])}**" in results


def fig3_entries():
    p = figure("fig3_patterns")["probabilities"]
    return [
        {"status": "ok", "values": {}, "summary": {"pattern": name}}
        for name, row in p.items()
        for _ in range(row["count"])
    ]


def test_the_readmes_class_table_is_what_the_figures_runs_print():
    table = next(t for lang, t in re.findall(r"^```(\w+)\n(.*?)^```$", README, re.S | re.M)
                 if lang == "text" and "pattern class" in t)  # fmt: skip
    assert table.splitlines() == [line for line in report_lines(fig3_entries()) if line]
    f = figure("fig3_patterns")
    assert f["overrides"] == ['numerics.method="fd"', "run.periods=200"]  # = the scene's fd
    assert "(`--seeds 300 --set run.periods=200`, about a minute" in README
    assert 40 < f["wall_s"] < 90


def test_the_fig3_numbers_in_the_docs():
    f = figure("fig3_patterns")
    p, settling = f["probabilities"], f["settling"]
    anti = p["two-antisymmetric"]
    lo, hi = anti["wilson95"]
    quoted = f"**{100 * anti['p']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]**"
    assert quoted in DOCS["results.md"] and quoted in DOCS["figures.md"]
    q = settling["quantiles_periods"]
    changed = settling["changed_after_50"]
    assert (
        f"median {q['0.5']:g} periods, 90 % by {q['0.9']:g}; **{changed} of 300 runs changed class"
        in DOCS["results.md"]
    )
    assert f"**{changed} of 300 changed class" in DOCS["figures.md"]
    assert (
        f"median {q['0.5']:g} periods, 75 % by {q['0.75']:.0f}, 90 % by {q['0.9']:g}"
        in DOCS["figures.md"]
    )
    for name, row in p.items():
        if row["count"]:
            lo, hi = row["wilson95"]
            assert f"{row['count']}: " in DOCS["figures.md"], name
    # the grids the figures used, as the docs say
    assert f["numerics"] == {"method": "fd", "n": 256}
    assert round(f["numerics"]["n"] * f["lambda_lin_m"] / f["length_m"]) == POINTS_PER_LAMBDA
    assert figure("fig2_wave_size")["protocol"]["points_per_lambda"] == 64
    assert (
        "Fig 2 uses finite volumes at 64 points per λ_lin and Fig 3 at 128 (n = 256"
        in DOCS["results.md"]
    )


def test_the_defaults_quoted_are_the_rules():
    rtol = next(k.default for k in KEYS["numerics"] if k.name == "rtol")
    assert rtol == 1e-5 and "dopri5 at rtol 10⁻⁵" in README
    assert f"finite\nvolumes at {POINTS_PER_LAMBDA} points per λ_lin" in README
    row = re.search(
        r"\| \*\*fd 256 \(the default\)\*\* \| \*\*([\d.]+)·10⁻³\*\*", DOCS["engine.md"]
    )
    assert row and round(float(row.group(1))) == 5 and "5·10⁻³ from the model's" in README
    assert load_scene("fig3").numerics.n == 256


@pytest.mark.parametrize(
    ("scene", "said", "check"),
    [
        ("fig3", "128 points per lambda_lin: n = 256", lambda s: s.numerics.n == 256),
        ("fig3", "L = 2 lambda_lin", lambda s: s.tube.length_m == 2 * s.lambda_lin_m),
        ("fig3", "run for 60 linear periods", lambda s: s.run.t_end_s == 60 * s.period_s),
        ("fig3", "rtol = 1e-4", lambda s: s.numerics.rtol == 1e-4),
        ("fig2_closed", "L = 3 lambda_lin", lambda s: s.tube.length_m == 3 * s.lambda_lin_m),
        ("fig2_periodic", "L = 3 lambda_lin", lambda s: s.tube.length_m == 3 * s.lambda_lin_m),
        ("fig5_flow", "J_osc = 2e-13", lambda s: s.flow.J_osc == 2e-13),
        ("mode", "L = 1 lambda_lin", lambda s: s.tube.length_m == s.lambda_lin_m),
        ("mode", "run for 3 linear periods", lambda s: s.run.t_end_s == 3 * s.period_s),
        ("fig4_growth", "to 8 lambda_lin", lambda s: s.growth.final_length_m == 8 * s.lambda_lin_m),
    ],
)
def test_what_a_scene_says_of_itself_is_true(scene, said, check):
    text = " ".join((SCENES_DIR / f"{scene}.toml").read_text(encoding="utf-8").split())
    assert said in text.replace("# ", "")
    assert check(load_scene(scene))


PROCESS_WORDS = re.compile(r"\bissue \d+|§\d|\bthe brief\b|\bbrief's\b|\bthe numpy engine\b", re.I)


def test_the_readme_and_scenes_speak_to_users():
    assert not PROCESS_WORDS.findall(README)
    for path in SCENES_DIR.glob("*.toml"):
        assert not PROCESS_WORDS.findall(path.read_text(encoding="utf-8")), path.name
    # docs are history too (the numpy engine's numbers stay there), but name no issue
    for name, text in DOCS.items():
        assert not re.findall(r"\bissue \d+|§\d|\bthe brief\b", text, re.I), name


def test_the_network_modes_tables():
    from tests.figures.scripts import load

    script = load("network_modes")
    text = DOCS["network_waves.md"]
    for name in ("network_modes", "network_modes_equal_radii"):
        data = figure(name)
        label = f"radius spread {data['protocol']['radius_spread']:g}"
        for table in (script.modes_table, script.dynamics_table, script.transport_table):
            for row in table(data, label):
                assert row in text, row
