"""Running a solver through cvxpy: timings, time budgets, the status map, and the fallback chain.

Only cvxpy's ``optimal`` status yields a solved result.  ``optimal_inaccurate`` (Clarabel
``AlmostSolved``), ``solver_error`` (``NumericalError``, ``InsufficientProgress``, cvxpy's
``SolverError``, or any exception the solver raised, Rust panics included), ``time_limit``
(Clarabel ``MaxTime``, SCS "reached time_limit_secs") and the rest are reported with the solver's
own words.  On such a failure the fallback re-solves (1) preconditioned from the failed point,
when there is one, then (2) with SCS.

Time budget: every attempt runs under a time limit (see :func:`default_time_limit`), and the whole
chain under ``CHAIN_BUDGET_FACTOR`` times that limit, so a failing solve costs at most about
twice the limit however many fallbacks it tries.
"""

from __future__ import annotations

import math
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
TIME_LIMIT = "time_limit"
TIME_LIMIT_OPTION = {"CLARABEL": "time_limit", "SCS": "time_limit_secs"}
TIME_LIMIT_FLOOR = 60.0
TIME_LIMIT_SIZE = 2000
TIME_LIMIT_EXPONENT = 2.5
CHAIN_BUDGET_FACTOR = 2.0
PASS_THROUGH = (KeyboardInterrupt, SystemExit, GeneratorExit)


def default_time_limit(n_variables: int) -> float:
    """Seconds per solver attempt when the caller gives none:
    ``60 * max(1, n_variables / 2000) ** 2.5``.

    ``n_variables`` counts the scalar decision variables (free columns plus Gram upper
    triangles).  The interior-point cost is dominated by the dense factorization of the Gram
    blocks, up to ``n³`` per iteration when one block holds every variable; measured Clarabel
    solves of single-block SOS programs took 4 s at 1600 variables, 27 s at 3600, 150 s at 7300
    and 215 s at 8000 (about ``n^2.3``).  The formula stays at least eight times above that, so it
    bounds runaway solves (SCS with ``max_iters`` 200000 once ran for 150-880 s) without cutting
    a healthy one; every program of the test-suite (at most ~4000 variables, 13 s) is far below
    its limit, and the 60 s floor covers all small programs.
    """
    scale = max(1.0, float(n_variables) / TIME_LIMIT_SIZE)
    return TIME_LIMIT_FLOOR * scale**TIME_LIMIT_EXPONENT


def _per_attempt_limit(prog, time_limit: float | None) -> float:
    """The per-attempt limit in seconds, ``math.inf`` for none (``time_limit`` 0 or inf)."""
    if time_limit is None:
        return default_time_limit(prog.n_cols - 1)
    limit = float(time_limit)
    if math.isnan(limit) or limit < 0:
        raise ValueError(
            f"time_limit must be None, 0, a positive number of seconds or inf, got {time_limit!r}"
        )
    return math.inf if limit in (0.0, math.inf) else limit


def _attempt_share(limit: float, remaining: float, feeds_resolve: bool) -> float:
    """Seconds for the next attempt: the per-attempt limit, capped by what the chain has left.

    An attempt whose point only preconditions a re-solve (SCS before the IPM) takes at most half
    of what is left, so that the re-solve keeps time.
    """
    share = remaining / 2 if feeds_resolve else remaining
    return min(limit, share)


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


def _limit_options(solver: str, limit: float) -> dict:
    """The solver's own time-limit setting; nothing for an unlimited run or another solver."""
    key = TIME_LIMIT_OPTION.get(solver)
    if key is None or not math.isfinite(limit):
        return {}
    return {key: limit}


def _limit_in(solver: str, opts: dict) -> float:
    """The time limit the solver will apply with ``opts`` (``math.inf``: none; SCS reads 0 so)."""
    key = TIME_LIMIT_OPTION.get(solver)
    value = float(opts.get(key, math.inf)) if key else math.inf
    return math.inf if value <= 0 and solver == "SCS" else value


def _hit_time_limit(raw_status: str | None) -> bool:
    """Whether the solver's own word says it stopped on its time limit."""
    if raw_status is None:
        return False
    return raw_status == "MaxTime" or "time_limit" in raw_status


def _fault_message(exc: BaseException) -> str:
    """The solver's words for an exception: its type name and the first line of its text."""
    lines = str(exc).splitlines()
    return f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__


