"""Time budgets: the per-attempt limit, its default, the ``time_limit`` status and the chain's
shared budget."""

from __future__ import annotations

import math

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from sos_sim.sos import SOSProgram
from sos_sim.sos import solve as solve_mod
from sos_sim.sos.result import Attempt, SOSResult
from sos_sim.sos.solve import TIME_LIMIT_FLOOR, default_time_limit

from .test_solve import scripted

x = sp.Symbol("x")
XS = sp.symbols("x0:3")


def small():
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    prog.add_sos(x**2 + 1 - t)
    prog.maximize(t)
    return prog, t


def moderate():
    """Three variables, degree 8: a 35 × 35 Gram block (Clarabel needs about a second)."""
    prog = SOSProgram(XS)
    t = prog.new_scalar("t")
    p = sum(v**8 for v in XS) + sum(XS[i] ** 2 * XS[j] ** 2 for i in range(3) for j in range(i)) + 1
    prog.add_sos(p - t)
    prog.maximize(t)
    return prog


# ---------------------------------------------------------------------- the default
@settings(max_examples=200, deadline=None)
@given(st.integers(0, 10**7), st.integers(0, 10**7))
def test_default_time_limit_is_monotone_and_floored(a, b):
    lo, hi = sorted((a, b))
    assert TIME_LIMIT_FLOOR <= default_time_limit(lo) <= default_time_limit(hi)


def test_default_time_limit_grows_past_the_floor():
    assert default_time_limit(0) == default_time_limit(2000) == TIME_LIMIT_FLOOR == 60.0
    assert default_time_limit(4000) == pytest.approx(60.0 * 2**2.5)
    assert default_time_limit(8000) > 8 * 215  # a measured 215 s Clarabel solve at 8000 variables


@pytest.mark.solver
def test_default_limit_is_recorded_and_does_not_bind():
    prog, t = small()
    res = prog.solve()
    assert res.solved and res.time_limit == 60.0
    assert [a.time_limit for a in res.attempts] == [60.0]
    assert res.value(t) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.solver
@pytest.mark.parametrize("none", [0, 0.0, math.inf])
def test_zero_or_inf_means_no_limit(none):
    prog, _ = small()
    res = prog.solve(time_limit=none)
    assert res.solved and res.time_limit == math.inf
    assert res.attempts[0].time_limit == math.inf


@pytest.mark.parametrize("bad", [-1.0, math.nan])
def test_bad_time_limit_is_refused(bad):
    prog, _ = small()
    with pytest.raises(ValueError, match="time_limit must be"):
        prog.solve(time_limit=bad)


# ---------------------------------------------------------------------- hitting the limit
@pytest.mark.solver
def test_tiny_time_limit_stops_clarabel():
    # Clarabel checks its clock after the setup (equilibration, KKT factorization): with 1e-6 s
    # it returns MaxTime at iteration 0, about 0.05-0.1 s into this program.
    prog = moderate()
    res = prog.solve(time_limit=1e-6)
    assert res.status == "time_limit" and res.solver_status == "MaxTime" and not res.solved
    assert res.message.startswith("time limit of 1e-06 s reached")
    assert res.time_limit == 1e-6
    (attempt,) = res.attempts  # the chain's budget (2e-6 s) is spent: no fallback starts
    assert attempt.time_limit == 1e-6 and attempt.status == "time_limit"
    assert "fallback SCS skipped" in res.message


@pytest.mark.solver
def test_tiny_time_limit_stops_scs():
    prog = moderate()
    res = prog.solve("scs", time_limit=1e-6)
    assert res.status == "time_limit" and "time_limit_secs" in res.solver_status
    assert res.attempts[0].message == "time limit of 1e-06 s reached"
    assert res.z is not None  # SCS leaves its (inaccurate) point, a preconditioner for a re-solve


@pytest.mark.solver
def test_the_solver_option_overrides_and_is_recorded():
    prog = moderate()
    res = prog.solve(time_limit=0, solver_options={"time_limit": 1e-6}, fallback=False)
    assert res.status == "time_limit" and res.attempts[0].time_limit == 1e-6


@pytest.mark.solver
@pytest.mark.parametrize("solver", ["HIGHS", "OSQP"])
def test_solvers_without_a_time_limit_setting_run_unlimited(solver):
    if solver not in solve_mod.cp.installed_solvers():
        pytest.skip(f"{solver} is not installed")
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    prog.add_inequality(t - 1)
    prog.minimize(t)
    res = prog.solve(solver, time_limit=5)
    assert res.solved and res.value(t) == pytest.approx(1.0, abs=1e-6)
    assert res.time_limit == 5 and res.attempts[0].time_limit == math.inf


# ---------------------------------------------------------------------- the chain's budget
def test_time_limit_is_not_terminal_and_the_fallbacks_share_the_budget(monkeypatch):
    prog, _ = small()
    limits = []
    fake, calls = scripted([
        ("time_limit", "MaxTime", False, 10.0),
        ("time_limit", "solved (inaccurate - reached time_limit_secs)", True, 5.0),
        ("optimal", "Solved", True, 1.0),
    ], limits)
    monkeypatch.setattr(solve_mod, "_run", fake)
    res = prog.solve(time_limit=10)
    assert calls == [("CLARABEL", "auto", False), ("SCS", "auto", False), ("CLARABEL", "auto", True)]
    # budget 2 × 10 s: SCS takes half of the 10 s left, the re-solve what remains
    assert limits == [10, 5, 5]
    assert res.solved and res.time_limit == 10


def test_no_fallback_starts_once_the_budget_is_spent(monkeypatch):
    prog, _ = small()
    limits = []
    fake, calls = scripted([
        ("time_limit", "MaxTime", False, 12.0),  # solvers overshoot their limits a little
        ("time_limit", "solved (inaccurate - reached time_limit_secs)", True, 8.0),
    ], limits)
    monkeypatch.setattr(solve_mod, "_run", fake)
    res = prog.solve(time_limit=10)
    assert [c[0] for c in calls] == ["CLARABEL", "SCS"] and limits == [10, 4]
    assert res.status == "time_limit" and res.solver == "SCS"
    assert res.message == "fallback CLARABEL skipped: the chain's time budget of 20 s is spent"


def test_unlimited_chain_passes_no_limit(monkeypatch):
    prog, _ = small()
    limits = []
    fake, _ = scripted([("solver_error", "NumericalError", False), ("optimal", "solved", True)], limits)
    monkeypatch.setattr(solve_mod, "_run", fake)
    assert prog.solve(time_limit=math.inf).solved
    assert limits == [math.inf, math.inf]


def test_old_constructors_still_work():
    seconds = {"compile": 0.0, "canonicalize": 0.0, "solve": 0.0}
    assert Attempt("CLARABEL", "auto", "optimal", "Solved", "", seconds).time_limit is None
    assert SOSResult("optimal", "canned", None, "", None, None, None).time_limit is None
