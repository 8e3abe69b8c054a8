"""Residual reports and SOSResult accessors on hand-computed decision vectors (no solver)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from sos_sim.poly import Polynomial, from_sympy
from sos_sim.sos import ForeignVariableError, GramMatrix, SemialgebraicSet, SOSProgram, SOSResult
from sos_sim.sos.constraints import PSDBlock
from sos_sim.sos.result import Attempt, constraint_reports

x, y = sp.symbols("x y")


def unit_z(prog: SOSProgram) -> np.ndarray:
    z = np.zeros(prog.n_cols)
    z[0] = 1.0
    return z


def put_gram(z: np.ndarray, block: PSDBlock, entries: dict[tuple[str, str], float]) -> None:
    """Gram entries by basis labels, written to the block's upper-triangle columns."""
    labels = block.basis.labels()
    Q = np.zeros((block.k, block.k))
    for (a, b), v in entries.items():
        i, j = labels.index(a), labels.index(b)
        Q[i, j] = Q[j, i] = v
    i, j = np.triu_indices(block.k)
    z[block.columns] = Q[i, j]


def canned(prog: SOSProgram, z: np.ndarray, status: str = "optimal") -> SOSResult:
    res = SOSResult(status, "canned", None, "", None, z if status == "optimal" else None, prog)
    if res.z is not None:
        res.reports = constraint_reports(prog, z)
        if prog.objective is not None:
            res.objective = float(prog.objective_vector() @ z)
    return res


# ---------------------------------------------------------------------- constraint_reports
@pytest.fixture
def square():
    """x⁴ + 2x² + 1 over the basis [1, x, x²]."""
    prog = SOSProgram([x])
    con = prog.add_sos(x**4 + 2 * x**2 + 1, name="square")
    assert con.basis.labels() == ["1", "x", "x^2"]
    return prog, con


@pytest.mark.parametrize("a", [0.0, 0.5, 1.0])
def test_correct_gram_has_zero_residual(square, a):
    prog, con = square
    z = unit_z(prog)
    put_gram(z, con.gram, {("1", "1"): 1, ("x", "x"): 2 - 2 * a, ("1", "x^2"): a,
                           ("x^2", "x^2"): 1})
    (r,) = constraint_reports(prog, z)
    assert r.name == "square" and r.basis == ["1", "x", "x^2"] and r.gram_size == 3
    assert r.basis_rule == "newton+diagonal"
    assert r.residual == 0.0 and r.relative_residual == 0.0
    assert r.min_eigenvalue == pytest.approx(np.linalg.eigvalsh(
        [[1, 0, a], [0, 2 - 2 * a, 0], [a, 0, 1]]).min())
    assert r.min_eigenvalue >= -1e-12
    assert r.multiplier_min_eigenvalues == []


def test_wrong_gram_has_a_residual(square):
    prog, con = square
    z = unit_z(prog)
    put_gram(z, con.gram, {("1", "1"): 1, ("x", "x"): 1, ("x^2", "x^2"): 1})  # 1 + x² + x⁴
    (r,) = constraint_reports(prog, z)
    assert r.residual == pytest.approx(1.0)  # the x² coefficient
    assert r.relative_residual == pytest.approx(0.5)  # over max |coefficient of p| = 2


def test_matching_but_indefinite_gram_is_caught_by_the_eigenvalue(square):
    prog, con = square
    z = unit_z(prog)
    put_gram(z, con.gram, {("1", "1"): 1, ("x", "x"): -2, ("1", "x^2"): 2, ("x^2", "x^2"): 1})
    (r,) = constraint_reports(prog, z)
    assert r.residual == 0.0
    assert r.min_eigenvalue == pytest.approx(-2.0)


def test_bound_with_decision_variable():
    prog = SOSProgram([x, y])
    t = prog.new_scalar("t")
    con = prog.add_sos(x**4 - 3 * x**2 + y**2 + 1 - t)
    z = unit_z(prog)
    put_gram(z, con.gram, {("1", "1"): 2.25, ("1", "x^2"): -1.5, ("x^2", "x^2"): 1, ("y", "y"): 1})
    z[1] = -1.25
    assert constraint_reports(prog, z)[0].residual == pytest.approx(0.0, abs=1e-15)
    z[1] = -1.0  # a bound that the Gram matrix does not match
    assert constraint_reports(prog, z)[0].residual == pytest.approx(0.25)


def test_putinar_certificate():
    # 1 + x − x² − 1 = σ0 + σ1 x(1 − x) with σ0 = 0, σ1 = 1
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    con = prog.add_sos(1 + x - x**2 - t, on=SemialgebraicSet([x * (1 - x)]))
    sigma1 = con.multipliers[0][1]
    z = unit_z(prog)
    z[1] = 1.0
    put_gram(z, sigma1, {("1", "1"): 1.0})
    (r,) = constraint_reports(prog, z)
    assert r.residual == 0.0 and r.multiplier_min_eigenvalues == [1.0]
    put_gram(z, sigma1, {("1", "1"): 0.5})  # half the multiplier leaves 0.5 (x − x²)
    (r,) = constraint_reports(prog, z)
    assert r.residual == pytest.approx(0.5) and r.multiplier_min_eigenvalues == [0.5]


