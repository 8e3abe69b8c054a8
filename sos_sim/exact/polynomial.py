"""Exact sparse multivariate polynomials over the rationals (matrices of them: :mod:`.matrix`).

The exact checker rebuilds Theorem 1's matrix M(x) from a certificate and checks SOS identities with
these types, so nothing here may round.  Coefficients are whatever exact field elements the caller
supplies (``fractions.Fraction`` or ``flint.fmpq``; Python ints mix with both); they are only combined
with ``+ - * ==``, ``abs`` and comparison with 0 (never divided), and inexact numbers (floats) are refused with a
``TypeError`` rather than silently carried along.  A zero coefficient is never stored.

Exponents are tuples aligned with a polynomial's ``variables``.  Products pack each exponent tuple
into one Python int (a fixed bit field per variable) so that multiplying monomials is a single
integer addition: the matrix products of the checker are dominated by that inner loop.
"""

from __future__ import annotations

import numbers
import struct
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from decimal import Decimal
from fractions import Fraction
from functools import lru_cache
from math import comb
from operator import index as _as_index
from types import MappingProxyType
from typing import Any

__all__ = ["ExactPolynomial", "MatrixOperand"]

Exponent = tuple[int, ...]

_FIELD_LIMIT = 1 << 32  # packed exponents: 32 bits a variable, exact while every exponent is below

_NOT_COEFFICIENTS = (str, bytes, bytearray, list, tuple, dict, set, frozenset, Decimal, type(None))
_accepted_types: set[type] = {int, Fraction}  # types known to pass _as_coefficient unchanged


class MatrixOperand:
    """Base of :class:`~.matrix.ExactMatrix`: a polynomial leaves its products and sums with
    one to the matrix (without importing it, which would be circular)."""

    __slots__ = ()


def _identity(value: Any) -> Any:
    return value


def _as_coefficient(value: Any) -> Any:
    """``value`` as a coefficient: integers become Python ints, inexact or non-numbers are refused."""
    kind = type(value)
    if kind in _accepted_types:
        return value
    if isinstance(value, numbers.Integral):  # bool, numpy ints: Python ints never overflow
        return int(value)
    if isinstance(value, numbers.Rational):
        _accepted_types.add(kind)
        return value
    if isinstance(value, numbers.Complex):  # float, complex, numpy floats, mpmath mpf
        raise TypeError(f"coefficient {value!r} ({kind.__name__}) is inexact: exact polynomials take "
                        "Fraction, fmpq or int coefficients (convert floats first)")
    if isinstance(value, _NOT_COEFFICIENTS + (ExactPolynomial, MatrixOperand)):
        raise TypeError(f"{kind.__name__} {value!r} is not a coefficient")
    _accepted_types.add(kind)  # e.g. flint.fmpq, which is not registered with ``numbers``
    return value


def _check_variables(variables: Iterable[str]) -> tuple[str, ...]:
    if isinstance(variables, str):
        raise TypeError(f"variables must be a sequence of names, got the string {variables!r}")
    out = tuple(variables)
    for name in out:
        if not isinstance(name, str) or not name:
            raise ValueError(f"variable names must be non-empty strings, got {name!r}")
    if len(set(out)) != len(out):
        dup = sorted({n for n in out if out.count(n) > 1})
        raise ValueError(f"variables {out} repeat {dup}")
    return out


def _check_exponent(exponent: Any, nvars: int) -> Exponent:
    try:
        key = tuple(_as_index(e) for e in exponent)
    except TypeError:
        raise TypeError(f"exponent {exponent!r} is not a tuple of integers") from None
    if len(key) != nvars:
        raise ValueError(f"exponent {exponent!r} has {len(key)} entries, the variables have {nvars}")
    if any(e < 0 for e in key):
        raise ValueError(f"exponent {exponent!r} has a negative entry")
    return key


