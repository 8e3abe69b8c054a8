"""Tests of :mod:`sos_sim.exact.polynomial`: ring laws and rewriting rules as hypothesis properties,
run with Fraction and (when python-flint is installed) fmpq coefficients, plus known answers and errors.

Random polynomials are drawn as {exponent: Fraction} dictionaries and converted to the coefficient
field under test, so both fields see the same data; evaluation references are computed here directly
from the terms, independently of :meth:`ExactPolynomial.substitute`.
"""

from __future__ import annotations

import ast
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sos_sim.exact import polynomial as polymod
from sos_sim.exact.matrix import ExactMatrix
from sos_sim.exact.polynomial import ExactPolynomial

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
V = ("x", "y", "s", "c")
F = Fraction

# ====================================================================== fields and strategies


@pytest.fixture(scope="module", params=["Fraction", "fmpq"])
def field(request):
    """A converter Fraction → coefficient of the field under test."""
    if request.param == "Fraction":
        return Fraction
    flint = pytest.importorskip("flint")
    return lambda q: flint.fmpq(q.numerator, q.denominator)


rationals = st.fractions(min_value=-6, max_value=6, max_denominator=6)
exponents = st.tuples(*[st.integers(0, 3)] * len(V))
poly_data = st.dictionaries(exponents, rationals, max_size=5)
circle_t = st.fractions(min_value=-4, max_value=4, max_denominator=5)
points = st.fixed_dictionaries({n: rationals for n in V})


def make(field, data, variables=V) -> ExactPolynomial:
    return ExactPolynomial(variables, {e: field(q) for e, q in data.items()})


def evaluate(p: ExactPolynomial, point) -> Fraction:
    """Σ c·∏ v^e computed in Fractions, as an independent reference for substitution."""
    total = F(0)
    for e, c in p.terms.items():
        term = as_fraction(c)
        for name, k in zip(p.variables, e):
            term *= F(point[name]) ** k
        total += term
    return total


def as_fraction(c) -> Fraction:
    return F(int(c.numerator), int(c.denominator)) if not isinstance(c, int) else F(c)


def circle_point(t: Fraction) -> dict[str, Fraction]:
    """A rational point ((1−t²)/(1+t²), 2t/(1+t²)) on the unit circle, as values of (c, s)."""
    return {"c": (1 - t * t) / (1 + t * t), "s": 2 * t / (1 + t * t)}


def matrices(rows: int, cols: int):
    entry = st.one_of(st.just({}), poly_data)  # about half the entries zero
    return st.lists(st.lists(entry, min_size=cols, max_size=cols), min_size=rows, max_size=rows)


def make_matrix(field, grid) -> ExactMatrix:
    return ExactMatrix([[make(field, d) for d in row] for row in grid], variables=V)


def dense_product(A: ExactMatrix, B: ExactMatrix) -> list[list[ExactPolynomial]]:
    """Σ_k A[i,k]·B[k,j] entry by entry with polynomial arithmetic: the reference for ``@``."""
    zero = ExactPolynomial.zero(A.variables)
    return [[sum((A[i, k] * B[k, j] for k in range(A.shape[1])), zero) for j in range(B.shape[1])]
            for i in range(A.shape[0])]


# ====================================================================== ring properties


@SETTINGS
@given(poly_data, poly_data, poly_data)
def test_ring_axioms(field, da, db, dc):
    a, b, c = make(field, da), make(field, db), make(field, dc)
    zero, one = ExactPolynomial.zero(V), ExactPolynomial.constant(1, V)
    assert a + b == b + a
    assert a * b == b * a
    assert (a + b) + c == a + (b + c)
    assert (a * b) * c == a * (b * c)
    assert a * (b + c) == a * b + a * c
    assert a + zero == a and a * one == a and (a * zero).is_zero
    assert (a - a).is_zero and (a - a).terms == {}
    assert a - b == a + (-b) and -(-a) == a


@SETTINGS
@given(poly_data, st.integers(-5, 5), rationals)
def test_scalars_mix_on_either_side(field, da, k, q):
    a, qq = make(field, da), field(q)
    assert k * a == a * k == a * ExactPolynomial.constant(k, V)
    assert qq * a == a * qq == a * ExactPolynomial.constant(qq, V)
    assert a + k == k + a == a + ExactPolynomial.constant(k, V)
    assert qq - a == ExactPolynomial.constant(qq, V) - a
    assert a - qq == a - ExactPolynomial.constant(qq, V)
    assert all(c != 0 for c in (a * 0 + k * a).terms.values())


