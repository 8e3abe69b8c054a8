"""Sparse multivariate polynomials and polynomial matrices with numeric coefficients.

A polynomial (matrix) is a list of monomials (integer exponent matrix ``(T, nv)``) and a coefficient
tensor ``(T, *shape)``: ``shape`` is ``()`` for a scalar polynomial and ``(r, c)`` for a matrix.  All
arithmetic is vectorised over terms; sympy is never used here (see ``sympy_bridge``).
"""

from __future__ import annotations

from numbers import Number
from typing import Mapping, Sequence

import numpy as np

from . import monomials as mono
from .errors import PolynomialError, ShapeError, VariableError

ArrayLike = np.ndarray | Sequence | Number


class PolynomialMatrix:
    """A matrix whose entries are polynomials in ``variables``; immutable by convention."""

    __slots__ = ("variables", "exponents", "coefficients")
    __array_ufunc__ = None  # numpy must defer ``ndarray @ poly`` to our reflected operators
    _op_priority = 10001.0  # sympy defers to our reflected operators too

    def __new__(cls, *args, **kwargs):
        # ``PolynomialMatrix(vars, exps, 1-D coefficients)`` is a scalar: make it a Polynomial, so
        # that ``isinstance(p, Polynomial)`` and ``p.is_scalar`` always agree.
        if cls is PolynomialMatrix:
            coefficients = args[2] if len(args) > 2 else kwargs.get("coefficients")
            try:
                if coefficients is not None and np.ndim(coefficients) == 1:
                    cls = Polynomial
            except ValueError:  # ragged input: let __init__ report it
                pass
        return super().__new__(cls)

    def __init__(
        self,
        variables: Sequence[str],
        exponents: ArrayLike,
        coefficients: ArrayLike,
        *,
        canonical: bool = False,
    ) -> None:
        variables = _names(variables)
        if len(set(variables)) != len(variables):
            raise VariableError(f"duplicate variable names in {variables}")
        exps = mono.as_exponents(exponents, len(variables))
        coefs = np.asarray(coefficients, dtype=float)
        if coefs.shape[:1] != (exps.shape[0],):
            raise ShapeError(
                f"{exps.shape[0]} monomials but coefficients of shape {coefs.shape}"
            )
        if coefs.ndim not in (1, 3):
            raise ShapeError(f"coefficients must be (T,) or (T, r, c), got {coefs.shape}")
        if coefs.ndim != 1 and isinstance(self, Polynomial):
            raise ShapeError(
                f"a Polynomial is scalar (coefficients (T,)), got {coefs.shape}; "
                "use PolynomialMatrix for matrices"
            )
        if not np.all(np.isfinite(coefs)):
            raise PolynomialError("polynomial coefficients must be finite")
        if not canonical:
            exps, coefs = _canonicalise(exps, coefs)
        self.variables = variables
        self.exponents = exps
        self.coefficients = coefs

    # ----------------------------------------------------------------- construction
    @classmethod
    def constant(cls, value: ArrayLike, variables: Sequence[str] = ()) -> "PolynomialMatrix":
        """A polynomial (matrix) that does not depend on its variables."""
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 1:
            arr = arr.reshape(-1, 1)
        if arr.ndim not in (0, 2):
            raise ShapeError(f"a constant must be a scalar or a matrix, got shape {arr.shape}")
        variables = _names(variables)
        return _make(variables, np.zeros((1, len(variables)), dtype=np.int64), arr[None])

    @classmethod
    def monomial(cls, variables: Sequence[str], exponent: Sequence[int], coefficient: float = 1.0):
        """The scalar ``coefficient * prod(v_i ** exponent_i)``."""
        return Polynomial(variables, [list(exponent)], [coefficient])

    @classmethod
    def variable(cls, name: str, variables: Sequence[str] | None = None) -> "Polynomial":
        """The scalar polynomial equal to the variable ``name``."""
        variables = _names(variables) if variables is not None else (str(name),)
        if str(name) not in variables:
            raise VariableError(f"{name!r} is not among the variables {variables}")
        exp = [1 if v == str(name) else 0 for v in variables]
        return Polynomial(variables, [exp], [1.0])

    # ----------------------------------------------------------------- queries
    @property
    def shape(self) -> tuple[int, ...]:
        return self.coefficients.shape[1:]

    @property
    def is_scalar(self) -> bool:
        return self.coefficients.ndim == 1

    @property
    def n_terms(self) -> int:
        return self.exponents.shape[0]

    def degree(self, variable: str | None = None) -> int:
        """Total degree (or the degree in one variable); ``-1`` for the zero polynomial."""
        if self.n_terms == 0:
            return -1
        if variable is None:
            return int(self.exponents.sum(axis=1).max(initial=0))
        return int(self.exponents[:, self._index(variable)].max(initial=0))

    def min_degree(self) -> int:
        """Smallest total degree of a term; ``-1`` for the zero polynomial."""
        if self.n_terms == 0:
            return -1
        return int(self.exponents.sum(axis=1).min())

    def is_zero(self, tol: float = 0.0) -> bool:
        return self.n_terms == 0 or bool(np.all(np.abs(self.coefficients) <= tol))

    def is_symmetric(self, tol: float = 0.0) -> bool:
        if self.is_scalar or self.shape[0] != self.shape[1]:
            return False
        return bool(np.all(np.abs(self.coefficients - self.coefficients.transpose(0, 2, 1)) <= tol))

    def _index(self, variable: str) -> int:
        try:
            return self.variables.index(str(variable))
        except ValueError:
            raise VariableError(
                f"{variable!r} is not a variable of this polynomial (variables: {self.variables})"
            ) from None

    # ----------------------------------------------------------------- alignment
    def with_variables(self, variables: Sequence[str]) -> "PolynomialMatrix":
        """The same polynomial expressed over ``variables`` (must contain every used variable)."""
        variables = _names(variables)
        if variables == self.variables:
            return self
        used = [v for j, v in enumerate(self.variables) if np.any(self.exponents[:, j])]
        missing = [v for v in used if v not in variables]
        if missing:
            raise VariableError(f"variables {missing} are used but not in {variables}")
        keep = [j for j, v in enumerate(self.variables) if v in variables]
        exps = mono.remap_columns(
            self.exponents[:, keep], tuple(self.variables[j] for j in keep), variables
        )
        coefs = self.coefficients
        position = [variables.index(self.variables[j]) for j in keep]
        if any(a > b for a, b in zip(position, position[1:])):
            # rows stay distinct and non-zero, but re-ordering variables changes the graded order
            order = mono.graded_order(exps)
            exps, coefs = exps[order], coefs[order]
        return _make(variables, exps, coefs, canonical=True)

    def _aligned(self, other: "PolynomialMatrix"):
        names = mono.merge_variables(self.variables, other.variables)
        return self.with_variables(names), other.with_variables(names), names

    # ----------------------------------------------------------------- arithmetic
    def __neg__(self) -> "PolynomialMatrix":
        return _make(self.variables, self.exponents, -self.coefficients, canonical=True)

    def __add__(self, other):
        other = _coerce(other, self.variables)
        if other is NotImplemented:
            return NotImplemented
        a, b, names = self._aligned(other)
        ca, cb = _broadcast_pair(a.coefficients, b.coefficients, "+")
        return _make(names, np.vstack([a.exponents, b.exponents]), np.concatenate([ca, cb]))

    __radd__ = __add__

    def __sub__(self, other):
        other = _coerce(other, self.variables)
        if other is NotImplemented:
            return NotImplemented
        return self + (-other)

    def __rsub__(self, other):
        other = _coerce(other, self.variables)
        if other is NotImplemented:
            return NotImplemented
        return other + (-self)

    def __mul__(self, other):
        """Product with a scalar polynomial or a number (use ``@`` for matrix products)."""
        other = _coerce(other, self.variables)
        if other is NotImplemented:
            return NotImplemented
        if not (self.is_scalar or other.is_scalar):
            raise ShapeError(
                f"'*' of two polynomial matrices ({self.shape} and {other.shape}) is ambiguous; "
                "use '@' for the matrix product"
            )
        a, b, names = self._aligned(other)
        exps = mono.pairwise_sums(a.exponents, b.exponents)
        ca, cb = a.coefficients, b.coefficients
        if a.is_scalar and b.is_scalar:
            coefs = np.multiply.outer(ca, cb).reshape(-1)
        elif a.is_scalar:
            coefs = (ca[:, None, None, None] * cb[None]).reshape((exps.shape[0],) + cb.shape[1:])
        else:
            coefs = (ca[:, None] * cb[None, :, None, None]).reshape((exps.shape[0],) + ca.shape[1:])
        return _make(names, exps, coefs)

    __rmul__ = __mul__

    def __truediv__(self, other):
        if isinstance(other, Number) or (isinstance(other, np.ndarray) and other.ndim == 0):
            return self * (1.0 / float(other))
        return NotImplemented

    def __matmul__(self, other):
        other = _coerce(other, self.variables)
        if other is NotImplemented:
            return NotImplemented
        return _matmul(self, other)

    def __rmatmul__(self, other):
        if isinstance(other, np.ndarray) and other.ndim == 1:
            other = other.reshape(1, -1)  # a vector on the left is a row (on the right, a column)
        other = _coerce(other, self.variables)
        if other is NotImplemented:
            return NotImplemented
        return _matmul(other, self)

    def __pow__(self, k: int) -> "PolynomialMatrix":
        if not self.is_scalar:
            raise ShapeError("only scalar polynomials can be raised to a power")
        if int(k) != k or k < 0:
            raise PolynomialError(f"exponent must be a non-negative integer, got {k!r}")
        result = Polynomial.constant(1.0, self.variables)
        base = self
        k = int(k)
        while k:
            if k & 1:
                result = result * base
            base = base * base
            k >>= 1
        return result

    @property
    def T(self) -> "PolynomialMatrix":
        if self.is_scalar:
            return self
        return _make(self.variables, self.exponents, self.coefficients.transpose(0, 2, 1), canonical=True)

    def __getitem__(self, index) -> "PolynomialMatrix":
        if self.is_scalar:
            raise ShapeError("a scalar polynomial cannot be indexed")
        index = index if isinstance(index, tuple) else (index,)
        sub = self.coefficients[(slice(None),) + index]
        if sub.ndim == 2:  # a row or column: keep it a matrix
            if isinstance(index[0], (int, np.integer)):
                sub = sub[:, None, :]
            else:
                sub = sub[:, :, None]
        return _make(self.variables, self.exponents, sub)

    # ----------------------------------------------------------------- calculus
    def diff(self, variable: str) -> "PolynomialMatrix":
        """Partial derivative with respect to ``variable`` (zero if it is not a variable)."""
        if str(variable) not in self.variables:
            return _make(self.variables, self.exponents[:0], self.coefficients[:0], canonical=True)
        j = self._index(variable)
        power = self.exponents[:, j]
        keep = power > 0
        exps = self.exponents[keep].copy()
        exps[:, j] -= 1
        factor = power[keep].astype(float).reshape((-1,) + (1,) * (self.coefficients.ndim - 1))
        return _make(self.variables, exps, self.coefficients[keep] * factor, canonical=True)

    def subs(self, replacements: Mapping[str, "PolynomialMatrix | float"]) -> "PolynomialMatrix":
        """Substitute variables by scalar polynomials (or numbers), all at once."""
        values: dict[str, PolynomialMatrix] = {}
        for name, value in replacements.items():
            value = _coerce(value, ())
            if value is NotImplemented or not value.is_scalar:
                raise ShapeError(
                    f"{str(name)!r} must be replaced by a scalar polynomial or a number"
                )
            values[str(name)] = value
        targets = [v for v in self.variables if v in values]
        if not targets:
            return self
        # Rename the targets to fresh names first, so that a replacement mentioning another
        # target (e.g. {x: y, y: x}) is not substituted again.
        taken = set(self.variables).union(*(v.variables for v in values.values()))
        fresh = {}
        for name in targets:
            k, cand = 0, f"_{name}"
            while cand in taken:
                k, cand = k + 1, f"_{name}_{k}"
            taken.add(cand)
            fresh[name] = cand
        result = _make(
            tuple(fresh.get(v, v) for v in self.variables),
            self.exponents,
            self.coefficients,
            canonical=True,
        )
        for name in targets:
            result = result._subs_one(fresh[name], values[name])
        return result

    def _subs_one(self, name: str, value: "PolynomialMatrix") -> "PolynomialMatrix":
        j = self._index(name)
        rest_names = self.variables[:j] + self.variables[j + 1 :]
        powers = self.exponents[:, j]
        rest = np.delete(self.exponents, j, axis=1)
        out = None
        value_power = Polynomial.constant(1.0, value.variables)
        for k in range(int(powers.max(initial=0)) + 1):
            sel = powers == k
            if np.any(sel):
                part = _make(rest_names, rest[sel], self.coefficients[sel]) * value_power
                out = part if out is None else out + part
            value_power = value_power * value
        if out is None:
            out = _make(rest_names, rest[:0], self.coefficients[:0], canonical=True)
        return out

    # ----------------------------------------------------------------- evaluation
    def monomial_values(self, points: np.ndarray | Mapping[str, ArrayLike]) -> np.ndarray:
        """Values of every monomial at every point: array ``(N, T)``."""
        pts = self._points(points)
        n = pts.shape[0]
        if self.n_terms == 0:
            return np.zeros((n, 0))
        vals = np.ones((n, self.n_terms))
        for j in range(len(self.variables)):
            e = self.exponents[:, j]
            if np.any(e):
                vals *= pts[:, j : j + 1] ** e[None, :]
        return vals

    def evaluate(self, points: np.ndarray | Mapping[str, ArrayLike]) -> np.ndarray:
        """Values at many points at once: ``(N, *shape)`` for ``N`` points."""
        vals = self.monomial_values(points)
        flat = self.coefficients.reshape(self.n_terms, int(np.prod(self.shape, dtype=np.int64)))
        return (vals @ flat).reshape((vals.shape[0],) + self.shape)

    __call__ = evaluate

    def _points(self, points) -> np.ndarray:
        if isinstance(points, Mapping):
            missing = [v for v in self.variables if v not in points]
            if missing:
                raise VariableError(f"no values given for variables {missing}")
            cols = [np.atleast_1d(np.asarray(points[v], dtype=float)) for v in self.variables]
            n = max((c.size for c in cols), default=1)
            return np.column_stack([np.broadcast_to(c, (n,)) for c in cols]) if cols else np.zeros((n, 0))
        pts = np.asarray(points, dtype=float)
        if pts.ndim <= 1:
            pts = pts.reshape(1, -1)
        if pts.ndim != 2 or pts.shape[1] != len(self.variables):
            raise ShapeError(
                f"points of shape {pts.shape} do not match the polynomial's "
                f"{len(self.variables)} variables {self.variables}"
            )
        return pts

    # ----------------------------------------------------------------- comparison / printing
    def allclose(self, other, atol: float = 1e-9) -> bool:
        diff = self - other
        return diff.is_zero(atol)

    def entry(self, i: int, j: int) -> "Polynomial":
        return _make(self.variables, self.exponents, self.coefficients[:, i, j])

    def __repr__(self) -> str:
        if self.is_scalar:
            return f"Polynomial({format_polynomial(self)})"
        rows = [
            "[" + ", ".join(format_polynomial(self.entry(i, j)) for j in range(self.shape[1])) + "]"
            for i in range(self.shape[0])
        ]
        return f"PolynomialMatrix({self.shape[0]}x{self.shape[1]}: [" + ", ".join(rows) + "])"

    __str__ = __repr__


