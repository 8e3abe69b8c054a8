"""Tests of ``from_sympy`` / ``to_sympy``: round trips, agreement with sympy and error reporting."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sos_sim.poly import (
    NotPolynomialError,
    Polynomial,
    PolynomialError,
    PolynomialMatrix,
    ShapeError,
    VariableError,
    from_sympy,
    to_sympy,
)

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
NAMES = ("x", "y", "z")
x, y, z = sp.symbols("x y z")

coefficients = st.one_of(
    st.integers(-5, 5).map(float),
    st.integers(-5000, 5000).map(lambda n: n / 1000),
    st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False),  # arbitrary doubles
)


@st.composite
def polys(draw, shape=None, max_terms: int = 4):
    n = draw(st.integers(1, 3))
    vs = tuple(draw(st.permutations(NAMES))[:n])
    t = draw(st.integers(0, max_terms))
    exps = draw(arrays(np.int64, (t, n), elements=st.integers(0, 4)))
    if shape is None:
        return Polynomial(vs, exps, draw(arrays(np.float64, (t,), elements=coefficients)))
    if shape == "any":
        shape = (draw(st.integers(1, 3)), draw(st.integers(1, 3)))
    coefs = draw(arrays(np.float64, (t,) + shape, elements=coefficients))
    return PolynomialMatrix(vs, exps, coefs)


def same(p: PolynomialMatrix, q: PolynomialMatrix) -> bool:
    """Exact equality of two canonical polynomials (same variables, terms and coefficients)."""
    return (
        type(p) is type(q)
        and p.variables == q.variables
        and p.shape == q.shape
        and np.array_equal(p.exponents, q.exponents)
        and np.array_equal(p.coefficients, q.coefficients)
    )


def sympy_terms(expr, gens) -> dict:
    expr = sp.expand(expr)
    if expr == 0:
        return {}
    return {k: float(v) for k, v in sp.Poly(expr, *gens).as_dict().items()}


def poly_terms(p, coefs=None) -> dict:
    coefs = p.coefficients if coefs is None else coefs
    return {tuple(int(e) for e in row): float(c) for row, c in zip(p.exponents, coefs) if c != 0}


# =========================================================================== round trips
@given(p=polys())
@SETTINGS
def test_round_trip_scalar(p):
    expr = to_sympy(p)
    assert isinstance(expr, sp.Expr)
    assert expr.free_symbols <= {sp.Symbol(v) for v in p.variables}
    back = from_sympy(expr, p.variables)
    assert same(back, p)
    # to_sympy is the polynomial sympy sees: same terms, same coefficients (exactly)
    gens = [sp.Symbol(v) for v in p.variables]
    assert sympy_terms(expr, gens) == poly_terms(p)


@given(p=polys(shape="any", max_terms=3))
@SETTINGS
def test_round_trip_matrix(p):
    mat = to_sympy(p)
    assert isinstance(mat, sp.MatrixBase) and mat.shape == p.shape
    back = from_sympy(mat, p.variables)
    assert same(back, p)
    gens = [sp.Symbol(v) for v in p.variables]
    for i in range(p.shape[0]):
        for j in range(p.shape[1]):
            assert sympy_terms(mat[i, j], gens) == poly_terms(p, p.coefficients[:, i, j])
    # numpy object arrays and nested lists of sympy entries are matrices too
    assert same(from_sympy(np.array(mat.tolist(), dtype=object), p.variables), p)
    assert same(from_sympy(mat.tolist(), p.variables), p)


@given(p=polys(), data=st.data())
@SETTINGS
def test_round_trip_with_custom_symbols(p, data):
    symbols = [sp.Symbol(f"s_{v}", real=True) for v in p.variables]
    expr = to_sympy(p, symbols)
    assert expr.free_symbols <= set(symbols)
    back = from_sympy(expr, symbols)
    assert back.variables == tuple(s.name for s in symbols)
    np.testing.assert_array_equal(back.exponents, p.exponents)
    np.testing.assert_array_equal(back.coefficients, p.coefficients)
    # declaring more variables, in another order, gives the same polynomial over them
    more = tuple(data.draw(st.permutations(list(p.variables) + ["w"])))
    wider = from_sympy(to_sympy(p), more)
    assert same(wider, p.with_variables(more))


@given(p=polys(), q=polys())
@SETTINGS
def test_to_sympy_commutes_with_arithmetic(p, q):
    gens = sorted({sp.Symbol(v) for v in p.variables + q.variables}, key=str)
    for ours, theirs in [
        (p + q, to_sympy(p) + to_sympy(q)),
        (p - q, to_sympy(p) - to_sympy(q)),
        (p * q, to_sympy(p) * to_sympy(q)),
    ]:
        got, want = sympy_terms(to_sympy(ours), gens), sympy_terms(theirs, gens)
        scale = 1.0 + max((abs(v) for v in want.values()), default=0.0)
        for key in set(got) | set(want):
            assert got.get(key, 0.0) == pytest.approx(want.get(key, 0.0), abs=1e-12 * scale)


# =========================================================================== from_sympy
def test_from_sympy_known_expressions():
    p = from_sympy(3 * x**2 * y - sp.Rational(1, 2), ["x", "y"])
    assert isinstance(p, Polynomial)
    assert p.variables == ("x", "y")
    assert p.exponents.tolist() == [[0, 0], [2, 1]]
    assert p.coefficients.tolist() == [-0.5, 3.0]
    # unexpanded products, rational and irrational numeric coefficients
    q = from_sympy((x + 1) ** 2 * sp.sqrt(2) + sp.pi * y, [x, y])
    assert poly_terms(q) == pytest.approx(
        {(2, 0): 2**0.5, (1, 0): 2 * 2**0.5, (0, 0): 2**0.5, (0, 1): np.pi}
    )
    # the variables' order decides the columns
    r = from_sympy(x * y**2, ["y", "x"])
    assert r.exponents.tolist() == [[2, 1]]


@pytest.mark.parametrize(
    "value,expected",
    [(0, 0), (0.0, 0), (sp.Integer(0), 0), (3, 3.0), (-2.5, -2.5), (np.int64(4), 4.0),
     (np.float32(0.5), 0.5), (sp.Rational(1, 4), 0.25), (sp.Float("1e-300"), 1e-300)],
)
def test_from_sympy_numbers(value, expected):
    p = from_sympy(value, ["x"])
    assert isinstance(p, Polynomial) and p.variables == ("x",)
    if expected == 0:
        assert p.n_terms == 0
    else:
        assert p.exponents.tolist() == [[0]] and p.coefficients.tolist() == [expected]
    assert from_sympy(value, []).variables == ()


def test_from_sympy_matrices():
    m = from_sympy(sp.Matrix([[x, 0], [1, x * y]]), ["x", "y"])
    assert isinstance(m, PolynomialMatrix) and m.shape == (2, 2)
    assert to_sympy(m) == sp.Matrix([[x, 0], [1, x * y]])
    zero = from_sympy(sp.zeros(2, 3), ["x"])
    assert zero.shape == (2, 3) and zero.n_terms == 0
    col = from_sympy(np.array([x, 1], dtype=object), ["x"])
    assert col.shape == (2, 1)
    nums = from_sympy([[1, 2.5], [0, -1]], ["x"])
    np.testing.assert_array_equal(nums.coefficients, [[[1.0, 2.5], [0.0, -1.0]]])
    with pytest.raises(ShapeError):
        from_sympy([[x], [x, 1]], ["x"])
    with pytest.raises(ShapeError):
        from_sympy([[x], 3], ["x"])
    with pytest.raises(ShapeError):
        from_sympy(np.zeros((2, 2, 2)), ["x"])


def test_symbol_with_other_assumptions_is_the_declared_variable():
    xr = sp.Symbol("x", real=True)
    p = from_sympy(xr**2 + 1, ["x"])
    assert p.exponents.tolist() == [[0], [2]]
    q = from_sympy(x**2 + xr, [xr])
    assert q.exponents.tolist() == [[1], [2]]


def test_integral_float_powers_are_accepted():
    p = from_sympy(x**2.0 + 1, ["x"])
    assert p.exponents.tolist() == [[0], [2]]
    with pytest.raises(NotPolynomialError, match=r"x\*\*2\.5"):
        from_sympy(x**2.5, ["x"])


# =========================================================================== errors
def test_non_polynomial_term_is_named():
    with pytest.raises(NotPolynomialError, match=r"sin\(x\)"):
        from_sympy(sp.sin(x) + x**2, ["x"])
    with pytest.raises(NotPolynomialError, match=r"1/x"):
        from_sympy(x + 1 / x, ["x"])
    with pytest.raises(NotPolynomialError, match=r"sqrt\(x\)"):
        from_sympy(sp.sqrt(x), ["x"])
    with pytest.raises(NotPolynomialError, match=r"exp\(y\)"):
        from_sympy(sp.exp(y) * x, ["x", "y"])
    with pytest.raises(NotPolynomialError, match=r"entry \(1, 0\).*cos\(x\)"):
        from_sympy(sp.Matrix([[x], [sp.cos(x)]]), ["x"])


def test_undeclared_symbol_is_named():
    with pytest.raises(VariableError, match=r"\['y'\]"):
        from_sympy(x + y, ["x"])
    with pytest.raises(VariableError, match="'w'"):
        from_sympy(x * sp.Symbol("w") + 1, ["x", "y"])
    with pytest.raises(VariableError, match=r"sin\(y\)|\['y'\]"):
        from_sympy(x * sp.sin(y), ["x"])
    with pytest.raises(VariableError, match="'x'"):
        from_sympy(x + 1, [])
    with pytest.raises(VariableError, match=r"entry \(0, 1\)"):
        from_sympy(sp.Matrix([[x, z]]), ["x"])


def test_strings_are_refused():
    with pytest.raises(NotPolynomialError, match="whitelist"):
        from_sympy("x**2", ["x"])
    # strings inside matrices must not reach sympify either
    with pytest.raises(NotPolynomialError, match="str"):
        from_sympy([["x", 1]], ["x"])
    with pytest.raises(NotPolynomialError, match="str"):
        from_sympy(np.array([["x"]]), ["x"])
    with pytest.raises(NotPolynomialError, match="str"):
        from_sympy([["__import__('os')"]], ["x"])
    # a bare string of variables is not a list of one-letter names
    with pytest.raises(VariableError, match="string"):
        from_sympy(x, "x")
    with pytest.raises(VariableError, match="string"):
        to_sympy(Polynomial.variable("x"), "x")
    with pytest.raises(VariableError):
        from_sympy(x, [1])


def test_other_bad_inputs():
    with pytest.raises(NotPolynomialError, match="bool"):
        from_sympy(True, ["x"])
    with pytest.raises(NotPolynomialError, match="list"):
        from_sympy([x, 1], ["x"])  # a flat list is not a matrix
    with pytest.raises(NotPolynomialError, match="not a real number"):
        from_sympy(sp.I * x + 1, ["x"])
    with pytest.raises(VariableError, match="duplicate"):
        from_sympy(x, ["x", "x"])
    with pytest.raises(VariableError, match="need 2 symbols"):
        to_sympy(Polynomial(["x", "y"], [[1, 1]], [1.0]), [x])


@pytest.mark.parametrize(
    "value", [float("inf"), float("nan"), -np.inf, sp.oo, sp.nan, 10**400, sp.Integer(10) ** 400]
)
def test_non_finite_coefficients_refused(value):
    with pytest.raises(PolynomialError, match="finite"):
        from_sympy(value, ["x"])
    with pytest.raises(PolynomialError, match="finite"):
        from_sympy(sp.Matrix([[x, value]]) if isinstance(value, sp.Basic) else [[x, value]], ["x"])


def test_non_finite_product_coefficient_refused():
    with pytest.raises(PolynomialError, match="finite"):
        from_sympy(sp.Float("1e400") * x, ["x"])
