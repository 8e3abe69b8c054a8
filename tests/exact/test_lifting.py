"""Certificate expressions as exact lifted polynomials: conversion, chain rule, derivative trees."""

from fractions import Fraction

import pytest

from sos_sim.certificate import parse_expression
from sos_sim.exact.intervals import enclose
from sos_sim.exact.lifting import (LiftedRing, NotPolynomial, derivative_node, trig_arguments)
from sos_sim.exact.rational import rational

NAMES = ["x", "th", "u"]


def parse(text):
    return parse_expression(text, NAMES)


@pytest.fixture
def ring():
    return LiftedRing(NAMES, {"th"})


def test_trig_arguments_found_in_nested_trees():
    nodes = [parse("x*sin(th) + u**2"), parse("cos(th)/(1 + x**2)")]
    assert trig_arguments(nodes) == {"th"}


def test_polynomial_takes_floats_at_their_exact_value(ring):
    P = ring.polynomial(parse("0.1*x**2 - 3"))
    assert P.coefficient((2, 0, 0, 0, 0)) == rational(0.1)
    assert rational(0.1) != rational("0.1")  # the binary value, not the decimal text
    assert P.coefficient((0, 0, 0, 0, 0)) == -3


def test_lifted_trig_and_constant_division(ring):
    P = ring.polynomial(parse("-9.81*sin(th) - sin(th)*u/0.5"))
    s = ring.variables.index("sin(th)")
    u = ring.variables.index("u")
    e = [0] * len(ring.variables)
    e[s] = 1
    assert P.coefficient(tuple(e)) == rational(-9.81)
    e[u] = 1
    assert P.coefficient(tuple(e)) == -2


@pytest.mark.parametrize("text", ["abs(x)", "x/(1 + x)", "sqrt(x)", "exp(u)", "sin(x*th)",
                                  "x**0.5"])
def test_non_polynomials_are_refused(ring, text):
    with pytest.raises(NotPolynomial):
        ring.polynomial(parse(text))


def test_chain_rule_through_sin_and_cos(ring):
    P = ring.polynomial(parse("th*sin(th) + cos(th)**2"))
    d = ring.derivative(P, "th")
    want = ring.polynomial(parse("sin(th) + th*cos(th) - 2*cos(th)*sin(th)"))
    assert d == want


def test_reduce_uses_the_circle(ring):
    P = ring.polynomial(parse("sin(th)**2 + cos(th)**2 - 1"))
    assert not P.is_zero
    assert ring.reduce(P).is_zero


def test_derivative_node_keeps_constants_exact():
    node = parse("0.1*x**3")
    d = derivative_node(node, "x")
    lo, hi = enclose(d, {"x": (1.0, 1.0)})
    exact = 3 * Fraction(0.1)
    assert lo <= exact <= hi
    assert hi - lo < Fraction(1, 10**25)


def test_derivative_node_of_sign_term_is_tight_after_splitting():
    d = derivative_node(parse("x**2*sign(x)"), "x")
    lo, hi = enclose(d, {"x": (-2.0, 2.0)})
    assert lo >= 0 and abs(float(hi) - 4.0) < 1e-12


@pytest.mark.parametrize("text, jumps", [
    ("x**2*sign(x)", []),            # C¹: the RC ladder's nonlinearity
    ("x*sign(x) + u", []),           # |x|: continuous
    ("5*sign(x)", ["x"]),
    ("sign(x)*u", ["x"]),            # jumps wherever u != 0
    ("sign(x + u)*(x + u)", ["Add(terms=(Var(name='x'), Var(name='u')))"]),  # not handled
    ("tanh(x) + abs(u)", []),
])
def test_sign_jumps(ring, text, jumps):
    from sos_sim.exact.lifting import sign_jumps

    assert sign_jumps(parse(text), ring) == jumps
