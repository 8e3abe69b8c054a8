"""Sampled re-check of Theorem 1 with the original (unlifted, unabstracted) functions.

A sanity check, not a proof: M(x, w) is rebuilt with numpy from the composite's own sympy
matrices at random points of the domain, W and Y are evaluated through what their variables
mean (``sin_th`` -> sin(th)), and Ẇ = Σ_z ∂W/∂z · ż with ż = ∇z(x) · f(x).  The smallest
eigenvalue is reported as is and after the congruence D^{-1/2} M D^{-1/2}, D = diag(M).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..certificate import TOLERANCES, UNBOUNDED_LAW
from ..poly import PolynomialMatrix
from ..systems import Composite, Domain, jacobian
from ..systems.intervals import drop_dirac

CHUNK_ENTRIES = 2e7
KILLING_TOLERANCE = TOLERANCES.killing


@dataclass
class SampleCheck:
    """Smallest eigenvalue of D^{-1/2} M D^{-1/2} over sampled points (``passed`` when it is
    >= -tolerance: a scale-free test), and λ_min(M) itself at the point where that is reached."""

    n_points: int
    min_eigenvalue: float
    min_eigenvalue_normalised: float
    scale: float
    worst_point: dict[str, float]
    passed: bool
    tolerance: float
    killing_residual: float = 0.0
    notes: list[str] = field(default_factory=list)

    def describe(self) -> str:
        return (f"sampled check at {self.n_points} points (original functions): λ_min after "
                f"diagonal normalisation {self.min_eigenvalue_normalised:.3g} (λ_min(M) there "
                f"{self.min_eigenvalue:.3g}), scale max|M_ij| = {self.scale:.3g}, "
                f"Killing residual {self.killing_residual:.2g}: "
                + ("passed" if self.passed else "FAILED at " + _point_text(self.worst_point)))


def _point_text(point: Mapping[str, float], limit: int = 12) -> str:
    items = list(point.items())
    text = ", ".join(f"{k} = {v:.6g}" for k, v in items[:limit])
    return text + (f", ... ({len(items) - limit} more)" if len(items) > limit else "")


def sample_domain(symbols: Iterable[sp.Symbol], domain: Domain, n: int,
                  seed: int = 0) -> tuple[dict[str, np.ndarray], list[str]]:
    """``n`` points of the domain (box uniform, unbounded names from the certificates' law
    N(0, s²), constraints by rejection) for every name among ``symbols`` and the domain's names."""
    names = sorted({s.name for s in symbols} | domain.names)
    rng = np.random.default_rng(seed)
    notes = []
    free = [v for v in names if domain.bounds(v) is None]
    if free:
        notes.append(UNBOUNDED_LAW.describe(free))
    kept: dict[str, list[np.ndarray]] = {v: [] for v in names}
    have = 0
    for _ in range(50):
        batch = {}
        for v in names:
            b = domain.bounds(v)
            batch[v] = rng.uniform(b[0], b[1], n) if b else \
                rng.normal(scale=UNBOUNDED_LAW.scale, size=n)
        inside = domain.contains(batch) if domain.constraints else np.ones(n, dtype=bool)
        for v in names:
            kept[v].append(batch[v][inside])
        have += int(inside.sum())
        if have >= n:
            break
    if have < n:
        notes.append(f"only {have} of {n} samples satisfied the domain constraints")
    return {v: np.concatenate(kept[v])[:n] for v in names}, notes


def _clean(e: sp.Expr) -> sp.Expr:
    return drop_dirac(sp.expand(e)) if e.has(sp.DiracDelta) else e


def vectorise(matrix: sp.Matrix, points: Mapping[str, np.ndarray], N: int) -> np.ndarray:
    """Values of a sympy matrix at N points: array (N, rows, cols)."""
    out = np.zeros((N, matrix.rows, matrix.cols))
    cache: dict[sp.Expr, np.ndarray] = {}
    for i in range(matrix.rows):
        for j in range(matrix.cols):
            e = matrix[i, j]
            if e == 0:
                continue
            if e not in cache:
                e2 = _clean(e)
                syms = sorted(e2.free_symbols, key=lambda s: s.name)
                if not syms:
                    cache[e] = np.full(N, float(e2))
                else:
                    fn = sp.lambdify(syms, e2, modules="numpy")
                    cache[e] = np.broadcast_to(
                        np.asarray(fn(*(points[s.name] for s in syms)), dtype=float), (N,))
            out[:, i, j] = cache[e]
    return out


