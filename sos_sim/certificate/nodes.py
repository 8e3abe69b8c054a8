"""The expression AST of the certificate grammar: immutable nodes and simplifying constructors.

    Num(value)  Var(name)  Neg(arg)  Add(terms)  Sub(left, right)  Mul(factors)  Div(left, right)
    Pow(base, exponent: int | float)  Call(func, arg)

Sums and products are n-ary (flat), so long sums do not make deep trees.  The constructors
``neg add sub mul div power call`` fold constants and drop 0 and 1; the parser and the
derivative both build through them.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Union

import numpy as np

from .errors import CertificateExpressionError

MAX_EXPONENT = 64
FUNCTIONS = ("sin", "cos", "tan", "exp", "log", "sqrt", "abs", "sign", "tanh")
CONSTANTS = {"pi": math.pi}
RESERVED = frozenset(FUNCTIONS) | frozenset(CONSTANTS)
NAME_RE = re.compile(r"[^\W\d]\w*")

# --- the AST ------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Num:
    value: float


@dataclass(frozen=True, slots=True)
class Var:
    name: str


@dataclass(frozen=True, slots=True)
class Neg:
    arg: "Node"


@dataclass(frozen=True, slots=True)
class Add:
    terms: tuple["Node", ...]


@dataclass(frozen=True, slots=True)
class Sub:
    left: "Node"
    right: "Node"


@dataclass(frozen=True, slots=True)
class Mul:
    factors: tuple["Node", ...]


@dataclass(frozen=True, slots=True)
class Div:
    left: "Node"
    right: "Node"


@dataclass(frozen=True, slots=True)
class Pow:
    base: "Node"
    exponent: int | float


@dataclass(frozen=True, slots=True)
class Call:
    func: str
    arg: "Node"


Node = Union[Num, Var, Neg, Add, Sub, Mul, Div, Pow, Call]
ZERO, ONE = Num(0.0), Num(1.0)


# --- smart constructors: fold constants, drop 0 and 1 -------------------------------------
def _num(value: float, what: str) -> Num:
    if not math.isfinite(value):
        raise CertificateExpressionError(f"the constant {what} is not a finite number")
    return Num(float(value) + 0.0)  # + 0.0 turns -0.0 into 0.0


def neg(a: Node) -> Node:
    if isinstance(a, Num):
        return Num(-a.value + 0.0)
    return a.arg if isinstance(a, Neg) else Neg(a)


def add(*terms: Node) -> Node:
    flat: list[Node] = []
    const = 0.0
    for t in terms:
        for u in (t.terms if isinstance(t, Add) else (t,)):
            if isinstance(u, Num):
                const += u.value
            else:
                flat.append(u)
    if const != 0.0 or not flat:
        flat.append(_num(const, "of a sum"))
    return flat[0] if len(flat) == 1 else Add(tuple(flat))


def sub(a: Node, b: Node) -> Node:
    if isinstance(b, Num) and isinstance(a, Num):
        return _num(a.value - b.value, "of a difference")
    if b == ZERO:
        return a
    return neg(b) if a == ZERO else Sub(a, b)


def mul(*factors: Node) -> Node:
    flat: list[Node] = []
    const = 1.0
    stack = list(reversed(factors))
    while stack:
        u = stack.pop()
        if isinstance(u, Mul):
            stack.extend(reversed(u.factors))
        elif isinstance(u, Neg):
            const = -const
            stack.append(u.arg)
        elif isinstance(u, Num):
            const *= u.value
        else:
            flat.append(u)
    const = _num(const, "of a product").value
    if const == 0.0 or not flat:
        return Num(const + 0.0)
    out = flat[0] if len(flat) == 1 else Mul(tuple(flat))
    if const == 1.0:
        return out
    return neg(out) if const == -1.0 else Mul((Num(const), *flat))


def div(a: Node, b: Node) -> Node:
    if isinstance(b, Num):
        if b.value == 0.0:
            raise CertificateExpressionError("division by the constant 0")
        if b.value == 1.0:
            return a
        if isinstance(a, Num):
            return _num(a.value / b.value, f"{a.value!r}/{b.value!r}")
    return ZERO if a == ZERO else Div(a, b)


def power(base: Node, exponent: float, limit: float = MAX_EXPONENT) -> Node:
    """base**exponent; the parser's limit on |exponent| is relaxed for derivatives (k - 1)."""
    if not math.isfinite(exponent) or abs(exponent) > limit:
        raise CertificateExpressionError(
            f"the exponent {exponent:g} is not allowed; |exponent| must be at most {limit:g}")
    k: int | float = int(exponent) if float(exponent).is_integer() else float(exponent)
    if k == 0:
        return ONE
    if k == 1:
        return base
    if isinstance(base, Num):
        try:
            value = base.value ** k
        except (OverflowError, ZeroDivisionError):
            raise CertificateExpressionError(
                f"the constant {base.value!r}**{k!r} is outside double range") from None
        if isinstance(value, complex):
            raise CertificateExpressionError(f"the constant {base.value!r}**{k!r} is not real")
        return _num(value, f"{base.value!r}**{k!r}")
    return Pow(base, k)


