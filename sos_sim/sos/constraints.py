"""Records of the constraints of an SOS program (what was asked, which blocks prove it)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .basis import MonomialBasis
from .expression import AffineExpr


@dataclass
class LinearConstraint:
    """``expr >= 0`` (elementwise) or ``expr == 0`` (coefficientwise), from ``>=``/``<=``."""

    expr: AffineExpr
    sense: str  # "ge" or "eq"

    def __bool__(self):
        raise TypeError(
            "a constraint has no truth value (so '0 <= t <= 1' is refused: it would keep only "
            "'t <= 1'); add each side with prog.add(...) separately"
        )


@dataclass
class PSDBlock:
    """A positive semidefinite ``k × k`` decision matrix stored as its upper triangle."""

    name: str
    start: int  # first decision column (column 0 is the constant)
    k: int
    basis: MonomialBasis | None = None

    @property
    def n_cols(self) -> int:
        return self.k * (self.k + 1) // 2

    @property
    def columns(self) -> np.ndarray:
        return np.arange(self.start, self.start + self.n_cols)


@dataclass
class FreeBlock:
    """Unconstrained decision columns (scalars, symmetric matrices, polynomial coefficients)."""

    name: str
    start: int
    n_cols: int
    expr: AffineExpr | None = None
    symmetric_size: int | None = None  # n when the block is the upper triangle of an n × n matrix


@dataclass
class SOSConstraint:
    """``M`` (scalar or matrix) is SOS, on ``K`` if given: ``M = σ0 + Σ σ_i g_i + Σ Λ_j h_j``."""

    name: str
    expr: AffineExpr
    gram: PSDBlock  # σ0
    multipliers: list[tuple[object, PSDBlock]] = field(default_factory=list)
    equality_multipliers: list[tuple[object, AffineExpr]] = field(default_factory=list)
    rows: slice = field(default_factory=lambda: slice(0, 0))  # rows of the program's equality system
    is_matrix: bool = False

    @property
    def basis(self) -> MonomialBasis:
        return self.gram.basis
