"""The exact rebuild of Theorem 1's M against the sampling verifier's float M at points."""

import math

import numpy as np
import pytest

from sos_sim.certificate import load_certificate
from sos_sim.exact.rational import as_float
from sos_sim.exact.theorem1 import rebuild
from sos_sim.verify import Theorem1


def evaluate(matrix, ring, point: dict) -> np.ndarray:
    """Float value of an ExactMatrix at a point of the base names."""
    values = []
    for v in ring.variables:
        if v.startswith("sin("):
            values.append(math.sin(point[v[4:-1]]))
        elif v.startswith("cos("):
            values.append(math.cos(point[v[4:-1]]))
        else:
            values.append(point.get(v, 0.0))
    r, c = matrix.shape
    out = np.zeros((r, c))
    for i in range(r):
        for j in range(c):
            for exps, coef in matrix[i, j].terms.items():
                out[i, j] += as_float(coef) * math.prod(x ** e for x, e in zip(values, exps))
    return out


def compare(cert_dict, points=5, seed=0):
    cert = load_certificate(cert_dict)
    th = rebuild(cert)
    model = Theorem1(cert)
    rng = np.random.default_rng(seed)
    box = cert.problem.domain.box
    for _ in range(points):
        point = {k: float(rng.uniform(*box.get(k, (-1.0, 1.0)))) for k in cert.problem.names}
        env = {k: np.array([v]) for k, v in point.items()}
        M, _, kill = model.assemble(env, 1)
        np.testing.assert_allclose(evaluate(th.M, th.ring, point), M[0], rtol=1e-12, atol=1e-12)
    return th, kill


def test_scalar_pair_is_constant_and_matches(factories):
    th, _ = compare(factories.pair())
    assert th.M.is_constant() and th.size == 6 and not th.parameters
    assert as_float(th.M.constant_value()[3][3]) == pytest.approx(10.0)  # 1 / eta


def test_nonlinear_pair_matches_at_random_points(factories):
    th, _ = compare(factories.nonlinear())
    assert th.M.degree_in("x1") == 1 and th.M.degree_in("x2") == 1


def test_trig_metric_chain_rule_and_killing(factories):
    th, kill = compare(factories.trig())
    assert {"sin(th)", "cos(th)"} <= set(th.ring.variables)
    # Ed = [1, 0] along x2 and W depends on th only: the Killing residual is exactly zero
    assert all(K.map(th.ring.reduce).max_abs_coefficient() == 0 for K in th.killing)
    assert float(np.max(kill)) < 1e-12


def test_a_sign_term_becomes_an_interval_parameter(factories):
    d = factories.pair(dyn2="-x2 - x2**2*sign(x2) + u2")
    d["problem"]["domain"]["box"] = {"x2": [-1.0, 1.0]}
    th = rebuild(load_certificate(d))
    assert [p.where for p in th.parameters] == ["df2[0]/dx2"]
    assert th.M.degree_in(th.parameters[0].name) == 1


def test_killing_residual_is_nonzero_when_W_varies_along_Ed(factories):
    d = factories.pair()
    d["W"] = {"variables": ["x2"], "shape": [2, 2], "terms": [
        {"exponent": [0], "coefficients": [[5.1, 5.0], [5.0, 5.1]]},
        {"exponent": [1], "coefficients": [[0.0, 0.0], [0.0, 0.5]]}]}
    th = rebuild(load_certificate(d))
    assert max(as_float(K.max_abs_coefficient()) for K in th.killing) == pytest.approx(0.5)
