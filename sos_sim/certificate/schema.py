"""Validation of a loaded JSON object against certificate format v1.

Every error names the JSON path of the field (``$.problem.sigma2.driving[2][0]``), what was
expected and what was found.  Unknown fields are ignored, as the format requires.  The result is
a :class:`~.model.Certificate` with expressions parsed (parameters folded in) and the W/Y terms
as numpy arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .acceptance import UNBOUNDED_LAW, UnboundedLaw
from .errors import CertificateExpressionError, CertificateSchemaError, short
from .expression import MAX_EXPONENT, Call, Node, Var, is_valid_name, parse_expression
from .model import (Certificate, Constants, Domain, MatrixVariable, PolyMatrix, Problem,
                    SystemSpec)

FORMAT = "sos-sim/similarity-certificate"
VERSION = 1
SYMMETRY_RTOL = 1e-9
_MISSING = "nothing (the field is missing)"


@dataclass(frozen=True)
class UnsafeNumber:
    """Placeholder the reader puts where JSON had NaN, Infinity, 1e400 or a huge integer."""

    text: str


def _field(obj: dict, key: str, path: str, default: Any = _MISSING) -> Any:
    if key in obj:
        return obj[key]
    if default is _MISSING:
        raise CertificateSchemaError(f"{path}.{key}", "a required field", _MISSING)
    return default


def _object(value: Any, path: str) -> dict:
    if not isinstance(value, dict):
        raise CertificateSchemaError(path, "an object", value)
    return value


def _list(value: Any, path: str, what: str = "an array") -> list:
    if not isinstance(value, list):
        raise CertificateSchemaError(path, what, value)
    return value


def _number(value: Any, path: str) -> float:
    if isinstance(value, UnsafeNumber):
        raise CertificateSchemaError(path, "a finite number", f"{short(value.text, 40)} (not a "
                                     "finite double; the format allows finite numbers only)")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CertificateSchemaError(path, "a finite number", value)
    try:
        out = float(value)
    except OverflowError:
        out = math.inf
    if not math.isfinite(out):
        raise CertificateSchemaError(path, "a finite number", short(value, 40))
    return out


def _string(value: Any, path: str) -> str:
    if not isinstance(value, str):
        raise CertificateSchemaError(path, "a string", value)
    return value


def _names(value: Any, path: str, seen: dict[str, str]) -> tuple[str, ...]:
    out = []
    for i, name in enumerate(_list(value, path, "an array of names")):
        where = f"{path}[{i}]"
        if not is_valid_name(name):
            raise CertificateSchemaError(where, "a name (an identifier other than a function "
                                         "name or pi)", name)
        if name in seen:
            raise CertificateSchemaError(where, "a name not used before (state, input and "
                                         "disturbance names are unique across both systems)",
                                         f"{name!r}, already used at {seen[name]}")
        seen[name] = where
        out.append(name)
    return tuple(out)


def _expression(value: Any, path: str, names: set[str], constants: dict[str, float]) -> Node:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = repr(_number(value, path))
    if not isinstance(value, str):
        raise CertificateSchemaError(path, "an expression (a string)", value)
    try:
        return parse_expression(value, names, constants)
    except CertificateExpressionError as exc:
        raise CertificateExpressionError(str(exc), path=path) from None


def _matrix(value: Any, path: str, rows: int, cols: int) -> np.ndarray:
    rows_list = _list(value, path, f"a {rows} x {cols} matrix (an array of rows)")
    if len(rows_list) != rows:
        raise CertificateSchemaError(path, f"a {rows} x {cols} matrix ({rows} rows)",
                                     f"{len(rows_list)} rows")
    out = np.empty((rows, cols))
    for i, row in enumerate(rows_list):
        row = _list(row, f"{path}[{i}]", f"a row of {cols} numbers")
        if len(row) != cols:
            raise CertificateSchemaError(f"{path}[{i}]", f"a row of {cols} numbers",
                                         f"{len(row)} entries")
        for j, v in enumerate(row):
            out[i, j] = v if type(v) is float and math.isfinite(v) else _number(v, f"{path}[{i}][{j}]")
    return out


def _system(value: Any, path: str, seen: dict[str, str], driving: bool) -> SystemSpec:
    obj = _object(value, path)
    states = _names(_field(obj, "states", path), f"{path}.states", seen)
    if not states:
        raise CertificateSchemaError(f"{path}.states", "at least one state", "an empty array")
    inputs = _names(_field(obj, "inputs", path), f"{path}.inputs", seen)
    dists = _names(_field(obj, "disturbances", path), f"{path}.disturbances", seen)
    params: dict[str, float] = {}
    for key, v in _object(_field(obj, "parameters", path), f"{path}.parameters").items():
        if not is_valid_name(key) or key in seen:
            raise CertificateSchemaError(f"{path}.parameters.{key}", "a parameter name that is "
                                         "an identifier and not a state, input or disturbance",
                                         repr(key))
        params[key] = _number(v, f"{path}.parameters.{key}")
    variables = set(states) | set(inputs) | set(dists)
    dyn = _list(_field(obj, "dynamics", path), f"{path}.dynamics")
    if len(dyn) != len(states):
        raise CertificateSchemaError(f"{path}.dynamics", f"{len(states)} expressions (one per "
                                     "state)", f"{len(dyn)}")
    dynamics = tuple(_expression(e, f"{path}.dynamics[{i}]", variables, params)
                     for i, e in enumerate(dyn))
    outs = _list(_field(obj, "outputs", path), f"{path}.outputs")
    outputs = tuple(_expression(e, f"{path}.outputs[{i}]", set(states), params)
                    for i, e in enumerate(outs))
    ed = None
    if driving:
        rows = _list(_field(obj, "driving", path), f"{path}.driving", "an n2 x qd matrix")
        if len(rows) != len(states) or not rows:
            raise CertificateSchemaError(f"{path}.driving", f"{len(states)} rows (one per "
                                         "state)", f"{len(rows)} rows")
        qd = len(_list(rows[0], f"{path}.driving[0]", "a row of expressions"))
        if qd == 0:
            raise CertificateSchemaError(f"{path}.driving[0]", "at least one column", "none")
        ed_rows = []
        for i, row in enumerate(rows):
            row = _list(row, f"{path}.driving[{i}]", "a row of expressions")
            if len(row) != qd:
                raise CertificateSchemaError(f"{path}.driving[{i}]", f"{qd} entries (as row 0)",
                                             f"{len(row)}")
            ed_rows.append(tuple(_expression(e, f"{path}.driving[{i}][{j}]", set(states), params)
                                 for j, e in enumerate(row)))
        ed = tuple(ed_rows)
    return SystemSpec(states, inputs, dists, params, dynamics, outputs, ed)


def _domain(value: Any, path: str, names: set[str], params: dict[str, float]) -> Domain:
    obj = _object(value, path)
    box: dict[str, tuple[float, float]] = {}
    for key, bounds in _object(_field(obj, "box", path, {}), f"{path}.box").items():
        where = f"{path}.box.{key}"
        if key not in names:
            raise CertificateSchemaError(where, "the name of a state, input or disturbance",
                                         repr(key))
        pair = _list(bounds, where, "[low, high]")
        if len(pair) != 2:
            raise CertificateSchemaError(where, "[low, high]", pair)
        lo, hi = _number(pair[0], f"{where}[0]"), _number(pair[1], f"{where}[1]")
        if lo > hi:
            raise CertificateSchemaError(where, "low <= high", f"[{lo!r}, {hi!r}]")
        box[key] = (lo, hi)
    cons = _list(_field(obj, "constraints", path, []), f"{path}.constraints")
    law = _unbounded(_field(obj, "unbounded", path, None), f"{path}.unbounded")
    return Domain(box, tuple(_expression(g, f"{path}.constraints[{i}]", names, params)
                             for i, g in enumerate(cons)), law)


def _unbounded(value: Any, path: str) -> UnboundedLaw:
    """The sampling law of unbounded names (absent: :data:`UNBOUNDED_LAW`)."""
    if value is None:
        return UNBOUNDED_LAW
    obj = _object(value, path)
    law = _field(obj, "law", path)
    if law != "normal":
        raise CertificateSchemaError(f"{path}.law", '"normal" (the only law of format v1)', law)
    scale = _number(_field(obj, "scale", path), f"{path}.scale")
    if not scale > 0:
        raise CertificateSchemaError(f"{path}.scale", "a standard deviation > 0", scale)
    return UnboundedLaw(law, scale)


def _variable(value: Any, path: str, states: set[str]) -> MatrixVariable:
    text = _string(value, path)
    expected = "a state name or sin(NAME) / cos(NAME) of a state"
    try:
        node = parse_expression(text, states)
    except CertificateExpressionError as exc:
        raise CertificateSchemaError(path, expected, f"{short(text)} ({exc})") from None
    if isinstance(node, Var):
        return MatrixVariable(text, "state", node.name)
    if isinstance(node, Call) and node.func in ("sin", "cos") and isinstance(node.arg, Var):
        return MatrixVariable(text, node.func, node.arg.name)
    raise CertificateSchemaError(path, expected, short(text))


def _poly_matrix(value: Any, path: str, rows: int, cols: int, states: set[str]) -> PolyMatrix:
    obj = _object(value, path)
    variables = tuple(_variable(v, f"{path}.variables[{i}]", states)
                      for i, v in enumerate(_list(_field(obj, "variables", path),
                                                  f"{path}.variables")))
    if len({(v.kind, v.state) for v in variables}) != len(variables):
        raise CertificateSchemaError(f"{path}.variables", "distinct variables",
                                     [v.text for v in variables])
    shape = _field(obj, "shape", path)
    if not isinstance(shape, list) or [type(s) for s in shape] != [int, int] \
            or shape != [rows, cols]:
        raise CertificateSchemaError(f"{path}.shape", f"[{rows}, {cols}]", shape)
    terms = _list(_field(obj, "terms", path), f"{path}.terms")
    exps = np.zeros((len(terms), len(variables)), dtype=np.int64)
    coefs = np.empty((len(terms), rows, cols))
    for t, term in enumerate(terms):
        where = f"{path}.terms[{t}]"
        term = _object(term, where)
        e = _list(_field(term, "exponent", where), f"{where}.exponent")
        if len(e) != len(variables):
            raise CertificateSchemaError(f"{where}.exponent", f"{len(variables)} exponents (one "
                                         "per variable)", f"{len(e)}")
        for j, k in enumerate(e):
            if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k <= MAX_EXPONENT:
                raise CertificateSchemaError(f"{where}.exponent[{j}]", "an integer from 0 to "
                                             f"{MAX_EXPONENT}", k)
            exps[t, j] = k
        coefs[t] = _matrix(_field(term, "coefficients", where), f"{where}.coefficients",
                           rows, cols)
    return PolyMatrix(variables, (rows, cols), exps, coefs)


def _check_symmetric(W: PolyMatrix, path: str) -> PolyMatrix:
    """Sum terms with equal exponents, check symmetry to SYMMETRY_RTOL, then symmetrise."""
    if not len(W.coefficients):
        return W
    scale = max(float(np.abs(W.coefficients).max()), np.finfo(float).tiny)
    _, inverse = np.unique(W.exponents, axis=0, return_inverse=True)
    summed = np.zeros((inverse.max() + 1, *W.shape))
    np.add.at(summed, inverse.ravel(), W.coefficients)
    asym = np.abs(summed - summed.transpose(0, 2, 1)).max(axis=(1, 2))
    worst = int(np.argmax(asym))
    if asym[worst] > SYMMETRY_RTOL * scale:
        t = int(np.flatnonzero(inverse.ravel() == worst)[0])
        raise CertificateSchemaError(f"{path}.terms[{t}].coefficients", "a symmetric matrix "
                                     f"(|C - C^T| <= {SYMMETRY_RTOL:g} x max|C|)",
                                     f"an asymmetry of {asym[worst]:.3g} (max|C| = {scale:.3g})")
    sym = (W.coefficients + W.coefficients.transpose(0, 2, 1)) / 2
    return PolyMatrix(W.variables, W.shape, W.exponents, sym)


def validate_certificate(data: Any) -> Certificate:
    """Check ``data`` (a JSON object) against format v1 and return the parsed certificate."""
    root = _object(data, "$")
    fmt = _field(root, "format", "$")
    if fmt != FORMAT:
        raise CertificateSchemaError("$.format", repr(FORMAT), fmt)
    version = _field(root, "version", "$")
    if isinstance(version, bool) or version != VERSION:
        raise CertificateSchemaError("$.version", f"{VERSION} (this reader knows version "
                                     f"{VERSION} only)", version)
    problem = _object(_field(root, "problem", "$"), "$.problem")
    seen: dict[str, str] = {}
    s1 = _system(_field(problem, "sigma1", "$.problem"), "$.problem.sigma1", seen, False)
    s2 = _system(_field(problem, "sigma2", "$.problem"), "$.problem.sigma2", seen, True)
    for key in ("inputs", "outputs"):
        if len(getattr(s1, key)) != len(getattr(s2, key)):
            raise CertificateSchemaError(f"$.problem.sigma2.{key}", f"{len(getattr(s1, key))} "
                                         f"{key} (as many as sigma1)", f"{len(getattr(s2, key))}")
    shared = {k: v for k, v in s1.parameters.items() if s2.parameters.get(k, v) == v}
    shared.update({k: v for k, v in s2.parameters.items() if s1.parameters.get(k, v) == v})
    shared = {k: v for k, v in shared.items() if k not in seen}  # constraints: names win
    domain = _domain(_field(problem, "domain", "$.problem"), "$.problem.domain", set(seen),
                     shared)
    n1, n2 = len(s1.states), len(s2.states)
    # Optional always: the claim (Theorem 1's LMI) does not involve P; only the driving input
    # and the bound b do, and whoever evaluates those (simulate) asks for P when it is missing.
    emb = _field(problem, "embedding", "$.problem", None)
    embedding = None if emb is None else _matrix(emb, "$.problem.embedding", n2, n1)
    prob = Problem(s1, s2, domain, embedding)

    cobj = _object(_field(root, "constants", "$"), "$.constants")
    constants = Constants(*(_number(_field(cobj, k, "$.constants"), f"$.constants.{k}")
                            for k in ("gamma", "delta", "mu", "eta")))
    states, n, qd = set(prob.states), n1 + n2, prob.sizes["qd"]
    W = _check_symmetric(_poly_matrix(_field(root, "W", "$"), "$.W", n, n, states), "$.W")
    Y = _poly_matrix(_field(root, "Y", "$"), "$.Y", qd, n, states)
    method = _object(_field(root, "method", "$"), "$.method")
    _string(_field(method, "kind", "$.method"), "$.method.kind")
    for key in ("solver", "status"):
        if key in method:
            _string(method[key], f"$.method.{key}")
    if "solve_seconds" in method:
        _number(method["solve_seconds"], "$.method.solve_seconds")
    version_text = root.get("sos_sim_version")
    if version_text is not None:
        _string(version_text, "$.sos_sim_version")
    return Certificate(prob, constants, W, Y, dict(method), root, VERSION, version_text)
