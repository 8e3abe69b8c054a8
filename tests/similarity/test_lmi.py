"""The Theorem 1 matrix as an SOS expression: blocks, Schur form, Ẇ, Killing, congruence,
and the polynomial data (box products, sin/cos charts, interval parameters, vertices)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from sos_sim.similarity import Constants, evaluate_at, killing_residual, metric_derivative, \
    polynomial_data, theorem1_matrix
from sos_sim.similarity.build import vertex_modes
from sos_sim.similarity.lmi import Congruence
from sos_sim.similarity.problem import Chart
from sos_sim.sos import SOSProgram
from sos_sim.systems import Domain, System, composite, real_symbol


def _pair():
    """Σ1: 2 states, 1 input, 1 disturbance; Σ2: 2 states, driving qd = 1 (constant Ed)."""
    s1 = System(["a1", "a2"], ["u1"], ["a2", "-a1 - 2*a2 + u1 + 0.5*d1"], ["a1"], ["d1"])
    s2 = System(["b1", "b2"], ["u2"], ["b2", "-3*b1 - b2 + 2*u2"], ["b1"], driving=[[0], [1]])
    return composite(s1, s2)


def _random_point(prog, rng):
    return np.r_[1.0, rng.normal(size=prog.n_cols - 1)]


def _num(M):
    return np.array(M, dtype=float)


def _numpy_theorem1(comp, W, Y, g, d, mu, eta):
    A, B, C, D, E = (_num(X) for X in (comp.A, comp.B, comp.C, comp.D, comp.E))
    X = -W @ A.T - A @ W - E @ Y - Y.T @ E.T
    G = C @ W + D @ Y
    p, qd, nw = comp.p, comp.qd, comp.nw
    Rinv = np.diag([1.0] * p + [1 / eta] * qd)
    Q = comp.Q(g, d, mu)
    return np.block([[X, G.T, B], [G, Rinv, np.zeros((p + qd, nw))],
                     [B.T, np.zeros((nw, p + qd)), Q]])


def test_full_matrix_matches_numpy():
    comp = _pair()
    prog = SOSProgram([])
    W = prog.new_symmetric("W", comp.n)
    Y = prog.new_polynomial_matrix("Y", (comp.qd, comp.n), degree=0)
    consts = Constants(0.3, 0.2, 0.1, 1 / 0.5)
    M, info = theorem1_matrix(comp.A, comp.B, comp.C, comp.D, comp.E, W, None, Y, consts,
                              comp.Q_basis(), schur=False)
    assert (info.size, info.full_size, info.schur) == (4 + 1 + 1 + 3, 9, "")
    z = _random_point(prog, np.random.default_rng(0))
    Wv, Yv = W.value(z).coefficients[0], Y.value(z).coefficients[0]
    assert np.allclose(M.value(z).coefficients[0], _numpy_theorem1(comp, Wv, Yv, .3, .2, .1, .5))


def test_schur_form_is_the_complement_of_Q():
    comp = _pair()
    prog = SOSProgram([])
    W = prog.new_symmetric("W", comp.n)
    Y = prog.new_polynomial_matrix("Y", (comp.qd, comp.n), degree=0)
    consts = Constants(0.3, 0.2, 0.1, 2.0)
    S, info = theorem1_matrix(comp.A, comp.B, comp.C, comp.D, comp.E, W, None, Y, consts,
                              comp.Q_basis())
    assert info.schur == "full" and info.size == 6 and info.full_size == 9
    z = _random_point(prog, np.random.default_rng(1))
    Wv, Yv = W.value(z).coefficients[0], Y.value(z).coefficients[0]
    full = _numpy_theorem1(comp, Wv, Yv, .3, .2, .1, .5)
    k = info.size
    expected = full[:k, :k] - full[:k, k:] @ np.linalg.inv(full[k:, k:]) @ full[k:, :k]
    assert np.allclose(S.value(z).coefficients[0], expected)


def test_partial_schur_removes_only_the_fixed_block_of_Q():
    """γ free, δ and μ fixed: the disturbance rows (μ I) are a constant block decoupled from the
    input rows, and the partial Schur complement over them matches numpy's."""
    comp = _pair()
    prog = SOSProgram([])
    W = prog.new_symmetric("W", comp.n)
    Y = prog.new_polynomial_matrix("Y", (comp.qd, comp.n), degree=0)
    g, rho = prog.new_scalar("gamma"), prog.new_scalar("rho")
    S, info = theorem1_matrix(comp.A, comp.B, comp.C, comp.D, comp.E, W, None, Y,
                              Constants(g, 0.2, 0.1, rho), comp.Q_basis())
    assert info.schur == "partial" and info.size == 8 and info.full_size == 9
    z = _random_point(prog, np.random.default_rng(5))
    gv, rv = g.value(z).coefficients[0], rho.value(z).coefficients[0]
    Wv, Yv = W.value(z).coefficients[0], Y.value(z).coefficients[0]
    full = _numpy_theorem1(comp, Wv, Yv, gv, .2, .1, 1 / rv)
    keep, f = list(range(8)), [8]
    expected = full[np.ix_(keep, keep)] - full[np.ix_(keep, f)] @ np.linalg.inv(
        full[np.ix_(f, f)]) @ full[np.ix_(f, keep)]
    assert np.allclose(S.value(z).coefficients[0], expected)


