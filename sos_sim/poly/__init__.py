"""Sparse numeric polynomials and polynomial matrices (exponent matrix + coefficient tensor)."""

from .errors import NotPolynomialError, PolynomialError, ShapeError, VariableError
from .monomials import monomials_up_to
from .polynomial import Polynomial, PolynomialMatrix, format_polynomial
from .sympy_bridge import from_sympy, to_sympy

__all__ = [
    "NotPolynomialError",
    "Polynomial",
    "PolynomialError",
    "PolynomialMatrix",
    "ShapeError",
    "VariableError",
    "format_polynomial",
    "from_sympy",
    "monomials_up_to",
    "to_sympy",
]
