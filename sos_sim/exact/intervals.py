"""Outward-rounded interval enclosures of certificate expressions, for the exact checker.

The exact checker must prove statements about expressions of the certificate grammar over a
box -- "cos(th) >= 0.49999999999999983 for th in [-a, a]", "this constraint is non-negative on
the domain", "this Jacobian entry lies in [lo, hi]" -- where sampling only suggests them.
:func:`enclose` returns an interval [lo, hi] with exact rational endpoints that contains the
value of the expression at EVERY point of the box, so such a statement is proved when the
interval satisfies it.

    enclose(node, box, *, pieces=1, max_cells=4096) -> (lo, hi)     Fractions
    lower_bound(node, box, **kw) -> Fraction      is_nonnegative(node, box, **kw) -> bool
    contains(outer, inner) -> bool                fraction_of(mpf) -> Fraction

The arithmetic is :mod:`mpmath`'s interval arithmetic (``iv``, directed rounding) at
``WORKING_PREC`` bits in a private context, so other users of ``mpmath.iv`` are unaffected and
the precision never changes under a caller.  Floats and Fractions enter exactly (or rounded
outward when a Fraction is not a short binary number).  The elementary functions do not rely
on mpmath's interval versions: the monotone pieces and the extrema of sin/cos (and the poles
of tan) are located from enclosures of x/pi, the function is evaluated only at the endpoints,
and each such value is widened by a relative 2**-120 to cover mpmath's last-bit error.

Where the expression is undefined or unbounded somewhere in the box as far as the intervals
can tell (log/sqrt of a possibly negative argument, division by an interval holding 0, a
pole of tan, a fractional power of a possibly negative base) :class:`IntervalError` is raised
rather than an answer given: the checker then fails for a stated reason.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from fractions import Fraction
from numbers import Rational

import mpmath
from mpmath import libmp

from ..certificate.errors import short
from ..certificate.nodes import (Add, Call, Div, Mul, Neg, Node, Num, Pow, Sub, Var, children,
                                 free_names, to_text)

__all__ = ["WORKING_PREC", "MAX_EXP_ARGUMENT", "IntervalError", "enclose", "lower_bound",
           "is_nonnegative", "contains", "fraction_of"]

WORKING_PREC = 128
# exp of a larger argument has a binary exponent too long to be worth computing: no real
# certificate needs it, and a hostile exp(exp(exp(x))) must not exhaust memory.
MAX_EXP_ARGUMENT = 65536
# Point values of tanh beyond this argument are replaced by the value here (tanh is monotone).
_TANH_CLAMP = 64

_IV = type(mpmath.iv)()  # a private interval context: its precision belongs to this module
_IV.prec = WORKING_PREC
_ONE = _IV.mpf(1)
_ZERO = _IV.mpf(0)
_MINUS_ONE_TO_ONE = _IV.mpf((-1, 1))
_EPS = _IV.mpf(2) ** -120
_SLACK = _IV.mpf(((_ONE - _EPS).a, (_ONE + _EPS).b))  # [1 - 2**-120, 1 + 2**-120], exact


class IntervalError(ValueError):
    """An enclosure cannot be formed: bad box, unbounded name, or an undefined operation."""


# --- exact conversions --------------------------------------------------------------------
def fraction_of(value: object) -> Fraction:
    """The exact rational value of an mpf (or of a one-point interval, float, int, Fraction).

    Raises :class:`IntervalError` for infinities, nan and intervals of positive width.
    """
    if isinstance(value, Fraction):
        return value
    if isinstance(value, (int, float, Rational)) and not isinstance(value, bool):
        try:
            return Fraction(value)
        except (ValueError, OverflowError):
            raise IntervalError(f"the number {value!r} is not finite") from None
    if hasattr(value, "_mpf_"):
        raw = value._mpf_
    elif hasattr(value, "_mpi_"):
        a, b = value._mpi_
        if a != b:
            raise IntervalError(f"{short(value)} is an interval, not a single number; "
                                "take its endpoint .a or .b first")
        raw = a
    else:
        raise IntervalError(f"cannot read {short(value)} as an exact number")
    return _raw_fraction(raw)


def _raw_fraction(raw: tuple) -> Fraction:
    sign, man, exp, _ = raw
    if not man:
        if raw == libmp.fzero:
            return Fraction(0)
        raise IntervalError(f"the value {libmp.to_str(raw, 10)} is not finite")
    man = int(man)
    value = Fraction(man << exp) if exp >= 0 else Fraction(man, 1 << -exp)
    return -value if sign else value


def _exact(value: object, what: str) -> Fraction:
    try:
        return fraction_of(value)
    except IntervalError as exc:
        raise IntervalError(f"{what}: {exc}") from None


def _enclose_number(value: Fraction):
    """The tightest working-precision interval holding the rational ``value``."""
    return _IV.mpf(value.numerator) / _IV.mpf(value.denominator)


def contains(outer: Sequence, inner: Sequence) -> bool:
    """Whether the interval ``inner`` = (lo, hi) lies inside ``outer``, compared exactly.

    Endpoints may be Fractions, floats, ints or mpf values; floats are taken at their exact
    binary value, so no rounding can make a false claim true.
    """
    o_lo, o_hi = (_exact(v, "contains: outer endpoint") for v in _pair(outer, "outer"))
    i_lo, i_hi = (_exact(v, "contains: inner endpoint") for v in _pair(inner, "inner"))
    return o_lo <= i_lo and i_hi <= o_hi


def _pair(value: object, what: str) -> tuple:
    try:
        lo, hi = value  # type: ignore[misc]
    except (TypeError, ValueError):
        raise IntervalError(f"{what} must be a pair (lo, hi), found {short(value)}") from None
    return lo, hi


# --- interval helpers on mpmath's ivmpf values ----------------------------------------------
def _lo(x) -> tuple:
    return x._mpi_[0]


def _hi(x) -> tuple:
    return x._mpi_[1]


def _point(raw: tuple):
    return _IV.make_mpf((raw, raw))


def _hull(lower, upper):
    """[lower.a, upper.b] (both arguments are enclosures of the two end values)."""
    return _IV.make_mpf((_lo(lower), _hi(upper)))


def _sgn(raw: tuple) -> int:
    return libmp.mpf_sign(raw)


def _min(a: tuple, b: tuple) -> tuple:
    return a if libmp.mpf_le(a, b) else b


def _max(a: tuple, b: tuple) -> tuple:
    return b if libmp.mpf_le(a, b) else a


def _clamp_unit(x):
    lo = _max(_lo(x), libmp.fnone)
    hi = _min(_hi(x), libmp.fone)
    return _IV.make_mpf((lo, hi))


def _widen(x):
    """Relative outward widening by 2**-120: covers the last-bit error of mpmath's functions."""
    return x * _SLACK


