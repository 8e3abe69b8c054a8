"""ud = ∫ K(c) c' ds along the geodesic from x* = (x1, P x1) to x (sign: see driving.py)."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from sos_sim.simulate import DrivingLaw, Metric, default_embedding, driving_input, target_state


def _load_pair():
    name = "sos_sim_simulate_linear_pair"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(
            "linear_pair.py"))
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


pair = _load_pair()


def constant_metric(W, Y, states1, states2):
    W, Y = np.asarray(W, dtype=float), np.asarray(Y, dtype=float)
    return Metric.from_certificate({
        "problem": {"sigma1": {"states": states1}, "sigma2": {"states": states2}},
        "W": {"variables": [], "shape": list(W.shape),
              "terms": [{"exponent": [], "coefficients": W.tolist()}]},
        "Y": {"variables": [], "shape": list(Y.shape),
              "terms": [{"exponent": [], "coefficients": Y.tolist()}]}})


def test_constant_W_and_Y_give_K_times_x_minus_target():
    W = np.array([[2.0, 0.3, 0.1], [0.3, 1.5, 0.2], [0.1, 0.2, 1.0]])
    Y = np.array([[0.5, -1.0, 2.0], [1.0, 0.0, -0.5]])
    metric = constant_metric(W, Y, ["a"], ["b", "c"])
    P = default_embedding(1, 2)
    np.testing.assert_array_equal(P, [[1.0], [0.0]])
    K = Y @ np.linalg.inv(W)
    law = DrivingLaw(metric, 1)
    for x in np.random.default_rng(0).normal(size=(5, 3)):
        x_star = np.array([x[0], x[0], 0.0])
        np.testing.assert_allclose(target_state(x, 1, P), x_star)
        np.testing.assert_allclose(law(x), K @ (x - x_star), atol=1e-13)
        ud, path = driving_input(metric, x, 1)           # the quadrature, not the shortcut
        np.testing.assert_allclose(ud, K @ (x - x_star), atol=1e-13)
        assert path.straight and path.energy == pytest.approx(
            (x - x_star) @ np.linalg.inv(W) @ (x - x_star), rel=1e-12)
        np.testing.assert_allclose(path.points[[0, -1]], [x_star, x])
        assert law.energy(x) == pytest.approx(path.energy, rel=1e-12)


def test_ud_vanishes_on_the_target_and_the_embedding_is_used():
    P = np.array([[2.0], [-1.0]])
    metric = constant_metric(np.eye(3), [[1.0, 2.0, 3.0]], ["a"], ["b", "c"])
    law = DrivingLaw(metric, 1, P)
    assert law(np.array([0.7, 1.4, -0.7]))[0] == pytest.approx(0.0, abs=1e-15)
    assert law(np.array([0.7, 0.0, 0.0]))[0] == pytest.approx(-(2 * 1.4 + 3 * -0.7))
    with pytest.raises(ValueError, match="2 x 1"):
        DrivingLaw(metric, 1, np.eye(2))


def test_sign_is_the_one_theorem_1_certifies():
    """With Y = K W the LMI's (1,1) block certifies δẋ = (A + E K) δx, i.e. δud = +K δx.

    Scalar pair Σ1 = Σ2 = (x' = −x + u): W = I, Y = [2, −2] satisfies M ⪰ 0.  Our ud = K (x − x*)
    gives the error pole −3; the "x to x*" sign of theory.md, K (x* − x), gives +1.
    """
    args = dict(a=-1.0, w=1.0, k=2.0, gamma=2.0, delta=4.0, mu=4.0, eta=0.05)
    assert np.linalg.eigvalsh(pair.lmi_matrix(**args)).min() > 0
    law = DrivingLaw(Metric.from_certificate(pair.certificate(**args)), 1)
    h = 1e-6
    grad = np.array([(law(np.array([h, 0.0])) - law(np.array([-h, 0.0])))[0],
                     (law(np.array([0.0, h])) - law(np.array([0.0, -h])))[0]]) / (2 * h)
    K = np.array([2.0, -2.0])
    np.testing.assert_allclose(grad, K, atol=1e-9)            # δud = K δx exactly
    A, E = -np.eye(2), np.array([[0.0], [1.0]])
    assert np.linalg.eigvals(A + E @ grad[None, :]).real.max() < 0
    assert np.linalg.eigvals(A - E @ grad[None, :]).real.max() == pytest.approx(1.0)


def test_state_dependent_metric_matches_the_closed_form():
    """W = (JᵀJ)⁻¹ for φ(x) = (x1 + x2², x2): geodesics are φ⁻¹(lines), so with constant Y

    ud = Y ∫₀¹ J(c)ᵀ ds Δ = Y [Δ1, (x1 + x2) Δ1 + Δ2],  Δ = φ(x) − φ(x*),  E = |Δ|².
    """
    cert = {"problem": {"sigma1": {"states": ["x1"]}, "sigma2": {"states": ["x2"]}},
            "W": {"variables": ["x2"], "shape": [2, 2], "terms": [
                {"exponent": [0], "coefficients": [[1, 0], [0, 1]]},
                {"exponent": [1], "coefficients": [[0, -2], [-2, 0]]},
                {"exponent": [2], "coefficients": [[4, 0], [0, 0]]}]},
            "Y": {"variables": [], "shape": [1, 2],
                  "terms": [{"exponent": [], "coefficients": [[1.0, -0.5]]}]}}
    metric = Metric.from_certificate(cert)
    law = DrivingLaw(metric, 1)
    Y = np.array([1.0, -0.5])
    for x1, x2 in [(0.3, -0.8), (1.0, 1.5), (-0.5, 0.2), (-0.49, 0.21)]:
        delta = np.array([x2 ** 2 - x1 ** 2, x2 - x1])
        expected = Y @ np.array([delta[0], (x1 + x2) * delta[0] + delta[1]])
        x = np.array([x1, x2])
        assert law(x)[0] == pytest.approx(expected, rel=1e-7)
        assert law.energy(x) == pytest.approx(delta @ delta, rel=1e-9)
    assert law.last is not None and not law.last.straight
