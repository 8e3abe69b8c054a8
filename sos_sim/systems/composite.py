"""The composite system of Theorem 1 (theory.md) and its differential matrices.

    x = (x1, x2)   w = (u1, u2, d1, d2)   z = (y1 - y2, ud)
    A = blkdiag(df1/dx1, df2/dx2)                                  n x n
    B = [[df1/du1, 0, df1/dd1, 0], [0, df2/du2, 0, df2/dd2]]       n x (2m+q1+q2)
    E = [0; Ed]                                                    n x qd
    C = [[dg1/dx1, -dg2/dx2], [0, 0]]                              (p+qd) x n
    D = [0; I_qd]                                                  (p+qd) x qd
    Q = [[(g+d)I, -gI, 0, 0], [-gI, (g+d)I, 0, 0], [0, 0, mu I, 0], [0, 0, 0, mu I]]
    R = blkdiag(I_p, eta I_qd)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from .domain import Domain
from .errors import CompositeError
from .system import System


def _names(system: System) -> list[str]:
    return [s.name for s in system.states + system.inputs + system.disturbances]


def rename_clashes(sigma2: System, suffix: str = "_2", against: System | None = None) -> System:
    """A copy of ``sigma2`` whose state/input/disturbance names no longer clash.

    With ``against`` (sigma1) only the clashing names get ``suffix``; without it every
    state, input and disturbance name does.  Suffixes repeat until the name is free.
    """
    targets = set(_names(sigma2))
    if against is not None:
        targets &= set(_names(against))
    taken = set(sigma2.symbols) | (set(against.symbols) if against is not None else set())
    mapping = {}
    for name in _names(sigma2):
        if name in targets:
            new = name + suffix
            while new in taken:
                new += suffix
            taken.add(new)
            mapping[name] = new
    return sigma2.renamed(mapping)


def _block(rows: list[list[sp.Matrix]]) -> sp.Matrix:
    """Block matrix; unlike sympy's BlockMatrix it accepts blocks with zero rows or columns."""
    heights = [max(b.rows for b in row) for row in rows]
    widths = [max(rows[i][j].cols for i in range(len(rows))) for j in range(len(rows[0]))]
    out = sp.zeros(sum(heights), sum(widths))
    r = 0
    for i, row in enumerate(rows):
        c = 0
        for j, blk in enumerate(row):
            if blk.shape != (heights[i], widths[j]):
                raise ValueError(f"block ({i}, {j}) is {blk.shape}, expected "
                                 f"{(heights[i], widths[j])}")
            if blk.rows and blk.cols:
                out[r:r + blk.rows, c:c + blk.cols] = blk
            c += widths[j]
        r += heights[i]
    return out