def _show(x) -> str:
    return f"[{libmp.to_str(_lo(x), 17)}, {libmp.to_str(_hi(x), 17)}]"


def _range_of_multiples(x, shift: Fraction) -> tuple[int, int]:
    """Integers k that may satisfy k = t - shift for some t in x/pi, as a range (first, last).

    A superset: the enclosure of x/pi is outward rounded, so a k returned might just miss.
    """
    t_lo = _raw_fraction(_lo(_point(_lo(x)) / _IV.pi)) - shift
    t_hi = _raw_fraction(_hi(_point(_hi(x)) / _IV.pi)) - shift
    return math.ceil(t_lo), math.floor(t_hi)


# --- the elementary functions ---------------------------------------------------------------
def _cos_like(x, func, shift: Fraction):
    """cos (shift 0) or sin (shift 1/2): extrema at x = (k + shift)*pi, max for even k."""
    first, last = _range_of_multiples(x, shift)
    if last - first >= 1:  # both an even and an odd k: the full range
        return _MINUS_ONE_TO_ONE
    fa = _widen(func(_point(_lo(x))))
    fb = _widen(func(_point(_hi(x))))
    lo, hi = _min(_lo(fa), _lo(fb)), _max(_hi(fa), _hi(fb))
    if first == last:
        if first % 2 == 0:
            hi = libmp.fone
        else:
            lo = libmp.fnone
    return _clamp_unit(_IV.make_mpf((lo, hi)))


def _tan(x, node: Node):
    first, last = _range_of_multiples(x, Fraction(1, 2))
    if first <= last:
        raise IntervalError(
            f"{_text(node)}: the argument's enclosure {_show(x)} may contain a pole of tan "
            f"(an odd multiple of pi/2); shrink the domain or split it finer (pieces=...)")
    ta = _widen(_IV.tan(_point(_lo(x))))
    tb = _widen(_IV.tan(_point(_hi(x))))
    out = _hull(ta, tb)
    if not _finite(out):
        raise IntervalError(f"{_text(node)}: tan is unbounded next to {_show(x)}, "
                            "which is too close to a pole; shrink the domain")
    return out


