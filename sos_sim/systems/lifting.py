"""Exact polynomial lift of sin/cos: sin θ -> s, cos θ -> c with s² + c² = 1.

For θ in [a, b] with b - a < 2π the arc is cut out exactly by the chord (half-plane)

    cos((a+b)/2) c + sin((a+b)/2) s - cos((b-a)/2) >= 0

and for b - a <= π the box of (s, c) over the arc is added as well (hi - s >= 0, s - lo >= 0,
...), omitting the bounds ±1 that the circle already implies.  Sums and integer multiples
(sin(2θ), cos(θ + φ)) are expanded first; what cannot be lifted stays and is reported.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import sympy as sp

from .domain import Domain, to_float
from .parse import expr_to_str

_TRIG = (sp.sin, sp.cos)


@dataclass(frozen=True, eq=False)
class TrigLift:
    """Result of :func:`lift_trig`; constraints are ``h == 0`` and ``g >= 0``."""

    exprs: Any
    new_symbols: dict[sp.Symbol, tuple[sp.Symbol, sp.Symbol]]
    equalities: list[sp.Expr]
    inequalities: list[sp.Expr]
    theta_still_present: tuple[sp.Symbol, ...]
    substitution_back: dict[sp.Symbol, sp.Expr]
    unlifted: tuple[sp.Expr, ...]

    @property
    def certificate_names(self) -> dict[sp.Symbol, str]:
        """New symbol -> its certificate variable text, e.g. ``sin_th -> 'sin(th)'``."""
        return {k: expr_to_str(v) for k, v in self.substitution_back.items()}

    def apply(self, expr: sp.Expr) -> sp.Expr:
        """Lift another expression with the same symbols (e.g. a metric written in θ)."""
        table = {}
        for theta, (s, c) in self.new_symbols.items():
            table[sp.sin(theta)], table[sp.cos(theta)] = s, c
        return _expand(_as_expr(expr)).xreplace(table)

    def describe(self) -> list[str]:
        """Human-readable lines: what was lifted, the constraints, what remains."""
        lines = []
        for theta, (s, c) in self.new_symbols.items():
            lines.append(f"{s} = sin({theta}), {c} = cos({theta})")
        lines += [f"  {expr_to_str(h)} == 0" for h in self.equalities]
        lines += [f"  {expr_to_str(g)} >= 0" for g in self.inequalities]
        if self.theta_still_present:
            lines.append("still present polynomially: "
                         + ", ".join(str(t) for t in self.theta_still_present))
        if self.unlifted:
            lines.append("not lifted: " + ", ".join(expr_to_str(e) for e in self.unlifted))
        return lines


def _expand(expr: sp.Expr) -> sp.Expr:
    """Expand sin/cos of sums and integer multiples into sin/cos of single symbols."""
    return expr.replace(lambda a: isinstance(a, _TRIG) and not a.args[0].is_Symbol,
                        sp.expand_trig)


def _number(value: sp.Expr) -> sp.Expr:
    """Exact when sympy evaluates it (1/2, sqrt(3)/2), else a 30-digit Float."""
    return value.evalf(30) if value.has(sp.sin, sp.cos) else value


def _as_expr(value: Any) -> sp.Expr:
    if isinstance(value, sp.Expr):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return sp.Integer(value) if isinstance(value, int) else sp.Float(value)
    raise TypeError(f"expected a sympy expression, got {type(value).__name__} {value!r}; "
                    "parse text with parse_expression first")


def _fresh(base: str, taken: set[str]) -> str:
    name, k = base, 1
    while name in taken:
        name, k = f"{base}_{k}", k + 1
    taken.add(name)
    return name


def _range(func: type, a: sp.Expr, b: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """Exact (min, max) of sin or cos on [a, b]: end points and interior critical points."""
    shift = sp.pi / 2 if func is sp.sin else sp.S.Zero
    lo_k = math.ceil((to_float(a) - to_float(shift)) / math.pi)
    hi_k = math.floor((to_float(b) - to_float(shift)) / math.pi)
    points = [a, b] + [shift + k * sp.pi for k in range(lo_k, hi_k + 1)]
    values = [_number(func(t)) for t in points]
    return min(values, key=to_float), max(values, key=to_float)


def _arc_constraints(s: sp.Symbol, c: sp.Symbol, a: sp.Expr, b: sp.Expr) -> list[sp.Expr]:
    if to_float(b - a) >= 2 * math.pi:
        return []
    mid, half = (a + b) / 2, (b - a) / 2
    out = [_number(sp.cos(mid)) * c + _number(sp.sin(mid)) * s - _number(sp.cos(half))]
    if to_float(b - a) <= math.pi:
        for sym, func in ((s, sp.sin), (c, sp.cos)):
            lo, hi = _range(func, a, b)
            if to_float(hi) < 1:
                out.append(hi - sym)
            if to_float(lo) > -1:
                out.append(sym - lo)
    return out


def lift_trig(exprs: sp.Matrix | Sequence[sp.Expr], domain: Domain,
              avoid: Iterable[str] = ()) -> TrigLift:
    """Replace sin θ, cos θ of every symbol θ by fresh symbols ``sin_θ``, ``cos_θ``.

    ``exprs`` is a sympy Matrix or a list (the result has the same kind).  Names in
    ``avoid``, the expressions and the domain are not reused for the new symbols.
    """
    is_matrix = isinstance(exprs, sp.MatrixBase)
    entries = [_expand(_as_expr(e)) for e in (list(exprs) if is_matrix else exprs)]
    taken = set(avoid) | domain.names
    for e in entries:
        taken |= {s.name for s in e.free_symbols}
    thetas = sorted({a.args[0] for e in entries for a in e.atoms(*_TRIG) if a.args[0].is_Symbol},
                    key=lambda t: t.name)
    new_symbols, table, back = {}, {}, {}
    equalities: list[sp.Expr] = []
    inequalities: list[sp.Expr] = []
    for theta in thetas:
        s = sp.Symbol(_fresh(f"sin_{theta.name}", taken), real=True)
        c = sp.Symbol(_fresh(f"cos_{theta.name}", taken), real=True)
        new_symbols[theta] = (s, c)
        table[sp.sin(theta)], table[sp.cos(theta)] = s, c
        back[s], back[c] = sp.sin(theta), sp.cos(theta)
        equalities.append(s**2 + c**2 - 1)
        bounds = domain.exact_bounds(theta)
        if bounds is not None:
            for g in _arc_constraints(s, c, *bounds):
                if g not in inequalities:
                    inequalities.append(g)
    lifted = [e.xreplace(table) for e in entries]
    present = tuple(t for t in thetas if any(t in e.free_symbols for e in lifted))
    unlifted = sorted({a for e in lifted for a in e.atoms(sp.sin, sp.cos, sp.tan)
                       if a.free_symbols}, key=sp.default_sort_key)
    out = sp.Matrix(exprs.rows, exprs.cols, lifted) if is_matrix else lifted
    return TrigLift(out, new_symbols, equalities, inequalities, present, back, tuple(unlifted))
