"""Polynomial (matrix) expressions that are affine in the decision variables of an SOS program.

An :class:`AffineExpr` has indeterminates ``variables``, monomials ``exponents`` (``(T, nv)``),
a shape (``()`` or ``(r, c)``) and a sparse matrix ``L`` of shape ``(T * S, 1 + N)`` with
``S = r * c``: row ``t * S + k`` gives the coefficient of monomial ``t`` in entry ``k`` (row-major)
as ``L[row, 0] + L[row, 1:] @ z``, with ``z`` the program's decision vector.
"""

from __future__ import annotations

from numbers import Number

import numpy as np
import scipy.sparse as sps
import sympy as sp

from ..poly import PolynomialMatrix, from_sympy
from ..poly import monomials as mono
from ..poly.errors import ShapeError, VariableError
from .errors import MSG_NOT_AFFINE, ForeignVariableError, NotAffineError


def _size(shape: tuple[int, ...]) -> int:
    return int(np.prod(shape)) if shape else 1


class AffineExpr:
    """A polynomial matrix in the indeterminates whose coefficients are affine in decision variables."""

    __array_ufunc__ = None
    _op_priority = 10002.0

    def __init__(self, variables, exponents, shape, L, program_id=None, name=None):
        self.variables = tuple(variables)
        exps = np.asarray(exponents, dtype=np.int64)
        if exps.ndim != 2:
            exps = exps.reshape(-1, len(self.variables)) if len(self.variables) else exps.reshape(0, 0)
        self.exponents = exps
        self.shape = tuple(shape)
        self.L = sps.csr_matrix(L)
        self.program_id = program_id
        self.name = name
        if self.L.shape[0] != self.exponents.shape[0] * _size(self.shape):
            raise ShapeError(
                f"L has {self.L.shape[0]} rows, expected {self.exponents.shape[0]} terms × "
                f"{_size(self.shape)} entries"
            )

    # ------------------------------------------------------------------ basics
    @property
    def n_cols(self) -> int:
        return self.L.shape[1]

    @property
    def is_scalar(self) -> bool:
        return self.shape == ()

    @property
    def n_terms(self) -> int:
        return self.exponents.shape[0]

    def is_constant_in_decisions(self) -> bool:
        return self.L[:, 1:].nnz == 0

    def degree(self) -> int:
        """Structural total degree in the indeterminates (``-1`` if identically zero)."""
        sup = self.support_terms()
        if not np.any(sup):
            return -1
        return int(self.exponents[sup].sum(axis=1).max())

    def support_terms(self) -> np.ndarray:
        """Boolean mask of terms whose coefficient is not structurally zero in some entry."""
        nnz = np.diff(self.L.indptr).reshape(self.n_terms, _size(self.shape))
        return nnz.sum(axis=1) > 0

    def entry_support(self) -> np.ndarray:
        """Boolean ``(T, S)`` mask of structurally non-zero coefficients."""
        return (np.diff(self.L.indptr) > 0).reshape(self.n_terms, _size(self.shape))

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return (
            f"AffineExpr{label}(shape={self.shape}, terms={self.n_terms}, "
            f"variables={self.variables}, decision columns={self.n_cols - 1})"
        )

    def __bool__(self):
        raise TypeError("an AffineExpr has no truth value; add it to a program as a constraint")

    # ------------------------------------------------------------------ conversion
    @classmethod
    def from_polynomial(cls, p: PolynomialMatrix, n_cols: int = 1) -> "AffineExpr":
        """A constant (decision-free) expression equal to ``p``."""
        flat = p.coefficients.reshape(-1)
        L = sps.csr_matrix(
            (flat, (np.arange(flat.size), np.zeros(flat.size, dtype=np.int64))),
            shape=(flat.size, n_cols),
        )
        L.eliminate_zeros()  # zero entries of a matrix are structurally absent (Newton polytope)
        return cls(p.variables, p.exponents, p.shape, L)

    def value(self, z_full: np.ndarray) -> PolynomialMatrix:
        """The polynomial (matrix) obtained with decision values ``z_full = [1, z]``."""
        z_full = np.asarray(z_full, dtype=float)
        coef = self.L @ z_full[: self.n_cols]
        shape = (self.n_terms,) + self.shape
        return PolynomialMatrix(self.variables, self.exponents, coef.reshape(shape))

    def constant_part(self) -> PolynomialMatrix:
        return self.value(np.r_[1.0, np.zeros(self.n_cols - 1)])

    # ------------------------------------------------------------------ alignment
    def with_variables(self, variables) -> "AffineExpr":
        variables = tuple(variables)
        if variables == self.variables:
            return self
        exps = mono.remap_columns(self.exponents, self.variables, variables)
        return AffineExpr(variables, exps, self.shape, self.L, self.program_id, self.name)

    def with_columns(self, n_cols: int) -> "AffineExpr":
        if n_cols == self.n_cols:
            return self
        L = self.L.copy()
        L.resize((L.shape[0], n_cols))
        return AffineExpr(self.variables, self.exponents, self.shape, L, self.program_id, self.name)

    def _program(self, other) -> int | None:
        return common_program(self.program_id, getattr(other, "program_id", None))

    # ------------------------------------------------------------------ arithmetic
    def __neg__(self) -> "AffineExpr":
        return AffineExpr(self.variables, self.exponents, self.shape, -self.L, self.program_id)

    def __add__(self, other):
        other = as_expr(other, self.variables)
        if other is NotImplemented:
            return NotImplemented
        pid = self._program(other)
        a, b = _align(self, other)
        if a.shape != b.shape:
            if a.is_scalar:
                a = a._broadcast(b.shape)
            elif b.is_scalar:
                b = b._broadcast(a.shape)
            else:
                raise ShapeError(f"cannot add expressions of shapes {a.shape} and {b.shape}")
        exps = np.vstack([a.exponents, b.exponents])
        union, inverse = mono.unique_rows(exps)
        pos_a, pos_b = inverse[: a.n_terms], inverse[a.n_terms :]
        S = _size(a.shape)
        if _increasing(pos_a) and _increasing(pos_b):
            L = _place_rows(a.L, S, pos_a, union.shape[0]) + _place_rows(b.L, S, pos_b, union.shape[0])
            out = _canonical(a.variables, union, a.shape, L)
        else:
            out = _canonical(a.variables, exps, a.shape, sps.vstack([a.L, b.L]).tocsr())
        out.program_id = pid
        return out

    __radd__ = __add__

    def __sub__(self, other):
        other = as_expr(other, self.variables)
        if other is NotImplemented:
            return NotImplemented
        return self + (-other)

    def __rsub__(self, other):
        other = as_expr(other, self.variables)
        if other is NotImplemented:
            return NotImplemented
        return other + (-self)

    def _times(self, other, op: str, left: bool):
        """``other op self`` (``left``) or ``self op other``; one factor must be decision-free."""
        if op == "@" and left and isinstance(other, np.ndarray) and other.ndim == 1:
            other = other.reshape(1, -1)  # a vector on the left is a row (on the right, a column)
        known = _known(other, self.variables)
        if known is NotImplemented:
            return NotImplemented
        if isinstance(known, AffineExpr):
            return _product(known, self, op) if left else _product(self, known, op)
        return _linear_product(known, self, op, left=left)

    def __mul__(self, other):
        return self._times(other, "*", left=False)

    def __rmul__(self, other):
        return self._times(other, "*", left=True)

    def __truediv__(self, other):
        if isinstance(other, (Number, np.number)):
            return self * (1.0 / float(other))
        return NotImplemented

    def __matmul__(self, other):
        return self._times(other, "@", left=False)

    def __rmatmul__(self, other):
        return self._times(other, "@", left=True)

    @property
    def T(self) -> "AffineExpr":
        if self.is_scalar:
            return self
        r, c = self.shape
        perm = np.arange(r * c).reshape(r, c).T.reshape(-1)
        rows = (np.arange(self.n_terms)[:, None] * (r * c) + perm[None, :]).reshape(-1)
        return AffineExpr(self.variables, self.exponents, (c, r), self.L[rows], self.program_id)

    def __getitem__(self, index) -> "AffineExpr":
        if self.is_scalar:
            raise ShapeError("a scalar expression cannot be indexed")
        r, c = self.shape
        grid = np.arange(r * c).reshape(r, c)[index]
        squeeze = np.ndim(grid) == 0
        grid = np.atleast_2d(grid)
        if not squeeze and isinstance(index, tuple) and isinstance(index[1], (int, np.integer)):
            grid = grid.T
        sel = grid.reshape(-1)
        rows = (np.arange(self.n_terms)[:, None] * (r * c) + sel[None, :]).reshape(-1)
        shape = () if squeeze else grid.shape
        return _canonical(self.variables, self.exponents, shape, self.L[rows], self.program_id)

    def diff(self, variable) -> "AffineExpr":
        """Partial derivative with respect to an indeterminate."""
        name = str(variable)
        if name not in self.variables:
            return zeros_like(self)
        j = self.variables.index(name)
        power = self.exponents[:, j]
        keep = np.nonzero(power > 0)[0]
        S = _size(self.shape)
        exps = self.exponents[keep].copy()
        exps[:, j] -= 1
        rows = (keep[:, None] * S + np.arange(S)[None, :]).reshape(-1)
        scale = sps.diags(np.repeat(power[keep].astype(float), S))
        return _canonical(self.variables, exps, self.shape, scale @ self.L[rows], self.program_id)

    def _broadcast(self, shape) -> "AffineExpr":
        S = _size(shape)
        rows = np.repeat(np.arange(self.n_terms), S)
        return AffineExpr(self.variables, self.exponents, shape, self.L[rows], self.program_id)

    def __ge__(self, other):
        from .constraints import LinearConstraint

        return LinearConstraint(self - other, "ge")

    def __le__(self, other):
        from .constraints import LinearConstraint

        return LinearConstraint(as_expr(other, self.variables) - self, "ge")

    __hash__ = object.__hash__


