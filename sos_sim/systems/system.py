"""A control system  x' = f(x, u, d) + Ed(x) ud,  y = g(x)  held as sympy expressions.

Expressions are kept as given (parameters as symbols, for printing and certificates) and
with the parameter values substituted (``f``, ``g``, ``Ed``: what the certificate is about).
Every name becomes the real sympy Symbol of :func:`~sos_sim.systems.parse.real_symbol`.
"""

from __future__ import annotations

import importlib.util
import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import sympy as sp

from .errors import DUPLICATE_NAME, UNKNOWN_SYMBOL, ExpressionError, SystemDefinitionError
from .parse import expr_to_str, parse_expression, real_symbol

Name = str | sp.Symbol


def _names(seq: Any, role: str, owner: str) -> list[str]:
    if isinstance(seq, (str, sp.Symbol)) or not isinstance(seq, Sequence):
        raise SystemDefinitionError(f"{owner}: {role} must be a list of names, got {seq!r}")
    out = []
    for item in seq:
        name = item.name if isinstance(item, sp.Symbol) else item
        try:
            real_symbol(name)
        except ExpressionError as exc:
            raise SystemDefinitionError(f"{owner}: {role}: {exc}") from None
        out.append(name)
    return out


def jacobian(vec: sp.Matrix, variables: Sequence[sp.Symbol]) -> sp.Matrix:
    """d vec / d variables, differentiating each entry only by the symbols it contains (a
    100-state ladder has ~3 per row: 300 derivatives instead of 10,000)."""
    J = sp.zeros(vec.rows, len(variables))
    if not variables or vec.rows == 0:
        return J
    column = {v: j for j, v in enumerate(variables)}
    for i in range(vec.rows):
        e = vec[i]
        for v in e.free_symbols:
            j = column.get(v)
            if j is not None:
                J[i, j] = e.diff(v)
    return J


def _matrix_rows(value: Any, owner: str) -> list[list[Any]]:
    """Rows of a matrix given as nested lists, a sympy Matrix or a numpy array."""
    if isinstance(value, sp.MatrixBase):
        return [list(value.row(i)) for i in range(value.rows)] if value.cols else \
            [[] for _ in range(value.rows)]
    if isinstance(value, np.ndarray):
        if value.ndim != 2:
            raise SystemDefinitionError(f"{owner}: driving must be 2-D, got shape {value.shape}")
        return [list(row) for row in value]
    if isinstance(value, (list, tuple)) and all(isinstance(r, (list, tuple)) for r in value):
        widths = {len(r) for r in value}
        if len(widths) > 1:
            raise SystemDefinitionError(f"{owner}: driving rows have different lengths "
                                        f"{sorted(widths)}")
        return [list(r) for r in value]
    raise SystemDefinitionError(f"{owner}: driving must be a matrix (nested lists, sympy "
                                f"Matrix or numpy array), got {type(value).__name__}")


