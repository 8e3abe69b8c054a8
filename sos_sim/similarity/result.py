"""What :func:`~sos_sim.similarity.certify` returns.

    status        "certified"      proved on the whole domain (method sos or vertex) with a margin,
                                   and re-checked by sampling with the original functions
                  "grid_feasible"  the LMI holds at the grid points only: NOT A PROOF between them
                  "infeasible"     the program (or Theorem 2, before solving) says no certificate
                  "solver_failed"  the solver gave no usable answer, or its answer failed the
                                   sampled re-check or the independent verifier
    route         "theorem1" (one program) or "theorem3" (contraction metric, then constants;
                  ``details["theorem3"]`` holds the rate, stage 1's record and the scale t)
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..certificate import FORMAT, UNBOUNDED_LAW, VERSION
from ..poly import PolynomialMatrix
from ..sos import SOSResult
from ..systems import Composite, Domain
from .check import SampleCheck
from .necessary import NecessaryResult

STATUSES = ("certified", "grid_feasible", "infeasible", "solver_failed")
NOT_A_PROOF = ("NOT A PROOF: method 'grid' imposes the Theorem 1 LMI at the grid points only; "
               "nothing is proved between them")


@dataclass(eq=False)
class SimilarityResult:
    """Outcome of a similarity search: constants, W, Y, how they were found, and checks."""

    status: str
    method: str
    constants: dict[str, float]
    W: PolynomialMatrix | None
    Y: PolynomialMatrix | None
    variables: dict[str, str]  # variable of W / Y -> certificate text ("x1", "sin(th)")
    margin: float
    diagnosis: str
    composite: Composite
    domain: Domain
    notes: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    check: SampleCheck | None = None
    necessary: NecessaryResult | None = None
    sos: SOSResult | None = None
    details: dict[str, Any] = field(default_factory=dict)
    sos_identity: dict[str, Any] | None = None  # certified sos / vertex: see .identity
    verification: Any = None  # the independent verifier's VerifyReport (certify(verify=True))
    congruence: Any = None  # the Congruence the program was solved in (warm starts; not saved)

    @property
    def certified(self) -> bool:
        """True only for a proof on the whole domain (never for a grid)."""
        return self.status == "certified"

    @property
    def is_proof(self) -> bool:
        return self.certified and self.method in ("sos", "vertex")

    @property
    def route(self) -> str:
        """How W, Y were found: "theorem1" (with the constants) or "theorem3" (two stages)."""
        return self.details.get("route", "theorem1")

    def summary(self) -> str:
        route = ""
        if self.route == "theorem3":
            route = f", route theorem3 with rate {self.details['theorem3']['rate']:g}"
        objective = self.details.get("objective")
        lines = [f"status: {self.status} (method {self.method}{route}"
                 + (f"; {objective})" if objective else ")")]
        if self.method == "grid":
            lines.append(NOT_A_PROOF)
        if self.constants:
            lines.append("constants: " + ", ".join(f"{k} = {v:.6g}"
                                                   for k, v in self.constants.items()))
        d = self.details
        if "lmi_size" in d:
            schur = {"full": "over all of Q", "partial": "over the fixed block of Q"}.get(
                d["schur"], "not used")
            lines.append(f"LMI {d['lmi_size']}x{d['lmi_size']} (full Theorem 1 size "
                         f"{d['full_size']}; Schur complement {schur}), {d.get('n_lmis', 1)} "
                         f"LMI(s), margin {self.margin:g}")
        if d.get("vertices"):
            lines.append("vertices (exact, M multi-affine): " + ", ".join(
                f"{k} in {v}" for k, v in d["vertices"].items()))
        if self.check is not None:
            lines.append(self.check.describe())
        if self.verification is not None:
            lines.append(f"independent verifier: {self.verification.summary()}")
        if self.diagnosis:
            lines.append(self.diagnosis)
        lines += [f"note: {n}" for n in self.notes]
        lines.append("timings: " + ", ".join(f"{k} {v:.3f}s" for k, v in self.timings.items()))
        return "\n".join(lines)

    __str__ = summary

    def save(self, path, *, exact: bool = False, verify_options=None):
        """Write the certificate (JSON v1, atomically) after the checks ``sos-sim certify``
        runs (:func:`.pipeline.accept`: the independent verifier, and the exact re-check with
        ``exact``).  Raises ValueError, saying why, when the result is not certified or a check
        fails; returns the :class:`.pipeline.Outcome`."""
        from .pipeline import accept

        outcome = accept(self, path, verify_options=verify_options, exact=exact)
        if not outcome.accepted:
            raise ValueError(f"{path} not written: {outcome.refused}")
        return outcome

    def certificate(self) -> dict[str, Any]:
        """The certificate-format v1 dictionary (docs/certificate-format.md), with the
        optional field "sos_identity" (:mod:`.identity`) when the result recorded one."""
        if self.status not in ("certified", "grid_feasible"):
            raise ValueError(f"no certificate: the status is {self.status!r}")
        from .. import __version__

        method: dict[str, Any] = {"kind": self.method, "margin": self.margin,
                                  "solve_seconds": self.timings.get("solve", 0.0)}
        if self.sos is not None:
            method.update(solver=self.sos.solver, status=self.sos.status)
        for key in ("objective", "schur", "vertices", "grid_points", "lmi_size", "abstractions"):
            if key in self.details:
                method[key] = self.details[key]
        if self.route == "theorem3":
            method.update(route="theorem3", rate=self.details["theorem3"]["rate"])
        problem = self.composite.to_dict(self.domain)
        names = [v.name for v in self.composite.x + self.composite.w]
        if any(self.domain.bounds(v) is None for v in names):
            problem["domain"]["unbounded"] = UNBOUNDED_LAW.to_json()
        out = {"format": FORMAT, "version": VERSION,
               "problem": problem, "constants": dict(self.constants),
               "W": polynomial_json(self.W, self.variables),
               "method": method, "sos_sim_version": __version__}
        if self.Y is not None:
            out["Y"] = polynomial_json(self.Y, self.variables)
        if self.sos_identity is not None and self.method in ("sos", "vertex"):
            out["sos_identity"] = copy.deepcopy(self.sos_identity)
        return out


def polynomial_json(P: PolynomialMatrix, meaning: dict[str, str]) -> dict[str, Any]:
    """A polynomial matrix in the certificate's term format."""
    used = [j for j in range(len(P.variables)) if P.exponents[:, j].any()]
    return {"variables": [meaning.get(P.variables[j], P.variables[j]) for j in used],
            "shape": list(P.shape),
            "terms": [{"exponent": [int(e) for e in P.exponents[t, used]],
                       "coefficients": np.asarray(P.coefficients[t]).tolist()}
                      for t in range(P.n_terms)]}