@SETTINGS
@given(poly_data, st.integers(0, 4))
def test_power_is_repeated_product(field, da, n):
    a = make(field, da)
    expected = ExactPolynomial.constant(1, V)
    for _ in range(n):
        expected = expected * a
    assert a ** n == expected


@SETTINGS
@given(poly_data, poly_data, st.sampled_from(V), rationals)
def test_derivative_is_a_linear_derivation(field, da, db, name, q):
    a, b = make(field, da), make(field, db)
    d = lambda p: p.derivative(name)  # noqa: E731
    assert d(a * b) == d(a) * b + a * d(b)
    assert d(a + field(q) * b) == d(a) + field(q) * d(b)
    assert d(ExactPolynomial.constant(field(q), V)).is_zero


@SETTINGS
@given(poly_data, poly_data, points, st.sets(st.sampled_from(V)))
def test_substitute_is_a_ring_homomorphism(field, da, db, point, names):
    a, b = make(field, da), make(field, db)
    values = {n: field(point[n]) for n in names}
    sub = lambda p: p.substitute(values)  # noqa: E731
    assert sub(a + b) == sub(a) + sub(b)
    assert sub(a * b) == sub(a) * sub(b)
    k = ExactPolynomial.constant(field(F(3, 7)), V)
    assert sub(k) == k
    assert sub(a).variables == V
    assert all(sub(a).degree_in(n) <= 0 for n in names)


@SETTINGS
@given(poly_data, points)
def test_full_substitution_is_evaluation(field, da, point):
    a = make(field, da)
    value = a.substitute({n: field(v) for n, v in point.items()})
    assert value.is_constant()
    assert as_fraction(value.constant_term()) == evaluate(a, point)


@SETTINGS
@given(poly_data, poly_data, rationals, circle_t, points)
def test_reduce_circle_is_the_normal_form(field, da, db, q, t, point):
    a, b = make(field, da), make(field, db)
    r = lambda p: p.reduce_circle("s", "c")  # noqa: E731
    ra = r(a)
    assert r(ra) == ra
    assert ra.degree_in("c") <= 1
    assert r(a + field(q) * b) == ra + field(q) * r(b)
    on_circle = {**point, **circle_point(t)}
    assert evaluate(ra, on_circle) == evaluate(a, on_circle)
    s, c = ExactPolynomial.variable("s", V), ExactPolynomial.variable("c", V)
    circle = s * s + c * c - 1
    assert r(circle).is_zero
    assert r(circle * a).is_zero  # the whole ideal reduces to zero
    assert r(a + circle * b) == ra  # so the normal form does not depend on the representative


@SETTINGS
@given(poly_data)
def test_over_round_trips(field, da):
    a = make(field, da)
    wide = ("z", "c", "y", "w", "s", "x")
    assert a.over(wide).over(V) == a
    assert a.over(wide).variables == wide
    assert a.over(wide).degree() == a.degree()
    assert a.over(V) is a
    narrow = tuple(n for n in V if a.degree_in(n) > 0)
    assert a.over(narrow).over(V) == a


@SETTINGS
@given(poly_data, rationals)
def test_substitute_square_matches_evaluation(field, data, v):
    even = {(2 * e[0], e[1], e[2], e[3]): q for e, q in data.items()}
    p = make(field, even)
    squared = p.substitute_square("x", "s")
    assert squared.degree_in("x") <= 0
    # x**(2k) s**m and s**(k+m) agree wherever s = x**2
    at = {"s": field(v * v)}
    assert squared.substitute(at) == p.substitute({"x": field(v), **at})


# ====================================================================== matrix properties


@SETTINGS
@given(st.integers(1, 3), st.integers(1, 3), st.integers(1, 3), st.integers(1, 3), st.data())
def test_matrix_product_laws(field, n, k, m, p, data):
    A = make_matrix(field, data.draw(matrices(n, k)))
    B = make_matrix(field, data.draw(matrices(k, m)))
    C = make_matrix(field, data.draw(matrices(m, p)))
    D = make_matrix(field, data.draw(matrices(k, m)))
    AB = A @ B
    assert AB.shape == (n, m)
    assert AB.to_lists() == dense_product(A, B)
    assert (A @ B) @ C == A @ (B @ C)
    assert AB.T == B.T @ A.T
    assert A @ (B + D) == A @ B + A @ D
    assert (A @ B - A @ D) == A @ (B - D)