def _variable_values(W, Y, meaning, points, N) -> dict[str, np.ndarray]:
    out = {}
    for z in set(W.variables) | set(Y.variables if Y is not None else ()):
        m = meaning.get(z, sp.Symbol(z, real=True))
        out[z] = vectorise(sp.Matrix([[m]]), points, N)[:, 0, 0]
    return out


def _values(P: PolynomialMatrix, var_values, N) -> np.ndarray:
    if P.variables:
        return P.evaluate({z: var_values[z] for z in P.variables})
    return np.broadcast_to(P.evaluate(np.zeros((1, 0)))[0], (N,) + P.shape)


def _along(W, x, v, meaning, var_values, points, N) -> np.ndarray:
    """Σ_z ∂W/∂z (∇z · v): the derivative of W(x) along the vector field v (sympy column)."""
    n = W.shape[0]
    out = np.zeros((N, n, n))
    for z in W.variables:
        dW = W.diff(z)
        if dW.n_terms == 0:
            continue
        m = meaning.get(z, sp.Symbol(z, real=True))
        zdot = sum((sp.diff(m, xk) * v[k] for k, xk in enumerate(x)), sp.S.Zero)
        if zdot == 0:
            continue
        zd = vectorise(sp.Matrix([[zdot]]), points, N)[:, 0, 0]
        out += dW.evaluate({z: var_values[z] for z in dW.variables}) * zd[:, None, None]
    return out


def killing_residual_at(comp: Composite, W: PolynomialMatrix, meaning: Mapping[str, sp.Expr],
                        points: Mapping[str, np.ndarray]) -> float:
    """max over columns e of Ed and points of |L_e W| / max|W|, L_e W = ∂_e W − J W − W Jᵀ."""
    N = len(next(iter(points.values()))) if points else 1
    var_values = _variable_values(W, None, meaning, points, N)
    Wv = _values(W, var_values, N)
    scale = max(float(np.abs(Wv).max(initial=0.0)), 1e-300)
    worst = 0.0
    for i in range(comp.qd):
        e = comp.E[:, i]
        R = _along(W, comp.x, e, meaning, var_values, points, N)
        if e.free_symbols:
            J = vectorise(jacobian(e, comp.x), points, N)
            JW = J @ Wv
            R = R - JW - np.swapaxes(JW, 1, 2)
        worst = max(worst, float(np.abs(R).max(initial=0.0)) / scale)
    return worst


def theorem1_at(comp: Composite, W: PolynomialMatrix, Y: PolynomialMatrix | None,
                meaning: Mapping[str, sp.Expr], constants: Mapping[str, float],
                points: Mapping[str, np.ndarray]) -> np.ndarray:
    """The full matrix M of Theorem 1 at every point: array (N, k, k)."""
    N = len(next(iter(points.values()))) if points else 1
    var_values = _variable_values(W, Y, meaning, points, N)
    A = vectorise(comp.A, points, N)
    B = vectorise(comp.B, points, N)
    C = vectorise(comp.C, points, N)
    E = vectorise(comp.E, points, N)
    n, qd, p, nw = comp.n, comp.qd, comp.p, comp.nw
    Wv = _values(W, var_values, N)
    Wdot = _along(W, comp.x, comp.f, meaning, var_values, points, N)
    AW = A @ Wv
    X = Wdot - AW - np.swapaxes(AW, 1, 2)
    G = C @ Wv
    if qd:
        Yv = _values(Y, var_values, N)
        EY = E @ Yv
        X = X - EY - np.swapaxes(EY, 1, 2)
        G = G + np.concatenate([np.zeros((N, p, n)), Yv], axis=1)
    k = n + p + qd + nw
    M = np.zeros((N, k, k))
    M[:, :n, :n] = X
    M[:, n:n + p + qd, :n] = G
    M[:, :n, n:n + p + qd] = np.swapaxes(G, 1, 2)
    M[:, n:n + p + qd, n:n + p + qd] = np.diag([1.0] * p + [1.0 / constants["eta"]] * qd)
    if nw:
        M[:, :n, n + p + qd:] = B
        M[:, n + p + qd:, :n] = np.swapaxes(B, 1, 2)
        M[:, n + p + qd:, n + p + qd:] = comp.Q(constants["gamma"], constants["delta"],
                                                 constants["mu"])
    return M


