"""Tests of sos_sim.exact.intervals: outward-rounded enclosures of certificate expressions."""

from __future__ import annotations

import math
import random
import time
from fractions import Fraction

import mpmath
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sos_sim.certificate import parse_expression
from sos_sim.certificate.nodes import Add, Call, Div, Mul, Neg, Num, Pow, Sub, Var
from sos_sim.exact.intervals import (IntervalError, contains, enclose, fraction_of,
                                     is_nonnegative, lower_bound)

A = 1.0471975511965979          # the stored float bound of th: one ulp above pi/3
R3 = 1.7320508075688772         # the stored float bound of x1: sqrt(3) rounded down
SQRT3 = mpmath.mpf(3) ** 0.5


def P(text: str, names=("x", "y", "z", "th", "u21", "x1")):
    return parse_expression(text, names)


def high(node, point: dict[str, float], prec: int = 600):
    """The value of ``node`` at ``point`` with mpmath at ``prec`` bits (a reference)."""
    with mpmath.workprec(prec):
        return _high(node, {k: mpmath.mpf(v) for k, v in point.items()})


def _high(node, env):
    if isinstance(node, Num):
        return mpmath.mpf(node.value)
    if isinstance(node, Var):
        return env[node.name]
    if isinstance(node, Neg):
        return -_high(node.arg, env)
    if isinstance(node, Add):
        return mpmath.fsum(_high(t, env) for t in node.terms)
    if isinstance(node, Sub):
        return _high(node.left, env) - _high(node.right, env)
    if isinstance(node, Mul):
        return mpmath.fprod(_high(f, env) for f in node.factors)
    if isinstance(node, Div):
        return _high(node.left, env) / _high(node.right, env)
    if isinstance(node, Pow):
        return _high(node.base, env) ** node.exponent
    funcs = {"sin": mpmath.sin, "cos": mpmath.cos, "tan": mpmath.tan, "exp": mpmath.exp,
             "log": mpmath.log, "sqrt": mpmath.sqrt, "abs": abs, "sign": mpmath.sign,
             "tanh": mpmath.tanh}
    return funcs[node.func](_high(node.arg, env))


def inside(value, interval, rel: float = 1e-40) -> bool:
    """``value`` (an mpf, real) in ``interval`` up to the reference's own tiny error."""
    assert isinstance(value, mpmath.mpf), f"the reference value {value!r} is not real"
    v = fraction_of(value)
    margin = Fraction(rel) * (1 + abs(v))
    return interval[0] - margin <= v <= interval[1] + margin


def close(a, b, tol: float) -> bool:
    return abs(Fraction(a) - Fraction(b)) <= Fraction(tol)


# --- the examples of the exact checker ------------------------------------------------------
def test_cos_bound_is_proved_with_the_stored_float():
    true_min = high(P("cos(th)"), {"th": A})  # cos is even, largest |th| is its minimum
    assert math.cos(A) == 0.4999999999999999 < true_min  # float(cos) rounds DOWN here
    box = {"th": (-A, A)}
    for below in (0.49999999999999983, 0.4999999999999999):
        assert mpmath.mpf(below) < true_min
        assert is_nonnegative(P(f"cos(th) - {below!r}"), box)
    above = math.nextafter(0.4999999999999999, 1.0)
    assert above == 0.49999999999999994 and mpmath.mpf(above) > true_min
    assert not is_nonnegative(P(f"cos(th) - {above!r}"), box)
    lo = lower_bound(P("cos(th)"), box)
    assert lo <= fraction_of(true_min) and close(lo, fraction_of(true_min), 1e-30)
    assert enclose(P("cos(th)"), box)[1] == 1


