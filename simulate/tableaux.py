r"""The explicit embedded Runge--Kutta pairs of :mod:`simulate.stepper` and their dense output.

Coefficients as data, with their source:

* ``dopri5``: Dormand & Prince (1980), *J. Comput. Appl. Math.* 6, 19--26;
  order 5 with an embedded order-4 error estimate, FSAL.  Dense output: the
  order-4 continuous extension of Shampine (1986), *Math. Comp.* 46, 135--150,
  in the form of Hairer, Nørsett & Wanner, *Solving ODEs I*, II.6 and their
  code DOPRI5 (``CONTD5``, coefficients ``d``).
* ``bs32``: Bogacki & Shampine (1989), *Appl. Math. Lett.* 2, 321--325;
  order 3 with an embedded order-2 estimate, FSAL.  Dense output: the cubic
  Hermite interpolant of the end values and slopes (order 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Tableau", "TABLEAUX", "dense_output", "combine"]


def combine(coeffs, ks):
    """``sum_j coeffs[j] * ks[j]`` over the nonzero coefficients, in one buffer."""
    out = None
    for cj, kj in zip(coeffs, ks, strict=False):
        if cj == 0.0:
            continue
        if out is None:
            out = cj * kj
        else:
            out += cj * kj
    return out


@dataclass(frozen=True)
class Tableau:
    """Butcher tableau of an explicit embedded pair (``b`` the propagated weights).

    ``dense`` holds the coefficients of the continuous extension (``None``:
    cubic Hermite); ``beta`` is the PI controller's gain on the previous error.
    """

    name: str
    order: int
    c: tuple[float, ...]
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    b_hat: tuple[float, ...]
    fsal: bool
    dense: tuple[float, ...] | None = None
    beta: float = 0.04


TABLEAUX: dict[str, Tableau] = {
    "dopri5": Tableau(
        name="dopri5",
        order=5,
        c=(0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0),
        a=(
            (),
            (1 / 5,),
            (3 / 40, 9 / 40),
            (44 / 45, -56 / 15, 32 / 9),
            (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
            (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
            (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
        ),
        b=(35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0),
        b_hat=(
            5179 / 57600,
            0.0,
            7571 / 16695,
            393 / 640,
            -92097 / 339200,
            187 / 2100,
            1 / 40,
        ),
        fsal=True,
        # Shampine's continuous extension as in DOPRI5's CONTD5: d1..d7 (d2 = 0).
        dense=(
            -12715105075 / 11282082432,
            0.0,
            87487479700 / 32700410799,
            -10690763975 / 1880347072,
            701980252875 / 199316789632,
            -1453857185 / 822651844,
            69997945 / 29380423,
        ),
        beta=0.04,
    ),
    "bs32": Tableau(
        name="bs32",
        order=3,
        c=(0.0, 1 / 2, 3 / 4, 1.0),
        a=((), (1 / 2,), (0.0, 3 / 4), (2 / 9, 1 / 3, 4 / 9)),
        b=(2 / 9, 1 / 3, 4 / 9, 0.0),
        b_hat=(7 / 24, 1 / 4, 1 / 3, 1 / 8),
        fsal=True,
        dense=None,
        beta=0.04,
    ),
}


def _col(v: np.ndarray) -> np.ndarray:
    return v[:, None, None]


def dense_output(tab: Tableau, theta, h, y0, y1, ks, f1):
    """The continuous extension at ``t0 + theta h`` (``theta``, ``h`` shape ``(M,)``)."""
    th = _col(theta)
    hb = _col(h)
    dy = y1 - y0
    if tab.dense is None:  # cubic Hermite on (y0, f0), (y1, f1)
        return y0 + th * (dy + (th - 1) * ((1 - 2 * th) * dy + hb * ((th - 1) * ks[0] + th * f1)))
    r3 = hb * ks[0] - dy
    r4 = dy - hb * f1 - r3
    r5 = hb * combine(tab.dense, ks)
    return y0 + th * (dy + (1 - th) * (r3 + th * (r4 + (1 - th) * r5)))
