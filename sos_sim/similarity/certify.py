"""certify(): search W, Y and constants proving that Σ2 is (Te, γ, δ)-similar to Σ1.

    composite  ->  Theorem 2 pre-check (exact tests only)  ->  polynomial data (lift, abstract)
               ->  program (sos | vertex | grid)  ->  solve  ->  W, Y, constants
               ->  sampled re-check with the original functions  ->  SimilarityResult

A result is "certified" only when the solver reports optimal, the program was a proof on the
whole domain (sos or vertex), and the sampled re-check passes.  On failure the necessary
condition of Theorem 2 is tested (with an SOS search) and the diagnosis says what to try.

``route="theorem3"`` replaces the one program by the two stages of :mod:`.theorem3` (a
contraction metric with rate λ, then the constants); the certificate is the same kind.
Each stage is logged at INFO level on the "sos_sim" logger (the CLI shows these lines).
"""

from __future__ import annotations

import functools
import logging
import time

import numpy as np
import sympy as sp

from ..poly import PolynomialMatrix
from ..systems import Domain, System, composite, jacobian
from .advice import retry_hint, suggestions, without_noise
from .build import Built, build_grid, build_symbolic, vertex_modes
from .check import sampled_check
from .errors import KILLING_MOVED, NOT_A_STATE, KillingError, MethodError, SimilarityError
from .identity import IdentityTooLarge, identity_record
from .necessary import NecessaryResult, check_necessary
from .objective import FLOOR, ObjectiveSpec, objective_spec, readable_eta
from .problem import polynomial_data
from .lmi import Congruence
from .result import NOT_A_PROOF, SimilarityResult
from .strategy import coarse_grid, polynomial_matrix, solve_with_strategy
from .theorem3 import route_rate, stage1_failure, two_stage

METHODS = ("sos", "vertex", "grid", "auto")

_log = logging.getLogger(__name__)


def _states(names, comp, role: str) -> list[sp.Symbol]:
    by_name = {s.name: s for s in comp.x}
    out = []
    for v in names:
        name = v.name if isinstance(v, sp.Symbol) else str(v)
        if name not in by_name:
            raise SimilarityError(NOT_A_STATE.format(role=role, name=name,
                                                     states=list(by_name)))
        if by_name[name] not in out:
            out.append(by_name[name])
    return out


def _killing_states(comp, W_degree, W_variables, notes) -> list[sp.Symbol]:
    """States W may depend on: none moved by a constant column of E (Killing condition)."""
    E = comp.E
    moved = {}
    for i in range(comp.qd):
        col = E[:, i]
        if col.free_symbols:
            continue
        for k, x in enumerate(comp.x):
            if col[k] != 0:
                moved.setdefault(x, (k, i, col[k]))
    allowed = [x for x in comp.x if x not in moved]
    if not W_degree:
        if W_variables:
            notes.append("W_variables ignored: W_degree = 0 (W constant)")
        return []
    if W_variables is None:
        notes.append(f"W may depend on {[x.name for x in allowed]} (every state that no constant "
                     "column of Ed moves)")
        return allowed
    chosen = _states(W_variables, comp, "W_variables")
    for x in chosen:
        if x in moved:
            k, i, value = moved[x]
            raise KillingError(KILLING_MOVED.format(state=x.name, column=i, row=k - comp.sigma1.n,
                                                    value=value,
                                                    allowed=[a.name for a in allowed]))
    return chosen


def _y_states(comp, Y_degree, Y_variables, notes) -> list[sp.Symbol]:
    if not Y_degree or not comp.qd:
        if Y_variables:
            notes.append("Y_variables ignored: " + ("Y_degree = 0 (Y constant)" if comp.qd
                                                   else "Σ2 has no driving input"))
        return []
    if Y_variables is None:
        notes.append("Y may depend on every state (give Y_variables to restrict it)")
        return list(comp.x)
    return _states(Y_variables, comp, "Y_variables")


