"""The status map, the solver words, and the fallback chain (with a stand-in for the solver run)."""

import numpy as np
import pytest
import sympy as sp

from sos_sim.sos import SOSProgram
from sos_sim.sos import solve as solve_mod
from sos_sim.sos.result import Attempt

x = sp.Symbol("x")


def program():
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    prog.add_sos(x**2 + 1 - t)
    prog.maximize(t)
    return prog, t


def scripted(outcomes, limits=None):
    """A replacement for ``_run`` that returns the given (status, word, has_point[, seconds]) in
    turn; the time limit each call was given is appended to ``limits``."""
    calls = []

    def fake_run(prog, solver, mode, pre, verbose, options, limit=None):
        status, word, has_point, *spent = outcomes[len(calls)]
        calls.append((solver, mode, pre is not None))
        if limits is not None:
            limits.append(limit)
        z = np.r_[1.0, np.zeros(prog.n_cols - 1)] if has_point else None
        seconds = {"compile": 0.0, "canonicalize": 0.0, "solve": spent[0] if spent else 0.0}
        attempt = Attempt(solver, mode, status, word, "", seconds, limit)
        return attempt, z, None, solve_mod.make_scaling(prog, mode)

    return fake_run, calls


def test_unknown_solver_is_named_with_the_installed_ones():
    prog, _ = program()
    with pytest.raises(ValueError, match="not installed"):
        prog.solve("no-such-solver")


@pytest.mark.parametrize("status", ["optimal_inaccurate", "solver_error", "infeasible_inaccurate"])
def test_only_optimal_counts_as_solved(monkeypatch, status):
    prog, _ = program()
    fake, _ = scripted([(status, "AlmostSolved", status == "optimal_inaccurate")])
    monkeypatch.setattr(solve_mod, "_run", fake)
    res = prog.solve(fallback=False)
    assert res.status == status and not res.solved
    assert res.solver_status == "AlmostSolved"


def test_fallback_preconditions_from_the_failed_point(monkeypatch):
    prog, _ = program()
    fake, calls = scripted([("optimal_inaccurate", "AlmostSolved", True), ("optimal", "Solved", True)])
    monkeypatch.setattr(solve_mod, "_run", fake)
    res = prog.solve()
    assert calls == [("CLARABEL", "auto", False), ("CLARABEL", "auto", True)]
    assert res.solved and [a.status for a in res.attempts] == ["optimal_inaccurate", "optimal"]


def test_fallback_without_a_point_goes_to_scs_then_back(monkeypatch):
    prog, _ = program()
    fake, calls = scripted([
        ("solver_error", "NumericalError", False),
        ("optimal_inaccurate", "solved (inaccurate)", True),
        ("optimal", "Solved", True),
    ])
    monkeypatch.setattr(solve_mod, "_run", fake)
    res = prog.solve()
    assert calls == [("CLARABEL", "auto", False), ("SCS", "auto", False), ("CLARABEL", "auto", True)]
    assert res.solved and res.solver == "CLARABEL"
    assert len(res.attempts) == 3


def test_failure_after_every_fallback_is_reported_as_failure(monkeypatch):
    prog, _ = program()
    fake, calls = scripted([("solver_error", "NumericalError", False), ("solver_error", "failed", False)])
    monkeypatch.setattr(solve_mod, "_run", fake)
    res = prog.solve()
    assert not res.solved and res.z is None
    assert [c[0] for c in calls] == ["CLARABEL", "SCS"]


def test_infeasible_is_terminal(monkeypatch):
    prog, _ = program()
    fake, calls = scripted([("infeasible", "PrimalInfeasible", False)])
    monkeypatch.setattr(solve_mod, "_run", fake)
    res = prog.solve()
    assert res.status == "infeasible" and len(calls) == 1


@pytest.mark.solver
def test_real_solve_records_timings_and_words():
    prog, t = program()
    res = prog.solve()
    assert res.solved and res.solver_status == "Solved"
    assert set(res.timings) >= {"compile", "solve"}
    assert abs(res.value(t) - 1.0) < 1e-6


@pytest.mark.solver
def test_scs_words_are_reported():
    prog, t = program()
    res = prog.solve("scs")
    assert res.solved and res.solver == "SCS" and res.solver_status.startswith("solved")
