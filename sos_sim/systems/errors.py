"""Exceptions of the systems layer; all subclass ``ValueError`` (bad input, not a bug).

Message templates are constants so that tests can match them.
"""

from __future__ import annotations


class SystemsError(ValueError):
    """Base class of every error raised by :mod:`sos_sim.systems`."""


class ExpressionError(SystemsError):
    """An expression text (or sympy object) is outside the certificate grammar."""


class SystemDefinitionError(SystemsError):
    """A :class:`~sos_sim.systems.System` is inconsistent (sizes, names, symbols)."""


class DomainError(SystemsError):
    """A :class:`~sos_sim.systems.Domain` is malformed (bounds, constraints, points)."""


class CompositeError(SystemsError):
    """Two systems cannot be put side by side (sizes, name clashes, embedding)."""


class AbstractionError(SystemsError):
    """A non-polynomial term cannot be enclosed soundly by interval arithmetic."""


# --- message templates -------------------------------------------------------------------
EXPR_REFUSED = (
    "expression {text!r}: {piece} is not allowed; allowed are numbers, the names {names}, "
    "pi, + - * / **, unary + -, parentheses and the functions {functions}"
)
EXPR_UNKNOWN_NAME = "expression {text!r}: unknown name {name!r}; known names are {names}"
EXPR_EXPONENT = (
    "expression {text!r}: exponent {piece} is not allowed; an exponent must be a numeric "
    "constant with absolute value at most {limit} (e.g. 2, -1, 0.5, (1/2))"
)
EXPR_LIMIT = "expression {text!r}: {what} exceeds the limit of {limit}"
UNKNOWN_SYMBOL = "{where} uses {symbols}, which {verb} not among the known names {names}"
DUPLICATE_NAME = "{what}: the name {name!r} is used more than once (as {roles})"
ENCLOSURE_NEEDS_BOUND = (
    "sub-expression {expr} needs a bound on {symbol!r} for interval arithmetic; "
    "add {symbol!r} to the Domain box"
)