def _call_solver(problem, solver: str, opts: dict, verbose: bool):
    """Canonicalize, solve and unpack: ``(status, solver's word, message, t_canonicalized, t_solved)``.

    Every exception of the solver (cvxpy's ``SolverError``, a Rust panic, which is a
    ``BaseException``) is turned into ``solver_error``; only interrupts and exits propagate.
    """
    t2 = time.perf_counter()
    try:
        data, chain, inverse = problem.get_problem_data(solver, solver_opts=opts, canon_backend="SCIPY")
        t2 = time.perf_counter()
        raw = chain.solve_via_data(problem, data, warm_start=False, verbose=verbose, solver_opts=opts)
        raw_status = _raw_status(raw)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            problem.unpack_results(raw, chain, inverse)
        return problem.status, raw_status, "", t2, time.perf_counter()
    except PASS_THROUGH:
        raise
    except BaseException as exc:  # a solver fault (Rust panic included) is a result, not a traceback
        return "solver_error", None, _fault_message(exc), t2, time.perf_counter()


def _run(prog, solver: str, scaling_mode: str, preconditioner, verbose: bool, options: dict,
         limit: float = math.inf):
    t0 = time.perf_counter()
    scaling = make_scaling(prog, scaling_mode, preconditioner)
    compiled = compile_program(prog, scaling)
    t1 = time.perf_counter()
    problem = compiled.problem
    opts = {**DEFAULT_OPTIONS.get(solver, {}), **_limit_options(solver, limit), **(options or {})}
    used_limit = _limit_in(solver, opts)
    status, raw_status, message, t2, t3 = _call_solver(problem, solver, dict(opts), verbose)
    seconds = {"compile": t1 - t0, "canonicalize": t2 - t1, "solve": t3 - t2}
    z = compiled.recover() if status in ("optimal", "optimal_inaccurate") else None
    if status != "optimal" and _hit_time_limit(raw_status):
        status, message = TIME_LIMIT, f"time limit of {used_limit:g} s reached"
    mode = scaling_mode + ("+preconditioner" if scaling.congruence else "")
    attempt = Attempt(solver, mode, status, raw_status, message, seconds, used_limit)
    return attempt, z, problem, scaling


_RANKS = {"optimal": 4, "infeasible": 3, "unbounded": 3, "optimal_inaccurate": 2, TIME_LIMIT: 1}


def _rank(status: str) -> int:
    return _RANKS.get(status, 0)


def _as_result(prog, attempt, z) -> SOSResult:
    return SOSResult(attempt.status, attempt.solver, attempt.solver_status, "", None, z, prog)


def solve_program(prog, solver: str = "clarabel", *, scaling: str = "auto", preconditioner=None,
                  fallback: bool = True, verbose: bool = False, solver_options: dict | None = None,
                  time_limit: float | None = None) -> SOSResult:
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
    time_limit : seconds per solver attempt (Clarabel ``time_limit``, SCS ``time_limit_secs``;
        other solvers run unlimited).  ``None`` means :func:`default_time_limit` of the program's
        size; 0 or ``math.inf`` means no limit.  The whole chain gets ``CHAIN_BUDGET_FACTOR``
        times the limit: each attempt runs under ``min(limit, budget left)``, an SCS attempt that
        feeds a re-solve under half of what is left, and no attempt starts once the budget is
        spent.  A stop on the limit is the status ``time_limit`` (not terminal).
    """
    prog.check_not_empty()
    name = _solver_name(solver)
    limit = _per_attempt_limit(prog, time_limit)
    budget = CHAIN_BUDGET_FACTOR * limit
    attempts = []
    best = None
    first = True
    stopped = ""
    plan = [(name, scaling, preconditioner)]
    while plan:
        s, mode, pre = plan.pop(0)
        spent = sum(sum(a.seconds.values()) for a in attempts)
        share = _attempt_share(limit, budget - spent, s == "SCS" and name != "SCS" and pre is None)
        if share <= 0:
            stopped = f"fallback {s} skipped: the chain's time budget of {budget:g} s is spent"
            break
        attempt, z, problem, sc = _run(prog, s, mode, pre, verbose, solver_options if s == name else None,
                                       limit=share)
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
        message="; ".join(m for m in (attempt.message, stopped) if m),
        objective=objective,
        z=z,
        program=prog,
        timings=timings,
        attempts=attempts,
        scaling=[f"row equilibration: {sc.row_equilibration}"] + sc.notes,
        time_limit=limit,
    )
    if z is not None:
        result.reports = constraint_reports(prog, z)
    return result