class Polynomial(PolynomialMatrix):
    """A scalar polynomial: a :class:`PolynomialMatrix` of shape ``()``."""

    __slots__ = ()


def format_polynomial(p: PolynomialMatrix, precision: int = 6) -> str:
    """Human-readable ``3*x^2*y - 0.5`` form of a scalar polynomial."""
    if not p.is_scalar:
        raise ShapeError("format_polynomial needs a scalar polynomial; format entries one by one")
    if p.n_terms == 0:
        return "0"
    parts = []
    order = mono.graded_order(p.exponents)[::-1]  # highest degree first, x^2 before x*y
    for t in order:
        c = float(p.coefficients[t])
        mono_txt = "*".join(
            v if e == 1 else f"{v}^{e}" for v, e in zip(p.variables, p.exponents[t]) if e
        )
        mag = f"{abs(c):.{precision}g}"
        body = mono_txt if mono_txt and mag == "1" else (f"{mag}*{mono_txt}" if mono_txt else mag)
        sign = "-" if c < 0 else "+"
        parts.append((sign, body))
    text = ("-" if parts[0][0] == "-" else "") + parts[0][1]
    for sign, body in parts[1:]:
        text += f" {sign} {body}"
    return text


def _names(variables) -> tuple[str, ...]:
    """Variable names as a tuple; a bare string is refused (``"xy"`` is not ``("x", "y")``)."""
    if isinstance(variables, str):
        raise VariableError(
            f"variables must be a sequence of names, not the string {variables!r}; "
            f"use [{variables!r}] for a single variable"
        )
    return tuple(str(v) for v in variables)