def test_constraint_is_proved_on_its_box_and_not_beyond():
    node = P("(3 - u21)*(u21 + 3)")
    assert is_nonnegative(node, {"u21": (-3.0, 3.0)})
    assert is_nonnegative(node, {"u21": (Fraction(-3), Fraction(3))})
    assert not is_nonnegative(node, {"u21": (-3.0, 3.0000000001)})
    assert not is_nonnegative(node, {"u21": (math.nextafter(-3.0, -4.0), 3.0)})
    assert high(node, {"u21": math.nextafter(-3.0, -4.0)}) < 0  # genuinely false there


def test_jacobian_entry_with_sign_is_tight_after_the_zero_split():
    node = P("-2*x1*sign(x1) - 2")
    lo, hi = enclose(node, {"x1": (-R3, R3)})
    assert close(lo, -2 - 2 * Fraction(R3), 1e-30)
    assert close(lo, fraction_of(-2 - 2 * SQRT3), 1e-12) and close(hi, -2, 1e-12)
    rng = random.Random(6)
    points = [-R3, R3, 0.0] + [rng.uniform(-R3, R3) for _ in range(997)]
    for x in points:
        exact = -2 * abs(Fraction(x)) - 2  # the value, exactly
        assert lo <= exact <= hi
    loose = enclose(node, {"x1": (-R3, R3)}, max_cells=1)  # one cell: sign(x1) in [-1, 1]
    assert close(loose[1], -2 + 2 * Fraction(R3), 1e-30)


def test_one_cell_gives_the_loose_enclosure_and_zero_split_fixes_it():
    node = P("x*sign(x)")
    assert enclose(node, {"x": (-1.0, 1.0)}, max_cells=1) == (-1, 1)
    assert enclose(node, {"x": (-1.0, 1.0)}) == (0, 1)


# --- the rules, one by one --------------------------------------------------------------------
@pytest.mark.parametrize("text, box, expected", [
    ("x**2", (-1.0, 2.0), (0, 4)),
    ("x**3", (-1.0, 2.0), (-1, 8)),
    ("x**4", (-3.0, -1.0), (1, 81)),
    ("x**2", (-3.0, -2.0), (4, 9)),
    ("x**(-2)", (1.0, 2.0), (Fraction(1, 4), 1)),
    ("x**(-1)", (-2.0, -1.0), (-1, Fraction(-1, 2))),
    ("1/x", (1.0, 2.0), (Fraction(1, 2), 1)),
    ("abs(x)", (-3.0, 2.0), (0, 3)),
    ("abs(x)", (-3.0, -2.0), (2, 3)),
    ("sign(x)", (-2.0, -1.0), (-1, -1)),
    ("sign(x)", (-2.0, 0.0), (-1, 0)),
    ("sign(x)", (0.0, 0.0), (0, 0)),
    ("sign(x)", (0.0, 2.0), (0, 1)),
    ("sign(x)", (1.0, 2.0), (1, 1)),
    ("sign(x)", (-1.0, 2.0), (-1, 1)),
    ("sin(x)", (-10.0, 10.0), (-1, 1)),
    ("cos(x)", (-10.0, 10.0), (-1, 1)),
    ("x - x", (0.5, 0.5), (0, 0)),
    ("0.1*x", (1.0, 1.0), (Fraction(0.1), Fraction(0.1))),
])
def test_known_enclosures(text, box, expected):
    assert enclose(P(text), {"x": box}) == expected


def test_sign_over_an_interval_with_zero_inside_is_the_full_range_in_one_cell():
    assert enclose(P("sign(x)"), {"x": (-1.0, 2.0)}, max_cells=1) == (-1, 1)


