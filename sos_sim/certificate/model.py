"""The parsed, validated content of a certificate (format v1) as plain values.

    x = (sigma1.states, sigma2.states)                       composite state, n = n1 + n2
    w = (sigma1.inputs, sigma2.inputs, sigma1.dist., sigma2.dist.)
    W(x) = sum_t coefficients[t] * prod_j variables[j](x) ** exponents[t, j]     (same for Y)

Expressions are :mod:`.expression` ASTs with the parameters already folded in, so they depend
on state, input and disturbance names only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .acceptance import UNBOUNDED_LAW, UnboundedLaw
from .expression import Node


@dataclass(frozen=True, eq=False)
class SystemSpec:
    """One system: names, parameter values and its expressions (parameters folded in)."""

    states: tuple[str, ...]
    inputs: tuple[str, ...]
    disturbances: tuple[str, ...]
    parameters: dict[str, float]
    dynamics: tuple[Node, ...]
    outputs: tuple[Node, ...]
    driving: tuple[tuple[Node, ...], ...] | None = None  # Ed, n2 x qd (sigma2 only)


@dataclass(frozen=True, eq=False)
class Domain:
    """``box``: name -> (low, high); ``constraints``: expressions g with the meaning g >= 0;
    ``unbounded``: how checkers sample the names the box leaves unbounded."""

    box: dict[str, tuple[float, float]]
    constraints: tuple[Node, ...] = ()
    unbounded: UnboundedLaw = UNBOUNDED_LAW


@dataclass(frozen=True, eq=False)
class Problem:
    """The two systems, the domain and the (optional) embedding P (n2 x n1)."""

    sigma1: SystemSpec
    sigma2: SystemSpec
    domain: Domain
    embedding: np.ndarray | None = None

    @property
    def states(self) -> tuple[str, ...]:
        """Composite state names x = (x1, x2)."""
        return self.sigma1.states + self.sigma2.states

    @property
    def exogenous(self) -> tuple[str, ...]:
        """Composite input names w = (u1, u2, d1, d2)."""
        s1, s2 = self.sigma1, self.sigma2
        return s1.inputs + s2.inputs + s1.disturbances + s2.disturbances

    @property
    def names(self) -> tuple[str, ...]:
        """Every name a point of the domain assigns: states, then w."""
        return self.states + self.exogenous

    @property
    def sizes(self) -> dict[str, int]:
        """n1, n2, n, m, p, q1, q2, qd."""
        s1, s2 = self.sigma1, self.sigma2
        return {"n1": len(s1.states), "n2": len(s2.states), "n": len(self.states),
                "m": len(s1.inputs), "p": len(s1.outputs), "q1": len(s1.disturbances),
                "q2": len(s2.disturbances), "qd": len(s2.driving[0]) if s2.driving else 0}


@dataclass(frozen=True)
class MatrixVariable:
    """A variable of W or Y: a state itself (``kind='state'``) or sin/cos of one."""

    text: str
    kind: str  # "state" | "sin" | "cos"
    state: str


@dataclass(frozen=True, eq=False)
class PolyMatrix:
    """Polynomial matrix in ``variables``: exponents (T, V) ints, coefficients (T, rows, cols)."""

    variables: tuple[MatrixVariable, ...]
    shape: tuple[int, int]
    exponents: np.ndarray
    coefficients: np.ndarray

    @property
    def is_constant(self) -> bool:
        """True when no term has a positive exponent."""
        return not self.exponents.size or not self.exponents.any()

    def to_json(self) -> dict[str, Any]:
        """The format-v1 object of this matrix."""
        return {"variables": [v.text for v in self.variables], "shape": list(self.shape),
                "terms": [{"exponent": [int(e) for e in exps], "coefficients": coef.tolist()}
                          for exps, coef in zip(self.exponents, self.coefficients)]}


@dataclass(frozen=True)
class Constants:
    """gamma, delta, mu, eta of Definition 3 (their signs are checked by the verifier)."""

    gamma: float
    delta: float
    mu: float
    eta: float

    def as_dict(self) -> dict[str, float]:
        return {"gamma": self.gamma, "delta": self.delta, "mu": self.mu, "eta": self.eta}


@dataclass(frozen=True, eq=False)
class Certificate:
    """A read and validated certificate; ``raw`` is the JSON object it came from."""

    problem: Problem
    constants: Constants
    W: PolyMatrix
    Y: PolyMatrix
    method: dict[str, Any]
    raw: dict[str, Any] = field(repr=False)
    version: int = 1
    sos_sim_version: str | None = None
