"""A passive tracer in runs: conserved, spreading by diffusion at rest and faster
with the contraction's flow, and its scene keys refused where they do not apply."""

from __future__ import annotations

import numpy as np
import pytest

import simulate
from simulate.runs.network_analysis import point_volumes
from simulate.scenes.reading import SceneError, load_scene

pytestmark = pytest.mark.full(reason="tracer runs on networks of their own shapes")

PATH = """
[network]
edges = [{ from = "a", to = "b", length = 4.0 }]
[tracer]
node = "a"
width = 0.1
D = 1e-9
[initial]
noise = 0.0
[run]
t_end_s = 1000.0
save_every_s = 20.0
"""
RING = """
[network]
generator = "ring"
length = 2.0
segments = 2
[tracer]
node = "0"
width = 0.1
D = 1e-10
[run]
periods = 60
"""


def amount(r):
    rec, sc = r.record, r.scene
    w_c, w_n = point_volumes(sc.network, sc.numerics.cells, sc.parameters.a)
    return ((1 + rec.eps) ** 2 * rec.tracer) @ w_c + (
        (1 + rec.node_eps) ** 2 * rec.node_tracer
    ) @ w_n


def test_at_rest_a_tracer_spreads_by_diffusion(tmp_path):
    path = tmp_path / "path.toml"
    path.write_text(PATH)
    r = simulate.run(path)
    assert np.abs(r.record.eps).max() == 0.0  # the uniform state, exactly
    out = r.tracer_spreading()
    # sigma^2 = w^2 + 2 D t from the sealed end (an image keeps it), the fit's error
    # the discretisation's: a bump of 0.1 lambda_lin on 64 cells per lambda_lin
    assert out["D_eff_m2_per_s"] == pytest.approx(1e-9, rel=0.02)
    # fitted from a later time: still D (diffusion has no transient), on fewer frames
    later = r.tracer_spreading(since=500.0)
    assert later["D_eff_m2_per_s"] == pytest.approx(1e-9, rel=0.02)
    assert later["sigma2_m2"] == out["sigma2_m2"]
    assert np.abs(amount(r) / amount(r)[0] - 1).max() < 1e-12


def test_the_contractions_flow_spreads_a_tracer_faster_than_diffusion(tmp_path):
    path = tmp_path / "ring.toml"
    path.write_text(RING)
    r = simulate.run(path)
    out = r.tracer_spreading()
    # measured 3.3 D on this ring (seed 0): advection by the oscillating flow and Taylor
    # dispersion; the bound leaves room for another seed's pattern
    assert out["D_eff_m2_per_s"] > 1.5e-10
    # the summary's: the fit over its window, the last ten periods.  Still faster than
    # diffusion (1.7 D measured), though slower than over the whole run: the tracer has
    # spread a fifth of the way to the ring's even spread by then, and sigma^2 bends
    # towards it (a small network's late rate reads low; tracer_spread says how far)
    summary = r.summary
    window = r.tracer_spreading(since=r.t[-1] - 10 * r.scene.period_s * (1 + 1e-9))
    assert summary["tracer_D_eff_m2_per_s"] == pytest.approx(window["D_eff_m2_per_s"], rel=1e-9)
    assert summary["tracer_D_eff_over_D"] == pytest.approx(window["D_eff_m2_per_s"] / 1e-10)
    assert summary["tracer_D_eff_over_D"] > 1.3
    # and over the whole run: the default fit
    assert summary["tracer_D_eff_run_m2_per_s"] == pytest.approx(out["D_eff_m2_per_s"], rel=1e-9)
    assert 0.1 < summary["tracer_spread"] < 0.5
    assert np.abs(amount(r) / amount(r)[0] - 1).max() < 1e-12
    saved = simulate.load_result(r.save(tmp_path / "ring.npz"))
    np.testing.assert_array_equal(saved.record.node_tracer, r.record.node_tracer)


def test_a_tube_carries_a_tracer_too(tmp_path):
    r = simulate.run("fig3", {"run.periods": 5, "tracer.width": 0.1})
    rec = r.record
    assert rec.tracer.shape == rec.eps.shape
    assert rec.tracer[0].argmax() == len(rec.z) // 2  # the middle by default
    volume = (1 + rec.eps) ** 2  # a periodic tube: every node owns a whole cell
    total = (volume * rec.tracer).sum(axis=1)
    assert np.abs(total / total[0] - 1).max() < 1e-12
    with pytest.raises(ValueError, match="not a network run with a \\[tracer\\]"):
        r.tracer_spreading()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (RING.replace('node = "0"', 'node = "q"'), 'node = "q" is not a node of the network'),
        (RING.replace('node = "0"', "position = 1.0"), "position is a tube's"),
        ('[tube]\nlength = 2.0\n[tracer]\nnode = "a"\n', "node is a network's"),
        ("[tube]\nlength = 2.0\n[tracer]\nposition = 3.0\n", "lies beyond the tube's length"),
        ("[tube]\nlength = 2.0\n[tracer]\nD = -1.0\n", "[tracer] D must be > 0"),
    ],
)
def test_a_bad_tracer_is_one_line(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SceneError, match=message.replace("[", r"\[").replace("(", r"\(")):
        load_scene(path)