_MATH = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "exp": math.exp, "log": math.log,
         "sqrt": math.sqrt, "abs": abs, "sign": lambda v: float(np.sign(v)), "tanh": math.tanh}


def call(func: str, arg: Node) -> Node:
    if func not in _MATH:
        raise CertificateExpressionError(f"unknown function {func!r}; allowed: {' '.join(FUNCTIONS)}")
    if isinstance(arg, Num):
        try:
            return _num(_MATH[func](arg.value), f"{func}({arg.value!r})")
        except (ValueError, OverflowError):
            raise CertificateExpressionError(
                f"the constant {func}({arg.value!r}) is undefined or outside double range") from None
    return Call(func, arg)


# --- helpers ------------------------------------------------------------------------------
def children(node: Node) -> tuple[Node, ...]:
    """The direct sub-expressions of ``node`` (empty for numbers and names)."""
    if isinstance(node, (Neg, Call)):
        return (node.arg,)
    if isinstance(node, Pow):
        return (node.base,)
    if isinstance(node, (Sub, Div)):
        return (node.left, node.right)
    if isinstance(node, Add):
        return node.terms
    if isinstance(node, Mul):
        return node.factors
    return ()


def one_sided(node: Node, name: str, side: float) -> Node:
    """``node`` on the hyperplane name = 0, reached from the side where sign(name) = ``side``.

    Comparing the two sides (±1) tells whether a sign(name) in the expression makes it jump
    there (5·sign(x) does, x²·sign(x) does not).  Built with the plain constructors: nothing is
    folded, so the constants stay exact."""
    if isinstance(node, Var):
        return Num(0.0) if node.name == name else node
    if isinstance(node, Call) and isinstance(node.arg, Var) and node.arg.name == name \
            and node.func in ("sign", "abs"):
        return Num(side if node.func == "sign" else 0.0)
    if isinstance(node, Num):
        return node
    if isinstance(node, Neg):
        return Neg(one_sided(node.arg, name, side))
    if isinstance(node, Call):
        return Call(node.func, one_sided(node.arg, name, side))
    if isinstance(node, Pow):
        return Pow(one_sided(node.base, name, side), node.exponent)
    if isinstance(node, Add):
        return Add(tuple(one_sided(t, name, side) for t in node.terms))
    if isinstance(node, Mul):
        return Mul(tuple(one_sided(t, name, side) for t in node.factors))
    return type(node)(one_sided(node.left, name, side), one_sided(node.right, name, side))


def sign_arguments(node: Node) -> set[Node]:
    """The arguments of every sign(...) in ``node`` that depend on a name."""
    out, stack = set(), [node]
    while stack:
        n = stack.pop()
        if isinstance(n, Call) and n.func == "sign" and free_names(n.arg):
            out.add(n.arg)
        stack.extend(children(n))
    return out


def free_names(node: Node) -> frozenset[str]:
    """The variable names ``node`` depends on."""
    out: set[str] = set()
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, Var):
            out.add(n.name)
        else:
            stack.extend(children(n))
    return frozenset(out)


def to_text(node: Node) -> str:
    """Text of ``node`` in the grammar (floats with full precision; parses back to the same value)."""
    if isinstance(node, Num):
        return repr(node.value) if node.value >= 0 else f"({node.value!r})"
    if isinstance(node, Var):
        return node.name
    if isinstance(node, Neg):
        return f"(-{to_text(node.arg)})"
    if isinstance(node, Add):
        return "(" + " + ".join(to_text(t) for t in node.terms) + ")"
    if isinstance(node, Sub):
        return f"({to_text(node.left)} - {to_text(node.right)})"
    if isinstance(node, Mul):
        return "(" + "*".join(to_text(f) for f in node.factors) + ")"
    if isinstance(node, Div):
        return f"({to_text(node.left)}/{to_text(node.right)})"
    if isinstance(node, Pow):
        return f"({to_text(node.base)}**{node.exponent!r})" if node.exponent >= 0 \
            else f"({to_text(node.base)}**({node.exponent!r}))"
    if isinstance(node, Call):
        return f"{node.func}({to_text(node.arg)})"
    raise TypeError(f"not an expression node: {node!r}")


def is_valid_name(name: object) -> bool:
    """A name the grammar can spell: an identifier that is not a function or ``pi``."""
    return isinstance(name, str) and NAME_RE.fullmatch(name) is not None and name not in RESERVED
