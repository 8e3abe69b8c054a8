"""Whitelist parser, numpy evaluator and symbolic derivative for the certificate grammar.

    grammar:  expr   := term (('+' | '-') term)*
              term   := factor (('*' | '/') factor)*
              factor := ('+' | '-') factor | power          (-x**2 is -(x**2), as in Python)
              power  := atom ['**' factor]                  (the exponent must fold to a constant)
              atom   := NUMBER | NAME | FUNC '(' expr ')' | '(' expr ')'
              FUNC   := sin cos tan exp log sqrt abs sign tanh;  the constant pi is also known

The text is tokenised by hand and parsed by recursive descent into a small immutable AST of its
own; nothing is ever passed to ``eval``/``exec``/sympy.  Limits: 20 000 characters, nesting depth
100, |exponent| <= 64, finite constants.  Sums and products are n-ary (flat), so long sums do not
make deep trees.  Constant sub-expressions are folded, which is how parameters disappear.
The AST and its simplifying constructors are in :mod:`.nodes`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Collection, Mapping, Sequence

import numpy as np

from .errors import CertificateExpressionError, short
from .nodes import (CONSTANTS, FUNCTIONS, MAX_EXPONENT, ONE, RESERVED, ZERO, Add, Call, Div,
                    Mul, Neg, Node, Num, Pow, Sub, Var, add, call, div, free_names,
                    is_valid_name, mul, neg, power, sub, to_text, _num)

__all__ = ["MAX_LENGTH", "MAX_DEPTH", "MAX_EXPONENT", "FUNCTIONS", "RESERVED", "Node", "Num",
           "Var", "Neg", "Add", "Sub", "Mul", "Div", "Pow", "Call", "parse_expression",
           "evaluate", "evaluate_many", "differentiate", "free_names", "to_text",
           "is_valid_name"]

MAX_LENGTH = 20000
MAX_DEPTH = 100

# --- tokenizer and parser -----------------------------------------------------------------
_TOKEN = re.compile(r"\s*(?:(?P<num>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?)"
                    r"|(?P<name>[^\W\d]\w*)|(?P<op>\*\*|[-+*/()]))")


class _Parser:
    """Recursive descent over a token list; ``text`` and ``pos`` are kept for messages."""

    def __init__(self, text: str, names: Collection[str], constants: Mapping[str, float]):
        self.text, self.names, self.constants = text, names, constants
        self.tokens: list[tuple[str, str, int]] = []
        pos = 0
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if m is None or m.lastgroup is None:
                if text[pos:].strip() == "":
                    break
                bad = text[pos:].lstrip()
                raise self.error(f"the character {bad[0]!r} is not allowed",
                                 len(text) - len(bad))
            self.tokens.append((m.lastgroup, m.group(m.lastgroup), m.start(m.lastgroup)))
            pos = m.end()
        self.tokens.append(("end", "", len(text)))
        self.i = 0

    def error(self, what: str, pos: int | None = None) -> CertificateExpressionError:
        pos = self.tokens[self.i][2] if pos is None else pos
        return CertificateExpressionError(f"expression {short(self.text)}: {what} (at position {pos})")

    def peek(self) -> tuple[str, str, int]:
        return self.tokens[self.i]

    def take(self, value: str | None = None) -> tuple[str, str, int]:
        tok = self.tokens[self.i]
        if value is not None and tok[1] != value:
            raise self.error(f"expected {value!r}, found {self.found(tok)}")
        self.i += 1
        return tok

    @staticmethod
    def found(tok: tuple[str, str, int]) -> str:
        return "end of text" if tok[0] == "end" else repr(tok[1])

    def parse(self) -> Node:
        try:
            node = self.expr(0)
        except CertificateExpressionError as exc:
            if str(exc).startswith("expression "):
                raise
            raise self.error(str(exc)) from None  # from a smart constructor: add the text
        if self.peek()[0] != "end":
            raise self.error(f"unexpected {self.found(self.peek())}")
        return node

    def expr(self, depth: int) -> Node:
        if depth > MAX_DEPTH:
            raise self.error(f"nesting deeper than {MAX_DEPTH}")
        terms, minus = [self.term(depth)], []
        while self.peek()[1] in ("+", "-"):
            (minus if self.take()[1] == "-" else terms).append(self.term(depth))
        pos = add(*terms)
        return sub(pos, add(*minus)) if minus else pos

    def term(self, depth: int) -> Node:
        factors, divisors = [self.factor(depth)], []
        while self.peek()[1] in ("*", "/"):
            (divisors if self.take()[1] == "/" else factors).append(self.factor(depth))
        num = mul(*factors)
        return div(num, mul(*divisors)) if divisors else num

    def factor(self, depth: int) -> Node:
        if self.peek()[1] in ("+", "-"):
            if depth >= MAX_DEPTH:
                raise self.error(f"nesting deeper than {MAX_DEPTH}")
            sign = self.take()[1]
            arg = self.factor(depth + 1)
            return neg(arg) if sign == "-" else arg
        return self.power(depth)

    def power(self, depth: int) -> Node:
        base = self.atom(depth)
        if self.peek()[1] != "**":
            return base
        pos = self.take()[2]
        if depth >= MAX_DEPTH:
            raise self.error(f"nesting deeper than {MAX_DEPTH}")
        exponent = self.factor(depth + 1)
        if not isinstance(exponent, Num):
            raise self.error("an exponent must be a numeric constant (e.g. 2, -1, (1/2))", pos)
        try:
            return power(base, exponent.value)
        except CertificateExpressionError as exc:
            raise self.error(str(exc), pos) from None

    def atom(self, depth: int) -> Node:
        kind, value, pos = self.take()
        if kind == "num":
            number = float(value)
            if not math.isfinite(number):
                raise self.error(f"the number {short(value, 40)} is outside double range", pos)
            return Num(number)
        if value == "(":
            node = self.expr(depth + 1)
            self.take(")")
            return node
        if kind != "name":
            raise self.error(f"unexpected {self.found((kind, value, pos))}", pos)
        if value in FUNCTIONS:
            if self.peek()[1] != "(":
                raise self.error(f"the function {value!r} must be called with one argument", pos)
            self.take("(")
            arg = self.expr(depth + 1)
            if self.peek()[1] != ")":
                raise self.error(f"{value}(...) takes one argument; found {self.found(self.peek())}")
            self.take(")")
            try:
                return call(value, arg)
            except CertificateExpressionError as exc:
                raise self.error(str(exc), pos) from None
        if self.peek()[1] == "(":
            raise self.error(f"{value!r} is not a function; allowed: {' '.join(FUNCTIONS)}", pos)
        if value in self.constants:
            return _num(self.constants[value], value)
        if value in CONSTANTS and value not in self.names:
            return Num(CONSTANTS[value])
        if value in self.names:
            return Var(value)
        known = sorted(set(self.names) | set(self.constants))
        shown = ", ".join(known[:30]) + (", ..." if len(known) > 30 else "")
        raise self.error(f"unknown name {short(value, 40)!r}; known names are [{shown}]", pos)


def parse_expression(text: str, names: Collection[str],
                     constants: Mapping[str, float] | None = None) -> Node:
    """Parse ``text``: ``names`` become :class:`Var`, ``constants`` (parameters) are folded in."""
    if not isinstance(text, str):
        raise CertificateExpressionError(f"an expression must be a string, found {short(text)}")
    if len(text) > MAX_LENGTH:
        raise CertificateExpressionError(
            f"expression {short(text)}: length {len(text)} exceeds the limit of {MAX_LENGTH}")
    return _Parser(text, names, constants or {}).parse()


# --- evaluation ---------------------------------------------------------------------------
_NUMPY = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "exp": np.exp, "log": np.log,
          "sqrt": np.sqrt, "abs": np.abs, "sign": np.sign, "tanh": np.tanh}


def _eval(node: Node, env: Mapping[str, np.ndarray], memo: dict[int, np.ndarray]):
    key = id(node)
    hit = memo.get(key)
    if hit is not None:
        return hit
    if isinstance(node, Num):
        out = np.float64(node.value)
    elif isinstance(node, Var):
        out = env[node.name]
    elif isinstance(node, Neg):
        out = -_eval(node.arg, env, memo)
    elif isinstance(node, Add):
        out = _eval(node.terms[0], env, memo)
        for t in node.terms[1:]:
            out = out + _eval(t, env, memo)
    elif isinstance(node, Mul):
        out = _eval(node.factors[0], env, memo)
        for f in node.factors[1:]:
            out = out * _eval(f, env, memo)
    elif isinstance(node, Sub):
        out = _eval(node.left, env, memo) - _eval(node.right, env, memo)
    elif isinstance(node, Div):
        out = _eval(node.left, env, memo) / _eval(node.right, env, memo)
    elif isinstance(node, Pow):
        base = _eval(node.base, env, memo)
        out = base * base if node.exponent == 2 else np.power(base, node.exponent)
    elif isinstance(node, Call):
        out = _NUMPY[node.func](_eval(node.arg, env, memo))
    else:
        raise TypeError(f"not an expression node: {node!r}")
    memo[key] = out
    return out


def evaluate_many(nodes: Sequence[Node], env: Mapping[str, np.ndarray]) -> list[np.ndarray]:
    """Evaluate several expressions at once, sharing common sub-trees (memoised by identity).

    ``env`` maps every name used to an array (all of one shape, or scalars); the results
    broadcast against them (a constant gives a 0-d array).  Invalid operations give nan/inf
    silently: callers check ``np.isfinite``.
    """
    memo: dict[int, np.ndarray] = {}
    with np.errstate(all="ignore"):
        return [np.asarray(_eval(n, env, memo), dtype=float) for n in nodes]


def evaluate(node: Node, env: Mapping[str, np.ndarray]) -> np.ndarray:
    """Vectorised value of ``node`` with names from ``env`` (see :func:`evaluate_many`)."""
    return evaluate_many([node], env)[0]


# --- symbolic derivative ------------------------------------------------------------------
def differentiate(node: Node, name: str) -> Node:
    """d node / d name, simplified (0 and 1 factors dropped, constants folded).

    d|u| = sign(u) u' and d sign(u) = 0 hold almost everywhere (not at u = 0).
    """
    return _diff(node, name, {})


def _diff(node: Node, name: str, memo: dict[int, Node]) -> Node:
    key = id(node)
    if key in memo:
        return memo[key]
    d = lambda n: _diff(n, name, memo)  # noqa: E731
    if isinstance(node, Num):
        out: Node = ZERO
    elif isinstance(node, Var):
        out = ONE if node.name == name else ZERO
    elif isinstance(node, Neg):
        out = neg(d(node.arg))
    elif isinstance(node, Add):
        out = add(*(d(t) for t in node.terms))
    elif isinstance(node, Sub):
        out = sub(d(node.left), d(node.right))
    elif isinstance(node, Mul):
        fs = node.factors
        out = add(*(mul(*fs[:i], df, *fs[i + 1:]) for i, f in enumerate(fs)
                    if (df := d(f)) != ZERO))
    elif isinstance(node, Div):
        da, db = d(node.left), d(node.right)
        out = sub(div(da, node.right), div(mul(node.left, db), power(node.right, 2)))
    elif isinstance(node, Pow):
        k = node.exponent
        out = mul(Num(float(k)), power(node.base, k - 1, math.inf), d(node.base))
    elif isinstance(node, Call):
        out = mul(_outer(node), d(node.arg)) if d(node.arg) != ZERO else ZERO
    else:
        raise TypeError(f"not an expression node: {node!r}")
    memo[key] = out
    return out


def _outer(node: Call) -> Node:
    """Derivative of the function of ``node`` at its argument (the chain rule's outer part)."""
    u, f = node.arg, node.func
    if f == "sin":
        return call("cos", u)
    if f == "cos":
        return neg(call("sin", u))
    if f == "tan":
        return add(ONE, power(node, 2))
    if f == "exp":
        return node
    if f == "log":
        return div(ONE, u)
    if f == "sqrt":
        return div(Num(0.5), node)
    if f == "abs":
        return call("sign", u)
    if f == "sign":
        return ZERO
    if f == "tanh":
        return sub(ONE, power(node, 2))
    raise TypeError(f"unknown function {f!r}")
