"""Composite system of Theorem 1: PVTOL vs the LQR double integrator, by hand."""

import numpy as np
import pytest
import sympy as sp

from sos_sim.systems import CompositeError, Domain, System, composite, real_symbol, rename_clashes

M, J, G = 0.486, 0.00383, 9.81
A1 = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, -1.732, 0], [0, -1, 0, -1.732]])
B_OL = np.array([[0, 0], [0, 0], [1, 0], [0, 1]])


def sigma1() -> System:
    return System.from_linear(A1, B_OL, np.eye(4)[:2], states=["px1", "pz1", "vx1", "vz1"],
                              inputs=["ax", "az"], name="double integrator")


def pvtol() -> System:
    return System(
        ["px", "pz", "vx", "vz", "th", "thd"], ["u21", "u22"],
        ["vx", "vz", "-g*sin(th) - sin(th)*u21/m + d2", "g*cos(th) - g + cos(th)*u21/m", "thd",
         "u22/J"], ["px", "pz"], ["d2"], {"m": M, "J": J, "g": G},
        [["0", "0"], ["0", "0"], ["-0.25/m", "0"], ["0.968/m", "0"], ["0", "0"], ["0", "1/J"]],
        name="pvtol")


def num(matrix: sp.Matrix, point: dict) -> np.ndarray:
    return np.array(matrix.xreplace(point), dtype=float)


TH, U21 = real_symbol("th"), real_symbol("u21")


def test_shapes():
    c = composite(sigma1(), pvtol())
    assert (c.n, c.m, c.p, c.qd, c.nw) == (10, 2, 2, 2, 5)
    assert c.A.shape == (10, 10) and c.B.shape == (10, 5) and c.E.shape == (10, 2)
    assert c.C.shape == (4, 10) and c.D.shape == (4, 2) and c.f.shape == (10, 1)
    assert [s.name for s in c.x] == ["px1", "pz1", "vx1", "vz1", "px", "pz", "vx", "vz", "th",
                                     "thd"]
    assert [s.name for s in c.w] == ["ax", "az", "u21", "u22", "d2"]
    assert c.Q(0.001, 0.01, 0.01).shape == (5, 5) and c.R(2.0).shape == (4, 4)


@pytest.mark.parametrize("th, u21", [(0.0, 0.0), (0.7, -2.5), (-1.0, 3.0)])
def test_entries_by_hand(th, u21):
    c = composite(sigma1(), pvtol())
    point = {TH: th, U21: u21}
    A = np.zeros((10, 10))
    A[:4, :4] = A1
    A[4, 6] = A[5, 7] = A[8, 9] = 1
    A[6, 8] = -G * np.cos(th) - np.cos(th) * u21 / M
    A[7, 8] = -G * np.sin(th) - np.sin(th) * u21 / M
    assert np.allclose(num(c.A, point), A, rtol=1e-13, atol=1e-13)
    B = np.zeros((10, 5))
    B[:4, :2] = B_OL
    B[6, 2], B[7, 2], B[9, 3], B[6, 4] = -np.sin(th) / M, np.cos(th) / M, 1 / J, 1
    assert np.allclose(num(c.B, point), B, rtol=1e-13, atol=1e-13)
    E = np.zeros((10, 2))
    E[6, 0], E[7, 0], E[9, 1] = -0.25 / M, 0.968 / M, 1 / J
    assert np.allclose(num(c.E, point), E, rtol=1e-13)
    C = np.zeros((4, 10))
    C[0, 0] = C[1, 1] = 1
    C[0, 4] = C[1, 5] = -1
    assert np.array_equal(num(c.C, point), C)
    assert np.array_equal(num(c.D, point), np.vstack([np.zeros((2, 2)), np.eye(2)]))
    f = num(c.f, {**point, **{s: 0.5 for s in c.x + c.w if s not in point}}).ravel()
    assert f[6] == pytest.approx(-G * np.sin(th) - np.sin(th) * u21 / M + 0.5)
    assert f[9] == pytest.approx(0.5 / J)  # u22 / J; ud eliminated


def test_q_and_r():
    c = composite(sigma1(), pvtol())
    g, d, mu = 0.001, 0.01, 0.02
    Q = c.Q(g, d, mu)
    I2 = np.eye(2)
    expected = np.zeros((5, 5))
    expected[:4, :4] = np.block([[(g + d) * I2, -g * I2], [-g * I2, (g + d) * I2]])
    expected[4, 4] = mu
    assert np.allclose(Q, expected)
    qg, qd, qm = c.Q_basis()
    assert np.allclose(g * qg + d * qd + mu * qm, Q)
    assert np.allclose(c.R(0.5), np.diag([1, 1, 0.5, 0.5]))
    for bad in (0.0, -1.0, float("inf")):
        with pytest.raises(CompositeError, match="must be a finite number > 0"):
            c.Q(bad, d, mu)
    with pytest.raises(CompositeError, match="eta"):
        c.R(0.0)


def test_default_embedding_and_problem_dict():
    c = composite(sigma1(), pvtol())
    assert c.embedding_default
    assert np.array_equal(c.embedding, np.vstack([np.eye(4), np.zeros((2, 4))]))
    problem = c.to_dict(Domain({"th": (-sp.pi / 3, sp.pi / 3), "u21": (-3, 3)}))
    assert problem["embedding"][4] == [0, 0, 0, 0] and problem["embedding"][0] == [1, 0, 0, 0]
    assert problem["sigma2"]["driving"][5] == ["0", "1/J"]
    assert problem["domain"]["box"]["u21"] == [-3.0, 3.0]
    P = np.ones((6, 4))
    c2 = composite(sigma1(), pvtol(), embedding=P)
    assert not c2.embedding_default and np.array_equal(c2.embedding, P)


