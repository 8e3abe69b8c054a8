"""Exact polynomial matrices: the matrix M(x) of Theorem 1 and Gram products, over the rationals.

Entries are :class:`~.polynomial.ExactPolynomial` over one shared variable list; products use
the packed-exponent kernels of :mod:`.polynomial`.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import Any

from .polynomial import (_FIELD_LIMIT, Exponent, ExactPolynomial, MatrixOperand,
                         _accumulate_packed, _accumulate_tuples, _add_into, _as_coefficient,
                         _as_index, _check_exponent, _check_variables, _identity, _nonzero,
                         _unpack)

__all__ = ["ExactMatrix"]


class ExactMatrix(MatrixOperand):
    """An immutable rows × cols matrix of :class:`ExactPolynomial` over one variables tuple.

    Each row is stored sparsely (column → nonzero entry), so zero entries cost nothing in sums and
    products.
    """

    __slots__ = ("_rows", "_shape", "_variables")

    def __init__(self, entries: Sequence[Sequence[ExactPolynomial]],
                 variables: Iterable[str] | None = None) -> None:
        grid = [list(row) for row in entries]
        ncols = len(grid[0]) if grid else 0
        names = _check_variables(variables) if variables is not None else None
        rows: list[dict[int, ExactPolynomial]] = []
        for i, row in enumerate(grid):
            if len(row) != ncols:
                raise ValueError(f"row {i} has {len(row)} entries, row 0 has {ncols}")
            sparse = {}
            for j, p in enumerate(row):
                if not isinstance(p, ExactPolynomial):
                    raise TypeError(f"entry ({i}, {j}) is a {type(p).__name__}, not an ExactPolynomial")
                if names is None:
                    names = p._variables
                elif p._variables != names:
                    raise ValueError(f"entry ({i}, {j}) is over the variables {p._variables}, "
                                     f"the matrix is over {names}")
                if p._terms:
                    sparse[j] = p
            rows.append(sparse)
        if names is None:
            raise ValueError("an empty matrix needs its variables given explicitly")
        self._init(tuple(rows), (len(grid), ncols), names)

    def _init(self, rows: tuple[dict[int, ExactPolynomial], ...], shape: tuple[int, int],
              variables: tuple[str, ...]) -> None:
        object.__setattr__(self, "_rows", rows)
        object.__setattr__(self, "_shape", shape)
        object.__setattr__(self, "_variables", variables)

    @classmethod
    def _make(cls, rows: Iterable[dict[int, ExactPolynomial]], shape: tuple[int, int],
              variables: tuple[str, ...]) -> ExactMatrix:
        out = object.__new__(cls)
        out._init(tuple(rows), shape, variables)
        return out

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("ExactMatrix is immutable")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def zeros(cls, rows: int, cols: int, variables: Iterable[str]) -> ExactMatrix:
        """The rows × cols zero matrix."""
        if rows < 0 or cols < 0:
            raise ValueError(f"a matrix shape must be non-negative, got ({rows}, {cols})")
        return cls._make([{} for _ in range(rows)], (rows, cols), _check_variables(variables))

    @classmethod
    def identity(cls, n: int, variables: Iterable[str], scale: Any = 1) -> ExactMatrix:
        """``scale`` times the n × n identity."""
        if n < 0:
            raise ValueError(f"an identity matrix needs n >= 0, got {n}")
        names = _check_variables(variables)
        d = ExactPolynomial.constant(scale, names)
        return cls._make([{i: d} if d._terms else {} for i in range(n)], (n, n), names)

    @classmethod
    def from_constants(cls, values: Any, variables: Iterable[str],
                       convert: Callable[[Any], Any] = _identity) -> ExactMatrix:
        """A constant matrix from a 2-D nested list (or array) of numbers, each through ``convert``."""
        names = _check_variables(variables)
        grid = _nested(values, "from_constants")
        ncols = len(grid[0]) if grid else 0
        zero = (0,) * len(names)
        rows = []
        for i, row in enumerate(grid):
            if len(row) != ncols:
                raise ValueError(f"from_constants: row {i} has {len(row)} entries, row 0 has {ncols}")
            sparse = {}
            for j, v in enumerate(row):
                c = _as_coefficient(convert(v))
                if c != 0:
                    sparse[j] = ExactPolynomial._make(names, {zero: c})
            rows.append(sparse)
        return cls._make(rows, (len(grid), ncols), names)

    @classmethod
    def from_terms(cls, variables: Iterable[str], shape: Sequence[int],
                   terms: Iterable[tuple[Sequence[int], Any]],
                   convert: Callable[[Any], Any] = _identity) -> ExactMatrix:
        """Σ_t coefficients_t · x^exponent_t: the certificate's term format (through ``convert``)."""
        names = _check_variables(variables)
        nr, nc = (int(n) for n in shape)
        acc: list[dict[int, dict[Exponent, Any]]] = [{} for _ in range(nr)]
        for t, (exponent, coefficients) in enumerate(terms):
            key = _check_exponent(exponent, len(names))
            grid = _nested(coefficients, f"from_terms: term {t}")
            if len(grid) != nr or any(len(row) != nc for row in grid):
                raise ValueError(f"from_terms: the coefficients of term {t} are not {nr} x {nc}")
            for i, row in enumerate(grid):
                cells = acc[i]
                for j, v in enumerate(row):
                    c = _as_coefficient(convert(v))
                    if c != 0:
                        _add_into(cells.setdefault(j, {}), key, c)
        rows = []
        for cells in acc:
            sparse = {}
            for j, d in cells.items():
                d = _nonzero(d)
                if d:
                    sparse[j] = ExactPolynomial._make(names, d)
            rows.append(sparse)
        return cls._make(rows, (nr, nc), names)

    @staticmethod
    def bmat(blocks: Sequence[Sequence[ExactMatrix | None]]) -> ExactMatrix:
        """The block matrix of a 2-D list of matrices (None for a zero block; sizes inferred)."""
        grid = [list(row) for row in blocks]
        if not grid or not grid[0]:
            raise ValueError("bmat needs at least one block")
        nbc = len(grid[0])
        if any(len(row) != nbc for row in grid):
            raise ValueError("bmat: every block row must have the same number of blocks")
        heights: list[int | None] = [None] * len(grid)
        widths: list[int | None] = [None] * nbc
        names = None
        for bi, row in enumerate(grid):
            for bj, b in enumerate(row):
                if b is None:
                    continue
                if not isinstance(b, ExactMatrix):
                    raise TypeError(f"bmat: block ({bi}, {bj}) is a {type(b).__name__}")
                if names is None:
                    names = b._variables
                elif b._variables != names:
                    raise ValueError(f"bmat: block ({bi}, {bj}) is over {b._variables}, not {names}")
                h, w = b._shape
                if heights[bi] not in (None, h):
                    raise ValueError(f"bmat: block ({bi}, {bj}) has {h} rows, "
                                     f"its block row has {heights[bi]}")
                if widths[bj] not in (None, w):
                    raise ValueError(f"bmat: block ({bi}, {bj}) has {w} columns, "
                                     f"its block column has {widths[bj]}")
                heights[bi], widths[bj] = h, w
        if None in heights or None in widths:
            which = [f"row {i}" for i, h in enumerate(heights) if h is None]
            which += [f"column {j}" for j, w in enumerate(widths) if w is None]
            raise ValueError(f"bmat cannot infer the size of block {', '.join(which)}: "
                             "all its blocks are None")
        offsets = [0]
        for w in widths:
            offsets.append(offsets[-1] + w)
        rows: list[dict[int, ExactPolynomial]] = []
        for bi, brow in enumerate(grid):
            for r in range(heights[bi]):
                sparse = {}
                for bj, b in enumerate(brow):
                    if b is not None:
                        off = offsets[bj]
                        for j, p in b._rows[r].items():
                            sparse[off + j] = p
                rows.append(sparse)
        return ExactMatrix._make(rows, (len(rows), offsets[-1]), names)

    # ------------------------------------------------------------------ accessors
    @property
    def shape(self) -> tuple[int, int]:
        return self._shape

    @property
    def variables(self) -> tuple[str, ...]:
        return self._variables

    @property
    def is_zero(self) -> bool:
        return not any(self._rows)

    def __getitem__(self, key: tuple[int, int]) -> ExactPolynomial:
        try:
            i, j = key
        except (TypeError, ValueError):
            raise TypeError(f"index an ExactMatrix with a pair (i, j), got {key!r}") from None
        nr, nc = self._shape
        i, j = _as_index(i), _as_index(j)
        if not (-nr <= i < nr and -nc <= j < nc):
            raise IndexError(f"index ({i}, {j}) is out of range for a {nr} x {nc} matrix")
        p = self._rows[i % nr].get(j % nc)
        return p if p is not None else ExactPolynomial._make(self._variables, {})

    def nonzero_entries(self) -> Iterator[tuple[int, int, ExactPolynomial]]:
        """(i, j, entry) for every nonzero entry, row by row."""
        for i, row in enumerate(self._rows):
            for j in sorted(row):
                yield i, j, row[j]

    def to_lists(self) -> list[list[ExactPolynomial]]:
        """The entries as a dense nested list."""
        return [[self[i, j] for j in range(self._shape[1])] for i in range(self._shape[0])]

    def is_constant(self) -> bool:
        return all(p.is_constant() for row in self._rows for p in row.values())

    def constant_value(self, zero: Any = 0) -> list[list[Any]]:
        """The entries as numbers (``zero`` for zero entries); ValueError if an entry is not constant."""
        out = []
        for i, row in enumerate(self._rows):
            line = [zero] * self._shape[1]
            for j, p in row.items():
                if not p.is_constant():
                    raise ValueError(f"the matrix is not constant: entry ({i}, {j}) is {p}")
                line[j] = p.constant_term()
            out.append(line)
        return out

    def max_abs_coefficient(self) -> Any:
        """Largest |coefficient| over all entries (the int 0 for the zero matrix)."""
        return max((p.max_abs_coefficient() for row in self._rows for p in row.values()), default=0)

    def variables_used(self) -> set[str]:
        """The variables that occur (with a positive power) in some entry."""
        seen = [False] * len(self._variables)
        for row in self._rows:
            for p in row.values():
                for e in p._terms:
                    for k, x in enumerate(e):
                        if x:
                            seen[k] = True
        return {n for n, s in zip(self._variables, seen) if s}

    def degree_in(self, name: str) -> int:
        """Largest degree in ``name`` over the entries; -1 for the zero matrix."""
        if name not in self._variables:
            raise ValueError(f"variable {name!r} is not one of {self._variables}")
        return max((p.degree_in(name) for row in self._rows for p in row.values()), default=-1)

    def is_symmetric(self) -> bool:
        nr, nc = self._shape
        if nr != nc:
            return False
        return all(self._rows[j].get(i) == p for i, row in enumerate(self._rows) for j, p in row.items())

    @property
    def T(self) -> ExactMatrix:
        rows: list[dict[int, ExactPolynomial]] = [{} for _ in range(self._shape[1])]
        for i, row in enumerate(self._rows):
            for j, p in row.items():
                rows[j][i] = p
        return self._make(rows, (self._shape[1], self._shape[0]), self._variables)

    def block(self, rows: Sequence[int], cols: Sequence[int]) -> ExactMatrix:
        """The sub-matrix of the given row and column indices (in that order)."""
        nr, nc = self._shape
        rows, cols = [_as_index(r) for r in rows], [_as_index(c) for c in cols]
        bad = [r for r in rows if not 0 <= r < nr] + [c for c in cols if not 0 <= c < nc]
        if bad:
            raise IndexError(f"block indices {bad} are out of range for a {nr} x {nc} matrix")
        out = []
        for r in rows:
            row = self._rows[r]
            out.append({k: row[c] for k, c in enumerate(cols) if c in row})
        return self._make(out, (len(rows), len(cols)), self._variables)

    # ------------------------------------------------------------------ entrywise maps
    def _map_nonzero(self, fn: Callable[[ExactPolynomial], ExactPolynomial],
                     variables: tuple[str, ...] | None = None) -> ExactMatrix:
        """fn applied to the nonzero entries; fn must map zero to zero."""
        rows = []
        for row in self._rows:
            sparse = {}
            for j, p in row.items():
                q = fn(p)
                if q._terms:
                    sparse[j] = q
            rows.append(sparse)
        return self._make(rows, self._shape, self._variables if variables is None else variables)

    def map(self, fn: Callable[[ExactPolynomial], ExactPolynomial]) -> ExactMatrix:
        """The matrix of ``fn(entry)`` for every entry (zero entries included)."""
        zero = ExactPolynomial._make(self._variables, {})
        at_zero = fn(zero)
        entries = [[fn(p) if (p := row.get(j)) is not None else at_zero for j in range(self._shape[1])]
                   for row in self._rows]
        if not isinstance(at_zero, ExactPolynomial):
            raise TypeError(f"map: fn returned a {type(at_zero).__name__}, not an ExactPolynomial")
        return ExactMatrix(entries, variables=at_zero._variables)

    def derivative(self, name: str) -> ExactMatrix:
        if name not in self._variables:
            raise ValueError(f"variable {name!r} is not one of {self._variables}")
        return self._map_nonzero(lambda p: p.derivative(name))

    def substitute(self, values: Mapping[str, Any]) -> ExactMatrix:
        unknown = sorted(n for n in values if n not in self._variables)
        if unknown:
            raise ValueError(f"cannot substitute {unknown}: not among the variables {self._variables}")
        return self._map_nonzero(lambda p: p.substitute(values))

    def reduce_circle(self, s: str, c: str) -> ExactMatrix:
        for n in (s, c):
            if n not in self._variables:
                raise ValueError(f"variable {n!r} is not one of {self._variables}")
        return self._map_nonzero(lambda p: p.reduce_circle(s, c))

    def over(self, variables: Iterable[str]) -> ExactMatrix:
        """The same matrix over another variables tuple (see :meth:`ExactPolynomial.over`)."""
        names = _check_variables(variables)
        return self._map_nonzero(lambda p: p.over(names), names)

    # ------------------------------------------------------------------ arithmetic
    def _check_same(self, other: ExactMatrix, op: str) -> None:
        if other._variables != self._variables:
            raise ValueError(f"matrices over different variables {self._variables} "
                             f"and {other._variables}")
        if op != "@" and other._shape != self._shape:
            raise ValueError(f"cannot {op} matrices of shapes {self._shape} and {other._shape}")

    def _add(self, other: ExactMatrix, sign: int) -> ExactMatrix:
        self._check_same(other, "add" if sign > 0 else "subtract")
        rows = []
        for a, b in zip(self._rows, other._rows):
            out = dict(a)
            for j, q in b.items():
                p = out.get(j)
                r = (q if sign > 0 else -q) if p is None else (p + q if sign > 0 else p - q)
                if r._terms:
                    out[j] = r
                else:
                    del out[j]
            rows.append(out)
        return self._make(rows, self._shape, self._variables)

    def __add__(self, other: Any) -> ExactMatrix:
        if not isinstance(other, ExactMatrix):
            return NotImplemented
        return self._add(other, 1)

    def __sub__(self, other: Any) -> ExactMatrix:
        if not isinstance(other, ExactMatrix):
            return NotImplemented
        return self._add(other, -1)

    def __neg__(self) -> ExactMatrix:
        return self._map_nonzero(lambda p: -p)

    def __mul__(self, other: Any) -> ExactMatrix:
        """Entrywise scaling by a number or by an ExactPolynomial over the same variables."""
        if isinstance(other, ExactMatrix):
            return NotImplemented
        if isinstance(other, ExactPolynomial):
            if other._variables != self._variables:
                raise ValueError(f"cannot scale a matrix over {self._variables} by a polynomial "
                                 f"over {other._variables}")
            if other.is_zero:
                return self.zeros(*self._shape, self._variables)
        else:
            other = _as_coefficient(other)
            if other == 0:
                return self.zeros(*self._shape, self._variables)
        return self._map_nonzero(lambda p: p * other)

    __rmul__ = __mul__

    def _max_exponent(self) -> int:
        return max((p._packing()[1] for row in self._rows for p in row.values()), default=0)

    def __matmul__(self, other: Any) -> ExactMatrix:
        if not isinstance(other, ExactMatrix):
            return NotImplemented
        self._check_same(other, "@")
        if self._shape[1] != other._shape[0]:
            raise ValueError(f"cannot multiply matrices of shapes {self._shape} and {other._shape}")
        names, nvars = self._variables, len(self._variables)
        if min(self._shape + other._shape) >= _DENSE_MIN and self.is_constant() \
                and other.is_constant():
            fast = _constant_product(self, other)
            if fast is not None:
                return fast
        packed = self._max_exponent() + other._max_exponent() < _FIELD_LIMIT
        if packed:
            operand: Callable[[ExactPolynomial], Any] = lambda p: p._packing()[0]
            accumulate: Callable[..., None] = _accumulate_packed
            finish: Callable[[dict], dict] = lambda acc: _unpack(acc, nvars)
        else:
            operand = lambda p: tuple(p._terms.items())
            accumulate, finish = _accumulate_tuples, _nonzero
        right = [[(j, operand(p)) for j, p in row.items()] for row in other._rows]
        rows = []
        for row in self._rows:
            cells: dict[int, dict] = {}
            for k, a in row.items():
                targets = right[k]
                if not targets:
                    continue
                pa = operand(a)
                for j, pb in targets:
                    acc = cells.get(j)
                    if acc is None:
                        acc = cells[j] = {}
                    accumulate(acc, pa, pb)
            out = {}
            for j in sorted(cells):
                terms = finish(cells[j])
                if terms:
                    out[j] = ExactPolynomial._make(names, terms)
            rows.append(out)
        return self._make(rows, (self._shape[0], other._shape[1]), names)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ExactMatrix):
            return NotImplemented
        return (self._shape == other._shape and self._variables == other._variables
                and self._rows == other._rows)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        nr, nc = self._shape
        nnz = sum(len(row) for row in self._rows)
        head = f"ExactMatrix({nr}x{nc} over {self._variables!r}, {nnz} nonzero"
        if nr * nc > 36:
            return head + ")"
        body = "; ".join(", ".join(str(self[i, j]) for j in range(nc)) for i in range(nr))
        return f"{head}: [{body}])"