def test_no_partial_schur_when_every_row_of_Q_has_a_free_constant():
    comp = _pair()
    prog = SOSProgram([])
    W = prog.new_symmetric("W", comp.n)
    Y = prog.new_polynomial_matrix("Y", (comp.qd, comp.n), degree=0)
    g, mu = prog.new_scalar("gamma"), prog.new_scalar("mu")
    _, info = theorem1_matrix(comp.A, comp.B, comp.C, comp.D, comp.E, W, None, Y,
                              Constants(g, 0.2, mu, 2.0), comp.Q_basis())
    assert info.schur == "" and info.size == 9


def test_free_constants_make_Q_a_decision():
    comp = _pair()
    prog = SOSProgram([])
    W = prog.new_symmetric("W", comp.n)
    Y = prog.new_polynomial_matrix("Y", (comp.qd, comp.n), degree=0)
    g, rho = prog.new_scalar("gamma"), prog.new_scalar("rho")
    M, info = theorem1_matrix(comp.A, comp.B, comp.C, comp.D, comp.E, W, None, Y,
                              Constants(g, 0.2, 0.1, rho), comp.Q_basis(), schur=False)
    assert not info.schur and info.size == 9
    z = _random_point(prog, np.random.default_rng(2))
    gv, rv = g.value(z).coefficients[0], rho.value(z).coefficients[0]
    Wv, Yv = W.value(z).coefficients[0], Y.value(z).coefficients[0]
    assert np.allclose(M.value(z).coefficients[0],
                       _numpy_theorem1(comp, Wv, Yv, gv, .2, .1, 1 / rv))


def test_metric_derivative_on_a_circle_chart():
    """W(sin th, cos th, x): Ẇ = (c ∂W/∂s − s ∂W/∂c) f_th + ∂W/∂x f_x."""
    th, x, s, c = (real_symbol(n) for n in ("th", "x", "s", "c"))
    prog = SOSProgram([s, c, x])
    W = prog.new_polynomial_matrix("W", (2, 2), degree=2, symmetric=True)
    charts = {th: Chart(th, (s, c)), x: Chart(x, (x,))}
    f = {th: x + 1, x: -x + s}
    Wdot = metric_derivative(W, f, charts)
    z = _random_point(prog, np.random.default_rng(3))
    Wp = W.value(z)
    th0, x0 = 0.4, -0.3
    point = {"s": np.sin(th0), "c": np.cos(th0), "x": x0}
    h = 1e-6
    # finite difference of t -> W(sin th(t), cos th(t), x(t)) along f
    f_th, f_x = x0 + 1, -x0 + np.sin(th0)

    def W_at(t):
        return Wp.evaluate({"s": np.sin(th0 + t * f_th), "c": np.cos(th0 + t * f_th),
                            "x": x0 + t * f_x})[0]

    fd = (W_at(h) - W_at(-h)) / (2 * h)
    assert np.allclose(Wdot.value(z).evaluate(point)[0], fd, atol=1e-6)


def test_killing_residual_of_a_constant_column():
    x1, x2 = real_symbol("x1"), real_symbol("x2")
    prog = SOSProgram([x1, x2])
    charts = {x1: Chart(x1, (x1,)), x2: Chart(x2, (x2,))}
    W_ok = prog.new_polynomial_matrix("W1", (2, 2), degree=2, symmetric=True, variables=[x1])
    W_bad = prog.new_polynomial_matrix("W2", (2, 2), degree=2, symmetric=True, variables=[x2])
    column = {x1: sp.Integer(0), x2: sp.Integer(1)}
    J = np.zeros((2, 2))
    assert killing_residual(W_ok, column, J, charts).n_terms == 0
    assert killing_residual(W_bad, column, J, charts).n_terms > 0


