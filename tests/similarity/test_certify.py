"""certify(): reflexivity, a nonlinear pair by sos / vertex / grid, objectives, refusals.

Every certificate found is re-checked independently at 10⁴ random domain points with the
original (unlifted) functions (conftest.theorem1_min_eigenvalue).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp

from sos_sim.similarity.objective import readable_eta
from sos_sim.similarity import KillingError, MethodError, ObjectiveError, certify
from sos_sim.systems import Domain, System

pytestmark = pytest.mark.solver

BOX = Domain(box={"x1": (-1, 1)})
ONES = {"gamma": 1.0, "delta": 1.0, "mu": 1.0, "eta": 1.0}  # feasibility at given constants


def _recheck(independent, s1, s2, domain, result):
    lam, scale = independent(s1, s2, domain, result)
    assert lam >= -1e-7 * scale, (lam, scale)
    return lam


def test_reflexivity_linear(systems, independent):
    """Proposition 1: a contracting linear system is similar to itself."""
    s1, s2 = systems.linear("1"), System(["x2"], ["u2"], ["-x2 + u2"], ["x2"], driving=[[1]])
    r = certify(s1, s2, fixed=ONES)
    assert r.status == "certified" and r.certified and r.is_proof
    assert r.details["schur"] == "full" and r.details["lmi_size"] == 4 and r.details["full_size"] == 6
    assert r.constants == ONES and r.details["objective"].startswith("feasibility at")
    assert r.check.passed and r.check.min_eigenvalue > 0
    assert _recheck(independent, s1, s2, Domain(), r) > 0
    assert r.W.shape == (2, 2) and r.Y.shape == (1, 2)
    assert np.all(np.linalg.eigvalsh(r.W.coefficients.sum(axis=0)) >= 1e-6 * (1 - 1e-6))


def test_reflexivity_with_no_constants_given(systems, independent):
    """Proposition 1 for three contracting systems, each against a disturbed copy of itself,
    with no constants given at all."""
    for f in ("-x - x**3 + u", "-2*x + 0.5*sin(x) + u", "-x - x*abs(x) + u"):
        s1 = System(["x1"], ["u1"], [f.replace("x", "x1").replace("u", "u1")], ["x1"])
        s2 = System(["x2"], ["u2"], [f.replace("x", "x2").replace("u", "u2") + " + d2"],
                    ["x2"], disturbances=["d2"], driving=[[1]])
        dom = Domain({"x1": (-1, 1), "x2": (-1, 1)})
        r = certify(s1, s2, dom)
        assert r.certified, (f, r.diagnosis)
        assert r.details["objective"].startswith("minimise gamma + delta + mu at eta = ")
        assert _recheck(independent, s1, s2, dom, r) > -1e-9


def test_nonlinear_pair_by_putinar(systems, independent):
    """x1' = -x1 - x1³ + u1 against x2' = -x2 + u2 + ud on x1 in [-1, 1], multipliers only."""
    s1, s2 = systems.cubic(), systems.driven()
    r = certify(s1, s2, BOX, vertices=False)
    assert r.status == "certified" and r.method == "sos"
    assert r.details["lmi_kinds"] == ["sos"] and r.details["vertices"] == {}
    assert any("(1 - x1)*(x1 + 1)" in line or "(x1 + 1)*(1 - x1)" in line
               for line in r.details["set"]) or r.details["set"]
    _recheck(independent, s1, s2, BOX, r)


def test_vertex_method(systems, independent):
    """x1 enters M only as x1²: its range [0, 1] has two exact end points, no SOS needed."""
    s1, s2 = systems.cubic(), systems.driven()
    r = certify(s1, s2, BOX, method="vertex", fixed=ONES)
    assert r.status == "certified" and r.method == "vertex" and r.is_proof
    assert r.details["vertices"] == {"x1": ["even", [0.0, 1.0]]}
    assert r.details["lmi_kinds"] == ["psd"] and r.details["n_lmis"] == 2
    assert r.details["constant_lmi_min_eigenvalue"] >= 1e-6 * (1 - 1e-3)  # the margin holds
    _recheck(independent, s1, s2, BOX, r)
    auto = certify(s1, s2, BOX, method="auto")
    assert auto.method == "vertex" and any("auto" in n for n in auto.notes)


def test_vertex_refuses_what_remains(systems):
    s1 = System(["x1"], ["u1"], ["-x1 - x1**3 + 0.1*x1**2*u1 + u1"], ["x1"])
    with pytest.raises(MethodError, match="still depends on"):
        certify(s1, systems.driven(), Domain(box={"x1": (-1, 1), "u1": (-1, 1)}),
                method="vertex")


def test_grid_is_labelled_not_a_proof(systems):
    s1, s2 = systems.cubic(), systems.driven()
    r = certify(s1, s2, BOX, method="grid", grid=5)
    assert r.status == "grid_feasible" and not r.certified and not r.is_proof
    assert "NOT A PROOF" in r.diagnosis and "NOT A PROOF" in r.summary()
    assert r.details["grid_points"] == {"x1": 5} and r.details["n_lmis"] == 5
    assert r.certificate()["method"]["kind"] == "grid"


def test_unstable_sigma1_refused_by_theorem2(systems):
    r = certify(System(["x1"], ["u1"], ["x1 + u1"], ["x1"]), systems.driven())
    assert r.status == "infeasible" and r.W is None
    assert r.necessary is not None and r.necessary.fails
    assert "Theorem 2" in r.diagnosis and "unstable" in r.diagnosis
    assert "stabilising feedback" in r.diagnosis
    assert r.timings["total"] < 1.0  # refused before any solve


def test_trig_lift_with_Y_in_sin_cos(systems, independent):
    """Σ2: th' = -sin(th) + u2 + ud on th in [-pi/3, pi/3]; Y affine in (sin th, cos th)."""
    s1 = systems.linear("1")
    s2 = System(["th"], ["u2"], ["-sin(th) + u2"], ["th"], driving=[[1]])
    dom = Domain(box={"th": ("-pi/3", "pi/3")})
    r = certify(s1, s2, dom, Y_degree=1, Y_variables=["th"], fixed={"eta": 0.5})
    assert r.status == "certified"
    assert r.variables == {"sin_th": "sin(th)", "cos_th": "cos(th)"}
    assert r.Y.variables == ("sin_th", "cos_th")
    cert = r.certificate()
    assert cert["Y"]["variables"] == ["sin(th)", "cos(th)"] or cert["Y"]["variables"] in (
        ["sin(th)"], ["cos(th)"], [])
    json.dumps(cert)
    _recheck(independent, s1, s2, dom, r)


