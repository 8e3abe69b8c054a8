"""Minimal-energy paths of a Riemannian metric M(x): E(c) = ∫₀¹ c'(s)ᵀ M(c(s)) c'(s) ds.

For a constant metric the minimiser is the straight line (closed form).  Otherwise the path is
a polynomial of degree N in s, held by its values at the N+1 Chebyshev–Gauss–Lobatto nodes
(end points fixed), and E is computed by Gauss–Legendre quadrature and minimised over the
interior nodes with scipy.optimize (analytic gradient), warm-started from a previous path.
Why pseudospectral: smooth geodesics converge spectrally, so N ≈ 8–12 is enough and cheap.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Protocol

import numpy as np
from scipy.linalg import solve_triangular
from scipy.optimize import minimize

Array = np.ndarray


class RiemannianMetric(Protocol):
    """What the solver needs: M(X) (..., n, n), dM(X) (..., n, n, n) with k on axis −3."""

    is_constant: bool

    def M(self, X: Array) -> Array: ...

    def dM(self, X: Array) -> Array: ...


class CallableMetric:
    """A metric from callables; ``dM`` defaults to central finite differences of ``M``."""

    def __init__(self, M: Callable[[Array], Array], dM: Callable[[Array], Array] | None = None,
                 is_constant: bool = False, step: float = 1e-6):
        self._M, self._dM, self.is_constant, self.step = M, dM, is_constant, step

    def M(self, X: Array) -> Array:
        """Metric values at points X (..., n)."""
        return np.asarray(self._M(np.asarray(X, dtype=float)), dtype=float)

    def dM(self, X: Array) -> Array:
        """dM/dx_k at X, (..., n, n, n); analytic when given, else central differences."""
        X = np.asarray(X, dtype=float)
        if self._dM is not None:
            return np.asarray(self._dM(X), dtype=float)
        n = X.shape[-1]
        out = []
        for k in range(n):
            e = np.zeros(n)
            e[k] = self.step
            out.append((self.M(X + e) - self.M(X - e)) / (2 * self.step))
        return np.stack(out, axis=-3)


@lru_cache(maxsize=16)
def _spectral(degree: int, n_quad: int) -> tuple[Array, Array, Array, Array, Array]:
    """CGL nodes s_j on [0, 1], Gauss–Legendre (s_q, ω_q), value and derivative matrices."""
    j = np.arange(degree + 1)
    nodes = 0.5 * (1 - np.cos(np.pi * j / degree))
    bary = (-1.0) ** j
    bary[[0, -1]] *= 0.5
    diff = nodes[:, None] - nodes[None, :]
    np.fill_diagonal(diff, 1.0)
    D = (bary[None, :] / bary[:, None]) / diff
    np.fill_diagonal(D, 0.0)
    np.fill_diagonal(D, -D.sum(axis=1))
    xg, wg = np.polynomial.legendre.leggauss(n_quad)
    sq, wq = 0.5 * (xg + 1), 0.5 * wg
    Phi = _interpolation(nodes, bary, sq)
    return nodes, sq, wq, Phi, Phi @ D


def _interpolation(nodes: Array, bary: Array, s: Array) -> Array:
    """Barycentric interpolation matrix from node values to values at s (no s on a node)."""
    diff = s[:, None] - nodes[None, :]
    hit = np.isclose(diff, 0.0, atol=1e-15)
    diff[hit] = 1.0
    rows = bary[None, :] / diff
    rows /= rows.sum(axis=1, keepdims=True)
    for q, jn in zip(*np.nonzero(hit)):
        rows[q] = 0.0
        rows[q, jn] = 1.0
    return rows


@dataclass(frozen=True, eq=False)
class Geodesic:
    """A path from ``points[0]`` to ``points[-1]``: node values, energy, quadrature data."""

    nodes: Array        # (N+1,) CGL parameters s_j in [0, 1]
    points: Array       # (N+1, n) c(s_j)
    energy: float
    s_quad: Array       # (Q,) Gauss–Legendre points
    weights: Array      # (Q,) their weights (sum 1)
    c_quad: Array       # (Q, n) c(s_q)
    dc_quad: Array      # (Q, n) c'(s_q)
    straight: bool      # closed form (constant metric)
    success: bool = True
    message: str = ""
    iterations: int = 0

    @property
    def degree(self) -> int:
        """Polynomial degree N of the path."""
        return len(self.nodes) - 1

    def __call__(self, s: Array | float) -> Array:
        """c(s) for s in [0, 1] (array (..., n))."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        j = np.arange(len(self.nodes))
        bary = (-1.0) ** j
        bary[[0, -1]] *= 0.5
        return _interpolation(self.nodes, bary, s.ravel()) @ self.points

    def integrate(self, F: Callable[[Array], Array]) -> Array:
        """∫₀¹ F(c(s)) c'(s) ds by the quadrature; F maps (Q, n) to (Q, r, n)."""
        values = np.asarray(F(self.c_quad), dtype=float)
        return np.einsum("q,qrn,qn->r", self.weights, values, self.dc_quad)


