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
"""

from __future__ import annotations

import math
import re
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Union

import numpy as np

from .errors import CertificateExpressionError, short

MAX_LENGTH = 20000
MAX_DEPTH = 100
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
    for f in factors:
        for u in (f.factors if isinstance(f, Mul) else (f,)):
            if isinstance(u, Num):
                const *= u.value
            elif isinstance(u, Neg):
                const, u = -const, u.arg
                flat.extend(u.factors if isinstance(u, Mul) else (u,))
            else:
                flat.append(u)
    const = _num(const, "of a product").value
    if const == 0.0 or not flat:
        return Num(const)
    out = flat[0] if len(flat) == 1 else Mul(tuple(flat))
    if const == 1.0:
        return out
    return neg(out) if const == -1.0 else Mul((Num(const), *flat))


def div(a: Node, b: Node) -> Node:
    if isinstance(b, Num):
        if b.value == 0.0:
            raise CertificateExpressionError("division by the constant 0")
        return a if b.value == 1.0 else mul(a, _num(1.0 / b.value, f"1/{b.value!r}"))
    return ZERO if a == ZERO else Div(a, b)


def power(base: Node, exponent: float) -> Node:
    if not math.isfinite(exponent) or abs(exponent) > MAX_EXPONENT:
        raise CertificateExpressionError(
            f"the exponent {short(exponent)} is not allowed; |exponent| must be at most {MAX_EXPONENT}")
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
        return "the end of the text" if tok[0] == "end" else repr(tok[1])

    def parse(self) -> Node:
        node = self.expr(0)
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
        out = mul(Num(float(k)), power(node.base, k - 1), d(node.base))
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


# --- helpers ------------------------------------------------------------------------------
def free_names(node: Node) -> frozenset[str]:
    """The variable names ``node`` depends on."""
    out: set[str] = set()
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, Var):
            out.add(n.name)
        elif isinstance(n, (Neg, Call)):
            stack.append(n.arg)
        elif isinstance(n, Pow):
            stack.append(n.base)
        elif isinstance(n, (Sub, Div)):
            stack.extend((n.left, n.right))
        elif isinstance(n, Add):
            stack.extend(n.terms)
        elif isinstance(n, Mul):
            stack.extend(n.factors)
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