@SETTINGS
@given(st.integers(1, 3), st.data(), rationals)
def test_matrix_scaling_and_symmetry(field, n, data, q):
    A = make_matrix(field, data.draw(matrices(n, n)))
    S = A + A.T
    assert S.is_symmetric()
    assert (A @ A.T).is_symmetric()
    assert field(q) * A == A * field(q) == A @ ExactMatrix.identity(n, V, field(q))
    assert (A - A).is_zero and (0 * A).is_zero
    assert A.T.T == A


# ====================================================================== known answers: polynomials

x, y, s, c = (ExactPolynomial.variable(n, V) for n in V)


def test_known_expansion_and_display():
    p = (x + F(1, 2) * y - 3) ** 2
    assert dict(p.terms) == {(2, 0, 0, 0): 1, (1, 1, 0, 0): 1, (0, 2, 0, 0): F(1, 4),
                             (1, 0, 0, 0): -6, (0, 1, 0, 0): -3, (0, 0, 0, 0): 9}
    assert str(p) == "x**2 + x*y + 1/4*y**2 - 6*x - 3*y + 9"
    assert repr(-x) == "ExactPolynomial(('x', 'y', 's', 'c'), -x)"
    assert str(ExactPolynomial.zero(V)) == "0"
    assert (x - x) * y == ExactPolynomial.zero(V)


def test_zero_coefficients_are_never_stored():
    assert ExactPolynomial(V, {(1, 0, 0, 0): F(0), (0, 1, 0, 0): 2}).terms == {(0, 1, 0, 0): 2}
    assert (x + 1 - 1).terms == x.terms
    assert (x * 0).terms == {} and ExactPolynomial.constant(F(0), V).terms == {}
    assert (2 * x).map_coefficients(lambda c: c - 2).terms == {}
    pairs = ExactPolynomial(V, [((1, 0, 0, 0), 1), ([1, 0, 0, 0], 2), ((0, 0, 0, 0), 0)])
    assert pairs.terms == {(1, 0, 0, 0): 3}


def test_accessors():
    p = 3 * x ** 3 * y - F(7, 2) * s + 5
    assert p.degree() == 4 and p.degree_in("x") == 3 and p.degree_in("c") == 0
    assert ExactPolynomial.zero(V).degree() == -1 and ExactPolynomial.zero(V).degree_in("x") == -1
    assert p.coefficient((3, 1, 0, 0)) == 3 and p.coefficient([0, 0, 1, 0]) == F(-7, 2)
    assert p.coefficient((1, 1, 1, 1)) == 0
    assert p.constant_term() == 5 and (p - 5).constant_term() == 0
    assert not p.is_constant() and ExactPolynomial.constant(F(2, 3), V).is_constant()
    assert ExactPolynomial.zero(V).is_constant() and ExactPolynomial.zero(V).is_zero
    assert p.max_abs_coefficient() == 5 and (p - 5).max_abs_coefficient() == F(7, 2)
    assert ExactPolynomial.zero(V).max_abs_coefficient() == 0
    assert p.variables == V
    assert hash(p) == hash(3 * x ** 3 * y - F(7, 2) * s + 5) and len({p, p + 0, x}) == 2


def test_known_derivative_and_substitution():
    p = x ** 3 * y + 2 * y * s
    assert p.derivative("x") == 3 * x ** 2 * y
    assert p.derivative("y") == x ** 3 + 2 * s
    assert p.derivative("c").is_zero
    assert p.substitute({"x": 2}) == 8 * y + 2 * y * s
    assert p.substitute({"x": F(1, 2), "y": 4, "s": -1}) == ExactPolynomial.constant(F(-15, 2), V)
    assert (x ** 5).substitute({"x": F(-2, 3)}) == ExactPolynomial.constant(F(-32, 243), V)
    assert p.substitute({}) is p


def test_known_substitute_square():
    p = x ** 4 * y + 3 * x ** 2 + 1 + s
    assert p.substitute_square("x", "s") == s ** 2 * y + 4 * s + 1
    with pytest.raises(ValueError, match="odd power 3"):
        (x ** 3 + x ** 2).substitute_square("x", "s")
    with pytest.raises(ValueError, match="two different"):
        p.substitute_square("x", "x")
    with pytest.raises(ValueError, match="'t'"):
        p.substitute_square("x", "t")