@lru_cache(maxsize=None)
def _codec(nvars: int) -> struct.Struct:
    """Exponent tuple <-> little-endian bytes of the packed int (one unsigned 32-bit field each)."""
    return struct.Struct(f"<{nvars}I")


def _pack(exponent: Exponent, codec: struct.Struct) -> int:
    return int.from_bytes(codec.pack(*exponent), "little")


def _accumulate_packed(acc: dict, left: Sequence[tuple[int, Any]],
                       right: Sequence[tuple[int, Any]]) -> None:
    """acc += left * right, for polynomials given as (packed exponent, coefficient) pairs."""
    get = acc.get
    for ka, ca in left:
        for kb, cb in right:
            key = ka + kb
            old = get(key)
            acc[key] = ca * cb if old is None else old + ca * cb


def _accumulate_tuples(acc: dict, left: Sequence[tuple[Exponent, Any]],
                       right: Sequence[tuple[Exponent, Any]]) -> None:
    """acc += left * right with tuple exponents: the fallback for exponents too large to pack."""
    get = acc.get
    for ea, ca in left:
        for eb, cb in right:
            key = tuple(a + b for a, b in zip(ea, eb))
            old = get(key)
            acc[key] = ca * cb if old is None else old + ca * cb


def _unpack(acc: Mapping[int, Any], nvars: int) -> dict[Exponent, Any]:
    """Packed-exponent accumulator → exponent-tuple terms, zeros dropped."""
    unpack, size = _codec(nvars).unpack, _codec(nvars).size
    return {unpack(k.to_bytes(size, "little")): c for k, c in acc.items() if c != 0}


def _nonzero(acc: Mapping[Exponent, Any]) -> dict[Exponent, Any]:
    return {k: c for k, c in acc.items() if c != 0}


def _add_into(acc: dict, key: Exponent, value: Any) -> None:
    old = acc.get(key)
    acc[key] = value if old is None else old + value


def _power(v: Any, k: int) -> Any:
    """v**k (k >= 1) by products only, so any exact field type works."""
    result = None
    while True:
        if k & 1:
            result = v if result is None else result * v
        k >>= 1
        if not k:
            return result
        v = v * v


def _is_negative(c: Any) -> bool:
    try:
        return bool(c < 0)
    except TypeError:  # an unordered field: print every sign as "+"
        return False


def _format(variables: tuple[str, ...], terms: Mapping[Exponent, Any]) -> str:
    if not terms:
        return "0"
    order = sorted(terms, key=lambda e: (-sum(e), tuple(-x for x in e)))
    text = ""
    for k, exp in enumerate(order):
        c = terms[exp]
        negative = _is_negative(c)
        size = -c if negative else c
        mono = "*".join(n if e == 1 else f"{n}**{e}" for n, e in zip(variables, exp) if e)
        body = str(size) if not mono else mono if size == 1 else f"{size}*{mono}"
        if k == 0:
            text = ("-" if negative else "") + body
        else:
            text += (" - " if negative else " + ") + body
    return text