@pytest.mark.parametrize("text, box, ref_lo, ref_hi", [
    ("exp(x)", (-10.0, 10.0), "exp(-10)", "exp(10)"),
    ("tanh(x)", (-10.0, 10.0), "tanh(-10)", "tanh(10)"),
    ("tanh(x)", (-0.5, 3.0), "tanh(-0.5)", "tanh(3)"),
    ("cos(x)", (0.0, 3.0), "cos(3)", "1"),
    ("cos(x)", (2.0, 4.0), "-1", "cos(2)"),
    ("sin(x)", (0.1, 1.0), "sin(0.1)", "sin(1)"),
    ("sin(x)", (1.0, 2.0), "sin(1)", "1"),
    ("sin(x)", (4.0, 5.0), "-1", "sin(4)"),
    ("sin(x)", (-1e-300, 1e-300), "-1e-300", "1e-300"),
    ("tan(x)", (-1.5, 1.5), "tan(-1.5)", "tan(1.5)"),
    ("tan(x)", (1.6, 4.7), "tan(1.6)", "tan(4.7)"),
    ("log(x)", (0.5, 3.0), "log(0.5)", "log(3)"),
    ("sqrt(x)", (0.0, 4.0), "0", "2"),
    ("x**0.5", (0.0, 4.0), "0", "2"),
    ("x**(-0.5)", (1.0, 4.0), "0.5", "1"),
    ("x**1.5", (1.0, 4.0), "1", "8"),
])
def test_functions_are_tight_enclosures(text, box, ref_lo, ref_hi):
    lo, hi = enclose(P(text), {"x": box})
    true_lo, true_hi = _reference(ref_lo), _reference(ref_hi)
    assert lo <= true_lo and close(lo, true_lo, 1e-30), (float(lo), float(true_lo))
    assert true_hi <= hi and close(hi, true_hi, 1e-30), (float(hi), float(true_hi))


def _reference(text: str) -> Fraction:
    """A constant, or "f(c)" evaluated at 300 bits with the double c taken exactly."""
    if "(" not in text:
        return Fraction(float(text))
    func, arg = text.rstrip(")").split("(")
    with mpmath.workprec(300):
        return fraction_of(getattr(mpmath, func)(mpmath.mpf(float(arg))))


def test_tanh_far_out_is_enclosed_and_clamped():
    lo, hi = enclose(P("tanh(x)"), {"x": (100.0, 200.0)})
    assert lo <= fraction_of(high(P("tanh(x)"), {"x": 100.0})) and hi == 1
    assert 1 - lo < Fraction(1, 2**120)  # 1 - tanh(100) itself is far smaller
    assert enclose(P("tanh(x)"), {"x": (-1e6, 1e6)}) == (-1, 1)


def test_wide_sin_cos_agree_with_mpmath_iv_and_contain_points():
    rng = random.Random(3)
    for _ in range(200):
        a = rng.uniform(-20, 20)
        b = a + rng.choice([1e-9, 0.1, 1.0, 3.0, 7.0]) * rng.random()
        for func in ("sin", "cos"):
            lo, hi = enclose(P(f"{func}(x)"), {"x": (a, b)})
            with mpmath.workprec(200):
                ref = getattr(mpmath.iv, func)(mpmath.iv.mpf([a, b]))
            assert lo >= fraction_of(ref.a) - Fraction(1, 10**30)
            assert hi <= fraction_of(ref.b) + Fraction(1, 10**30)
            for x in (a, b, rng.uniform(a, b)):
                assert inside(high(P(f"{func}(x)"), {"x": x}), (lo, hi))


# --- errors -----------------------------------------------------------------------------------
@pytest.mark.parametrize("text, box, words", [
    ("log(x)", (0.0, 1.0), "log needs a positive argument"),
    ("log(x)", (-1.0, 2.0), "log needs a positive argument"),
    ("log(x - 1)", (0.5, 2.0), "log((x - 1.0))"),
    ("sqrt(x)", (-1e-300, 4.0), "sqrt needs a non-negative argument"),
    ("1/x", (-1.0, 2.0), "divisor"),
    ("1/x", (0.0, 2.0), "divisor"),
    ("y/(x - 1)", (0.0, 2.0), "contains 0"),
    ("x**(-2)", (-1.0, 2.0), "contains 0"),
    ("x**0.5", (-1.0, 2.0), "not an integer"),
    ("x**(-0.5)", (0.0, 2.0), "positive"),
    ("tan(x)", (1.0, 2.0), "pole of tan"),
    ("tan(x)", (1.6, 4.8), "pole of tan"),
    ("exp(x)", (0.0, 1e6), "exceeds"),
])
def test_undefined_operations_raise(text, box, words):
    with pytest.raises(IntervalError) as info:
        enclose(P(text), {"x": box, "y": (1.0, 1.0)})
    assert words in str(info.value)
    assert "cell" in str(info.value)


