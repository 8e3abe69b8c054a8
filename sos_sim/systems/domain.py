"""The set on which a certificate must hold: a box on some names and constraints g >= 0.

Bounds are kept exactly (sympy numbers, e.g. -pi/3, for exact arc constraints in the sin/cos
lift) and as floats (for numerics and the certificate).  Names not in the box range over R.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import sympy as sp

from .errors import DomainError, ExpressionError
from .parse import FreeNames, expr_to_str, parse_expression, real_symbol


def to_float(value: sp.Expr) -> float:
    """The double nearest to a sympy number (sympy's float() rounds via 15 digits)."""
    return float(sp.N(value, 30))


def inward_float(value: sp.Expr, direction: int) -> float:
    """The double nearest to ``value`` on its ``direction`` side (+1: >= value, -1: <= value).

    Box bounds are stored this way so that the float box of a certificate lies inside the exact
    box the program was built on (pi/3 in a spec must not become a double above pi/3)."""
    f = to_float(value)
    exact = sp.N(value, 50)
    step = math.inf if direction > 0 else -math.inf
    while (sp.Float(f, 50) < exact) if direction > 0 else (sp.Float(f, 50) > exact):
        f = math.nextafter(f, step)
    return f


def _exact(value: Any, name: str) -> sp.Expr:
    """A finite real sympy number from a number, a sympy number or a text like '-pi/3'."""
    try:
        if isinstance(value, bool):
            raise ExpressionError("booleans are not numbers")
        if isinstance(value, numbers.Real) and not isinstance(value, sp.Basic):
            if not math.isfinite(float(value)):
                raise ExpressionError(f"{value!r} is not finite")
            return sp.Integer(int(value)) if isinstance(value, numbers.Integral) \
                else sp.Float(float(value))
        exact = parse_expression(value, {})
    except ExpressionError as exc:
        raise DomainError(f"domain: the bound {value!r} of {name!r} is not a number: {exc}") \
            from None
    if not exact.is_number or exact.is_real is False or not math.isfinite(to_float(exact)):
        raise DomainError(f"domain: the bound {value!r} of {name!r} is not a finite real number")
    return exact


class Domain:
    """Box bounds ``{name: (lo, hi)}`` (lo < hi, finite) and constraints ``g >= 0``."""

    def __init__(self, box: Mapping[str | sp.Symbol, tuple[Any, Any]] | None = None,
                 constraints: Sequence[str | sp.Expr] = ()):
        self.box: dict[str, tuple[float, float]] = {}
        self.box_exact: dict[str, tuple[sp.Expr, sp.Expr]] = {}
        for key, pair in (box or {}).items():
            name = key.name if isinstance(key, sp.Symbol) else key
            try:
                real_symbol(name)
            except ExpressionError as exc:
                raise DomainError(f"domain: box key {key!r}: {exc}") from None
            if name in self.box:
                raise DomainError(f"domain: {name!r} is bounded twice")
            if isinstance(pair, (str, bytes)) or not isinstance(pair, Sequence) or len(pair) != 2:
                raise DomainError(f"domain: the bounds of {name!r} must be a pair (lo, hi), "
                                  f"got {pair!r}")
            lo, hi = (_exact(v, name) for v in pair)
            if not to_float(lo) < to_float(hi):
                raise DomainError(f"domain: {name!r} has lo = {to_float(lo)} >= hi = "
                                  f"{to_float(hi)}; need lo < hi")
            self.box_exact[name] = (lo, hi)
            self.box[name] = (inward_float(lo, 1), inward_float(hi, -1))
        if isinstance(constraints, str):
            raise DomainError("domain: constraints must be a list of expressions")
        self.constraints: tuple[sp.Expr, ...] = ()
        parsed = []
        for i, g in enumerate(constraints):
            try:
                parsed.append(parse_expression(g, FreeNames()))
            except ExpressionError as exc:
                raise DomainError(f"domain: constraints[{i}]: {exc}") from None
        self.constraints = tuple(parsed)

    @property
    def names(self) -> set[str]:
        """Every name the domain mentions (box keys and constraint symbols)."""
        used = set(self.box)
        for g in self.constraints:
            used |= {s.name for s in g.free_symbols}
        return used

    def symbol(self, name: str) -> sp.Symbol:
        """The sympy symbol of a bounded name (the same one System uses)."""
        return real_symbol(name)

    def bounds(self, symbol: str | sp.Symbol) -> tuple[float, float] | None:
        """(lo, hi) of a name, or None when it is not in the box."""
        return self.box.get(symbol.name if isinstance(symbol, sp.Symbol) else symbol)

    def exact_bounds(self, symbol: str | sp.Symbol) -> tuple[sp.Expr, sp.Expr] | None:
        """(lo, hi) as exact sympy numbers, or None."""
        return self.box_exact.get(symbol.name if isinstance(symbol, sp.Symbol) else symbol)

    def check_names(self, known: Sequence[str]) -> None:
        """Raise :class:`DomainError` if the domain mentions a name outside ``known``."""
        extra = sorted(self.names - set(known))
        if extra:
            raise DomainError(f"domain: {extra} are not names of the problem; known names are "
                              f"{sorted(known)}")

    def contains(self, points: Mapping[str, Any], tol: float = 0.0) -> np.ndarray:
        """Boolean array: which points (arrays per name, broadcast together) lie in the domain.

        Box: lo - tol <= v <= hi + tol; constraints: g >= -tol.
        """
        missing = sorted(self.names - set(points))
        if missing:
            raise DomainError(f"domain.contains: no values for {missing}")
        arrays = {k: np.asarray(v, dtype=float) for k, v in points.items()}
        shape = np.broadcast_shapes(*(a.shape for a in arrays.values())) if arrays else ()
        inside = np.ones(shape, dtype=bool)
        for name, (lo, hi) in self.box.items():
            inside &= (arrays[name] >= lo - tol) & (arrays[name] <= hi + tol)
        for g in self.constraints:
            syms = sorted(g.free_symbols, key=lambda s: s.name)
            func = sp.lambdify(syms, g, modules="numpy")
            value = np.asarray(func(*(arrays[s.name] for s in syms)), dtype=float)
            inside &= np.broadcast_to(value >= -tol, shape)
        return inside

    def to_dict(self) -> dict[str, Any]:
        """The certificate-format ``domain`` entry (float bounds, constraint texts)."""
        out: dict[str, Any] = {"box": {k: [lo, hi] for k, (lo, hi) in self.box.items()}}
        if self.constraints:
            out["constraints"] = [expr_to_str(g) for g in self.constraints]
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Domain:
        """Inverse of :meth:`to_dict`; unknown fields are ignored."""
        box = data.get("box") or {}
        if not isinstance(box, Mapping):
            raise DomainError(f"domain: 'box' must be an object name -> [lo, hi], got {box!r}")
        return cls(box, data.get("constraints") or ())

    def __repr__(self) -> str:
        parts = [f"{k} in [{lo:.6g}, {hi:.6g}]" for k, (lo, hi) in self.box.items()]
        parts += [f"{expr_to_str(g)} >= 0" for g in self.constraints]
        return f"Domain({'; '.join(parts)})"