# ---------------------------------------------------------------------- helpers
def common_program(a: int | None, b: int | None) -> int | None:
    """The program two operands belong to; refuses decision variables of two programs."""
    if a is not None and b is not None and a != b:
        raise ForeignVariableError(
            "expression mixes decision variables of two different SOSProgram objects"
        )
    return a if a is not None else b


def zeros_like(e: AffineExpr) -> AffineExpr:
    L = sps.csr_matrix((0, e.n_cols))
    return AffineExpr(e.variables, np.zeros((0, len(e.variables))), e.shape, L, e.program_id)


def _sympy_names(expr) -> tuple[str, ...]:
    return tuple(sorted(str(s) for s in expr.free_symbols))


def as_expr(value, variables=()) -> AffineExpr:
    """Coerce numbers, arrays, sympy objects and polynomials to an :class:`AffineExpr`."""
    if isinstance(value, AffineExpr):
        return value
    known = _known(value, variables)
    if known is NotImplemented:
        return NotImplemented
    if isinstance(known, AffineExpr):
        return known
    return AffineExpr.from_polynomial(known)


def _known(value, variables):
    """A decision-free operand as a PolynomialMatrix (or the AffineExpr itself)."""
    if isinstance(value, AffineExpr):
        return value
    if isinstance(value, PolynomialMatrix):
        return value
    if isinstance(value, bool):
        return NotImplemented
    if isinstance(value, (Number, np.number)):
        return PolynomialMatrix.constant(float(value))
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fiu":
            return PolynomialMatrix.constant(value.astype(float))
        return NotImplemented
    if isinstance(value, (sp.MatrixBase, sp.Expr)):
        return from_sympy(value, _generators(value, variables))
    return NotImplemented


