"""How a program is solved: congruence conditioning and bisection over one constant.

    conditioning "auto"   direct solve; on a numerical failure (or first, for a large program:
                          Gram blocks >= PRELIMINARY_GRAM, or many LMI rows) an easier problem
                          (constants relaxed x10, then x100; a grid of <= 3 points per axis where
                          every variable is boxed) gives W₀, ρ₀, and the target is solved in
                          coordinates W = T W̃ Tᵀ, T = W₀^½, ud scaled by s = ρ₀^-½
                          (a congruence of M, so nothing changes mathematically)
    search "auto"         one direct program; for a large one (see _is_big) that ends neither
                          optimal nor infeasible, the bisection below
    search "bisection"    minimise one constant c (γ, δ, μ, or ρ = 1/η to maximise η) by
                          feasibility solves: M grows with c, so {c feasible} is an interval
                          [c*, ∞) and bisection on log c is exact up to its tolerance; each
                          solve starts in the coordinates of the last feasible one
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
import sympy as sp

from ..poly import PolynomialMatrix
from ..systems import Domain
from .build import Built
from .check import sample_domain, vectorise
from .lmi import Congruence
from .objective import ObjectiveSpec

RELAX_FACTORS = (10.0, 100.0)
PRELIMINARY_GRAM = 30
PRELIMINARY_ROWS = 600
SEARCH_FLOOR = 1e-9
_log = logging.getLogger(__name__)
SCS_BLOCK = 48  # solver="auto": constant LMIs larger than this go to SCS (BENCHMARKS.md)


def choose_solver(built: Built) -> tuple[str, str]:
    """(solver, reason) for solver="auto".

    Interior point (Clarabel) forms a dense matrix of side k(k+1)/2 per PSD block, so its cost
    grows like k⁶: the RC ladder's 61 x 61 vertex LMIs took 9.8 s with Clarabel and 0.27 s with
    SCS, its 111 x 111 ones did not finish with Clarabel.  SOS programs (Gram blocks) are the
    opposite: SCS needed 67 s for PVTOL against 4 s with Clarabel.  So: SCS for programs made
    only of constant LMIs with a block above SCS_BLOCK, Clarabel otherwise.
    """
    prog = built.program
    largest = max((b.k for b in prog.psd_blocks), default=0)
    if not prog.sos_constraints and largest > SCS_BLOCK:
        return "scs", (f"constant LMIs only, largest PSD block {largest} > {SCS_BLOCK}: SCS "
                       "(first order, sparse)")
    kind = "SOS (Gram) blocks" if prog.sos_constraints else f"largest PSD block {largest}"
    return "clarabel", f"{kind}: Clarabel (interior point)"


def polynomial_matrix(res, expr, names) -> PolynomialMatrix:
    """A solved expression as a PolynomialMatrix over ``names`` (its own variables only)."""
    P = res.polynomial(expr)
    idx = [P.variables.index(v) for v in names]
    rest = [j for j in range(len(P.variables)) if j not in idx]
    if rest and P.exponents[:, rest].any():
        raise RuntimeError("a solved W or Y depends on variables outside its chart")
    return PolynomialMatrix(tuple(names), P.exponents[:, idx], P.coefficients)


def coarse_grid(grid):
    """At most 3 points per axis (end points and middle) for the preliminary solve."""
    if isinstance(grid, dict):
        return {k: min(int(v), 3) for k, v in grid.items()} | {"__default__": 3}
    return min(int(grid), 3)


def _relaxed(spec: ObjectiveSpec, factor: float = RELAX_FACTORS[0]) -> ObjectiveSpec:
    """An easier problem of the same structure: fixed γ, δ, μ × factor, fixed η / factor."""
    fixed = {k: (v / factor if k == "eta" else v * factor) for k, v in spec.fixed.items()}
    return ObjectiveSpec(fixed, dict(spec.weights), spec.maximize_eta)


def _mean_metric(res, built: Built, domain: Domain, comp,
                 cong: Congruence | None = None) -> np.ndarray:
    """The solved W averaged over sampled domain points, in the original coordinates."""
    W = polynomial_matrix(res, built.W, built.W_names)
    if cong is not None:
        W = cong.recover_W(W)
    if not W.variables:
        return W.coefficients.sum(axis=0)
    points, _ = sample_domain(set(comp.x), domain, 200)
    values = {z: vectorise(sp.Matrix([[built.meaning.get(z, sp.Symbol(z, real=True))]]),
                           points, 200)[:, 0, 0] for z in W.variables}
    return W.evaluate(values).mean(axis=0)


def _is_big(built: Built) -> bool:
    """Large Gram blocks, or many LMIs (a fine grid): try the preliminary solve first."""
    d = built.details
    return (max(d.get("gram_sizes") or [0]) >= PRELIMINARY_GRAM
            or d.get("n_lmis", 1) * d.get("lmi_size", 0) >= PRELIMINARY_ROWS)


def _solve(make, spec: ObjectiveSpec, conditioning, solver: str, opts: dict, comp, domain,
           target: Built | None = None, last_resort: bool = True):
    """Solve one program with the congruence strategy ``conditioning`` ("auto", "none" or a
    :class:`Congruence`); see the module docstring.  ``last_resort`` allows the engine's
    fallback chain (SCS, possibly slow) when everything else failed."""
    log: dict = {"mode": conditioning if isinstance(conditioning, str) else "given",
                 "attempts": [], "build": 0.0, "solve": 0.0}

    def run(sp_, cong, fallback, label, coarse=False, built=None):
        t = time.perf_counter()
        built = built if built is not None else make(sp_, cong, coarse)
        log["build"] += time.perf_counter() - t
        _log.info("attempt: %s", label)
        res = built.program.solve(solver, fallback=fallback, **opts)
        log["solve"] += sum(res.timings.values())
        log["attempts"].append(f"{label}: {res.status} ({res.solver}: {res.solver_status}, "
                               f"{sum(res.timings.values()):.2f}s)")
        return built, res

    if isinstance(conditioning, Congruence):
        built, res = run(spec, conditioning, last_resort, "given congruence")
        return built, res, conditioning, log
    if conditioning == "none":
        built, res = run(spec, None, last_resort, "direct", built=target)
        return built, res, None, log
    if target is None:
        t = time.perf_counter()
        target = make(spec, None)
        log["build"] += time.perf_counter() - t
    big = _is_big(target)
    direct = None
    if big:
        log["attempts"].append(f"large program (Gram blocks >= {PRELIMINARY_GRAM} or LMI rows "
                               f">= {PRELIMINARY_ROWS}): an easier preliminary solve first")
    else:
        direct = run(spec, None, False, "direct", built=target)
        if direct[1].solved or direct[1].status == "infeasible":
            return direct[0], direct[1], None, log
    for factor in RELAX_FACTORS:
        rb, rr = run(_relaxed(spec, factor), None, False,
                     f"relaxed constants (x{factor:g}, coarse grid where possible)", coarse=True)
        if rr.z is not None:
            break
    if rr.z is not None:  # even an inaccurate point is a good change of coordinates
        W0 = _mean_metric(rr, rb, domain, comp)
        rho0 = float(rr.value(rb.scalars["rho"])) if "rho" in rb.scalars else \
            1.0 / spec.fixed["eta"]
        cong = Congruence.from_solution(W0, rho0)
        tb, tr = run(spec, cong, last_resort and not big,
                     "target in coordinates T = W0^(1/2), s = rho0^(-1/2)")
        if tr.solved or tr.status == "infeasible" or not (big and last_resort):
            return tb, tr, cong, log
    if not last_resort:
        built, res = direct if direct is not None else run(spec, None, False, "direct",
                                                            built=target)
        return built, res, None, log
    built, res = run(spec, None, True, "direct with the engine's fallback chain", built=target)
    return built, res, None, log


def _single_constant(spec: ObjectiveSpec) -> str | None:
    """The one constant optimised ("eta" for maximize='eta'), or None."""
    if spec.maximize_eta:
        return "eta"
    return next(iter(spec.weights)) if len(spec.weights) == 1 else None


def _at(spec: ObjectiveSpec, name: str, c: float) -> ObjectiveSpec:
    """Feasibility at the constant ``name`` = c (for eta, c is ρ = 1/η)."""
    fixed = dict(spec.fixed)
    fixed[name] = 1.0 / c if name == "eta" else c
    return ObjectiveSpec(fixed, {}, False)


def bisect(make, spec: ObjectiveSpec, conditioning, solver: str, opts: dict, comp, domain,
           rtol: float = 0.05, max_solves: int = 24):
    """Minimise c (γ, δ or μ; ρ = 1/η when η is maximised) by feasibility solves.

    Returns (built, res, cong, spec_used, log); a solve that ends neither optimal nor infeasible
    counts as infeasible, so the value returned is always one that was certified feasible.
    """
    name = _single_constant(spec)
    steps: list[dict] = []
    log = {"mode": "bisection", "parameter": "rho = 1/eta" if name == "eta" else name,
           "rtol": rtol, "steps": steps, "build": 0.0, "solve": 0.0}
    best = None
    last = None
    warm = conditioning if isinstance(conditioning, Congruence) else None

    def feasible(c: float) -> bool:
        nonlocal best, last, warm
        sp_ = _at(spec, name, c)
        mode = warm if warm is not None else conditioning
        out = _solve(make, sp_, mode, solver, opts, comp, domain, last_resort=False)
        if warm is not None and not (out[1].solved or out[1].status == "infeasible"):
            out = _solve(make, sp_, conditioning if isinstance(conditioning, str) else "auto",
                         solver, opts, comp, domain, last_resort=False)
        built, res, cong, sub = out
        log["build"] += sub["build"]
        log["solve"] += sub["solve"]
        steps.append({"value": c, "status": res.status, "attempts": sub["attempts"]})
        _log.info("bisection on %s: %g -> %s", log["parameter"], c, res.status)
        last = (built, res, cong, sp_)
        if res.solved:
            best = last
            W0 = _mean_metric(res, built, domain, comp, cong)
            warm = Congruence.from_solution(W0, 1.0 / sp_.fixed["eta"])
        return res.solved

    lo, hi = None, None
    c = 1.0
    for _ in range(8):
        if len(steps) >= max_solves:
            break
        if feasible(c):
            hi = c
            break
        lo, c = c, c * 10.0
    if hi is None:
        built, res, cong, sp_ = last
        return built, res, cong, sp_, log
    if lo is None:
        c = hi * SEARCH_FLOOR
        if feasible(c):
            hi, lo = c, 0.0
            log["note"] = (f"feasible down to the search floor {c:g}: the optimum is at most "
                           "that (M grows with the constant, so the floor value is certified)")
        else:
            lo = c
    while lo > 0 and hi / lo > 1 + rtol and len(steps) < max_solves:
        mid = math.sqrt(lo * hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    log["bracket"] = [lo, hi]
    built, res, cong, sp_ = best
    return built, res, cong, sp_, log


def solve_with_strategy(make, spec: ObjectiveSpec, conditioning, search: str, solver: str,
                        opts: dict, comp, domain):
    """(built, res, cong, spec_used, log): the direct program or a bisection (``search``)."""
    target, built_seconds = None, 0.0
    if search == "auto":
        search = "direct"
        if _single_constant(spec) is not None and not isinstance(conditioning, Congruence) \
                and conditioning != "none":
            t = time.perf_counter()
            target = make(spec, None)
            built_seconds = time.perf_counter() - t
            if _is_big(target):
                search = "direct, then bisection"
    chosen = None
    if solver == "auto":
        if target is None:
            t = time.perf_counter()
            target = make(spec, conditioning if isinstance(conditioning, Congruence) else None)
            built_seconds += time.perf_counter() - t
        solver, why = choose_solver(target)
        _log.info("solver 'auto': %s", why)
        chosen = {"solver": solver, "reason": why}
    if search == "direct, then bisection":
        built, res, cong, log = _solve(make, spec, conditioning, solver, opts, comp, domain,
                                       target=target, last_resort=False)
        if res.solved or res.status == "infeasible":
            log["build"] += built_seconds
            if chosen:
                log["solver_choice"] = chosen
            return built, res, cong, spec, log
        _log.info("direct solve ended %s: bisection on the constant", res.status)
        first_attempts = log["attempts"]
        out = bisect(make, spec, conditioning, solver, opts, comp, domain)
        out[4]["direct_first"] = first_attempts
        out[4]["build"] += log["build"] + built_seconds
        out[4]["solve"] += log["solve"]
        if chosen:
            out[4]["solver_choice"] = chosen
        return out
    if search == "bisection":
        if _single_constant(spec) is None:
            raise ValueError("search='bisection' needs one optimised constant (minimize='gamma', "
                             "'delta' or 'mu', or maximize='eta')")
        out = bisect(make, spec, conditioning, solver, opts, comp, domain)
        if chosen:
            out[4]["solver_choice"] = chosen
        return out
    if search != "direct":
        raise ValueError(f"search must be 'auto', 'direct' or 'bisection', got {search!r}")
    built, res, cong, log = _solve(make, spec, conditioning, solver, opts, comp, domain,
                                   target=target)
    log["build"] += built_seconds
    if chosen:
        log["solver_choice"] = chosen
    return built, res, cong, spec, log
