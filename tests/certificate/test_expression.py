"""The whitelist expression parser, its numpy evaluator and its symbolic derivative."""

import ast
import builtins
import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sos_sim.certificate import (Add, Call, CertificateError, CertificateExpressionError, Mul,
                                 Neg, Num, Pow, Sub, Var, differentiate, evaluate,
                                 evaluate_many, free_names, parse_expression, to_text)
from sos_sim.certificate.expression import MAX_DEPTH, MAX_LENGTH

NAMES = {"x", "y", "th", "u"}
RNG = np.random.default_rng(0)
X = RNG.uniform(0.2, 1.5, 50)
Y = RNG.uniform(0.3, 1.5, 50) * RNG.choice([-1.0, 1.0], 50)
ENV = {"x": X, "y": Y, "th": Y / 2, "u": X - 1}


def p(text, names=NAMES, constants=None):
    return parse_expression(text, names, constants)


@pytest.mark.parametrize("text, expected", [
    ("x + 2*y - 3", X + 2 * Y - 3),
    ("-x**2", -(X ** 2)),
    ("x**-2", X ** -2.0),
    ("2**3**2*x", 512 * X),
    ("x - y + x - y", 2 * X - 2 * Y),
    ("x/y/2", X / Y / 2),
    ("--x", X),
    ("+x", X),
    ("x**(1/2) + x**0.5", 2 * np.sqrt(X)),
    ("sin(th)*cos(th) + tan(y/4) + exp(-x) + log(x) + sqrt(x)",
     np.sin(Y / 2) * np.cos(Y / 2) + np.tan(Y / 4) + np.exp(-X) + np.log(X) + np.sqrt(X)),
    ("abs(y)*sign(y) + tanh(y)", np.abs(Y) * np.sign(Y) + np.tanh(Y)),
    ("1e-3*x + .5 + 2.", 1e-3 * X + 2.5),
    ("pi*x", math.pi * X),
    ("  x\t*\n y ", X * Y),
])
def test_values_match_numpy(text, expected):
    np.testing.assert_allclose(evaluate(p(text), ENV), expected, rtol=1e-13)


def test_parameters_are_folded_to_numbers():
    node = p("-g*sin(th) - sin(th)*u/m", constants={"g": 9.81, "m": 0.486})
    assert free_names(node) == {"th", "u"}
    assert p("-0.25/m", constants={"m": 0.486}) == Num(-0.25 / 0.486)
    assert p("1/J", constants={"J": 0.00383}) == Num(1 / 0.00383)


def test_ast_is_small_immutable_and_flat():
    node = p("x + y + x*y*2")
    assert isinstance(node, Add) and len(node.terms) == 3
    assert p("x - y") == Sub(Var("x"), Var("y"))
    assert p("x**2") == Pow(Var("x"), 2) and isinstance(p("x**2").exponent, int)
    assert p("-x") == Neg(Var("x"))
    assert p("sin(x)") == Call("sin", Var("x"))
    with pytest.raises(dataclasses.FrozenInstanceError):
        node.terms = ()
    assert hash(p("x*y")) == hash(p("x*y"))
    # a long sum stays flat: no recursion trouble in evaluate / differentiate
    long = p(" + ".join(f"{i}*x*y" for i in range(1500)))
    assert isinstance(long, Add) and len(long.terms) == 1499  # 0*x*y folds away
    d = differentiate(long, "x")
    np.testing.assert_allclose(evaluate(d, ENV), sum(range(1500)) * Y)


def test_unicode_names():
    assert evaluate(p("θ**2", {"θ"}), {"θ": np.array([3.0])})[0] == 9.0


@pytest.mark.parametrize("text, fragment", [
    ("__import__('os').system('ls')", "not allowed"),
    ("__import__", "unknown name '__import__'"),
    ("open('f')", "not allowed"),
    ("x**10**10", "exponent 1e+10 is not allowed"),
    ("x**65", "exponent 65 is not allowed"),
    ("x**y", "must be a numeric constant"),
    ("x**(2*y)", "must be a numeric constant"),
])
def test_hostile_or_out_of_grammar(text, fragment):
    with pytest.raises(CertificateExpressionError, match=re.escape(fragment)):
        p(text)


@pytest.mark.parametrize("text", [
    "foo", "x(2)", "sin", "sin(x, y)", "sin()", "x +", "", "   ", "1e400", "x @ y", "x; y",
    "lambda: 1", "x.real", "x[0]", "sin(x=1)", "'x'", "x if y else 1", "x == y", "x // y",
    "x % y", "~x", "x ^ y", "1/0", "log(0)", "sqrt(-1)", "10.0**400", "0**-1", "exp(1000)",
    "x**(-65)", "2x", "x y", "(x", "x)", "Abs(x)", "e", "x**", "**x", "x**--",
])
def test_refused_with_a_clear_error(text):
    with pytest.raises(CertificateExpressionError) as info:
        p(text)
    assert isinstance(info.value, CertificateError) and isinstance(info.value, ValueError)
    assert "expression" in str(info.value)


