"""Property tests of :mod:`sos_sim.poly.polynomial` against sympy, plus unit tests of its errors.

Random polynomials are built from raw (exponents, coefficients) arrays; the sympy reference is built
from the *same raw arrays* in sympy's exact polynomial ring QQ[x, y, z], independently of
``to_sympy``, so these tests do not rely on the bridge.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from sympy.polys.domains import QQ
from sympy.polys.rings import ring

from sos_sim.poly import (
    Polynomial,
    PolynomialError,
    PolynomialMatrix,
    ShapeError,
    VariableError,
    format_polynomial,
)

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
NAMES = ("x", "y", "z")
SYM = {n: sp.Symbol(n) for n in NAMES}


# =========================================================================== strategies
# The reference arithmetic is sympy's sparse polynomial ring QQ[x, y, z] (exact and fast); matrices
# are nested lists of ring elements.
R, X, Y, Z = ring("x,y,z", QQ)
GEN = {"x": X, "y": Y, "z": Z}

# small integers, or floats with three decimals (so that the reference can use exact rationals)
coefficients = st.one_of(
    st.integers(-5, 5).map(float),
    st.integers(-5000, 5000).map(lambda n: n / 1000),
)


def exact(c: float):
    """The rational a drawn coefficient stands for (``n / 1000``), as a ring element."""
    return R(QQ(round(float(c) * 1000), 1000))


@st.composite
def variable_tuples(draw, min_size: int = 1):
    n = draw(st.integers(min_size, 3))
    return tuple(draw(st.permutations(NAMES))[:n])


def reference(variables, exps, coefs):
    """Reference ring element / nested list of raw (exponents, coefficients) data."""
    monos = [
        np.prod([GEN[v] ** int(e) for v, e in zip(variables, row)], initial=R.one) for row in exps
    ]
    if coefs.ndim == 1:
        return sum((exact(c) * m for c, m in zip(coefs, monos)), R.zero)
    r, c = coefs.shape[1:]
    return [
        [sum((exact(k) * m for k, m in zip(coefs[:, i, j], monos)), R.zero) for j in range(c)]
        for i in range(r)
    ]


def exact_matrix(arr: np.ndarray):
    arr = arr.reshape(arr.shape[0], -1)
    return [[exact(v) for v in row] for row in arr]


def mmap(f, a):
    return [[f(v) for v in row] for row in a]


def mzip(f, a, b):
    return [[f(u, v) for u, v in zip(ra, rb)] for ra, rb in zip(a, b)]


def mmul(a, b):
    return [
        [sum((a[i][k] * b[k][j] for k in range(len(b))), R.zero) for j in range(len(b[0]))]
        for i in range(len(a))
    ]


def mT(a):
    return [list(col) for col in zip(*a)]


def filled(value, shape):
    return [[value] * shape[1] for _ in range(shape[0])]


@st.composite
def polys(draw, variables=None, shape=None, max_terms: int = 4):
    """``(p, ref)``: a random polynomial (matrix) and its independent sympy reference."""
    vs = variables if variables is not None else draw(variable_tuples())
    t = draw(st.integers(0, max_terms))
    exps = draw(arrays(np.int64, (t, len(vs)), elements=st.integers(0, 4)))
    shape = () if shape is None else shape
    coefs = draw(arrays(np.float64, (t,) + shape, elements=coefficients))
    cls = Polynomial if shape == () else PolynomialMatrix
    return cls(vs, exps, coefs), reference(vs, exps, coefs)


@st.composite
def matrices(draw, shape=None, variables=None, max_terms: int = 3):
    if shape is None:
        shape = (draw(st.integers(1, 3)), draw(st.integers(1, 3)))
    return draw(polys(variables=variables, shape=shape, max_terms=max_terms))


# =========================================================================== checks
def assert_canonical(p: PolynomialMatrix) -> None:
    """Invariants of every polynomial: distinct monomials, graded order, no all-zero term."""
    assert p.exponents.dtype == np.int64 and p.exponents.ndim == 2
    assert p.exponents.shape == (p.n_terms, len(p.variables))
    assert p.coefficients.shape[0] == p.n_terms
    assert isinstance(p, Polynomial) == p.is_scalar
    keys = [(int(r.sum()), tuple(int(e) for e in r)) for r in p.exponents]
    assert keys == sorted(keys), "monomials not in graded order"
    assert len(set(keys)) == len(keys), "repeated monomial"
    flat = p.coefficients.reshape(p.n_terms, -1) if p.n_terms else np.zeros((0, 1))
    assert np.all(np.any(flat != 0, axis=1)), "an all-zero term was kept"
    assert np.all(np.isfinite(p.coefficients))


def _terms(p, coefs) -> dict:
    """Terms of one entry keyed by exponents over (x, y, z)."""
    out = {}
    for row, c in zip(p.exponents, coefs):
        for v, e in zip(p.variables, row):
            assert v in GEN or e == 0, f"unexpected variable {v!r} in {p}"
        key = tuple(int(row[p.variables.index(n)]) if n in p.variables else 0 for n in NAMES)
        assert key not in out
        if c != 0:
            out[key] = float(c)
    return out


def _assert_terms_close(got: dict, ref, tol: float) -> None:
    want = {k: float(v) for k, v in ref.items()}
    scale = 1.0 + max((abs(v) for v in want.values()), default=0.0)
    for key in set(got) | set(want):
        assert abs(got.get(key, 0.0) - want.get(key, 0.0)) <= tol * scale, (key, got, want)


def assert_matches(p: PolynomialMatrix, ref, tol: float = 1e-9) -> None:
    """``p`` equals the reference (a ring element or a nested list), coefficient by coefficient."""
    assert_canonical(p)
    if isinstance(ref, list):
        assert not p.is_scalar
        assert p.shape == (len(ref), len(ref[0]))
        for i, row in enumerate(ref):
            for j, entry in enumerate(row):
                _assert_terms_close(_terms(p, p.coefficients[:, i, j]), R(entry), tol)
    else:
        assert p.is_scalar
        _assert_terms_close(_terms(p, p.coefficients), R(ref), tol)


def random_points(variables, n: int = 25, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-2.0, 2.0, size=(n, len(variables)))


def lambdified(ref, variables, points):
    """Values of a reference scalar at every point, via sympy lambdify (broadcast for constants)."""
    f = sp.lambdify([SYM[v] for v in variables], R(ref).as_expr(), "numpy")
    vals = f(*[points[:, j] for j in range(len(variables))])
    return np.broadcast_to(np.asarray(vals, dtype=float), (points.shape[0],))


# =========================================================================== construction
@given(pe=polys())
@SETTINGS
def test_constructor_canonicalises(pe):
    p, expr = pe
    assert_matches(p, expr)


def test_constructor_merges_and_drops_cancelled_terms():
    p = Polynomial(["x", "y"], [[1, 0], [0, 1], [1, 0], [0, 0], [0, 1]], [2.0, 1.0, 3.0, 0.0, -1.0])
    assert p.exponents.tolist() == [[1, 0]]
    assert p.coefficients.tolist() == [5.0]
    z = Polynomial(["x"], [[1], [1]], [1.0, -1.0])
    assert z.n_terms == 0 and z.is_zero() and z.degree() == -1
    assert Polynomial((), [], []).n_terms == 0


def test_constant_variable_monomial():
    c = Polynomial.constant(2.5, ["x", "y"])
    assert c.variables == ("x", "y") and c.degree() == 0 and c.coefficients.tolist() == [2.5]
    m = PolynomialMatrix.constant(np.array([[1, 0], [2, 3]]))
    assert m.shape == (2, 2) and m.n_terms == 1
    col = PolynomialMatrix.constant(np.array([1.0, 2.0]))
    assert col.shape == (2, 1)
    assert Polynomial.constant(0.0, ["x"]).n_terms == 0
    v = Polynomial.variable("y", ["x", "y"])
    assert v.exponents.tolist() == [[0, 1]] and v.coefficients.tolist() == [1.0]
    mon = Polynomial.monomial(["x", "y"], [2, 1], 3.0)
    assert format_polynomial(mon) == "3*x^2*y"
    with pytest.raises(ShapeError):
        PolynomialMatrix.constant(np.zeros((2, 2, 2)))
    with pytest.raises(VariableError, match="'w'"):
        Polynomial.variable("w", ["x", "y"])


def test_class_follows_shape_and_survives_copy_and_pickle():
    import copy
    import pickle

    p = PolynomialMatrix(["x"], [[1]], [2.0])
    assert type(p) is Polynomial and p.is_scalar
    m = PolynomialMatrix(["x"], [[1]], np.ones((1, 2, 2)))
    assert type(m) is PolynomialMatrix and not m.is_scalar
    with pytest.raises(ShapeError, match="scalar"):
        Polynomial(["x"], [[1]], np.ones((1, 2, 2)))
    for obj in (p, m):
        for clone in (copy.copy(obj), copy.deepcopy(obj), pickle.loads(pickle.dumps(obj))):
            assert type(clone) is type(obj) and clone.variables == obj.variables
            np.testing.assert_array_equal(clone.exponents, obj.exponents)
            np.testing.assert_array_equal(clone.coefficients, obj.coefficients)


# =========================================================================== arithmetic
@given(data=st.data())
@SETTINGS
def test_add_sub_neg(data):
    p, ep = data.draw(polys())
    q, eq = data.draw(polys())
    assert_matches(p + q, ep + eq)
    assert_matches(p - q, ep - eq)
    assert_matches(-p, -ep)
    assert_matches(p - p, R.zero)
    assert (p - p).is_zero()


@given(data=st.data())
@SETTINGS
def test_matrix_add_sub_neg_and_scalar_broadcast(data):
    shape = (data.draw(st.integers(1, 3)), data.draw(st.integers(1, 3)))
    a, ea = data.draw(matrices(shape))
    b, eb = data.draw(matrices(shape))
    s, es = data.draw(polys(max_terms=3))
    assert_matches(a + b, mzip(lambda u, v: u + v, ea, eb))
    assert_matches(a - b, mzip(lambda u, v: u - v, ea, eb))
    assert_matches(-a, mmap(lambda u: -u, ea))
    assert_matches(a + s, mmap(lambda u: u + es, ea))  # a scalar is added to every entry
    assert_matches(s - a, mmap(lambda u: es - u, ea))
    arr = data.draw(arrays(np.float64, shape, elements=coefficients))
    assert_matches(a + arr, mzip(lambda u, v: u + v, ea, exact_matrix(arr)))
    assert_matches(arr - a, mzip(lambda u, v: v - u, ea, exact_matrix(arr)))


@given(data=st.data(), k=coefficients)
@SETTINGS
def test_scalar_multiplication(data, k):
    p, ep = data.draw(polys())
    m, em = data.draw(matrices())
    kk = exact(k)
    assert_matches(p * k, ep * kk)
    assert_matches(k * p, ep * kk)
    assert_matches(np.float64(k) * p, ep * kk)
    assert_matches(p * np.int64(3), ep * 3)
    assert_matches(m * k, mmap(lambda u: u * kk, em))
    assert_matches(k * m, mmap(lambda u: u * kk, em))
    assert_matches(p + k, ep + kk)
    assert_matches(k - p, kk - ep)
    assert_matches(p / 4, ep * QQ(1, 4))
    assert_matches(m / 2.0, mmap(lambda u: u * QQ(1, 2), em))


@given(data=st.data())
@SETTINGS
def test_polynomial_product(data):
    p, ep = data.draw(polys())
    q, eq = data.draw(polys())
    assert_matches(p * q, ep * eq)
    m, em = data.draw(matrices())
    assert_matches(p * m, mmap(lambda u: ep * u, em))
    assert_matches(m * p, mmap(lambda u: u * ep, em))


@given(data=st.data())
@SETTINGS
def test_matmul(data):
    r, k, c = (data.draw(st.integers(1, 3)) for _ in range(3))
    a, ea = data.draw(matrices((r, k)))
    b, eb = data.draw(matrices((k, c)))
    assert_matches(a @ b, mmul(ea, eb))


@given(data=st.data())
@SETTINGS
def test_matmul_with_numpy_arrays(data):
    r, k, c = (data.draw(st.integers(1, 3)) for _ in range(3))
    m, em = data.draw(matrices((r, k)))
    left = data.draw(arrays(np.float64, (c, r), elements=coefficients))
    right = data.draw(arrays(np.float64, (k, c), elements=coefficients))
    ints = data.draw(arrays(np.int64, (c, r), elements=st.integers(-3, 3)))
    assert_matches(left @ m, mmul(exact_matrix(left), em))
    assert_matches(m @ right, mmul(em, exact_matrix(right)))
    assert_matches(ints @ m, mmul(exact_matrix(ints), em))
    # a 1-D array is a row on the left and a column on the right
    u = data.draw(arrays(np.float64, (r,), elements=coefficients))
    v = data.draw(arrays(np.float64, (k,), elements=coefficients))
    assert_matches(u @ m, mmul(mT(exact_matrix(u)), em))
    assert_matches(m @ v, mmul(em, exact_matrix(v)))


@given(data=st.data(), k=st.integers(0, 3))
@SETTINGS
def test_pow(data, k):
    p, ep = data.draw(polys(max_terms=3))
    want = ep**k if k else R.one  # sympy's ring refuses 0**0; p**0 is 1 like sympy's x**0
    assert_matches(p**k, want)
    assert_matches(p**np.int64(k), want)


def test_pow_of_zero_and_constants():
    z = Polynomial(["x"], [], [])
    assert_matches(z**0, R.one)
    assert (z**2).is_zero()
    c = Polynomial.constant(3.0)
    assert_matches(c**3, R(27))
    assert_matches(c * c, R(9))


@given(pe=matrices())
@SETTINGS
def test_transpose(pe):
    m, em = pe
    assert_matches(m.T, mT(em))
    assert_matches(m.T.T, em)
    p = Polynomial(["x"], [[1]], [2.0])
    assert p.T is p


# =========================================================================== calculus
@given(data=st.data())
@SETTINGS
def test_diff(data):
    p, ep = data.draw(polys())
    m, em = data.draw(matrices())
    for v in NAMES:
        dp = p.diff(v)
        assert_matches(dp, ep.diff(GEN[v]))
        assert dp.variables == p.variables
        assert_matches(m.diff(v), mmap(lambda u: u.diff(GEN[v]), em))
    assert p.diff("w").is_zero() and m.diff("w").shape == m.shape


@given(data=st.data())
@SETTINGS
def test_subs_by_polynomials(data):
    """Against sympy's own (expression-level) simultaneous ``subs``."""
    p, ep = data.draw(polys())
    targets = data.draw(st.lists(st.sampled_from(NAMES), min_size=1, max_size=3, unique=True))
    values, sym_values = {}, {}
    for name in targets:
        if data.draw(st.booleans()):
            q, eq = data.draw(polys(max_terms=2))
        else:
            k = data.draw(coefficients)
            q, eq = k, exact(k)
        values[name], sym_values[SYM[name]] = q, R(eq).as_expr()
    expected = R(ep).as_expr().subs(sym_values, simultaneous=True)
    result = p.subs(values)
    assert_matches(result, R(sp.expand(expected)))
    replaced = set(targets) - set().union(
        *(v.variables for v in values.values() if isinstance(v, PolynomialMatrix))
    )
    assert not set(result.variables) & replaced


