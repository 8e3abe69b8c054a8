"""AffineExpr arithmetic checked against sympy at random decision values (no solver).

Every case builds an expression from decision variables, fixes the decisions to a random vector
``z`` with ``expr.value(z)`` and compares with the same computation done in sympy on the
substituted operands.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps
import sympy as sp

from sos_sim.poly import Polynomial, PolynomialMatrix, ShapeError, from_sympy, to_sympy
from sos_sim.sos import (
    AffineExpr,
    ForeignVariableError,
    NotAffineError,
    SOSError,
    SOSProgram,
    bmat,
)
from sos_sim.sos.constraints import LinearConstraint

x, y = sp.symbols("x y")
NAMES = ("x", "y")


class Setup:
    """A program with a scalar, a symmetric matrix, a polynomial and a polynomial matrix."""

    def __init__(self, seed: int):
        self.prog = prog = SOSProgram([x, y])
        self.a = prog.new_scalar("a")
        self.b = prog.new_scalar("b")
        self.S = prog.new_symmetric("S", 2)
        self.p = prog.new_polynomial("p", 2)
        self.M = prog.new_polynomial_matrix("M", (2, 3), 1)
        self.sigma = prog.new_sos_polynomial("sigma", 2)
        rng = np.random.default_rng(seed)
        self.z = np.r_[1.0, rng.normal(size=prog.n_cols - 1)]

    def sym(self, e: AffineExpr):
        """The sympy value of ``e`` at ``z``."""
        return to_sympy(e.value(self.z), [x, y])


@pytest.fixture(params=[0, 1, 2])
def st(request) -> Setup:
    return Setup(request.param)


def assert_value(st: Setup, e: AffineExpr, reference) -> None:
    reference = reference.applyfunc(sp.expand) if isinstance(reference, sp.MatrixBase) \
        else sp.expand(reference)
    ref = from_sympy(reference, [x, y])
    got = e.value(st.z)
    assert got.shape == ref.shape
    assert got.allclose(ref, atol=1e-9), f"{got} != {ref}"


A = sp.Matrix([[x, 2], [y**2, 1 - x]])
B3 = sp.Matrix([[1, x, 0], [y, 2, x * y]])

# (label, expression builder, sympy reference builder); V(e) is e's sympy value at z
CASES = [
    ("scalar sum", lambda s: s.a + s.p + 3, lambda s, V: V(s.a) + V(s.p) + 3),
    ("scalar difference", lambda s: 1 - s.a - s.p, lambda s, V: 1 - V(s.a) - V(s.p)),
    ("times sympy", lambda s: (x - y) * s.p, lambda s, V: (x - y) * V(s.p)),
    ("sympy times", lambda s: s.p * (x**2 + 1), lambda s, V: V(s.p) * (x**2 + 1)),
    ("mixed polynomial", lambda s: (x * s.a + s.p) * (x - y) - 3 * s.b,
     lambda s, V: (x * V(s.a) + V(s.p)) * (x - y) - 3 * V(s.b)),
    ("numbers", lambda s: 2 * s.a - s.a / 4 + sp.Rational(1, 2) + np.float64(1.5),
     lambda s, V: sp.Rational(7, 4) * V(s.a) + 2),
    ("poly operand", lambda s: Polynomial(NAMES, [[1, 0]], [2.0]) * s.p + Polynomial.constant(1.0),
     lambda s, V: 2 * x * V(s.p) + 1),
    ("sos polynomial", lambda s: s.sigma, lambda s, V: V(s.sigma)),
    ("negation", lambda s: -s.S, lambda s, V: -V(s.S)),
    ("matrix + sympy", lambda s: s.S + A, lambda s, V: V(s.S) + A),
    ("sympy + matrix", lambda s: A + s.S, lambda s, V: A + V(s.S)),
    ("sympy - matrix", lambda s: A - s.S, lambda s, V: A - V(s.S)),
    ("numpy - matrix", lambda s: np.eye(2) - s.S, lambda s, V: sp.eye(2) - V(s.S)),
    ("matrix - numpy", lambda s: s.S - np.eye(2), lambda s, V: V(s.S) - sp.eye(2)),
    ("matrix + scalar", lambda s: s.S + s.a, lambda s, V: V(s.S) + V(s.a) * sp.ones(2, 2)),
    ("matrix @ sympy", lambda s: s.S @ A, lambda s, V: V(s.S) * A),
    ("sympy @ matrix", lambda s: A @ s.S, lambda s, V: A * V(s.S)),
    ("numpy @ matrix", lambda s: np.array([[1.0, -2.0], [0.5, 3.0]]) @ s.S,
     lambda s, V: sp.Matrix([[1, -2], [sp.Rational(1, 2), 3]]) * V(s.S)),
    ("matrix @ numpy", lambda s: s.S @ np.array([[1.0, -2.0], [0.5, 3.0]]),
     lambda s, V: V(s.S) * sp.Matrix([[1, -2], [sp.Rational(1, 2), 3]])),
    ("vector @ matrix (row)", lambda s: np.array([1.0, 2.0]) @ s.S,
     lambda s, V: sp.Matrix([[1, 2]]) * V(s.S)),
    ("matrix @ vector (column)", lambda s: s.S @ np.array([1.0, 2.0]),
     lambda s, V: V(s.S) * sp.Matrix([1, 2])),
    ("rectangular @", lambda s: s.M.T @ A, lambda s, V: V(s.M).T * A),
    ("@ rectangular", lambda s: A @ s.M, lambda s, V: A * V(s.M)),
    ("sympy @ rect, poly", lambda s: s.S @ B3, lambda s, V: V(s.S) * B3),
    ("quadratic form", lambda s: sp.Matrix([[1, x]]) @ s.S @ sp.Matrix([1, x]),
     lambda s, V: sp.Matrix([[1, x]]) * V(s.S) * sp.Matrix([1, x])),
    ("scalar * matrix", lambda s: (x + 1) * s.S, lambda s, V: (x + 1) * V(s.S)),
    ("matrix * scalar", lambda s: s.M * (y - 2), lambda s, V: V(s.M) * (y - 2)),
    ("decision scalar * matrix", lambda s: s.a * A, lambda s, V: V(s.a) * A),
    ("matrix * decision scalar", lambda s: A * s.a, lambda s, V: A * V(s.a)),
    ("transpose", lambda s: s.M.T, lambda s, V: V(s.M).T),
    ("double transpose", lambda s: s.M.T.T, lambda s, V: V(s.M)),
    ("entry", lambda s: s.M[1, 2], lambda s, V: V(s.M)[1, 2]),
    ("negative entry", lambda s: s.M[-1, -1], lambda s, V: V(s.M)[1, 2]),
    ("row", lambda s: s.M[0, :], lambda s, V: V(s.M)[0, :]),
    ("row by int", lambda s: s.M[1], lambda s, V: V(s.M)[1, :]),
    ("column", lambda s: s.M[:, 1], lambda s, V: V(s.M)[:, 1]),
    ("block", lambda s: s.M[:, 1:], lambda s, V: V(s.M)[:, 1:]),
    ("diff x", lambda s: s.p.diff(x), lambda s, V: sp.diff(V(s.p), x)),
    ("diff by name", lambda s: s.p.diff("y"), lambda s, V: sp.diff(V(s.p), y)),
    ("diff other variable", lambda s: s.p.diff(sp.Symbol("w")), lambda s, V: sp.Integer(0)),
    ("gradient combination", lambda s: s.p.diff(x) * y - s.p.diff(y) * x,
     lambda s, V: sp.diff(V(s.p), x) * y - sp.diff(V(s.p), y) * x),
    ("matrix diff", lambda s: (s.M * x).diff(x), lambda s, V: sp.diff(V(s.M) * x, x)),
    ("bmat", lambda s: bmat([[s.S, s.M], [s.M.T, None]]),
     lambda s, V: sp.BlockMatrix([[V(s.S), V(s.M)], [V(s.M).T, sp.zeros(3, 3)]]).as_explicit()),
    ("bmat mixed", lambda s: bmat([[np.eye(2), A], [s.M.T @ A, None]]),
     lambda s, V: sp.BlockMatrix([[sp.eye(2), A], [V(s.M).T * A, sp.zeros(3, 2)]]).as_explicit()),
    ("zero product", lambda s: s.p * 0, lambda s, V: sp.Integer(0)),
    ("zero matrix product", lambda s: 0 * s.S, lambda s, V: sp.zeros(2, 2)),
    ("cancellation", lambda s: (s.p + x) - s.p, lambda s, V: x),
]


@pytest.mark.parametrize("build, reference", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_matches_sympy(st, build, reference):
    assert_value(st, build(st), reference(st, st.sym))


def test_value_of_a_unit_variable_reads_its_column(st):
    cols = st.prog.free_blocks[0].start
    assert st.a.value(st.z).coefficients[0] == st.z[cols]
    np.testing.assert_allclose(st.a.constant_part().coefficients, [])


def test_symmetric_matrix_ties_entries(st):
    assert (st.S - st.S.T).n_terms == 0
    assert (st.S[0, 1] - st.S[1, 0]).n_terms == 0
    Q = st.S.value(st.z).coefficients[0]
    np.testing.assert_array_equal(Q, Q.T)


def test_cancellation_removes_terms(st):
    e = (st.p + x**3) - st.p
    assert e.n_terms == 1 and e.is_constant_in_decisions() and e.degree() == 3


def test_degree_and_support(st):
    assert st.p.degree() == 2 and st.p.n_terms == 6
    assert (st.p * x**2).degree() == 4
    assert st.M.degree() == 1
    assert (st.p - st.p).degree() == -1
    assert not st.p.is_constant_in_decisions()
    assert AffineExpr.from_polynomial(from_sympy(x + 1, NAMES)).is_constant_in_decisions()


def test_zero_matrix_entries_are_structurally_absent():
    e = AffineExpr.from_polynomial(from_sympy(sp.Matrix([[x**2, x + 1], [x + 1, 1]]), ["x"]))
    support = e.entry_support()  # rows: monomials; columns: entries (0,0) (0,1) (1,0) (1,1)
    expected = {(0,): [0, 1, 1, 1], (1,): [0, 1, 1, 0], (2,): [1, 0, 0, 0]}
    for t, exp in enumerate(e.exponents):
        assert support[t].tolist() == [bool(v) for v in expected[tuple(exp)]]


@pytest.mark.parametrize(
    "build",
    [
        lambda s: s.a * s.a,
        lambda s: s.p * s.p,
        lambda s: s.a * s.S,
        lambda s: s.S @ s.S,
        lambda s: s.M.T @ s.S,
        lambda s: (x * s.a + 1) * (s.b - y),
    ],
    ids=["a*a", "p*p", "a*S", "S@S", "M.T@S", "affine*affine"],
)
def test_product_of_two_decision_expressions_is_not_affine(st, build):
    with pytest.raises(NotAffineError, match="not affine"):
        build(st)


def test_product_with_a_decision_free_expression_is_allowed(st):
    c = AffineExpr.from_polynomial(from_sympy(x + 1, NAMES))
    assert_value(st, c * st.p, (x + 1) * st.sym(st.p))
    assert_value(st, st.p * c, (x + 1) * st.sym(st.p))


@pytest.mark.parametrize(
    "build, match",
    [
        (lambda s: s.S + s.M, r"cannot add expressions of shapes \(2, 2\) and \(2, 3\)"),
        (lambda s: s.M @ B3, "inner sizes differ"),
        (lambda s: s.M @ np.eye(2), r"cannot multiply \(2, 3\) by \(2, 2\)"),
        (lambda s: np.eye(3) @ s.S, r"cannot multiply \(3, 3\) by \(2, 2\)"),
        (lambda s: s.S * np.eye(2), "ambiguous; use '@'"),
        (lambda s: s.S @ (x + 1), "'@' needs two matrices"),
        (lambda s: s.a[0], "scalar expression cannot be indexed"),
        (lambda s: s.S + np.ones((3, 3)), "shapes"),
        (lambda s: bmat([[s.S, s.M], [s.M, None]]),
         r"block \(1, 0\) has shape \(2, 3\), expected \(2, 2\)"),
        (lambda s: bmat([[s.S, None], [None, None]]), "at least one non-None block"),
        (lambda s: bmat([[s.a]]), r"block \(0, 0\) is a scalar"),
    ],
    ids=["add", "matmul inner", "matmul right", "matmul left", "star", "at scalar", "index",
         "broadcast", "bmat shape", "bmat none", "bmat scalar"],
)
def test_shape_errors(st, build, match):
    with pytest.raises(ShapeError, match=match):
        build(st)


def test_shape_errors_are_value_errors():
    assert issubclass(ShapeError, ValueError) and issubclass(NotAffineError, ValueError)


def test_unsupported_operands(st):
    with pytest.raises(TypeError):
        st.a + "x"
    with pytest.raises(TypeError):
        True * st.a
    with pytest.raises(TypeError):
        2 / st.a
    with pytest.raises(TypeError):
        st.a ** 2
    with pytest.raises(TypeError, match="bmat|block"):
        bmat([[object()]])


def test_no_truth_value(st):
    with pytest.raises(TypeError, match="no truth value"):
        bool(st.a)
    with pytest.raises(TypeError):
        0 <= st.a <= 1  # noqa: B015 - a chained comparison must not silently drop its first half


def test_comparisons_make_linear_constraints(st):
    ge = st.a >= 2 * st.b + 1
    le = st.a <= 3
    rev = 1 <= st.a
    assert isinstance(ge, LinearConstraint) and ge.sense == "ge"
    assert_value(st, ge.expr, st.sym(st.a) - 2 * st.sym(st.b) - 1)
    assert_value(st, le.expr, 3 - st.sym(st.a))
    assert_value(st, rev.expr, st.sym(st.a) - 1)


def test_foreign_variables_are_rejected(st):
    other = SOSProgram([x]).new_scalar("c")
    with pytest.raises(ForeignVariableError, match="two different SOSProgram"):
        st.a + other
    with pytest.raises(ForeignVariableError):
        bmat([[st.S, np.zeros((2, 1))], [np.zeros((1, 2)), other * np.ones((1, 1))]])
    assert issubclass(ForeignVariableError, SOSError)


def test_non_polynomial_operand_names_the_term(st):
    with pytest.raises(ValueError, match=r"sin\(x\)"):
        st.a + sp.sin(x)


def test_new_variables_merge_into_the_expression(st):
    w = sp.Symbol("w")
    e = st.a * w
    assert e.variables == ("x", "y", "w")
    got = e.value(st.z)
    assert got.allclose(from_sympy(w * st.sym(st.a), ["x", "y", "w"]))


def test_constructor_checks_the_row_count():
    with pytest.raises(ShapeError, match="L has 3 rows, expected 1 terms × 4 entries"):
        AffineExpr(NAMES, [[0, 0]], (2, 2), sps.csr_matrix((3, 1)))


def test_value_returns_a_polynomial_matrix(st):
    assert isinstance(st.p.value(st.z), Polynomial)
    assert isinstance(st.S.value(st.z), PolynomialMatrix) and st.S.value(st.z).shape == (2, 2)


def test_name_and_repr(st):
    assert st.S.name == "S"
    assert st.S.with_columns(st.prog.n_cols + 3).name == "S"
    assert "'S'" in repr(st.S) and "shape=(2, 2)" in repr(st.S)
