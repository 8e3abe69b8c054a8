"""M(x, w) of Theorem 1, rebuilt from a certificate alone and evaluated for a batch of points.

    M = [[ Wdot - W A^T - A W - E Y - Y^T E^T,  (C W + D Y)^T,  B ],
         [ C W + D Y,                           R^-1,           0 ],
         [ B^T,                                 0,              Q ]]

    A = blkdiag(df1/dx1, df2/dx2)     B = [[df1/du1, 0, df1/dd1, 0], [0, df2/du2, 0, df2/dd2]]
    E = [0; Ed]   C = [[dg1/dx1, -dg2/dx2], [0, 0]]   D = [0; I]   R = blkdiag(I_p, eta I_qd)
    Q = [[(g+d)I, -gI, 0, 0], [-gI, (g+d)I, 0, 0], [0, 0, mu I, 0], [0, 0, 0, mu I]]
    Wdot = sum_k dW/dx_k f_k(x, w)    (composite dynamics, ud eliminated)

The Jacobians come from :func:`sos_sim.certificate.differentiate` of the stored expressions;
nothing from the modelling layers is used.  Killing residual of column e of Ed (for the dual
metric W): dW/dx . e - (de/dx) W - W (de/dx)^T, which is dW/dx . e for a constant e.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..certificate import Certificate, Node, Num, PolyMatrix, differentiate, evaluate_many
from ..certificate.expression import free_names, neg

Env = Mapping[str, np.ndarray]


class ExprMatrix:
    """A matrix of expressions: constant entries in a template, the others evaluated per batch."""

    def __init__(self, rows: Sequence[Sequence[Node]], shape: tuple[int, int] | None = None):
        self.shape = shape or (len(rows), len(rows[0]) if rows else 0)
        self.template = np.zeros(self.shape)
        self.varying: list[tuple[int, int, Node]] = []
        for i, row in enumerate(rows):
            for j, node in enumerate(row):
                if isinstance(node, Num):
                    self.template[i, j] = node.value
                else:
                    self.varying.append((i, j, node))
        self.names = frozenset().union(*(free_names(n) for _, _, n in self.varying))

    @property
    def nodes(self) -> list[Node]:
        return [n for _, _, n in self.varying]

    def fill(self, values: Sequence[np.ndarray], count: int) -> np.ndarray:
        """(rows, cols) when constant, else (count, rows, cols); ``values`` match ``nodes``."""
        if not self.varying:
            return self.template
        out = np.repeat(self.template[None], count, axis=0)
        for (i, j, _), v in zip(self.varying, values):
            out[:, i, j] = v
        return out


def _jacobian(exprs: Sequence[Node], names: Sequence[str]) -> list[list[Node]]:
    return [[differentiate(e, name) for name in names] for e in exprs]


class PolyEval:
    """Values and state derivatives of a certificate's polynomial matrix (variables x, sin, cos)."""

    def __init__(self, pm: PolyMatrix):
        self.shape = pm.shape
        self.kinds = [v.kind for v in pm.variables]
        self.states = [v.state for v in pm.variables]
        self.exps = pm.exponents
        self.coef = pm.coefficients.reshape(len(pm.coefficients), -1)
        self.constant = pm.is_constant
        self.const_value = pm.coefficients.sum(axis=0) if len(pm.coefficients) else \
            np.zeros(pm.shape)
        used = self.exps.any(axis=0) if self.exps.size else np.zeros(len(self.states), bool)
        self.names = frozenset(s for s, u in zip(self.states, used) if u)

    def _powers(self, env: Env, count: int):
        tables, slopes = [], []
        for kind, state, top in zip(self.kinds, self.states, self.exps.max(axis=0, initial=0)):
            x = np.broadcast_to(np.asarray(env[state], dtype=float), (count,)) \
                if top else np.zeros(count)
            v, dv = {"state": (x, np.ones(count)), "sin": (np.sin(x), np.cos(x)),
                     "cos": (np.cos(x), -np.sin(x))}[kind]
            table = np.empty((int(top) + 1, count))
            table[0] = 1.0
            for k in range(1, int(top) + 1):
                table[k] = table[k - 1] * v
            tables.append(table)
            slopes.append(dv)
        return tables, slopes

    def _combine(self, monomials: np.ndarray, count: int) -> np.ndarray:
        return (monomials.T @ self.coef).reshape(count, *self.shape)

    def values(self, env: Env, count: int) -> np.ndarray:
        """(rows, cols) when constant, else (count, rows, cols)."""
        if self.constant:
            return self.const_value
        tables, _ = self._powers(env, count)
        mono = np.ones((len(self.exps), count))
        for j, table in enumerate(tables):
            mono *= table[self.exps[:, j]]
        return self._combine(mono, count)

    def derivative(self, env: Env, count: int, state: str) -> np.ndarray | None:
        """d/d state of the matrix, (count, rows, cols); None when it does not depend on it."""
        if state not in self.names:
            return None
        tables, slopes = self._powers(env, count)
        total = np.zeros((len(self.exps), count))
        for j in (j for j, s in enumerate(self.states) if s == state):
            e = self.exps[:, j]
            part = e[:, None] * tables[j][np.maximum(e - 1, 0)] * slopes[j]
            for i, table in enumerate(tables):
                if i != j:
                    part = part * table[self.exps[:, i]]
            total += part
        return self._combine(total, count)


