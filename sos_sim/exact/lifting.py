"""Certificate expressions as exact polynomials in lifted variables (sin/cos of a name become variables).

    x, sin(th), cos(th), ...  -> variables named by their certificate text ("x", "sin(th)", "cos(th)")
    d/dth P = dP/dth + cos(th) dP/dsin(th) - sin(th) dP/dcos(th)          (exact chain rule)

An expression that is not a polynomial in these variables (abs, sign, exp, a non-constant
division, ...) raises :class:`NotPolynomial`; the caller then encloses it with intervals.
Derivatives of such expressions are taken by :func:`derivative_node`, which never folds float
constants (folding would round them), so an interval enclosure of the result is sound.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from ..certificate import Add, Call, Div, Mul, Neg, Node, Num, Pow, Sub, Var
from ..certificate.nodes import children, free_names, one_sided, sign_arguments
from .polynomial import ExactPolynomial
from .rational import rational


class NotPolynomial(ValueError):
    """The expression is not a polynomial in the lifted variables."""


def sin_name(name: str) -> str:
    return f"sin({name})"


def cos_name(name: str) -> str:
    return f"cos({name})"


def trig_arguments(nodes: Iterable[Node]) -> set[str]:
    """Names ``v`` that occur as ``sin(v)`` or ``cos(v)`` in the trees."""
    out: set[str] = set()
    stack = list(nodes)
    while stack:
        node = stack.pop()
        if isinstance(node, Call) and node.func in ("sin", "cos") and isinstance(node.arg, Var):
            out.add(node.arg.name)
        stack.extend(children(node))
    return out


class LiftedRing:
    """The variables of the exact checker and conversions into its polynomials."""

    def __init__(self, names: Sequence[str], trig: Iterable[str], parameters: Sequence[str] = ()):
        self.base = tuple(names)
        self.trig = tuple(sorted(set(trig)))
        unknown = [t for t in self.trig if t not in self.base]
        if unknown:
            raise ValueError(f"sin/cos of {unknown}, which are not states, inputs or disturbances")
        self.parameters = tuple(parameters)
        self.variables = (self.base + tuple(v for t in self.trig for v in (sin_name(t), cos_name(t)))
                          + self.parameters)

    def with_parameters(self, parameters: Sequence[str]) -> "LiftedRing":
        return LiftedRing(self.base, self.trig, parameters)

    def zero(self) -> ExactPolynomial:
        return ExactPolynomial.zero(self.variables)

    def constant(self, value) -> ExactPolynomial:
        return ExactPolynomial.constant(rational(value), self.variables)

    def variable(self, name: str) -> ExactPolynomial:
        return ExactPolynomial.variable(name, self.variables)

    def polynomial(self, node: Node) -> ExactPolynomial:
        """The exact polynomial of ``node`` (floats taken at their exact binary value)."""
        if isinstance(node, Num):
            return self.constant(node.value)
        if isinstance(node, Var):
            if node.name not in self.variables:
                raise NotPolynomial(f"unknown name {node.name!r}")
            return self.variable(node.name)
        if isinstance(node, Neg):
            return -self.polynomial(node.arg)
        if isinstance(node, Add):
            out = self.zero()
            for t in node.terms:
                out = out + self.polynomial(t)
            return out
        if isinstance(node, Sub):
            return self.polynomial(node.left) - self.polynomial(node.right)
        if isinstance(node, Mul):
            out = self.constant(1)
            for f in node.factors:
                out = out * self.polynomial(f)
            return out
        if isinstance(node, Div):
            den = self.polynomial(node.right)
            if not den.is_constant() or den.is_zero:
                raise NotPolynomial("division by a non-constant expression")
            return self.polynomial(node.left) * (1 / den.constant_term())
        if isinstance(node, Pow):
            k = node.exponent
            if float(k) != int(k) or int(k) < 0:
                raise NotPolynomial(f"power {k!r} is not a non-negative integer")
            return self.polynomial(node.base) ** int(k)
        if isinstance(node, Call):
            if node.func in ("sin", "cos") and isinstance(node.arg, Var) \
                    and node.arg.name in self.trig:
                name = sin_name(node.arg.name) if node.func == "sin" else cos_name(node.arg.name)
                return self.variable(name)
            raise NotPolynomial(f"{node.func}(...) is not lifted")
        raise TypeError(f"not an expression node: {node!r}")

    def derivative(self, P: ExactPolynomial, name: str) -> ExactPolynomial:
        """d P / d name for a base name, through sin(name) and cos(name) when lifted."""
        out = P.derivative(name)
        if name in self.trig:
            s, c = sin_name(name), cos_name(name)
            out = out + self.variable(c) * P.derivative(s) - self.variable(s) * P.derivative(c)
        return out

    def circle_relations(self) -> list[tuple[str, str]]:
        return [(sin_name(t), cos_name(t)) for t in self.trig]

    def reduce(self, P: ExactPolynomial) -> ExactPolynomial:
        """Normal form modulo sin² + cos² = 1 for every lifted name."""
        for s, c in self.circle_relations():
            P = P.reduce_circle(s, c)
        return P


def _outer(node: Call) -> Node:
    """d f(u) / du at u = node.arg, built without folding constants."""
    u = node.arg
    f = node.func
    if f == "sin":
        return Call("cos", u)
    if f == "cos":
        return Neg(Call("sin", u))
    if f == "tan":
        return Add((Num(1.0), Pow(Call("tan", u), 2)))
    if f == "exp":
        return Call("exp", u)
    if f == "log":
        return Div(Num(1.0), u)
    if f == "sqrt":
        return Div(Num(1.0), Mul((Num(2.0), Call("sqrt", u))))
    if f == "abs":
        return Call("sign", u)
    if f == "sign":
        return Num(0.0)
    if f == "tanh":
        return Sub(Num(1.0), Pow(Call("tanh", u), 2))
    raise NotPolynomial(f"no derivative rule for {f}")


def derivative_node(node: Node, name: str) -> Node:
    """d node / d name as a tree whose constants are the exact ones (nothing is folded).

    d|u| = sign(u) u' and d sign(u) = 0 hold except where u = 0 (a null set; M is only needed
    almost everywhere because it is continuous wherever the certificate is used).
    """
    if not depends_on(node, name):
        return Num(0.0)
    if isinstance(node, Var):
        return Num(1.0)
    if isinstance(node, Neg):
        return Neg(derivative_node(node.arg, name))
    if isinstance(node, Add):
        return Add(tuple(derivative_node(t, name) for t in node.terms if depends_on(t, name)))
    if isinstance(node, Sub):
        return Sub(derivative_node(node.left, name), derivative_node(node.right, name))
    if isinstance(node, Mul):
        fs = node.factors
        return Add(tuple(Mul(fs[:i] + (derivative_node(f, name),) + fs[i + 1:])
                         for i, f in enumerate(fs) if depends_on(f, name)))
    if isinstance(node, Div):
        a, b = node.left, node.right
        return Sub(Div(derivative_node(a, name), b),
                   Div(Mul((a, derivative_node(b, name))), Pow(b, 2)))
    if isinstance(node, Pow):
        k = node.exponent
        return Mul((Num(float(k)), Pow(node.base, k - 1), derivative_node(node.base, name)))
    if isinstance(node, Call):
        return Mul((_outer(node), derivative_node(node.arg, name)))
    raise TypeError(f"not an expression node: {node!r}")


def depends_on(node: Node, name: str) -> bool:
    return name in free_names(node)


def sign_jumps(node: Node, ring: LiftedRing) -> list[str]:
    """Arguments of sign(...) across which ``node`` may jump (it is not shown continuous there).

    d sign(u) = 0 is only right where the expression is continuous: x²·sign(x) is, 5·sign(x)
    is not (and its trajectories separate, so no contraction argument applies).  Continuity
    across x = 0 is shown by the two one-sided values there being the same polynomial (or the
    same tree); a sign of anything but a single name is not handled and is reported."""
    out = []
    for arg in sorted(sign_arguments(node), key=repr):
        if not isinstance(arg, Var):
            out.append(repr(arg))
            continue
        plus, minus = one_sided(node, arg.name, 1.0), one_sided(node, arg.name, -1.0)
        try:
            same = ring.polynomial(plus) == ring.polynomial(minus)
        except NotPolynomial:
            same = plus == minus
        if not same:
            out.append(arg.name)
    return out