def _logs_outcome(func):
    """Log the status and the wall time of every return of ``func`` (one line per certify)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        result = func(*args, **kwargs)
        _log.info("done: %s (%s) in %.2f s", result.status,
                  ", ".join(f"{k} = {v:.4g}" for k, v in result.constants.items()) or
                  "no constants", time.perf_counter() - t)
        return result

    return wrapper


@_logs_outcome
def certify(sigma1: System, sigma2: System, domain: Domain | None = None,
            W_degree: int | None = None, Y_degree: int | None = None, Y_variables=None,
            method: str = "sos", minimize=None,
            fixed=None, embedding=None, margin: float = 1e-6, solver: str = "auto", *,
            W_variables=None, maximize=None, grid=7, vertices: bool = True,
            schur: bool = True, precheck: bool = True, check_points: int = 2000,
            seed: int = 0, user_bounds=None, max_vertices: int = 64,
            conditioning="auto", search: str = "auto",
            solve_options: dict | None = None, route: str = "theorem1",
            rate: float | None = None, store_identity: bool = True,
            interior: float = 1e-3, verify: bool = True,
            time_limit: float | None = None, budget: float | None = None) -> SimilarityResult:
    """Search a certificate of Theorem 1 that Σ2 is (Te, γ, δ)-similar to Σ1 on ``domain``.

    Parameters
    ----------
    W_degree, W_variables : the metric W(x): constant by default (None: 0, or chosen by the
        escalation of method "auto"); otherwise a polynomial of that degree in the charts of
        ``W_variables`` (states that no constant column of Ed moves).
    Y_degree, Y_variables : the multiplier Y(x) (qd × n), likewise; a state used through sin/cos
        is represented by (sin, cos) with c² eliminated.
    method : "sos" (proof on the whole domain, exact vertices used where M is multi-affine),
        "vertex" (only vertices: exact when nothing else remains), "grid" (the paper's method:
        one LMI per grid point, NOT a proof; ``grid`` = points per axis or a dict), "auto"
        (vertex when it suffices, else sos; with neither degree given, the classes of
        :data:`LADDER` are tried cheapest first, W and Y constant, then Y of degree 2, then W
        of degree 2 too, until one is certified or ``budget`` seconds (default
        :data:`DEFAULT_BUDGET`) are spent; each rung is in ``details["escalation"]``).
    minimize, maximize, fixed : see :mod:`sos_sim.similarity.objective`; η is never left free.
    margin : M − margin·I and W − margin·I are required to be PSD (recorded).
    schur : eliminate the constant Q block by a Schur complement when γ, δ, μ are fixed.
    precheck : run Theorem 2's exact tests first and refuse when they fail.
    check_points : random domain points for the sampled re-check (0 skips it).
    conditioning : "auto" (on a numerical failure, re-solve in coordinates from an easier
        problem), "none", or a :class:`~sos_sim.similarity.lmi.Congruence`.
    solver : "auto" (Clarabel, or SCS for programs made only of large constant LMIs: see
        :func:`.strategy.choose_solver`), or any solver name the SOS engine accepts.
    search : how one optimised constant is found: "direct" (one program with it free),
        "bisection" (feasibility solves; M grows with the constant, so this is exact up to 5%),
        "auto" (direct; for programs with large Gram blocks, bisection when the direct solve
        ends neither optimal nor infeasible).  See :mod:`.strategy`.
    route, rate : "theorem1" (default: one program for W, Y and the constants) or "theorem3"
        (Theorem 3's two stages: a contraction metric W ⪰ I, Y with X ⪰ 2·rate·W on the domain,
        then the constants for that W, Y up to a scale, with the objective above; ``rate`` λ > 0
        defaults to :data:`.theorem3.DEFAULT_RATE`).  See :mod:`.theorem3`.
    store_identity : on a "certified" sos / vertex result, record the SOS identity (bases, Gram
        matrices, multipliers, congruence) for an exact re-check: the certificate's field
        "sos_identity" (:mod:`.identity`); left out, with a note, beyond
        :data:`.identity.MAX_NUMBERS` numbers.
    interior : after an optimised sos / vertex solve (minimize or maximize), back the optimised
        constants off by this relative amount (γ, δ, μ up, η down: M only grows) and re-solve
        without an objective.  An optimum sits on the boundary of the feasible set, where Gram
        matrices are singular and an exact re-check by rounding fails; the re-solve gives an
        interior point at constants worse by this fraction.  0 keeps the optimum.  (Programs
        with SOS constraints only: constant LMIs hold with the margin at an optimum too, and
        the exact check needs no Gram matrix for them.  On route theorem3 stage 2 is re-solved.)
    time_limit : seconds per solver attempt (None: the SOS engine's default from the program's
        size, see :func:`sos_sim.sos.solve.default_time_limit`; 0 = no limit).  An attempt that
        hits it is reported ("time_limit" in the attempts) and the fallback goes on.
    verify : run the independent verifier (:func:`sos_sim.verify.verify_certificate`, default
        options, the same check as ``sos-sim verify``) on the certificate before answering
        "certified"; a rejected certificate is "solver_failed".  The report is kept in
        ``result.verification`` and reused when the result is written.  False skips it (the
        answer then rests on the sampled re-check alone, and writing the result still verifies).
    """
    t0 = time.perf_counter()
    if method not in METHODS:
        raise MethodError(f"method must be one of {METHODS}, got {method!r}")
    if method == "auto" and W_degree is None and Y_degree is None:
        options = {k: v for k, v in locals().items()
                   if k not in ("sigma1", "sigma2", "domain", "W_degree", "Y_degree", "budget",
                                "t0")}
        return _escalate(sigma1, sigma2, domain, budget, options)
    W_degree, Y_degree = W_degree or 0, Y_degree or 0
    if not (isinstance(margin, (int, float)) and np.isfinite(margin) and margin > 0):
        raise SimilarityError(f"margin must be a finite number > 0, got {margin!r}")
    if not (isinstance(interior, (int, float)) and 0 <= interior < 1):
        raise SimilarityError(f"interior must be a number in [0, 1), got {interior!r}")
    if time_limit is not None and not (isinstance(time_limit, (int, float))
                                       and not isinstance(time_limit, bool) and time_limit >= 0):
        raise SimilarityError(f"time_limit must be a number of seconds >= 0 (0: none), got "
                              f"{time_limit!r}")
    if time_limit is not None:
        solve_options = {**(solve_options or {}), "time_limit": float(time_limit)}
    rate, rate_note = route_rate(route, rate)
    domain = domain if domain is not None else Domain()
    spec = objective_spec(fixed, minimize, maximize)
    _log.info("certify: route %s, method %s, %s, margin %g", route, method, spec.describe(),
              margin)
    comp = composite(sigma1, sigma2, embedding)
    domain.check_names([s.name for s in comp.x + comp.w])
    _log.info("composite: %d states (%d + %d), %d inputs and disturbances, %d driving "
              "input(s)", comp.n, sigma1.n, sigma2.n, comp.nw, comp.qd)
    notes = list(spec.notes) + ([rate_note] if rate_note else [])
    W_states = _killing_states(comp, W_degree, W_variables, notes)
    Y_states = _y_states(comp, Y_degree, Y_variables, notes)
    if comp.embedding_default and sigma1.n != sigma2.n:
        notes.append(f"embedding P = [I; 0] ({sigma2.n} x {sigma1.n}) for x* = (x1, P x1)")
    elif comp.embedding is None:
        notes.append(f"no embedding P ({sigma2.n} x {sigma1.n}): the claim does not need one; "
                     "simulating the driving input does (sos-sim simulate --embedding)")
    timings: dict[str, float] = {}
    base = dict(composite=comp, domain=domain, margin=float(margin), notes=notes,
                timings=timings)

    if precheck:
        t1 = time.perf_counter()
        nec = check_necessary(sigma1, domain, search=False)
        _log.info("Theorem 2 precheck (%s): %s in %.2f s", nec.method, nec.verdict,
                  time.perf_counter() - t1)
        if nec.fails:
            timings["total"] = time.perf_counter() - t0
            text = ("Refused before solving: Theorem 2's necessary condition fails. "
                    + nec.diagnosis + " " + suggestions(nec, "infeasible", spec, W_degree,
                                                         Y_degree))
            asked = {"route": route} | ({"theorem3": {"rate": rate}} if rate else {})
            return SimilarityResult("infeasible", method, {}, None, None, {}, diagnosis=text,
                                    necessary=nec, details=asked, **base)

    nonconstant = [i for i in range(comp.qd) if comp.E[:, i].free_symbols]
    t1 = time.perf_counter()
    if method == "grid":
        if nonconstant:
            raise MethodError("grid: Ed depends on the state; the Killing condition is then an "
                              "identity the grid cannot impose; use method='sos'")

        def make(sp_, cong, coarse=False, form=None):
            g = coarse_grid(grid) if coarse else grid
            return build_grid(comp, domain, sp_, W_states, W_degree, Y_states, Y_degree, margin,
                              g, schur, cong, form)
    else:
        mats = {"A": comp.A, "B": comp.B, "C": comp.C, "E": comp.E}
        for i in nonconstant:
            mats[f"J{i}"] = jacobian(comp.E[:, i], comp.x)
        pd = polynomial_data(mats, comp.f, comp.x, W_states, list(W_states) + list(Y_states),
                             domain, order=list(comp.x) + list(comp.w), user_bounds=user_bounds)
        notes += pd.notes
        _log.info("polynomial data: %d indeterminate(s) %s, %d abstraction(s), in %.2f s",
                  len(pd.indeterminates), [v.name for v in pd.indeterminates],
                  len(pd.abstraction.parameters), time.perf_counter() - t1)
        excluded = set(pd.chart_symbols(list(W_states) + list(Y_states)))
        for k, m in pd.matrices.items():
            if k == "E" or k.startswith("J"):
                excluded |= m.free_symbols
        modes = vertex_modes(pd, excluded, max_vertices) if (vertices or method != "sos") else {}
        rest = _remaining(pd, modes, excluded)
        if method == "vertex" and rest:
            raise MethodError(f"vertex: after taking the vertices of {[v.name for v in modes]}, "
                              f"M still depends on {rest} (not multi-affine in them, or W/Y "
                              "depend on them); use method='sos' (it uses these vertices too)")
        if method == "auto":
            method = "vertex" if not rest else "sos"
            notes.append(f"method 'auto' chose {method!r}")
        griddable = not nonconstant and _griddable(comp, domain, W_states, Y_states)

        def make(sp_, cong, coarse=False, form=None):
            if coarse and griddable:
                return build_grid(comp, domain, sp_, W_states, W_degree, Y_states, Y_degree,
                                  margin, 3, schur, cong, form)
            return build_symbolic(comp, pd, sp_, W_states, W_degree, Y_states, Y_degree, margin,
                                  modes, schur, cong, form)
    timings["setup"] = time.perf_counter() - t1
    first = spec.eta_search() if spec.choose_eta else spec
    if route == "theorem3":
        out = two_stage(make, first, rate, conditioning, search, solver, solve_options or {},
                        comp, domain, notes, timings)
        if out.failed:
            return stage1_failure(out, sigma1, domain, method, W_degree, base, t0)
        built, res, cong, used, log = out.stage2
        make = out.make2
    else:
        built, res, cong, used, log = solve_with_strategy(make, first, conditioning, search,
                                                          solver, solve_options or {}, comp,
                                                          domain)
    if spec.choose_eta and res.solved:
        spec, (built, res, cong, used, log) = _at_chosen_eta(
            make, spec, built, res, cong, used, log, conditioning, solver, solve_options or {},
            comp, domain, notes)
    elif spec.choose_eta:
        spec = first
    timings["build"] = log.pop("build")
    timings["solve"] = log.pop("solve")
    if interior and method != "grid" and res.solved and used.free \
            and built.program.sos_constraints:
        built, res, cong, used = _interior(make, built, res, cong, used, interior, conditioning,
                                           solver, solve_options or {}, comp, domain, notes,
                                           timings)
    if "solver_choice" in log:
        choice = log.pop("solver_choice")
        solver = choice["solver"]
        notes.append(f"solver 'auto' chose {solver!r}: {choice['reason']}")
    if "eta_search" in log:
        built.details["eta_search"] = log.pop("eta_search")
    built.details["bisection" if log.get("mode") == "bisection" else "conditioning"] = log
    if "note" in log:
        notes.append(log["note"])
    result = _finish(res, built, cong, method, spec, used, sigma1, domain, W_degree, Y_degree,
                     check_points, seed, solver, base, t0, store_identity)
    return _independent_check(result, solver) if verify and result.certified else result


def _independent_check(result: SimilarityResult, solver: str) -> SimilarityResult:
    """The independent verifier on the result's certificate: "certified" only if it passes."""
    from ..certificate import CertificateError
    from ..verify import VerificationError, verify_certificate

    t = time.perf_counter()
    _log.info("independent check of the certificate (sos_sim.verify)")
    try:
        report = verify_certificate(result.certificate())
    except (CertificateError, VerificationError) as exc:
        result.status = "solver_failed"
        result.diagnosis = ("The solver's answer passed the sampled re-check, but the independent "
                            f"verifier cannot read its certificate: {exc}")
        return result
    result.verification = report
    result.timings["verify"] = time.perf_counter() - t
    result.timings["total"] = result.timings.get("total", 0.0) + result.timings["verify"]
    _log.info("independent check: %s in %.2f s", "passed" if report.passed else "FAILED",
              result.timings["verify"])
    if not report.passed:
        result.status = "solver_failed"
        result.diagnosis = ("The solver reported optimal and the sampled re-check passed, but the "
                            f"independent verifier rejected the certificate: {report.summary()}. "
                            "The solution is not trusted; " + retry_hint(solver) + ".")
    return result


