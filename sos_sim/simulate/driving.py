"""The driving input of Theorem 1: ud(x) = ∫₀¹ K(c(s)) c'(s) ds along a geodesic of M = W⁻¹.

Sign convention (checked against the LMI, see below): c runs from the target x* = (x1, P x1)
at s = 0 to the composite state x = (x1, x2) at s = 1, so for constant W and Y

    ud = K (x − x*) = K2 (x2 − P x1).

Why this direction: with Y = K W the (1,1) block of Theorem 1's M is
Ẇ − W(A + EK)ᵀ − (A + EK)W, i.e. the certificate proves contraction of δẋ = (A + EK) δx, the
differential law δud = +K δx.  Integrating δud = K c' from x* (where ud = 0, the paper's
d(t, 0) = 0 with w = 0) to x gives the formula above.  theory.md and the paper's proof write the
path "from x to x*" (ud = K (x* − x)); that is −δud = K δx and destabilises: for Σ1 = Σ2 =
(x' = −x + u), W = I, Y = [2, −2] certifies M ⪰ 0 but K (x* − x) gives the error pole +1.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .geodesic import Geodesic, geodesic
from .metric import Metric

Array = np.ndarray


def missing_embedding_message(n1: int, n2: int) -> str:
    """Why ud and b cannot be evaluated without P when Σ2 has fewer states than Σ1."""
    example = [[int(i == j) for j in range(n1)] for i in range(n2)]
    return ("the certificate has no embedding P (n2 x n1) and Σ2 has fewer states than Σ1 "
            "(n2 < n1): the driving input needs the target x* = (x1, P x1); pass "
            f"embedding=... / --embedding '[[...]]' (here n2 = {n2}, n1 = {n1}: a {n2} x {n1} "
            f"matrix, e.g. --embedding '{example}')")


def default_embedding(n1: int, n2: int) -> Array:
    """P = [I; 0] (n2 × n1), the certificate format's default embedding (n2 >= n1 only)."""
    if n2 < n1:
        raise ValueError(missing_embedding_message(n1, n2))
    return np.vstack([np.eye(n1), np.zeros((n2 - n1, n1))])


def as_embedding(value: Any, n1: int, n2: int, what: str = "the embedding P") -> Array:
    """``value`` as a finite n2 × n1 float array; ValueError naming ``what`` and the shape."""
    expected = f"a finite n2 x n1 = {n2} x {n1} matrix"
    try:
        cells = np.array(value, dtype=object)
    except ValueError:                          # ragged rows on some numpy versions
        cells = np.empty(0, dtype=object)
    if cells.shape != (n2, n1):
        found = " x ".join(map(str, cells.shape)) if cells.ndim else "a scalar"
        if cells.dtype == object and cells.ndim == 1 and any(isinstance(c, list) for c in cells):
            found = "rows of unequal lengths"
        raise ValueError(f"{what} must be {expected} (n2 rows of n1 numbers), got "
                         f"{'shape ' if found[0].isdigit() else ''}{found}")
    bad = [c for c in cells.flat if isinstance(c, bool)
           or not isinstance(c, (int, float, np.integer, np.floating))]
    if bad:
        raise ValueError(f"{what} must be {expected} of numbers, got the entry {bad[0]!r}")
    P = cells.astype(float)
    if not np.all(np.isfinite(P)):
        raise ValueError(f"{what} must be {expected}, got non-finite entries")
    return P


def resolve_embedding(n1: int, n2: int, given: Any = None, stored: Any = None) -> Array:
    """P of x* = (x1, P x1): ``given`` (an argument), else ``stored`` (the certificate's), else
    the default [I; 0] when n2 >= n1; ValueError (:func:`missing_embedding_message`) when
    n2 < n1 and neither is there."""
    if given is not None:
        return as_embedding(given, n1, n2, "embedding")
    if stored is not None:
        return as_embedding(stored, n1, n2, "the certificate's embedding ($.problem.embedding)")
    return default_embedding(n1, n2)


def target_state(x: Array, n1: int, P: Array) -> Array:
    """x* = (x1, P x1) for composite states x (..., n1 + n2)."""
    x = np.asarray(x, dtype=float)
    x1 = x[..., :n1]
    return np.concatenate([x1, x1 @ np.asarray(P, dtype=float).T], axis=-1)


class DrivingLaw:
    """ud(x) of Theorem 1 for one certificate; remembers the last geodesic as a warm start."""

    def __init__(self, metric: Metric, n1: int, P: Array | None = None, degree: int = 10,
                 n_quad: int | None = None, **solver: Any):
        self.metric, self.n1 = metric, n1
        n2 = metric.n - n1
        self.P = default_embedding(n1, n2) if P is None else as_embedding(P, n1, n2)
        self.degree, self.n_quad, self.solver = degree, n_quad, solver
        self.constant = metric.is_constant and metric.Y_poly.is_constant
        self.last: Geodesic | None = None
        self.solves = self.unconverged = 0     # geodesic solves, and those scipy flagged
        if self.constant:
            self._K = metric.K(np.zeros(metric.n))

    def geodesic(self, x: Array) -> Geodesic:
        """The minimal-energy path from x*(x) to x (warm-started from the previous call)."""
        x = np.asarray(x, dtype=float)
        path = geodesic(target_state(x, self.n1, self.P), x, self.metric, self.degree,
                        self.n_quad, warm=self.last, **self.solver)
        if not path.straight:
            self.last = path
            self.solves += 1
            self.unconverged += not path.success
        return path

    def __call__(self, x: Array) -> Array:
        """ud at the composite state x (qd,)."""
        x = np.asarray(x, dtype=float)
        if self.constant:
            return self._K @ (x - target_state(x, self.n1, self.P))
        return self.geodesic(x).integrate(self.metric.K)

    def energy(self, x: Array) -> float:
        """The Riemannian energy E(x*, x) of the geodesic: b of Definition 3 at x(0)."""
        x = np.asarray(x, dtype=float)
        if self.metric.is_constant:
            d = x - target_state(x, self.n1, self.P)
            return float(d @ self.metric.M(x) @ d)
        return self.geodesic(x).energy


def driving_input(metric: Metric, x: Array, n1: int, P: Array | None = None,
                  degree: int = 10) -> tuple[Array, Geodesic]:
    """One-shot ud(x) and its geodesic (from x* to x); see :class:`DrivingLaw` for the sign."""
    law = DrivingLaw(metric, n1, P, degree)
    path = law.geodesic(x)
    return path.integrate(metric.K), path
