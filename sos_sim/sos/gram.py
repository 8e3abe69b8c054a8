"""Gram matrices: the value type of a solved SOS constraint and the affine map that builds one.

    vᵀ M(x) v = b(x, v)ᵀ G b(x, v),   b = [v_a x^α]  (the basis),   G ⪰ 0

Entry ``(a, c)`` of ``M`` collects ``G[I, J] x^{α_I + α_J}`` over basis pairs with blocks ``(a, c)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps

from ..poly import PolynomialMatrix
from ..poly import monomials as mono
from .basis import MonomialBasis
from .expression import AffineExpr


def upper_index(i: np.ndarray, j: np.ndarray, k: int) -> np.ndarray:
    """Position of entry ``(i, j)``, ``i <= j``, in the row-major upper triangle of a ``k × k`` matrix."""
    return i * k - (i * (i - 1)) // 2 + (j - i)


def upper_pairs(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of every upper-triangle position, in :func:`upper_index` order."""
    return np.triu_indices(k)


def symmetric_from_upper(values: np.ndarray, k: int) -> np.ndarray:
    out = np.zeros((k, k))
    i, j = upper_pairs(k)
    out[i, j] = values
    out[j, i] = values
    return out


@dataclass(frozen=True)
class GramMatrix:
    """A Gram matrix ``Q`` over ``basis``: the certificate that ``vᵀ M v = bᵀ Q b`` is SOS."""

    Q: np.ndarray
    basis: MonomialBasis

    def __post_init__(self):
        k = self.basis.size
        if self.Q.shape != (k, k):
            raise ValueError(f"basis has {k} monomials but Q is {self.Q.shape[0]}×{self.Q.shape[1]}")

    @property
    def min_eigenvalue(self) -> float:
        if self.Q.size == 0:
            return float("inf")
        return float(np.linalg.eigvalsh(0.5 * (self.Q + self.Q.T)).min())

    def to_polynomial(self) -> PolynomialMatrix:
        """The polynomial matrix ``M`` this Gram matrix represents (``1×1`` for a scalar SOS)."""
        k = self.basis.size
        expr = gram_expression(self.basis, 1, k * (k + 1) // 2 + 1)
        i, j = upper_pairs(k)
        return expr.value(np.r_[1.0, self.Q[i, j]])


def gram_expression(basis: MonomialBasis, offset: int, n_cols: int) -> AffineExpr:
    """The ``r × r`` expression ``Σ G_IJ v_{b_I} v_{b_J} x^{α_I+α_J}`` with ``G``'s upper triangle at
    decision columns ``offset, offset + 1, …`` (column 0 of ``L`` is the constant)."""
    k, r = basis.size, basis.n_blocks
    S = r * r
    nv = len(basis.variables)
    if k == 0:
        return AffineExpr(basis.variables, np.zeros((0, nv)), (r, r), sps.csr_matrix((0, n_cols)))
    I, J = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    I, J = I.reshape(-1), J.reshape(-1)
    exps = basis.exponents[I] + basis.exponents[J]
    distinct, inverse = mono.unique_rows(exps)
    rows = inverse * S + basis.blocks[I] * r + basis.blocks[J]
    cols = offset + upper_index(np.minimum(I, J), np.maximum(I, J), k)
    L = sps.csr_matrix((np.ones(I.size), (rows, cols)), shape=(distinct.shape[0] * S, n_cols))
    return AffineExpr(basis.variables, distinct, (r, r), L)
