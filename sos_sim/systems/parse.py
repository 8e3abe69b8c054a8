"""Whitelist parser and printer for the certificate expression grammar.

Text is parsed with :func:`ast.parse` and every node is checked against a whitelist before a
sympy object is built from it directly; the text itself is never evaluated.  The printer
:func:`expr_to_str` writes sympy expressions back in the same grammar (floats exactly).

    grammar:  numbers | names | pi | + - * / ** | unary + - | ( )
              | sin cos tan exp log sqrt abs sign tanh (one argument)
"""

from __future__ import annotations

import ast
import keyword
import math
import numbers
from collections.abc import Iterator, Mapping

import sympy as sp
from sympy.printing.str import StrPrinter

from .errors import EXPR_EXPONENT, EXPR_LIMIT, EXPR_REFUSED, EXPR_UNKNOWN_NAME, ExpressionError

MAX_LENGTH = 20000
MAX_DEPTH = 100
MAX_EXPONENT = 64
MAX_LOG2 = 1100  # numeric constants must stay within double range (2**1024, with slack)

FUNCTIONS: dict[str, type] = {
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "exp": sp.exp, "log": sp.log,
    "sqrt": sp.sqrt, "abs": sp.Abs, "sign": sp.sign, "tanh": sp.tanh,
}
RESERVED = frozenset(FUNCTIONS) | {"pi", "Abs"}
_BAD_ATOMS = {sp.S.ComplexInfinity, sp.S.NaN, sp.S.Infinity, sp.S.NegativeInfinity,
              sp.S.ImaginaryUnit}
_GRAMMAR_FUNCS = (sp.sin, sp.cos, sp.tan, sp.exp, sp.log, sp.Abs, sp.sign, sp.tanh)


def real_symbol(name: str) -> sp.Symbol:
    """The one sympy Symbol used for ``name`` throughout sos_sim (real, so |x|' = sign x)."""
    if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
        raise ExpressionError(f"{name!r} is not a valid name (a Python identifier is needed)")
    if name in RESERVED:
        raise ExpressionError(f"{name!r} is reserved (a function of the grammar or pi)")
    return sp.Symbol(name, real=True)


class FreeNames(Mapping):
    """A symbol table that accepts every valid name (for domain constraints, user keys)."""

    def __getitem__(self, name: str) -> sp.Symbol:
        try:
            return real_symbol(name)
        except ExpressionError:
            raise KeyError(name) from None

    def __contains__(self, name: object) -> bool:
        try:
            self[name]
        except KeyError:
            return False
        return True

    def __iter__(self) -> Iterator[str]:
        return iter(())

    def __len__(self) -> int:
        return 0


def _short(text: str, limit: int = 80) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _names(symbols: Mapping) -> str:
    if isinstance(symbols, FreeNames):
        return "(any name)"
    names = sorted(symbols)
    shown = ", ".join(names[:30]) + (", ..." if len(names) > 30 else "")
    return "[" + shown + "]"


def _log2_abs(value: sp.Number) -> float:
    """log2 |value| for a nonzero sympy Rational or Float, without computing large powers."""
    if isinstance(value, sp.Float):
        sign, man, exp, bc = value._mpf_
        return float(exp + bc)
    p, q = value.as_numer_denom()
    return float(int(p).bit_length() - int(q).bit_length())


