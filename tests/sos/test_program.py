"""SOSProgram structure (columns, blocks, rows) and its modelling errors, without a solver."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from sos_sim.poly import NotPolynomialError, Polynomial, VariableError
from sos_sim.sos import (
    DegreeError,
    EmptyProgramError,
    ForeignVariableError,
    NotSymmetricError,
    SemialgebraicSet,
    SOSError,
    SOSProgram,
)
from sos_sim.sos.constraints import PSDBlock

x, y, w = sp.symbols("x y w")


def unit_z(prog: SOSProgram) -> np.ndarray:
    z = np.zeros(prog.n_cols)
    z[0] = 1.0
    return z


def put_gram(z: np.ndarray, block: PSDBlock, Q) -> None:
    i, j = np.triu_indices(block.k)
    z[block.columns] = np.asarray(Q, dtype=float)[i, j]


# ---------------------------------------------------------------------- decision variables
def test_columns_are_allocated_in_order():
    prog = SOSProgram([x, y])
    assert prog.n_cols == 1  # column 0 is the constant
    prog.new_scalar("a")
    prog.new_symmetric("S", 3)
    prog.new_polynomial("p", 2)  # 6 monomials in (x, y)
    prog.new_polynomial_matrix("M", (2, 3), 1)  # 3 monomials × 6 entries
    prog.new_polynomial_matrix("P", (2, 2), 1, symmetric=True)  # 3 monomials × 3 entries
    prog.new_polynomial("q", 3, min_degree=2, variables=[x])  # x², x³
    prog.new_polynomial("r", basis=[[1, 1], [0, 3]])
    sizes = [(b.name, b.start, b.n_cols) for b in prog.free_blocks]
    assert sizes == [("a", 1, 1), ("S", 2, 6), ("p", 8, 6), ("M", 14, 18), ("P", 32, 9),
                     ("q", 41, 2), ("r", 43, 2)]
    assert prog.n_cols == 45


def test_polynomial_monomials():
    prog = SOSProgram([x, y])
    q = prog.new_polynomial("q", 3, min_degree=2, variables=[x])
    assert sorted(map(tuple, q.exponents.tolist())) == [(2, 0), (3, 0)]
    z = unit_z(prog)
    z[1:] = [5.0, 7.0]
    assert q.value(z).allclose(Polynomial(("x", "y"), [[2, 0], [3, 0]], [5.0, 7.0]))


def test_symmetric_polynomial_matrix_is_symmetric():
    prog = SOSProgram([x])
    P = prog.new_polynomial_matrix("P", (3, 3), 2, symmetric=True)
    assert (P - P.T).n_terms == 0
    z = np.r_[1.0, np.random.default_rng(0).normal(size=prog.n_cols - 1)]
    assert P.value(z).is_symmetric()


def test_sos_polynomial_is_a_gram_block():
    prog = SOSProgram([x, y])
    sigma = prog.new_sos_polynomial("sigma", 2)
    (block,) = prog.psd_blocks
    assert block.name == "sigma" and block.k == 3 and block.basis.labels() == ["1", "y", "x"]
    z = unit_z(prog)
    put_gram(z, block, [[1, 0, 0], [0, 2, 0], [0, 0, 3]])
    expected = Polynomial(("x", "y"), [[0, 0], [0, 2], [2, 0]], [1.0, 2.0, 3.0])
    assert sigma.value(z).allclose(expected)


# ---------------------------------------------------------------------- constraints
def test_add_sos_rows_and_gram_block():
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    con = prog.add_sos(x**4 + 2 * x**2 + 1 - t)
    assert con.name == "sos0" and con.gram.k == 3 and con.gram.start == 2
    assert prog.n_cols == 2 + 6
    A = prog.equality_system()
    assert A.shape == (5, prog.n_cols)  # one row per coefficient of 1, x, …, x⁴
    assert (con.rows.start, con.rows.stop) == (0, 5)
    # t = 0, Q = diag(1, 2, 1) satisfies the identity exactly
    z = unit_z(prog)
    put_gram(z, con.gram, np.diag([1.0, 2.0, 1.0]))
    np.testing.assert_allclose(A @ z, 0.0)
    z[1] = 1.0  # t = 1 breaks the constant coefficient by 1
    assert np.max(np.abs(A @ z)) == pytest.approx(1.0)


def test_putinar_multipliers():
    prog = SOSProgram([x])
    con = prog.add_sos(1 + x - x**2, on=SemialgebraicSet([x * (1 - x), 1 - x**2]))
    assert [b.name for _, b in con.multipliers] == ["sos0.sigma1", "sos0.sigma2"]
    assert [b.k for _, b in con.multipliers] == [1, 1]  # degree 2 − 2 = 0: constants
    assert [g.degree() for g, _ in con.multipliers] == [2, 2]
    wider = prog.add_sos(1 + x - x**2, on=SemialgebraicSet([x * (1 - x)]), multiplier_degree=2)
    assert wider.multipliers[0][1].k == 2  # σ1 in span{1, x}²
    assert wider.gram.basis.labels() == ["1", "x", "x^2"]  # σ0 must now reach degree 4


def test_equality_multipliers():
    s, c = sp.symbols("s c")
    prog = SOSProgram([s, c])
    con = prog.add_sos(s + c + 2, on=SemialgebraicSet(equalities=[s**2 + c**2 - 1]))
    (h, lam), = con.equality_multipliers
    assert lam.shape == (1, 1) and lam.degree() == 0 and h.degree() == 2
    assert con.multipliers == []
    circle = SemialgebraicSet(equalities=[s**2 + c**2 - 1])
    mat = prog.add_sos_matrix(sp.eye(2) * (s + 2), on=circle)
    lam2 = mat.equality_multipliers[0][1]
    assert lam2.shape == (2, 2) and (lam2 - lam2.T).n_terms == 0


def test_add_psd_and_linear_constraints():
    prog = SOSProgram([x])
    S = prog.new_symmetric("S", 2)
    a = prog.new_scalar("a")
    block = prog.add_psd(S - np.eye(2), name="S_minus_I")
    prog.add_inequality(a - 1)
    prog.add(a <= 3)
    rows = prog.add_equality(S[0, 1] - a + 1)
    assert block.k == 2 and block.name == "S_minus_I" and rows == slice(3, 4)
    z = unit_z(prog)
    z[1:4] = [3.0, 1.0, 3.0]  # S = [[3, 1], [1, 3]]
    z[4] = 2.0  # a
    put_gram(z, block, [[2.0, 1.0], [1.0, 2.0]])
    np.testing.assert_allclose(prog.equality_system() @ z, 0.0)
    np.testing.assert_allclose(prog.inequality_system() @ z, [1.0, 1.0])  # a − 1, 3 − a


def test_objective_vector():
    prog = SOSProgram([x])
    a, b = prog.new_scalar("a"), prog.new_scalar("b")
    prog.maximize(2 * a - b + 5)
    assert prog.sense == "max"
    np.testing.assert_allclose(prog.objective_vector(), [5.0, 2.0, -1.0])
    prog.minimize(b)
    assert prog.sense == "min"
    np.testing.assert_allclose(prog.objective_vector(), [0.0, 0.0, 1.0])


def test_zero_polynomial_has_an_empty_gram():
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    con = prog.add_sos(t - t)
    assert con.gram.k == 0 and prog.psd_blocks == [] and prog.n_cols == 2


def test_failed_constraint_leaves_the_program_unchanged():
    prog = SOSProgram([x, y])
    prog.new_scalar("t")
    def state():
        return (prog.n_cols, len(prog.psd_blocks), len(prog.free_blocks), prog._n_eq,
                set(prog._names))

    before = state()
    with pytest.raises(DegreeError):
        prog.add_sos(x**3 + y**2)
    with pytest.raises(VariableError):
        prog.add_sos(x**2 + 1, on=SemialgebraicSet([1 - x**2], [w]))
    with pytest.raises(SOSError):
        prog.add_psd(sp.Matrix([[x, 0], [0, 1]]))
    assert state() == before
    assert prog.add_sos(x**2 + 1).name == "sos0"  # the default name is still free
    assert prog.add_psd(np.eye(2)).name == "psd1"


# ---------------------------------------------------------------------- errors
ERRORS = [
    ("non-polynomial", lambda p: p.add_sos(sp.sin(x) + x**2), NotPolynomialError, r"term sin\(x\)"),
    ("undeclared variable", lambda p: p.add_sos(x**2 + w**2), VariableError,
     r"\['w'\] appear in the expression but are not indeterminates"),
    ("odd degree", lambda p: p.add_sos(x**3 + y**2 + 1), DegreeError,
     r"degree 3 is odd.*odd leading term x\^3"),
    ("odd degree, mixed term", lambda p: p.add_sos(x**2 * y + 1), DegreeError,
     r"leading term x\^2\*y"),
    ("not symmetric", lambda p: p.add_sos_matrix(sp.Matrix([[x**2, x + 1], [x, 1]])),
     NotSymmetricError, r"entry \((0, 1|1, 0)\) differs from its transpose"),
    ("not square", lambda p: p.add_sos_matrix(sp.Matrix([[x**2, x + 1]])), NotSymmetricError,
     r"square matrix, got shape \(1, 2\)"),
    ("scalar to add_sos_matrix", lambda p: p.add_sos_matrix(x**2), NotSymmetricError,
     r"shape \(\)"),
    ("matrix to add_sos", lambda p: p.add_sos(sp.eye(2)), SOSError, "use add_sos_matrix"),
    ("psd in x", lambda p: p.add_psd(sp.Matrix([[x, 0], [0, 1]])), SOSError,
     r"add_psd must not depend on the indeterminates \(it has a term in x\); use add_sos_matrix"),
    ("psd not symmetric", lambda p: p.add_psd(np.array([[1.0, 2.0], [0.0, 1.0]])),
     NotSymmetricError, r"entry \((0, 1|1, 0)\)"),
    ("inequality in x", lambda p: p.add_inequality(x * y - 1), SOSError,
     r"term in x\*y\); use add_sos"),
    ("objective in x", lambda p: p.maximize(x), SOSError, "the objective must not depend"),
    ("matrix objective", lambda p: p.minimize(np.eye(2)), SOSError, r"scalar, got shape \(2, 2\)"),
    ("wrong type", lambda p: p.add_sos("x**2"), SOSError, "cannot use an object of type str"),
    ("odd sos polynomial", lambda p: p.new_sos_polynomial("s", 3), DegreeError,
     "even degree, got 3"),
    ("negative degree", lambda p: p.new_polynomial("q", -1), DegreeError,
     "degree must be a non-negative integer, got -1"),
    ("no degree", lambda p: p.new_polynomial("q"), SOSError, r"give degree=\.\.\. or basis="),
    ("basis columns", lambda p: p.new_polynomial("q", basis=[[1, 0, 0]]), SOSError,
     r"2 columns .* got shape \(1, 3\)"),
    ("polynomial in other variables", lambda p: p.new_polynomial("q", 2, variables=[w]),
     VariableError, r"variables \['w'\] are not indeterminates"),
    ("bad matrix shape", lambda p: p.new_polynomial_matrix("M", (2, 0), 1), SOSError,
     r"positive sizes, got \(2, 0\)"),
    ("symmetric not square", lambda p: p.new_polynomial_matrix("M", (2, 3), 1, symmetric=True),
     SOSError, r"must be square, got shape \(2, 3\)"),
    ("symmetric size", lambda p: p.new_symmetric("S", 0), SOSError, "positive integer, got 0"),
    ("odd multiplier degree", lambda p: p.add_sos(x**2 + 1, on=SemialgebraicSet([1 - x**2]),
                                                  multiplier_degree=3),
     DegreeError, "multiplier_degree must be even and >= 0, got 3"),
    ("set in other variables", lambda p: p.add_sos(x**2 + 1, on=SemialgebraicSet([1 - w**2])),
     VariableError, r"inequalities\[0\] = 1 - w\*\*2 uses \['w'\]"),
    ("non-polynomial set", lambda p: p.add_sos(x**2 + 1, on=SemialgebraicSet([sp.cos(x)])),
     NotPolynomialError, r"term cos\(x\)"),
    ("set of strings", lambda p: p.add_sos(x**2 + 1, on=SemialgebraicSet(equalities=["x"])),
     SOSError, r"equalities\[0\] = 'x' is not a polynomial expression"),
    ("matrix in a set", lambda p: p.add_sos(x**2 + 1, on=SemialgebraicSet([sp.eye(2)])), SOSError,
     r"inequalities\[0\] must be a scalar polynomial, got shape \(2, 2\)"),
    ("duplicate name", lambda p: (p.new_scalar("t"), p.new_scalar("t")), SOSError,
     "a decision variable named 't' already exists"),
    ("name of a constraint", lambda p: (p.add_sos(x**2, name="c"), p.new_scalar("c")), SOSError,
     "named 'c' already exists"),
]


@pytest.mark.parametrize("build, error, match", [e[1:] for e in ERRORS], ids=[e[0] for e in ERRORS])
def test_modelling_errors(build, error, match):
    prog = SOSProgram([x, y])
    with pytest.raises(error, match=match) as info:
        build(prog)
    assert isinstance(info.value, ValueError)


def test_set_with_decision_variables():
    prog = SOSProgram([x])
    a = prog.new_scalar("a")
    with pytest.raises(SOSError, match=r"inequalities\[0\] contains decision variables"):
        prog.add_sos(x**2 + 1, on=SemialgebraicSet([a * x]))


def test_foreign_decision_variable():
    prog, other = SOSProgram([x]), SOSProgram([x])
    t = other.new_scalar("t")
    with pytest.raises(ForeignVariableError, match="two different SOSProgram"):
        prog.add_sos(x**2 - t)
    with pytest.raises(ForeignVariableError):
        prog.maximize(t)


@pytest.mark.parametrize("variables, match", [
    ([x, "x"], r"duplicate indeterminates in \['x', 'x'\]"),
    ([x, 1], "must be sympy Symbols or names, got 1"),
])
def test_bad_indeterminates(variables, match):
    with pytest.raises(VariableError, match=match):
        SOSProgram(variables)


def test_empty_program():
    with pytest.raises(EmptyProgramError, match="no constraints and no objective"):
        SOSProgram([x]).solve()
    prog = SOSProgram([x])
    prog.new_scalar("t")  # a variable alone is still an empty program
    with pytest.raises(EmptyProgramError):
        prog.solve()


def test_unknown_solver_is_named():
    prog = SOSProgram([x])
    prog.add_sos(x**2 + 1)
    with pytest.raises(ValueError, match="solver 'nope' is not installed"):
        prog.solve("nope")


def test_sympy_symbols_and_names_are_interchangeable():
    by_symbol, by_name = SOSProgram([x, y]), SOSProgram(["x", "y"])
    a = by_symbol.add_sos(x**2 + y**2)
    b = by_name.add_sos(x**2 + y**2)
    assert by_symbol.variables == by_name.variables == ("x", "y")
    assert a.basis.labels() == b.basis.labels()
    assert (by_symbol.equality_system() != by_name.equality_system()).nnz == 0
