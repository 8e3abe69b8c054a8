"""What a solve returns: status in words, every decision value, Gram matrices and residuals."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..poly import PolynomialMatrix
from .constraints import PSDBlock, SOSConstraint
from .errors import ForeignVariableError
from .expression import AffineExpr, as_expr
from .gram import GramMatrix, symmetric_from_upper

SOLVED = "optimal"


@dataclass
class Attempt:
    """One call of a solver (the first try or a fallback).

    ``time_limit`` is the limit the solver ran under, in seconds (``math.inf``: none); ``None``
    when the attempt was recorded without one.
    """

    solver: str
    scaling: str
    status: str
    solver_status: str | None
    message: str
    seconds: dict
    time_limit: float | None = None


@dataclass
class ConstraintReport:
    """Residuals of one SOS constraint at the returned point."""

    name: str
    basis: list[str]
    basis_rule: str
    gram_size: int
    min_eigenvalue: float
    multiplier_min_eigenvalues: list[float]
    residual: float  # largest |coefficient| of  M - σ0 - Σ σ_i g_i - Σ Λ_j h_j
    relative_residual: float  # residual / largest |coefficient| of M


@dataclass
class SOSResult:
    """The outcome of :meth:`SOSProgram.solve`.

    ``status`` is cvxpy's word (``optimal``, ``optimal_inaccurate``, ``infeasible``,
    ``solver_error`` …) or ``time_limit`` (the solver stopped on its time limit); only ``optimal``
    counts as solved.  ``solver_status`` is the solver's own word (Clarabel's ``AlmostSolved``,
    ``NumericalError``, ``InsufficientProgress``, ``MaxTime`` …).  ``time_limit`` is the
    per-attempt limit of the solve in seconds (``math.inf``: none; ``None``: not recorded).
    """

    status: str
    solver: str
    solver_status: str | None
    message: str
    objective: float | None
    z: np.ndarray | None
    program: object
    timings: dict = field(default_factory=dict)
    attempts: list[Attempt] = field(default_factory=list)
    scaling: list[str] = field(default_factory=list)
    reports: list[ConstraintReport] = field(default_factory=list)
    time_limit: float | None = None

    @property
    def solved(self) -> bool:
        return self.status == SOLVED

    def _need_point(self):
        if self.z is None:
            raise RuntimeError(f"the solver returned no point (status {self.status}: {self.message})")

    def value(self, expr):
        """The value of a decision variable or expression: a float for a constant scalar,
        otherwise a :class:`~sos_sim.poly.Polynomial` / ``PolynomialMatrix`` (or an array)."""
        self._need_point()
        p = self._expr(expr).value(self.z)
        if np.all(p.exponents == 0):
            const = p.coefficients.sum(axis=0) if p.n_terms else np.zeros(p.shape)
            return float(const) if p.is_scalar else np.asarray(const)
        return p

    def polynomial(self, expr) -> PolynomialMatrix:
        """Like :meth:`value` but always a polynomial object."""
        self._need_point()
        return self._expr(expr).value(self.z)

    def _expr(self, expr) -> AffineExpr:
        e = as_expr(expr, self.program.variables)
        if e is NotImplemented:
            raise TypeError(f"cannot evaluate an object of type {type(expr).__name__}")
        if e.program_id is not None and e.program_id != self.program.id:
            raise ForeignVariableError(
                "the expression uses decision variables of another SOSProgram than this result's"
            )
        return e

    def gram(self, constraint: SOSConstraint | PSDBlock, multiplier: int = 0) -> GramMatrix:
        """Gram matrix of σ0 (``multiplier=0``) or of the ``i``-th inequality multiplier."""
        self._need_point()
        if isinstance(constraint, SOSConstraint):
            if multiplier == 0:
                block = constraint.gram
            else:
                if not 1 <= multiplier <= len(constraint.multipliers):
                    raise IndexError(
                        f"multiplier must be in 0..{len(constraint.multipliers)} for {constraint.name!r}"
                    )
                block = constraint.multipliers[multiplier - 1][1]
        else:
            block = constraint
        Q = symmetric_from_upper(self.z[block.columns], block.k)
        return GramMatrix(Q, block.basis)

    def report(self, constraint: SOSConstraint) -> ConstraintReport:
        for r in self.reports:
            if r.name == constraint.name:
                return r
        raise KeyError(constraint.name)

    def summary(self) -> str:
        lines = [f"status: {self.status} (solver {self.solver}: {self.solver_status}) {self.message}".rstrip()]
        if self.objective is not None:
            lines.append(f"objective: {self.objective:.9g}")
        lines.append("timings: " + ", ".join(f"{k} {v:.3f}s" for k, v in self.timings.items()))
        for r in self.reports:
            lines.append(
                f"{r.name}: Gram {r.gram_size}x{r.gram_size} ({r.basis_rule}), min eig {r.min_eigenvalue:.3g}, "
                f"residual {r.residual:.3g} (relative {r.relative_residual:.3g})"
            )
        if len(self.attempts) > 1:
            lines.append("attempts: " + "; ".join(f"{a.solver}/{a.scaling}: {a.status}" for a in self.attempts))
        return "\n".join(lines)

    __str__ = summary


def constraint_reports(prog, z: np.ndarray) -> list[ConstraintReport]:
    """Residuals measured in the program's own (unscaled) coordinates."""
    A = prog.equality_system()
    out = []
    for con in prog.sos_constraints:
        rows = A[con.rows]
        resid = float(np.max(np.abs(rows @ z), initial=0.0))
        coef = con.expr.with_columns(prog.n_cols).L @ z
        scale = float(np.max(np.abs(coef), initial=0.0))
        G = symmetric_from_upper(z[con.gram.columns], con.gram.k)
        mult = [
            float(np.linalg.eigvalsh(symmetric_from_upper(z[b.columns], b.k)).min()) for _, b in con.multipliers
        ]
        out.append(
            ConstraintReport(
                con.name,
                con.gram.basis.labels(),
                con.gram.basis.choice.get("rule", "given"),
                con.gram.k,
                float(np.linalg.eigvalsh(G).min()) if con.gram.k else float("inf"),
                mult,
                resid,
                resid / scale if scale > 0 else resid,
            )
        )
    return out
