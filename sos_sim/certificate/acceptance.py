"""What "the certificate holds at a sampled point" means: one table for every checker.

``certify``'s sampled re-check (original functions) and the independent verifier (the
certificate's own expressions) both decide with these numbers, so that ``certify`` can never call
"certified" what ``sos-sim verify`` rejects.  The table lives in the certificate package because
it is part of what a certificate promises, and because both the modelling layers and the
verifier may import from here.

Names that the domain box leaves unbounded are legitimate (an SOS proof covers them globally),
but sampling cannot cover all of R: every checker draws them from one recorded law,
:data:`UNBOUNDED_LAW` (N(0, 1) unless the certificate records another), and says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Tolerances:
    """Pass thresholds at every sampled point.

    eigenvalue : λ_min(D^-1/2 M D^-1/2) >= -eigenvalue (D = diag M: scale-free).
    w_min : λ_min(W) >= w_min (the format's α1 > 0).
    killing : max |L_e W| <= killing · max|W| over Ed's columns e (relative Killing residual).
    """

    eigenvalue: float = 1e-9
    w_min: float = 1e-9
    killing: float = 1e-9


TOLERANCES = Tolerances()


@dataclass(frozen=True)
class UnboundedLaw:
    """How names without a box bound are sampled: ``law`` "normal" with standard deviation
    ``scale`` (the only law of format v1)."""

    law: str = "normal"
    scale: float = 1.0

    def to_json(self) -> dict[str, Any]:
        return {"law": self.law, "scale": self.scale}

    def describe(self, names) -> str:
        return (f"unbounded name(s) {', '.join(names)} sampled from N(0, {self.scale:g}^2) "
                "(the SOS proof covers them globally; sampling only spot-checks)")


UNBOUNDED_LAW = UnboundedLaw()