class _Builder:
    """Walks one parsed tree; holds the text and the symbol table for error messages."""

    def __init__(self, text: str, symbols: Mapping):
        self.text, self.symbols = text, symbols

    def refuse(self, node: ast.AST, why: str | None = None) -> ExpressionError:
        piece = ast.get_source_segment(self.text, node) or ast.unparse(node)
        piece = why or f"{type(node).__name__} {_short(piece, 60)!r}"
        return ExpressionError(EXPR_REFUSED.format(
            text=_short(self.text), piece=piece, names=_names(self.symbols),
            functions=" ".join(FUNCTIONS)))

    def build(self, node: ast.AST, depth: int) -> sp.Expr:
        if depth > MAX_DEPTH:
            raise ExpressionError(EXPR_LIMIT.format(
                text=_short(self.text), what="nesting depth", limit=MAX_DEPTH))
        if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub)):
            return sp.Add(*self._chain(node, (ast.Add, ast.Sub), depth))
        if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Mult, ast.Div)):
            return sp.Mul(*self._chain(node, (ast.Mult, ast.Div), depth))
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            return self._power(node, depth)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            arg = self.build(node.operand, depth + 1)
            return -arg if isinstance(node.op, ast.USub) else arg
        if isinstance(node, ast.Constant):
            return self._number(node)
        if isinstance(node, ast.Name):
            if node.id in self.symbols:
                return self.symbols[node.id]
            if node.id == "pi":
                return sp.pi
            raise ExpressionError(EXPR_UNKNOWN_NAME.format(
                text=_short(self.text), name=node.id, names=_names(self.symbols)))
        if isinstance(node, ast.Call):
            return self._call(node, depth)
        raise self.refuse(node)

    def _chain(self, node: ast.BinOp, ops: tuple, depth: int) -> list[sp.Expr]:
        """Operands of a left-nested chain a + b - c ... (or * /), iteratively: long sums are
        flat, not deep."""
        parts: list[tuple[ast.AST, ast.AST]] = []
        while isinstance(node, ast.BinOp) and isinstance(node.op, ops):
            parts.append((node.op, node.right))
            node = node.left
        out = [self.build(node, depth + 1)]
        for op, right in reversed(parts):
            value = self.build(right, depth + 1)
            if isinstance(op, ast.Sub):
                value = -value
            elif isinstance(op, ast.Div):
                value = sp.Pow(value, -1)
            out.append(value)
        return out

    def _number(self, node: ast.Constant) -> sp.Number:
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.refuse(node, f"the constant {value!r}")
        if isinstance(value, float) and not math.isfinite(value):
            raise self.refuse(node, f"the non-finite number {self._seg(node)} (read as {value})")
        if isinstance(value, int) and value and math.log2(abs(value)) > MAX_LOG2:
            raise self.refuse(node, f"the number {self._seg(node)} (too large)")
        return sp.Integer(value) if isinstance(value, int) else sp.Float(value)

    def _seg(self, node: ast.AST) -> str:
        return _short(ast.get_source_segment(self.text, node) or ast.unparse(node), 40)

    def _const(self, node: ast.AST):
        """Fold an exponent: a number, a signed number, or a quotient of those."""
        if isinstance(node, ast.Constant) and not isinstance(node.value, bool) \
                and isinstance(node.value, (int, float)) and math.isfinite(node.value):
            return sp.Integer(node.value) if isinstance(node.value, int) \
                else sp.Rational(repr(node.value))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            inner = self._const(node.operand)
            return None if inner is None else (-inner if isinstance(node.op, ast.USub) else inner)
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            num, den = self._const(node.left), self._const(node.right)
            if num is None or den is None or den == 0:
                return None
            return num / den
        return None

    def _power(self, node: ast.BinOp, depth: int) -> sp.Expr:
        exponent = self._const(node.right)
        if exponent is None or abs(exponent) > MAX_EXPONENT:
            raise ExpressionError(EXPR_EXPONENT.format(
                text=_short(self.text), piece=repr(self._seg(node.right)), limit=MAX_EXPONENT))
        base = self.build(node.left, depth + 1)
        if isinstance(base, (sp.Rational, sp.Float)) and base != 0 \
                and abs(_log2_abs(base) * float(exponent)) > MAX_LOG2:
            raise self.refuse(node, f"the power {self._seg(node)} (too large a number)")
        result = sp.Pow(base, exponent)
        if result.is_number and not result.is_Rational and result.free_symbols == set():
            size = sp.Abs(result).evalf(15)
            if size.is_finite is not True or size > 2.0 ** 1023:
                raise self.refuse(node, f"the power {self._seg(node)} (outside double range)")
        if isinstance(result, sp.Pow) and result.exp.is_Number and abs(result.exp) > MAX_EXPONENT:
            # nested powers such as (x**8)**16 combine into one exponent above the limit
            raise ExpressionError(EXPR_EXPONENT.format(
                text=_short(self.text), piece=repr(self._seg(node)), limit=MAX_EXPONENT))
        return result

    def _call(self, node: ast.Call, depth: int) -> sp.Expr:
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
            raise self.refuse(node, f"the call {self._seg(node)}")
        if node.keywords or len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise self.refuse(node, f"the call {self._seg(node)} (exactly one plain argument)")
        return FUNCTIONS[node.func.id](self.build(node.args[0], depth + 1))