def _exp(x, node: Node):
    if libmp.mpf_gt(_hi(x), libmp.from_int(MAX_EXP_ARGUMENT)):
        raise IntervalError(
            f"{_text(node)}: the argument's enclosure {_show(x)} exceeds {MAX_EXP_ARGUMENT}, "
            "beyond the range the exact checker handles; shrink the domain or rescale")
    return _widen(_IV.exp(x))


def _tanh_at(raw: tuple):
    """An enclosure of tanh at the exact point ``raw`` (|raw| <= _TANH_CLAMP)."""
    if _sgn(raw) < 0:
        return -_tanh_at(libmp.mpf_neg(raw))
    e = _widen(_IV.exp(2 * _point(raw)))
    return _ONE - 2 / (e + 1)


def _tanh(x):
    a, b = _lo(x), _hi(x)
    clamp = libmp.from_int(_TANH_CLAMP)
    # tanh is increasing: a lower bound at min(a, C) is one at a, an upper at max(b, -C) at b
    lo = libmp.fnone if libmp.mpf_lt(a, libmp.mpf_neg(clamp)) else _lo(_tanh_at(_min(a, clamp)))
    hi = libmp.fone if libmp.mpf_gt(b, clamp) else _hi(_tanh_at(_max(b, libmp.mpf_neg(clamp))))
    return _clamp_unit(_IV.make_mpf((lo, hi)))


def _sign(x):
    a, b = _sgn(_lo(x)), _sgn(_hi(x))
    return _IV.mpf((a, b))  # sign is non-decreasing with sign(0) = 0, as numpy's


def _abs(x):
    a, b = _lo(x), _hi(x)
    if _sgn(a) >= 0:
        return x
    if _sgn(b) <= 0:
        return -x
    return _IV.make_mpf((libmp.fzero, _max(libmp.mpf_neg(a), b)))


def _log(x, node: Node):
    if _sgn(_lo(x)) <= 0:
        raise IntervalError(
            f"{_text(node)}: the argument's enclosure {_show(x)} is not positive; "
            "log needs a positive argument -- shrink the domain or split it finer (pieces=...)")
    return _widen(_IV.ln(x))


def _sqrt(x, node: Node):
    if _sgn(_lo(x)) < 0:
        raise IntervalError(
            f"{_text(node)}: the argument's enclosure {_show(x)} includes negative values; "
            "sqrt needs a non-negative argument -- shrink the domain or split it finer "
            "(pieces=...)")
    return _widen(_IV.sqrt(x))


# --- powers ---------------------------------------------------------------------------------
def _pow_nonneg(x, n: int):
    """x**n for an interval x >= 0 and n >= 1 (products of non-negative intervals are tight)."""
    result, base = _ONE, x
    while True:
        if n & 1:
            result = result * base
        n >>= 1
        if not n:
            return result
        base = base * base


def _pow_int(x, n: int, node: Node):
    if n == 0:
        return _ONE  # 0**0 = 1, as numpy
    if n < 0:
        if _sgn(_lo(x)) <= 0 <= _sgn(_hi(x)):
            raise IntervalError(
                f"{_text(node)}: the base's enclosure {_show(x)} contains 0, where a negative "
                "power is unbounded; shrink the domain so the base keeps one sign")
        return _ONE / _pow_int(x, -n, node)
    a, b = _lo(x), _hi(x)
    if _sgn(a) >= 0:
        return _pow_nonneg(x, n)
    if _sgn(b) <= 0:
        p = _pow_nonneg(-x, n)
        return p if n % 2 == 0 else -p
    left = _pow_nonneg(_point(libmp.mpf_neg(a)), n)  # |a|**n
    right = _pow_nonneg(_point(b), n)
    if n % 2 == 0:
        return _IV.make_mpf((libmp.fzero, _max(_hi(left), _hi(right))))
    return _hull(-left, right)


def _pow_real(x, p: float, node: Node):
    a, b = _lo(x), _hi(x)
    if _sgn(a) < 0 or (p < 0 and _sgn(a) == 0):
        need = "a positive" if p < 0 else "a non-negative"
        raise IntervalError(
            f"{_text(node)}: the base's enclosure {_show(x)} is not {need} interval, and the "
            f"power {p!r} is not an integer; shrink the domain so the base stays "
            f"{'positive' if p < 0 else 'non-negative'}")
    exponent = _IV.mpf(p)
    if _sgn(a) > 0:
        return _exp(_widen(_IV.ln(x)) * exponent, node)
    if _sgn(b) == 0:
        return _ZERO
    top = _exp(_widen(_IV.ln(_point(b))) * exponent, node)  # 0**p = 0 and t**p increases
    return _IV.make_mpf((libmp.fzero, _hi(top)))