@dataclass(frozen=True, eq=False)
class Composite:
    """Σ1 and Σ2 side by side, with ud eliminated from ``f`` (theory.md, Theorem 1)."""

    sigma1: System
    sigma2: System
    x: tuple[sp.Symbol, ...]
    w: tuple[sp.Symbol, ...]
    f: sp.Matrix
    A: sp.Matrix
    B: sp.Matrix
    E: sp.Matrix
    C: sp.Matrix
    D: sp.Matrix
    embedding: np.ndarray | None
    embedding_default: bool

    n = property(lambda self: len(self.x), doc="n1 + n2")
    m = property(lambda self: self.sigma1.m, doc="inputs per system")
    p = property(lambda self: self.sigma1.p, doc="outputs per system")
    qd = property(lambda self: self.sigma2.qd, doc="driving inputs")
    nw = property(lambda self: len(self.w), doc="2m + q1 + q2")

    def Q_basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Qγ, Qδ, Qμ) with Q = γ Qγ + δ Qδ + μ Qμ (Q is affine in the constants)."""
        m, q = self.m, self.sigma1.q + self.sigma2.q
        eye = np.eye(m)
        qg = np.zeros((self.nw, self.nw))
        qg[:2 * m, :2 * m] = np.block([[eye, -eye], [-eye, eye]])
        qd = np.zeros_like(qg)
        qd[:2 * m, :2 * m] = np.eye(2 * m)
        qm = np.zeros_like(qg)
        qm[2 * m:, 2 * m:] = np.eye(q)
        return qg, qd, qm

    def Q(self, gamma: float, delta: float, mu: float) -> np.ndarray:
        """Q of Theorem 1, blocks (u1, u2, d1, d2); (2m+q1+q2) square."""
        _positive(gamma=gamma, delta=delta, mu=mu)
        qg, qd, qm = self.Q_basis()
        return gamma * qg + delta * qd + mu * qm

    def R(self, eta: float) -> np.ndarray:
        """R = blkdiag(I_p, η I_qd)."""
        _positive(eta=eta)
        return np.diag([1.0] * self.p + [float(eta)] * self.qd)

    def to_dict(self, domain: Domain | None = None) -> dict[str, Any]:
        """The certificate-format ``problem`` entry.

        The embedding is written when n1 != n2 or it was given, and omitted when there is none
        (n2 < n1 without P: the certificate then holds no P, and ``simulate`` needs one).
        """
        out: dict[str, Any] = {"sigma1": self.sigma1.to_dict(), "sigma2": self.sigma2.to_dict()}
        if domain is not None:
            out["domain"] = domain.to_dict()
        if self.embedding is not None and (self.sigma1.n != self.sigma2.n
                                           or not self.embedding_default):
            out["embedding"] = self.embedding.tolist()
        return out


def _positive(**values: float) -> None:
    for key, value in values.items():
        if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value)
                and value > 0):
            raise CompositeError(f"{key} must be a finite number > 0, got {value!r}")


def _embedding(n1: int, n2: int, embedding: Any) -> tuple[np.ndarray | None, bool]:
    """(P, whether P is the default [I; 0]); (None, False) when n2 < n1 and none is given.

    Theorem 1's LMI does not involve P; only the driving input ud and the bound b (through the
    target x* = (x1, P x1)) do, so a missing P is reported where those are evaluated.
    """
    if embedding is None:
        if n2 < n1:
            return None, False
        return np.vstack([np.eye(n1), np.zeros((n2 - n1, n1))]), True
    P = np.asarray(embedding, dtype=float)
    if P.shape != (n2, n1) or not np.all(np.isfinite(P)):
        raise CompositeError(f"the embedding P must be a finite {n2} x {n1} matrix (n2 x n1), "
                             f"got shape {P.shape}")
    return P, False


def composite(sigma1: System, sigma2: System, embedding: Any = None) -> Composite:
    """Build the composite system and the matrices A, B, E, C, D of Theorem 1.

    ``embedding`` (P, n2 x n1) is optional: without it P = [I; 0] when n2 >= n1
    (``embedding_default``), and ``embedding`` is None when n2 < n1 (no default exists; the
    matrices of Theorem 1 do not depend on P, only the driving input and the bound do).
    """
    if sigma1.m != sigma2.m or sigma1.p != sigma2.p:
        raise CompositeError(
            f"the systems must have equal numbers of inputs and outputs: sigma1 has m = "
            f"{sigma1.m}, p = {sigma1.p}; sigma2 has m = {sigma2.m}, p = {sigma2.p}")
    clash = sorted(set(_names(sigma1)) & set(_names(sigma2)))
    if clash:
        raise CompositeError(
            f"names used by both systems: {clash}; state, input and disturbance names must be "
            f"unique across both; rename them, e.g. sigma2 = rename_clashes(sigma2, '_2', "
            f"against=sigma1)")
    if sigma1.qd:
        raise CompositeError(f"sigma1 has a driving input (qd = {sigma1.qd}); only sigma2 may")
    foreign = sorted({s.name for s in sigma2.Ed.free_symbols} - {s.name for s in sigma2.states})
    if foreign:
        raise CompositeError(f"Ed of sigma2 depends on {foreign}; it may depend on sigma2's "
                             f"states only")
    P, default = _embedding(sigma1.n, sigma2.n, embedding)
    z = lambda r, c: sp.zeros(r, c)  # noqa: E731
    n1, n2, m, q1, q2 = sigma1.n, sigma2.n, sigma1.m, sigma1.q, sigma2.q
    A = _block([[sigma1.jacobian_x(), z(n1, n2)], [z(n2, n1), sigma2.jacobian_x()]])
    B = _block([[sigma1.jacobian_u(), z(n1, m), sigma1.jacobian_d(), z(n1, q2)],
                [z(n2, m), sigma2.jacobian_u(), z(n2, q1), sigma2.jacobian_d()]])
    qd, p = sigma2.qd, sigma1.p
    E = _block([[z(n1, qd)], [sigma2.Ed]])
    C = _block([[sigma1.output_jacobian(), -sigma2.output_jacobian()], [z(qd, n1), z(qd, n2)]])
    D = _block([[z(p, qd)], [sp.eye(qd)]])
    return Composite(
        sigma1=sigma1, sigma2=sigma2, x=sigma1.states + sigma2.states,
        w=sigma1.inputs + sigma2.inputs + sigma1.disturbances + sigma2.disturbances,
        f=sp.Matrix.vstack(sigma1.f, sigma2.f), A=A, B=B, E=E, C=C, D=D,
        embedding=P, embedding_default=default)