def _generators(value, variables) -> list:
    """Variables by name, using the expression's own Symbol objects (assumptions and all)."""
    by_name: dict[str, sp.Symbol] = {}
    for sym in value.free_symbols:
        if str(sym) in by_name and by_name[str(sym)] != sym:
            raise VariableError(f"two different symbols are both named {str(sym)!r}")
        by_name[str(sym)] = sym
    names = mono.merge_variables(tuple(str(v) for v in variables), _sympy_names(value))
    return [by_name.get(n, n) for n in names]


def _align(a: AffineExpr, b: AffineExpr):
    names = mono.merge_variables(a.variables, b.variables)
    n = max(a.n_cols, b.n_cols)
    return a.with_variables(names).with_columns(n), b.with_variables(names).with_columns(n)


def sum_exprs(exprs: list[AffineExpr]) -> AffineExpr:
    """The sum of several expressions of one shape."""
    total = exprs[0]
    for e in exprs[1:]:
        total = total + e
    return total


def _increasing(pos: np.ndarray) -> bool:
    return bool(np.all(np.diff(pos) > 0))


def _place_rows(L: sps.csr_matrix, S: int, pos: np.ndarray, n_terms: int) -> sps.csr_matrix:
    """``L``'s term blocks moved to term positions ``pos`` (increasing) of an ``n_terms`` layout."""
    L = sps.csr_matrix(L)
    if pos.size == n_terms:
        return L
    rows = (pos[:, None] * S + np.arange(S)[None, :]).reshape(-1)
    counts = np.zeros(n_terms * S, dtype=np.int64)
    counts[rows] = np.diff(L.indptr)
    indptr = np.concatenate([[0], np.cumsum(counts)])
    return sps.csr_matrix((L.data, L.indices, indptr), shape=(n_terms * S, L.shape[1]))