# --- the tree walk --------------------------------------------------------------------------
def _text(node: Node) -> str:
    return short(to_text(node), 80)


def _finite(x) -> bool:
    return all(r == libmp.fzero or r[1] for r in x._mpi_)


def _eval(node: Node, env: Mapping[str, object], memo: dict[int, object]):
    key = id(node)
    hit = memo.get(key)
    if hit is not None:
        return hit
    if isinstance(node, Num):
        out = _IV.mpf(node.value)  # exact: a double fits in WORKING_PREC bits
    elif isinstance(node, Var):
        out = env[node.name]
    elif isinstance(node, Neg):
        out = -_eval(node.arg, env, memo)
    elif isinstance(node, Add):
        out = _eval(node.terms[0], env, memo)
        for t in node.terms[1:]:
            out = out + _eval(t, env, memo)
    elif isinstance(node, Sub):
        out = _eval(node.left, env, memo) - _eval(node.right, env, memo)
    elif isinstance(node, Mul):
        out = _eval(node.factors[0], env, memo)
        for f in node.factors[1:]:
            out = out * _eval(f, env, memo)
    elif isinstance(node, Div):
        den = _eval(node.right, env, memo)
        if _sgn(_lo(den)) <= 0 <= _sgn(_hi(den)):
            raise IntervalError(
                f"{_text(node)}: the divisor's enclosure {_show(den)} contains 0; shrink the "
                "domain so the divisor keeps one sign, or split it finer (pieces=...)")
        out = _eval(node.left, env, memo) / den
    elif isinstance(node, Pow):
        base = _eval(node.base, env, memo)
        k = node.exponent
        if isinstance(k, int) or float(k).is_integer():
            out = _pow_int(base, int(k), node)
        else:
            out = _pow_real(base, float(k), node)
    elif isinstance(node, Call):
        out = _call(node, _eval(node.arg, env, memo))
    else:
        raise TypeError(f"not an expression node: {node!r}")
    memo[key] = out
    return out


def _call(node: Call, x):
    f = node.func
    if f == "sin":
        return _cos_like(x, _IV.sin, Fraction(1, 2))
    if f == "cos":
        return _cos_like(x, _IV.cos, Fraction(0))
    if f == "tan":
        return _tan(x, node)
    if f == "exp":
        return _exp(x, node)
    if f == "log":
        return _log(x, node)
    if f == "sqrt":
        return _sqrt(x, node)
    if f == "abs":
        return _abs(x)
    if f == "sign":
        return _sign(x)
    if f == "tanh":
        return _tanh(x)
    raise IntervalError(f"{_text(node)}: unknown function {f!r}")


# --- the box and its cells --------------------------------------------------------------------
def _read_box(box: Mapping[str, object], names: Sequence[str], node: Node
              ) -> dict[str, tuple[Fraction, Fraction]]:
    missing = [n for n in names if n not in box]
    if missing:
        raise IntervalError(
            f"expression {_text(node)} uses {', '.join(map(repr, missing))}, which the box does "
            "not bound; give every variable of the expression a finite interval")
    out = {}
    for name in names:
        lo, hi = _pair(box[name], f"the bounds of {name!r}")
        lo = _exact(lo, f"the lower bound of {name!r}")
        hi = _exact(hi, f"the upper bound of {name!r}")
        if lo > hi:
            raise IntervalError(f"the bounds of {name!r} are reversed: {float(lo)!r} > "
                                f"{float(hi)!r}; give them as (lower, upper)")
        out[name] = (lo, hi)
    return out


def _cuts(lo: Fraction, hi: Fraction, pieces: int, at_zero: bool) -> list[Fraction]:
    if lo == hi:
        return [lo, hi]
    cuts = [lo + (hi - lo) * k / pieces for k in range(pieces + 1)]
    if at_zero and lo < 0 < hi and 0 not in cuts:
        cuts = sorted([*cuts, Fraction(0)])
    return cuts


def _split_names(node: Node) -> list[str]:
    """Names under abs/sign first: splitting those at 0 is what makes the enclosure tight."""
    under: set[str] = set()
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, Call) and n.func in ("abs", "sign"):
            under |= free_names(n.arg)
            continue
        stack.extend(children(n))
    names = sorted(free_names(node))
    return sorted(names, key=lambda name: name not in under)