def _nested(values: Any, where: str) -> list[list[Any]]:
    """A 2-D nested list from a nested sequence or an array (``tolist`` keeps numpy ints exact)."""
    data = values.tolist() if hasattr(values, "tolist") else values
    if isinstance(data, (str, bytes)) or not isinstance(data, Iterable):
        raise TypeError(f"{where}: expected a 2-D nested list, got {type(values).__name__}")
    grid = []
    for row in data:
        if isinstance(row, (str, bytes)) or not isinstance(row, Iterable):
            raise TypeError(f"{where}: expected a 2-D nested list, found the row {row!r}")
        grid.append(list(row))
    return grid


_DENSE_MIN = 8  # constant factors at least this large are multiplied as dense matrices in C


def _constant_product(a: ExactMatrix, b: ExactMatrix) -> ExactMatrix | None:
    """a @ b for constant matrices with flint's fmpq_mat (one C product instead of a Python
    triple loop: the RC ladder's 104 × 104 products went from seconds to milliseconds), or None
    when flint is absent or the coefficients are not fmpq."""
    try:
        import flint
    except ImportError:
        return None
    coefs = [c for m in (a, b) for row in m._rows for p in row.values()
             for c in p._terms.values()]
    if not all(isinstance(c, (flint.fmpq, int)) for c in coefs):
        return None
    left = flint.fmpq_mat(a.constant_value())
    right = flint.fmpq_mat(b.constant_value())
    product = (left * right).tolist()
    return ExactMatrix.from_constants(product, a._variables)
