"""Errors of the SOS layer: misuse is a ValueError subclass, solver trouble a RuntimeError."""


class SOSError(ValueError):
    """Base class of modelling errors in an SOS program."""


class DegreeError(SOSError):
    """A degree makes the constraint impossible (odd-degree SOS, negative multiplier degree)."""


class NotSymmetricError(SOSError):
    """A matrix that must be symmetric is not."""


class NotAffineError(SOSError):
    """An expression would be non-linear in the decision variables."""


class EmptyProgramError(SOSError):
    """A program with no constraints and no objective was solved."""


class ForeignVariableError(SOSError):
    """A decision variable of another program was used."""


MSG_NOT_AFFINE = (
    "product of two expressions that both contain decision variables is not affine in them; "
    "fix one factor to numbers (e.g. by bisection) or introduce a new variable"
)
