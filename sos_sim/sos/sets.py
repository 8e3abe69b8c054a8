"""Semialgebraic sets ``{x : g_i(x) >= 0, h_j(x) = 0}`` on which SOS constraints may be imposed."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

from ..poly import PolynomialMatrix
from ..poly.errors import VariableError
from .errors import SOSError
from .expression import as_expr


@dataclass(frozen=True)
class SemialgebraicSet:
    """``K = {x : g(x) >= 0 for g in inequalities, h(x) = 0 for h in equalities}``.

    Entries are sympy expressions or :class:`~sos_sim.poly.Polynomial` objects in the program's
    variables; a constraint ``p SOS on K`` is proved by Putinar's certificate
    ``p = σ0 + Σ σ_i g_i + Σ λ_j h_j`` (σ SOS, λ free polynomials).
    """

    inequalities: Sequence = field(default_factory=tuple)
    equalities: Sequence = field(default_factory=tuple)

    def polynomials(self, variables) -> tuple[list[PolynomialMatrix], list[PolynomialMatrix]]:
        """The defining polynomials, decision-free and scalar, over ``variables``."""
        out = []
        for label, items in (("inequalities", self.inequalities), ("equalities", self.equalities)):
            polys = []
            for i, g in enumerate(items):
                e = as_expr(g, variables)
                if e is NotImplemented:
                    raise SOSError(f"{label}[{i}] = {g!r} is not a polynomial expression")
                names = tuple(str(v) for v in variables)
                extra = [v for j, v in enumerate(e.variables)
                         if v not in names and e.exponents[:, j].any()]
                if extra:
                    raise VariableError(
                        f"{label}[{i}] = {g} uses {extra}, which are not indeterminates of the "
                        f"program {names}"
                    )
                if not e.is_constant_in_decisions():
                    raise SOSError(f"{label}[{i}] contains decision variables; a set must be fixed")
                if not e.is_scalar:
                    raise SOSError(f"{label}[{i}] must be a scalar polynomial, got shape {e.shape}")
                polys.append(e.constant_part())
            out.append(polys)
        return out[0], out[1]
