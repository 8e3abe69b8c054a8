"""Solver faults are results: any exception of the solver call becomes a ``solver_error`` attempt
and the fallback chain goes on; interrupts and exits still propagate.

The fault is injected into cvxpy's real solving chain, so the solves go through
``SOSProgram.solve`` / ``solve_program`` and, after the fault, through the real solvers.
"""

from __future__ import annotations

import pytest
import sympy as sp
from cvxpy.reductions.solvers.solving_chain import SolvingChain

from sos_sim.sos import SOSProgram
from sos_sim.sos import solve as solve_mod

x = sp.Symbol("x")


class PanicException(BaseException):
    """Stands for ``pyo3_runtime.PanicException``: a Rust panic is a BaseException, not an Exception."""


def program():
    prog = SOSProgram([x])
    t = prog.new_scalar("t")
    prog.add_sos(x**4 + x**2 + 1 - t)
    prog.maximize(t)
    return prog, t


def inject(monkeypatch, fault, solvers=("CLARABEL",), times=1):
    """Make the chain's ``solve_via_data`` raise ``fault`` for the first ``times`` calls of
    ``solvers``; every other call runs the real solver.  Returns the solvers called, in order."""
    real = SolvingChain.solve_via_data
    calls = []

    def solve_via_data(self, *args, **kwargs):
        name = self.solver.name()
        calls.append(name)
        if name in solvers and calls.count(name) <= times:
            raise fault
        return real(self, *args, **kwargs)

    monkeypatch.setattr(SolvingChain, "solve_via_data", solve_via_data)
    return calls


@pytest.mark.solver
def test_panic_becomes_an_attempt_and_scs_solves(monkeypatch):
    calls = inject(monkeypatch, PanicException("Eigval error: Eigen(1)\nat psdtrianglecone.rs:453"))
    prog, t = program()
    res = prog.solve()
    assert calls == ["CLARABEL", "SCS"]
    first, second = res.attempts
    assert (first.solver, first.status, first.solver_status) == ("CLARABEL", "solver_error", None)
    assert first.message == "PanicException: Eigval error: Eigen(1)"
    assert (second.solver, second.status) == ("SCS", "optimal")
    assert res.solved and res.solver == "SCS"
    assert res.value(t) == pytest.approx(1.0, abs=1e-5)


@pytest.mark.solver
def test_chain_goes_on_when_every_solver_faults(monkeypatch):
    calls = inject(monkeypatch, PanicException("Eigval error"), solvers=("CLARABEL", "SCS"))
    prog, _ = program()
    res = prog.solve()
    assert calls == ["CLARABEL", "SCS"]
    assert [(a.solver, a.status, a.message) for a in res.attempts] == [
        ("CLARABEL", "solver_error", "PanicException: Eigval error"),
        ("SCS", "solver_error", "PanicException: Eigval error"),
    ]
    assert not res.solved and res.z is None and res.status == "solver_error"


def test_fault_during_canonicalization_is_a_result(monkeypatch):
    def broken(self, *args, **kwargs):
        raise RuntimeError("")

    monkeypatch.setattr("cvxpy.Problem.get_problem_data", broken)
    prog, _ = program()
    res = prog.solve(fallback=False)
    assert res.status == "solver_error" and res.message == "RuntimeError"
    assert len(res.attempts) == 1


@pytest.mark.solver
def test_an_ordinary_exception_is_a_result_too(monkeypatch):
    calls = inject(monkeypatch, ValueError("bad data\ndetails"), solvers=("SCS",))
    prog, _ = program()
    res = prog.solve("scs")
    assert calls == ["SCS"]  # SCS asked first has no SCS fallback
    assert res.status == "solver_error" and res.message == "ValueError: bad data"


@pytest.mark.parametrize("interrupt", [KeyboardInterrupt, SystemExit, GeneratorExit])
def test_interrupts_propagate(monkeypatch, interrupt):
    calls = inject(monkeypatch, interrupt())
    prog, _ = program()
    with pytest.raises(interrupt):
        prog.solve()
    assert calls == ["CLARABEL"]


@pytest.mark.solver
def test_panic_then_the_re_solve_from_scs_point(monkeypatch):
    # SCS stopped after a few iterations leaves an inaccurate point; Clarabel re-solves from it
    monkeypatch.setitem(solve_mod.DEFAULT_OPTIONS, "SCS", {"max_iters": 5})
    calls = inject(monkeypatch, PanicException("Eigval error"))
    prog, t = program()
    res = prog.solve()
    assert calls == ["CLARABEL", "SCS", "CLARABEL"]
    assert [(a.solver, a.status) for a in res.attempts] == [
        ("CLARABEL", "solver_error"), ("SCS", "optimal_inaccurate"), ("CLARABEL", "optimal")]
    assert res.attempts[0].message == "PanicException: Eigval error"
    assert res.attempts[2].scaling == "auto+preconditioner"
    assert res.solved and res.value(t) == pytest.approx(1.0, abs=1e-6)
