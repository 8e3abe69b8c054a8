"""Whitelist parser: accepted grammar, hostile strings, limits, round trips."""

from pathlib import Path

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import sos_sim.systems as systems
from sos_sim.systems import ExpressionError, FreeNames, expr_to_str, parse_expression, real_symbol

NAMES = ("x", "y", "th", "m")
SYM = {n: real_symbol(n) for n in NAMES}
x, y, th, m = (SYM[n] for n in NAMES)


@pytest.mark.parametrize("text, expected", [
    ("x + 2*y", x + 2 * y),
    ("-0.25/m", sp.Float(-0.25) / m),
    ("3/2", sp.Rational(3, 2)),
    ("x**2 - x**-1", x**2 - 1 / x),
    ("x**0.5", sp.sqrt(x)),
    ("x**(1/2)", sp.sqrt(x)),
    ("x**(-3/2)", x ** sp.Rational(-3, 2)),
    ("sin(th)*cos(th) + tan(x)", sp.sin(th) * sp.cos(th) + sp.tan(x)),
    ("exp(x) + log(y) + sqrt(m)", sp.exp(x) + sp.log(y) + sp.sqrt(m)),
    ("abs(x)*sign(y) - tanh(x)", sp.Abs(x) * sp.sign(y) - sp.tanh(x)),
    ("pi/3", sp.pi / 3),
    ("+x - -y", x + y),
    ("  x  ", x),
])
def test_accepts_the_grammar(text, expected):
    assert parse_expression(text, SYM) == expected


def test_symbols_come_from_the_table():
    expr = parse_expression("x*y", SYM)
    assert expr.free_symbols == {SYM["x"], SYM["y"]}
    assert all(s.is_real for s in expr.free_symbols)


HOSTILE = [
    "__import__('os').system('ls')",
    "x.__class__",
    "(lambda: 1)()",
    "x**10**10",
    "2**x",
    "x if y else 1",
    "x < y",
    "x == y",
    "'text'",
    "b'bytes'",
    "[x]",
    "{x: 1}",
    "x[0]",
    "x // y",
    "x % y",
    "x @ y",
    "sin(x, y)",
    "sin(x=1)",
    "sin(*x)",
    "open('f')",
    "globals()",
    "True",
    "None",
    "1j",
    "1e400",
    "1" + "0" * 400,
    "(10.0**60)**60",
    "z",
    "pi()",
    "sqrt(-1)",
    "log(0)",
    "1/0",
    "x; y",
    "x = 1",
    "",
    "x\x00",
    "f'{x}'",
    "(yield x)",
    "[i for i in x]",
]


@pytest.mark.parametrize("text", HOSTILE)
def test_refuses_hostile_text(text):
    with pytest.raises(ExpressionError):
        parse_expression(text, SYM)


def test_messages_name_text_piece_and_what_is_allowed():
    with pytest.raises(ExpressionError, match=r"x\.__class__.*Attribute.*allowed are numbers.*"
                                              r"\[m, th, x, y\].*tanh"):
        parse_expression("x.__class__", SYM)
    with pytest.raises(ExpressionError, match=r"unknown name 'z'; known names are \[m, th, x, y\]"):
        parse_expression("x + z", SYM)
    with pytest.raises(ExpressionError, match=r"exponent '10\*\*10' is not allowed.*64"):
        parse_expression("x**10**10", SYM)
    with pytest.raises(ExpressionError, match="non-finite number 1e400"):
        parse_expression("1e400 * x", SYM)


def test_exponent_limit():
    assert parse_expression("x**64", SYM) == x**64
    assert parse_expression("x**-64", SYM) == x**-64
    with pytest.raises(ExpressionError, match="at most 64"):
        parse_expression("x**65", SYM)


def test_nesting_limits():
    ok = "(" * 100 + "x" + ")" * 100
    assert parse_expression(ok, SYM) == x
    for deep in ("(" * 101 + "x" + ")" * 101, "-" * 150 + "x", "-" * 5000 + "x",
                 "sin(" * 120 + "x" + ")" * 120, "(" * 5000 + "x" + ")" * 5000):
        with pytest.raises(ExpressionError, match="nest|cannot be read"):
            parse_expression(deep, SYM)