@given(pe=matrices(), qe=polys(max_terms=2))
@SETTINGS
def test_subs_in_matrix(pe, qe):
    m, em = pe
    q, eq = qe
    assert_matches(m.subs({"x": q}), mmap(lambda u: u.compose(X, eq), em))


def test_subs_is_simultaneous():
    x, y = Polynomial.variable("x", ["x", "y"]), Polynomial.variable("y", ["x", "y"])
    p = x**2 + 2 * x * y + 3
    assert_matches(p.subs({"x": y, "y": x}), Y**2 + 2 * X * Y + 3)
    assert_matches(p.subs({"x": x + 1}), (X + 1) ** 2 + 2 * (X + 1) * Y + 3)
    assert_matches(p.subs({sp.Symbol("y"): 2}), X**2 + 4 * X + 3)
    assert p.subs({"w": 1.0}) is p
    with pytest.raises(ShapeError):
        p.subs({"x": PolynomialMatrix.constant(np.eye(2))})
    with pytest.raises(ShapeError):
        p.subs({"x": "y"})


# =========================================================================== evaluation
@given(pe=polys())
@SETTINGS
def test_evaluate_scalar_against_lambdify(pe):
    p, ep = pe
    pts = random_points(p.variables)
    got = p.evaluate(pts)
    assert got.shape == (pts.shape[0],)
    want = lambdified(ep, p.variables, pts)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * (1 + np.abs(want).max()))
    np.testing.assert_allclose(p(pts), got)
    np.testing.assert_allclose(p.monomial_values(pts) @ p.coefficients, got, rtol=1e-12, atol=1e-12)
    # a mapping of name -> values gives the same thing, whatever the key order
    mapping = {v: pts[:, j] for j, v in reversed(list(enumerate(p.variables)))}
    mapping["unused"] = 7.0
    np.testing.assert_allclose(p.evaluate(mapping), got)
    # one point as a 1-D array, checked against sympy subs
    point = pts[0]
    at_point = {SYM[v]: float(c) for v, c in zip(p.variables, point)}
    exact_value = float(R(ep).as_expr().subs(at_point))
    assert p.evaluate(point).shape == (1,)
    assert p.evaluate(point)[0] == pytest.approx(exact_value, rel=1e-9, abs=1e-9)