def _make(variables, exponents, coefficients, canonical: bool = False) -> PolynomialMatrix:
    cls = Polynomial if np.ndim(coefficients) == 1 else PolynomialMatrix
    return cls(variables, exponents, coefficients, canonical=canonical)


def _canonicalise(exps: np.ndarray, coefs: np.ndarray):
    """Merge equal monomials, drop exact zeros, sort in graded order."""
    if exps.shape[0] == 0:
        return exps, coefs
    distinct, inverse = mono.unique_rows(exps)
    flat = coefs.reshape(coefs.shape[0], -1)
    summed = mono.aggregation_matrix(inverse, distinct.shape[0]) @ flat
    keep = np.any(summed != 0.0, axis=1)
    return distinct[keep], summed[keep].reshape((int(keep.sum()),) + coefs.shape[1:])


def _coerce(value, variables) -> PolynomialMatrix:
    """Numbers and numeric arrays become constant polynomials; other types are not ours."""
    if isinstance(value, PolynomialMatrix):
        return value
    if isinstance(value, (Number, np.number)) and not isinstance(value, bool):
        return PolynomialMatrix.constant(float(value))
    if isinstance(value, np.ndarray) and value.dtype.kind in "fiu":
        return PolynomialMatrix.constant(value)
    return NotImplemented


