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
    return ObjectiveSpec(fixed, dict(spec.weights), spec.maximize_eta,
                         rho_weight=spec.rho_weight)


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
    if spec.rho_weight > 0:
        return None
    return next(iter(spec.weights)) if len(spec.weights) == 1 else None


def _at(spec: ObjectiveSpec, name: str, c: float) -> ObjectiveSpec:
    """Feasibility at the constant ``name`` = c (for eta, c is ρ = 1/η)."""
    fixed = dict(spec.fixed)
    fixed[name] = 1.0 / c if name == "eta" else c
    return ObjectiveSpec(fixed, {}, False)


def _narrow(feasible, lo: float, hi: float, rtol: float, more=lambda: True):
    """Bisect [lo, hi] on log c (lo not feasible, hi feasible) until hi / lo <= 1 + rtol."""
    while hi / lo > 1 + rtol and more():
        mid = math.sqrt(lo * hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return lo, hi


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
    if lo > 0:
        lo, hi = _narrow(feasible, lo, hi, rtol, lambda: len(steps) < max_solves)
    log["bracket"] = [lo, hi]
    built, res, cong, sp_ = best
    return built, res, cong, sp_, log


CONFIRM = 0.025


def _constant_value(res, built: Built, key: str, cong: Congruence | None) -> float:
    """A solved free constant in the original coordinates (the program's ρ̃ is ρ s²)."""
    value = float(res.value(built.scalars[key]))
    return value / cong.s ** 2 if key == "rho" and cong is not None else value
SEED_STEPS = (0.05, 0.1, 0.2, 0.4, 0.8, 1.6, 3.2)


def grid_seeded(make, spec: ObjectiveSpec, solver: str, opts: dict, comp, domain,
                rtol: float = 0.05):
    """Optimise one constant c of a large program from a lower bound instead of a bisection.

    The same objective on the coarse grid (at most 3 points per axis, the real constants) is
    nearly a relaxation of the program, so its optimum c_g estimates c* from below (only
    approximately: the solve may be inaccurate and is done in rescaled coordinates); its W
    gives the congruence for the target.  Feasibility solves from c_g (1 + 5%) step outwards
    (growing steps) until one value is feasible and its neighbour is not, and bisection
    narrows that bracket to ``rtol``.  For PVTOL this costs two to four feasibility solves,
    where the direct optimisation ended inaccurate and a blind bisection from 1 took twelve.
    None when no coarse grid can stand in for the program or no bracket is found.
    """
    name = _single_constant(spec)
    key = "rho" if name == "eta" else name
    log: dict = {"mode": "grid-seeded", "parameter": "rho = 1/eta" if name == "eta" else name,
                 "rtol": rtol, "steps": [], "build": 0.0, "solve": 0.0, "attempts": []}
    def coarse_solve(sp_, cong, label):
        t = time.perf_counter()
        built = make(sp_, cong, True)
        log["build"] += time.perf_counter() - t
        if "grid_points" not in built.details or key not in built.scalars:
            return built, None
        _log.info("attempt: %s", label)
        r = built.program.solve(solver, fallback=False, **opts)
        log["solve"] += sum(r.timings.values())
        log["attempts"].append(f"{label}: {r.status} ({r.solver}: {r.solver_status}, "
                               f"{sum(r.timings.values()):.2f}s)")
        return built, (r if r.status in ("optimal", "optimal_inaccurate") and r.z is not None
                       else None)

    coarse, res = coarse_solve(spec, None, "coarse grid lower bound")
    used = None
    if res is None and "grid_points" in coarse.details and key in coarse.scalars:
        # badly scaled (PVTOL: rho ~ 4e4): a relaxed solve gives coordinates for the bound
        rb, rr = coarse_solve(_relaxed(spec), None, "relaxed constants (x10), coarse grid")
        if rr is not None:
            rho0 = float(rr.value(rb.scalars["rho"])) if "rho" in rb.scalars else \
                1.0 / spec.fixed["eta"]
            used = Congruence.from_solution(_mean_metric(rr, rb, domain, comp), rho0)
            coarse, res = coarse_solve(spec, used, "coarse grid lower bound in its coordinates")
    bound = _constant_value(res, coarse, key, used) if res is not None else math.nan
    if not (math.isfinite(bound) and bound > 0):
        return None
    log["lower_bound"] = bound
    cong = Congruence.from_solution(_mean_metric(res, coarse, domain, comp, used),
                                    bound if key == "rho" else 1.0 / spec.fixed["eta"])
    best = None

    def feasible(c: float) -> bool:
        nonlocal best, cong
        sp_ = _at(spec, name, c)
        built, r, used_cong, sub = _solve(make, sp_, cong, solver, opts, comp, domain,
                                          last_resort=False)
        log["build"] += sub["build"]
        log["solve"] += sub["solve"]
        log["steps"].append({"value": c, "status": r.status})
        _log.info("grid-seeded search on %s: %.6g -> %s", log["parameter"], c, r.status)
        if r.solved:
            best = (built, r, used_cong, sp_)
            W0 = _mean_metric(r, built, domain, comp, used_cong)
            cong = Congruence.from_solution(W0, 1.0 / sp_.fixed["eta"])
        return r.solved

    seed = bound * (1 + SEED_STEPS[0])
    lo, hi = None, None
    if feasible(seed):
        hi = seed
        for step in SEED_STEPS:  # the bound is only approximate: find an infeasible value below
            c = seed / (1 + step)
            if not feasible(c):
                lo = c
                break
            hi = c
    else:
        lo = seed
        for step in SEED_STEPS[1:]:
            c = seed * (1 + step)
            if feasible(c):
                hi = c
                break
            lo = c
    if hi is None or lo is None:
        return None
    lo, hi = _narrow(feasible, lo, hi, rtol)
    log["bracket"] = [lo, hi]
    log["note"] = (f"{log['parameter']} optimised by feasibility solves seeded from the coarse "
                   f"grid's estimate {bound:.6g}: certified at {hi:.6g}, not solved feasible at "
                   f"{lo:.6g} (within {rtol:g} of the optimum)")
    built, r, used_cong, sp_ = best
    return built, r, used_cong, sp_, log


def _confirm_inaccurate(make, spec: ObjectiveSpec, built: Built, res, cong, conditioning,
                        solver: str, opts: dict, comp, domain, log: dict):
    """One feasibility solve at the direct solve's inaccurate optimum c_d, eased by CONFIRM.

    An "almost solved" direct optimisation is usually close: M grows with the constant, so if
    c_d (1 + CONFIRM) is feasible the answer is certified within CONFIRM of the solver's own
    (inaccurate) optimum, at the price of one solve instead of a bisection.  None when the
    direct solve left no point or the eased value is not feasible (then bisect)."""
    name = _single_constant(spec)
    key = "rho" if name == "eta" else name
    if res.status != "optimal_inaccurate" or res.z is None or key not in built.scalars:
        return None
    value = _constant_value(res, built, key, cong)
    if not (math.isfinite(value) and value > 0):
        return None
    c = value * (1 + CONFIRM)
    sp_ = _at(spec, name, c)
    _log.info("direct solve ended %s at %s = %.6g: confirming %.6g", res.status,
              "rho = 1/eta" if name == "eta" else name, value, c)
    b2, r2, c2, sub = _solve(make, sp_, cong if cong is not None else conditioning, solver,
                             opts, comp, domain, last_resort=False)
    log["build"] += sub["build"]
    log["solve"] += sub["solve"]
    log["attempts"] += sub["attempts"]
    if not r2.solved:
        return None
    log["note"] = (f"the direct optimisation ended {res.status} at {key} = {value:.6g}; "
                   f"{key} = {c:.6g} ({CONFIRM:g} above it) was then certified by a "
                   "feasibility solve (no bisection: the value is within that margin of the "
                   "solver's own optimum, not a proven bracket)")
    return b2, r2, c2, sp_, log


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
    if search == "direct, then bisection" and conditioning == "auto" and spec.maximize_eta:
        # ρ = 1/η spans decades and its direct optimisation is badly scaled (PVTOL: "almost
        # solved" after 18 s): search fixed values of ρ from the coarse grid's estimate instead
        seeded = grid_seeded(make, spec, solver, opts, comp, domain)
        if seeded is not None:
            seeded[4]["build"] += built_seconds
            if chosen:
                seeded[4]["solver_choice"] = chosen
            return seeded
    if search == "direct, then bisection":
        built, res, cong, log = _solve(make, spec, conditioning, solver, opts, comp, domain,
                                       target=target, last_resort=False)
        if res.solved or res.status == "infeasible":
            log["build"] += built_seconds
            if chosen:
                log["solver_choice"] = chosen
            return built, res, cong, spec, log
        confirmed = _confirm_inaccurate(make, spec, built, res, cong, conditioning, solver, opts,
                                        comp, domain, log)
        if confirmed is not None:
            if chosen:
                confirmed[4]["solver_choice"] = chosen
            confirmed[4]["build"] += built_seconds
            return confirmed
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
