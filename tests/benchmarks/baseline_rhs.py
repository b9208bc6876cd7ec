"""The baselines a user would write (issue 5, section 2): method-of-lines right-hand sides
of the finite-volume system, from the equations, independent of :mod:`simulate`.

* ``numpy``: slice- and roll-based staggered differences; the elliptic solve for the
  total stress by ``scipy.linalg.solve_banded`` (cyclic: two right-hand sides and
  Sherman--Morrison);
* ``numba``: the same as one ``@njit`` kernel (Thomas algorithm);

each for a periodic tube (``n`` nodes) and a closed one (``n + 1`` nodes; radius and
concentration held at both ends, the stress there ``s = P``), on
``y = concatenate(A, g)`` as ``scipy.integrate.solve_ivp`` wants it.  Every builder
returns ``f(t, y)`` with a ``counter`` dict (``nfev``) attached; the numba ones
return ``None`` if numba cannot be imported (``pip install -e '.[bench]'``).

The benchmarks check each against the engine's right-hand side (``build_solver``) with
``regularisation = "resolve"`` (the same semi-discrete system) before timing it.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_banded

__all__ = ["make_numpy_rhs", "make_numba_rhs", "BUILDERS"]


def _constants(p):
    return dict(
        E=p.E,
        kappa=p.kappa,
        sigma0=p.sigma0,
        eps_s=p.eps_sigma,
        eps_c=p.eps_c,
        eta=p.eta,
        D=p.D,
        a=p.a,
        r=2 * p.d_c / p.a,
        m0=p.a**2 / (8 * p.mu),
    )


# --- numpy --------------------------------------------------------------------------------
def make_numpy_rhs(p, n: int, L: float, boundary: str = "periodic"):
    """``f(t, y)`` of the finite-volume system in numpy."""
    k = _constants(p)
    dz = L / n
    periodic = boundary == "periodic"
    size = n if periodic else n + 1
    ab = np.zeros((3, size))
    u = np.zeros(size)
    counter = {"nfev": 0}

    def solve_cyclic(mfd, c, d):
        # rows: -mfd[i-1] s[i-1] + (c + mfd[i-1] + mfd[i]) s[i] - mfd[i] s[i+1], indices mod n
        lower, upper = -np.roll(mfd, 1), -mfd
        diag = c + mfd + np.roll(mfd, 1)
        gamma = -diag[0]
        alpha, beta = lower[0], upper[-1]  # corners (0, n-1) and (n-1, 0)
        ab[0, 1:] = upper[:-1]
        ab[1] = diag
        ab[1, 0] = diag[0] - gamma
        ab[1, -1] = diag[-1] - alpha * beta / gamma
        ab[2, :-1] = lower[1:]
        u[0], u[-1] = gamma, beta
        yz = solve_banded((1, 1), ab, np.stack([d, u], axis=1), check_finite=False)
        y, z = yz[:, 0], yz[:, 1]
        vy = y[0] + alpha / gamma * y[-1]
        vz = z[0] + alpha / gamma * z[-1]
        return y - (vy / (1 + vz)) * z

    def solve_closed(mfd, c, d):
        # fixed end rows read c s = c P; interior rows as in the periodic case
        ab[:] = 0.0
        ab[1] = c
        ab[1, 1:-1] += mfd[:-1] + mfd[1:]
        ab[0, 2:] = -mfd[1:]  # upper diagonal of rows 1 .. n-1
        ab[2, :-2] = -mfd[:-1]  # lower diagonal of rows 1 .. n-1
        return solve_banded((1, 1), ab, d, check_finite=False)

    if periodic:

        def face(f):
            return 0.5 * (f + np.roll(f, -1))

        def grad(f):
            return (np.roll(f, -1) - f) / dz

        def div(F):
            return (F - np.roll(F, 1)) / dz

        solve = solve_cyclic
    else:

        def face(f):
            return 0.5 * (f[1:] + f[:-1])

        def grad(f):
            return (f[1:] - f[:-1]) / dz

        def div(F):
            out = np.zeros(size)
            out[1:-1] = (F[1:] - F[:-1]) / dz
            return out

        solve = solve_closed

    def rhs(t, y):
        counter["nfev"] += 1
        A, g = y[:size], y[size:]
        eps = np.sqrt(A) - 1
        P = k["E"] * eps + k["kappa"] * eps**3 + k["sigma0"] * (g / A) * (1 - eps / k["eps_s"])
        m = k["m0"] * (1 + eps) ** 4
        c = 2 * (1 + eps) / k["eta"]
        mf = face(m)
        sigma = solve(mf / dz**2, c, c * P)
        q = -mf * grad(sigma)
        ct = g / A
        Af = face(A)
        disp = k["D"] + k["a"] ** 2 * (q * q / Af) / (48 * k["D"])
        F = face(ct) * q - disp * Af * grad(ct)
        dA = -div(q)
        dg = k["r"] * ((1 + eps) * (1 + eps / k["eps_c"]) - g / (1 + eps)) - div(F)
        if not periodic:
            dg[0] = dg[-1] = 0.0  # the ends hold their concentration
        return np.concatenate([dA, dg])

    rhs.counter = counter
    return rhs


# --- numba --------------------------------------------------------------------------------
def make_numba_rhs(p, n: int, L: float, boundary: str = "periodic"):
    """The same right-hand side as one compiled kernel, or ``None`` without numba."""
    try:
        import numba
    except ImportError:
        return None
    k = _constants(p)
    E, kappa, sigma0, eps_s, eps_c = k["E"], k["kappa"], k["sigma0"], k["eps_s"], k["eps_c"]
    eta, D, a, r, m0 = k["eta"], k["D"], k["a"], k["r"], k["m0"]
    dz = L / n
    periodic = boundary == "periodic"
    size = n if periodic else n + 1
    faces = n  # periodic: face i between nodes i and i+1 (mod n); closed: n inner faces

    @numba.njit(cache=False)
    def kernel(y, out):
        A = y[:size]
        g = y[size:]
        eps = np.empty(size)
        c = np.empty(size)
        d = np.empty(size)
        for i in range(size):
            e = np.sqrt(A[i]) - 1.0
            eps[i] = e
            c[i] = 2 * (1 + e) / eta
            d[i] = c[i] * (E * e + kappa * e**3 + sigma0 * (g[i] / A[i]) * (1 - e / eps_s))
        mf = np.empty(faces)
        for i in range(faces):
            j = (i + 1) % size
            mf[i] = 0.5 * m0 * ((1 + eps[i]) ** 4 + (1 + eps[j]) ** 4)
        inv = 1.0 / (dz * dz)
        lo = np.zeros(size)
        di = c.copy()
        up = np.zeros(size)
        if periodic:
            for i in range(size):
                lo[i] = -mf[i - 1] * inv
                up[i] = -mf[i] * inv
                di[i] += (mf[i] + mf[i - 1]) * inv
        else:
            for i in range(1, size - 1):
                lo[i] = -mf[i - 1] * inv
                up[i] = -mf[i] * inv
                di[i] += (mf[i] + mf[i - 1]) * inv
        # cyclic corners by Sherman-Morrison (periodic); plain Thomas otherwise
        gamma = -di[0]
        alpha = lo[0] if periodic else 0.0
        beta = up[size - 1] if periodic else 0.0
        bb = di.copy()
        zv = np.zeros(size)
        if periodic:
            bb[0] -= gamma
            bb[size - 1] -= alpha * beta / gamma
            zv[0] = gamma
            zv[size - 1] = beta
        cp = np.empty(size)
        yv = d.copy()
        cp[0] = up[0] / bb[0]
        yv[0] /= bb[0]
        zv[0] /= bb[0]
        for i in range(1, size):
            den = bb[i] - lo[i] * cp[i - 1]
            cp[i] = up[i] / den
            yv[i] = (yv[i] - lo[i] * yv[i - 1]) / den
            zv[i] = (zv[i] - lo[i] * zv[i - 1]) / den
        for i in range(size - 2, -1, -1):
            yv[i] -= cp[i] * yv[i + 1]
            zv[i] -= cp[i] * zv[i + 1]
        sigma = yv
        if periodic:
            fac = (yv[0] + alpha / gamma * yv[size - 1]) / (
                1 + zv[0] + alpha / gamma * zv[size - 1]
            )
            sigma = yv - fac * zv
        q = np.empty(faces)
        F = np.empty(faces)
        for i in range(faces):
            j = (i + 1) % size
            q[i] = -mf[i] * (sigma[j] - sigma[i]) / dz
            ci, cj = g[i] / A[i], g[j] / A[j]
            Af = 0.5 * (A[i] + A[j])
            disp = D + a * a * (q[i] * q[i] / Af) / (48 * D)
            F[i] = 0.5 * (ci + cj) * q[i] - disp * Af * (cj - ci) / dz
        for i in range(size):
            e = eps[i]
            if periodic or 0 < i < size - 1:
                out[i] = -(q[i] - q[i - 1]) / dz
                reaction = r * ((1 + e) * (1 + e / eps_c) - g[i] / (1 + e))
                out[size + i] = reaction - (F[i] - F[i - 1]) / dz
            else:
                out[i] = 0.0
                out[size + i] = 0.0
        return out

    counter = {"nfev": 0}

    def rhs(t, y):
        counter["nfev"] += 1
        return kernel(y, np.empty(2 * size))

    rhs.counter = counter
    rhs(0.0, np.ones(2 * size))  # compile, untimed
    return rhs


#: library name -> builder
BUILDERS = {"numpy": make_numpy_rhs, "numba": make_numba_rhs}
