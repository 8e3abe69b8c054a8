"""System: construction, validation messages, Jacobians, conversions, from_linear."""

import numpy as np
import pytest
import sympy as sp

from sos_sim.systems import System, SystemDefinitionError, real_symbol

M, J, G = 0.486, 0.00383, 9.81
PVTOL_DYN = ["vx", "vz", "-g*sin(th) - sin(th)*u21/m + d2", "g*cos(th) - g + cos(th)*u21/m",
             "thd", "u22/J"]
PVTOL_ED = [["0", "0"], ["0", "0"], ["-0.25/m", "0"], ["0.968/m", "0"], ["0", "0"],
            ["0", "1/J"]]


def pvtol(**changes) -> System:
    args = dict(states=["px", "pz", "vx", "vz", "th", "thd"], inputs=["u21", "u22"],
                dynamics=PVTOL_DYN, outputs=["px", "pz"], disturbances=["d2"],
                parameters={"m": M, "J": J, "g": G}, driving=PVTOL_ED, name="pvtol")
    args.update(changes)
    return System(**args)


S = {n: real_symbol(n) for n in ["px", "pz", "vx", "vz", "th", "thd", "u21", "u22", "d2"]}


def close(a, b, tol=1e-12) -> bool:
    """a == b up to float rounding, checked at a few points."""
    syms = sorted(a.free_symbols | b.free_symbols, key=str)
    rng = np.random.default_rng(0)
    for _ in range(5):
        point = {v: float(rng.uniform(-2, 2)) for v in syms}
        if abs(float((a - b).xreplace(point))) > tol * (1 + abs(float(b.xreplace(point)))):
            return False
    return True


def test_pvtol_sizes_and_symbols():
    s = pvtol()
    assert (s.n, s.m, s.q, s.p, s.qd) == (6, 2, 1, 2, 2)
    assert [v.name for v in s.states] == ["px", "pz", "vx", "vz", "th", "thd"]
    assert all(v.is_real for v in s.states + s.inputs + s.disturbances)
    assert repr(s) == "System('pvtol', n=6, m=2, q=1, p=2, qd=2)"


def test_parameters_are_substituted_in_f_g_ed():
    s = pvtol()
    th, u21, d2 = S["th"], S["u21"], S["d2"]
    assert close(s.f[2], -G * sp.sin(th) - sp.sin(th) * u21 / M + d2)
    assert close(s.f[3], G * sp.cos(th) - G + sp.cos(th) * u21 / M)
    assert close(s.f[5], S["u22"] / J)
    assert s.Ed.shape == (6, 2)
    assert float(s.Ed[2, 0]) == pytest.approx(-0.25 / M)
    assert float(s.Ed[3, 0]) == pytest.approx(0.968 / M)
    assert float(s.Ed[5, 1]) == pytest.approx(1 / J)
    assert s.Ed[0, 0] == 0 and s.Ed[5, 0] == 0
    assert {v.name for v in s.dynamics[2].free_symbols} == {"g", "th", "u21", "m", "d2"}


def test_pvtol_jacobians_by_hand():
    s = pvtol()
    th, u21 = S["th"], S["u21"]
    A = s.jacobian_x()
    assert A.shape == (6, 6)
    assert A[0, 2] == 1 and A[1, 3] == 1 and A[4, 5] == 1
    assert close(A[2, 4], -G * sp.cos(th) - sp.cos(th) * u21 / M)
    assert close(A[3, 4], -G * sp.sin(th) - sp.sin(th) * u21 / M)
    nonzero = {(i, j) for i in range(6) for j in range(6) if A[i, j] != 0}
    assert nonzero == {(0, 2), (1, 3), (4, 5), (2, 4), (3, 4)}
    Bu = s.jacobian_u()
    assert Bu.shape == (6, 2)
    assert close(Bu[2, 0], -sp.sin(th) / M) and close(Bu[3, 0], sp.cos(th) / M)
    assert float(Bu[5, 1]) == pytest.approx(1 / J)
    assert s.jacobian_d() == sp.Matrix([0, 0, 1, 0, 0, 0])
    assert s.output_jacobian() == sp.Matrix([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0]])


def test_empty_jacobians_have_the_right_shape():
    s = System(["x"], [], ["-x"], ["x"])
    assert s.jacobian_u().shape == (1, 0) and s.jacobian_d().shape == (1, 0)
    assert s.Ed.shape == (1, 0) and s.qd == 0


def test_to_dict_is_the_certificate_entry_and_round_trips():
    s = pvtol()
    d = s.to_dict()
    assert d["states"] == ["px", "pz", "vx", "vz", "th", "thd"]
    assert d["parameters"] == {"m": M, "J": J, "g": G}
    assert d["dynamics"][5] == "u22/J"
    assert "m" in d["dynamics"][2]  # un-substituted
    assert d["driving"][2] == ["-0.25/m", "0"]
    again = System.from_dict({**d, "unknown_field": 1})
    assert again.to_dict() == d
    assert list(again.f) == list(s.f) and again.Ed == s.Ed