def _pack(nodes: Array, points: Array, energy: float, n_quad: int, straight: bool,
          **info: Any) -> Geodesic:
    _, sq, wq, Phi, dPhi = _spectral(len(nodes) - 1, n_quad)
    return Geodesic(nodes, points, float(energy), sq, wq, Phi @ points, dPhi @ points, straight,
                    **info)


def straight_line(a: Array, b: Array, M: Array, degree: int = 10,
                  n_quad: int | None = None) -> Geodesic:
    """The geodesic of a constant metric M: c(s) = a + s (b − a), E = (b−a)ᵀ M (b−a)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    nodes = _spectral(degree, n_quad or 2 * degree)[0]
    d = b - a
    return _pack(nodes, a + nodes[:, None] * d, d @ M @ d, n_quad or 2 * degree, True)


def path_energy(points: Array, metric: RiemannianMetric, n_quad: int | None = None) -> float:
    """E of the degree-N polynomial path through CGL node values ``points`` (N+1, n)."""
    degree = len(points) - 1
    _, _, wq, Phi, dPhi = _spectral(degree, n_quad or 2 * degree)
    v = dPhi @ points
    return float(np.einsum("q,qi,qij,qj->", wq, v, metric.M(Phi @ points), v))


def geodesic(a: Array, b: Array, metric: RiemannianMetric, degree: int = 10,
             n_quad: int | None = None, warm: Geodesic | Array | None = None,
             method: str = "BFGS", maxiter: int = 500, tol: float = 1e-8) -> Geodesic:
    """The minimal-energy path from a to b (closed form when ``metric.is_constant``).

    ``warm``: a previous path (same degree) whose shape is reused, its end points moved to a, b.
    The interior nodes are preconditioned by the energy's Hessian for the metric frozen along
    the start path (so a constant metric is solved in one step); the run stops when the
    preconditioned gradient is below ``tol·√E``.  ``method``: any gradient method of
    scipy.optimize.minimize (BFGS, L-BFGS-B, SLSQP, ...).
    """
    a, b = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    n_quad = n_quad or 2 * degree
    if getattr(metric, "is_constant", False) or np.array_equal(a, b):
        return straight_line(a, b, metric.M(a), degree, n_quad)
    nodes, _, wq, Phi, dPhi = _spectral(degree, n_quad)
    line = a + nodes[:, None] * (b - a)
    start = line
    if warm is not None:
        prev = warm.points if isinstance(warm, Geodesic) else np.asarray(warm, dtype=float)
        if prev.shape == line.shape:
            start = prev + (1 - nodes)[:, None] * (a - prev[0]) + nodes[:, None] * (b - prev[-1])
    e_line = path_energy(line, metric, n_quad)
    e_start = path_energy(start, metric, n_quad) if start is not line else e_line
    if not np.isfinite(e_start) or e_start > e_line:
        start, e_start = line, e_line
    if degree < 2:
        return _pack(nodes, line, e_line, n_quad, False)
    n, inner = len(a), dPhi[:, 1:-1]
    H = np.einsum("q,qa,qb,qij->aibj", 2 * wq, inner, inner, metric.M(Phi @ start))
    try:
        L = np.linalg.cholesky(H.reshape((degree - 1) * n, -1))
    except np.linalg.LinAlgError:
        raise ValueError(f"the metric is not positive definite along the path from {a} to {b} "
                         "(is W ⪰ α I violated there, e.g. outside the certificate's domain?)"
                         ) from None
    z0 = start[1:-1].ravel()

    def full(xi: Array) -> Array:
        pts = np.empty((degree + 1, n))
        pts[0], pts[-1] = a, b
        pts[1:-1] = (z0 + solve_triangular(L, xi, trans="T", lower=True)).reshape(-1, n)
        return pts

    def fun(xi: Array) -> tuple[float, Array]:
        pts = full(xi)
        p, v = Phi @ pts, dPhi @ pts
        M = metric.M(p)
        Mv = np.einsum("qij,qj->qi", M, v)
        energy = float(np.einsum("q,qi,qi->", wq, v, Mv))
        gp = np.einsum("q,qi,qkij,qj->qk", wq, v, metric.dM(p), v)
        grad = Phi.T @ gp + dPhi.T @ (2 * wq[:, None] * Mv)
        return energy, solve_triangular(L, grad[1:-1].ravel(), lower=True)

    gtol = tol * np.sqrt(e_start)
    opts = {"maxiter": maxiter, "gtol": gtol}
    if method == "L-BFGS-B":
        opts["ftol"] = 1e-15
    elif method == "SLSQP":
        opts = {"maxiter": maxiter, "ftol": gtol ** 2}
    res = minimize(fun, np.zeros_like(z0), jac=True, method=method, options=opts)
    pts, energy = full(res.x), float(res.fun)
    if not energy <= e_start:  # never return a worse path than the start
        pts, energy = start, e_start
    return _pack(nodes, pts, energy, n_quad, False, success=bool(res.success),
                 message=str(res.message), iterations=int(res.nit))