@given(pe=matrices())
@SETTINGS
def test_evaluate_matrix_against_lambdify(pe):
    m, em = pe
    pts = random_points(m.variables, n=15, seed=1)
    got = m.evaluate(pts)
    assert got.shape == (pts.shape[0],) + m.shape
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            want = lambdified(em[i][j], m.variables, pts)
            np.testing.assert_allclose(
                got[:, i, j], want, rtol=1e-9, atol=1e-9 * (1 + np.abs(want).max())
            )


def test_evaluate_special_cases():
    z = Polynomial(["x", "y"], [], [])
    np.testing.assert_array_equal(z.evaluate(np.ones((4, 2))), np.zeros(4))
    zm = PolynomialMatrix(["x"], np.zeros((0, 1)), np.zeros((0, 2, 3)))
    assert zm.evaluate(np.ones((5, 1))).shape == (5, 2, 3)
    c = Polynomial.constant(2.0)
    np.testing.assert_array_equal(c.evaluate(np.zeros((3, 0))), [2.0, 2.0, 2.0])
    p = Polynomial(["x", "y"], [[1, 1]], [1.0])
    np.testing.assert_array_equal(p.evaluate({"x": [1.0, 2.0, 3.0], "y": 2.0}), [2.0, 4.0, 6.0])
    with pytest.raises(ShapeError):
        p.evaluate(np.ones((3, 3)))
    with pytest.raises(VariableError, match="y"):
        p.evaluate({"x": 1.0})