class ExactPolynomial:
    """An immutable sparse polynomial with exact coefficients over a fixed tuple of variables.

    ``terms`` maps exponent tuples (aligned with ``variables``) to nonzero coefficients.  Two
    polynomials combine only when their ``variables`` tuples are identical; :meth:`over` re-expresses
    a polynomial over another tuple.
    """

    __slots__ = ("_variables", "_terms", "_packed", "_hash")

    def __init__(self, variables: Iterable[str],
                 terms: Mapping[Sequence[int], Any] | Iterable[tuple[Sequence[int], Any]] = ()) -> None:
        names = _check_variables(variables)
        nvars = len(names)
        items = terms.items() if isinstance(terms, Mapping) else terms
        acc: dict[Exponent, Any] = {}
        for exponent, coefficient in items:
            _add_into(acc, _check_exponent(exponent, nvars), _as_coefficient(coefficient))
        self._init(names, _nonzero(acc))

    def _init(self, variables: tuple[str, ...], terms: dict[Exponent, Any]) -> None:
        object.__setattr__(self, "_variables", variables)
        object.__setattr__(self, "_terms", terms)
        object.__setattr__(self, "_packed", None)
        object.__setattr__(self, "_hash", None)

    @classmethod
    def _make(cls, variables: tuple[str, ...], terms: dict[Exponent, Any]) -> ExactPolynomial:
        """Trusted constructor: ``terms`` already validated, zero-free and owned by the result."""
        out = object.__new__(cls)
        out._init(variables, terms)
        return out

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("ExactPolynomial is immutable")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def zero(cls, variables: Iterable[str]) -> ExactPolynomial:
        """The zero polynomial over ``variables``."""
        return cls._make(_check_variables(variables), {})

    @classmethod
    def constant(cls, c: Any, variables: Iterable[str]) -> ExactPolynomial:
        """The constant polynomial ``c`` over ``variables``."""
        names = _check_variables(variables)
        c = _as_coefficient(c)
        return cls._make(names, {(0,) * len(names): c} if c != 0 else {})

    @classmethod
    def variable(cls, name: str, variables: Iterable[str]) -> ExactPolynomial:
        """The polynomial ``name`` (one of ``variables``)."""
        names = _check_variables(variables)
        if name not in names:
            raise ValueError(f"variable {name!r} is not one of {names}")
        return cls._make(names, {tuple(int(n == name) for n in names): 1})

    # ------------------------------------------------------------------ accessors
    @property
    def variables(self) -> tuple[str, ...]:
        return self._variables

    @property
    def terms(self) -> Mapping[Exponent, Any]:
        """Exponent tuple → nonzero coefficient (a read-only view)."""
        return MappingProxyType(self._terms)

    @property
    def is_zero(self) -> bool:
        """True for the zero polynomial (a property, like ``variables``)."""
        return not self._terms

    def _index(self, name: str) -> int:
        try:
            return self._variables.index(name)
        except ValueError:
            raise ValueError(f"variable {name!r} is not one of {self._variables}") from None

    def degree(self) -> int:
        """Total degree; -1 for the zero polynomial."""
        return max((sum(e) for e in self._terms), default=-1)

    def degree_in(self, name: str) -> int:
        """Degree in the variable ``name``; -1 for the zero polynomial."""
        i = self._index(name)
        return max((e[i] for e in self._terms), default=-1)

    def coefficient(self, exponent: Sequence[int]) -> Any:
        """The coefficient of ``x**exponent`` (the int 0 when absent)."""
        return self._terms.get(_check_exponent(exponent, len(self._variables)), 0)

    def constant_term(self) -> Any:
        """The coefficient of the monomial 1 (the int 0 when absent)."""
        return self._terms.get((0,) * len(self._variables), 0)

    def is_constant(self) -> bool:
        """True when no variable occurs (the zero polynomial included)."""
        return not any(any(e) for e in self._terms)

    def max_abs_coefficient(self) -> Any:
        """Largest |coefficient| (the int 0 for the zero polynomial)."""
        return max((abs(c) for c in self._terms.values()), default=0)

    def map_coefficients(self, fn: Callable[[Any], Any]) -> ExactPolynomial:
        """The polynomial with every coefficient replaced by ``fn(coefficient)`` (zeros dropped)."""
        out = {}
        for e, c in self._terms.items():
            v = _as_coefficient(fn(c))
            if v != 0:
                out[e] = v
        return self._make(self._variables, out)

    # ------------------------------------------------------------------ arithmetic
    def _packing(self) -> tuple[tuple[tuple[int, Any], ...] | None, int]:
        """(packed terms or None when an exponent does not fit a field, largest exponent), cached."""
        packed = self._packed
        if packed is None:
            top = max((max(e, default=0) for e in self._terms), default=0)
            pairs = None
            if top < _FIELD_LIMIT:
                codec = _codec(len(self._variables))
                pairs = tuple((_pack(e, codec), c) for e, c in self._terms.items())
            packed = (pairs, top)
            object.__setattr__(self, "_packed", packed)
        return packed

    def _same_variables(self, other: ExactPolynomial) -> None:
        if other._variables != self._variables:
            raise ValueError(f"polynomials over different variables {self._variables} and "
                             f"{other._variables}: align them with .over() first")

    def _add(self, other: Any, sign: int) -> ExactPolynomial:
        if isinstance(other, ExactPolynomial):
            self._same_variables(other)
            out = dict(self._terms)
            for e, c in other._terms.items():
                old = out.get(e)
                new = (c if sign > 0 else -c) if old is None else (old + c if sign > 0 else old - c)
                if new == 0:
                    del out[e]
                else:
                    out[e] = new
            return self._make(self._variables, out)
        c = _as_coefficient(other)
        if c == 0:
            return self
        out = dict(self._terms)
        key = (0,) * len(self._variables)
        _add_into(out, key, c if sign > 0 else -c)
        if out[key] == 0:
            del out[key]
        return self._make(self._variables, out)

    def __add__(self, other: Any) -> ExactPolynomial:
        if isinstance(other, MatrixOperand):
            return NotImplemented
        return self._add(other, 1)

    __radd__ = __add__

    def __sub__(self, other: Any) -> ExactPolynomial:
        if isinstance(other, MatrixOperand):
            return NotImplemented
        return self._add(other, -1)

    def __rsub__(self, other: Any) -> ExactPolynomial:
        return (-self)._add(other, 1)

    def __neg__(self) -> ExactPolynomial:
        return self._make(self._variables, {e: -c for e, c in self._terms.items()})

    def __pos__(self) -> ExactPolynomial:
        return self

    def __mul__(self, other: Any) -> ExactPolynomial:
        if isinstance(other, MatrixOperand):
            return NotImplemented
        if isinstance(other, ExactPolynomial):
            self._same_variables(other)
            return self._times(other)
        c = _as_coefficient(other)
        if c == 0:
            return self._make(self._variables, {})
        return self._make(self._variables, {e: v * c for e, v in self._terms.items()})

    __rmul__ = __mul__

    def _times(self, other: ExactPolynomial) -> ExactPolynomial:
        if not self._terms or not other._terms:
            return self._make(self._variables, {})
        (pa, ta), (pb, tb) = self._packing(), other._packing()
        acc: dict = {}
        if ta + tb < _FIELD_LIMIT:
            _accumulate_packed(acc, pa, pb)
            return self._make(self._variables, _unpack(acc, len(self._variables)))
        _accumulate_tuples(acc, tuple(self._terms.items()), tuple(other._terms.items()))
        return self._make(self._variables, _nonzero(acc))

    def __pow__(self, n: int) -> ExactPolynomial:
        if not isinstance(n, numbers.Integral):
            return NotImplemented
        n = int(n)
        if n < 0:
            raise ValueError(f"a polynomial's power must be a non-negative integer, got {n}")
        result = self.constant(1, self._variables)
        base = self
        while n:
            if n & 1:
                result = result._times(base)
            n >>= 1
            if n:
                base = base._times(base)
        return result

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ExactPolynomial):
            return NotImplemented
        return self._variables == other._variables and self._terms == other._terms

    def __hash__(self) -> int:
        h = self._hash
        if h is None:
            h = hash((self._variables, frozenset(self._terms.items())))
            object.__setattr__(self, "_hash", h)
        return h

    # ------------------------------------------------------------------ calculus and rewriting
    def derivative(self, name: str) -> ExactPolynomial:
        """∂/∂name."""
        i = self._index(name)
        out = {}
        for e, c in self._terms.items():
            k = e[i]
            if k:
                out[e[:i] + (k - 1,) + e[i + 1:]] = c * k
        return self._make(self._variables, out)

    def substitute(self, values: Mapping[str, Any]) -> ExactPolynomial:
        """The named variables replaced by the given numbers (the ``variables`` tuple is kept)."""
        unknown = sorted(n for n in values if n not in self._variables)
        if unknown:
            raise ValueError(f"cannot substitute {unknown}: not among the variables {self._variables}")
        subs = [(self._index(n), _as_coefficient(v)) for n, v in values.items()]
        if not subs:
            return self
        powers: dict[tuple[int, int], Any] = {}
        out: dict[Exponent, Any] = {}
        for e, c in self._terms.items():
            key = list(e)
            for i, v in subs:
                k = e[i]
                if k:
                    p = powers.get((i, k))
                    if p is None:
                        p = powers[(i, k)] = _power(v, k)
                    c = c * p
                    key[i] = 0
            _add_into(out, tuple(key), c)
        return self._make(self._variables, _nonzero(out))

    def substitute_square(self, name: str, t_name: str) -> ExactPolynomial:
        """``name**(2k)`` replaced by ``t_name**k`` (every power of ``name`` must be even).

        ``t_name`` is already one of the variables; it stands for ``name**2``.
        """
        i, j = self._index(name), self._index(t_name)
        if i == j:
            raise ValueError(f"substitute_square needs two different variables, got {name!r} twice")
        out: dict[Exponent, Any] = {}
        for e, c in self._terms.items():
            if e[i] % 2:
                raise ValueError(f"substitute_square: {name} occurs to the odd power {e[i]} "
                                 f"(in the term with exponent {e})")
            key = list(e)
            key[j] += e[i] // 2
            key[i] = 0
            _add_into(out, tuple(key), c)
        return self._make(self._variables, _nonzero(out))

    def over(self, variables: Iterable[str]) -> ExactPolynomial:
        """The same polynomial over another variables tuple (dropped variables must not occur)."""
        names = _check_variables(variables)
        if names == self._variables:
            return self
        k = len(self._variables)
        if names[:k] == self._variables:  # appended variables: pad the exponents (hot path)
            pad = (0,) * (len(names) - k)
            return self._make(names, {e + pad: c for e, c in self._terms.items()})
        dropped = [n for n in self._variables if n not in names]
        used = [n for n in dropped if any(e[self._variables.index(n)] for e in self._terms)]
        if used:
            raise ValueError(f"cannot express the polynomial over {names}: it depends on {used}")
        where = [self._variables.index(n) if n in self._variables else None for n in names]
        out = {tuple(e[w] if w is not None else 0 for w in where): c for e, c in self._terms.items()}
        return self._make(names, out)

    def reduce_circle(self, s: str, c: str) -> ExactPolynomial:
        """The normal form modulo s² + c² − 1 in which every term has degree <= 1 in ``c``.

        Each term s^a c^(2q+r) m becomes Σ_k (−1)^k C(q, k) s^(a+2k) c^r m, from c² = 1 − s².
        """
        i, j = self._index(s), self._index(c)
        if i == j:
            raise ValueError(f"reduce_circle needs two different variables, got {s!r} twice")
        out: dict[Exponent, Any] = {}
        for e, coef in self._terms.items():
            q, r = divmod(e[j], 2)
            if q == 0:
                _add_into(out, e, coef)
                continue
            key = list(e)
            key[j] = r
            a = e[i]
            for k in range(q + 1):
                key[i] = a + 2 * k
                binom = comb(q, k)
                _add_into(out, tuple(key), coef * (-binom if k % 2 else binom))
        return self._make(self._variables, _nonzero(out))

    # ------------------------------------------------------------------ display
    def __str__(self) -> str:
        return _format(self._variables, self._terms)

    def __repr__(self) -> str:
        return f"ExactPolynomial({self._variables!r}, {self})"
