"""M(x, w) of Theorem 1 as the verifier builds it, against hand computations."""

import numpy as np
import pytest

from sos_sim.certificate import load_certificate
from sos_sim.verify import PolyEval, Theorem1


def test_scalar_pair_by_hand(factories):
    # X = 2W - (EY + Y^T E^T) = [[10.2, 8.7], [8.7, 15.0]];  CW + DY = [[0.1, -0.1], [1.3, -2.4]]
    # R^-1 = diag(1, 1/0.1);  Q = [[g+d, -g], [-g, g+d]] = [[2, -1], [-1, 2]];  B = I
    expected = np.array([
        [10.2, 8.7, 0.1, 1.3, 1.0, 0.0],
        [8.7, 15.0, -0.1, -2.4, 0.0, 1.0],
        [0.1, -0.1, 1.0, 0.0, 0.0, 0.0],
        [1.3, -2.4, 0.0, 10.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0, 2.0, -1.0],
        [0.0, 1.0, 0.0, 0.0, -1.0, 2.0]])
    model = Theorem1(load_certificate(factories.pair()))
    assert model.names == frozenset()  # M is constant
    M, W, kill = model.assemble({}, 3)
    assert M.shape == (3, 6, 6)
    np.testing.assert_allclose(M, np.broadcast_to(expected, (3, 6, 6)), rtol=0, atol=1e-12)
    assert np.linalg.eigvalsh(expected)[0] == pytest.approx(0.94070686, abs=1e-7)
    assert (kill == 0).all()
    M2, _, _ = model.assemble({}, 3, reuse=True)
    np.testing.assert_array_equal(M2, M)


def trig_reference(x1, x2, th, u1, u2, d):
    """M of factories.trig() at one point, written out with numpy only."""
    c, s = np.cos(th), np.sin(th)
    W0 = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.0, 0.0, 2.0]])
    W1 = np.array([[0.5, 0.2, 0.1], [0.2, 0.3, 0.0], [0.1, 0.0, 0.4]])
    W2 = np.array([[0.1, 0.0, 0.0], [0.0, 0.2, 0.05], [0.0, 0.05, 0.0]])
    W = W0 + c * W1 + c * c * W2
    dW_dth = -s * (W1 + 2 * c * W2)
    f_th = -th + x2 ** 2 - d
    Wdot = dW_dth * f_th
    Y = np.array([[0.5, -1.0, 0.0]]) + s * np.array([[0.1, 0.2, 0.3]])
    A = np.array([[-2.0, 0, 0], [0, -1.0, c * u2], [0, 2 * x2, -1.0]])
    B = np.array([[1.0, 0.0, 0.0], [0.0, s, 1.0], [0.0, 0.0, -1.0]])  # columns u1, u2, d
    E = np.array([[0.0], [1.0], [0.0]])
    C = np.array([[1.0, -1.0, 0.0], [0.0, 0.0, 0.0]])
    D = np.array([[0.0], [1.0]])
    gamma = delta = mu = 1.0
    eta = 0.1
    Q = np.array([[gamma + delta, -gamma, 0], [-gamma, gamma + delta, 0], [0, 0, mu]])
    X = Wdot - W @ A.T - A @ W - E @ Y - Y.T @ E.T
    G = C @ W + D @ Y
    return np.block([[X, G.T, B], [G, np.diag([1.0, 1 / eta]), np.zeros((2, 3))],
                     [B.T, np.zeros((3, 2)), Q]]), W


def test_trig_certificate_matches_a_numpy_reference(factories):
    cert = load_certificate(factories.trig())
    model = Theorem1(cert)
    assert model.names == {"x2", "th", "u2", "d"}  # x1, u1 enter M only through constants
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1, 1, (20, 6))
    names = ["x1", "x2", "th", "u1", "u2", "d"]
    env = {n: pts[:, j] for j, n in enumerate(names)}
    M, W, kill = model.assemble(env, len(pts))
    assert model.size == 8 and M.shape == (20, 8, 8)
    for k, row in enumerate(pts):
        ref, Wref = trig_reference(*row)
        np.testing.assert_allclose(M[k], ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(W[k], Wref, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(M, np.swapaxes(M, 1, 2))
    assert (kill == 0).all()  # W depends on th only, Ed = e_x2


def test_poly_derivative_matches_finite_differences(factories):
    cert = load_certificate(factories.trig())
    for pm in (cert.W, cert.Y):
        ev = PolyEval(pm)
        th = np.linspace(-1.2, 1.2, 9)
        h = 1e-6
        fd = (ev.values({"th": th + h}, 9) - ev.values({"th": th - h}, 9)) / (2 * h)
        np.testing.assert_allclose(ev.derivative({"th": th}, 9, "th"), fd, atol=1e-8)
        assert ev.derivative({"th": th}, 9, "x2") is None


def test_killing_residual_of_a_state_dependent_column(factories):
    # Ed = [[x2]]: de/dx = e2 e2^T, so the residual is -(J W + W J^T) = [[0, -5], [-5, -10.2]]
    data = factories.pair(box={"x2": [-1, 1]})
    data["problem"]["sigma2"]["driving"] = [["x2"]]
    model = Theorem1(load_certificate(data))
    _, _, kill = model.assemble({"x2": np.array([0.3, -0.2])}, 2)
    np.testing.assert_allclose(kill, [10.2, 10.2])
    # W varying along a constant column: the residual is |dW/dx2| = |W1|
    data = factories.pair(box={"x2": [-1, 1], "u2": [-1, 1]})
    data["W"] = {"variables": ["x2"], "shape": [2, 2], "terms": [
        {"exponent": [0], "coefficients": [[5.1, 5.0], [5.0, 5.1]]},
        {"exponent": [2], "coefficients": [[0.0, 0.0], [0.0, 0.25]]}]}
    model = Theorem1(load_certificate(data))
    _, _, kill = model.assemble({"x2": np.array([0.5, -2.0]), "u2": np.zeros(2)}, 2)
    np.testing.assert_allclose(kill, [0.25, 1.0])  # d/dx2 of 0.25 x2**2 = 0.5 x2
