"""Theorem 3's route: a contraction metric of the composite first, then the constants.

Theorem 3 (theory.md): if X := Ẇ − W Aᵀ − A W − E Y − Yᵀ Eᵀ ≻ 2λ W with W ≻ 0 on a compact
domain (a control contraction metric of the composite, rate λ > 0), then γ, δ, μ and η exist
that make M of Theorem 1 positive semidefinite there.  ``certify(..., route="theorem3")``:

    stage 1   W ⪰ I and X − 2λW ⪰ margin·I on the domain, minimising κ with W ⪯ κ I.
              The condition is homogeneous in (W, Y): W ⪰ I only fixes the scale, and the
              smallest κ keeps W well conditioned.  Built by the same machinery as the Theorem 1
              program (lifting, interval abstractions, vertices, grid, Killing equalities for
              the columns of Ed, congruence conditioning): only the matrix differs.
    stage 2   W = t·W₁, Y = t·Y₁ with W₁, Y₁ of stage 1 fixed and the scale t free: the
              Theorem 1 program in (t, γ, δ, μ, ρ = 1/η), affine, with the caller's objective
              (η is never free under a minimisation, as on route "theorem1").

Why t: M is not homogeneous in (W, Y) (R⁻¹, Q and B do not scale with them); a large t lets
(C W)ᵀ(C W) outgrow X, a small one lets B Q⁻¹ Bᵀ do so, and Theorem 3's existence argument
chooses the scale.  M is affine in (W, Y), hence in t.

What comes out is a normal Theorem 1 certificate.  Stage 2 searches a subset of what route
"theorem1" searches (same margin, vertices and Gram bases; same coordinates when no congruence
is used), so its optimal constants are never smaller up to solver accuracy.  What the route
buys: stage 2 has no W, Y coefficients among its unknowns, and the metric is a contraction
metric with a known rate.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from numbers import Real

import numpy as np

from ..poly import PolynomialMatrix
from ..sos import AffineExpr
from .build import Built, Form
from .errors import SimilarityError
from .lmi import Constants, LMIInfo, theorem1_matrix
from .necessary import check_necessary
from .objective import ObjectiveSpec
from .result import SimilarityResult
from .strategy import polynomial_matrix, solve_with_strategy

ROUTES = ("theorem1", "theorem3")
DEFAULT_RATE = 0.1
# stage 1 has no constants: a fixed placeholder lets the strategy run unchanged
STAGE1_SPEC = ObjectiveSpec({"gamma": 1.0, "delta": 1.0, "mu": 1.0, "eta": 1.0}, {}, False)
_UNIT = Constants(1.0, 1.0, 1.0, 1.0)

_log = logging.getLogger(__name__)


def route_rate(route: str, rate) -> tuple[float | None, str | None]:
    """Validate ``route`` and ``rate``: (λ or None, a note when the default λ was used)."""
    if route not in ROUTES:
        raise SimilarityError(f"route must be one of {ROUTES}, got {route!r}")
    if route == "theorem1":
        if rate is not None:
            raise SimilarityError(f"rate = {rate!r} is the contraction rate of "
                                  "route='theorem3'; route='theorem1' does not use it: drop rate "
                                  "or set route='theorem3'")
        return None, None
    if rate is None:
        return DEFAULT_RATE, (f"rate was not given; route 'theorem3' used λ = {DEFAULT_RATE:g} "
                              "(in 1/time units of the model)")
    if isinstance(rate, bool) or not isinstance(rate, Real) or not math.isfinite(rate) \
            or rate <= 0:
        raise SimilarityError(f"rate must be a finite number > 0 (the contraction rate λ of "
                              f"route='theorem3'), got {rate!r}")
    return float(rate), None


class ContractionForm(Form):
    """Stage 1: W ⪰ I, W ⪯ κ I (κ minimised) and X − 2λW ⪰ margin·I."""

    label = "Theorem 3 stage 1"

    def __init__(self, rate: float):
        self.rate = float(rate)

    def metric_bounds(self, prog, W, margin, cong, extras):
        one = cong.W_floor(1.0) if cong else np.eye(W.shape[0])  # I in the original coordinates
        kappa = prog.new_scalar("kappa")
        prog.minimize(kappa)
        extras["kappa"] = kappa
        return [("W >= I (the scale of W)", W - one), ("W <= kappa I", kappa * one - W)]

    def matrix(self, A, B, C, D, E, W, Wdot, Y, constants, q_basis, symbols, schur):
        n = W.shape[0]
        M, _ = theorem1_matrix(A, None, C, D, E, W, Wdot, Y, _UNIT, q_basis, symbols,
                               schur=False)
        return M[:n, :n] - 2.0 * self.rate * W, LMIInfo(n, n, "")


class FixedMetricForm(Form):
    """Stage 2: W = t·W₁, Y = t·Y₁ (stage 1's, original coordinates) with the scale t free."""

    label = "Theorem 3 stage 2"
    killing = False  # stage 1 imposed L_e W₁ = 0; t·W₁ inherits it

    def __init__(self, W1: PolynomialMatrix, Y1: PolynomialMatrix | None):
        self.W1, self.Y1 = W1, Y1

    def unknowns(self, prog, comp, charts, W_states, W_degree, Y_states, Y_degree, cong, extras):
        W1, Y1 = self.W1, self.Y1
        if cong is not None:  # W = T W̃ Tᵀ, Y = Ŷ Tᵀ / s
            W1 = PolynomialMatrix(W1.variables, W1.exponents,
                                  np.einsum("ij,tjk,lk->til", cong.Ti, W1.coefficients, cong.Ti))
            if Y1 is not None:
                Y1 = PolynomialMatrix(Y1.variables, Y1.exponents,
                                      cong.s * np.einsum("tij,kj->tik", Y1.coefficients,
                                                         cong.Ti))
        t = prog.new_scalar("scale")
        extras["scale"] = t
        return t * W1, (None if Y1 is None else t * Y1)


@dataclass(eq=False)
class TwoStage:
    """What :func:`two_stage` did: the stage-1 record and, when stage 1 was solved, the stage-2
    outcome ``(built, res, cong, spec_used, log)`` as :func:`.strategy.solve_with_strategy`
    returns it."""

    rate: float
    stage1: dict
    built1: Built
    res1: object
    stage2: tuple | None = None
    notes: list[str] = field(default_factory=list)
    make2: object = None  # the stage-2 builder make(spec, cong, coarse) (W = t·W1, Y = t·Y1)

    @property
    def failed(self) -> bool:
        return self.stage2 is None


def _solved_matrix(res, expr: AffineExpr, names, recover) -> PolynomialMatrix:
    """A solved W or Y in the original coordinates (``recover`` undoes a congruence)."""
    P = polynomial_matrix(res, expr, names)
    return recover(P) if recover is not None else P


def two_stage(make, spec: ObjectiveSpec, rate: float, conditioning, search: str, solver: str,
              opts: dict, comp, domain, notes: list[str], timings: dict) -> TwoStage:
    """Run both stages with ``make(spec, cong, coarse, form)`` (certify's builder).

    Stage 1 is one direct search (no constant to bisect on); stage 2 uses ``search`` and
    ``conditioning`` as route "theorem1" does.  Appends to ``notes`` and ``timings``.
    """
    t0 = time.perf_counter()
    form1 = ContractionForm(rate)
    _log.info("Theorem 3 route, stage 1: a contraction metric with rate %g (W >= I, "
              "X - 2*rate*W >= margin*I, minimise kappa with W <= kappa*I)", rate)
    built1, res1, cong1, _, log1 = solve_with_strategy(
        lambda sp_, cong, coarse=False: make(sp_, cong, coarse, form1), STAGE1_SPEC,
        conditioning, "direct", solver, opts, comp, domain)
    timings["stage1"] = time.perf_counter() - t0
    d1 = built1.details
    stage1 = {"rate": rate, "status": res1.status, "solver": res1.solver,
              "solver_status": res1.solver_status, "lmi_size": d1.get("lmi_size"),
              "n_lmis": d1.get("n_lmis"), "attempts": log1.get("attempts", []),
              "build_seconds": log1["build"], "solve_seconds": log1["solve"],
              "seconds": timings["stage1"]}
    if "solver_choice" in log1:
        stage1["solver_choice"] = log1["solver_choice"]
    out = TwoStage(rate, stage1, built1, res1)
    if not res1.solved:
        _log.info("stage 1 ended %s (%s: %s) in %.2f s", res1.status, res1.solver,
                  res1.solver_status, timings["stage1"])
        return out
    W1 = _solved_matrix(res1, built1.W, built1.W_names, cong1.recover_W if cong1 else None)
    W1 = PolynomialMatrix(W1.variables, W1.exponents,
                          0.5 * (W1.coefficients + np.swapaxes(W1.coefficients, 1, 2)))
    Y1 = None
    if built1.Y is not None:
        Y1 = _solved_matrix(res1, built1.Y, built1.Y_names, cong1.recover_Y if cong1 else None)
    kappa = float(res1.value(built1.extras["kappa"]))
    stage1["kappa"] = kappa
    if not W1.variables:
        eig = np.linalg.eigvalsh(W1.coefficients.sum(axis=0))
        stage1["W_eigenvalues"] = [float(eig[0]), float(eig[-1])]
    _log.info("stage 1: %s, kappa = %.4g, in %.2f s; stage 2: the constants for W = t*W1, "
              "Y = t*Y1 (%s)", res1.status, kappa, timings["stage1"], spec.describe())
    t1 = time.perf_counter()
    form2 = FixedMetricForm(W1, Y1)
    out.make2 = lambda sp_, c, coarse=False: make(sp_, c, coarse, form2)
    built, res, cong, used, log = solve_with_strategy(out.make2, spec, conditioning, search,
                                                      solver, opts, comp, domain)
    timings["stage2"] = time.perf_counter() - t1
    log["build"] += log1["build"]
    log["solve"] += log1["solve"]
    record = {"rate": rate, "stage1": stage1, "stage2_seconds": timings["stage2"]}
    if res.solved:
        record["scale"] = float(res.value(built.extras["scale"]))
        notes.append(f"route 'theorem3': stage 1 found a contraction metric of the composite "
                     f"with rate {rate:g} (W >= I, condition number <= {kappa:.4g}); stage 2 "
                     f"scaled it by t = {record['scale']:.4g} and computed the constants")
    built.details["route"] = "theorem3"
    built.details["theorem3"] = record
    out.stage2 = (built, res, cong, used, log)
    return out


def _linear_rate_hint(comp, rate: float) -> str:
    """For a constant Jacobian A1 of Σ1: the fastest contraction rate it allows, −α(A1)."""
    n1 = comp.sigma1.n
    A1 = comp.A[:n1, :n1]
    if A1.free_symbols:
        return ""
    alpha = float(np.max(np.linalg.eigvals(np.array(A1.tolist(), dtype=float)).real))
    if rate < -alpha:
        return ""
    return (f"Σ1's Jacobian A1 is constant with spectral abscissa α = {alpha:.4g}: Σ1 alone "
            f"contracts at rate at most −α = {-alpha:.4g} in any bounded metric, so the rate "
            f"{rate:g} asked is out of reach. ")


def stage1_failure(out: TwoStage, sigma1, domain, method: str, W_degree: int, base: dict,
                   t0: float) -> SimilarityResult:
    """The result when stage 1 found no contraction metric: a diagnosis naming stage 1, with
    Theorem 2 (SOS search) and what to try."""
    res, timings = out.res1, base["timings"]
    status = "infeasible" if res.status in ("infeasible", "infeasible_inaccurate") \
        else "solver_failed"
    _log.info("stage 1 failed: Theorem 2 by an SOS search, for the diagnosis")
    t = time.perf_counter()
    nec = check_necessary(sigma1, domain, W_degree=W_degree, solver=res.solver or "clarabel")
    timings["necessary"] = time.perf_counter() - t
    timings["build"] = out.stage1["build_seconds"]
    timings["solve"] = out.stage1["solve_seconds"]
    timings["total"] = time.perf_counter() - t0
    s1 = out.stage1
    tips = []
    if nec.fails:
        tips.append("give Σ1 a stabilising feedback so that it contracts")
    tips += [f"a smaller rate (now {out.rate:g})", "raise Y_degree or W_degree",
             "route='theorem1' (it needs no contraction rate)", "shrink the domain"]
    text = (f"Stage 1 of the Theorem 3 route ended {res.status} ({res.solver}: "
            f"{res.solver_status}): no contraction metric of the composite with rate "
            f"{out.rate:g} was found (W >= I, X - 2*rate*W >= margin*I; {method}, "
            f"{s1['n_lmis']} LMI(s) of size {s1['lmi_size']}). "
            + _linear_rate_hint(base["composite"], out.rate)
            + f"Theorem 2 (necessary condition): {nec.verdict}: {nec.diagnosis} "
            + "What to try: " + "; ".join(tips) + ".")
    details = {"route": "theorem3", "theorem3": {"rate": out.rate, "stage1": s1},
               "solver_status": res.solver_status,
               "attempts": [f"{a.solver}/{a.scaling}: {a.status} ({a.solver_status})"
                            for a in res.attempts]}
    return SimilarityResult(status, method, {}, None, None, {}, diagnosis=text, necessary=nec,
                            sos=res, details=details, **base)