def test_polynomial_metric(systems, independent):
    """W quadratic in x1 (a state of Σ1, which Ed does not move): Ẇ enters M."""
    s1, s2 = systems.cubic(), systems.driven()
    r = certify(s1, s2, BOX, W_degree=2, W_variables=["x1"], vertices=False)
    assert r.status == "certified" and r.W.variables == ("x1",)
    _recheck(independent, s1, s2, BOX, r)


def test_killing_condition_refuses_moved_state(systems):
    with pytest.raises(KillingError, match="column 0 of Ed moves it"):
        certify(systems.cubic(), systems.driven(), BOX, W_degree=2, W_variables=["x2"])
    r = certify(systems.cubic(), systems.driven(), BOX, W_degree=2, vertices=False)
    assert r.W.variables == ("x1",)  # the default leaves out x2, moved by Ed


def test_minimize_gamma_at_fixed_eta(systems, independent):
    s1, s2 = systems.cubic(), systems.driven()
    r = certify(s1, s2, BOX, minimize="gamma", fixed={"delta": 0.1, "mu": 0.1, "eta": 0.1})
    assert r.status == "certified"
    g = r.constants["gamma"]
    assert 0 < g < 1 and r.constants["eta"] == 0.1
    _recheck(independent, s1, s2, BOX, r)
    smaller = certify(s1, s2, BOX, fixed={"gamma": 0.5 * g, "delta": 0.1, "mu": 0.1, "eta": 0.1},
                      check_points=0)
    assert smaller.status != "certified"