def _check_value(expr: sp.Expr, text: str) -> sp.Expr:
    bad = [a for a in expr.atoms() if a in _BAD_ATOMS]
    if bad:
        raise ExpressionError(f"expression {_short(text)!r} evaluates to a non-finite or "
                              f"complex value (contains {bad[0]})")
    if expr.is_number:
        value = sp.Abs(expr).evalf(15)
        if not value.is_finite or value > 2.0 ** 1023:
            raise ExpressionError(f"expression {_short(text)!r} is a number outside double range")
    return expr


def check_grammar(expr: sp.Expr, where: str = "expression") -> None:
    """Raise :class:`ExpressionError` unless ``expr`` can be written in the grammar."""
    for node in sp.preorder_traversal(expr):
        if isinstance(node, (sp.Symbol, sp.Number, sp.Add, sp.Mul)) or node in (sp.pi, sp.E):
            continue
        if isinstance(node, sp.Pow):
            exp = node.exp
            if exp.is_Rational and abs(exp) <= MAX_EXPONENT:
                continue
            raise ExpressionError(f"{where}: the power {node} needs a rational constant exponent "
                                  f"of absolute value at most {MAX_EXPONENT} (use sympy.Rational, "
                                  "not a float)")
        elif not isinstance(node, _GRAMMAR_FUNCS):
            raise ExpressionError(f"{where}: {type(node).__name__} in {_short(str(node))!r} is "
                                  f"outside the grammar (allowed functions: {' '.join(FUNCTIONS)})")


def _from_sympy(value, symbols: Mapping) -> sp.Expr:
    if isinstance(value, bool):
        raise ExpressionError(f"{value!r} is not an expression (booleans are refused)")
    if isinstance(value, numbers.Integral):
        return sp.Integer(int(value))
    if isinstance(value, numbers.Real):
        if not math.isfinite(float(value)):
            raise ExpressionError(f"the number {value!r} is not finite")
        return sp.Float(float(value))
    if not isinstance(value, sp.Expr):
        raise ExpressionError(f"expected an expression text, a sympy expression or a number, "
                              f"got {type(value).__name__}")
    text = str(value)
    table = {}
    for sym in value.free_symbols:
        if sym.name not in symbols:
            raise ExpressionError(EXPR_UNKNOWN_NAME.format(
                text=_short(text), name=sym.name, names=_names(symbols)))
        table[sym] = symbols[sym.name]
    check_grammar(value, f"expression {_short(text)!r}")
    return _check_value(value.xreplace(table), text)


def parse_expression(text: str | sp.Expr | float, symbols: Mapping[str, sp.Symbol]) -> sp.Expr:
    """Parse ``text`` in the certificate grammar, the names taken from ``symbols``.

    A sympy expression or a number is accepted as well: its free symbols must be names in
    ``symbols`` (they are replaced by the table's symbols, matched by name).
    """
    if not isinstance(text, str):
        return _from_sympy(text, symbols)
    if len(text) > MAX_LENGTH:
        raise ExpressionError(EXPR_LIMIT.format(text=_short(text), what=f"length {len(text)}",
                                                limit=MAX_LENGTH))
    depth = 0
    for char in text:
        depth += (char == "(") - (char == ")")
        if depth > MAX_DEPTH:
            raise ExpressionError(EXPR_LIMIT.format(
                text=_short(text), what="parenthesis nesting", limit=MAX_DEPTH))
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"expression {_short(text)!r} is not valid syntax: {exc.msg}") \
            from None
    except (RecursionError, MemoryError, ValueError) as exc:
        raise ExpressionError(f"expression {_short(text)!r} cannot be read "
                              f"({type(exc).__name__}: too deeply nested or malformed)") from None
    expr = _Builder(text.strip(), symbols).build(tree.body, 0)
    return _check_value(expr, text)


class _GrammarPrinter(StrPrinter):
    """sympy's str printer, adjusted so that the output is in the grammar and floats are
    written with full (round-trip) precision."""

    def _print_Float(self, expr: sp.Float) -> str:
        return repr(float(expr))

    def _print_Abs(self, expr: sp.Abs) -> str:
        return f"abs({self._print(expr.args[0])})"

    def _print_Exp1(self, expr) -> str:
        return "exp(1)"


def expr_to_str(expr: sp.Expr) -> str:
    """Text of ``expr`` in the certificate grammar (parseable by :func:`parse_expression`)."""
    return _GrammarPrinter().doprint(expr)