# =========================================================================== degrees
@given(pe=polys())
@SETTINGS
def test_degrees_against_sympy(pe):
    p, ep = pe
    gens = [SYM[v] for v in p.variables]
    expr = R(ep).as_expr()
    if expr == 0:
        assert p.degree() == -1 and p.min_degree() == -1
        assert all(p.degree(v) == -1 for v in p.variables)
        return
    poly = sp.Poly(expr, *gens)
    assert p.degree() == poly.total_degree()
    assert p.min_degree() == min(sum(m) for m in poly.monoms())
    for v, g in zip(p.variables, gens):
        assert p.degree(v) == poly.degree(g)


def test_degree_of_unknown_variable_and_matrices():
    p = Polynomial(["x", "y"], [[2, 1], [0, 1]], [1.0, 1.0])
    assert (p.degree(), p.min_degree(), p.degree("x"), p.degree("y")) == (3, 1, 2, 1)
    with pytest.raises(VariableError, match="'w'"):
        p.degree("w")
    m = PolynomialMatrix(["x"], [[0], [3]], np.array([[[1.0, 0]], [[0, 2.0]]]))
    assert (m.degree(), m.min_degree(), m.degree("x")) == (3, 0, 3)


# =========================================================================== variables
@given(data=st.data())
@SETTINGS
def test_with_variables_reorders_and_adds(data):
    p, ep = data.draw(polys())
    extra = data.draw(st.lists(st.sampled_from(["u", "v", "w"]), unique=True, max_size=2))
    new = tuple(data.draw(st.permutations(list(p.variables) + extra)))
    q = p.with_variables(new)
    assert q.variables == new
    assert_matches(q, ep)  # also checks the graded order is re-established for the new order
    pts = random_points(new)
    np.testing.assert_allclose(
        q.evaluate(pts), p.evaluate({v: pts[:, j] for j, v in enumerate(new)}), rtol=1e-12
    )
    back = q.with_variables(p.variables)
    np.testing.assert_array_equal(back.exponents, p.exponents)
    np.testing.assert_array_equal(back.coefficients, p.coefficients)


