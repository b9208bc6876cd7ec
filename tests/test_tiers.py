"""The fast tier is still a verdict on the whole toolkit.

``pytest`` runs the fast tier, ``pytest --full`` every test (``tests/conftest.py``).
Each entry of ``FAST`` is a claim the fast tier must check and the tests that check
it; a reader checks the list against the tests' names, and this test checks that each
named test is collected and in the fast tier, so that moving one to the full tier (a
``full`` marker) or renaming it fails here and not silently.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import full_reason

ROOT = Path(__file__).resolve().parents[1]

ENGINE = "tests/simulate/engine/test_theory.py::"
TERMS = "tests/simulate/engine/test_terms.py::"
NETWORK = "tests/simulate/network/"
API = "tests/simulate/test_api.py::"

#: claim -> node ids (or a parametrised test's prefix, ending in "[") that check it
FAST: dict[str, list[str]] = {
    "lambda_lin, the trace maximum and the oscillation criterion are the sympy derivation's": [
        "tests/stability/test_closed_forms.py::test_derived_lambda_lin_is_the_printed_formula_symbolically",
        "tests/stability/test_closed_forms.py::test_derived_lambda_lin_equals_printed_numerically",
        "tests/stability/test_closed_forms.py::test_trace_maximum_identity",
        "tests/stability/test_closed_forms.py::test_oscillation_criterion_is_the_small_D_limit_of_a_complex_pair_at_x_star",
    ],
    "a periodic tube's mode grows and oscillates at s(k), spectral and finite volumes": [
        ENGINE + "test_mode_grows_and_oscillates_as_the_dispersion_relation[1-1.0-spectral-0.005]",
        ENGINE + "test_mode_grows_and_oscillates_as_the_dispersion_relation[1-1.0-fd-0.02]",
    ],
    "sealed, closed and imposed-flow ends: a mode at s(k) of the end's wavenumber": [
        ENGINE + "test_a_bounded_tubes_mode_grows_and_oscillates_as_the_dispersion_relation[",
    ],
    "a growing tube's mode follows s(k) of its length": [
        "tests/simulate/runs/test_growth.py::test_a_mode_on_a_growing_tube_follows_the_dispersion_relation_of_its_length",
    ],
    "volume to round-off in periodic tubes": [
        ENGINE + "test_volume_is_conserved_to_round_off_in_periodic_tubes[",
    ],
    "the discrete volume and chemical balances close (tube and network)": [
        TERMS + "test_discrete_balances_close[",
        NETWORK
        + "test_network_grid.py::test_the_network_conserves_volume_and_chemical_to_round_off[",
    ],
    "the generated terms satisfy the sympy model's residuals": [
        TERMS + "test_spectral_rhs_satisfies_sympy_model[",
        TERMS + "test_spectral_rhs_of_a_variant_satisfies_its_sympy_model[",
    ],
    "a user's law variant: derived, linearised and simulated at its own rate": [
        "tests/stability/test_laws.py::test_a_variant_linearises_to_the_closed_form[",
        ENGINE + "test_a_variants_mode_grows_and_oscillates_at_its_derived_rate[hill-fd-0.02]",
    ],
    "refused input: a bad parameter, scene key, law and network, in one line": [
        "tests/stability/test_api.py::test_bad_input_is_a_value_error_naming_it[",
        "tests/stability/test_api.py::test_the_command_refuses_bad_input_in_one_line_with_exit_2[",
        "tests/simulate/scenes/test_scene.py::test_errors_name_the_file_and_the_key[",
        "tests/stability/test_laws.py::test_bad_text_is_refused_in_one_line[",
        NETWORK
        + "test_network_scenes.py::test_a_bad_network_scene_is_one_line_naming_the_culprit[",
        "tests/stability/network/test_graph.py::test_a_bad_network_is_refused_naming_the_culprit[",
        "tests/simulate/commands/test_cli.py::test_bad_scene_is_one_line_and_exit_2",
    ],
    "the Python API: run -> Result -> plot / save / load_result": [
        API + "test_run_gives_the_arrays_and_summary_of_simulate_run",
        API + "test_save_writes_the_file_of_simulate_run",
        API + "test_load_result_round_trips_a_saved_result",
        API + "test_plot_draws_the_run_picture",
    ],
    "an ensemble interrupted mid-way resumes and loses nothing": [
        "tests/simulate/runs/test_ensemble.py::test_an_interrupted_ensemble_loses_nothing",
    ],
    "a SIGKILLed worker's run is retried": [
        "tests/simulate/runs/test_reliability.py::test_a_pool_worker_killed_mid_batch_has_its_run_retried",
    ],
    "a travelling wave by Newton's method": [
        "tests/simulate/travelling/test_travelling.py::test_newton_converges_quadratically",
    ],
    "a network's modes: the Kirchhoff theorem, and simulation at the theory's rate": [
        "tests/stability/network/test_modes.py::test_with_equal_radii_the_modes_are_the_tube_s_at_the_kirchhoff_wavenumbers",
        NETWORK
        + "test_network_theory.py::test_a_network_mode_grows_at_the_theorys_rate_and_frequency[",
        NETWORK + "test_network_grid.py::test_a_ring_of_one_edge_is_the_periodic_tube",
    ],
    "a network state split over its modes: the basis is the Kirchhoff spectrum's": [
        NETWORK + "test_network_modes.py::test_the_basis_converges_to_the_kirchhoff_spectrum_and"
        "_is_orthonormal[",
        NETWORK + "test_network_modes.py::test_shares_sum_to_one_and_find_the_modes_a_state_is_"
        "made_of",
    ],
}


def _matches(nodeid: str, entry: str) -> bool:
    return nodeid == entry or (entry.endswith("[") and nodeid.startswith(entry))


class _Collector:
    def __init__(self):
        self.items: list = []

    def pytest_collection_finish(self, session):
        self.items = list(session.items)


@pytest.fixture(scope="module")
def fast_tier() -> list[str]:
    """The node ids ``pytest`` (without ``--full``) collects: the suite collected again
    in this process (its modules are imported already), as the README's command does."""
    collector = _Collector()
    code = pytest.main(
        ["--collect-only", "-q", "-p", "no:xdist", "-p", "no:cacheprovider", "-o", "addopts="]
        + [str(ROOT / "tests")],
        plugins=[collector],
    )
    assert code == 0, "the suite does not collect"
    return [item.nodeid for item in collector.items]


@pytest.mark.parametrize("claim", list(FAST))
def test_the_fast_tier_checks(claim, fast_tier):
    for entry in FAST[claim]:
        assert any(_matches(nodeid, entry) for nodeid in fast_tier), (
            f"{entry} is not in the fast tier (renamed, or marked full)"
        )


class _Item:
    nodeid = "tests/test_x.py::test_x"

    def __init__(self, mark):
        self.mark = mark

    def get_closest_marker(self, name):
        return self.mark if name == "full" else None


def test_a_full_marker_needs_a_reason():
    assert full_reason(_Item(pytest.mark.full(reason="runs a figure").mark)) == "runs a figure"
    assert full_reason(_Item(None)) is None
    for bare in (pytest.mark.full.mark, pytest.mark.full(reason=" ").mark):
        with pytest.raises(pytest.UsageError, match="test_x: @pytest.mark.full needs reason"):
            full_reason(_Item(bare))
