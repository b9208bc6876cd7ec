"""``stability dispersion --plot``: the picture holds the dispersion relation, marked."""

from __future__ import annotations

import math

import matplotlib.image
import numpy as np
import pytest

import stability
from stability.cli import main
from stability.dispersion_plot import DEFAULT_KA, draw_dispersion


def _not_blank(path) -> None:
    pixels = matplotlib.image.imread(path)[..., :3]
    assert pixels.std() > 0.05, f"{path} is blank"


def test_the_lines_are_the_eigenvalues_and_lambda_lin_is_marked():
    r = stability.analyse()
    k = DEFAULT_KA / r.parameters.a
    s = stability.dispersion(k)
    fig = draw_dispersion(k, s, r)
    top, bottom = fig.axes[:2]
    re_plus, re_minus = top.get_lines()[:2]
    np.testing.assert_array_equal(re_plus.get_xdata(), k)
    np.testing.assert_array_equal(re_plus.get_ydata(), s[:, 0].real)
    np.testing.assert_array_equal(re_minus.get_ydata(), s[:, 1].real)
    np.testing.assert_array_equal(bottom.get_lines()[0].get_ydata(), s[:, 0].imag)
    marks = [line.get_xdata()[0] for line in top.get_lines() if line.get_linestyle() == ":"]
    assert marks == [pytest.approx(2 * math.pi / r.lambda_lin_m)]
    # The stationary band reaching k -> oo starts at its edge.
    spans = [p for p in top.patches if p.get_label() == "stationary band"]
    assert len(spans) == 1
    assert spans[0].get_x() == pytest.approx(r.stationary_band_edge_k_per_m)


def test_cli_writes_the_picture(tmp_path, capsys):
    out = tmp_path / "disp.png"
    assert main(["dispersion", "--plot", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    _not_blank(out)
    # Given wavenumbers and a stable coupling (no lambda_lin to mark) draw too.
    pdf = tmp_path / "disp.pdf"
    argv = ["dispersion", "--k", "884,2000", "--coupling", "integrated", "--plot", str(pdf)]
    assert main(argv) == 0 and pdf.read_bytes().startswith(b"%PDF")


@pytest.mark.parametrize(
    ("name", "said"),
    [("disp.xyz", "unknown picture format"), ("no/such/dir/d.png", "cannot write")],
)
def test_bad_plot_file_is_one_line_exit_2(tmp_path, capsys, name, said):
    assert main(["dispersion", "--plot", str(tmp_path / name)]) == 2
    err = capsys.readouterr().err
    assert said in err and "--plot" in err and len(err.strip().splitlines()) == 1