def test_known_reduce_circle():
    r = lambda p: p.reduce_circle("s", "c")  # noqa: E731
    assert r(c ** 2) == 1 - s ** 2
    assert r(c ** 3) == c - s ** 2 * c
    assert r(c ** 4) == 1 - 2 * s ** 2 + s ** 4
    assert r(x * s * c ** 5) == x * s * c * (1 - s ** 2) ** 2
    assert r(c + s ** 7) == c + s ** 7
    assert r(s ** 2 + c ** 2) == ExactPolynomial.constant(1, V)
    with pytest.raises(ValueError, match="two different"):
        c.reduce_circle("c", "c")
    with pytest.raises(ValueError, match="'q'"):
        c.reduce_circle("s", "q")


def test_reduce_circle_of_a_large_polynomial():
    p = (s + c + x + y + F(1, 3)) ** 6  # 210 terms, c-degree up to 6
    assert len(p.terms) == 210
    reduced = p.reduce_circle("s", "c")
    assert reduced.degree_in("c") == 1
    for t in (F(0), F(1, 2), F(-3, 7), F(5)):
        point = {"x": F(2, 3), "y": F(-1, 5), **circle_point(t)}
        assert evaluate(reduced, point) == evaluate(p, point)


def test_over_known_and_errors():
    p = x * y + 1
    q = p.over(("y", "x"))
    assert q.variables == ("y", "x") and q.terms == {(1, 1): 1, (0, 0): 1}
    assert p.over(("x", "y")).terms == {(1, 1): 1, (0, 0): 1}
    with pytest.raises(ValueError, match=r"depends on \['y'\]"):
        p.over(("x", "s"))
    with pytest.raises(ValueError, match="repeat"):
        p.over(("x", "y", "x"))


def test_operands_must_share_the_variables():
    other = ExactPolynomial.variable("x", ("x", "y"))
    for op in (lambda a, b: a + b, lambda a, b: a - b, lambda a, b: a * b):
        with pytest.raises(ValueError, match="different variables"):
            op(x, other)
    assert x != other and x == other.over(V)


def test_inexact_and_invalid_inputs_are_refused():
    with pytest.raises(TypeError, match="inexact"):
        ExactPolynomial(V, {(1, 0, 0, 0): 0.5})
    with pytest.raises(TypeError, match="inexact"):
        x * 0.5
    with pytest.raises(TypeError, match="inexact"):
        x + np.float64(1.0)
    with pytest.raises(TypeError, match="inexact"):
        x.substitute({"x": 0.25})
    with pytest.raises(TypeError, match="not a coefficient"):
        x * "2"
    with pytest.raises(ValueError, match="non-negative"):
        x ** -1
    with pytest.raises(ValueError, match="3 entries"):
        ExactPolynomial(V, {(1, 0, 0): 1})
    with pytest.raises(ValueError, match="negative"):
        ExactPolynomial(V, {(1, -1, 0, 0): 1})
    with pytest.raises(TypeError, match="integers"):
        ExactPolynomial(V, {(1.5, 0, 0, 0): 1})
    with pytest.raises(ValueError, match="'z'"):
        ExactPolynomial.variable("z", V)
    with pytest.raises(ValueError, match="'z'"):
        x.degree_in("z")
    with pytest.raises(ValueError, match=r"\['z'\]"):
        x.substitute({"z": 1})
    with pytest.raises(TypeError, match="not a coefficient"):
        ExactPolynomial(V, {(0, 0, 0, 0): None})
    with pytest.raises(TypeError, match="string"):
        ExactPolynomial.zero("xy")
    with pytest.raises(AttributeError, match="immutable"):
        x.variables = ("a",)
    with pytest.raises(TypeError):
        x.terms[(0, 0, 0, 0)] = 1


def test_integer_coefficients_stay_exact_integers():
    big = ExactPolynomial(V, {(1, 0, 0, 0): np.int64(2 ** 40)})
    sq = big * big
    assert sq.terms == {(2, 0, 0, 0): 2 ** 80} and type(sq.coefficient((2, 0, 0, 0))) is int
    assert type(ExactPolynomial.constant(True, V).constant_term()) is int


def test_fmpq_coefficients_keep_their_type():
    flint = pytest.importorskip("flint")
    q = flint.fmpq(1, 3)
    p = (q * x + 1) ** 3 - 1
    assert all(type(v) is flint.fmpq for v in p.terms.values())
    assert p.coefficient((1, 0, 0, 0)) == 1 and p.coefficient((3, 0, 0, 0)) == flint.fmpq(1, 27)
    assert str(q * x - q) == "1/3*x - 1/3"


