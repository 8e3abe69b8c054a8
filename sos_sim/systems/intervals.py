"""Sound interval abstraction of non-polynomial terms (|x|, sign(x) x², tanh x, exp x, ...).

Each non-polynomial sub-expression e(x) is replaced by a fresh parameter p with an interval
[lo, hi] ⊇ {e(x) : x in the domain box}, computed by outward-rounded interval arithmetic
(mpmath.iv).  A matrix inequality that holds for every p in [lo, hi] then holds for the true
value.  In a product, polynomial factors sharing no symbol with the non-polynomial ones stay
outside the parameter (y·tanh(x) -> y·p), numeric coefficients too (-2|x| -> -2·p).

Before abstraction, sympy's derivatives of sign/Abs are cleaned: h·DiracDelta(a) with
h = a·g, g locally bounded, is zero as a distribution and removed; any other DiracDelta is an
error.  sign(a)·a^k is rewritten |a|·a^(k-1) (exact, and tighter in interval arithmetic).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import mpmath
import sympy as sp
from mpmath import iv

from .domain import Domain
from .errors import ENCLOSURE_NEEDS_BOUND, AbstractionError, ExpressionError
from .parse import FreeNames, expr_to_str, parse_expression, real_symbol

_BOUNDED = (sp.sign, sp.Abs, sp.tanh, sp.sin, sp.cos, sp.exp)


@dataclass(frozen=True, eq=False)
class IntervalAbstraction:
    """Result of :func:`abstract_nonpolynomial`.

    ``parameters``: (symbol, original sub-expression, (lo, hi) used); ``enclosures``: the
    computed (lo, hi) per symbol (user bounds, when given, contain it).
    """

    exprs: Any
    parameters: list[tuple[sp.Symbol, sp.Expr, tuple[float, float]]]
    enclosures: dict[sp.Symbol, tuple[float, float]]

    @property
    def bounds(self) -> dict[sp.Symbol, tuple[float, float]]:
        """Parameter symbol -> (lo, hi) used."""
        return {p: b for p, _, b in self.parameters}

    @property
    def substitution_back(self) -> dict[sp.Symbol, sp.Expr]:
        """Parameter symbol -> the sub-expression it stands for."""
        return {p: e for p, e, _ in self.parameters}

    def describe(self) -> list[str]:
        """One line per parameter: name, what it abstracts, its interval."""
        lines = []
        for p, e, (lo, hi) in self.parameters:
            clo, chi = self.enclosures[p]
            extra = "" if (lo, hi) == (clo, chi) else f" (computed [{clo:.12g}, {chi:.12g}])"
            lines.append(f"{p} = {expr_to_str(e)} in [{lo:.12g}, {hi:.12g}]{extra}")
        return lines


# --- cleaning -------------------------------------------------------------------------------
def _locally_bounded(g: sp.Expr, variables: set[sp.Symbol]) -> bool:
    for node in sp.preorder_traversal(g):
        if isinstance(node, sp.Pow) and not (node.exp.is_Integer and node.exp >= 0) \
                and node.base.free_symbols & variables:
            return False
        if isinstance(node, sp.Function) and not isinstance(node, _BOUNDED):
            return False
    return True


def drop_dirac(expr: sp.Expr) -> sp.Expr:
    """Remove the terms h·DiracDelta(a) that vanish (h = a·g, g bounded); refuse the rest."""
    if not expr.has(sp.DiracDelta):
        return expr
    coeffs: dict[sp.Expr, sp.Expr] = {}
    rest = []
    for term in sp.Add.make_args(sp.expand_mul(expr)):
        if not term.has(sp.DiracDelta):
            rest.append(term)
            continue
        deltas = [f for f in sp.Mul.make_args(term) if isinstance(f, sp.DiracDelta)]
        if len(deltas) != 1 or len(deltas[0].args) != 1 or (term / deltas[0]).has(sp.DiracDelta):
            raise AbstractionError(f"the term {term} has a DiracDelta that is not a simple factor")
        coeffs[deltas[0]] = coeffs.get(deltas[0], sp.S.Zero) + term / deltas[0]
    for delta, h in coeffs.items():
        arg = delta.args[0]
        g = sp.cancel(h / arg)
        if g.has(sp.DiracDelta) or sp.denom(g).free_symbols & arg.free_symbols \
                or not _locally_bounded(g, arg.free_symbols):
            factor = "" if h == 1 else expr_to_str(h) + "*"
            where = expr_to_str(arg)
            raise AbstractionError(
                f"{factor}DiracDelta({where}) does not vanish: the expression is not "
                f"differentiable where {where} = 0 (a derivative of sign or abs that is not "
                "multiplied by a vanishing factor)")
    return sp.Add(*rest)


def _sign_mul(node: sp.Mul) -> sp.Expr:
    factors = list(node.args)
    for i, f in enumerate(factors):
        if not isinstance(f, sp.sign):
            continue
        a = f.args[0]
        for j, h in enumerate(factors):
            base, k = (h.base, h.exp) if isinstance(h, sp.Pow) else (h, sp.S.One)
            if j != i and base == a and k.is_Integer and k >= 1:
                factors[i], factors[j] = sp.Abs(a), a ** (k - 1)
                return sp.Mul(*factors)
    return node


def sign_to_abs(expr: sp.Expr) -> sp.Expr:
    """Rewrite sign(a)·a^k as |a|·a^(k-1) everywhere (exact for real a)."""
    return expr.replace(lambda n: n.is_Mul and n.has(sp.sign), _sign_mul)


# --- interval arithmetic -----------------------------------------------------------------
def _iv_number(value: sp.Expr) -> Any:
    if value.is_Integer:
        return iv.mpf(int(value))
    if value.is_Rational:
        return iv.mpf(int(value.p)) / iv.mpf(int(value.q))
    if isinstance(value, sp.Float):
        sign, man, exp, _ = value._mpf_
        if not man:
            return iv.mpf(0)
        return (-1) ** sign * iv.mpf(int(man)) * iv.mpf(2) ** int(exp)
    if value is sp.pi:
        return iv.pi
    if value is sp.E:
        return iv.e
    return None


def _fmt(x: Any) -> str:
    return f"[{mpmath.nstr(mpmath.mpf(x.a), 10)}, {mpmath.nstr(mpmath.mpf(x.b), 10)}]"


def _sign(x: Any) -> Any:
    a, b = mpmath.mpf(x.a), mpmath.mpf(x.b)
    return iv.mpf([int(mpmath.sign(a)), int(mpmath.sign(b))])


def _tanh(x: Any) -> Any:
    return 1 - 2 / (iv.exp(2 * x) + 1)


def _positive_part(x: Any, what: str, expr: sp.Expr, strict: bool) -> None:
    if x.a < 0 or (strict and x.a <= 0):
        raise AbstractionError(f"{what} of an argument in {_fmt(x)} in {expr_to_str(expr)}: "
                               "the argument must be " + ("positive" if strict else ">= 0"))


def enclose(expr: sp.Expr, domain: Domain) -> Any:
    """An mpmath interval containing every value of ``expr`` over the domain box."""
    number = _iv_number(expr) if expr.is_number else None
    if number is not None:
        return number
    if expr.is_Symbol:
        bounds = domain.exact_bounds(expr)
        if bounds is None:
            raise AbstractionError(ENCLOSURE_NEEDS_BOUND.format(expr=expr, symbol=expr.name))
        lo, hi = (enclose(v, domain) for v in bounds)
        return iv.mpf([lo.a, hi.b])
    args = [enclose(a, domain) for a in expr.args] if not expr.is_Pow else None
    if expr.is_Add or expr.is_Mul:
        out = args[0]
        for a in args[1:]:
            out = out + a if expr.is_Add else out * a
        return out
    if expr.is_Pow:
        return _power(expr, domain)
    funcs = {sp.Abs: abs, sp.sign: _sign, sp.tanh: _tanh, sp.exp: iv.exp,
             sp.sin: iv.sin, sp.cos: iv.cos, sp.tan: iv.tan}
    for kind, func in funcs.items():
        if isinstance(expr, kind):
            return func(args[0])
    if isinstance(expr, sp.log):
        _positive_part(args[0], "log", expr, strict=True)
        return iv.log(args[0])
    raise AbstractionError(f"no interval rule for {type(expr).__name__} in {expr_to_str(expr)}")


def _power(expr: sp.Pow, domain: Domain) -> Any:
    base, k = enclose(expr.base, domain), expr.exp
    if k.is_Integer and (k >= 0 or not (base.a <= 0 <= base.b)):
        return base ** int(k)
    if k.is_Integer:
        raise AbstractionError(f"{expr_to_str(expr)}: the base ranges over {_fmt(base)}, "
                               "which contains 0; the enclosure is unbounded")
    if not k.is_Rational:
        raise AbstractionError(f"{expr_to_str(expr)}: only rational constant exponents")
    _positive_part(base, "a fractional power", expr, strict=k < 0)
    if k == sp.Rational(1, 2):
        return iv.sqrt(base)
    r = _iv_number(k)
    if base.a > 0:
        return iv.exp(r * iv.log(base))
    return iv.mpf([0, mpmath.mpf(iv.exp(r * iv.log(iv.mpf(base.b))).b)])


def _floats(x: Any, expr: sp.Expr) -> tuple[float, float]:
    """Outward-rounded float end points of an mpmath interval."""
    a, b = mpmath.mpf(x.a), mpmath.mpf(x.b)
    if not (mpmath.isfinite(a) and mpmath.isfinite(b)):
        raise AbstractionError(f"the enclosure of {expr_to_str(expr)} is unbounded "
                               f"([{a}, {b}]); tighten the domain box")
    lo, hi = float(a), float(b)
    lo = math.nextafter(lo, -math.inf) if mpmath.mpf(lo) > a else lo
    hi = math.nextafter(hi, math.inf) if mpmath.mpf(hi) < b else hi
    return lo, hi


# --- abstraction -----------------------------------------------------------------------------
class _Abstractor:
    def __init__(self, poly: set[sp.Symbol], domain: Domain, taken: set[str]):
        self.poly, self.domain, self.taken = poly, domain, taken
        self.params: dict[sp.Expr, sp.Symbol] = {}
        self.enclosures: dict[sp.Symbol, tuple[float, float]] = {}

    def is_poly(self, e: sp.Expr) -> bool:
        if e.is_number:
            return True
        if e.is_Symbol:
            return e in self.poly
        if e.is_Add or e.is_Mul:
            return all(self.is_poly(a) for a in e.args)
        if e.is_Pow:
            return e.exp.is_Integer and e.exp >= 0 and self.is_poly(e.base)
        return False

    def walk(self, e: sp.Expr) -> sp.Expr:
        if self.is_poly(e):
            return e
        if e.is_Add:
            return sp.Add(*(self.walk(a) for a in e.args))
        if e.is_Mul:
            inside = [not self.is_poly(f) for f in e.args]
            changed = True
            while changed:
                dep = set().union(*(f.free_symbols for f, i in zip(e.args, inside) if i))
                new = [i or bool(f.free_symbols & dep) for f, i in zip(e.args, inside)]
                changed, inside = new != inside, new
            keep = sp.Mul(*(f for f, i in zip(e.args, inside) if not i))
            return keep * self.param(sp.Mul(*(f for f, i in zip(e.args, inside) if i)))
        return self.param(e)

    def param(self, e: sp.Expr) -> sp.Symbol:
        if e not in self.params:
            k = len(self.params)
            while f"p{k}" in self.taken:
                k += 1
            missing = sorted(s.name for s in e.free_symbols if self.domain.bounds(s) is None)
            if missing:
                raise AbstractionError(ENCLOSURE_NEEDS_BOUND.format(
                    expr=expr_to_str(e), symbol=missing[0]))
            sym = real_symbol(f"p{k}")
            self.taken.add(sym.name)
            self.enclosures[sym] = _floats(enclose(e, self.domain), e)
            self.params[e] = sym
        return self.params[e]


def _clean(e: sp.Expr) -> sp.Expr:
    return sign_to_abs(drop_dirac(e))


def abstract_nonpolynomial(exprs: sp.Matrix | Sequence[sp.Expr],
                           polynomial_symbols: Iterable[sp.Symbol | str], domain: Domain,
                           user_bounds: Mapping[str | sp.Expr, tuple[float, float]] | None = None,
                           avoid: Iterable[str] = ()) -> IntervalAbstraction:
    """Replace each non-polynomial sub-expression by a parameter ``p0, p1, ...`` with a sound
    interval over the domain box.  ``user_bounds`` (keyed by the sub-expression, text or
    sympy) widen an interval; they must contain the computed enclosure."""
    is_matrix = isinstance(exprs, sp.MatrixBase)
    entries = [_clean(e) for e in (list(exprs) if is_matrix else exprs)]
    poly = {real_symbol(s) if isinstance(s, str) else s for s in polynomial_symbols}
    taken = set(avoid) | domain.names | {s.name for s in poly}
    for e in entries:
        taken |= {s.name for s in e.free_symbols}
    work = _Abstractor(poly, domain, taken)
    lifted = [work.walk(e) for e in entries]
    used = dict(work.enclosures)
    for key, pair in (user_bounds or {}).items():
        try:
            target = _clean(parse_expression(key, FreeNames()))
        except ExpressionError as exc:
            raise AbstractionError(f"user bound key {key!r}: {exc}") from None
        if target not in work.params:
            known = [expr_to_str(e) for e in work.params]
            raise AbstractionError(f"user bound for {key!r} matches no abstracted "
                                   f"sub-expression; they are {known}")
        sym = work.params[target]
        lo, hi = (float(v) for v in pair)
        clo, chi = work.enclosures[sym]
        if not (lo <= clo and chi <= hi):
            raise AbstractionError(f"user bound [{lo}, {hi}] for {key!r} does not contain the "
                                   f"computed enclosure [{clo!r}, {chi!r}]")
        used[sym] = (lo, hi)
    params = [(sym, e, used[sym]) for e, sym in work.params.items()]
    out = sp.Matrix(exprs.rows, exprs.cols, lifted) if is_matrix else lifted
    return IntervalAbstraction(out, params, dict(work.enclosures))
