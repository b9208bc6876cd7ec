"""Fig 1B: regions of uniform state, stationary pattern and oscillatory pattern.

What it shows
    The plane of the paper's dimensionless groups α (x-axis, moved by
    ``eps_sigma``) and β (y-axis, moved by ``eps_c``), all other parameters at
    the paper's values.  Each of 150 x 150 points is classified from the exact
    dispersion relation by its fastest-growing mode with wavelength ≥ 10 a*
    (where lubrication theory holds): uniform if Re s ≤ 0, oscillatory pattern
    if that mode is a complex pair, stationary pattern otherwise.  Hatching
    marks the points that also have a stationary short-wave band (a positive
    real eigenvalue at λ < 10 a*; Re s → (σ0/ε_σ − E)/η as k → ∞), which is
    every point with α > 0.  Over it: the paper's closed-form boundaries α = 1
    and β = 1 + α², and the paper's parameter point (α = 1.39, β = 12.65).

Command
    ``python figures/fig1b_phase_diagram.py`` (same as
    ``stability phase-diagram -o figures/fig1b_phase_diagram.png``); writes the
    PNG and a PDF beside it.  ``--quick`` uses a 40 x 40 grid.

Runtime
    About 3 s with a warm derivation cache (1.3 s of it the 150 x 150 grid),
    about 8 s with an empty one (``ACTIVE_TUBE_CACHE``); ``--quick`` 2 s.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import stability

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    """Write ``fig1b_phase_diagram.png`` and ``.pdf`` (next to this script by default)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("-o", "--output", type=Path, default=HERE / "fig1b_phase_diagram.png")
    parser.add_argument("--quick", action="store_true", help="a coarse 40x40 grid")
    args = parser.parse_args(argv)
    diagram = stability.compute_phase_diagram(quick=args.quick)
    paths = diagram.plot(args.output)  # the PNG and the PDF
    print(f"wrote {', '.join(map(str, paths))} ({diagram.seconds:.2f} s); {diagram.counts()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