LADDER = ((0, 0), (0, 2), (2, 2))
DEFAULT_BUDGET = 300.0


def _escalate(sigma1, sigma2, domain, budget, options) -> SimilarityResult:
    """method "auto" with no degrees: the classes of LADDER, cheapest first, within ``budget``."""
    budget = DEFAULT_BUDGET if budget is None else float(budget)
    t0 = time.perf_counter()
    rungs: list[dict] = []
    result = None
    for W_degree, Y_degree in LADDER:
        spent = time.perf_counter() - t0
        if result is not None and spent >= budget:
            rungs.append({"W_degree": W_degree, "Y_degree": Y_degree,
                          "status": "not tried (budget spent)"})
            break
        _log.info("degree escalation: W degree %d, Y degree %d", W_degree, Y_degree)
        result = certify.__wrapped__(sigma1, sigma2, domain, W_degree=W_degree,
                                     Y_degree=Y_degree, **options)
        rungs.append({"W_degree": W_degree, "Y_degree": Y_degree, "status": result.status,
                      "seconds": round(time.perf_counter() - t0 - spent, 3)})
        refused = result.necessary is not None and result.necessary.fails
        if result.certified or refused or result.status == "grid_feasible":
            break
    result.details["escalation"] = rungs
    result.notes.insert(0, "method 'auto' with no degrees: tried " + "; ".join(
        f"W degree {r['W_degree']}, Y degree {r['Y_degree']}: {r['status']}" for r in rungs))
    result.timings["total"] = time.perf_counter() - t0
    return result