def test_embedding_errors():
    with pytest.raises(CompositeError, match=r"must be a finite 6 x 4 matrix.*\(4, 6\)"):
        composite(sigma1(), pvtol(), embedding=np.ones((4, 6)))
    undriven = pvtol().to_dict()
    undriven.pop("driving")
    with pytest.raises(CompositeError, match=r"must be a finite 4 x 6 matrix.*\(6, 4\)"):
        composite(System.from_dict(undriven), sigma1(), embedding=np.ones((6, 4)))


def chain3() -> System:
    return System(["x1", "x2", "x3"], ["u1"], ["-x1 + x2", "-x2 + x3", "-x3 + u1"], ["x1"])


def model2() -> System:
    return System(["z1", "z2"], ["u2"], ["-z1 + z2", "-z2 + u2"], ["z1"],
                  driving=[["1", "0"], ["0", "1"]])


def test_fewer_states_in_sigma2_needs_no_embedding():
    """Theorem 1's matrices do not involve P: n2 < n1 without P is a composite with none."""
    c = composite(chain3(), model2())
    assert c.embedding is None and not c.embedding_default
    assert (c.n, c.qd) == (5, 2)
    assert num(c.A, {}).tolist() == [[-1, 1, 0, 0, 0], [0, -1, 1, 0, 0], [0, 0, -1, 0, 0],
                                     [0, 0, 0, -1, 1], [0, 0, 0, 0, -1]]
    assert num(c.E, {}).tolist() == [[0, 0], [0, 0], [0, 0], [1, 0], [0, 1]]
    assert num(c.C, {}).tolist() == [[1, 0, 0, -1, 0], [0] * 5, [0] * 5]
    problem = c.to_dict(Domain({"x1": (-1, 1)}))
    assert "embedding" not in problem and set(problem) == {"sigma1", "sigma2", "domain"}
    # a given P is kept and written, as before
    P = [[1, 0, 0], [0, 1, 0]]
    c2 = composite(chain3(), model2(), embedding=P)
    assert not c2.embedding_default and c2.embedding.tolist() == P
    assert c2.to_dict()["embedding"] == P
    assert np.array_equal(num(c2.A, {}), num(c.A, {}))


def test_equal_sizes_keep_the_identity_default_and_omit_it():
    s2 = System(["z1", "z2", "z3"], ["u2"], ["-z1 + z2", "-z2 + z3", "-z3 + u2"], ["z1"],
                driving=[["1"], ["0"], ["0"]])
    c = composite(chain3(), s2)
    assert c.embedding_default and np.array_equal(c.embedding, np.eye(3))
    assert "embedding" not in c.to_dict()
    assert composite(chain3(), s2, embedding=2 * np.eye(3)).to_dict()["embedding"][0] == [2, 0, 0]


def test_name_clashes_are_refused_and_renamed():
    s1 = sigma1().renamed({"px1": "px", "ax": "u21"})
    with pytest.raises(CompositeError, match=r"\['px', 'u21'\].*rename_clashes"):
        composite(s1, pvtol())
    fixed = rename_clashes(pvtol(), "_2", against=s1)
    assert [s.name for s in fixed.states][0] == "px_2" and fixed.inputs[0].name == "u21_2"
    assert [s.name for s in fixed.states][1] == "pz"  # not clashing: kept
    c = composite(s1, fixed)
    assert c.n == 10
    every = rename_clashes(pvtol())
    assert all(s.name.endswith("_2") for s in every.states + every.inputs + every.disturbances)


def test_rename_avoids_taken_names():
    a = System(["x", "x_2"], ["u"], ["-x", "-x_2"], ["x"])
    b = System(["x"], ["v"], ["-x"], ["x"])
    fixed = rename_clashes(b, "_2", against=a)
    assert fixed.states[0].name == "x_2_2"


def test_size_mismatch_names_both_counts():
    small = System(["z"], ["w"], ["-z + w"], ["z"])
    with pytest.raises(CompositeError, match=r"sigma1 has m = 2, p = 2; sigma2 has m = 1, p = 1"):
        composite(sigma1(), small)


def test_driving_rules():
    a = System(["x"], ["u"], ["-x + u"], ["x"], driving=[["1"]])
    b = System(["z"], ["v"], ["-z + v"], ["z"])
    with pytest.raises(CompositeError, match="sigma1 has a driving input"):
        composite(a, b)


def test_scalar_case_without_driving_or_disturbances():
    a = System(["x"], ["u"], ["-x + u"], ["x"])
    b = System(["z"], ["v"], ["-2*z + v + tanh(z)"], ["z"])
    c = composite(a, b)
    assert c.E.shape == (2, 0) and c.D.shape == (1, 0) and c.C.shape == (1, 2)
    assert c.C == sp.Matrix([[1, -1]])
    assert c.B == sp.Matrix([[1, 0], [0, 1]])
    assert c.A[1, 1] == -2 + 1 - sp.tanh(real_symbol("z")) ** 2
    assert c.Q(1, 1, 1).shape == (2, 2) and c.R(1.0).shape == (1, 1)