class System:
    """x' = f(x, u, d) + Ed(x) ud, y = g(x): states, inputs, disturbances, parameters.

    ``dynamics`` may use states, inputs, disturbances and parameters; ``outputs`` and
    ``driving`` (Ed, n x qd) only states and parameters.
    """

    def __init__(self, states: Sequence[Name], inputs: Sequence[Name],
                 dynamics: Sequence[str | sp.Expr], outputs: Sequence[str | sp.Expr],
                 disturbances: Sequence[Name] = (), parameters: Mapping[str, float] | None = None,
                 driving: Any = None, name: str | None = None):
        self.name = name
        owner = f"system {name!r}" if name else "system"
        self._owner = owner
        roles = {"state": _names(states, "states", owner), "input": _names(inputs, "inputs", owner),
                 "disturbance": _names(disturbances, "disturbances", owner)}
        self.parameters = self._check_parameters(parameters or {})
        roles["parameter"] = list(self.parameters)
        seen: dict[str, list[str]] = {}
        for role, names in roles.items():
            for nm in names:
                seen.setdefault(nm, []).append(role)
        for nm, where in seen.items():
            if len(where) > 1:
                raise SystemDefinitionError(DUPLICATE_NAME.format(
                    what=owner, name=nm, roles=", ".join(where)))
        self.symbols: dict[str, sp.Symbol] = {nm: real_symbol(nm) for nm in seen}
        sym = self.symbols
        self.states = tuple(sym[nm] for nm in roles["state"])
        self.inputs = tuple(sym[nm] for nm in roles["input"])
        self.disturbances = tuple(sym[nm] for nm in roles["disturbance"])
        self.parameter_symbols = tuple(sym[nm] for nm in roles["parameter"])
        if isinstance(dynamics, str) or isinstance(outputs, str):
            raise SystemDefinitionError(f"{owner}: dynamics and outputs must be lists")
        if len(dynamics) != len(self.states):
            raise SystemDefinitionError(
                f"{owner}: {len(dynamics)} dynamics entries for {len(self.states)} states "
                f"{roles['state']}; give one right-hand side per state")
        state_names = roles["state"] + roles["parameter"]
        self.dynamics = tuple(self._parse(e, f"dynamics[{i}]", list(seen))
                              for i, e in enumerate(dynamics))
        self.outputs = tuple(self._parse(e, f"outputs[{i}]", state_names)
                             for i, e in enumerate(outputs))
        rows = _matrix_rows(driving, owner) if driving is not None else [[]] * len(self.states)
        if len(rows) != len(self.states):
            raise SystemDefinitionError(f"{owner}: driving (Ed) has {len(rows)} rows but the "
                                        f"system has n = {len(self.states)} states")
        self.driving = sp.Matrix(len(rows), len(rows[0]) if rows else 0, [
            self._parse(e, f"driving[{i}][{j}]", state_names)
            for i, row in enumerate(rows) for j, e in enumerate(row)])
        values = {sym[k]: (sp.Integer(v) if float(v).is_integer() else sp.Float(v))
                  for k, v in self.parameters.items()}
        self.f = sp.Matrix(len(self.dynamics), 1, [e.xreplace(values) for e in self.dynamics])
        self.g = sp.Matrix(len(self.outputs), 1, [e.xreplace(values) for e in self.outputs])
        self.Ed = self.driving.xreplace(values)

    def _check_parameters(self, parameters: Mapping[str, float]) -> dict[str, float]:
        if not isinstance(parameters, Mapping):
            raise SystemDefinitionError(f"{self._owner}: parameters must be a dict name -> value")
        out = {}
        for key, value in parameters.items():
            name = key.name if isinstance(key, sp.Symbol) else key
            try:
                real_symbol(name)
                if isinstance(value, bool) or not isinstance(value, (numbers.Real, sp.Expr)):
                    raise TypeError
                number = float(value)
            except ExpressionError as exc:
                raise SystemDefinitionError(f"{self._owner}: parameter name: {exc}") from None
            except (TypeError, ValueError):
                raise SystemDefinitionError(f"{self._owner}: parameter {name!r} has the value "
                                            f"{value!r}, which is not a real number") from None
            if not math.isfinite(number):
                raise SystemDefinitionError(f"{self._owner}: parameter {name!r} = {value!r} is "
                                            f"not finite")
            out[name] = number
        return out

    def _parse(self, entry: Any, where: str, allowed: list[str]) -> sp.Expr:
        try:
            expr = parse_expression(entry, self.symbols)
        except ExpressionError as exc:
            raise SystemDefinitionError(f"{self._owner}: {where}: {exc}") from exc
        extra = sorted(s.name for s in expr.free_symbols if s.name not in allowed)
        if extra:
            hint = "" if where.startswith("dynamics") else \
                " (outputs and driving may use states and parameters only)"
            raise SystemDefinitionError(UNKNOWN_SYMBOL.format(
                where=f"{self._owner}: {where} ({expr_to_str(expr)!r})",
                symbols="[" + ", ".join(extra) + "]", verb="are" if len(extra) > 1 else "is",
                names="[" + ", ".join(sorted(allowed)) + "]") + hint)
        return expr

    # --- sizes and derivatives ------------------------------------------------------------
    n = property(lambda self: len(self.states), doc="number of states")
    m = property(lambda self: len(self.inputs), doc="number of inputs")
    q = property(lambda self: len(self.disturbances), doc="number of disturbances")
    p = property(lambda self: len(self.outputs), doc="number of outputs")
    qd = property(lambda self: self.Ed.cols, doc="number of driving inputs (columns of Ed)")

    def _derivative(self, key: str, vec: sp.Matrix, variables) -> sp.Matrix:
        """A Jacobian, computed once per system (certify, the Theorem 2 check and the sampled
        re-check all need it; for a 100-state ladder each costs seconds in sympy)."""
        cache = self.__dict__.setdefault("_jacobians", {})
        if key not in cache:
            cache[key] = jacobian(vec, variables)
        return cache[key].copy()

    def jacobian_x(self) -> sp.Matrix:
        """df/dx, n x n (parameters substituted)."""
        return self._derivative("jacobian_x", self.f, self.states)

    def jacobian_u(self) -> sp.Matrix:
        """df/du, n x m."""
        return self._derivative("jacobian_u", self.f, self.inputs)

    def jacobian_d(self) -> sp.Matrix:
        """df/dd, n x q."""
        return self._derivative("jacobian_d", self.f, self.disturbances)

    def output_jacobian(self) -> sp.Matrix:
        """dg/dx, p x n."""
        return self._derivative("output_jacobian", self.g, self.states)

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return (f"System({label}n={self.n}, m={self.m}, q={self.q}, p={self.p}, "
                f"qd={self.qd})")

    # --- conversions ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The certificate-format entry (``sigma1``/``sigma2``): names and expression texts."""
        out: dict[str, Any] = {
            "states": [s.name for s in self.states], "inputs": [s.name for s in self.inputs],
            "disturbances": [s.name for s in self.disturbances],
            "parameters": dict(self.parameters),
            "dynamics": [expr_to_str(e) for e in self.dynamics],
            "outputs": [expr_to_str(e) for e in self.outputs]}
        if self.qd:
            out["driving"] = [[expr_to_str(e) for e in self.driving.row(i)]
                              for i in range(self.n)]
        if self.name:
            out["name"] = self.name
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> System:
        """Inverse of :meth:`to_dict`; unknown fields are ignored (certificate rule)."""
        missing = [k for k in ("states", "inputs", "dynamics", "outputs") if k not in data]
        if missing:
            raise SystemDefinitionError(f"system entry lacks the fields {missing}")
        return cls(data["states"], data["inputs"], data["dynamics"], data["outputs"],
                   disturbances=data.get("disturbances", ()),
                   parameters=data.get("parameters") or {}, driving=data.get("driving"),
                   name=data.get("name"))

    def renamed(self, mapping: Mapping[str, str], name: str | None = None) -> System:
        """A copy with states/inputs/disturbances/parameters renamed by ``mapping``."""
        unknown = sorted(set(mapping) - set(self.symbols))
        if unknown:
            raise SystemDefinitionError(f"{self._owner}: cannot rename {unknown}: not names of "
                                        f"the system {sorted(self.symbols)}")
        new = {k: mapping.get(k, k) for k in self.symbols}
        swap = {self.symbols[k]: real_symbol(v) for k, v in new.items()}
        names = lambda syms: [new[s.name] for s in syms]  # noqa: E731
        return System(names(self.states), names(self.inputs),
                      [e.xreplace(swap) for e in self.dynamics],
                      [e.xreplace(swap) for e in self.outputs], names(self.disturbances),
                      {new[k]: v for k, v in self.parameters.items()},
                      self.driving.xreplace(swap) if self.qd else None,
                      name if name is not None else self.name)

    @classmethod
    def from_linear(cls, A: Any, B: Any = None, C: Any = None, E: Any = None,
                    states: Sequence[Name] | None = None, inputs: Sequence[Name] | None = None,
                    disturbances: Sequence[Name] | None = None, prefix: str = "x",
                    driving: Any = None, name: str | None = None) -> System:
        """x' = A x + B u + E d, y = C x from arrays, or from a ``control.StateSpace`` as ``A``.

        Default names: states ``{prefix}1..``, inputs ``u1..``, disturbances ``d1..``.
        """
        A, B, C = _unpack_statespace(A, B, C)
        A = _array(A, "A")
        n = A.shape[0]
        if A.shape != (n, n):
            raise SystemDefinitionError(f"from_linear: A must be square, got shape {A.shape}")
        B = _array(B, "B", column=True) if B is not None else np.zeros((n, 0))
        C = _array(C, "C") if C is not None else np.zeros((0, n))
        E = _array(E, "E", column=True) if E is not None else np.zeros((n, 0))
        for label, mat, rows in (("B", B, n), ("E", E, n)):
            if mat.shape[0] != rows:
                raise SystemDefinitionError(f"from_linear: {label} has {mat.shape[0]} rows, "
                                            f"A has {n}")
        if C.shape[1] != n:
            raise SystemDefinitionError(f"from_linear: C has {C.shape[1]} columns, A has {n}")
        x = list(states) if states is not None else [f"{prefix}{i + 1}" for i in range(n)]
        u = list(inputs) if inputs is not None else [f"u{i + 1}" for i in range(B.shape[1])]
        d = list(disturbances) if disturbances is not None else \
            [f"d{i + 1}" for i in range(E.shape[1])]
        for label, names, mat in (("inputs", u, B), ("disturbances", d, E)):
            if len(names) != mat.shape[1]:
                raise SystemDefinitionError(f"from_linear: {len(names)} {label} names for "
                                            f"{mat.shape[1]} columns")
        if len(x) != n:
            raise SystemDefinitionError(f"from_linear: {len(x)} state names for n = {n}")
        xs, us, ds = ([real_symbol(_nm(v)) for v in names] for names in (x, u, d))
        lin = lambda M, v: sp.Matrix(M.shape[0], M.shape[1], [_num(a) for a in M.flat]) \
            * sp.Matrix(len(v), 1, v)  # noqa: E731
        f = lin(A, xs) + lin(B, us) + lin(E, ds)
        y = lin(C, xs)
        return cls(x, u, list(f), list(y), d, driving=driving, name=name)


