"""Model variants: the laws' parser, its refusals, and the variants' linear theory.

A variant whose linearisation is known in closed form checks the derivation:
about the uniform state only a law's value and slope there enter the linear
matrix.  With the activation f, δσ_c = σ0 [f'(1) δc − f(1) δε/ε_σ], which is
the paper's with σ0 → σ0 f'(1) and ε_σ → ε_σ f'(1)/f(1); a release law r with
r'(0) = 1/ε_c' is the paper's with ε_c → ε_c'; a softening s with s'(0) = −1/ε_σ'
is ε_σ → ε_σ' (σ0 s(0) the active tension); an elastic law e with e'(0) = E' is
E → E'.  The trace and determinant of M(k) derived for the variant must equal
the paper's with those substitutions, as rational functions (sympy, exactly).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import sympy as sp

from stability.laws import LawError, Laws, parse_law
from stability.linear import linearise
from stability.model import EFFECTS, SYMBOLS, Model
from stability.parameters import Parameters
from tests.tiers import fast_first

S = SYMBOLS
HILL = {"activation": "c**n / (K**n + c**n) * (1 + K**n)"}
HILL_CONSTANTS = {"n": 2.0, "K": 0.8}


def variant(laws, constants=None, coupling="local", effects=EFFECTS):
    return Model(
        coupling=coupling,
        effects=frozenset(effects),
        laws=Laws.from_tables(laws, constants, coupling),
    )


# ----------------------------------------------------------------------
# Linear theory of variants against closed forms
# ----------------------------------------------------------------------
CLOSED_FORMS = [
    # (coupling, laws, substitution making the paper's model linearly equal to it)
    ("local", {"activation": "1.2*c"}, {S["sigma0"]: sp.Rational(6, 5) * S["sigma0"]}),
    (
        "local",
        {"activation": "c**2"},
        {S["sigma0"]: 2 * S["sigma0"], S["eps_sigma"]: 2 * S["eps_sigma"]},
    ),
    (
        "integrated",
        {"activation": "g**3/2"},
        {S["sigma0"]: sp.Rational(3, 2) * S["sigma0"], S["eps_sigma"]: 3 * S["eps_sigma"]},
    ),
    ("local", {"release": "1 + 2*eps/eps_c + eps**2"}, {S["eps_c"]: S["eps_c"] / 2}),
    ("local", {"release": "exp(eps/eps_c)"}, {}),
    ("local", {"softening": "1 - 3*eps/eps_sigma"}, {S["eps_sigma"]: S["eps_sigma"] / 3}),
    ("local", {"softening": "exp(-eps/eps_sigma)"}, {}),
    ("local", {"elastic": "2*E*eps + kappa*eps**3"}, {S["E"]: 2 * S["E"]}),
    ("local", {"elastic": "E*tanh(eps) + 7*eps**2"}, {}),
]


@pytest.mark.parametrize(
    "coupling,laws,subs",
    fast_first(CLOSED_FORMS, 2, "a derivation per variant"),
    ids=lambda v: str(v),
)
def test_a_variant_linearises_to_the_closed_form(coupling, laws, subs):
    mine = linearise(variant(laws, coupling=coupling))
    paper = linearise(Model(coupling=coupling))
    assert mine.uniform_residual == (0, 0)
    assert sp.cancel(mine.trace - paper.trace.xreplace(subs)) == 0
    assert sp.cancel(mine.det - paper.det.xreplace(subs)) == 0
    if subs:  # the substitution matters: the variant is not the paper's model
        assert sp.cancel(mine.det - paper.det) != 0 or sp.cancel(mine.trace - paper.trace) != 0


def test_hill_activation_keeps_the_trace_and_lowers_the_frequency():
    from stability.spectrum import analyse

    hill = variant(HILL, HILL_CONSTANTS)
    mine, paper = analyse(Parameters(), hill), analyse(Parameters())
    # f(1) = 1: the trace (λ_lin, growth rate) is the paper's; f'(1) = 2 K²/(1 + K²)
    # = 0.78 scales the chemical coupling in det M, which lowers ω.
    assert mine.lambda_lin_m == pytest.approx(paper.lambda_lin_m, rel=1e-12)
    assert mine.growth_rate_per_s == pytest.approx(paper.growth_rate_per_s, rel=1e-12)
    assert mine.omega_rad_per_s < 0.9 * paper.omega_rad_per_s
    slope = 2 * 0.8**2 / (1 + 0.8**2)
    same = analyse(
        Parameters(sigma0=30 * slope, eps_sigma=2 * slope), Model()
    )  # the closed form above, numerically
    # ω is taken at the numerically refined argmax of Re s (bounded Brent, ~1e-9).
    assert mine.omega_rad_per_s == pytest.approx(same.omega_rad_per_s, rel=1e-7)


def test_paper_laws_are_the_paper_model():
    assert Model().law_expressions["activation"] == sp.Symbol("c", real=True)
    assert Model(coupling="integrated").law_expressions["activation"] == sp.Symbol("g", real=True)
    off = Model(effects=frozenset(EFFECTS) - {"strain_softening", "stretch_release"})
    assert off.law_expressions["softening"] == 1 and off.law_expressions["release"] == 1


# ----------------------------------------------------------------------
# The parser: what it accepts, what it refuses
# ----------------------------------------------------------------------
def test_numbers_are_exact_and_names_are_symbols():
    c = sp.Symbol("c")
    assert parse_law("0.8*c + 1e-3", {"c": c}) == sp.Rational(4, 5) * c + sp.Rational(1, 1000)
    assert parse_law("-(c**2)/3", {"c": c}) == -(c**2) / 3
    assert parse_law("sqrt(exp(c))", {"c": c}) == sp.sqrt(sp.exp(c))


REFUSED_TEXT = [
    ("__import__('os').system('true')", "is not allowed (allowed: exp, log, sqrt, tanh)"),
    ("c.real", "attribute access 'c.real' is not allowed"),
    ("sin(c)", "call of 'sin' is not allowed"),
    ("c[0]", "'c[0]' is not allowed"),
    ("lambda: c", "is not allowed"),
    ("x * c", "unknown name 'x'"),
    ("exp", "function 'exp' must be called"),
    ("exp(c, 2)", "exp takes exactly one argument"),
    ("c +* 2", "is not an expression"),
    ("c if c else 1", "is not allowed"),
    ("'c'", "is not allowed"),
    ("1e999 * c", "is not finite"),
    ("c * 9**9**9**9", "is larger than 64 in magnitude"),
]


@pytest.mark.parametrize("text,message", REFUSED_TEXT)
def test_bad_text_is_refused_in_one_line(text, message):
    with pytest.raises(LawError) as info:
        Laws.from_tables({"activation": text})
    text = str(info.value)
    assert text.startswith("laws.activation: ") and message in text and "\n" not in text


REFUSED_MODEL = [
    ({"laws": {"activation": "1/(c - 1)"}}, "laws.activation: its value is not finite"),
    ({"laws": {"softening": "sqrt(eps)"}}, "laws.softening: its derivative is not finite"),
    ({"laws": {"elastic": "log(eps)"}}, "laws.elastic: its value is not finite"),
    ({"laws": {"release": "2 + eps"}}, "laws.release: must equal 1 at eps = 0 (it is 2)"),
    ({"laws": {"release": "sqrt(eps - 1)"}}, "laws.release: its value is not finite and real"),
    ({"laws": {"viscosity": "eps"}}, "laws.viscosity: unknown law"),
    ({"laws": {"activation": 3}}, "laws.activation: must be a string"),
    ({"laws": {"activation": "K*c"}, "constants": {"K": "big"}}, "constants.K: must be a number"),
    ({"laws": {"activation": "E*c"}, "constants": {"E": 1.0}}, "constants.E: the name is taken"),
    ({"laws": {"activation": "c"}, "constants": {"K": 1.0}}, "constants.K: not used by any law"),
    ({"laws": "c"}, "model.laws: must be a table"),
]


@pytest.mark.parametrize("table,message", REFUSED_MODEL, ids=lambda v: str(v)[:40])
def test_bad_model_tables_are_refused_in_one_line(table, message):
    from stability.model import model_from_table

    with pytest.raises(LawError) as info:
        model_from_table(table, "local", EFFECTS, Parameters().as_dict())
    assert str(info.value).startswith("model.")
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_law_for_a_switched_off_effect_is_refused():
    with pytest.raises(LawError, match="laws.softening: replaces the strain_softening term"):
        variant({"softening": "1 - eps"}, effects=set(EFFECTS) - {"strain_softening"})


def test_activation_is_written_in_the_couplings_variable():
    with pytest.raises(LawError, match="unknown name 'c'"):
        variant({"activation": "c**2"}, coupling="integrated")
    assert variant({"activation": "g**2"}, coupling="integrated").laws.given


# ----------------------------------------------------------------------
# The command line
# ----------------------------------------------------------------------
def _stability(*args):
    return subprocess.run(
        [sys.executable, "-m", "stability.cli", *args], capture_output=True, text=True
    )


@pytest.mark.full(reason="derives a variant's theory afresh")
def test_report_on_a_variant_scene_says_what_differs(tmp_path):
    scene = tmp_path / "v.toml"
    scene.write_text('[model]\n[model.laws]\nactivation = "1.2*c"\n[parameters]\nE = 12.0\n')
    out = _stability("report", "--scene", str(scene))
    assert out.returncode == 0, out.stderr
    assert "activation(c) = 6*c/5   (paper: c)" in out.stdout
    assert "E         = 12" in out.stdout and "(changed)" in out.stdout
    assert "tr M(k) differs from the paper's" in out.stdout
    paper = json.loads(_stability("lambda-lin", "--json", "--param", "E=12").stdout)
    mine = json.loads(_stability("lambda-lin", "--json", "--scene", str(scene)).stdout)
    assert set(mine) == set(paper)  # the JSON keys stay the same
    assert mine["lambda_lin_m"] != paper["lambda_lin_m"]
    # --param overrides the scene
    over = json.loads(
        _stability("lambda-lin", "--json", "--scene", str(scene), "--param", "E=10").stdout
    )
    assert over["parameters"]["E"] == 10


@pytest.mark.parametrize(
    "text,message",
    [
        ('[model.laws]\nactivation = "c.real"\n', "model.laws.activation: attribute access"),
        ("[model.laws\n", "not valid TOML"),
        ('[model.laws]\nrelease = "2*eps + 3"\n', "model.laws.release: must equal 1"),
    ],
)
def test_a_bad_variant_scene_is_one_line_and_exit_2(tmp_path, text, message):
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    out = _stability("criteria", "--scene", str(scene))
    assert out.returncode == 2
    assert message in out.stderr and str(scene) in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