def test_sympy_inputs_and_numpy_driving():
    x, u = sp.symbols("x u")  # plain symbols: unified with the real ones by name
    s = System([x], [u], [-x + u * sp.Float(2.0)], [x], driving=np.array([[1.5]]))
    assert s.f[0] == -real_symbol("x") + sp.Float(2.0) * real_symbol("u")
    assert s.Ed == sp.Matrix([[1.5]])


@pytest.mark.parametrize("changes, message", [
    (dict(dynamics=PVTOL_DYN[:5]), r"5 dynamics entries for 6 states"),
    (dict(inputs=["u21", "px"]), r"'px' is used more than once \(as state, input\)"),
    (dict(parameters={"m": M, "J": J, "g": G, "th": 1.0}), r"'th' .*state, parameter"),
    (dict(dynamics=PVTOL_DYN[:5] + ["u22/J + zz"]),
     r"dynamics\[5\].*unknown name 'zz'; known names are \[J, d2, g, m, px"),
    (dict(outputs=["px", "u21"]),
     r"outputs\[1\] \('u21'\) uses \[u21\], which is not among the known names \[J, g, m, px"),
    (dict(driving=PVTOL_ED[:5] + [["0", "d2"]]), r"driving\[5\]\[1\] \('d2'\) uses \[d2\]"),
    (dict(driving=PVTOL_ED[:5]), r"driving \(Ed\) has 5 rows but the system has n = 6 states"),
    (dict(driving=[["0"]] * 5 + [["0", "1"]]), r"rows have different lengths"),
    (dict(parameters={"m": float("inf"), "J": J, "g": G}), r"parameter 'm' = inf is not finite"),
    (dict(parameters={"m": "heavy", "J": J, "g": G}), r"not a real number"),
    (dict(parameters={"sin": 1.0}), r"reserved"),
    (dict(states="px"), r"states must be a list of names"),
    (dict(states=["px", "p z", "vx", "vz", "th", "thd"]), r"not a valid name"),
    (dict(dynamics=PVTOL_DYN[:5] + ["__import__('os')"]), r"dynamics\[5\].*not allowed"),
])
def test_definition_errors(changes, message):
    with pytest.raises(SystemDefinitionError, match=message):
        pvtol(**changes)


def test_renamed():
    s = pvtol().renamed({"px": "px_2", "u21": "T"})
    assert [v.name for v in s.states][0] == "px_2" and s.inputs[0].name == "T"
    assert s.g[0] == real_symbol("px_2")
    assert real_symbol("T") in s.f[2].free_symbols
    with pytest.raises(SystemDefinitionError, match=r"cannot rename \['nope'\]"):
        pvtol().renamed({"nope": "x"})


A1 = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, -1.732, 0], [0, -1, 0, -1.732]])
B_OL = np.array([[0, 0], [0, 0], [1, 0], [0, 1]])
C1 = np.eye(4)[:2]


def test_from_linear():
    s = System.from_linear(A1, B_OL, C1, states=["px1", "pz1", "vx1", "vz1"], inputs=["ax", "az"])
    assert s.to_dict()["dynamics"] == ["vx1", "vz1", "ax - px1 - 1.732*vx1",
                                       "az - pz1 - 1.732*vz1"]
    assert np.array_equal(np.array(s.jacobian_x(), dtype=float), A1)
    assert np.array_equal(np.array(s.jacobian_u(), dtype=float), B_OL)
    assert np.array_equal(np.array(s.output_jacobian(), dtype=float), C1)
    default = System.from_linear(A1, B_OL, C1, E=np.ones(4), prefix="z")
    assert [v.name for v in default.states] == ["z1", "z2", "z3", "z4"]
    assert [v.name for v in default.inputs] == ["u1", "u2"]
    assert [v.name for v in default.disturbances] == ["d1"]
    assert default.jacobian_d() == sp.ones(4, 1)


@pytest.mark.parametrize("args, message", [
    ((np.ones((2, 3)), None, None), "A must be square"),
    ((A1, np.ones((3, 2)), C1), "B has 3 rows, A has 4"),
    ((A1, B_OL, np.ones((2, 3))), "C has 3 columns, A has 4"),
    ((A1 * np.nan, B_OL, C1), "finite 2-D array"),
    ((A1, B_OL, [["a", "b", "c", "d"]]), "C is not a numeric matrix"),
])
def test_from_linear_errors(args, message):
    with pytest.raises(SystemDefinitionError, match=message):
        System.from_linear(*args)


def test_from_linear_statespace():
    control = pytest.importorskip("control")
    sys = control.ss(A1, B_OL, C1, np.zeros((2, 2)))
    s = System.from_linear(sys)
    assert np.array_equal(np.array(s.jacobian_x(), dtype=float), A1)
    with pytest.raises(SystemDefinitionError, match="nonzero D"):
        System.from_linear(control.ss(A1, B_OL, C1, np.ones((2, 2))))
