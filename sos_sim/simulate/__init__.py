"""Use a similarity certificate: the driving input ud along geodesics of W⁻¹, closed-loop
simulation of Σ1 and Σ2, Definition 3 evaluated along the run, and plots (matplotlib optional).
"""

from .driving import DrivingLaw, default_embedding, driving_input, target_state
from .geodesic import (CallableMetric, Geodesic, RiemannianMetric, geodesic, path_energy,
                       straight_line)
from .metric import Metric, PolyMatrix
from .plot import plot_outputs
from .result import DomainWarning, EarlyStopWarning, SimulationResult
from .run import load_certificate, simulate

__all__ = [
    "CallableMetric", "DomainWarning", "EarlyStopWarning", "DrivingLaw", "Geodesic", "Metric", "PolyMatrix",
    "RiemannianMetric", "SimulationResult", "default_embedding", "driving_input", "geodesic",
    "load_certificate", "path_energy", "plot_outputs", "simulate", "straight_line",
    "target_state",
]