def _nm(v: Name) -> str:
    return v.name if isinstance(v, sp.Symbol) else v


def _num(value: float) -> sp.Number:
    return sp.Integer(int(value)) if float(value).is_integer() else sp.Float(float(value))


def _array(value: Any, label: str, column: bool = False) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SystemDefinitionError(f"from_linear: {label} is not a numeric matrix") from None
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1) if column else arr.reshape(1, -1)
    if arr.ndim != 2 or not np.all(np.isfinite(arr)):
        raise SystemDefinitionError(f"from_linear: {label} must be a finite 2-D array, "
                                    f"got shape {arr.shape}")
    return arr


def _unpack_statespace(A: Any, B: Any, C: Any) -> tuple[Any, Any, Any]:
    """(A, B, C) of a continuous-time ``control.StateSpace`` passed as ``A``, if it is one."""
    if importlib.util.find_spec("control") is None:
        return A, B, C
    import control

    if not isinstance(A, control.StateSpace):
        return A, B, C
    if B is not None or C is not None:
        raise SystemDefinitionError("from_linear: with a StateSpace, leave B and C as None")
    if A.dt not in (0, None):
        raise SystemDefinitionError(f"from_linear: the StateSpace is discrete-time (dt={A.dt})")
    if np.any(np.asarray(A.D) != 0):
        raise SystemDefinitionError("from_linear: the StateSpace has a nonzero D; outputs must "
                                    "be y = C x (no feedthrough)")
    return np.asarray(A.A), np.asarray(A.B), np.asarray(A.C)
