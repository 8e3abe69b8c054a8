"""The matrix of Theorem 1 (theory.md) as an expression of the SOS API.

    M(x, w) = [[ X,          (C W + D Y)ᵀ,  B ],      X = Ẇ − W Aᵀ − A W − E Y − Yᵀ Eᵀ
               [ C W + D Y,  R⁻¹,           0 ],      R⁻¹ = blkdiag(I_p, ρ I_qd),  ρ = 1/η
               [ Bᵀ,         0,             Q ]]      Q = γ Qγ + δ Qδ + μ Qμ

    M is affine in (W, Y, γ, δ, μ, ρ).  With γ, δ, μ fixed, Q ≻ 0 is a constant and (Schur)

    M ⪰ 0  ⟺  S = [[ X − B Q⁻¹ Bᵀ,  (C W + D Y)ᵀ ],  [ C W + D Y,  R⁻¹ ]] ⪰ 0

    of size n + p + qd instead of n + p + qd + 2m + q1 + q2.  When only some constants are
    fixed, the rows of Q that only fixed constants touch (e.g. the disturbance block μ I when γ
    is minimised) form a constant block Q_ff ≻ 0 decoupled from the rest, and the same identity
    removes just that block (a partial Schur complement):

    M ⪰ 0  ⟺  [[ X − B_f Q_ff⁻¹ B_fᵀ, Gᵀ, B_r ], [ G, R⁻¹, 0 ], [ B_rᵀ, 0, Q_rr ]] ⪰ 0.

    Ẇ = Σ_k (∂W/∂x_k) f_k            along the composite dynamics, ud eliminated
    ∂/∂θ = c ∂/∂s − s ∂/∂c           on a circle chart (s, c) = (sin θ, cos θ)
    L_e W = ∂_e W − (∂e/∂x) W − W (∂e/∂x)ᵀ = 0    Killing condition for a column e of E

Matrices A, B, C, D, E may be sympy matrices (polynomial in the program's indeterminates),
numpy arrays or :class:`~sos_sim.poly.PolynomialMatrix`; W, Ẇ, Y are :class:`AffineExpr`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from numbers import Number

import numpy as np
import sympy as sp

from ..poly import PolynomialMatrix, from_sympy
from ..sos import AffineExpr, bmat
from .problem import Chart

Scalar = float | AffineExpr


@dataclass
class Constants:
    """γ, δ, μ and ρ = 1/η, each a number (fixed) or a scalar decision expression (free)."""

    gamma: Scalar
    delta: Scalar
    mu: Scalar
    rho: Scalar

    @property
    def q_fixed(self) -> bool:
        """Whether Q is a constant (γ, δ, μ all fixed): the Schur form applies."""
        return all(isinstance(v, Number) for v in (self.gamma, self.delta, self.mu))


def as_polynomial(M, variables: Sequence[sp.Symbol] = ()) -> PolynomialMatrix:
    """A sympy matrix, numpy array or PolynomialMatrix as a PolynomialMatrix."""
    if isinstance(M, PolynomialMatrix):
        return M
    if isinstance(M, sp.MatrixBase):
        return from_sympy(M, list(variables) or sorted(M.free_symbols, key=lambda s: s.name))
    return PolynomialMatrix.constant(np.asarray(M, dtype=float))


def q_matrix(q_basis: tuple[np.ndarray, np.ndarray, np.ndarray], constants: Constants):
    """Q = γ Qγ + δ Qδ + μ Qμ: a numpy array when all three are fixed, else an AffineExpr."""
    fixed = np.zeros_like(q_basis[0])
    free = []
    for value, basis in zip((constants.gamma, constants.delta, constants.mu), q_basis):
        if isinstance(value, Number):
            fixed = fixed + float(value) * basis
        elif np.any(basis):
            free.append(value * basis)
    if not free:
        return fixed
    out = free[0]
    for term in free[1:]:
        out = out + term
    return out + fixed


def r_inverse(p: int, qd: int, rho: Scalar):
    """R⁻¹ = blkdiag(I_p, ρ I_qd)."""
    if qd == 0:
        return np.eye(p)
    if isinstance(rho, Number):
        return np.diag([1.0] * p + [float(rho)] * qd)
    if p == 0:
        return rho * np.eye(qd)
    return bmat([[np.eye(p), None], [None, rho * np.eye(qd)]])


def directional_derivative(W: AffineExpr, direction: Mapping[sp.Symbol, sp.Expr],
                           charts: Mapping[sp.Symbol, Chart]) -> AffineExpr | None:
    """Σ_k (∂W/∂x_k) v_k over the states in ``direction`` (None when identically zero)."""
    total = None
    for state, v in direction.items():
        if v == 0:
            continue
        chart = charts.get(state, Chart(state, (state,)))
        if chart.lifted:
            s, c = chart.symbols
            dW = W.diff(s.name) * c - W.diff(c.name) * s
        else:
            dW = W.diff(state.name)
        if dW.n_terms == 0:
            continue
        term = dW * v
        total = term if total is None else total + term
    return total


def metric_derivative(W: AffineExpr, f: Mapping[sp.Symbol, sp.Expr],
                      charts: Mapping[sp.Symbol, Chart]) -> AffineExpr | None:
    """Ẇ = Σ_k ∂W/∂x_k f_k along the composite dynamics (ud eliminated); None if W is constant."""
    return directional_derivative(W, f, charts)


def killing_residual(W: AffineExpr, column: Mapping[sp.Symbol, sp.Expr], jacobian,
                     charts: Mapping[sp.Symbol, Chart], variables: Sequence[sp.Symbol] = ()):
    """L_e W = ∂_e W − J W − W Jᵀ for a column e (state -> entry) with Jacobian J = ∂e/∂x."""
    J = as_polynomial(jacobian, variables)
    JW = J @ W
    out = -(JW + JW.T)
    dW = directional_derivative(W, column, charts)
    return out if dW is None else dW + out


@dataclass
class Congruence:
    """New coordinates for the program: W = T W̃ Tᵀ, Y = Ŷ Tᵀ / s (ud scaled by s).

    M ⪰ 0 ⟺ M̃ ⪰ 0 for the congruence diag(T⁻¹, I_p, s I_qd, I): M̃ is the Theorem 1 matrix of
    Ã = T⁻¹ A T, B̃ = T⁻¹ B, C̃ = C T, Ẽ = T⁻¹ E / s, ρ̃ = ρ s², with Ẇ̃ = Σ ∂W̃/∂x_k f_k (the
    states themselves do not change) and the Killing Jacobian J̃ = T⁻¹ J T.  Chosen from an
    easier solve (T = W₀^½, s = ρ₀^-½) it makes the target solve well conditioned.
    """

    T: np.ndarray
    s: float = 1.0

    def __post_init__(self):
        self.T = np.asarray(self.T, dtype=float)
        self.Ti = np.linalg.inv(self.T)

    @classmethod
    def from_solution(cls, W0: np.ndarray, rho0: float | None = None) -> "Congruence":
        w, V = np.linalg.eigh(0.5 * (W0 + W0.T))
        w = np.maximum(w, 1e-9 * max(float(w.max(initial=0.0)), 1e-300))
        s = 1.0 / np.sqrt(rho0) if rho0 and rho0 > 0 else 1.0
        return cls((V * np.sqrt(w)) @ V.T, float(s))

    def apply(self, A: PolynomialMatrix, B: PolynomialMatrix | None, C: PolynomialMatrix,
              E: PolynomialMatrix | None):
        A = self.Ti @ A @ self.T
        B = None if B is None else self.Ti @ B
        C = C @ self.T
        E = None if E is None else (self.Ti @ E) * (1.0 / self.s)
        return A, B, C, E

    def jacobian(self, J: PolynomialMatrix) -> PolynomialMatrix:
        return self.Ti @ J @ self.T

    def W_floor(self, margin: float) -> np.ndarray:
        """W ⪰ margin·I  ⟺  W̃ ⪰ margin·T⁻¹T⁻ᵀ."""
        F = margin * (self.Ti @ self.Ti.T)
        return 0.5 * (F + F.T)

    def recover_W(self, P: PolynomialMatrix) -> PolynomialMatrix:
        c = np.einsum("ij,tjk,lk->til", self.T, P.coefficients, self.T)
        return PolynomialMatrix(P.variables, P.exponents, c)

    def recover_Y(self, P: PolynomialMatrix) -> PolynomialMatrix:
        c = np.einsum("tij,kj->tik", P.coefficients, self.T) / self.s
        return PolynomialMatrix(P.variables, P.exponents, c)


@dataclass
class LMIInfo:
    """What :func:`theorem1_matrix` built: ``schur`` is "full", "partial" or "" (none);
    ``eliminated`` are the 0-based rows of the full matrix (order x, p, qd, w) that the Schur
    complement removed (an exact checker must know which block it re-eliminates)."""

    size: int
    full_size: int
    schur: str
    eliminated: tuple[int, ...] = ()


def constant_rows(q_basis: tuple[np.ndarray, np.ndarray, np.ndarray], constants: Constants):
    """Rows of Q that only fixed constants touch, when they form a block Q_ff ≻ 0 decoupled from
    the other rows: ``(fixed_rows, kept_rows, Q_ff)``, or None."""
    nw = q_basis[0].shape[0]
    touched_by_free = np.zeros(nw, dtype=bool)
    Qc = np.zeros((nw, nw))
    for value, basis in zip((constants.gamma, constants.delta, constants.mu), q_basis):
        if isinstance(value, Number):
            Qc = Qc + float(value) * basis
        else:
            touched_by_free |= np.any(basis != 0, axis=0) | np.any(basis != 0, axis=1)
    f = np.flatnonzero(~touched_by_free)
    r = np.flatnonzero(touched_by_free)
    if f.size == 0 or np.any(Qc[np.ix_(f, r)] != 0):
        return None
    Qff = Qc[np.ix_(f, f)]
    if np.linalg.eigvalsh(0.5 * (Qff + Qff.T))[0] <= 0:
        return None
    return f, r, Qff


def theorem1_matrix(A, B, C, D, E, W: AffineExpr, Wdot: AffineExpr | None,
                    Y: AffineExpr | None, constants: Constants,
                    q_basis: tuple[np.ndarray, np.ndarray, np.ndarray],
                    variables: Sequence[sp.Symbol] = (), schur: bool = True):
    """M of Theorem 1, or (``schur``) its Schur complement over the block of Q that the fixed
    constants alone determine: all of Q when γ, δ, μ are fixed, else :func:`constant_rows`.

    Returns ``(matrix, LMIInfo)``.  ``q_basis`` is ``Composite.Q_basis()``; ``variables`` are the
    symbols of the indeterminates (to read sympy matrices); ``Y`` is None when qd = 0.
    """
    A = as_polynomial(A, variables)
    C = as_polynomial(C, variables)
    n = A.shape[0]
    qd = 0 if Y is None else Y.shape[0]
    p = C.shape[0] - qd
    nw = 0 if B is None else (B.shape[1] if hasattr(B, "shape") else 0)
    AW = A @ W
    X = -(AW + AW.T)
    if Wdot is not None:
        X = Wdot + X
    G = C @ W
    if qd:
        E = as_polynomial(E, variables)
        EY = E @ Y
        X = X - (EY + EY.T)
        G = G + as_polynomial(D, variables) @ Y
    Rinv = r_inverse(p, qd, constants.rho)
    full = n + p + qd + nw
    if nw == 0:
        return bmat([[X, G.T], [G, Rinv]]), LMIInfo(n + p + qd, full, "")
    B = as_polynomial(B, variables)
    split = constant_rows(q_basis, constants) if schur else None
    if split is None:
        Q = q_matrix(q_basis, constants)
        return bmat([[X, G.T, B], [G, Rinv, None], [B.T, None, Q]]), LMIInfo(full, full, "")
    f, r, Qff = split
    gone = tuple(int(k) for k in n + p + qd + f)
    Qinv = np.linalg.inv(Qff)
    Qinv = 0.5 * (Qinv + Qinv.T)
    Bf = B[:, f]
    BQB = Bf @ Qinv @ Bf.T
    BQB = 0.5 * (BQB + BQB.T)
    if r.size == 0:
        return bmat([[X - BQB, G.T], [G, Rinv]]), LMIInfo(n + p + qd, full, "full", gone)
    Br = B[:, r]
    Q = q_matrix(q_basis, constants)
    Qrr = Q[np.ix_(r, r)]
    return (bmat([[X - BQB, G.T, Br], [G, Rinv, None], [Br.T, None, Qrr]]),
            LMIInfo(n + p + qd + r.size, full, "partial", gone))

def evaluate_at(e: AffineExpr, values: Mapping[str, float]) -> AffineExpr:
    """The expression with its indeterminates replaced by numbers: a constant AffineExpr."""
    import scipy.sparse as sps

    nv = len(e.variables)
    S = int(np.prod(e.shape)) if e.shape else 1
    if e.n_terms == 0:
        L = sps.csr_matrix((S, e.n_cols))
    else:
        used = [j for j in range(nv) if e.exponents[:, j].any()]
        missing = [e.variables[j] for j in used if e.variables[j] not in values]
        if missing:
            raise KeyError(f"evaluate_at: no values for {missing}")
        mon = np.ones(e.n_terms)
        for j in used:
            mon = mon * float(values[e.variables[j]]) ** e.exponents[:, j]
        weights = sps.kron(sps.csr_matrix(mon.reshape(1, -1)), sps.identity(S, format="csr"))
        L = (weights @ e.L).tocsr()
    return AffineExpr(e.variables, np.zeros((1, nv), dtype=np.int64), e.shape, L, e.program_id)


def theorem1_for(comp, W: AffineExpr, Y: AffineExpr | None, constants: Constants,
                 variables: Sequence[sp.Symbol] | None = None, schur: bool = True):
    """M of Theorem 1 for a :class:`~sos_sim.systems.Composite` whose matrices are already
    polynomial (lift and abstract first otherwise), W and Y in the states themselves.

    Ẇ = Σ_k ∂W/∂x_k f_k is taken along ``comp.f``.  Returns ``(matrix, LMIInfo)``.
    """
    variables = list(variables) if variables is not None else list(comp.x) + list(comp.w)
    f = {x: comp.f[k] for k, x in enumerate(comp.x) if x.name in W.variables}
    Wdot = metric_derivative(W, f, {})
    return theorem1_matrix(comp.A, comp.B if comp.nw else None, comp.C, comp.D,
                           comp.E if comp.qd else None, W, Wdot, Y, constants, comp.Q_basis(),
                           variables, schur=schur)