def test_matrix_certificates():
    good = SOSProgram([x])
    con = good.add_sos_matrix(sp.Matrix([[x**2 + 1, x], [x, 1]]))
    z = unit_z(good)
    put_gram(z, con.gram, {("v0*1", "v0*1"): 1, ("v0*x", "v0*x"): 1, ("v0*x", "v1*1"): 1,
                           ("v1*1", "v1*1"): 1})
    (r,) = constraint_reports(good, z)
    assert r.residual == 0.0 and r.min_eigenvalue == pytest.approx(0.0, abs=1e-12)
    # [[x², x + 1], [x + 1, 1]]: the basis [v0 x, v1] cannot produce the constant 1 of entry (0, 1)
    bad = SOSProgram([x])
    con = bad.add_sos_matrix(sp.Matrix([[x**2, x + 1], [x + 1, 1]]))
    z = unit_z(bad)
    put_gram(z, con.gram, {("v0*x", "v0*x"): 1, ("v0*x", "v1*1"): 1, ("v1*1", "v1*1"): 1})
    (r,) = constraint_reports(bad, z)
    assert r.residual == pytest.approx(1.0)


def test_reports_of_several_constraints_in_order():
    prog = SOSProgram([x])
    prog.add_sos(x**2 + 1, name="first")
    prog.add_sos(x**2, name="second")
    reports = constraint_reports(prog, unit_z(prog))
    assert [r.name for r in reports] == ["first", "second"]
    assert [r.residual for r in reports] == [1.0, 1.0]


# ---------------------------------------------------------------------- SOSResult
@pytest.fixture
def solved():
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    S = prog.new_symmetric("S", 2)
    p = prog.new_polynomial("p", 1)
    con = prog.add_sos(x**2 + 2 - t, on=SemialgebraicSet([1 - x**2]), name="bound")
    prog.maximize(t)
    z = unit_z(prog)
    z[1] = 2.0  # t
    z[2:5] = [1.0, 0.5, 3.0]  # S = [[1, 0.5], [0.5, 3]]
    z[5:7] = [4.0, -1.0]  # p = 4 − x
    put_gram(z, con.gram, {("x", "x"): 1.0})  # σ0 = x², σ1 = 0
    return canned(prog, z), {"t": t, "S": S, "p": p, "con": con}


def test_value_of_scalars_matrices_and_polynomials(solved):
    res, h = solved
    assert res.solved and res.value(h["t"]) == 2.0 and isinstance(res.value(h["t"]), float)
    assert res.value(2 * h["t"] + 1) == 5.0
    np.testing.assert_array_equal(res.value(h["S"]), [[1.0, 0.5], [0.5, 3.0]])
    p = res.value(h["p"])
    assert isinstance(p, Polynomial) and p.allclose(from_sympy(4 - x, ["x"]))
    assert res.value(x * h["t"]).allclose(from_sympy(2 * x, ["x"]))
    assert res.value(sp.Integer(3)) == 3.0
    assert isinstance(res.polynomial(h["t"]), Polynomial)
    assert res.objective == 2.0


def test_gram_of_sigma0_and_multipliers(solved):
    res, h = solved
    con = h["con"]
    G = res.gram(con)
    assert isinstance(G, GramMatrix) and G.basis is con.gram.basis
    labels = G.basis.labels()
    expected = np.zeros((len(labels), len(labels)))
    expected[labels.index("x"), labels.index("x")] = 1.0
    np.testing.assert_array_equal(G.Q, expected)
    assert G.to_polynomial()[0, 0].allclose(from_sympy(x**2, ["x"]))
    np.testing.assert_array_equal(res.gram(con, 1).Q, [[0.0]])
    np.testing.assert_array_equal(res.gram(con.multipliers[0][1]).Q, [[0.0]])
    with pytest.raises(IndexError, match="multiplier must be in 0..1 for 'bound'"):
        res.gram(con, 2)
    assert res.report(con).residual == 0.0


def test_reports_and_summary(solved):
    res, h = solved
    (r,) = res.reports
    assert r.name == "bound" and r.residual == 0.0 and r.multiplier_min_eigenvalues == [0.0]
    text = res.summary()
    assert text.startswith("status: optimal (solver canned: None)")
    assert "objective: 2" in text and "bound: Gram" in text and "residual 0" in text
    assert str(res) == text


def test_summary_lists_fallback_attempts(solved):
    res, _ = solved
    secs = {"compile": 0.0, "canonicalize": 0.0, "solve": 0.0}
    res.attempts = [Attempt("CLARABEL", "auto", "solver_error", "InsufficientProgress", "", secs),
                    Attempt("SCS", "auto", "optimal", "solved", "", secs)]
    assert "attempts: CLARABEL/auto: solver_error; SCS/auto: optimal" in res.summary()


def test_report_of_an_unknown_constraint(solved):
    res, _ = solved
    other = SOSProgram([x]).add_sos(x**2, name="elsewhere")
    with pytest.raises(KeyError, match="elsewhere"):
        res.report(other)


def test_no_point_means_no_values(solved):
    res, h = solved
    failed = canned(res.program, res.z, status="infeasible")
    assert not failed.solved
    with pytest.raises(RuntimeError, match="returned no point \\(status infeasible"):
        failed.value(h["t"])
    with pytest.raises(RuntimeError, match="no point"):
        failed.gram(h["con"])


def test_value_of_an_unsupported_object(solved):
    res, _ = solved
    with pytest.raises(TypeError, match="cannot evaluate an object of type dict"):
        res.value({})


def test_value_of_another_programs_variable(solved):
    res, _ = solved
    other = SOSProgram([x]).new_scalar("u")
    with pytest.raises(ForeignVariableError, match="another SOSProgram"):
        res.value(other)
    with pytest.raises(ForeignVariableError):
        res.polynomial(other * x)
