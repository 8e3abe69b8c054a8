"""Theorem 1's matrix M(x, w) rebuilt from a certificate in exact rational arithmetic.

    M = [[ Wdot - A W - W Aᵀ - E Y - Yᵀ Eᵀ,  (C W + D Y)ᵀ,  B ],
         [ C W + D Y,                        R⁻¹,           0 ],
         [ Bᵀ,                               0,             Q ]]

The same matrix as :mod:`sos_sim.verify.theorem1` (and the same block layout), but every entry
is an :class:`ExactPolynomial` in the lifted variables: floats of the certificate are taken at
their exact binary value and the Jacobians are differentiated exactly.  A Jacobian entry that is
not polynomial (|x|, sign(x) x², tanh, ...) becomes a *parameter*: a new variable that stands for
the entry, with an interval that encloses it on the domain (outward rounded).  M is affine in
each parameter (no entry of M holds two Jacobian factors), so checking its end points suffices.
Nothing from the modelling or compiler layers is used.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..certificate import Certificate, Node
from ..certificate.model import PolyMatrix
from .lifting import (LiftedRing, NotPolynomial, cos_name, derivative_node, sign_jumps, sin_name,
                      trig_arguments)
from .matrix import ExactMatrix
from .polynomial import ExactPolynomial
from .rational import rational


@dataclass
class Parameter:
    """A non-polynomial Jacobian entry replaced by a variable ranging over an interval."""

    name: str
    node: Node
    where: str


@dataclass
class ExactTheorem1:
    """M of Theorem 1 (full size), the Killing residuals and the pieces a checker needs."""

    ring: LiftedRing
    M: ExactMatrix
    W: ExactMatrix
    Y: ExactMatrix | None
    sizes: dict[str, int]
    killing: list[ExactMatrix] = field(default_factory=list)
    parameters: list[Parameter] = field(default_factory=list)

    @property
    def size(self) -> int:
        return self.M.shape[0]


def _matrix_variables(pm: PolyMatrix) -> list[str]:
    out = []
    for v in pm.variables:
        out.append({"state": v.state, "sin": sin_name(v.state), "cos": cos_name(v.state)}[v.kind])
    return out


def _poly_matrix(pm: PolyMatrix, ring: LiftedRing) -> ExactMatrix:
    names = _matrix_variables(pm)
    index = [ring.variables.index(n) for n in names]
    terms = []
    for exps, coef in zip(pm.exponents, pm.coefficients):
        full = [0] * len(ring.variables)
        for j, e in zip(index, exps):
            full[j] += int(e)
        terms.append((tuple(full), coef.tolist()))
    return ExactMatrix.from_terms(ring.variables, tuple(pm.shape), terms, convert=rational)


class _Jacobians:
    """Exact derivatives of a list of expressions, with parameters for the non-polynomial ones."""

    def __init__(self, ring: LiftedRing, exprs):
        self.ring, self.exprs = ring, list(exprs)
        self.polys: list[ExactPolynomial | None] = []
        for e in self.exprs:
            try:
                self.polys.append(ring.polynomial(e))
            except NotPolynomial:
                self.polys.append(None)

    def entry(self, i: int, name: str) -> ExactPolynomial | Node:
        """d expr_i / d name: a polynomial, or (not polynomial) the derivative tree."""
        if self.polys[i] is not None:
            return self.ring.derivative(self.polys[i], name)
        node = derivative_node(self.exprs[i], name)
        try:
            return self.ring.polynomial(node)
        except NotPolynomial:
            return node

    def value(self, i: int) -> ExactPolynomial | Node:
        return self.polys[i] if self.polys[i] is not None else self.exprs[i]


def rebuild(cert: Certificate) -> ExactTheorem1:
    """The exact full-size M(x, w) of ``cert`` (see the module docstring)."""
    prob, c = cert.problem, cert.constants
    s1, s2 = prob.sigma1, prob.sigma2
    z = prob.sizes
    n1, n2, n, m, p, q1, q2, qd = (z[k] for k in ("n1", "n2", "n", "m", "p", "q1", "q2", "qd"))
    nw = 2 * m + q1 + q2
    nodes = list(s1.dynamics) + list(s2.dynamics) + list(s1.outputs) + list(s2.outputs)
    nodes += [e for row in (s2.driving or ()) for e in row]
    trig = trig_arguments(nodes)
    trig |= {v.state for pm in (cert.W, cert.Y) for v in pm.variables if v.kind != "state"}
    ring = LiftedRing(prob.names, trig)
    for k, e in enumerate(list(s1.dynamics) + list(s2.dynamics) + list(s1.outputs)
                          + list(s2.outputs)):
        jumps = sign_jumps(e, ring)
        if jumps:
            raise NotPolynomial(f"expression {k} of the dynamics/outputs may jump across "
                                f"{jumps} = 0 (sign of a state or input that is not shown "
                                "continuous): its Jacobian, and Theorem 1, do not apply there")
    params: list[Parameter] = []

    def cell(jac: _Jacobians, i: int, name: str, where: str):
        value = jac.entry(i, name)
        if isinstance(value, ExactPolynomial):
            return value
        pname = f"[{where}]"
        params.append(Parameter(pname, value, where))
        return pname

    j1 = _Jacobians(ring, s1.dynamics)
    j2 = _Jacobians(ring, s2.dynamics)
    g1 = _Jacobians(ring, s1.outputs)
    g2 = _Jacobians(ring, s2.outputs)
    # first pass: collect every entry (parameters get their names), then fix the variables
    raw: dict[str, list[list]] = {}
    raw["A"] = [[0] * n for _ in range(n)]
    raw["B"] = [[0] * nw for _ in range(n)]
    for i in range(n1):
        for k, x in enumerate(s1.states):
            raw["A"][i][k] = cell(j1, i, x, f"df1[{i}]/d{x}")
        for k, u in enumerate(s1.inputs):
            raw["B"][i][k] = cell(j1, i, u, f"df1[{i}]/d{u}")
        for k, d in enumerate(s1.disturbances):
            raw["B"][i][2 * m + k] = cell(j1, i, d, f"df1[{i}]/d{d}")
    for i in range(n2):
        for k, x in enumerate(s2.states):
            raw["A"][n1 + i][n1 + k] = cell(j2, i, x, f"df2[{i}]/d{x}")
        for k, u in enumerate(s2.inputs):
            raw["B"][n1 + i][m + k] = cell(j2, i, u, f"df2[{i}]/d{u}")
        for k, d in enumerate(s2.disturbances):
            raw["B"][n1 + i][2 * m + q1 + k] = cell(j2, i, d, f"df2[{i}]/d{d}")
    raw["C"] = [[0] * n for _ in range(p)]
    for i in range(p):
        for k, x in enumerate(s1.states):
            raw["C"][i][k] = cell(g1, i, x, f"dg1[{i}]/d{x}")
        for k, x in enumerate(s2.states):
            raw["C"][i][n1 + k] = _negate(cell(g2, i, x, f"dg2[{i}]/d{x}"))
    ring = ring.with_parameters([q.name for q in params])

    def poly(v) -> ExactPolynomial:
        if isinstance(v, ExactPolynomial):
            return v.over(ring.variables)
        if isinstance(v, str):
            return ring.variable(v)
        return ring.constant(v)

    def mat(rows, shape) -> ExactMatrix:
        if not rows:
            return ExactMatrix.zeros(shape[0], shape[1], ring.variables)
        return ExactMatrix([[poly(v) for v in row] for row in rows])

    A, B, C = mat(raw["A"], (n, n)), mat(raw["B"], (n, nw)), mat(raw["C"], (p, n))
    W = _poly_matrix(cert.W, ring)
    Y = _poly_matrix(cert.Y, ring) if qd else None
    E = None
    drive = _Jacobians(ring, [e for row in (s2.driving or ()) for e in row])
    if qd:
        E = mat([[0] * qd for _ in range(n1)] +
                [[_must(drive.value(r * qd + i), f"Ed[{r}][{i}]").over(ring.variables)
                  for i in range(qd)] for r in range(n2)], (n, qd))
    # Wdot = sum_k dW/dx_k f_k along the composite dynamics (ud eliminated)
    used = W.variables_used()
    W_states = [x for x in prob.states if _w_depends(used, ring, x)]
    f_all = list(s1.dynamics) + list(s2.dynamics)
    fj = _Jacobians(ring, f_all)
    X = ExactMatrix.zeros(n, n, ring.variables)
    dW = {}
    for x in W_states:
        k = prob.states.index(x)
        fk = _must(fj.value(k), f"the dynamics of {x} (W depends on {x})").over(ring.variables)
        dW[x] = W.map(lambda e, x=x: ring.derivative(e, x))
        X = X + dW[x].map(lambda e, fk=fk: e * fk)
    AW = A @ W
    X = X - AW - AW.T
    rows_G = C @ W
    if qd:
        EY = E @ Y
        X = X - EY - EY.T
        rows_G = ExactMatrix.bmat([[rows_G], [Y]]) if p else Y
    one = rational(1)
    eta = rational(c.eta)
    Rinv = _diagonal([one] * p + [one / eta] * qd, ring)
    g, dl, mu = rational(c.gamma), rational(c.delta), rational(c.mu)
    Q = [[0] * nw for _ in range(nw)]
    for i in range(m):
        Q[i][i] = Q[m + i][m + i] = g + dl
        Q[i][m + i] = Q[m + i][i] = -g
    for i in range(2 * m, nw):
        Q[i][i] = mu
    Qm = ExactMatrix.from_constants(Q, ring.variables) if nw else None
    if nw:
        M = ExactMatrix.bmat([[X, rows_G.T, B], [rows_G, Rinv, None], [B.T, None, Qm]])
    else:
        M = ExactMatrix.bmat([[X, rows_G.T], [rows_G, Rinv]])
    killing = []
    for i in range(qd):
        column = [E[r, i] for r in range(n)]
        K = ExactMatrix.zeros(n, n, ring.variables)
        for x, dWx in dW.items():
            e = column[prob.states.index(x)]
            if not e.is_zero:
                K = K + dWx.map(lambda v, e=e: v * e)
        J = ExactMatrix([[ring.derivative(column[r], x) for x in prob.states] for r in range(n)])
        JW = J @ W
        killing.append(K - JW - JW.T)
    return ExactTheorem1(ring, M, W, Y, dict(z, nw=nw), killing, params)


def _must(v, what: str) -> ExactPolynomial:
    if isinstance(v, ExactPolynomial):
        return v
    raise NotPolynomial(f"{what} is not a polynomial in the lifted variables; the exact check "
                        "needs it to be one")


def _negate(v):
    if isinstance(v, ExactPolynomial):
        return -v
    raise NotPolynomial(f"the output Jacobian entry {v} is not polynomial; the exact check "
                        "needs polynomial outputs")


def _w_depends(used: set[str], ring: LiftedRing, x: str) -> bool:
    names = {x} | ({sin_name(x), cos_name(x)} if x in ring.trig else set())
    return bool(used & names)


def _diagonal(values, ring: LiftedRing) -> ExactMatrix:
    k = len(values)
    rows = [[values[i] if i == j else 0 for j in range(k)] for i in range(k)]
    return ExactMatrix.from_constants(rows, ring.variables)