def _plan(bounds: Mapping[str, tuple[Fraction, Fraction]], order: Sequence[str], pieces: int,
          max_cells: int) -> dict[str, list[Fraction]]:
    """Cut points per name: ``pieces`` equal parts and 0, reduced until at most max_cells."""
    def cells(p: int, zero: set[str]) -> dict[str, list[Fraction]]:
        return {n: _cuts(*bounds[n], p, n in zero) for n in order}

    def count(plan: dict[str, list[Fraction]]) -> int:
        return math.prod(len(c) - 1 for c in plan.values())

    every = set(order)
    wide = sum(1 for n in order if bounds[n][0] < bounds[n][1])
    p = pieces if wide == 0 else min(pieces, int(max_cells ** (1 / wide)) + 1)
    while p > 1 and count(cells(p, every)) > max_cells:
        p -= 1
    if p > 1 or count(cells(1, every)) <= max_cells:
        return cells(p, every)
    zero: set[str] = set()  # even one piece each is too many: keep the most useful 0-splits
    for name in order:
        if count(cells(1, zero | {name})) <= max_cells:
            zero.add(name)
    return cells(1, zero)


def enclose(node: Node, box: Mapping[str, tuple[float | Fraction, float | Fraction]], *,
            pieces: int = 1, max_cells: int = 4096) -> tuple[Fraction, Fraction]:
    """An interval [lo, hi] (exact Fractions) holding ``node``'s value at every point of ``box``.

    ``box`` maps each variable of ``node`` to (lower, upper) floats or Fractions, taken
    exactly; extra names are ignored, a missing one is an :class:`IntervalError`.

    Splitting: each variable of ``node`` is cut into ``pieces`` equal parts, and also at 0
    when 0 is interior to its interval (so even ``pieces=1`` splits at 0: abs, sign and
    x*sign(x) are then tight); the answer is the union over all cells.  The number of cells is
    capped at ``max_cells``: ``pieces`` is lowered until the product fits, and if even one
    piece per variable is too many, the 0-splits are kept only for as many variables as fit
    (those under abs/sign first, then by name).  Each cell costs one walk of the tree.

    Raises :class:`IntervalError` where the expression is undefined or unbounded on some
    cell (log/sqrt of a possibly negative argument, a divisor or negative-power base holding
    0, a pole of tan, a fractional power of a possibly negative base, exp beyond
    ``MAX_EXP_ARGUMENT``).
    """
    if isinstance(pieces, bool) or not isinstance(pieces, int) or pieces < 1:
        raise IntervalError(f"pieces must be a positive integer, found {short(pieces)}")
    if isinstance(max_cells, bool) or not isinstance(max_cells, int) or max_cells < 1:
        raise IntervalError(f"max_cells must be a positive integer, found {short(max_cells)}")
    order = _split_names(node)
    bounds = _read_box(box, order, node)
    plan = _plan(bounds, order, pieces, max_cells)
    axes = [[_hull(_enclose_number(c[i]), _enclose_number(c[i + 1])) for i in range(len(c) - 1)]
            for c in (plan[n] for n in order)]
    lo = hi = None
    for cell in itertools.product(*axes):
        try:
            value = _eval(node, dict(zip(order, cell)), {})
        except IntervalError as exc:
            where = ", ".join(f"{n} in {_show(x)}" for n, x in zip(order, cell))
            text = str(exc) if str(exc).startswith(_text(node)) \
                else f"in expression {_text(node)}: {exc}"
            raise IntervalError(f"{text} (on the cell {short(where, 200)})") from None
        lo = _lo(value) if lo is None else _min(lo, _lo(value))
        hi = _hi(value) if hi is None else _max(hi, _hi(value))
    assert lo is not None and hi is not None
    if not _finite(_IV.make_mpf((lo, hi))):
        raise IntervalError(f"expression {_text(node)} has no finite enclosure on the box")
    return _raw_fraction(lo), _raw_fraction(hi)


def lower_bound(node: Node, box: Mapping[str, tuple[float | Fraction, float | Fraction]],
                **kw: int) -> Fraction:
    """A proved lower bound of ``node`` on ``box`` (the ``lo`` of :func:`enclose`)."""
    return enclose(node, box, **kw)[0]


def is_nonnegative(node: Node, box: Mapping[str, tuple[float | Fraction, float | Fraction]],
                   **kw: int) -> bool:
    """True when ``node >= 0`` on all of ``box`` is proved; False means only "not proved"."""
    return lower_bound(node, box, **kw) >= 0