class Theorem1:
    """The LMI of Theorem 1 for one certificate; :meth:`assemble` evaluates it for a batch."""

    def __init__(self, cert: Certificate):
        prob, c = cert.problem, cert.constants
        s1, s2 = prob.sigma1, prob.sigma2
        self.sizes, self.states = z, states = prob.sizes, prob.states
        n1, n2, n, m, p, q1, q2, qd = (z[k] for k in ("n1", "n2", "n", "m", "p", "q1", "q2", "qd"))
        nw = 2 * m + q1 + q2
        zero = Num(0.0)
        jf1 = _jacobian(s1.dynamics, s1.states + s1.inputs + s1.disturbances)
        jf2 = _jacobian(s2.dynamics, s2.states + s2.inputs + s2.disturbances)
        a_rows = [r[:n1] + [zero] * n2 for r in jf1] + [[zero] * n1 + r[:n2] for r in jf2]
        b_rows = [r[n1:n1 + m] + [zero] * m + r[n1 + m:] + [zero] * q2 for r in jf1] + \
                 [[zero] * m + r[n2:n2 + m] + [zero] * q1 + r[n2 + m:] for r in jf2]
        c_rows = [g1 + [neg(d) for d in g2] for g1, g2 in
                  zip(_jacobian(s1.outputs, s1.states), _jacobian(s2.outputs, s2.states))]
        e_rows = [[zero] * qd for _ in range(n1)] + [list(r) for r in s2.driving]
        self.A = ExprMatrix(a_rows, (n, n))
        self.B = ExprMatrix(b_rows, (n, nw))
        self.C = ExprMatrix(c_rows, (p, n))
        self.E = ExprMatrix(e_rows, (n, qd))
        self.W, self.Y = PolyEval(cert.W), PolyEval(cert.Y)
        self.w_states = [k for k, name in enumerate(states) if name in self.W.names]
        f = s1.dynamics + s2.dynamics
        self.f = ExprMatrix([[f[k] if k in self.w_states else zero] for k in range(n)], (n, 1))
        # Killing fields: the columns e_i of E and their Jacobians de_i/dx
        self.killing = [ExprMatrix([[differentiate(e_rows[r][i], x) for x in states]
                                    for r in range(n)], (n, n)) for i in range(qd)]
        self.size = n + p + qd + nw
        self.R_inv = np.diag(np.r_[np.ones(p), np.full(qd, 1.0 / c.eta if c.eta else np.inf)])
        g, d = c.gamma, c.delta
        Q = np.zeros((nw, nw))
        Q[:m, :m] = Q[m:2 * m, m:2 * m] = (g + d) * np.eye(m)
        Q[:m, m:2 * m] = Q[m:2 * m, :m] = -g * np.eye(m)
        Q[2 * m:, 2 * m:] = c.mu * np.eye(q1 + q2)
        self.Q = Q
        self._matrices = [self.A, self.B, self.C, self.E, self.f] + self.killing
        self.names = frozenset().union(*(mat.names for mat in self._matrices),
                                       self.W.names, self.Y.names)
        self._buffer: np.ndarray | None = None

    def _evaluate(self, env: Env, count: int) -> dict[str, np.ndarray]:
        mats = self._matrices
        nodes = [node for mat in mats for node in mat.nodes]
        values = evaluate_many(nodes, env)
        out, start = [], 0
        for mat in mats:
            k = len(mat.varying)
            vals = [np.broadcast_to(v, (count,)) for v in values[start:start + k]]
            out.append(mat.fill(vals, count))
            start += k
        A, B, C, E, f, *J = out
        return {"A": A, "B": B, "C": C, "E": E, "f": f, "J": J}

    def _fresh(self, count: int) -> np.ndarray:
        """An M buffer with the constant blocks (R^-1, Q, B when constant) filled in."""
        n, p, qd = self.sizes["n"], self.sizes["p"], self.sizes["qd"]
        r1 = n + p + qd
        M = np.zeros((count, self.size, self.size))
        M[:, n:r1, n:r1] = self.R_inv
        M[:, r1:, r1:] = self.Q
        if not self.B.varying:
            M[:, :n, r1:] = self.B.template
            M[:, r1:, :n] = self.B.template.T
        return M

    def assemble(self, env: Env, count: int,
                 reuse: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, W, Killing residual) at ``count`` points; M is (count, size, size), W is (n, n) when
        constant else (count, n, n), the residual (count,) is max |entry| over Ed's columns.

        With ``reuse`` M is an internal buffer, overwritten by the next call (saves allocation
        and the constant blocks in a long run).
        """
        z = self.sizes
        n, p, qd = z["n"], z["p"], z["qd"]
        r0, r1 = n + p, n + p + qd
        mats = self._evaluate(env, count)
        A, B, C, E = mats["A"], mats["B"], mats["C"], mats["E"]
        W, Y = self.W.values(env, count), self.Y.values(env, count)
        if reuse:
            if self._buffer is None or len(self._buffer) != count:
                self._buffer = self._fresh(count)
            M = self._buffer
        else:
            M = self._fresh(count)
        T = _mm(A, W) + _mm(E, Y)
        X = M[:, :n, :n]
        np.add(T, np.swapaxes(T, -1, -2), out=X)
        np.negative(X, out=X)
        dW = {k: self.W.derivative(env, count, self.states[k]) for k in self.w_states}
        f = np.broadcast_to(mats["f"], (count, n, 1))
        for k, dWk in dW.items():  # Wdot = sum_k dW/dx_k f_k
            X += dWk * f[:, k, 0][:, None, None]
        M[:, n:r0, :n] = _mm(C, W)
        M[:, r0:r1, :n] = Y
        M[:, :n, n:r1] = np.swapaxes(M[:, n:r1, :n], -1, -2)
        if self.B.varying:
            M[:, :n, r1:] = B
            M[:, r1:, :n] = np.swapaxes(B, -1, -2)
        return M, W, self._killing(mats, W, dW, count)

    def _killing(self, mats, W, dW, count) -> np.ndarray:
        res = np.zeros(count)
        E = np.broadcast_to(mats["E"], (count, *self.E.shape))
        for i, J in enumerate(mats["J"]):
            along = [(dWk, E[:, k, i]) for k, dWk in dW.items() if self.E.template[k, i]
                     or any(r == k and c == i for r, c, _ in self.E.varying)]
            moving = self.killing[i].varying or self.killing[i].template.any()
            if not along and not moving:
                continue  # W does not vary along a constant e_i: the residual is exactly 0
            K = np.zeros((count, *W.shape[-2:]))
            for dWk, e in along:
                K += dWk * e[:, None, None]
            if moving:
                JW = _mm(J, W)
                K = K - JW - np.swapaxes(JW, -1, -2)
            res = np.maximum(res, np.abs(K).max(axis=(1, 2), initial=0.0))
        return res


def _mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b for stacks and/or single matrices.

    Deliberately the broadcasting matmul (one small GEMM per matrix): handing one tall GEMM to a
    multi-threaded BLAS was 3x slower on a loaded 2-core machine (thread start-up per call).
    """
    return a @ b
