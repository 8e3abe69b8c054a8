"""Similarity certificates (Theorem 1 of theory.md), the necessary condition (Theorem 2), and
the sampled re-check.

    certify(sigma1, sigma2, domain, ...)  ->  SimilarityResult   (status, constants, W, Y, ...)
    certify(..., route="theorem3", rate=λ)   Theorem 3's two stages: contraction metric, constants
    check_necessary(sigma1, domain)       ->  NecessaryResult    (.holds, .verdict, .diagnosis)
    trade_off(sigma1, sigma2, domain)      ->  TradeOff  (γ+δ+μ against fixed η, range found)
    theorem1_matrix(A, B, C, D, E, W, Wdot, Y, constants, q_basis)   the LMI as an SOS expression
    theorem1_for(composite, W, Y, constants)                         the same from a Composite
"""

from .certify import METHODS, certify
from .tradeoff import TradeOff, trade_off
from .check import SampleCheck, sampled_check, theorem1_at
from .errors import KillingError, MethodError, ObjectiveError, SimilarityError
from .lmi import (Congruence, Constants, LMIInfo, evaluate_at, killing_residual,
                  metric_derivative, theorem1_for, theorem1_matrix)
from .necessary import NecessaryResult, check_necessary
from .objective import DEFAULTS, ObjectiveSpec, objective_spec
from .options import CertifyOptions
from .problem import Chart, PolynomialData, polynomial_data
from .result import STATUSES, SimilarityResult
from .theorem3 import DEFAULT_RATE, ROUTES

__all__ = [
    "DEFAULTS", "DEFAULT_RATE", "METHODS", "ROUTES", "STATUSES", "CertifyOptions", "Chart", "Congruence", "Constants", "KillingError",
    "LMIInfo", "MethodError", "NecessaryResult", "ObjectiveError", "ObjectiveSpec",
    "PolynomialData", "SampleCheck", "SimilarityError", "SimilarityResult", "certify",
    "check_necessary", "evaluate_at", "killing_residual", "metric_derivative", "objective_spec",
    "polynomial_data", "sampled_check", "theorem1_at", "theorem1_for", "theorem1_matrix",
    "trade_off", "TradeOff",
]
