"""sin/cos lift: exactness, arc constraints, PVTOL Jacobian entries."""

import math

import numpy as np
import pytest
import sympy as sp

from sos_sim.systems import Domain, System, lift_trig, real_symbol

M, G = 0.486, 9.81
TH, PHI, U21 = real_symbol("th"), real_symbol("phi"), real_symbol("u21")


def pvtol() -> System:
    return System(
        ["px", "pz", "vx", "vz", "th", "thd"], ["u21", "u22"],
        ["vx", "vz", "-g*sin(th) - sin(th)*u21/m + d2", "g*cos(th) - g + cos(th)*u21/m", "thd",
         "u22/J"], ["px", "pz"], ["d2"], {"m": M, "J": 0.00383, "g": G})


def exact_back(lift, originals) -> bool:
    back = [e.xreplace(lift.substitution_back) for e in lift.exprs]
    return all(sp.expand(sp.expand_trig(b - o)) == 0 for b, o in zip(back, originals))


def is_polynomial(expr, symbols) -> bool:
    return sp.Poly(expr, *symbols) is not None and expr.is_polynomial(*symbols)


def test_pvtol_jacobian_lift():
    s = pvtol()
    domain = Domain({"th": (-sp.pi / 3, sp.pi / 3), "u21": (-3, 3)})
    A = s.jacobian_x()
    lift = lift_trig(A, domain)
    sn, cs = lift.new_symbols[TH]
    assert (sn.name, cs.name) == ("sin_th", "cos_th")
    assert isinstance(lift.exprs, sp.Matrix) and lift.exprs.shape == (6, 6)
    assert sp.expand(lift.exprs[2, 4] - (-G * cs - cs * U21 / M)).equals(0)
    assert sp.expand(lift.exprs[3, 4] - (-G * sn - sn * U21 / M)).equals(0)
    for e in lift.exprs:
        assert not e.has(sp.sin, sp.cos) and is_polynomial(e, [sn, cs, U21])
    assert lift.equalities == [sn**2 + cs**2 - 1]
    assert cs - sp.Rational(1, 2) in lift.inequalities  # the chord for [-pi/3, pi/3]
    assert sp.sqrt(3) / 2 - sn in lift.inequalities and sn + sp.sqrt(3) / 2 in lift.inequalities
    assert len(lift.inequalities) == 3  # no duplicates, no bounds implied by the circle
    assert lift.theta_still_present == () and lift.unlifted == ()
    assert exact_back(lift, list(A))
    assert lift.certificate_names == {sn: "sin(th)", cs: "cos(th)"}
    assert any("cos_th - 1/2 >= 0" in line for line in lift.describe())


def test_input_jacobian_lift():
    s = pvtol()
    lift = lift_trig(s.jacobian_u(), Domain({"th": (-sp.pi / 3, sp.pi / 3)}))
    sn, cs = lift.new_symbols[TH]
    assert float(lift.exprs[2, 0] / sn) == pytest.approx(-1 / M)
    assert float(lift.exprs[3, 0] / cs) == pytest.approx(1 / M)


def test_sums_and_multiples_are_expanded_exactly():
    exprs = [sp.sin(2 * TH), sp.cos(TH + PHI) * PHI, sp.sin(3 * TH) ** 2 + sp.cos(TH - 1)]
    lift = lift_trig(exprs, Domain())
    assert set(lift.new_symbols) == {TH, PHI}
    assert lift.theta_still_present == (PHI,)
    assert isinstance(lift.exprs, list) and exact_back(lift, exprs)
    assert all(not e.has(sp.sin(TH), sp.cos(TH)) for e in lift.exprs)
    assert lift.inequalities == []  # no box: only the circles
    assert len(lift.equalities) == 2


def test_unliftable_terms_stay_and_are_reported():
    exprs = [sp.sin(TH / 2) + sp.sin(TH), sp.tan(TH), sp.sin(TH * PHI)]
    lift = lift_trig(exprs, Domain())
    assert set(lift.unlifted) == {sp.sin(TH / 2), sp.tan(TH), sp.sin(TH * PHI)}
    assert exact_back(lift, exprs)
    assert any("not lifted" in line for line in lift.describe())


def test_fresh_names_avoid_clashes():
    taken = real_symbol("sin_th")
    lift = lift_trig([sp.sin(TH) + taken], Domain(), avoid=["cos_th"])
    sn, cs = lift.new_symbols[TH]
    assert sn != taken and sn.name == "sin_th_1" and cs.name == "cos_th_1"


def _arc_ok(lift, theta_values, sn, cs) -> np.ndarray:
    ok = np.ones(len(theta_values), dtype=bool)
    for g in lift.inequalities:
        f = sp.lambdify([sn, cs], g, "numpy")
        ok &= f(np.sin(theta_values), np.cos(theta_values)) >= -1e-12
    return ok


@pytest.mark.parametrize("a, b, n_ineq", [
    (-sp.pi / 3, sp.pi / 3, 3), (0.2, 2.0, 4), (-3.0, 0.5, 1), (1.0, 5.5, 1), (-4, 4, 0),
    (sp.pi / 2, sp.pi, 3),
])
def test_arc_constraints_cut_out_exactly_the_arc(a, b, n_ineq):
    lift = lift_trig([sp.sin(TH)], Domain({"th": (a, b)}))
    sn, cs = lift.new_symbols[TH]
    assert len(lift.inequalities) == n_ineq
    lo, hi = float(a), float(b)
    inside = np.linspace(lo, hi, 201)
    assert _arc_ok(lift, inside, sn, cs).all()
    if hi - lo < 2 * math.pi - 1e-6:
        gap = 2 * math.pi - (hi - lo)
        outside = np.linspace(hi + 1e-3 * gap, hi + gap * (1 - 1e-3), 101)
        assert not _arc_ok(lift, outside, sn, cs).any()


def test_apply_lifts_other_expressions_with_the_same_symbols():
    lift = lift_trig([sp.sin(TH)], Domain())
    sn, cs = lift.new_symbols[TH]
    assert lift.apply(sp.cos(TH) ** 2 + sp.sin(2 * TH)) == cs**2 + 2 * sn * cs
