"""Lower an :class:`SOSProgram` to a cvxpy problem, with numerical scaling, and map solutions back.

    A_f (s ⊙ z_f) + Σ_b A_b vec(T_b G'_b T_bᵀ) = -A_0     (rows equilibrated)
    G'_b ⪰ 0,    objective cᵀ z / ‖c‖∞

``s`` (free-variable scale) and ``T_b`` (Gram congruence) come from a previous solution when one
is given as a preconditioner; otherwise they are 1 and I.  The inverse map gives ``z`` back in the
program's own coordinates, so residuals are always measured on the unscaled identity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.sparse as sps

from .gram import symmetric_from_upper, upper_pairs

CONGRUENCE_MAX_BLOCK = 120
CONGRUENCE_MAX_ENTRIES = 6e7


@dataclass
class Scaling:
    """The change of coordinates used for one solve (recorded in the result)."""

    mode: str
    row_equilibration: bool = True
    free_map: sps.csr_matrix | None = None  # z_free = free_map @ z'_free
    congruence: dict[int, np.ndarray] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


@dataclass
class CompiledProgram:
    """A cvxpy problem plus what is needed to recover the program's decision vector."""

    problem: cp.Problem
    free_columns: np.ndarray
    free_var: cp.Variable | None
    gram_vars: list[cp.Variable]
    scaling: Scaling
    n_cols: int
    blocks: list

    def recover(self) -> np.ndarray | None:
        """``[1, z]`` in the program's coordinates, or ``None`` when the solver gave no point."""
        z = np.zeros(self.n_cols)
        z[0] = 1.0
        if self.free_var is not None:
            if self.free_var.value is None:
                return None
            K = self.scaling.free_map
            z[self.free_columns] = self.free_var.value if K is None else K @ self.free_var.value
        for block, var in zip(self.blocks, self.gram_vars):
            if var.value is None:
                return None
            G = 0.5 * (var.value + var.value.T)
            T = self.scaling.congruence.get(id(block))
            if T is not None:
                G = T @ G @ T.T
            i, j = upper_pairs(block.k)
            z[block.columns] = G[i, j]
        return z


def _selection(k: int) -> sps.csr_matrix:
    """Upper-triangle vector from ``vec(G)`` in column-major order: ``u = S vec(G)``."""
    i, j = upper_pairs(k)
    n = i.size
    return sps.csr_matrix((np.ones(n), (np.arange(n), j * k + i)), shape=(n, k * k))


