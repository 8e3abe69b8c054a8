"""The result of :func:`~sos_sim.simulate.run.simulate`: sampled signals and Definition 3."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


class DomainWarning(UserWarning):
    """The trajectory left the certificate's domain: the similarity bound is not claimed there."""


class EarlyStopWarning(RuntimeWarning):
    """A limit (state-norm blow-up or wall-clock budget) ended the run before t_final."""


def _finite_or_none(values: np.ndarray) -> list[Any]:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, dtype=float)]


def _limit(value: float | None) -> float | None:
    """A limit for JSON: None when disabled (None or infinite)."""
    return float(value) if value is not None and math.isfinite(value) else None


@dataclass(eq=False)
class SimulationResult:
    """Samples (rows = times) of states, outputs, inputs, ud and both sides of Definition 3.

    ``lhs[k] = ∫₀^{t_k} ‖y1−y2‖²``; ``rhs[k] = γ∫‖u1−u2‖² + δ∫‖(u1,u2)‖² + μ∫‖(d1,d2)‖²
    − η∫‖ud‖² + b``; ``b`` the Riemannian energy between x(0) and x*(0).
    ``diagnostics["K_target_tangent"]``: max over samples of ‖K [I; P]‖ / ‖K‖.  The simulated
    ud = ∫ K c' vanishes on the target x* = (x1, P x1), so its differential equals the certified
    δud = K δx only where K annihilates the target's tangent [I; P] (for constant K: ∂ud/∂x =
    K − [K [I; P], 0]); a large value means the run tests a law whose differential differs from
    the one Theorem 1 certified.

    ``blowup`` and ``max_seconds`` are the run's limits (None: off); when one of them ended the
    run before ``t_final``, ``stop_reason`` is its name and ``stop_message`` (also listed in
    ``warnings``) says when, and the samples end at that time.
    """

    t: np.ndarray
    x1: np.ndarray
    x2: np.ndarray
    y1: np.ndarray
    y2: np.ndarray
    ud: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    lhs: np.ndarray
    rhs: np.ndarray
    b: float
    constants: dict[str, float]
    use_driving: bool
    inside: np.ndarray
    x_target: np.ndarray
    warnings: list[str] = field(default_factory=list)
    names: dict[str, list[str]] = field(default_factory=dict)
    solver: dict[str, Any] = field(default_factory=dict)
    diagnostics: dict[str, float] = field(default_factory=dict)
    t_final: float | None = None
    blowup: float | None = None
    max_seconds: float | None = None
    stop_reason: str | None = None
    stop_message: str = ""

    @property
    def stopped_early(self) -> bool:
        """Whether a limit (``stop_reason``) ended the run before t_final."""
        return self.stop_reason is not None

    @property
    def ratio(self) -> np.ndarray:
        """lhs / rhs per sample (0 where both vanish, inf where only rhs <= 0)."""
        lhs, rhs = self.lhs, self.rhs
        with np.errstate(divide="ignore", invalid="ignore"):
            out = np.where(rhs > 0, lhs / np.where(rhs > 0, rhs, 1.0), np.inf)
        return np.where((lhs <= 0) & (rhs <= 0), 0.0, out)

    def holds(self, rtol: float = 1e-6, atol: float = 1e-9) -> np.ndarray:
        """Per sample: lhs <= rhs up to ``atol + rtol·max(|lhs|, |rhs|)`` (integration error)."""
        slack = atol + rtol * np.maximum(np.abs(self.lhs), np.abs(self.rhs))
        return self.lhs <= self.rhs + slack

    @property
    def max_ratio(self) -> float:
        """The largest lhs/rhs over the samples (<= 1 when the inequality holds throughout)."""
        return float(np.max(self.ratio))

    @property
    def error(self) -> np.ndarray:
        """‖y1 − y2‖ per sample."""
        return np.linalg.norm(self.y1 - self.y2, axis=1)

    def summary(self) -> str:
        """A few human-readable lines (for the CLI): both sides at T, the worst ratio, warnings."""
        k = int(np.argmax(self.ratio))
        stopped = [f"STOPPED EARLY: {self.stop_message}"] if self.stopped_early else []
        lines = [f"simulated t in [0, {self.t[-1]:.6g}] "
                 f"({'with' if self.use_driving else 'without'} the driving input), "
                 f"b = {self.b:.6g}", *stopped,
                 f"Definition 3 at T: lhs = {self.lhs[-1]:.6g}, rhs = {self.rhs[-1]:.6g}",
                 f"worst lhs/rhs = {self.max_ratio:.6g} at t = {self.t[k]:.6g}: the inequality "
                 + ("holds at every sample" if self.holds().all() else "FAILS at some samples")]
        others = [w for w in self.warnings if w != self.stop_message]
        return "\n".join(lines + [f"warning: {w}" for w in others])

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary and the sampled series (non-finite numbers become null)."""
        series = {k: np.asarray(getattr(self, k)).tolist()
                  for k in ("t", "x1", "x2", "y1", "y2", "ud", "u1", "u2", "d1", "d2")}
        series.update(lhs=_finite_or_none(self.lhs), rhs=_finite_or_none(self.rhs),
                      ratio=_finite_or_none(self.ratio), inside=self.inside.tolist())
        holds = self.holds()
        return {"b": self.b, "constants": dict(self.constants), "use_driving": self.use_driving,
                "holds_everywhere": bool(holds.all()),
                "max_ratio": self.max_ratio if math.isfinite(self.max_ratio) else None,
                "left_domain": bool(not self.inside.all()), "warnings": list(self.warnings),
                "names": dict(self.names), "solver": dict(self.solver),
                "diagnostics": dict(self.diagnostics), "t_final": self.t_final,
                "limits": {"blowup": _limit(self.blowup),
                           "max_seconds": _limit(self.max_seconds)},
                "stopped_early": self.stopped_early, "stop": self._stop_dict(),
                "series": series}

    def _stop_dict(self) -> dict[str, Any] | None:
        """The early stop for to_dict: which limit, the time the samples end, the message."""
        if not self.stopped_early:
            return None
        return {"reason": self.stop_reason, "t": float(self.t[-1]),
                "message": self.stop_message}