def test_long_flat_sums_are_not_deep():
    text = " + ".join(f"{k}*x" for k in range(1500))
    assert parse_expression(text, SYM) == sum(range(1500)) * x


def test_length_limit():
    with pytest.raises(ExpressionError, match="length 20001 exceeds the limit of 20000"):
        parse_expression("x" + " " * 20000, SYM)


def test_sympy_input_is_checked_and_canonicalised():
    plain = sp.Symbol("x")  # no real assumption: replaced by the table's symbol
    assert parse_expression(2 * plain, SYM) == 2 * x
    assert parse_expression(3, SYM) == 3 and parse_expression(0.5, SYM) == sp.Float(0.5)
    with pytest.raises(ExpressionError, match="unknown name 'w'"):
        parse_expression(sp.Symbol("w") + x, SYM)
    with pytest.raises(ExpressionError, match="outside the grammar"):
        parse_expression(sp.besselj(0, x), SYM)
    with pytest.raises(ExpressionError, match="booleans"):
        parse_expression(True, SYM)
    with pytest.raises(ExpressionError, match="not finite"):
        parse_expression(float("nan"), SYM)


def test_free_names_accepts_any_valid_name():
    expr = parse_expression("a*b + pi", FreeNames())
    assert {s.name for s in expr.free_symbols} == {"a", "b"}
    with pytest.raises(ExpressionError):
        parse_expression("sin + 1", FreeNames())


@pytest.mark.parametrize("text", [
    "x + 2*y", "-0.25/m", "0.1 + 0.2*x", "x**(3/2) - 1/sqrt(y)", "abs(x)*sign(y)",
    "exp(1)*pi*x", "1e-05*x + 123456789.123", "tanh(x)/(1 + x**2)", "-sin(th)**3",
])
def test_round_trip(text):
    expr = parse_expression(text, SYM)
    again = parse_expression(expr_to_str(expr), SYM)
    assert again == expr


def test_floats_print_exactly():
    value = 0.1 + 0.2
    expr = parse_expression(repr(value) + "*x", SYM)
    assert expr_to_str(expr) == "0.30000000000000004*x"


_leaf = st.sampled_from(["x", "y", "th", "2", "0.5", "3.25", "pi"])


def _node(children):
    unary = st.builds(lambda f, a: f"{f}({a})", st.sampled_from(
        ["sin", "cos", "exp", "abs", "sign", "tanh", "-"]), children)
    binary = st.builds(lambda a, op, b: f"({a}) {op} ({b})", children,
                       st.sampled_from(["+", "-", "*", "/"]), children)
    power = st.builds(lambda a, k: f"({a})**{k}", children, st.integers(0, 4))
    return unary | binary | power


def test_nested_powers_cannot_pass_the_exponent_limit():
    """((y**4)**4)**6 is y**96: refused like y**96 itself (found by the round-trip test)."""
    with pytest.raises(ExpressionError, match="exponent"):
        parse_expression("((y**4)**4)**6", SYM)
    assert parse_expression("(y**4)**4", SYM) == parse_expression("y**16", SYM)


@settings(max_examples=60, deadline=None)
@given(st.recursive(_leaf, _node, max_leaves=8))
def test_round_trip_random(text):
    try:
        expr = parse_expression(text, SYM)
    except ExpressionError:
        return  # e.g. a division by zero: refused, which is fine
    assert parse_expression(expr_to_str(expr), SYM) == expr


def test_no_evaluation_of_text_in_the_package():
    needles = ["sym" + "pify(", "ev" + "al(", "ex" + "ec("]
    root = Path(systems.__file__).parent
    for path in root.glob("*.py"):
        source = path.read_text()
        for needle in needles:
            assert needle not in source, f"{path.name} contains {needle}"