def _congruence_rows(A_vec: sps.csr_matrix, T: np.ndarray) -> sps.csr_matrix:
    """Rows of ``A_vec`` (over ``vec(G)``) rewritten over ``vec(G')`` with ``G = T G' Tᵀ``."""
    k = T.shape[0]
    rows = np.nonzero(np.diff(A_vec.indptr))[0]
    step = max(1, int(CONGRUENCE_MAX_ENTRIES // (k * k)))
    pieces = []
    for s in range(0, rows.size, step):
        sel = rows[s : s + step]
        X = A_vec[sel].toarray().reshape(-1, k, k)  # X[r] = E_rᵀ in column-major
        Y = np.einsum("ki,rkl,lj->rij", T, X, T, optimize=True)
        pieces.append((sel, Y.reshape(sel.size, k * k)))
    if not pieces:
        return sps.csr_matrix(A_vec.shape)
    data_rows = np.concatenate([p[0] for p in pieces])
    dense = np.vstack([p[1] for p in pieces])
    dense[np.abs(dense) < 1e-14 * np.abs(dense).max(initial=1.0)] = 0.0
    M = sps.csr_matrix(dense)
    P = sps.csr_matrix(
        (np.ones(data_rows.size), (data_rows, np.arange(data_rows.size))),
        shape=(A_vec.shape[0], data_rows.size),
    )
    return (P @ M).tocsr()


def make_scaling(prog, mode: str, preconditioner=None) -> Scaling:
    """Row equilibration always (unless ``mode='none'``); congruence/diagonal scaling from a
    previous solution ``preconditioner`` (an :class:`SOSResult` of the same program structure)."""
    sc = Scaling(mode=mode, row_equilibration=mode != "none")
    if preconditioner is None or mode == "none":
        return sc
    z_prev = getattr(preconditioner, "z", None)
    if z_prev is None or z_prev.size != prog.n_cols:
        sc.notes.append("preconditioner ignored: it has no solution for a program of this size")
        return sc
    free = np.concatenate([np.arange(b.start, b.start + b.n_cols) for b in prog.free_blocks]) \
        if prog.free_blocks else np.zeros(0, dtype=int)
    if free.size:
        sc.free_map = sps.block_diag([_free_map(b, z_prev) for b in prog.free_blocks], format="csr")
    for block in prog.psd_blocks:
        G = symmetric_from_upper(z_prev[block.columns], block.k)
        sc.congruence[id(block)] = _congruence_factor(G, block.k)
    sc.notes.append(f"preconditioned from a previous solve ({len(sc.congruence)} Gram blocks)")
    return sc


def _free_map(block, z_prev: np.ndarray) -> sps.csr_matrix:
    """Change of coordinates for one free block, from its previous value.

    A symmetric matrix variable W gets the congruence W = T W' Tᵀ with T = W_prev^{1/2}
    (diagonal ``sqrt(|W_ii W_jj|)`` for large blocks); other blocks a diagonal scaling by the
    magnitudes of their entries.  Both are floored so that no column is scaled to zero.
    """
    vals = z_prev[block.start : block.start + block.n_cols]
    top = np.abs(vals).max(initial=0.0)
    if top == 0:
        return sps.identity(block.n_cols, format="csr")
    n = getattr(block, "symmetric_size", None)
    if n:
        W = symmetric_from_upper(vals, n)
        if n <= CONGRUENCE_MAX_BLOCK:
            return sps.csr_matrix(_upper_congruence(_congruence_factor(W, n)))
        i, j = upper_pairs(n)
        d = np.maximum(np.abs(W.diagonal()), 1e-6 * top)
        return sps.diags(np.sqrt(d[i] * d[j]), format="csr")
    return sps.diags(np.maximum(np.abs(vals), 1e-3 * top), format="csr")


def _upper_congruence(T: np.ndarray) -> np.ndarray:
    """Matrix of ``u' ↦ upper(T S(u') Tᵀ)`` on upper-triangle coordinates (``S`` symmetrises)."""
    a, b = upper_pairs(T.shape[0])
    i, j = a, b  # columns use the same ordering
    K = T[a][:, i] * T[b][:, j] + (i != j)[None, :] * (T[a][:, j] * T[b][:, i])
    return K


def _congruence_factor(G: np.ndarray, k: int) -> np.ndarray:
    """``T`` with ``G ≈ T Tᵀ`` (regularised), or a diagonal scaling for large blocks."""
    G = 0.5 * (G + G.T)
    scale = max(np.abs(G).max(initial=0.0), 1e-12)
    if k > CONGRUENCE_MAX_BLOCK:
        d = np.sqrt(np.maximum(np.diag(G), 1e-8 * scale))
        return np.diag(d)
    w, V = np.linalg.eigh(G)
    w = np.maximum(w, 1e-6 * max(w.max(initial=0.0), 1e-12))
    return V * np.sqrt(w)


def compile_program(prog, scaling: Scaling) -> CompiledProgram:
    """Build the cvxpy problem for ``prog`` in the coordinates given by ``scaling``."""
    A_eq = prog.equality_system().tocsc()
    A_in = prog.inequality_system().tocsc()
    c = prog.objective_vector()
    free = np.concatenate([np.arange(b.start, b.start + b.n_cols) for b in prog.free_blocks]) \
        if prog.free_blocks else np.zeros(0, dtype=int)

    def lowered(A: sps.csc_matrix):
        parts = []
        if free.size:
            Af = A[:, free]
            if scaling.free_map is not None:
                Af = Af @ scaling.free_map
            parts.append(sps.csr_matrix(Af))
        for block in prog.psd_blocks:
            Ab = sps.csr_matrix(A[:, block.columns]) @ _selection(block.k)
            T = scaling.congruence.get(id(block))
            if T is not None:
                Ab = _congruence_rows(sps.csr_matrix(Ab), T)
            parts.append(sps.csr_matrix(Ab))
        rhs = -np.asarray(A[:, 0].toarray()).reshape(-1)
        return parts, rhs

    eq_parts, eq_rhs = lowered(A_eq)
    in_parts, in_rhs = lowered(A_in)
    obj_parts, _ = lowered(sps.csc_matrix(c.reshape(1, -1)))
    if scaling.row_equilibration and A_eq.shape[0]:
        norms = np.zeros(A_eq.shape[0])
        for P in eq_parts:
            if P.nnz:
                norms = np.maximum(norms, abs(P).max(axis=1).toarray().reshape(-1))
        norms[norms == 0] = 1.0
        D = sps.diags(1.0 / norms)
        eq_parts = [D @ P for P in eq_parts]
        eq_rhs = eq_rhs / norms

    free_var = cp.Variable(free.size, name="z") if free.size else None
    gram_vars = [cp.Variable((b.k, b.k), PSD=True, name=b.name) for b in prog.psd_blocks]
    flat = ([free_var] if free_var is not None else []) + [cp.vec(G, order="F") for G in gram_vars]

    def affine(parts):
        terms = [P @ v for P, v in zip(parts, flat) if P.nnz]
        return sum(terms[1:], terms[0]) if terms else None

    constraints = []
    lhs = affine(eq_parts)
    if lhs is not None:
        constraints.append(lhs == eq_rhs)
    elif np.any(eq_rhs != 0):
        raise ValueError("the program requires a non-zero constant to vanish: it is infeasible as posed")
    lhs = affine(in_parts)
    if lhs is not None:
        constraints.append(lhs >= in_rhs)
    obj = affine(obj_parts)
    if obj is None:
        objective = cp.Minimize(0)
    else:
        cmax = max(max((abs(P).max() for P in obj_parts if P.nnz), default=1.0), 1e-300)
        obj = cp.sum(obj) / cmax
        objective = cp.Minimize(obj) if prog.sense == "min" else cp.Maximize(obj)
    problem = cp.Problem(objective, constraints)
    return CompiledProgram(problem, free, free_var, gram_vars, scaling, prog.n_cols, list(prog.psd_blocks))
