"""Odd-degree terms with free coefficients: accepted when the decision variables can make them
vanish (the coefficient equations then force them to zero), refused only when a constant
coefficient of odd top degree leaves no even degree to reach."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from sos_sim.sos import DegreeError, SemialgebraicSet, SOSProgram
from sos_sim.sos.basis import admissible_degree, sos_support

x, y = sp.symbols("x y")
ODD_FIXED = r"degree 3 is odd, so it cannot be a sum of squares \(odd leading term x\^3"


def cubic_coefficient(res, q) -> float:
    return res.value(q.diff(x).diff(x).diff(x)) / 6


# ---------------------------------------------------------------------- the degree rule
@pytest.mark.parametrize("degrees, fixed, expected", [
    ([0, 2, 3], [True, True, False], 2),  # t*x³ + x² + 1
    ([0, 2, 3], [True, False, True], None),  # x³ + t*x² + 1
    ([0, 3, 4], [True, True, False], 4),  # x³ + t*x⁴ + 1: the free quartic can dominate
    ([0, 3, 5], [True, True, False], None),  # x³ + t*x⁵ + 1: no even degree at or above 3
    ([1, 3], [False, False], -1),  # t*x + s*x³: only the zero polynomial
    ([], [], -1),
])
def test_admissible_degree(degrees, fixed, expected):
    assert admissible_degree(np.array(degrees, dtype=int), np.array(fixed, dtype=bool)) == expected


def test_sos_support_drops_only_free_terms_above_the_even_top():
    exps = np.array([[0, 0], [2, 0], [0, 2], [3, 0], [2, 1]])
    fixed = np.array([True, True, False, False, False])
    assert sos_support(exps, fixed).tolist() == [True, True, True, False, False]
    # nothing can be SOS (a constant x³ on top): the support is kept as it is
    assert sos_support(exps[[0, 3]], np.array([True, True])).tolist() == [True, True]


# ---------------------------------------------------------------------- scalar SOS
@pytest.mark.solver
def test_free_cubic_coefficient_is_forced_to_zero():
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    con = prog.add_sos(t * x**3 + x**2 + 1)
    assert con.basis.labels() == ["1", "x"]
    res = prog.solve()
    assert res.solved and abs(res.value(t)) < 1e-8


@pytest.mark.solver
def test_free_cubic_polynomial_loses_its_cubic_term():
    prog = SOSProgram([x])
    q = prog.new_polynomial("q", degree=3)
    prog.add_sos(q + x**2 + 1)
    res = prog.solve()
    assert res.solved and abs(cubic_coefficient(res, q)) < 1e-8


@pytest.mark.solver
def test_a_constant_part_is_cancelled_by_the_decision_part():
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    prog.add_sos((1 + t) * x**3 + x**2 + 1)
    res = prog.solve()
    assert res.solved and res.value(t) == pytest.approx(-1.0, abs=1e-8)


@pytest.mark.solver
def test_a_free_even_term_above_can_dominate_a_constant_odd_one():
    # t x⁴ + x³ + 1 >= 0 iff t >= 3 / 4^(4/3) (the minimum is at x = -4^(1/3))
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    prog.add_sos(x**3 + t * x**4 + 1)
    prog.minimize(t)
    res = prog.solve()
    assert res.solved and res.value(t) == pytest.approx(3 / 4 ** (4 / 3), abs=1e-6)


@pytest.mark.solver
def test_only_free_odd_terms_means_zero():
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    con = prog.add_sos(t * x)
    assert con.gram.k == 0
    prog.maximize(t)
    res = prog.solve()
    assert res.solved and abs(res.value(t)) < 1e-9


@pytest.mark.parametrize("build", [
    lambda p, t: x**3 + t * x**2 + 1,
    lambda p, t: x**3 + t * x**5 + 1,
    lambda p, t: x**3 + y**2 + t,
], ids=["free square below", "free odd term above", "free constant"])
def test_a_constant_odd_top_term_is_still_refused(build):
    prog = SOSProgram([x, y])
    t = prog.new_scalar("t")
    with pytest.raises(DegreeError, match=ODD_FIXED):
        prog.add_sos(build(prog, t))
    assert prog.sos_constraints == [] and prog.psd_blocks == []


def test_refusal_names_the_free_terms_above():
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    with pytest.raises(DegreeError, match="constant coefficient and every term above it has odd degree"):
        prog.add_sos(x**3 + t * x**5 + 1)


def test_the_newton_step_ignores_the_free_odd_terms():
    # supp {1, x⁴} plus a free y⁵: without trimming, the y-candidates would pass the Newton test
    prog = SOSProgram([x, y])
    s = prog.new_scalar("s")
    con = prog.add_sos(x**4 + 1 + s * y**5)
    assert con.basis.labels() == ["1", "x", "x^2"]
    assert con.basis.choice["candidates"] == 3 and con.basis.choice["diagonal_removed"] == 0


# ---------------------------------------------------------------------- matrices
@pytest.mark.solver
@pytest.mark.parametrize("fixed, free", [
    ([[1 + x**2, 0], [0, 1 + x**2]], [[0, x**3], [x**3, 0]]),
    ([[1 + x**2, x], [x, 1 + x**2]], [[0, x**3], [x**3, 0]]),  # det (1+x²)² − x² > 0
    ([[1 + x**2, 0], [0, 1]], [[x**3, 0], [0, 0]]),
], ids=["free off-diagonal", "fixed plus free off-diagonal", "free diagonal"])
def test_matrix_with_free_odd_terms(fixed, free):
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    con = prog.add_sos_matrix(sp.Matrix(fixed) + t * sp.Matrix(free))
    assert max(e.sum() for e in con.basis.exponents) == 1
    res = prog.solve()
    assert res.solved and abs(res.value(t)) < 1e-8


def test_matrix_with_a_constant_odd_top_term_is_refused():
    prog = SOSProgram([x])
    with pytest.raises(DegreeError, match=ODD_FIXED):
        prog.add_sos_matrix(sp.Matrix([[1 + x**2, x**3], [x**3, 1 + x**2]]))


# ---------------------------------------------------------------------- on K (Putinar)
@pytest.mark.solver
def test_putinar_remainder_drops_free_odd_terms():
    # σ1 is a constant (multiplier_degree=0), so s*x³y² stays on top of σ0's remainder: free and odd
    prog = SOSProgram([x, y])
    s = prog.new_scalar("s")
    con = prog.add_sos(x**4 + y**2 + 1 + s * x**3 * y**2, on=SemialgebraicSet([1 - x**2 - y**2]),
                       multiplier_degree=0)
    assert con.basis.labels() == ["1", "y", "x", "x^2"]
    res = prog.solve()
    assert res.solved and abs(res.value(s)) < 1e-8


@pytest.mark.solver
def test_putinar_accepts_an_odd_polynomial():
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    prog.add_sos(t * x**3 + x**2 + 1, on=SemialgebraicSet([x]))  # >= 0 on x >= 0 iff t >= 0
    prog.minimize(t)
    res = prog.solve()
    assert res.solved and abs(res.value(t)) < 1e-6


# ---------------------------------------------------------------------- property
def _square_sum(coefs: list[list[float]]):
    """Σ (a polynomial of degree <= 2)² + (1 + x² + y²)^m: SOS with a positive definite Gram
    matrix (strictly feasible, so the solver's accuracy is not what is tested), degree 2m."""
    mons = [sp.Integer(1), x, y, x * y, x**2, y**2]
    squares = sp.expand(sum(sum(c * m for c, m in zip(row, mons)) ** 2 for row in coefs))
    m = max(1, sp.Poly(squares, x, y).total_degree() // 2)
    return sp.expand(squares + (1 + x**2 + y**2) ** m)


@pytest.mark.solver
@settings(max_examples=15, deadline=None)
@given(
    coefs=st.lists(st.lists(st.integers(-4, 4).map(lambda v: v / 2), min_size=3, max_size=6),
                   min_size=1, max_size=3),
    extra=st.integers(0, 1),
    split=st.integers(0, 7),
)
def test_adding_a_free_odd_term_keeps_an_sos_polynomial_feasible(coefs, extra, split):
    base = _square_sum(coefs)
    k = sp.Poly(base, x, y).total_degree() + 1 + 2 * extra  # odd, above the even degree
    a = min(split, k)
    plain = SOSProgram([x, y])
    plain_con = plain.add_sos(base)
    prog = SOSProgram([x, y])
    s = prog.new_scalar("s")
    con = prog.add_sos(base + s * x**a * y ** (k - a))
    assert con.basis.labels() == plain_con.basis.labels()
    res = prog.solve()
    assert res.solved and abs(res.value(s)) < 1e-7
