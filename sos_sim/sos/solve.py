"""Running a solver through cvxpy: timings, the status map, and the fallback chain.

Only cvxpy's ``optimal`` status yields a solved result.  ``optimal_inaccurate`` (Clarabel
``AlmostSolved``), ``solver_error`` (``NumericalError``, ``InsufficientProgress``, cvxpy's
``SolverError``) and the rest are reported with the solver's own words.  On such a failure the
fallback re-solves (1) preconditioned from the failed point, when there is one, then (2) with SCS.
"""

from __future__ import annotations

import time
import warnings

import cvxpy as cp
import numpy as np

from .compile import compile_program, make_scaling
from .result import Attempt, SOSResult, constraint_reports

SOLVER_ALIASES = {"clarabel": "CLARABEL", "scs": "SCS"}
TERMINAL = {"optimal", "infeasible", "unbounded"}
DEFAULT_OPTIONS = {
    "CLARABEL": {"max_iter": 500},
    "SCS": {"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iters": 200000},
}


def _solver_name(solver: str) -> str:
    name = SOLVER_ALIASES.get(solver.lower(), solver.upper())
    if name not in cp.installed_solvers():
        raise ValueError(
            f"solver {solver!r} is not installed for cvxpy (installed: {', '.join(cp.installed_solvers())})"
        )
    return name


def _raw_status(raw) -> str | None:
    status = getattr(raw, "status", None)
    if status is not None:
        return str(status)
    if isinstance(raw, dict) and isinstance(raw.get("info"), dict):
        return str(raw["info"].get("status"))
    return None


def _run(prog, solver: str, scaling_mode: str, preconditioner, verbose: bool, options: dict):
    t0 = time.perf_counter()
    scaling = make_scaling(prog, scaling_mode, preconditioner)
    compiled = compile_program(prog, scaling)
    t1 = time.perf_counter()
    problem = compiled.problem
    raw_status, message = None, ""
    opts = {**DEFAULT_OPTIONS.get(solver, {}), **(options or {})}
    t2 = t3 = t1
    try:
        data, chain, inverse = problem.get_problem_data(solver, solver_opts=opts, canon_backend="SCIPY")
        t2 = time.perf_counter()
        raw = chain.solve_via_data(problem, data, warm_start=False, verbose=verbose, solver_opts=opts)
        t3 = time.perf_counter()
        raw_status = _raw_status(raw)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            problem.unpack_results(raw, chain, inverse)
        status = problem.status
    except cp.error.SolverError as exc:
        t3 = time.perf_counter()
        status, message = "solver_error", str(exc).splitlines()[0]
    seconds = {"compile": t1 - t0, "canonicalize": t2 - t1, "solve": t3 - t2}
    z = compiled.recover() if status in ("optimal", "optimal_inaccurate") else None
    mode = scaling_mode + ("+preconditioner" if scaling.congruence else "")
    attempt = Attempt(solver, mode, status, raw_status, message, seconds)
    return attempt, z, problem, scaling


_RANKS = {"optimal": 4, "infeasible": 3, "unbounded": 3, "optimal_inaccurate": 2}


def _rank(status: str) -> int:
    return _RANKS.get(status, 0)


def _as_result(prog, attempt, z) -> SOSResult:
    return SOSResult(attempt.status, attempt.solver, attempt.solver_status, "", None, z, prog)


def solve_program(prog, solver: str = "clarabel", *, scaling: str = "auto", preconditioner=None,
                  fallback: bool = True, verbose: bool = False, solver_options: dict | None = None) -> SOSResult:
    """Solve ``prog``.

    Parameters
    ----------
    solver : "clarabel" (default), "scs" or any cvxpy solver name.
    scaling : "auto" (row equilibration, plus the preconditioner when given) or "none".
    preconditioner : a previous :class:`SOSResult` of the same program; its point sets a congruence
        change of coordinates for every Gram block and a diagonal scaling of the free variables.
    fallback : on a non-terminal failure, retry preconditioned from the failed point when the
        solver left one; otherwise solve with SCS and re-solve with ``solver`` preconditioned from
        SCS's point.  Every try is recorded in ``result.attempts``; the best status is returned.
    """
    prog.check_not_empty()
    name = _solver_name(solver)
    attempts = []
    best = None
    first = True
    plan = [(name, scaling, preconditioner)]
    while plan:
        s, mode, pre = plan.pop(0)
        attempt, z, problem, sc = _run(prog, s, mode, pre, verbose, solver_options if s == name else None)
        attempts.append(attempt)
        if best is None or _rank(attempt.status) >= _rank(best[0].status):
            best = (attempt, z, problem, sc)
        if attempt.status in TERMINAL or not fallback or mode == "none":
            break
        if first:
            first = False
            if z is not None:  # retry the same solver in the coordinates of its own failed point
                plan.append((s, mode, _as_result(prog, attempt, z)))
            elif s != "SCS" and "SCS" in cp.installed_solvers():
                plan.append(("SCS", mode, None))
        elif s == "SCS" and z is not None and name != "SCS" and pre is None:
            # a first-order point, however inaccurate, makes a good preconditioner for the IPM
            plan.append((name, mode, _as_result(prog, attempt, z)))
    attempt, z, problem, sc = best
    timings = {k: sum(a.seconds[k] for a in attempts) for k in ("compile", "canonicalize", "solve")}
    objective = None
    if z is not None and prog.objective is not None:
        objective = float(prog.objective_vector() @ z)
    result = SOSResult(
        status=attempt.status,
        solver=attempt.solver,
        solver_status=attempt.solver_status,
        message=attempt.message,
        objective=objective,
        z=z,
        program=prog,
        timings=timings,
        attempts=attempts,
        scaling=[f"row equilibration: {sc.row_equilibration}"] + sc.notes,
    )
    if z is not None:
        result.reports = constraint_reports(prog, z)
    return result
