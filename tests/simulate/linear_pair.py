"""Hand-made certificates for scalar linear pairs, and Theorem 1's M assembled with numpy.

Σ1: x1' = −x1 + u1 + d1, y1 = x1;  Σ2: x2' = a x2 + u2 + d2 + ud, y2 = x2, Ed = [[1]].
W = w I (constant), Y = [k, −k] (so K = Y/w annihilates the target direction (1, 1): the
implemented ud = K (x − x*) has exactly the certified differential δud = K δx).
"""

from __future__ import annotations

import numpy as np

# pole a of Σ2 -> (w, k, gamma, delta, mu, eta); M ⪰ 0 checked by lmi_min_eig in the tests
MATCHED = {"a": -1.0, "w": 1.0, "k": 1.0, "gamma": 1.0, "delta": 2.0, "mu": 2.5, "eta": 0.1}
MISMATCHED = {"a": 0.5, "w": 1.2, "k": 2.0, "gamma": 1.0, "delta": 4.0, "mu": 4.0, "eta": 0.1}


def certificate(a: float, w: float, k: float, gamma: float, delta: float, mu: float,
                eta: float, box: float = 5.0) -> dict:
    """A JSON-v1 certificate dict (constant W and Y) for the pair with Σ2's pole a."""
    return {
        "format": "sos-sim/similarity-certificate", "version": 1,
        "problem": {
            "sigma1": {"states": ["x1"], "inputs": ["u1"], "disturbances": ["d1"],
                       "parameters": {}, "dynamics": ["-x1 + u1 + d1"], "outputs": ["x1"]},
            "sigma2": {"states": ["x2"], "inputs": ["u2"], "disturbances": ["d2"],
                       "parameters": {"a": a}, "dynamics": ["a*x2 + u2 + d2"],
                       "outputs": ["x2"], "driving": [["1"]]},
            "domain": {"box": {"x1": [-box, box], "x2": [-box, box]}}},
        "constants": {"gamma": gamma, "delta": delta, "mu": mu, "eta": eta},
        "W": {"variables": [], "shape": [2, 2],
              "terms": [{"exponent": [], "coefficients": [[w, 0.0], [0.0, w]]}]},
        "Y": {"variables": [], "shape": [1, 2],
              "terms": [{"exponent": [], "coefficients": [[k, -k]]}]},
        "method": {"kind": "vertex", "solver": "by hand", "status": "optimal"},
    }


def lmi_matrix(a: float, w: float, k: float, gamma: float, delta: float, mu: float,
               eta: float) -> np.ndarray:
    """Theorem 1's M (theory.md) for the pair; constant W, so Ẇ = 0 and M has no x, w."""
    A = np.diag([-1.0, a])
    B = np.array([[1.0, 0, 1, 0], [0, 1, 0, 1]])          # columns u1, u2, d1, d2
    E, D = np.array([[0.0], [1.0]]), np.array([[0.0], [1.0]])
    C = np.array([[1.0, -1.0], [0.0, 0.0]])
    W, Y = w * np.eye(2), np.array([[k, -k]])
    Q = np.array([[gamma + delta, -gamma, 0, 0], [-gamma, gamma + delta, 0, 0],
                  [0, 0, mu, 0], [0, 0, 0, mu]])
    top = -W @ A.T - A @ W - E @ Y - Y.T @ E.T
    CWDY = C @ W + D @ Y
    return np.block([[top, CWDY.T, B], [CWDY, np.diag([1.0, 1.0 / eta]), np.zeros((2, 4))],
                     [B.T, np.zeros((4, 2)), Q]])