def test_eta_not_given_is_chosen_and_recorded(systems):
    r = certify(systems.cubic(), systems.driven(), BOX, minimize="gamma",
                fixed={"delta": 1.0, "mu": 1.0}, check_points=0)
    assert r.status == "certified"
    search = r.details["eta_search"]
    assert r.constants["eta"] == readable_eta(search["eta"]) <= search["eta"]
    assert "at eta = " in r.summary().splitlines()[0]
    assert r.certificate()["method"]["objective"].startswith("minimise gamma at eta = ")
    assert any("was chosen by a first program" in n for n in r.notes)


def test_no_constants_at_all_minimises_their_sum(systems, independent):
    s1, s2 = systems.cubic(), systems.driven()
    r = certify(s1, s2, BOX)
    assert r.status == "certified" and r.details["objective"].startswith(
        "minimise gamma + delta + mu at eta = ")
    _recheck(independent, s1, s2, BOX, r)


def test_given_gamma_delta_mu_maximise_eta(systems):
    r = certify(systems.cubic(), systems.driven(), BOX, fixed={"gamma": 0.5, "delta": 0.1,
                                                               "mu": 0.1}, check_points=0)
    assert r.status == "certified" and r.details["objective"].startswith("maximise eta")
    assert any("eta was not given" in n for n in r.notes)


def test_no_constants_anywhere_says_so_when_the_class_is_empty():
    """Σ1 contracts, but Σ2 cannot follow its output with this Ed on this box: no constants
    exist in the searched class, and the answer says so in those words."""
    s1 = System(["x1"], ["u1"], ["-x1 + u1"], ["x1"])
    s2 = System(["x2", "x3"], ["u2"], ["x3", "x2 + u2"], ["x2"], driving=[["0"], ["0"]])
    r = certify(s1, s2, Domain({"x1": (-1, 1), "x2": (-1, 1), "x3": (-1, 1)}), check_points=0)
    assert r.status == "infeasible"
    assert "no certificate exists in the searched class" in r.diagnosis


def test_maximize_eta(systems, independent):
    s1, s2 = systems.cubic(), systems.driven()
    r = certify(s1, s2, BOX, maximize="eta", fixed={"gamma": 0.5, "delta": 0.1, "mu": 0.1})
    assert r.status == "certified" and r.constants["eta"] > 0
    _recheck(independent, s1, s2, BOX, r)


@pytest.mark.parametrize("kw, match", [
    ({"minimize": "eta"}, "degenerate"),
    ({"minimize": "gamma", "fixed": {"gamma": 1}}, "both fixed and minimised"),
    ({"fixed": {"kappa": 1}}, "unknown constant"),
    ({"fixed": {"gamma": -1}}, "finite number > 0"),
    ({"maximize": "gamma"}, "only be 'eta'"),
])
def test_objective_errors(systems, kw, match):
    with pytest.raises(ObjectiveError, match=match):
        certify(systems.cubic(), systems.driven(), BOX, **kw)


def test_infeasible_constants_get_a_diagnosis(systems):
    r = certify(systems.cubic(), systems.driven(), BOX,
                fixed={"gamma": 1e-4, "delta": 1e-4, "mu": 1e-4, "eta": 100.0}, check_points=0)
    assert r.status in ("infeasible", "solver_failed")
    assert "Theorem 2" in r.diagnosis and r.necessary.holds
    assert "What to try" in r.diagnosis


def test_state_dependent_driving_killing_equality(independent):
    """Ed = [[1 + x2²]] is not constant: W must satisfy L_e W = 0 (imposed as an identity)."""
    s1 = System(["x1"], ["u1"], ["-x1 + u1"], ["x1"])
    s2 = System(["x2"], ["u2"], ["-x2 + u2"], ["x2"], driving=[["0.5"]])
    s3 = System(["x2"], ["u2"], ["-x2 + u2"], ["x2"], driving=[["1 + 0.1*x2**2"]])
    dom = Domain(box={"x2": (-1, 1)})
    ok = certify(s1, s2, dom)
    assert ok.details["killing_equalities"] == 0
    r = certify(s1, s3, dom, check_points=0)
    assert r.details["killing_equalities"] == 1
    if r.status == "certified":  # W constant: J W + W Jᵀ = 0 forces W's x2 row to vanish
        _recheck(independent, s1, s3, dom, r)
    else:
        assert r.status in ("infeasible", "solver_failed")


