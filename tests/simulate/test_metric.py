"""W(x), Y(x), K(x) = Y W⁻¹ and dM/dx read from certificate 'terms' (certificate-format.md)."""

import numpy as np
import pytest

from sos_sim.simulate import Metric, PolyMatrix

STATES = ["x1", "th"]


def trig_certificate() -> dict:
    """W = [[2 + sin²th, x1 cos th], [x1 cos th, 3]], Y = [[1 + x1, sin th]]."""
    return {
        "problem": {"sigma1": {"states": ["x1"]}, "sigma2": {"states": ["th"]}},
        "W": {"variables": ["x1", "sin(th)", "cos(th)"], "shape": [2, 2], "terms": [
            {"exponent": [0, 0, 0], "coefficients": [[2, 0], [0, 3]]},
            {"exponent": [0, 2, 0], "coefficients": [[1, 0], [0, 0]]},
            {"exponent": [1, 0, 1], "coefficients": [[0, 1], [1, 0]]}]},
        "Y": {"variables": ["x1", "sin( th )"], "shape": [1, 2], "terms": [
            {"exponent": [0, 0], "coefficients": [[1, 0]]},
            {"exponent": [1, 0], "coefficients": [[1, 0]]},
            {"exponent": [0, 1], "coefficients": [[0, 1]]}]},
    }


def exact_W(X: np.ndarray) -> np.ndarray:
    x1, th = X[..., 0], X[..., 1]
    W = np.empty(X.shape[:-1] + (2, 2))
    W[..., 0, 0], W[..., 1, 1] = 2 + np.sin(th) ** 2, 3.0
    W[..., 0, 1] = W[..., 1, 0] = x1 * np.cos(th)
    return W


def test_values_match_the_formula_at_random_points():
    metric = Metric.from_certificate(trig_certificate())
    X = np.random.default_rng(0).uniform(-1, 1, size=(7, 2))
    np.testing.assert_allclose(metric.W(X), exact_W(X), atol=1e-14)
    Y = np.stack([1 + X[:, 0], np.sin(X[:, 1])], axis=-1)[:, None, :]
    np.testing.assert_allclose(metric.Y(X), Y, atol=1e-14)
    K = np.einsum("qij,qjk->qik", Y, np.linalg.inv(exact_W(X)))
    np.testing.assert_allclose(metric.K(X), K, atol=1e-13)
    np.testing.assert_allclose(metric.M(X) @ metric.W(X), np.broadcast_to(np.eye(2), (7, 2, 2)),
                               atol=1e-13)
    assert not metric.is_constant and metric.qd == 1


def test_any_leading_shape_broadcasts():
    metric = Metric.from_certificate(trig_certificate())
    X = np.random.default_rng(1).uniform(-1, 1, size=(3, 4, 2))
    assert metric.W(X).shape == (3, 4, 2, 2) and metric.K(X).shape == (3, 4, 1, 2)
    assert metric.W(X[0, 0]).shape == (2, 2)
    np.testing.assert_allclose(metric.W(X)[2, 1], metric.W(X[2, 1]))


def test_derivatives_match_central_differences():
    metric = Metric.from_certificate(trig_certificate())
    X = np.random.default_rng(2).uniform(-1, 1, size=(5, 2))
    h = 1e-6
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        fd_W = (metric.W_poly(X + e) - metric.W_poly(X - e)) / (2 * h)
        np.testing.assert_allclose(metric.W_poly.gradient(X, 2)[:, k], fd_W, atol=1e-8)
        fd_M = (metric.M(X + e) - metric.M(X - e)) / (2 * h)
        np.testing.assert_allclose(metric.dM(X)[:, k], fd_M, atol=1e-8)


def test_constant_matrices():
    data = {"variables": [], "shape": [1, 2], "terms": [{"exponent": [], "coefficients": [[1, 2]]},
                                                        {"exponent": [], "coefficients": [[3, 4]]}]}
    P = PolyMatrix.from_dict(data, STATES, "Y")
    assert P.is_constant
    np.testing.assert_array_equal(P(np.zeros((4, 2))), np.broadcast_to([[4.0, 6.0]], (4, 1, 2)))
    assert not P.gradient(np.zeros(2), 2).any()


@pytest.mark.parametrize("variable", ["u1", "x1*th", "sin(2*th)", "exp(th)"])
def test_variables_must_be_states_or_sin_cos_of_one(variable):
    data = {"variables": [variable], "shape": [1, 1],
            "terms": [{"exponent": [1], "coefficients": [[1]]}]}
    with pytest.raises(ValueError, match="not a state name or sin/cos"):
        PolyMatrix.from_dict(data, STATES, "W")


def test_bad_terms_and_shapes_are_refused():
    bad = {"variables": ["x1"], "shape": [2, 2], "terms": [{"exponent": [1, 0],
                                                            "coefficients": [[1, 0], [0, 1]]}]}
    with pytest.raises(ValueError, match="exponent"):
        PolyMatrix.from_dict(bad, STATES, "W")
    bad = {"variables": [], "shape": [2, 2], "terms": [{"exponent": [], "coefficients": [[1]]}]}
    with pytest.raises(ValueError, match="coefficients"):
        PolyMatrix.from_dict(bad, STATES, "W")
    W = PolyMatrix.from_dict({"variables": [], "shape": [3, 3], "terms": []}, STATES, "W")
    Y = PolyMatrix.from_dict({"variables": [], "shape": [1, 2], "terms": []}, STATES, "Y")
    with pytest.raises(ValueError, match="n = 2"):
        Metric(W, Y, STATES)
