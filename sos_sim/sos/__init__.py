"""Sum-of-squares programs compiled to Gram-matrix SDPs, solved through cvxpy (Clarabel by default)."""

from .basis import MonomialBasis, full_basis, newton_basis
from .constraints import SOSConstraint
from .errors import (
    DegreeError,
    EmptyProgramError,
    ForeignVariableError,
    NotAffineError,
    NotSymmetricError,
    SOSError,
)
from .expression import AffineExpr, bmat
from .gram import GramMatrix
from .program import SOSProgram
from .result import SOSResult
from .sets import SemialgebraicSet

__all__ = [
    "AffineExpr",
    "DegreeError",
    "EmptyProgramError",
    "ForeignVariableError",
    "GramMatrix",
    "MonomialBasis",
    "NotAffineError",
    "NotSymmetricError",
    "SOSConstraint",
    "SOSError",
    "SOSProgram",
    "SOSResult",
    "SemialgebraicSet",
    "bmat",
    "full_basis",
    "newton_basis",
]