def test_exponents_too_large_to_pack_are_still_exact():
    huge = 2 ** 31
    a = ExactPolynomial(V, {(huge, 0, 0, 0): 1, (0, 1, 0, 0): 1})
    b = ExactPolynomial(V, {(huge, 0, 0, 0): F(1, 2)})
    assert (a * b).terms == {(2 * huge, 0, 0, 0): F(1, 2), (huge, 1, 0, 0): F(1, 2)}
    A, B = ExactMatrix([[a, x]]), ExactMatrix([[b], [y]])
    assert (A @ B)[0, 0] == a * b + x * y
    wider = ExactPolynomial(V, {(2 ** 33, 0, 0, 0): 1})
    assert (wider * x).terms == {(2 ** 33 + 1, 0, 0, 0): 1}


def test_module_does_not_import_sympy():
    tree = ast.parse(Path(polymod.__file__).read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not any(m.split(".")[0] == "sympy" for m in imported)


# ====================================================================== known answers: matrices


def test_known_product_transpose_and_blocks():
    A = ExactMatrix([[x, ExactPolynomial.constant(1, V)], [ExactPolynomial.zero(V), y]])
    B = ExactMatrix([[y, ExactPolynomial.zero(V)], [x, s]])
    assert (A @ B).to_lists() == [[x * y + x, s], [x * y, y * s]]
    assert A.T.to_lists() == [[x, ExactPolynomial.zero(V)], [ExactPolynomial.constant(1, V), y]]
    assert A.shape == (2, 2) and A[0, 1] == ExactPolynomial.constant(1, V) and A[1, 0].is_zero
    assert A[-1, -1] == y
    K = ExactMatrix.bmat([[A, None], [None, B]])
    assert K.shape == (4, 4) and K[3, 3] == s and K[3, 2] == x and K[1, 1] == y
    assert K[2, 3].is_zero and K[0, 2].is_zero
    one, zero = ExactPolynomial.constant(1, V), ExactPolynomial.zero(V)
    assert K.block([0, 3], [1, 2]).to_lists() == [[one, zero], [zero, x]]
    col = ExactMatrix.bmat([[A], [B]])
    assert col.shape == (4, 2) and col[3, 1] == s
    assert 2 * A == A * 2 == A + A and x * A == A * x == ExactMatrix([[x * x, x], [x * 0, x * y]])
    assert (-A)[0, 0] == -x and (A - A).is_zero


def test_bmat_errors():
    A = ExactMatrix.zeros(2, 2, V)
    B = ExactMatrix.zeros(3, 2, V)
    with pytest.raises(ValueError, match="3 rows"):
        ExactMatrix.bmat([[A, B]])
    with pytest.raises(ValueError, match="all its blocks are None"):
        ExactMatrix.bmat([[A, None], [None, None]])
    with pytest.raises(ValueError, match="same number"):
        ExactMatrix.bmat([[A, A], [A]])
    with pytest.raises(ValueError, match="over"):
        ExactMatrix.bmat([[A, ExactMatrix.zeros(2, 2, ("x",))]])


def test_from_terms_sums_and_cancels():
    terms = [((1, 0, 0, 0), [[1, 2], [0, 0]]),
             ((0, 0, 0, 0), [[0, 0], [0, 3]]),
             ((1, 0, 0, 0), [[-1, 0], [0, 0]])]
    M = ExactMatrix.from_terms(V, (2, 2), terms)
    assert M.to_lists() == [[ExactPolynomial.zero(V), 2 * x], [ExactPolynomial.zero(V), 3 + 0 * x]]
    assert list(M.nonzero_entries()) == [(0, 1, 2 * x), (1, 1, ExactPolynomial.constant(3, V))]
    arr = ExactMatrix.from_terms(V, (1, 2), [((0, 1, 0, 0), np.array([[0.5, 0.25]]))], convert=F)
    assert arr.to_lists() == [[F(1, 2) * y, F(1, 4) * y]]
    with pytest.raises(ValueError, match="term 0 are not 2 x 2"):
        ExactMatrix.from_terms(V, (2, 2), [((0, 0, 0, 0), [[1, 2]])])
    with pytest.raises(TypeError, match="inexact"):
        ExactMatrix.from_terms(V, (1, 1), [((0, 0, 0, 0), [[0.5]])])
    assert ExactMatrix.from_terms(V, (2, 3), []) == ExactMatrix.zeros(2, 3, V)


def test_constant_matrices():
    M = ExactMatrix.from_constants([[0.5, 0], [0, -2]], V, convert=F)
    assert M.is_constant() and M.constant_value() == [[F(1, 2), 0], [0, -2]]
    assert M.constant_value(zero=F(0))[0][1] == F(0)
    assert ExactMatrix.from_constants(np.array([[1, 2], [3, 4]]), V).constant_value() == [[1, 2], [3, 4]]
    big = ExactMatrix.from_constants(np.array([[2 ** 40]], dtype=np.int64), V)
    assert (big @ big).constant_value() == [[2 ** 80]]
    with pytest.raises(TypeError, match="inexact"):
        ExactMatrix.from_constants([[0.5]], V)
    with pytest.raises(TypeError, match="2-D"):
        ExactMatrix.from_constants([1, 2], V)
    with pytest.raises(ValueError, match="row 1"):
        ExactMatrix.from_constants([[1, 2], [3]], V)
    P = M + ExactMatrix([[x, x * 0], [x * 0, x * 0]])
    assert not P.is_constant()
    with pytest.raises(ValueError, match=r"entry \(0, 0\)"):
        P.constant_value()
    I3 = ExactMatrix.identity(3, V, scale=F(1, 3))
    assert I3.constant_value() == [[F(1, 3), 0, 0], [0, F(1, 3), 0], [0, 0, F(1, 3)]]
    assert ExactMatrix.identity(2, V, scale=0).is_zero and ExactMatrix.zeros(0, 0, V).shape == (0, 0)


def test_matrix_queries_and_entrywise_maps():
    M = ExactMatrix([[x ** 2 * c, y], [y, c ** 3 - 2]])
    assert M.is_symmetric() and not ExactMatrix([[x, y], [x, y]]).is_symmetric()
    assert not ExactMatrix.zeros(2, 3, V).is_symmetric()
    assert M.variables_used() == {"x", "y", "c"} and ExactMatrix.zeros(2, 2, V).variables_used() == set()
    assert M.degree_in("c") == 3 and M.degree_in("s") == 0
    assert ExactMatrix.zeros(1, 1, V).degree_in("x") == -1
    assert M.max_abs_coefficient() == 2
    assert M.derivative("y").to_lists() == [[x * 0, x ** 0], [x ** 0, x * 0]]
    assert M.substitute({"x": 3, "y": 0})[0, 0] == 9 * c and M.substitute({"y": 0})[0, 1].is_zero
    assert M.reduce_circle("s", "c")[1, 1] == c - s ** 2 * c - 2
    shifted = M.map(lambda p: p + 1)
    assert shifted[0, 1] == y + 1 and shifted.shape == (2, 2)
    assert M.map(lambda p: p.over(V + ("t",))).variables == V + ("t",)
    wide = M.over(V + ("t",))
    assert wide.variables == V + ("t",) and wide.over(V) == M
    with pytest.raises(ValueError, match="'z'"):
        M.degree_in("z")
    with pytest.raises(ValueError, match=r"\['z'\]"):
        M.substitute({"z": 1})


def test_matrix_errors():
    A, B = ExactMatrix.zeros(2, 3, V), ExactMatrix.zeros(2, 2, V)
    with pytest.raises(ValueError, match="shapes"):
        A @ A
    with pytest.raises(ValueError, match="shapes"):
        A + B
    with pytest.raises(ValueError, match="different variables"):
        B + ExactMatrix.zeros(2, 2, ("x",))
    with pytest.raises(ValueError, match="row 1"):
        ExactMatrix([[x, y], [x]])
    with pytest.raises(TypeError, match="not an ExactPolynomial"):
        ExactMatrix([[x, 1]])
    with pytest.raises(ValueError, match=r"entry \(0, 1\)"):
        ExactMatrix([[x, ExactPolynomial.variable("x", ("x",))]])
    with pytest.raises(ValueError, match="variables given"):
        ExactMatrix([])
    with pytest.raises(IndexError, match="out of range"):
        B[2, 0]
    with pytest.raises(IndexError, match="out of range"):
        B.block([0, 5], [0])
    with pytest.raises(TypeError, match="inexact"):
        B * 0.5
    with pytest.raises(AttributeError, match="immutable"):
        B.shape = (1, 1)
