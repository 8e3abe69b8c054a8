"""Errors raised by the polynomial layer; all are ValueErrors so callers can catch them together."""


class PolynomialError(ValueError):
    """Base class of the polynomial layer's errors."""


class NotPolynomialError(PolynomialError):
    """An expression is not a polynomial in the declared variables."""


class VariableError(PolynomialError):
    """A variable is unknown, duplicated or not declared."""


class ShapeError(PolynomialError):
    """Operands have incompatible matrix shapes."""
