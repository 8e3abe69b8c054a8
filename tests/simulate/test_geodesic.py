"""Minimal-energy paths: straight lines for constant metrics, spectral solutions otherwise."""

import numpy as np
import pytest

from sos_sim.simulate import CallableMetric, Metric, geodesic, path_energy, straight_line


def _matrix(entries, shape):
    out = np.zeros(shape + (2, 2))
    for (i, j), value in entries.items():
        out[..., i, j] = value
    return out


def disguised_flat(X):
    """M = Jᵀ J for φ(x) = (x1 + x2², x2): flat, geodesics are φ⁻¹ of straight lines."""
    x2 = X[..., 1]
    J = _matrix({(0, 0): 1.0, (0, 1): 2 * x2, (1, 1): 1.0}, X.shape[:-1])
    return np.swapaxes(J, -1, -2) @ J


def phi(x):
    return np.array([x[0] + x[1] ** 2, x[1]])


def warped(X):
    """M = diag(1, 1 + x1²): no closed form; cheaper to cross x2 near x1 = 0."""
    return _matrix({(0, 0): 1.0, (1, 1): 1 + X[..., 0] ** 2}, X.shape[:-1])


def test_constant_metric_gives_the_straight_line():
    M = np.array([[2.0, 0.5], [0.5, 1.0]])
    a, b = np.array([1.0, -2.0]), np.array([-0.5, 3.0])
    path = geodesic(a, b, CallableMetric(lambda X: np.broadcast_to(M, X.shape[:-1] + (2, 2)),
                                         is_constant=True))
    assert path.straight
    np.testing.assert_allclose(path.points, a + path.nodes[:, None] * (b - a), atol=1e-15)
    np.testing.assert_allclose(path(np.array([0.0, 0.3, 1.0])),
                               [a, a + 0.3 * (b - a), b], atol=1e-14)
    assert path.energy == pytest.approx((b - a) @ M @ (b - a), rel=1e-14)
    np.testing.assert_allclose(path.integrate(lambda X: np.broadcast_to(np.eye(2), (len(X), 2, 2))),
                               b - a, atol=1e-14)


def test_constant_certificate_metric_is_solved_in_closed_form():
    cert = {"problem": {"sigma1": {"states": ["a"]}, "sigma2": {"states": ["b"]}},
            "W": {"variables": [], "shape": [2, 2],
                  "terms": [{"exponent": [], "coefficients": [[2, 1], [1, 2]]}]},
            "Y": {"variables": [], "shape": [1, 2], "terms": []}}
    metric = Metric.from_certificate(cert)
    a, b = np.zeros(2), np.array([1.0, 2.0])
    path = geodesic(a, b, metric)
    assert path.straight
    assert path.energy == pytest.approx(b @ np.linalg.inv([[2, 1], [1, 2]]) @ b, rel=1e-14)


def test_flat_metric_in_disguise_recovers_the_true_geodesic():
    a, b = np.array([0.3, -1.0]), np.array([1.0, 1.5])
    path = geodesic(a, b, CallableMetric(disguised_flat), degree=8)
    true = np.sum((phi(b) - phi(a)) ** 2)
    assert path.energy == pytest.approx(true, rel=1e-9)
    s = path.nodes
    expected_x2 = a[1] + s * (b[1] - a[1])
    expected_x1 = (phi(a)[0] + s * (phi(b)[0] - phi(a)[0])) - expected_x2 ** 2
    np.testing.assert_allclose(path.points, np.stack([expected_x1, expected_x2], 1), atol=1e-6)
    straight = path_energy(a + s[:, None] * (b - a), CallableMetric(disguised_flat))
    assert path.energy < straight


def test_state_dependent_metric_beats_the_straight_line_and_converges():
    a, b = np.array([-1.5, 0.0]), np.array([1.5, 2.0])
    metric = CallableMetric(warped)
    reference = geodesic(a, b, metric, degree=24).energy
    line = path_energy(a + np.linspace(0, 1, 3)[:, None] * (b - a), metric, n_quad=40)
    assert line == pytest.approx(16.0, rel=1e-12)      # ∫ 9 + 4(1 + (3s − 1.5)²) ds
    errors = []
    for degree in (4, 8, 12):
        path = geodesic(a, b, metric, degree=degree)
        assert path.energy <= line
        errors.append(path.energy - reference)
    assert reference < 0.95 * line
    assert errors[0] > errors[1] > errors[2] >= -1e-12 and errors[2] < 1e-7 * reference


def test_analytic_and_finite_difference_gradients_agree():
    cert = {"problem": {"sigma1": {"states": ["x1"]}, "sigma2": {"states": ["x2"]}},
            "W": {"variables": ["x2"], "shape": [2, 2], "terms": [
                {"exponent": [0], "coefficients": [[1, 0], [0, 1]]},
                {"exponent": [1], "coefficients": [[0, -2], [-2, 0]]},
                {"exponent": [2], "coefficients": [[4, 0], [0, 0]]}]},
            "Y": {"variables": [], "shape": [1, 2], "terms": []}}
    metric = Metric.from_certificate(cert)            # W = (JᵀJ)⁻¹ of disguised_flat
    a, b = np.array([0.3, -1.0]), np.array([1.0, 1.5])
    analytic = geodesic(a, b, metric)
    numeric = geodesic(a, b, CallableMetric(metric.M))
    assert analytic.energy == pytest.approx(np.sum((phi(b) - phi(a)) ** 2), rel=1e-9)
    np.testing.assert_allclose(analytic.points, numeric.points, atol=1e-6)


@pytest.mark.parametrize("method", ["L-BFGS-B", "SLSQP"])
def test_other_scipy_methods(method):
    a, b = np.array([0.3, -1.0]), np.array([1.0, 1.5])
    path = geodesic(a, b, CallableMetric(disguised_flat), method=method)
    assert path.energy == pytest.approx(np.sum((phi(b) - phi(a)) ** 2), rel=1e-8)


def test_warm_start_reuses_the_previous_shape():
    metric = CallableMetric(warped)
    a, b = np.array([-1.5, 0.0]), np.array([1.5, 2.0])
    first = geodesic(a, b, metric)
    cold = geodesic(a + 0.01, b - 0.02, metric)
    warm = geodesic(a + 0.01, b - 0.02, metric, warm=first)
    assert warm.energy == pytest.approx(cold.energy, rel=1e-10)
    assert warm.iterations < cold.iterations
    np.testing.assert_array_equal(warm.points[[0, -1]], [a + 0.01, b - 0.02])


def test_indefinite_metric_is_refused():
    bad = CallableMetric(lambda X: _matrix({(0, 0): 1.0, (1, 1): 1 - X[..., 0] ** 2},
                                          X.shape[:-1]))
    with pytest.raises(ValueError, match="not positive definite"):
        geodesic(np.array([-3.0, 0.0]), np.array([3.0, 1.0]), bad)


def test_straight_line_helper_and_zero_length_path():
    M = np.eye(2)
    path = straight_line(np.ones(2), np.ones(2), M)
    assert path.energy == 0.0
    assert geodesic(np.ones(2), np.ones(2), CallableMetric(warped)).energy == 0.0
