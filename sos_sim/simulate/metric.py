"""The certificate's dual metric W(x), Y(x) and the gain K(x) = Y(x) W(x)⁻¹, vectorised.

A certificate stores W and Y as polynomial matrices (certificate-format.md): value = Σ_terms
coefficients × Π_j v_j^e_j, each variable v_j a state name or sin(NAME) / cos(NAME).  Points are
arrays ``X`` of shape (..., n) in the composite state order (sigma1.states, sigma2.states).  The
geodesic solver needs M = W⁻¹ and its derivative, dM/dx_k = −M (dW/dx_k) M, so both are here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from ..systems import ExpressionError, parse_expression, real_symbol

_KINDS = {"id": 0, "sin": 1, "cos": 2}


@dataclass(frozen=True, eq=False)
class PolyMatrix:
    """Σ_t C_t Π_j v_j(x)^E[t, j] with v_j = x_i, sin x_i or cos x_i (``index[j]``, ``kind[j]``)."""

    shape: tuple[int, int]
    index: np.ndarray       # (V,) state index of each variable
    kind: np.ndarray        # (V,) 0: x_i, 1: sin x_i, 2: cos x_i
    exponents: np.ndarray   # (T, V) non-negative integers
    coefficients: np.ndarray  # (T, rows, cols)

    @property
    def is_constant(self) -> bool:
        """True when no term has a positive exponent."""
        return not np.any(self.exponents)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], states: Sequence[str], label: str) -> PolyMatrix:
        """Read the certificate's ``{"variables", "shape", "terms"}`` entry."""
        symbols = {name: real_symbol(name) for name in states}
        variables = list(data.get("variables", []))
        index, kind = [], []
        for text in variables:
            try:
                expr = parse_expression(text, symbols)
            except ExpressionError as exc:
                raise ValueError(f"{label}: variable {text!r} is not a state name or sin/cos of "
                                 f"one: {exc}") from None
            if expr.is_Symbol and expr.name in symbols:
                index.append(states.index(expr.name))
                kind.append(_KINDS["id"])
            elif isinstance(expr, (sp.sin, sp.cos)) and expr.args[0].is_Symbol \
                    and expr.args[0].name in symbols:
                index.append(states.index(expr.args[0].name))
                kind.append(_KINDS["sin" if isinstance(expr, sp.sin) else "cos"])
            else:
                raise ValueError(f"{label}: variable {text!r} is not a state name or sin/cos of "
                                 f"one; states are {list(states)}")
        shape = tuple(int(s) for s in data["shape"])
        terms = data.get("terms", [])
        exps = np.zeros((len(terms), len(variables)), dtype=int)
        coefs = np.zeros((len(terms), *shape))
        for t, term in enumerate(terms):
            e = np.asarray(term.get("exponent", []), dtype=int).reshape(-1)
            c = np.asarray(term["coefficients"], dtype=float).reshape(-1)
            if e.size != len(variables) or np.any(e < 0):
                raise ValueError(f"{label}: term {t} has exponent {e.tolist()}; need "
                                 f"{len(variables)} non-negative integers")
            if c.size != shape[0] * shape[1]:
                raise ValueError(f"{label}: term {t} has {c.size} coefficients, shape is {shape}")
            exps[t], coefs[t] = e, c.reshape(shape)
        return cls(shape, np.asarray(index, dtype=int), np.asarray(kind, dtype=int), exps, coefs)

    def _variables(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """v_j(x) and dv_j/dx_{index j}, each (..., V)."""
        xi = X[..., self.index]
        v = np.where(self.kind == 0, xi, np.where(self.kind == 1, np.sin(xi), np.cos(xi)))
        dv = np.where(self.kind == 0, 1.0, np.where(self.kind == 1, np.cos(xi), -np.sin(xi)))
        return v, dv

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Values at points X (..., n): array (..., rows, cols)."""
        X = np.asarray(X, dtype=float)
        if not self.exponents.size:
            return np.broadcast_to(self.coefficients.sum(axis=0), (*X.shape[:-1], *self.shape))
        v, _ = self._variables(X)
        mono = np.prod(v[..., None, :] ** self.exponents, axis=-1)        # (..., T)
        return np.einsum("...t,trc->...rc", mono, self.coefficients)

    def gradient(self, X: np.ndarray, n: int) -> np.ndarray:
        """dP/dx_k at points X: array (..., n, rows, cols), k the state index."""
        X = np.asarray(X, dtype=float)
        out = np.zeros((*X.shape[:-1], n, *self.shape))
        if not self.exponents.size or self.is_constant:
            return out
        v, dv = self._variables(X)
        base = v[..., None, :] ** self.exponents                          # (..., T, V)
        for j in range(len(self.index)):
            e = self.exponents[:, j]
            if not np.any(e):
                continue
            others = np.prod(np.delete(base, j, axis=-1), axis=-1)        # (..., T)
            dmono = others * e * v[..., None, j] ** np.maximum(e - 1, 0) * dv[..., None, j]
            out[..., self.index[j], :, :] += np.einsum("...t,trc->...rc", dmono,
                                                       self.coefficients)
        return out


class Metric:
    """W(x), Y(x), K(x) = Y W⁻¹ and the Riemannian metric M(x) = W(x)⁻¹ of a certificate."""

    def __init__(self, W: PolyMatrix, Y: PolyMatrix, states: Sequence[str]):
        n = len(states)
        if W.shape != (n, n):
            raise ValueError(f"W has shape {W.shape}; the composite has n = {n} states")
        if Y.shape[1] != n:
            raise ValueError(f"Y has shape {Y.shape}; it must be qd x n with n = {n}")
        self.W_poly, self.Y_poly, self.states, self.n = W, Y, list(states), n

    @classmethod
    def from_certificate(cls, certificate: Mapping[str, Any]) -> Metric:
        """Read W and Y from a certificate dict (JSON v1); states in composite order."""
        problem = certificate["problem"]
        states = list(problem["sigma1"]["states"]) + list(problem["sigma2"]["states"])
        return cls(PolyMatrix.from_dict(certificate["W"], states, "W"),
                   PolyMatrix.from_dict(certificate["Y"], states, "Y"), states)

    @property
    def is_constant(self) -> bool:
        """W constant: geodesics are straight lines."""
        return self.W_poly.is_constant

    @property
    def qd(self) -> int:
        """Number of driving inputs (rows of Y)."""
        return self.Y_poly.shape[0]

    def W(self, X: np.ndarray) -> np.ndarray:
        """W at points X (..., n), symmetrised: (..., n, n)."""
        w = self.W_poly(X)
        return 0.5 * (w + np.swapaxes(w, -1, -2))

    def Y(self, X: np.ndarray) -> np.ndarray:
        """Y at points X: (..., qd, n)."""
        return self.Y_poly(X)

    def M(self, X: np.ndarray) -> np.ndarray:
        """The metric M = W⁻¹ at points X: (..., n, n)."""
        return np.linalg.inv(self.W(X))

    def K(self, X: np.ndarray) -> np.ndarray:
        """K = Y W⁻¹ at points X: (..., qd, n) (solved, not inverted: K Wᵀ = Y)."""
        W, Y = self.W(X), self.Y(X)
        return np.swapaxes(np.linalg.solve(W, np.swapaxes(Y, -1, -2)), -1, -2)

    def dM(self, X: np.ndarray) -> np.ndarray:
        """dM/dx_k = −M (dW/dx_k) M at points X: (..., n, n, n), k on axis −3."""
        M = self.M(X)
        dW = self.W_poly.gradient(X, self.n)
        dW = 0.5 * (dW + np.swapaxes(dW, -1, -2))
        return -M[..., None, :, :] @ dW @ M[..., None, :, :]