def _broadcast_pair(ca: np.ndarray, cb: np.ndarray, op: str):
    if ca.shape[1:] == cb.shape[1:]:
        return ca, cb
    if ca.ndim == 1:
        return np.broadcast_to(ca[:, None, None], (ca.shape[0],) + cb.shape[1:]), cb
    if cb.ndim == 1:
        return ca, np.broadcast_to(cb[:, None, None], (cb.shape[0],) + ca.shape[1:])
    raise ShapeError(f"cannot apply '{op}' to shapes {ca.shape[1:]} and {cb.shape[1:]}")


def _matmul(a: PolynomialMatrix, b: PolynomialMatrix) -> PolynomialMatrix:
    if a.is_scalar or b.is_scalar:
        raise ShapeError("'@' needs two polynomial matrices; use '*' with a scalar")
    if a.shape[1] != b.shape[0]:
        raise ShapeError(f"cannot multiply {a.shape} by {b.shape}: inner sizes differ")
    a, b, names = a._aligned(b)
    exps = mono.pairwise_sums(a.exponents, b.exponents)
    coefs = np.einsum("ark,bkc->abrc", a.coefficients, b.coefficients, optimize=True)
    return _make(names, exps, coefs.reshape((exps.shape[0], a.shape[0], b.shape[1])))