@given(pe=matrices())
@SETTINGS
def test_with_variables_matrix(pe):
    m, em = pe
    new = tuple(reversed(m.variables)) + ("w",)
    assert_matches(m.with_variables(new), em)


def test_with_variables_drops_unused_and_refuses_used():
    p = Polynomial(["x", "y", "z"], [[1, 0, 0], [0, 0, 2]], [1.0, 2.0])
    q = p.with_variables(["z", "x"])
    assert q.variables == ("z", "x")
    assert q.exponents.tolist() == [[0, 1], [2, 0]]
    assert p.with_variables(("x", "y", "z")) is p
    with pytest.raises(VariableError, match="z"):
        p.with_variables(["x", "y"])
    with pytest.raises(VariableError, match="duplicate"):
        p.with_variables(["x", "x", "z"])


def test_mixed_variable_sets_align():
    p = Polynomial(["y", "x"], [[1, 0]], [1.0])  # y
    q = Polynomial(["x", "z"], [[1, 1]], [2.0])  # 2xz
    s = p + q
    assert s.variables == ("y", "x", "z")
    assert_matches(s, Y + 2 * X * Z)
    assert_matches(p * q, 2 * X * Y * Z)


# =========================================================================== indexing / entry
@given(pe=matrices(), data=st.data())
@SETTINGS
def test_indexing_and_entry(pe, data):
    m, em = pe
    r, c = m.shape
    i = data.draw(st.integers(-r, r - 1))
    j = data.draw(st.integers(-c, c - 1))
    ii, jj = i % r, j % c
    row, col = [em[ii]], [[entry[jj]] for entry in em]
    assert_matches(m[i, j], em[ii][jj])
    assert_matches(m.entry(ii, jj), em[ii][jj])
    assert_matches(m[i], row)  # a row stays a 1 x c matrix
    assert m[i].shape == (1, c)
    assert_matches(m[i, :], row)
    assert_matches(m[np.int64(i), :], row)
    assert_matches(m[np.int64(i)], row)
    assert_matches(m[:, j], col)  # a column stays an r x 1 matrix
    assert m[:, j].shape == (r, 1)
    assert_matches(m[..., j], col)
    assert_matches(m[:, :], em)
    assert_matches(m[0:1, :], em[0:1])


