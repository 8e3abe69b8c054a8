"""Systems layer: systems, domains, the composite system of Theorem 1, exact sin/cos lifting
and sound interval abstraction of non-polynomial terms (pure sympy/numpy/mpmath)."""

from .composite import Composite, composite, rename_clashes
from .domain import Domain
from .errors import (AbstractionError, CompositeError, DomainError, ExpressionError,
                     SystemDefinitionError, SystemsError)
from .intervals import IntervalAbstraction, abstract_nonpolynomial, enclose
from .lifting import TrigLift, lift_trig
from .parse import FreeNames, check_grammar, expr_to_str, parse_expression, real_symbol
from .system import System, jacobian

__all__ = [
    "jacobian",
    "AbstractionError", "Composite", "CompositeError", "Domain", "DomainError",
    "ExpressionError", "FreeNames", "IntervalAbstraction", "System", "SystemDefinitionError",
    "SystemsError", "TrigLift", "abstract_nonpolynomial", "check_grammar", "composite",
    "enclose", "expr_to_str", "lift_trig", "parse_expression", "real_symbol", "rename_clashes",
]