def _at_chosen_eta(make, spec: ObjectiveSpec, built, res, cong, used, log, conditioning, solver,
                   options, comp, domain, notes):
    """The final program of ``choose_eta`` (see :mod:`.objective`): η of the solved first
    program (objective + 1/η), rounded down to one significant digit, then fixed."""
    found = _optimised_constants(res, built, cong, used)
    eta = readable_eta(found["eta"])
    reason = (f"chosen by a first program, {spec.eta_search().describe()}: eta = "
              f"{found['eta']:.4g}, rounded down")
    final = spec.at_eta(eta, reason)
    _log.info("eta chosen: %g (the first program's %.4g, rounded down)", eta, found["eta"])
    notes.append(f"eta = {eta:g} was {reason}; sos-sim tradeoff shows other choices")
    out = solve_with_strategy(make, final, cong if cong is not None else conditioning, "direct",
                              solver, options, comp, domain)
    for key in ("build", "solve"):
        out[4][key] += log.get(key, 0.0)
    out[4]["eta_search"] = {"objective": spec.eta_search().describe(), "eta": found["eta"],
                            "attempts": log.get("attempts", [])}
    return final, out


def _optimised_constants(res, built, cong, used) -> dict[str, float]:
    """The four constants of a solved program (ρ̃ read back as η), before any floor."""
    out = dict(used.fixed)
    for k, e in built.scalars.items():
        value = float(res.value(e))
        if k == "rho":
            out["eta"] = 1.0 / max(value / (cong.s ** 2 if cong else 1.0), FLOOR)
        else:
            out[k] = max(value, FLOOR)
    return out