def test_scalar_cannot_be_indexed():
    with pytest.raises(ShapeError):
        Polynomial(["x"], [[1]], [1.0])[0]


# =========================================================================== queries
def test_is_zero_is_symmetric_allclose():
    m = PolynomialMatrix(["x"], [[0], [1]], np.array([[[1.0, 2.0], [2.0, 3.0]], [[0, 1], [1, 0]]]))
    assert m.is_symmetric()
    assert not (m + PolynomialMatrix.constant(np.array([[0, 1e-3], [0, 0]]))).is_symmetric()
    assert (m + PolynomialMatrix.constant(np.array([[0, 1e-3], [0, 0]]))).is_symmetric(tol=1e-2)
    assert not Polynomial(["x"], [[1]], [1.0]).is_symmetric()
    p = Polynomial(["x"], [[1]], [1.0])
    assert p.allclose(p + 1e-12)
    assert not p.allclose(p + 1e-3)
    assert (p * 1e-12).is_zero(tol=1e-9) and not p.is_zero()


# =========================================================================== printing
@pytest.mark.parametrize(
    "variables,exps,coefs,text",
    [
        (["x", "y"], [[2, 1], [0, 0]], [3.0, -0.5], "3*x^2*y - 0.5"),
        (["x", "y"], [[0, 2], [1, 1], [2, 0]], [1.0, 2.0, 1.0], "x^2 + 2*x*y + y^2"),
        (["x"], [[1], [0]], [-1.0, 1.0], "-x + 1"),
        (["x"], [[3], [1]], [-2.0, -1.0], "-2*x^3 - x"),
        (["x", "y"], [], [], "0"),
        ([], [[]], [4.0], "4"),
        (["a", "b"], [[1, 1]], [0.125], "0.125*a*b"),
        (["x"], [[1]], [1 / 3], "0.333333*x"),
    ],
)
def test_format_polynomial_known_cases(variables, exps, coefs, text):
    p = Polynomial(variables, exps, coefs)
    assert format_polynomial(p) == text
    assert repr(p) == f"Polynomial({text})"