def test_limits():
    assert p("(" * MAX_DEPTH + "x" + ")" * MAX_DEPTH) == Var("x")
    with pytest.raises(CertificateExpressionError, match="nesting deeper than 100"):
        p("(" * (MAX_DEPTH + 1) + "x" + ")" * (MAX_DEPTH + 1))
    with pytest.raises(CertificateExpressionError, match="nesting deeper than 100"):
        p("-" * 101 + "x")
    with pytest.raises(CertificateExpressionError, match="nesting deeper than 100"):
        p("sin(" * 101 + "x" + ")" * 101)
    with pytest.raises(CertificateExpressionError, match="length 20001 exceeds"):
        p("x" + " " * (MAX_LENGTH - 1) + "+")
    assert p("x**64") == Pow(Var("x"), 64) and p("x**-64") == Pow(Var("x"), -64)
    assert p("x**sin(1)") == Pow(Var("x"), math.sin(1))  # a constant exponent folds
    with pytest.raises(CertificateExpressionError, match="must be a string"):
        parse_expression(3, NAMES)


def test_known_names_only():
    with pytest.raises(CertificateExpressionError, match="unknown name 'z'; known names are"):
        p("x + z")
    assert p("pi") == Num(math.pi)


def test_never_evaluates_text(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("eval/exec/compile called")
    for name in ("eval", "exec", "compile"):
        monkeypatch.setattr(builtins, name, forbidden)
    assert evaluate(p("2*x + sin(y)"), ENV) == pytest.approx(2 * X + np.sin(Y))


def test_package_source_has_no_eval_exec_pickle_or_sympy():
    root = Path(__file__).resolve().parents[2] / "sos_sim" / "certificate"
    for path in root.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                assert node.func.id not in {"eval", "exec", "compile", "__import__"}, path
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) \
                    else [node.module or ""]
                for mod in mods:
                    assert mod.split(".")[0] not in {"sympy", "pickle", "marshal", "shelve"}, path


def test_invalid_math_gives_nan_without_warnings():
    # pytest turns warnings into errors: evaluation must stay silent
    out = evaluate(p("log(y) + sqrt(y) + 1/(y - y)"), ENV)
    assert not np.isfinite(out).all()


def test_evaluate_many_shares_and_broadcasts():
    a, b, c = evaluate_many([p("sin(x)*2"), p("sin(x)"), p("3")], ENV)
    np.testing.assert_allclose(a, 2 * b)
    assert c.shape == () and float(c) == 3.0


# --- derivatives --------------------------------------------------------------------------
def fd(text, name, h=1e-6):
    node = p(text)
    up = dict(ENV, **{name: ENV[name] + h})
    down = dict(ENV, **{name: ENV[name] - h})
    return (evaluate(node, up) - evaluate(node, down)) / (2 * h)


@pytest.mark.parametrize("text", [
    "x*y", "x/y", "x**3 - 2*x**-2", "x**0.5", "sin(x*y)", "cos(x)**2", "tan(y/4)", "exp(-x*y)",
    "log(x + 1)", "sqrt(x)", "abs(y)*y", "sign(y)*x", "tanh(x - y)", "-x*y*(x - 2*y)/(1 + x**2)",
    "x*x*x*y", "(x + y)**2 / (2 + sin(x))",
])
def test_derivative_matches_finite_differences(text):
    for name in ("x", "y"):
        exact = evaluate(differentiate(p(text), name), ENV)
        np.testing.assert_allclose(np.broadcast_to(exact, X.shape), fd(text, name),
                                   rtol=1e-6, atol=1e-6)


def test_derivative_simplifies():
    assert differentiate(p("x"), "x") == Num(1.0)
    assert differentiate(p("x*y"), "th") == Num(0.0)
    assert differentiate(p("3*x"), "x") == Num(3.0)
    assert differentiate(p("x**2"), "x") == Mul((Num(2.0), Var("x")))
    assert differentiate(p("sign(x)"), "x") == Num(0.0)
    assert differentiate(p("abs(x)"), "x") == Call("sign", Var("x"))
    assert differentiate(p("sin(y)*x"), "x") == Call("sin", Var("y"))
    assert differentiate(p("-x"), "x") == Num(-1.0)
    assert differentiate(p("x**-64"), "x") == Mul((Num(-64.0), Pow(Var("x"), -65)))
    tanh = differentiate(p("tanh(x)"), "x")
    assert to_text(tanh) == "(1.0 - (tanh(x)**2))"


EXPRS = st.recursive(
    st.sampled_from(["x", "y", "2", "0.5", "3.25"]),
    lambda inner: st.one_of(
        st.tuples(inner, st.sampled_from(["+", "-", "*"]), inner).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
        st.tuples(inner, inner).map(lambda t: f"({t[0]})/(2 + ({t[1]})**2)"),
        st.tuples(st.sampled_from(["sin", "cos", "tanh", "exp"]), inner).map(lambda t: f"{t[0]}({t[1]}/4)"),
        st.tuples(inner, st.sampled_from(["2", "3"])).map(lambda t: f"({t[0]})**{t[1]}"),
        inner.map(lambda t: f"-({t})"),
    ), max_leaves=8)


@settings(max_examples=60, deadline=None)
@given(EXPRS)
def test_property_text_round_trip_and_derivative(text):
    node = p(text)
    again = p(to_text(node))
    np.testing.assert_allclose(np.broadcast_to(evaluate(again, ENV), X.shape),
                               np.broadcast_to(evaluate(node, ENV), X.shape), rtol=1e-12,
                               atol=1e-12)
    exact = np.broadcast_to(evaluate(differentiate(node, "x"), ENV), X.shape)
    approx = fd(text, "x")
    scale = 1 + np.abs(approx).max()
    np.testing.assert_allclose(exact, approx, rtol=1e-5, atol=1e-5 * scale)