def test_a_name_without_bounds_is_an_error_naming_it():
    with pytest.raises(IntervalError, match="'y'.*not bound"):
        enclose(P("x + y"), {"x": (0.0, 1.0)})
    assert enclose(P("x"), {"x": (0.0, 1.0), "unused": (5.0, 6.0)}) == (0, 1)


@pytest.mark.parametrize("bounds, words", [
    ((1.0, 0.0), "reversed"),
    ((0.0, math.inf), "not finite"),
    ((math.nan, 1.0), "not finite"),
    ((0.0,), "pair"),
    (("0", "1"), "exact number"),
])
def test_bad_boxes_are_errors(bounds, words):
    with pytest.raises(IntervalError, match=words):
        enclose(P("x"), {"x": bounds})


@pytest.mark.parametrize("kw", [{"pieces": 0}, {"pieces": 1.5}, {"max_cells": 0}])
def test_bad_splitting_arguments(kw):
    with pytest.raises(IntervalError):
        enclose(P("x"), {"x": (0.0, 1.0)}, **kw)


# --- splitting ----------------------------------------------------------------------------------
def test_pieces_shrink_the_dependency_overestimate():
    node = P("x - x")
    assert enclose(node, {"x": (-1.0, 1.0)}) == (-1, 1)  # two cells of width 1
    lo, hi = enclose(node, {"x": (-1.0, 1.0)}, pieces=10)
    assert close(lo, Fraction(-1, 5), 1e-30) and close(hi, Fraction(1, 5), 1e-30)
    assert lo <= Fraction(-1, 5) and hi >= Fraction(1, 5)  # cut points 0.2k rounded outward


def test_max_cells_lowers_the_pieces():
    node = P("x - x + y - y")
    box = {"x": (-1.0, 1.0), "y": (-1.0, 1.0)}
    assert enclose(node, box, pieces=100, max_cells=100) == enclose(node, box, pieces=10)
    assert enclose(node, box, pieces=100, max_cells=100) != enclose(node, box, pieces=11)


def test_many_variables_respect_the_cap_and_still_enclose():
    names = [f"v{i}" for i in range(14)]
    node = parse_expression(" + ".join(f"{n}*sign({n})" for n in names), names)
    box = {n: (-1.0, 2.0) for n in names}
    start = time.perf_counter()
    lo, hi = enclose(node, box)  # 2**14 zero-split cells would exceed the cap of 4096
    assert time.perf_counter() - start < 10
    # 12 variables split at 0 (each term in [0, 2]); 2 not split (each term in [-2, 2])
    assert (lo, hi) == (-4, 28)


def test_the_global_mpmath_iv_precision_is_untouched():
    before = mpmath.iv.prec
    enclose(P("sin(x)*exp(x)"), {"x": (-1.0, 1.0)}, pieces=3)
    assert mpmath.iv.prec == before


# --- helpers ----------------------------------------------------------------------------------
def test_contains_compares_exactly():
    assert contains((0, 1), (0, 1))
    assert contains((Fraction(-1), 2.0), (0.5, Fraction(3, 2)))
    assert not contains((0.1, 1), (Fraction(1, 10), 1))  # the double 0.1 exceeds 1/10
    assert contains((Fraction(1, 10), 1), (0.1, 1))
    assert not contains((0, 1), (0, math.nextafter(1.0, 2.0)))
    assert contains((mpmath.mpf(0), mpmath.mpf(2)), (1, 1))
    with pytest.raises(IntervalError):
        contains((0, math.inf), (0, 1))