def _canonical(variables, exps, shape, L, program_id=None) -> AffineExpr:
    """Merge equal monomials (sparse aggregation) and drop structurally empty terms."""
    S = _size(shape)
    exps = np.asarray(exps, dtype=np.int64)
    if exps.shape[0]:
        distinct, inverse = mono.unique_rows(exps)
        if distinct.shape[0] != exps.shape[0] or np.any(inverse != np.arange(inverse.size)):
            coo = sps.csr_matrix(L).tocoo()
            rows = inverse[coo.row // S] * S + coo.row % S
            L = sps.csr_matrix((coo.data, (rows, coo.col)), shape=(distinct.shape[0] * S, L.shape[1]))
            exps = distinct
    L = sps.csr_matrix(L)
    L.eliminate_zeros()
    out = AffineExpr(variables, exps, shape, L, program_id)
    keep = out.support_terms()
    if not np.all(keep):
        idx = np.nonzero(keep)[0]
        rows = (idx[:, None] * S + np.arange(S)[None, :]).reshape(-1)
        out = AffineExpr(variables, exps[idx], shape, L[rows], program_id)
    return out


def _product(a: AffineExpr, b: AffineExpr, op: str) -> AffineExpr:
    """Product of two expressions: allowed when one of them is decision-free."""
    if a.is_constant_in_decisions():
        known = a.constant_part()
        return _linear_product(known, b, op, left=True)
    if b.is_constant_in_decisions():
        known = b.constant_part()
        return _linear_product(known, a, op, left=False)
    raise NotAffineError(MSG_NOT_AFFINE)


def _term_maps(P: PolynomialMatrix, x_shape, op: str, left: bool):
    """Per known term ``i``, the matrix ``K_i`` mapping an entry vector of ``x`` to the result's."""
    coefs = P.coefficients
    if op == "*" or P.is_scalar or x_shape == ():
        if P.is_scalar and x_shape == ():
            return (), [sps.csr_matrix([[c]]) for c in coefs]
        if P.is_scalar:
            S = _size(x_shape)
            return x_shape, [c * sps.identity(S, format="csr") for c in coefs]
        if x_shape == ():
            return P.shape, [sps.csr_matrix(c.reshape(-1, 1)) for c in coefs]
        raise ShapeError(
            f"'*' of two matrices ({P.shape} and {x_shape}) is ambiguous; use '@' for the matrix product"
        )
    if left:  # P @ X
        if P.shape[1] != x_shape[0]:
            raise ShapeError(f"cannot multiply {P.shape} by {x_shape}: inner sizes differ")
        eye = sps.identity(x_shape[1], format="csr")
        return (P.shape[0], x_shape[1]), [sps.kron(sps.csr_matrix(c), eye, format="csr") for c in coefs]
    if x_shape[1] != P.shape[0]:
        raise ShapeError(f"cannot multiply {x_shape} by {P.shape}: inner sizes differ")
    eye = sps.identity(x_shape[0], format="csr")
    return (x_shape[0], P.shape[1]), [sps.kron(eye, sps.csr_matrix(c.T), format="csr") for c in coefs]


def _linear_product(P: PolynomialMatrix, x: AffineExpr, op: str, left: bool) -> AffineExpr:
    """``P * x``, ``x * P``, ``P @ x`` or ``x @ P`` for a decision-free polynomial matrix ``P``."""
    if op == "@" and (P.is_scalar or x.is_scalar):
        raise ShapeError("'@' needs two matrices; use '*' with a scalar")
    names = mono.merge_variables(x.variables, P.variables)
    x = x.with_variables(names)
    P = P.with_variables(names)
    out_shape, maps = _term_maps(P, x.shape, op, left)
    blocks = [sps.kron(sps.identity(x.n_terms, format="csr"), K, format="csr") @ x.L for K in maps]
    L = sps.vstack(blocks, format="csr") if blocks else sps.csr_matrix((0, x.n_cols))
    exps = mono.pairwise_sums(P.exponents, x.exponents)
    return _canonical(names, exps, out_shape, L, x.program_id)


def bmat(blocks) -> AffineExpr:
    """Assemble a block matrix from expressions, polynomial matrices, arrays or sympy matrices.

    ``None`` stands for a zero block whose size follows from its row and column.
    """
    rows = [list(r) for r in blocks]
    if not rows or any(len(r) != len(rows[0]) for r in rows) or not rows[0]:
        raise ShapeError(f"bmat needs a non-empty rectangular list of blocks, got row lengths "
                         f"{[len(r) for r in rows]}")
    exprs = [[None if b is None else as_expr(b) for b in r] for r in rows]
    for i, r in enumerate(exprs):
        for j, b in enumerate(r):
            if b is NotImplemented:
                raise TypeError(f"block ({i}, {j}) of type {type(rows[i][j]).__name__} is not supported")
            if b is not None and b.is_scalar:
                raise ShapeError(f"block ({i}, {j}) is a scalar; give matrices as blocks")
    heights = [next((b.shape[0] for b in r if b is not None), None) for r in exprs]
    widths = [next((r[j].shape[1] for r in exprs if r[j] is not None), None) for j in range(len(exprs[0]))]
    if None in heights or None in widths:
        raise ShapeError("every block row and column needs at least one non-None block")
    names: tuple[str, ...] = ()
    n_cols = 1
    pid = None
    for r in exprs:
        for b in r:
            if b is not None:
                names = mono.merge_variables(names, b.variables)
                n_cols = max(n_cols, b.n_cols)
                pid = common_program(pid, b.program_id)
    R, C = sum(heights), sum(widths)
    pieces_exps, pieces_L = [], []
    row0 = 0
    for i, r in enumerate(exprs):
        col0 = 0
        for j, b in enumerate(r):
            if b is not None:
                if b.shape != (heights[i], widths[j]):
                    raise ShapeError(
                        f"block ({i}, {j}) has shape {b.shape}, expected {(heights[i], widths[j])}"
                    )
                b = b.with_variables(names).with_columns(n_cols)
                h, w = b.shape
                local = np.arange(h * w)
                target = (row0 + local // w) * C + col0 + local % w
                rows = (np.arange(b.n_terms)[:, None] * (R * C) + target[None, :]).reshape(-1)
                src = (np.arange(b.n_terms)[:, None] * (h * w) + local[None, :]).reshape(-1)
                place = sps.csr_matrix(
                    (np.ones(rows.size), (rows, src)), shape=(b.n_terms * R * C, b.n_terms * h * w)
                )
                pieces_exps.append(b.exponents)
                pieces_L.append(place @ b.L)
            col0 += widths[j]
        row0 += heights[i]
    exps = np.vstack(pieces_exps)
    L = sps.vstack(pieces_L, format="csr")
    return _canonical(names, exps, (R, C), L, pid)
