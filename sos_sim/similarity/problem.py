"""Polynomial data of a similarity program: lift, abstract, and describe the domain as a set.

    sympy matrices (A, B, C, E, f)  --lift_trig-->  polynomial in (x, s, c, w) + (s²+c²=1, arcs)
                                    --abstract--->  polynomial in (x, s, c, w, p) + p in [lo, hi]
    Domain box v in [lo, hi]        ------------->  (hi - v)(v - lo) >= 0   (Putinar inequality)

Every step is sound: the set described contains every point of the domain (constraints that
cannot be written polynomially are dropped, which only enlarges it), so a matrix inequality
proved on the set holds on the domain.  A state that W or Y may depend on is represented by its
*chart*: the state itself, or (sin θ, cos θ) when the dynamics use θ through sin and cos.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..poly import monomials as mono
from ..sos import SemialgebraicSet
from ..systems import Domain, IntervalAbstraction, TrigLift, abstract_nonpolynomial, lift_trig
from ..systems.parse import expr_to_str


@dataclass(frozen=True)
class Chart:
    """How a state appears among the indeterminates: ``(v,)`` or ``(sin_v, cos_v)``."""

    state: sp.Symbol
    symbols: tuple[sp.Symbol, ...]

    @property
    def lifted(self) -> bool:
        return len(self.symbols) == 2


@dataclass(eq=False)
class PolynomialData:
    """Lifted, abstracted matrices and the semialgebraic description of the domain."""

    matrices: dict[str, sp.Matrix]
    f: dict[sp.Symbol, sp.Expr]  # state -> lifted right-hand side (states W depends on)
    charts: dict[sp.Symbol, Chart]
    indeterminates: tuple[sp.Symbol, ...]
    inequalities: list[sp.Expr]
    equalities: list[sp.Expr]
    bounds: dict[sp.Symbol, tuple[float, float]]  # bounded indeterminates (box names, parameters)
    lift: TrigLift
    abstraction: IntervalAbstraction
    notes: list[str] = field(default_factory=list)

    # ------------------------------------------------------------------ charts and bases
    def chart_symbols(self, states: Iterable[sp.Symbol]) -> list[sp.Symbol]:
        out: list[sp.Symbol] = []
        for s in states:
            out.extend(self.charts[s].symbols)
        return out

    def meaning(self, symbol: sp.Symbol) -> str:
        """Certificate text of an indeterminate: ``x``, ``sin(th)``, or the abstracted term."""
        back = self.lift.substitution_back.get(symbol)
        if back is not None:
            return expr_to_str(back)
        sub = self.abstraction.substitution_back.get(symbol)
        if sub is not None:
            return expr_to_str(sub)
        return symbol.name

    def basis(self, states: Sequence[sp.Symbol], degree: int,
              program_variables: Sequence[str]) -> np.ndarray:
        """See :func:`chart_basis`."""
        return chart_basis(self.charts, states, degree, program_variables)

    # ------------------------------------------------------------------ sets
    def constraints_on(self, variables: Iterable[str]) -> tuple[list[sp.Expr], list[sp.Expr]]:
        """Inequalities and equalities whose symbols all lie in ``variables`` (the others are
        dropped, which enlarges the set: sound) and that involve at least one of them."""
        allowed = set(variables)

        def keep(g):
            names = {s.name for s in g.free_symbols}
            return names and names <= allowed

        return ([g for g in self.inequalities if keep(g)],
                [h for h in self.equalities if keep(h)])

    def set_on(self, variables: Iterable[str]) -> SemialgebraicSet | None:
        ineq, eq = self.constraints_on(variables)
        return SemialgebraicSet(inequalities=ineq, equalities=eq) if (ineq or eq) else None

    def describe(self) -> list[str]:
        lines = list(self.lift.describe())
        lines += self.abstraction.describe()
        lines += [f"{expr_to_str(g)} >= 0" for g in self.inequalities]
        lines += [f"{expr_to_str(h)} == 0" for h in self.equalities]
        return lines


def chart_basis(charts: Mapping[sp.Symbol, Chart], states: Sequence[sp.Symbol], degree: int,
                program_variables: Sequence[str]) -> np.ndarray:
    """Exponents (over ``program_variables``) of all monomials of degree <= ``degree`` in the
    charts of ``states``; on a circle chart c² = 1 - s², so powers of c above 1 are left out."""
    symbols = [v for s in states for v in charts[s].symbols]
    names = tuple(v.name for v in symbols)
    exps = mono.monomials_up_to(len(names), int(degree))
    j = 0
    for s in states:
        if charts[s].lifted:
            exps = exps[exps[:, j + 1] <= 1]
        j += len(charts[s].symbols)
    return mono.remap_columns(exps, names, tuple(program_variables))


def _trig_range(func, box: tuple[float, float] | None) -> tuple[float, float]:
    """An interval containing {func(t) : t in box} (sin or cos; outward rounded)."""
    if box is None or box[1] - box[0] >= 2 * math.pi:
        return -1.0, 1.0
    a, b = box
    shift = math.pi / 2 if func is math.sin else 0.0
    ks = range(math.ceil((a - shift) / math.pi), math.floor((b - shift) / math.pi) + 1)
    values = [func(a), func(b)] + [func(shift + k * math.pi) for k in ks]
    lo = max(-1.0, math.nextafter(min(values), -math.inf) - 1e-15)
    hi = min(1.0, math.nextafter(max(values), math.inf) + 1e-15)
    return lo, hi


def _is_polynomial(expr: sp.Expr) -> bool:
    syms = sorted(expr.free_symbols, key=lambda s: s.name)
    return bool(expr.is_polynomial(*syms)) if syms else expr.is_number


def _single_variable_bound(g: sp.Expr):
    """(symbol, 'lo'|'hi', value) when g >= 0 is a bound a*v + b >= 0 on one symbol."""
    syms = g.free_symbols
    if len(syms) != 1:
        return None
    (v,) = syms
    poly = sp.Poly(g, v)
    if poly.degree() != 1:
        return None
    a, b = poly.all_coeffs()
    if a.is_positive:
        return v, "lo", -b / a
    if a.is_negative:
        return v, "hi", -b / a
    return None


def pair_bounds(inequalities: Sequence[sp.Expr]) -> list[sp.Expr]:
    """Replace each pair v - lo >= 0, hi - v >= 0 by (hi - v)(v - lo) >= 0 (one multiplier)."""
    found: dict[sp.Symbol, dict[str, tuple[int, sp.Expr]]] = {}
    for i, g in enumerate(inequalities):
        hit = _single_variable_bound(g)
        if hit is not None:
            v, side, value = hit
            found.setdefault(v, {}).setdefault(side, (i, value))
    merged, used = [], set()
    for v, sides in found.items():
        if "lo" in sides and "hi" in sides:
            (i, lo), (j, hi) = sides["lo"], sides["hi"]
            used |= {i, j}
            merged.append((min(i, j), (hi - v) * (v - lo)))
    out = [(i, g) for i, g in enumerate(inequalities) if i not in used] + merged
    return [g for _, g in sorted(out, key=lambda t: t[0])]


def polynomial_data(matrices: Mapping[str, sp.Matrix], f: sp.Matrix, states: Sequence[sp.Symbol],
                    metric_states: Sequence[sp.Symbol], chart_states: Sequence[sp.Symbol],
                    domain: Domain, order: Sequence[sp.Symbol] = (),
                    user_bounds: Mapping | None = None) -> PolynomialData:
    """Lift sin/cos, abstract what is still not polynomial, and describe the domain.

    ``f`` is the state vector field (ud eliminated); only the entries of ``metric_states`` are
    kept (Ẇ needs them).  ``chart_states`` are the states W or Y may depend on.  ``order`` fixes
    the order of the indeterminates (states first, then inputs and disturbances).
    """
    notes: list[str] = []
    keys = list(matrices)
    shapes = [matrices[k].shape for k in keys]
    flat = [e for k in keys for e in matrices[k]]
    index = {s: i for i, s in enumerate(states)}
    f_states = [s for s in states if s in set(metric_states)]
    f_list = [f[index[s]] for s in f_states]
    constraints = list(domain.constraints)
    everything = flat + f_list + constraints
    avoid = {s.name for e in everything if isinstance(e, sp.Basic) for s in e.free_symbols}
    avoid |= {s.name for s in list(states) + list(order)}
    lift = lift_trig(everything, domain, avoid=avoid)
    lifted = list(lift.exprs)
    n_flat, n_f = len(flat), len(f_list)
    mats_l, f_l, cons_l = lifted[:n_flat], lifted[n_flat:n_flat + n_f], lifted[n_flat + n_f:]
    kept_constraints = []
    for g0, g in zip(constraints, cons_l):
        if _is_polynomial(g):
            kept_constraints.append(sp.expand(g))
        else:
            notes.append(f"domain constraint {expr_to_str(g0)} >= 0 is not polynomial after "
                         "lifting; it was dropped (the set proved on is larger: sound)")
    syms = set().union(*(e.free_symbols for e in mats_l + f_l)) if mats_l + f_l else set()
    avoid |= {s.name for s in syms} | {s.name for pair in lift.new_symbols.values() for s in pair}
    abstraction = abstract_nonpolynomial(mats_l + f_l, syms, domain, user_bounds=user_bounds,
                                         avoid=avoid)
    out = list(abstraction.exprs)
    mats_a, f_a = out[:n_flat], out[n_flat:]
    final = {}
    pos = 0
    for k, (r, c) in zip(keys, shapes):
        final[k] = sp.Matrix(r, c, [sp.expand(e) for e in mats_a[pos:pos + r * c]])
        pos += r * c
    f_final = {s: sp.expand(e) for s, e in zip(f_states, f_a)}

    charts = {}
    for s in chart_states:
        charts[s] = Chart(s, lift.new_symbols[s]) if s in lift.new_symbols else Chart(s, (s,))
    used = set().union(*(e.free_symbols for m in final.values() for e in m)) if final else set()
    used |= set().union(*(e.free_symbols for e in f_final.values())) if f_final else set()
    used |= {v for ch in charts.values() for v in ch.symbols}
    ordered: list[sp.Symbol] = []
    for s in list(states) + [o for o in order if o not in index]:
        candidates = list(lift.new_symbols.get(s, ())) + [s]
        ordered += [v for v in candidates if v in used and v not in ordered]
    params = [p for p, _, _ in abstraction.parameters]
    ordered += [p for p in params if p in used and p not in ordered]
    ordered += sorted((v for v in used if v not in ordered), key=lambda v: v.name)
    names = {v.name for v in ordered}

    ineqs: list[sp.Expr] = []
    eqs: list[sp.Expr] = []
    bounds: dict[sp.Symbol, tuple[float, float]] = {}
    projected: set[str] = set()
    for theta, (s, c) in lift.new_symbols.items():
        if s.name in names and c.name in names:
            eqs.append(s**2 + c**2 - 1)
        elif s.name in names or c.name in names:
            # only one of the pair is used: its exact range over the arc (the projection of
            # the circle and arc constraints onto that variable) is an interval
            v, func = (s, math.sin) if s.name in names else (c, math.cos)
            lo, hi = _trig_range(func, domain.bounds(theta))
            ineqs.append(sp.expand((sp.Float(hi) - v) * (v - sp.Float(lo))))
            bounds[v] = (lo, hi)
            projected.add(v.name)
    arc = [g for g in lift.inequalities
           if {v.name for v in g.free_symbols} <= names - projected]
    ineqs += pair_bounds(arc)
    for v in ordered:
        exact = domain.exact_bounds(v)
        if exact is not None:
            lo, hi = exact
            ineqs.append(sp.expand((hi - v) * (v - lo)))
            bounds[v] = domain.bounds(v)
    for p, _, (lo, hi) in abstraction.parameters:
        if p.name in names:
            ineqs.append(sp.expand((sp.Float(hi) - p) * (p - sp.Float(lo))))
            bounds[p] = (lo, hi)
    for g in kept_constraints:
        if {v.name for v in g.free_symbols} <= names:
            ineqs.append(g)
        elif g.free_symbols & set(ordered):
            notes.append(f"domain constraint {expr_to_str(g)} >= 0 mentions names the program "
                         "does not use; it was dropped (sound, possibly conservative)")
    return PolynomialData(final, f_final, charts, tuple(ordered), ineqs, eqs, bounds, lift,
                          abstraction, notes)