def normalised(M: np.ndarray) -> np.ndarray:
    """D^{-1/2} M D^{-1/2} (D = diag M, floored): a congruence, so the inertia is kept."""
    d = np.einsum("nii->ni", M)
    top = max(float(np.abs(d).max(initial=0.0)), 1e-300)
    s = 1.0 / np.sqrt(np.maximum(d, 1e-12 * top))
    return M * s[:, :, None] * s[:, None, :]


def _screened_minimum(N: np.ndarray, best: float) -> tuple[float, int] | None:
    """(λ_min, index) of the smallest eigenvalue in the batch ``N``, or None when a batched
    Cholesky of N − (best − 1e-12) I shows that none is below ``best`` (4x cheaper)."""
    if np.isfinite(best):
        shifted = N - (best - 1e-12) * np.eye(N.shape[1])
        try:
            np.linalg.cholesky(shifted)
            return None
        except np.linalg.LinAlgError:
            pass
    eig = np.linalg.eigvalsh(N)[:, 0]
    i = int(np.argmin(eig))
    return float(eig[i]), i


def sampled_check(comp: Composite, domain: Domain, W: PolynomialMatrix,
                  Y: PolynomialMatrix | None, meaning: Mapping[str, sp.Expr],
                  constants: Mapping[str, float], n: int = 2000, seed: int = 0,
                  tolerance: float = TOLERANCES.eigenvalue) -> SampleCheck:
    """Evaluate M at ``n`` random domain points; passed when the smallest eigenvalue of the
    diagonally normalised D^{-1/2} M D^{-1/2} (unit diagonal) is >= -tolerance and the Killing
    residual is within :data:`~sos_sim.certificate.TOLERANCES` (the verifier's table)."""
    symbols = set()
    for e in list(comp.A) + list(comp.B) + list(comp.C) + list(comp.E) + list(comp.f):
        symbols |= e.free_symbols
    symbols |= {s for s in comp.x if s.name in W.variables or
                (Y is not None and s.name in Y.variables)}
    for m in meaning.values():
        symbols |= getattr(m, "free_symbols", set())
    points, notes = sample_domain(symbols, domain, n, seed)
    N = len(next(iter(points.values())))
    k = comp.n + comp.p + comp.qd + comp.nw
    step = max(1, int(CHUNK_ENTRIES // (k * k)))
    worst_norm, scale, where = np.inf, 0.0, 0
    for s in range(0, N, step):
        chunk = {v: a[s:s + step] for v, a in points.items()}
        M = theorem1_at(comp, W, Y, meaning, constants, chunk)
        scale = max(scale, float(np.abs(M).max(initial=0.0)))
        found = _screened_minimum(normalised(M), worst_norm)
        if found is not None and found[0] < worst_norm:
            worst_norm, where = found[0], s + found[1]
    point = {v: float(a[where]) for v, a in points.items()}
    at_worst = theorem1_at(comp, W, Y, meaning, constants,
                           {v: a[where:where + 1] for v, a in points.items()})
    worst = float(np.linalg.eigvalsh(at_worst)[0, 0])
    few = {v: a[:200] for v, a in points.items()}
    killing = killing_residual_at(comp, W, meaning, few) if comp.qd else 0.0
    passed = bool(worst_norm >= -tolerance and killing <= KILLING_TOLERANCE)
    return SampleCheck(N, worst, worst_norm, scale, point, passed, tolerance, killing, notes)
