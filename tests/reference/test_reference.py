"""Run the reference problems: canned certificates without a solver, then Clarabel and SCS."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from sos_sim.poly import from_sympy, to_sympy
from sos_sim.sos.result import constraint_reports


def _load_problems():
    """Import ``problems.py`` next to this file whatever pytest's import mode."""
    name = "sos_reference_problems"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name("problems.py"))
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


P = _load_problems()

RESIDUAL_TOL = 1e-7  # relative residual of the polynomial identity
EIG_TOL = 1e-6  # Gram matrices may be this far below PSD


def _ids(funcs):
    return [f.__name__ for f in funcs]


def check_reports(res, tol=RESIDUAL_TOL, eig_tol=EIG_TOL):
    assert res.reports, "a solved program has one report per SOS constraint"
    for r in res.reports:
        assert r.relative_residual < tol, f"{r.name}: relative residual {r.relative_residual:.3g}"
        assert r.min_eigenvalue > -eig_tol, f"{r.name}: Gram min eigenvalue {r.min_eigenvalue:.3g}"
        for k, lam in enumerate(r.multiplier_min_eigenvalues):
            assert lam > -eig_tol, f"{r.name}: multiplier {k + 1} min eigenvalue {lam:.3g}"


def check_answer(ref, res):
    assert res.status == ref.status, f"{ref.name}: {res.summary()}"
    if ref.status != "optimal":
        assert res.z is None and res.reports == []
        return
    check_reports(res)
    if ref.objective is not None:
        assert res.value(ref.objective) == pytest.approx(ref.value, abs=ref.tol)
        assert res.objective == pytest.approx(ref.value, abs=ref.tol)


# ---------------------------------------------------------------------- no solver
@pytest.mark.parametrize("build", P.WITH_CERTIFICATE, ids=_ids(P.WITH_CERTIFICATE))
def test_canned_certificate_is_exact(build):
    ref = build()
    z = ref.certificate()
    assert z.shape == (ref.program.n_cols,) and z[0] == 1.0
    reports = constraint_reports(ref.program, z)
    assert len(reports) == len(ref.program.sos_constraints)
    for r in reports:
        assert r.residual < 1e-12
        assert r.min_eigenvalue > -1e-12
        assert all(lam > -1e-12 for lam in r.multiplier_min_eigenvalues)
    if ref.objective is not None:
        assert ref.program.objective_vector() @ z == pytest.approx(ref.value, abs=1e-12)


@pytest.mark.parametrize("build", P.WITH_CERTIFICATE, ids=_ids(P.WITH_CERTIFICATE))
def test_perturbed_certificate_has_a_residual(build):
    ref = build()
    z = ref.certificate()
    block = ref.program.sos_constraints[0].gram
    z[block.start] += 0.5  # the (0, 0) Gram entry
    worst = max(r.residual for r in constraint_reports(ref.program, z))
    assert worst == pytest.approx(0.5)


def test_every_problem_has_a_known_answer():
    for build in P.ALL:
        ref = build()
        assert ref.status in ("optimal", "infeasible")
        assert (ref.objective is None) == (ref.value is None)
        assert ref.program.sos_constraints, ref.name


# ---------------------------------------------------------------------- Clarabel
@pytest.mark.solver
@pytest.mark.parametrize("build", P.ALL, ids=_ids(P.ALL))
def test_clarabel(build):
    ref = build()
    res = ref.program.solve()
    check_answer(ref, res)
    assert res.attempts[0].solver == "CLARABEL"


@pytest.mark.solver
def test_quartic_gram_is_the_unique_certificate():
    ref = P.quartic_lower_bound()
    res = ref.program.solve()
    G = res.gram(ref.constraints["bound"])
    labels = G.basis.labels()
    expected = np.zeros((4, 4))
    for (a, b), v in {("1", "1"): 2.25, ("1", "x^2"): -1.5, ("x^2", "x^2"): 1.0,
                      ("y", "y"): 1.0}.items():
        i, j = labels.index(a), labels.index(b)
        expected[i, j] = expected[j, i] = v
    np.testing.assert_allclose(G.Q, expected, atol=1e-6)
    target = from_sympy(P.x**4 - 3 * P.x**2 + P.y**2 + sp.Rational(9, 4), ["x", "y"])
    assert G.to_polynomial()[0, 0].allclose(target, atol=1e-6)


@pytest.mark.solver
def test_interval_needs_the_multiplier():
    ref = P.interval_bound()
    res = ref.program.solve()
    con = ref.constraints["bound"]
    # p − 1 = x − x² = σ0 + σ1 x(1 − x) forces σ1 = 1 and σ0 = 0
    np.testing.assert_allclose(res.gram(con, 1).Q, [[1.0]], atol=1e-6)
    np.testing.assert_allclose(res.gram(con).Q, np.zeros((2, 2)), atol=1e-6)
    assert res.report(con).multiplier_min_eigenvalues == [pytest.approx(1.0, abs=1e-6)]


@pytest.mark.solver
def test_circle_multiplier():
    ref = P.circle_bound()
    res = ref.program.solve()
    lam = ref.constraints["bound"].equality_multipliers[0][1]
    np.testing.assert_allclose(res.value(lam), [[-1 / math.sqrt(2)]], atol=1e-5)


@pytest.mark.solver
def test_lyapunov_function_decreases_on_samples():
    ref = P.moore_greitzer_lyapunov()
    res = ref.program.solve()
    check_answer(ref, res)
    # Independent of the engine's AffineExpr.diff: differentiate V with sympy.
    x1, x2 = P.x1, P.x2
    V = to_sympy(res.polynomial(ref.handles["V"]), [x1, x2])
    Vdot = sp.diff(V, x1) * P.MOORE_GREITZER[0] + sp.diff(V, x2) * P.MOORE_GREITZER[1]
    f_V, f_Vdot = sp.lambdify((x1, x2), V, "numpy"), sp.lambdify((x1, x2), Vdot, "numpy")
    pts = np.random.default_rng(0).uniform(-3, 3, size=(2000, 2))
    pts = pts[np.linalg.norm(pts, axis=1) > 1e-2]
    r2 = (pts**2).sum(axis=1)
    assert np.all(f_V(pts[:, 0], pts[:, 1]) >= 0.999e-3 * r2)
    assert np.all(f_Vdot(pts[:, 0], pts[:, 1]) <= -0.999e-3 * r2)
    assert f_V(0.0, 0.0) == pytest.approx(0.0, abs=1e-12)
    # the engine's own V̇ agrees with sympy's
    engine = res.polynomial(ref.handles["Vdot"]).evaluate(pts)
    np.testing.assert_allclose(engine, f_Vdot(pts[:, 0], pts[:, 1]), rtol=1e-9, atol=1e-9)


# ---------------------------------------------------------------------- SCS
SCS_PROBLEMS = (P.quartic_lower_bound, P.circle_bound, P.motzkin)


@pytest.mark.solver
@pytest.mark.parametrize("build", SCS_PROBLEMS, ids=_ids(SCS_PROBLEMS))
def test_scs(build):
    ref = build()
    res = ref.program.solve("scs")
    assert res.attempts[0].solver == "SCS"
    check_answer(ref, res)
