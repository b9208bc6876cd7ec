"""The compiled travelling-wave tendency against a 30-digit evaluation of the same equations.

``simulate.travelling.jacobian.tendency`` on a smooth state of ``n`` points
(the paper's model, L = λ_lin ``n``/64) against the same discrete tendency in
mpmath at 30 digits (the DFT as a matrix, the elliptic operator on the Fourier
coefficients solved by LU), from the same double-precision state and
parameters; prints the largest difference relative to max ``|F|``.  With
``--length`` also ``dF/dL`` against a central difference of the reference at
45 digits (h = 1e-18 L).  Command::

    python tests/benchmarks/travelling_reference.py 64 256 [--length]

64 points take seconds, 256 several minutes (the 30-digit solve).  Not
collected by pytest.
"""

from __future__ import annotations

import argparse
import sys

import mpmath as mp
import numpy as np


def reference(disc, Y, L):
    """The tendency ``(2, n)`` of ``disc``'s model at the state ``Y``, length ``L``, in mpmath."""
    n, T = disc.n, disc.terms
    A = np.array([mp.mpf(float(v)) for v in Y[0]], dtype=object)
    G = np.array([mp.mpf(float(v)) for v in Y[1]], dtype=object)
    E = np.array([mp.sqrt(a) - 1 for a in A], dtype=object)
    P, m, c = T.stress(E, G), T.mobility(E), T.viscous(E)
    r = np.arange(n)
    signed = np.where(r < n // 2, r, r - n)
    ik = np.array([mp.mpc(0, 0 if s == -n // 2 else 2 * mp.pi * s / L) for s in signed])
    keep = np.isin(np.abs(signed), disc.modes)
    W = np.array([[mp.expj(-2 * mp.pi * ((i * j) % n) / n) for j in r] for i in r], dtype=object)
    Wi = W.conj().T / n

    def real(v):
        return np.array([mp.re(x) for x in v], dtype=object)

    def dz(f):
        return real(Wi.dot(ik * W.dot(f)))

    lag = (r[:, None] - r[None, :]) % n
    c_hat, m_hat = W.dot(c) / n, W.dot(m) / n
    op = mp.matrix(n, n)
    for i in range(n):
        for j in range(n):  # c - d/dz m d/dz on the coefficients
            op[i, j] = c_hat[lag[i, j]] - ik[i] * m_hat[lag[i, j]] * ik[j]
    s_hat = mp.lu_solve(op, mp.matrix(list(W.dot(c * P))))
    q = -m * real(Wi.dot(ik * np.array([s_hat[i] for i in range(n)], dtype=object)))
    dA = -dz(q)
    dg = T.reaction(E, G)
    ct = G / A
    F = 0
    if T.advects:
        F = ct * q
    if T.dispersivity is not None:
        F = F - T.dispersivity(q * q / A) * A * dz(ct)
    if T.advects or T.dispersivity is not None:
        dg = dg - dz(F)
    return np.array([real(Wi.dot(keep * W.dot(f))) for f in (dA, dg)])


def main() -> None:
    from simulate.scenes.reading import load_scene
    from simulate.travelling import jacobian as jac
    from simulate.travelling.continuation import discretisation

    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("n", type=int, nargs="+")
    p.add_argument("--length", action="store_true", help="also dF/dL (45 digits)")
    a = p.parse_args()
    scene = load_scene("fig3", ["tube.length=1.0", 'numerics.method="spectral"'])
    for n in a.n:
        disc = discretisation(scene, scene.lambda_lin_m * n / 64, n)
        x = 2 * np.pi * np.arange(n) / n
        eps = 0.06 * np.sin(x) + 0.03 * np.cos(2 * x + 1.0)
        g = (1 + eps) ** 2 * (1 + 0.1 * np.cos(x + 0.3))
        Y = (disc.projector @ np.stack([(1 + eps) ** 2, g]).T).T
        mp.mp.dps = 30
        ref = reference(disc, Y, mp.mpf(disc.L)).astype(float)
        err = np.abs(jac.tendency(disc, Y) - ref).max() / np.abs(ref).max()
        print(f"n = {n}: tendency {err:.2e} of max |F|", flush=True)
        if a.length:
            mp.mp.dps = 45
            L, h = mp.mpf(disc.L), mp.mpf(disc.L) * mp.mpf(10) ** -18
            d = ((reference(disc, Y, L + h) - reference(disc, Y, L - h)) / (2 * h)).astype(float)
            dL = jac.jacobian(disc, Y)[1]
            print(f"n = {n}: dF/dL {np.abs(dL - d).max() / np.abs(d).max():.2e}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