def test_fraction_of_is_exact():
    assert fraction_of(mpmath.mpf(0.1)) == Fraction(0.1)
    with mpmath.workprec(200):
        third = mpmath.mpf(1) / 3
    assert fraction_of(third) != Fraction(1, 3)
    assert abs(fraction_of(third) - Fraction(1, 3)) < Fraction(1, 2**199)
    assert fraction_of(mpmath.mpf(0)) == 0 and fraction_of(mpmath.mpf(-6)) == -6
    assert fraction_of(mpmath.mpf(2) ** 300) == 2**300
    assert fraction_of(mpmath.iv.mpf(0.25)) == Fraction(1, 4)
    with pytest.raises(IntervalError, match="not finite"):
        fraction_of(mpmath.mpf("inf"))
    with pytest.raises(IntervalError, match="not finite"):
        fraction_of(mpmath.mpf("nan"))
    with pytest.raises(IntervalError, match="interval"):
        fraction_of(mpmath.iv.mpf([0, 1]))


# --- property: random trees, random boxes, random points ------------------------------------------
NAMES = ("x", "y", "z")
_leaf = st.one_of(st.sampled_from(NAMES).map(Var),
                  st.floats(-2, 2, allow_nan=False).map(lambda v: Num(v + 0.0)))


def _extend(children):
    many = st.lists(children, min_size=2, max_size=3).map(tuple)
    return st.one_of(
        many.map(Add), many.map(Mul), st.tuples(children, children).map(lambda t: Sub(*t)),
        children.map(Neg),
        st.tuples(children, st.integers(0, 4)).map(lambda t: Pow(*t)),
        st.tuples(st.sampled_from(["sin", "cos", "abs", "sign", "tanh"]), children)
        .map(lambda t: Call(*t)),
        _leaf.map(lambda leaf: Call("exp", leaf)),  # exp of a leaf keeps magnitudes moderate
    )


trees = st.recursive(_leaf, _extend, max_leaves=8)


@st.composite
def boxes(draw):
    box = {}
    for n in NAMES:
        lo = draw(st.floats(-2, 2, allow_nan=False))
        width = draw(st.sampled_from([0.0, 1e-6, 0.1, 1.0, 3.0]))
        box[n] = (lo, min(lo + width * draw(st.floats(0, 1)), 3.0))
    return box


def _points(box, fractions):
    yield {n: lo for n, (lo, _) in box.items()}
    yield {n: hi for n, (_, hi) in box.items()}
    for ts in fractions:
        yield {n: min(max(lo + t * (hi - lo), lo), hi) for (n, (lo, hi)), t in zip(box.items(), ts)}


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees, boxes(), st.sampled_from([1, 2, 3]),
       st.lists(st.tuples(*[st.floats(0, 1)] * 3), min_size=1, max_size=6))
def test_random_trees_are_enclosed(node, box, pieces, fractions):
    interval = enclose(node, box, pieces=pieces)
    assert interval[0] <= interval[1]
    for point in _points(box, fractions):
        assert inside(high(node, point), interval), (node, point, interval)


def _extend_partial(children):
    return st.one_of(
        _extend(children),
        st.tuples(children, children).map(lambda t: Div(*t)),
        st.tuples(st.sampled_from(["log", "sqrt", "tan"]), children).map(lambda t: Call(*t)),
        st.tuples(children, st.sampled_from([-2, -1, 0.5, 1.5, -0.5])).map(lambda t: Pow(*t)),
    )


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.recursive(_leaf, _extend_partial, max_leaves=6), boxes(),
       st.lists(st.tuples(*[st.floats(0, 1)] * 3), min_size=1, max_size=4))
def test_partial_functions_either_raise_or_enclose(node, box, fractions):
    try:
        interval = enclose(node, box)
    except IntervalError:
        return
    for point in _points(box, fractions):
        assert inside(high(node, point), interval), (node, point, interval)  # and it is real