def _interior(make, built, res, cong, used, interior: float, conditioning, solver, options,
              comp, domain, notes, timings):
    """Re-solve at constants backed off from the optimum by ``interior`` (see ``certify``)."""
    best = _optimised_constants(res, built, cong, used)
    eased = {k: (v / (1 + interior) if k == "eta" else v * (1 + interior))
             if k in used.weights or (k == "eta" and used.maximize_eta) else v
             for k, v in best.items()}
    spec = objective_spec(eased, None, None)
    _log.info("interior re-solve at %s (the optimum backed off by %g)",
              ", ".join(f"{k}={v:.6g}" for k, v in eased.items()), interior)
    t = time.perf_counter()
    b2, r2, c2, u2, log2 = solve_with_strategy(make, spec, cong if cong is not None else
                                               conditioning, "direct", solver, options, comp,
                                               domain)
    timings["interior"] = time.perf_counter() - t
    changed = ", ".join(f"{k} {best[k]:.6g} -> {eased[k]:.6g}" for k in best
                        if eased[k] != best[k])
    if not r2.solved:
        notes.append(f"the interior re-solve ({changed}) ended {r2.status}; the certificate "
                     "keeps the optimum, whose Gram matrices may be too singular for "
                     "verify --exact")
        return built, res, cong, used
    for key in ("route", "theorem3"):
        if key in built.details:
            b2.details[key] = built.details[key]
    if "scale" in b2.extras:
        b2.details["theorem3"] = dict(b2.details["theorem3"],
                                      scale=float(r2.value(b2.extras["scale"])))
    notes.append(f"optimum backed off by {interior:g} and re-solved without an objective "
                 f"({changed}), so that the Gram matrices are interior (for verify --exact); "
                 "interior=0 keeps the optimum")
    return b2, r2, c2, u2