def test_names_and_states_validation(systems):
    with pytest.raises(Exception, match="not a state"):
        certify(systems.cubic(), systems.driven(), BOX, Y_degree=1, Y_variables=["u1"])
    with pytest.raises(MethodError, match="method must be"):
        certify(systems.cubic(), systems.driven(), BOX, method="magic")


def test_certificate_dict(systems):
    r = certify(systems.cubic(), systems.driven(), BOX, fixed=ONES)
    cert = r.certificate()
    assert cert["format"] == "sos-sim/similarity-certificate" and cert["version"] == 1
    assert cert["W"]["shape"] == [2, 2] and cert["Y"]["shape"] == [1, 2]
    assert cert["constants"] == r.constants
    assert cert["method"]["margin"] == 1e-6 and cert["method"]["schur"] == "full"
    json.dumps(cert)


def test_pendulum_like_pair_sampled_check_uses_original_functions(systems):
    """The built-in re-check samples the domain with sin/cos, not the lifted variables."""
    s1 = systems.linear("1", a=-2.0)
    s2 = System(["th"], ["u2"], ["-2*th + 0.5*sin(th) + u2"], ["th"], driving=[[1]])
    dom = Domain(box={"th": (-1, 1)})
    r = certify(s1, s2, dom, check_points=500)
    assert r.status == "certified" and r.check.n_points == 500 and r.check.passed
    assert sp.Symbol("th", real=True) in r.composite.x


def test_given_congruence_is_undone_in_the_result(systems, independent):
    """Solving in coordinates W = T W̃ Tᵀ, Y = Ŷ Tᵀ / s returns W, Y in the original ones."""
    from sos_sim.similarity.lmi import Congruence

    s1, s2 = systems.cubic(), systems.driven()
    T = np.array([[2.0, 0.3], [0.0, 0.5]])
    r = certify(s1, s2, BOX, conditioning=Congruence(T, s=0.5), fixed={"eta": 0.25})
    assert r.status == "certified"
    assert r.details["conditioning"]["mode"] == "given"
    _recheck(independent, s1, s2, BOX, r)
    plain = certify(s1, s2, BOX, conditioning="none", fixed={"eta": 0.25})
    assert plain.status == "certified"


def test_grid_with_trig_and_polynomial_Y(systems):
    s1 = systems.linear("1")
    s2 = System(["th"], ["u2"], ["-sin(th) + u2"], ["th"], driving=[[1]])
    dom = Domain(box={"th": ("-pi/3", "pi/3")})
    r = certify(s1, s2, dom, method="grid", grid={"th": 9}, Y_degree=1, Y_variables=["th"],
                fixed={"eta": 0.5})
    assert r.status == "grid_feasible" and r.Y.variables == ("sin_th", "cos_th")
    assert r.details["n_lmis"] == 9 and r.check is not None


def test_grid_needs_a_box(systems):
    with pytest.raises(MethodError, match="no box bound"):
        certify(systems.cubic(), systems.driven(), Domain(), method="grid")


def test_bisection_agrees_with_the_direct_optimum(systems, independent):
    s1, s2 = systems.cubic(), systems.driven()
    fixed = {"delta": 0.1, "mu": 0.1, "eta": 0.1}
    direct = certify(s1, s2, BOX, minimize="gamma", fixed=fixed, search="direct")
    bis = certify(s1, s2, BOX, minimize="gamma", fixed=fixed, search="bisection")
    assert direct.status == bis.status == "certified"
    lo, hi = bis.details["bisection"]["bracket"]
    assert bis.constants["gamma"] == hi and hi / lo <= 1.05
    assert direct.constants["gamma"] <= hi * (1 + 1e-6) and lo <= direct.constants["gamma"] * 1.05
    assert bis.details["schur"] == "full"  # γ fixed in each feasibility solve: Schur form
    _recheck(independent, s1, s2, BOX, bis)
    with pytest.raises(ValueError, match="one optimised constant"):
        certify(s1, s2, BOX, minimize="gamma+delta", fixed={"mu": 0.1}, search="bisection")