def test_congruence_preserves_the_matrix():
    comp = _pair()
    rng = np.random.default_rng(4)
    T = np.eye(comp.n) + 0.3 * rng.normal(size=(comp.n, comp.n))
    cong = Congruence(T, s=0.25)
    prog = SOSProgram([])
    Wt = prog.new_symmetric("W", comp.n)
    Yt = prog.new_polynomial_matrix("Y", (comp.qd, comp.n), degree=0)
    from sos_sim.similarity.lmi import as_polynomial

    A, B, C, E = cong.apply(*(as_polynomial(X) for X in (comp.A, comp.B, comp.C, comp.E)))
    rho = 2.0
    Mt, _ = theorem1_matrix(A, B, C, comp.D, E, Wt, None, Yt,
                            Constants(.3, .2, .1, rho * cong.s ** 2), comp.Q_basis(), schur=False)
    z = _random_point(prog, rng)
    W = cong.recover_W(Wt.value(z)).coefficients[0]
    Y = cong.recover_Y(Yt.value(z)).coefficients[0]
    M = _numpy_theorem1(comp, W, Y, .3, .2, .1, 1 / rho)
    n, p, qd, nw = comp.n, comp.p, comp.qd, comp.nw
    S = np.diag(np.r_[np.ones(n + p), cong.s * np.ones(qd), np.ones(nw)])
    S[:n, :n] = cong.Ti
    assert np.allclose(Mt.value(z).coefficients[0], S @ M @ S.T)


def test_evaluate_at():
    x, y = real_symbol("x"), real_symbol("y")
    prog = SOSProgram([x, y])
    P = prog.new_polynomial_matrix("P", (2, 3), degree=2)
    z = _random_point(prog, np.random.default_rng(5))
    at = evaluate_at(P, {"x": 0.3, "y": -1.2})
    assert at.degree() <= 0
    assert np.allclose(at.value(z).coefficients[0], P.value(z).evaluate({"x": .3, "y": -1.2})[0])
    with pytest.raises(KeyError, match="no values"):
        evaluate_at(P, {"x": 0.3})


def test_polynomial_data_box_trig_and_parameters():
    s1 = System(["x1"], ["u1"], ["-x1 - x1*abs(x1) + u1"], ["x1"])
    s2 = System(["th", "w"], ["u2"], ["w", "-sin(th) - w + u2"], ["th"], driving=[[0], [1]])
    comp = composite(s1, s2)
    dom = Domain(box={"x1": (-2, 2), "th": ("-pi/3", "pi/3")})
    th = comp.x[1]
    pd = polynomial_data({"A": comp.A, "B": comp.B, "C": comp.C, "E": comp.E}, comp.f, comp.x,
                         [], [th], dom, order=list(comp.x) + list(comp.w))
    names = [v.name for v in pd.indeterminates]
    assert "sin_th" in names and "cos_th" in names and "p0" in names
    assert pd.charts[th].lifted
    (p0, sub, (lo, hi)), = pd.abstraction.parameters
    assert sub == sp.Abs(comp.x[0]) and lo <= 0 and hi >= 2
    texts = [str(g) for g in pd.inequalities]
    assert any("p0" in t for t in texts)
    assert pd.equalities == [pd.lift.new_symbols[th][0] ** 2 + pd.lift.new_symbols[th][1] ** 2 - 1]
    modes = vertex_modes(pd, set(pd.chart_symbols([th])))
    assert {v.name: m[0] for v, m in modes.items()} == {"p0": "affine"}
    basis = pd.basis([th], 2, names)
    c_col = names.index("cos_th")
    assert basis.shape[0] == 5 and basis[:, c_col].max() == 1  # 1, s, c, s², sc (c² = 1 - s²)