def test_format_precision_and_matrix_repr():
    p = Polynomial(["x"], [[1]], [1 / 3])
    assert format_polynomial(p, precision=3) == "0.333*x"
    m = PolynomialMatrix(["x"], [[1]], np.array([[[1.0, 0.0], [0.0, -2.0]]]))
    assert repr(m) == "PolynomialMatrix(2x2: [[x, 0], [0, -2*x]])"
    with pytest.raises(ShapeError):
        format_polynomial(m)


# =========================================================================== errors
def test_shape_errors():
    a = PolynomialMatrix.constant(np.ones((2, 3)), ["x"]) * Polynomial.variable("x")
    b = PolynomialMatrix.constant(np.ones((2, 3)), ["x"])
    p = Polynomial.variable("x")
    with pytest.raises(ShapeError, match="inner sizes"):
        a @ b
    with pytest.raises(ShapeError, match="inner sizes"):
        a @ np.ones((2, 2))
    with pytest.raises(ShapeError, match="inner sizes"):
        np.ones((3, 3)) @ a
    with pytest.raises(ShapeError, match="ambiguous"):
        a * b
    with pytest.raises(ShapeError, match="ambiguous"):
        a * np.ones((2, 3))
    with pytest.raises(ShapeError, match="'@'"):
        p @ a
    with pytest.raises(ShapeError):
        a + PolynomialMatrix.constant(np.ones((3, 2)))
    with pytest.raises(ShapeError):
        a - np.ones((2, 2))
    with pytest.raises(ShapeError):
        a**2
    with pytest.raises(ShapeError):
        Polynomial(["x"], [[1], [2]], [1.0])
    with pytest.raises(ShapeError):
        PolynomialMatrix(["x"], [[1]], np.ones((1, 2)))
    for err in (ShapeError, VariableError, PolynomialError):
        assert issubclass(err, ValueError)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_coefficients_refused(bad):
    with pytest.raises(PolynomialError, match="finite"):
        Polynomial(["x"], [[1], [0]], [1.0, bad])
    with pytest.raises(PolynomialError, match="finite"):
        PolynomialMatrix(["x"], [[1]], np.array([[[1.0, bad]]]))
    with pytest.raises(PolynomialError, match="finite"):
        Polynomial.constant(bad, ["x"])
    p = Polynomial.variable("x")
    with pytest.raises(PolynomialError, match="finite"):
        p * bad
    with pytest.raises(PolynomialError, match="finite"):
        p + bad


def test_overflow_is_refused():
    p = Polynomial(["x"], [[1]], [1e200])
    with np.errstate(over="ignore"), pytest.raises(PolynomialError, match="finite"):
        p * p


def test_variable_errors_and_bad_arguments():
    with pytest.raises(VariableError, match="duplicate"):
        Polynomial(["x", "x"], [[1, 0]], [1.0])
    with pytest.raises(VariableError, match="string"):
        Polynomial("xy", [[1, 0]], [1.0])  # a bare string is not ("x", "y")
    with pytest.raises(VariableError, match="string"):
        Polynomial.variable("x", "xy")
    with pytest.raises(PolynomialError, match="non-negative"):
        Polynomial(["x"], [[-1]], [1.0])
    p = Polynomial.variable("x")
    with pytest.raises(PolynomialError):
        p ** -1
    with pytest.raises(PolynomialError):
        p**1.5
    with pytest.raises(TypeError):
        p + "x"
    with pytest.raises(TypeError):
        p * "2"
    with pytest.raises(TypeError):
        p / p
    with pytest.raises(TypeError):
        p + np.array(["x"])