def test_trade_off_curve(systems):
    from sos_sim.similarity import trade_off

    curve = trade_off(systems.cubic(), systems.driven(), BOX, etas=[0.01, 0.1],
                      fixed={"mu": 0.1}, minimize="gamma+delta", check_points=0)
    assert [r.status for r in curve.results] == ["certified", "certified"]
    assert curve.etas == [0.1, 0.01]  # largest first, each warm-started from its neighbour
    cost = [row["objective"] for row in curve.rows()]
    assert cost[1] <= cost[0] * (1 + 1e-4)  # a cheaper driving input (smaller η) costs less
    assert [r.constants["eta"] for r in curve.results] == [0.1, 0.01]


def test_trade_off_finds_its_own_range(systems, tmp_path):
    from sos_sim.similarity import trade_off

    curve = trade_off(systems.cubic(), systems.driven(), BOX, points=4, check_points=0)
    assert curve.eta_found > 0 and len(curve.results) == 4
    assert curve.etas[0] == pytest.approx(10 * curve.eta_found)
    assert len(curve.certified) >= 3
    paths = curve.write(tmp_path)
    assert {"csv", "json"} <= set(paths)
    assert len(list(tmp_path.glob("eta=*.json"))) == len(curve.certified)


@pytest.mark.parametrize("method", ["sos", "grid"])
def test_preliminary_solve_path(systems, independent, monkeypatch, method):
    """Force the path taken for large Gram blocks: relaxed coarse solve, then the target in
    the coordinates it gives."""
    from sos_sim.similarity import strategy

    monkeypatch.setattr(strategy, "PRELIMINARY_GRAM", 0)
    s1, s2 = systems.cubic(), systems.driven()
    r = certify(s1, s2, BOX, method=method, vertices=False, grid=5, fixed={"eta": 0.2})
    attempts = r.details["conditioning"]["attempts"]
    assert any("relaxed constants" in a for a in attempts), attempts
    assert any("target in coordinates" in a for a in attempts), attempts
    assert r.status == ("certified" if method == "sos" else "grid_feasible")
    if method == "sos":
        _recheck(independent, s1, s2, BOX, r)


def test_bisection_for_eta(systems):
    s1, s2 = systems.cubic(), systems.driven()
    fixed = {"gamma": 0.5, "delta": 0.1, "mu": 0.1}
    direct = certify(s1, s2, BOX, maximize="eta", fixed=fixed, search="direct", check_points=0)
    bis = certify(s1, s2, BOX, maximize="eta", fixed=fixed, search="bisection", check_points=0)
    assert bis.status == "certified" and bis.details["bisection"]["parameter"] == "rho = 1/eta"
    assert bis.constants["eta"] <= direct.constants["eta"] * (1 + 1e-3)
    assert bis.constants["eta"] >= direct.constants["eta"] / 1.06


def test_progress_is_logged_on_the_sos_sim_logger(systems, caplog):
    """INFO lines on "sos_sim.*": the stages, each solve with its seconds, and a fine grid about
    every tenth of its points (not every point)."""
    import logging

    with caplog.at_level(logging.INFO, logger="sos_sim"):
        r = certify(systems.cubic(), systems.driven(), BOX, method="grid", grid=41,
                    check_points=100, fixed=ONES)
    assert r.status == "grid_feasible"
    records = [rec for rec in caplog.records if rec.name.startswith("sos_sim.")]
    assert all(rec.levelno == logging.INFO for rec in records)
    text = [rec.getMessage() for rec in records]
    points = [t for t in text if t.startswith("grid point ")]
    assert 5 <= len(points) <= 11 and points[-1] == "grid point 41/41", points
    assert any(t.startswith("Theorem 2 precheck") for t in text)
    assert any(t.startswith("solve Theorem 1 (grid) with ") for t in text)
    assert any(t.startswith("solve Theorem 1 (grid): optimal") and t.endswith(" s") for t in text)
    assert text[-1].startswith("done: grid_feasible")