def test_sampled_check_catches_a_bad_metric():
    from sos_sim.poly import PolynomialMatrix
    from sos_sim.similarity import sampled_check

    s1 = System(["x1"], ["u1"], ["-x1 + u1"], ["x1"])
    s2 = System(["x2"], ["u2"], ["-x2 + u2"], ["x2"], driving=[[1]])
    comp = composite(s1, s2)
    consts = {"gamma": 1.0, "delta": 1.0, "mu": 1.0, "eta": 1.0}
    bad = PolynomialMatrix.constant(np.array([[1.0, 0.0], [0.0, -1.0]]))
    Y = PolynomialMatrix.constant(np.zeros((1, 2)))
    check = sampled_check(comp, Domain(), bad, Y, {}, consts, n=50)
    assert not check.passed and check.min_eigenvalue < 0 and "FAILED" in check.describe()
    moved = PolynomialMatrix(("x2",), [[0], [2]], np.array([np.eye(2), np.eye(2)]))
    check = sampled_check(comp, Domain(box={"x2": (-1, 1)}), moved, Y, {}, consts, n=50)
    assert check.killing_residual > 0.1 and not check.passed  # W varies along Ed's column


def test_auto_conditioning_retries_in_new_coordinates():
    """Direct failure -> relaxed solve -> target in coordinates from the relaxed W and rho."""
    from types import SimpleNamespace

    from sos_sim.poly import PolynomialMatrix
    from sos_sim.similarity.strategy import _solve
    from sos_sim.similarity.objective import objective_spec

    calls = []

    def fake_result(ok, z):
        return SimpleNamespace(solved=ok, status="optimal" if ok else "solver_error",
                               solver="FAKE", solver_status="x", z=z, timings={"solve": 0.0},
                               value=lambda e: 4.0, polynomial=lambda e: PolynomialMatrix.constant(
                                   np.diag([4.0, 9.0])))

    def make(spec, cong, coarse=False):
        calls.append((dict(spec.fixed), cong, coarse))
        ok = cong is not None
        z = None if len(calls) == 1 else np.zeros(1)
        program = SimpleNamespace(solve=lambda *a, **k: fake_result(ok, z))
        return SimpleNamespace(program=program, W=None, W_names=[], scalars={}, meaning={},
                               details={"gram_sizes": [4]})

    spec = objective_spec({"gamma": 0.1, "delta": 0.1, "mu": 0.1, "eta": 0.01}, None, None)
    built, res, cong, log = _solve(make, spec, "auto", "clarabel", {}, None, Domain())
    assert res.solved and len(calls) == 3
    assert calls[1][0]["gamma"] == pytest.approx(1.0) and calls[1][2] is True  # relaxed, coarse
    assert np.allclose(cong.T, np.diag([2.0, 3.0])) and cong.s == pytest.approx(0.1)
    assert len(log["attempts"]) == 3


def test_theorem1_for_a_polynomial_composite():
    """W(x1) quadratic: theorem1_for adds Ẇ along comp.f; compare with a finite difference."""
    from sos_sim.similarity import theorem1_for

    s1 = System(["x1"], ["u1"], ["-x1 - x1**3 + u1"], ["x1"])
    s2 = System(["x2"], ["u2"], ["-x2 + u2"], ["x2"], driving=[[1]])
    comp = composite(s1, s2)
    prog = SOSProgram(list(comp.x) + list(comp.w))
    W = prog.new_polynomial_matrix("W", (2, 2), degree=2, symmetric=True, variables=["x1"])
    Y = prog.new_polynomial_matrix("Y", (1, 2), degree=0)
    M, info = theorem1_for(comp, W, Y, Constants(1.0, 1.0, 1.0, 1.0), schur=False)
    assert info.size == 6
    z = _random_point(prog, np.random.default_rng(6))
    Wp, Yv = W.value(z), Y.value(z).coefficients[0]
    pt = {"x1": 0.3, "x2": -0.2, "u1": 0.5, "u2": 0.1}
    h = 1e-6
    f1 = -0.3 - 0.027 + 0.5
    def W_at(x1):
        return Wp.evaluate({**pt, "x1": x1})[0]

    Wdot = (W_at(0.3 + h * f1) - W_at(0.3 - h * f1)) / (2 * h)
    Wv = W_at(0.3)
    A = np.diag([-1 - 3 * 0.09, -1.0])
    E = np.array([[0.0], [1.0]])
    X = Wdot - Wv @ A.T - A @ Wv - E @ Yv - Yv.T @ E.T
    P = M.value(z)
    got = P.evaluate({k: pt[k] for k in P.variables})[0]
    assert np.allclose(got[:2, :2], X, atol=1e-6)
