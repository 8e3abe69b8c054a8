"""What ``certify`` tells a user whose search failed, and the clean-up of a solved W, Y."""

from __future__ import annotations

import numpy as np

from ..poly import PolynomialMatrix
from .necessary import NecessaryResult
from .objective import ObjectiveSpec


def suggestions(necessary: NecessaryResult | None, status: str, spec: ObjectiveSpec,
                W_degree: int, Y_degree: int, solver: str = "clarabel",
                route: str = "theorem1") -> str:
    """The "What to try" sentence of a failed search, from Theorem 2's verdict and the status."""
    tips = []
    if necessary is not None and necessary.fails:
        tips.append("give Σ1 a stabilising feedback (u1 = K x1 + v, which keeps the input "
                    "count) so that it contracts, or shrink the domain to a region where it does")
    else:
        if route == "theorem3":
            tips.append("route='theorem1' (stage 2 only scales the W, Y of stage 1; the direct "
                        "program searches W, Y together with the constants), or another rate")
        if status == "solver_failed":
            tips.append("numerical trouble: " + retry_hint(solver) + ", or rescale the states")
        tips.append(f"raise Y_degree (now {Y_degree}) or W_degree (now {W_degree})")
        if not spec.weights and not spec.maximize_eta:
            tips.append("relax the constants: larger gamma, delta, mu or smaller eta (or "
                        "minimize='gamma' / maximize='eta' to let the program choose)")
        tips.append("shrink the domain, or change Ed (more driving directions)")
    return "What to try: " + "; ".join(tips) + "."


def retry_hint(solver: str) -> str:
    """What to change when a solver's answer cannot be trusted."""
    other = "clarabel" if solver.lower() == "scs" else "scs"
    return (f"try a larger margin (first-order solvers such as SCS need about 1e-4 or more) or "
            f"solver={other!r}")


NOISE = 1e-12


def without_noise(P: PolynomialMatrix) -> PolynomialMatrix:
    """``P`` with coefficients below NOISE · max|P| set to 0.

    The solver leaves ~1e-13 where equality rows force a coefficient to zero (a monomial the
    Gram basis cannot produce, e.g. x1² in Y on an unbounded domain).  An exact re-check cannot
    round such a leftover away, while zeroing it moves M by far less than the margin, and
    every checker then sees the cleaned W, Y.
    """
    C = P.coefficients.copy()
    scale = float(np.abs(C).max(initial=0.0))
    C[np.abs(C) <= NOISE * scale] = 0.0
    return PolynomialMatrix(P.variables, P.exponents, C)
