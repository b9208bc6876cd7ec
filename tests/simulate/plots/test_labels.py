"""What a picture or a printout says is complete: units on the axes, the parameters
that differ from the paper's, titles that read, symbols that are defined."""

from __future__ import annotations

import pytest

import simulate
from simulate.commands import main as simulate_main
from stability.cli import main as stability_main


@pytest.fixture(scope="module")
def directories(tmp_path_factory):
    out = tmp_path_factory.mktemp("batches")
    quick = {"run.periods": 2}
    ensemble = simulate.ensemble(
        "fig3", 2, out / "fig3", workers=0, overrides=quick, store="last:1"
    )
    sweep = simulate.sweep(
        "fig2_closed", {"tube.length": [1.0, 1.5]}, out / "closed", workers=0, overrides=quick
    )
    return ensemble, sweep


def axis(fig, xlabel):
    return next(ax for ax in fig.axes if ax.get_xlabel() == xlabel)


def test_the_run_spectrum_has_a_unit_and_the_range_of_its_data():
    result = simulate.run("fig3", {"run.periods": 2, "parameters.mu": 2e-3})
    fig = result.plot()
    spec = axis(fig, "spatial frequency [1/mm]")
    assert spec.get_ylabel().endswith("[m$^2$]")
    q, power = spec.lines[0].get_data()
    shown = power[(q <= spec.get_xlim()[1]) & (power > 0)]
    low, high = spec.get_ylim()
    assert max(shown.min(), 1e-12 * shown.max()) / 2 == pytest.approx(low)
    assert high == pytest.approx(2 * shown.max())
    # the title says what differs from the paper's model
    assert "not the paper's: mu = 0.002" in fig._suptitle.get_text()
    assert (
        "not the paper's"
        not in simulate.run("mode", {"run.periods": 1}).plot()._suptitle.get_text()
    )


@pytest.mark.full(reason="an ensemble and a sweep")
def test_batch_titles_name_the_scene_once_and_sweeps_their_unit(directories, tmp_path):
    ensemble, sweep = directories
    title = ensemble.plot()._suptitle.get_text()
    assert title.startswith("ensemble of fig3: 2 runs") and " in fig3" not in title
    fig = sweep.plot()
    assert fig._suptitle.get_text().startswith("sweep of fig2_closed (closed): 2 runs")
    sizes = axis(fig, "tube.length [lambda_lin]")
    # closed tubes have no pattern classes: no half-empty panel, the sizes take the row
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert not any("no pattern classes" in t for t in texts)
    assert sizes.get_position().width > 0.6  # the whole row (half of it: 0.39)


@pytest.mark.full(reason="an ensemble and a sweep (module fixture)")
def test_a_run_that_kept_its_last_frames_says_when_they_start(directories):
    ensemble, _ = directories
    first = ensemble[0]
    assert first.t[0] > 0 and f"t=[{first.t[0]:.6g}..{first.t[-1]:.6g}] s" in repr(first)


@pytest.mark.parametrize(
    "argv", [[], ["run"], ["ensemble"], ["sweep"], ["plot"], ["travelling-wave"], ["scenes"]]
)
def test_help_is_plain_text(argv, capsys):
    with pytest.raises(SystemExit):
        simulate_main.main([*argv, "--help"])
    text = capsys.readouterr().out
    assert "``" not in text and ":mod:" not in text and ":func:" not in text
    if argv and argv[0] != "plot" and argv[0] != "scenes":
        assert "--unset" in text and "docs/scenes.md" in text


@pytest.mark.full(reason="a closed tube's run of its own shape")
def test_a_pattern_of_none_is_explained(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert simulate_main.main(["run", "fig2_closed", "--quiet", "--set", "run.periods=1"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.strip().startswith("pattern:"))
    assert line.split(": ", 1)[1] == "none (the Fig 3 classes are for periodic tubes)"


@pytest.mark.full(reason="derives and pretty-prints every criterion")
def test_symbolic_output_defines_every_symbol_it_prints(capsys):
    assert stability_main(["criteria", "--symbolic"]) == 0
    out = capsys.readouterr().out
    legend = out.split("\nwhere\n")[1].splitlines()
    defined = {line.split()[0] for line in legend}
    assert {"A", "aₛ", "σ₀", "ε_σ", "η", "μ", "D", "E", "d_c", "ε_c"} <= defined
    assert any(line.startswith("  A      sigma0/eps_sigma - E [Pa]") for line in legend)