def _griddable(comp, domain: Domain, W_states, Y_states) -> bool:
    """Whether a coarse grid can stand in for the program: every variable of M (original
    functions) and of W, Y has a box bound, and the domain has no other constraints."""
    if domain.constraints:
        return False
    f_w = [comp.f[comp.x.index(x)] for x in W_states]
    used = set(W_states) | set(Y_states)
    for e in list(comp.A) + list(comp.B) + list(comp.C) + list(comp.E) + f_w:
        used |= e.free_symbols
    return all(domain.bounds(v) is not None for v in used)


def _remaining(pd, modes, excluded) -> list[str]:
    """Indeterminates the LMI still depends on after the vertices are taken."""
    used = set()
    for m in pd.matrices.values():
        used |= m.free_symbols
    for e in pd.f.values():
        used |= e.free_symbols
    used |= excluded & set(pd.indeterminates)
    return sorted(v.name for v in used if v not in modes and v in set(pd.indeterminates))


def _finish(res, built: Built, cong: Congruence | None, method, spec, used, sigma1, domain,
            W_degree, Y_degree, check_points, seed, solver, base, t0,
            store_identity: bool = True) -> SimilarityResult:
    timings, notes = base["timings"], base["notes"]
    details = dict(built.details)
    details["objective"] = spec.describe()
    details["solver_status"] = res.solver_status
    details["attempts"] = [f"{a.solver}/{a.scaling}: {a.status} ({a.solver_status})"
                           for a in res.attempts]
    if res.reports:
        details["max_relative_residual"] = max(r.relative_residual for r in res.reports)
        details["max_residual"] = max(r.residual for r in res.reports)
    route = details.get("route", "theorem1")
    if not res.solved:
        status = "infeasible" if res.status in ("infeasible", "infeasible_inaccurate") \
            else "solver_failed"
        _log.info("the program ended %s: Theorem 2 by an SOS search, for the diagnosis",
                  res.status)
        t2 = time.perf_counter()
        nec = check_necessary(sigma1, domain, W_degree=W_degree, solver=solver)
        timings["necessary"] = time.perf_counter() - t2
        timings["total"] = time.perf_counter() - t0
        stage = ("Stage 2 of the Theorem 3 route (W, Y fixed from stage 1 up to a scale): "
                 if route == "theorem3" else "")
        nowhere = ""
        if status == "infeasible" and spec.eta_free and spec.weights:
            degrees = f"W of degree {W_degree}, Y of degree {Y_degree}"
            nowhere = (f"Not certified: no certificate exists in the searched class (method "
                       f"{method}, {degrees}, this domain) at any values of "
                       f"{', '.join(spec.free)}"
                       + (f" (with {', '.join(f'{k} = {v:g}' for k, v in spec.fixed.items())})"
                          if spec.fixed else "") + ". ")
        text = (f"{nowhere}{stage}The Theorem 1 program ({method}, {details.get('n_lmis')} LMI(s) "
                f"of size {details.get('lmi_size')}, {spec.describe()}) ended {res.status} "
                f"({res.solver}: {res.solver_status}). Theorem 2 (necessary condition): "
                f"{nec.verdict}: {nec.diagnosis} "
                + suggestions(nec, status, spec, W_degree, Y_degree, solver, route))
        return SimilarityResult(status, method, {}, None, None, {}, diagnosis=text,
                                necessary=nec, sos=res, details=details, **base)
    constants = dict(used.fixed)
    for k, e in built.scalars.items():
        value = float(res.value(e))
        if k == "rho":
            if value <= base["margin"] * (1 + 1e-6):
                notes.append("rho = 1/eta reached its floor (the margin): eta is capped by the "
                             "margin, and larger values may be feasible as well")
            value = value / (cong.s ** 2 if cong else 1.0)
            constants["eta"] = 1.0 / max(value, FLOOR)
        else:
            if value < FLOOR:
                notes.append(f"{k} = {value:.3g} from the solver was raised to {FLOOR:g} (M "
                             "grows with it, so this keeps the certificate)")
            constants[k] = max(value, FLOOR)
    constants = {k: constants[k] for k in ("gamma", "delta", "mu", "eta")}
    W = polynomial_matrix(res, built.W, built.W_names)
    W = PolynomialMatrix(W.variables, W.exponents, 0.5 * (W.coefficients +
                                                          np.swapaxes(W.coefficients, 1, 2)))
    Y = polynomial_matrix(res, built.Y, built.Y_names) if built.Y is not None else None
    if cong is not None:
        W = cong.recover_W(W)
        Y = cong.recover_Y(Y) if Y is not None else None
    W = without_noise(W)
    Y = without_noise(Y) if Y is not None else None
    if not W.variables:
        eig = np.linalg.eigvalsh(W.coefficients.sum(axis=0))
        details["W_eigenvalues"] = [float(eig[0]), float(eig[-1])]
    variables = {name: _text(built.meaning.get(name, name))
                 for name in list(built.W_names) + list(built.Y_names)}
    check = None
    if check_points:
        t2 = time.perf_counter()
        _log.info("sampled check at %d points with the original functions", check_points)
        check = sampled_check(base["composite"], domain, W, Y, built.meaning, constants,
                              n=check_points, seed=seed)
        timings["check"] = time.perf_counter() - t2
        notes += check.notes
        _log.info("sampled check: %s in %.2f s", "passed" if check.passed else "FAILED",
                  timings["check"])
    timings["total"] = time.perf_counter() - t0
    rr = details.get("max_residual", 0.0)
    if method != "grid" and rr > 0.1 * base["margin"]:
        notes.append(f"thin: the largest SOS residual {rr:.3g} is not small against the margin "
                     f"{base['margin']:g}")
    if method == "grid":
        text = NOT_A_PROOF + "." + ("" if check is None else " Between the points: "
                                    + check.describe() + ".")
        return SimilarityResult("grid_feasible", method, constants, W, Y, variables,
                                diagnosis=text, check=check, sos=res, details=details, **base)
    lmi_eigs = [float(np.linalg.eigvalsh(np.atleast_2d(res.value(M)))[0])
                for _, M in built.constant_lmis]
    if lmi_eigs:
        details["constant_lmi_min_eigenvalue"] = min(lmi_eigs)
    if lmi_eigs and min(lmi_eigs) <= 0:
        text = ("The solver reported optimal, but a constant LMI (vertex) evaluated at the "
                f"solution has the eigenvalue {min(lmi_eigs):.3g} <= 0: the solution is not "
                "trusted; " + retry_hint(solver) + ".")
        return SimilarityResult("solver_failed", method, constants, W, Y, variables,
                                diagnosis=text, check=check, sos=res, details=details, **base)
    if check is not None and not check.passed:
        text = ("The solver reported optimal, but the sampled re-check with the original "
                f"functions failed: {check.describe()}. The solution is not trusted; "
                + retry_hint(solver) + ".")
        return SimilarityResult("solver_failed", method, constants, W, Y, variables,
                                diagnosis=text, check=check, sos=res, details=details, **base)
    identity = None
    if store_identity and method in ("sos", "vertex") and built.identity is not None:
        try:
            identity = identity_record(built, res, cong, base["margin"])
        except IdentityTooLarge as exc:
            notes.append(str(exc))
    return SimilarityResult("certified", method, constants, W, Y, variables, diagnosis="",
                            check=check, sos=res, details=details, sos_identity=identity,
                            congruence=cong, **base)


def _text(expr) -> str:
    from ..systems.parse import expr_to_str

    return expr_to_str(expr) if isinstance(expr, sp.Basic) else str(expr)
