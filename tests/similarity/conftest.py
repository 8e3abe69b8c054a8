"""Shared systems and an independent re-check of Theorem 1 for the similarity tests.

The re-check rebuilds M(x, w) from the systems' ORIGINAL sympy right-hand sides (no lifting,
no abstraction) with its own Jacobians, composes W and Y with what their variables mean
(``sin(th)``), differentiates W(x) along f by sympy's chain rule, and evaluates with numpy at
random domain points.  It imports nothing from sos_sim.similarity.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from sos_sim.poly import to_sympy
from sos_sim.systems import Domain, System


def _entrywise(matrix: sp.Matrix, symbols, values, N) -> np.ndarray:
    out = np.zeros((N,) + matrix.shape)
    for i in range(matrix.rows):
        for j in range(matrix.cols):
            e = matrix[i, j]
            if e == 0:
                continue
            fn = sp.lambdify(symbols, e, modules="numpy")
            out[:, i, j] = np.broadcast_to(np.asarray(fn(*values), dtype=float), (N,))
    return out


def theorem1_min_eigenvalue(sigma1: System, sigma2: System, domain: Domain, result,
                            n: int = 10_000, seed: int = 1) -> tuple[float, float]:
    """(λ_min, max |M_ij|) of M over ``n`` random domain points, independently computed."""
    x = list(sigma1.states) + list(sigma2.states)
    w = list(sigma1.inputs) + list(sigma2.inputs) + list(sigma1.disturbances) + \
        list(sigma2.disturbances)
    f = sp.Matrix.vstack(sigma1.f, sp.Matrix(sigma2.f))
    n1, n2, m, q1, q2, p, qd = (sigma1.n, sigma2.n, sigma1.m, sigma1.q, sigma2.q, sigma1.p,
                                sigma2.qd)
    J = lambda F, v: F.jacobian(sp.Matrix(v)) if v else sp.zeros(F.rows, 0)  # noqa: E731
    A = sp.diag(J(sigma1.f, sigma1.states), J(sigma2.f, sigma2.states))
    B = sp.zeros(n1 + n2, 2 * m + q1 + q2)
    B[:n1, :m] = J(sigma1.f, sigma1.inputs)
    B[n1:, m:2 * m] = J(sigma2.f, sigma2.inputs)
    if q1:
        B[:n1, 2 * m:2 * m + q1] = J(sigma1.f, sigma1.disturbances)
    if q2:
        B[n1:, 2 * m + q1:] = J(sigma2.f, sigma2.disturbances)
    E = sp.Matrix.vstack(sp.zeros(n1, qd), sigma2.Ed)
    C = sp.Matrix.vstack(sp.Matrix.hstack(J(sigma1.g, sigma1.states), -J(sigma2.g, sigma2.states)),
                         sp.zeros(qd, n1 + n2))
    D = sp.Matrix.vstack(sp.zeros(p, qd), sp.eye(qd))
    table = {s.name: s for s in x}
    meaning = {k: sp.sympify(v, locals=table) for k, v in result.variables.items()}
    sub = lambda P: to_sympy(P, [sp.Symbol(v) for v in P.variables]).xreplace(  # noqa: E731
        {sp.Symbol(v): meaning[v] for v in P.variables})
    Wx = sub(result.W)
    Wdot = sp.zeros(n1 + n2, n1 + n2)
    for k, xk in enumerate(x):
        Wdot += Wx.diff(xk) * f[k]
    Yx = sub(result.Y) if qd else sp.zeros(0, n1 + n2)
    X = Wdot - Wx * A.T - A * Wx - E * Yx - Yx.T * E.T
    G = C * Wx + D * Yx
    c = result.constants
    Rinv = sp.diag(*([1] * p + [1 / c["eta"]] * qd))
    g, d, mu = c["gamma"], c["delta"], c["mu"]
    Q = sp.zeros(2 * m + q1 + q2)
    for i in range(m):
        Q[i, i] = Q[m + i, m + i] = g + d
        Q[i, m + i] = Q[m + i, i] = -g
    for i in range(2 * m, 2 * m + q1 + q2):
        Q[i, i] = mu
    M = sp.Matrix(sp.BlockMatrix([[X, G.T, B], [G, Rinv, sp.zeros(p + qd, B.cols)],
                                  [B.T, sp.zeros(B.cols, p + qd), Q]]).as_explicit())
    symbols = x + w
    rng = np.random.default_rng(seed)
    values = []
    for s in symbols:
        b = domain.bounds(s)
        values.append(rng.uniform(b[0], b[1], n) if b else rng.normal(size=n))
    Mv = _entrywise(M, symbols, values, n)
    return float(np.linalg.eigvalsh(Mv)[:, 0].min()), float(np.abs(Mv).max())


@pytest.fixture
def independent():
    return theorem1_min_eigenvalue


def linear(name: str, a: float = -1.0) -> System:
    """x' = a x + u, y = x (states/inputs named after ``name``)."""
    return System([f"x{name}"], [f"u{name}"], [f"{a}*x{name} + u{name}"], [f"x{name}"])


def cubic() -> System:
    """Σ1: x1' = -x1 - x1³ + u1, y1 = x1 (contracting)."""
    return System(["x1"], ["u1"], ["-x1 - x1**3 + u1"], ["x1"])


def driven(name: str = "2") -> System:
    """Σ2: x' = -x + u + ud, y = x, Ed = [[1]]."""
    return System([f"x{name}"], [f"u{name}"], [f"-x{name} + u{name}"], [f"x{name}"],
                  driving=[[1]])


@pytest.fixture
def systems():
    """Constructors of the small systems used across the similarity tests."""
    from types import SimpleNamespace

    return SimpleNamespace(linear=linear, cubic=cubic, driven=driven)
