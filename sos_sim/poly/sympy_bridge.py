"""Conversion between sympy expressions and :mod:`sos_sim.poly` polynomials (the layer's edge)."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import sympy as sp

from .errors import NotPolynomialError, PolynomialError, ShapeError, VariableError
from .polynomial import Polynomial, PolynomialMatrix


def _symbols(variables: Sequence) -> tuple[sp.Symbol, ...]:
    if isinstance(variables, str):
        raise VariableError(
            f"variables must be a sequence of Symbols or names, not the string {variables!r}"
        )
    out = []
    for v in variables:
        if isinstance(v, sp.Symbol):
            out.append(v)
        elif isinstance(v, str):
            out.append(sp.Symbol(v))
        else:
            raise VariableError(f"a variable must be a sympy Symbol or a name, got {v!r}")
    return tuple(out)


def _entry_terms(expr, gens: tuple[sp.Symbol, ...], where: str):
    if isinstance(expr, (int, np.integer)) and not isinstance(expr, (bool, np.bool_)):
        expr = sp.Integer(int(expr))
    elif isinstance(expr, (float, np.floating)):
        if not math.isfinite(float(expr)):
            raise PolynomialError(f"{where}: coefficient {float(expr)} is not finite")
        expr = sp.Float(float(expr))
    elif not isinstance(expr, sp.Basic):
        raise NotPolynomialError(
            f"{where}: expected a sympy expression or a number, got {type(expr).__name__}; "
            "parse text with sos_sim's whitelist parser first"
        )
    if expr == 0:
        return [], []
    # Variables are names: a symbol named like a variable but with other assumptions is it.
    by_name = {g.name: g for g in gens}
    rename = {
        s: by_name[s.name]
        for s in expr.free_symbols
        if isinstance(s, sp.Symbol) and not isinstance(s, sp.Dummy)
        and s.name in by_name and s != by_name[s.name]
    }
    if rename:
        expr = expr.xreplace(rename)
    # x**2.0 is x**2: integer-valued float exponents (e.g. from nsimplify or parsing "x^2.0")
    if any(_integral_float_power(e) for e in expr.atoms(sp.Pow)):
        expr = expr.replace(_integral_float_power, lambda e: sp.Pow(e.base, int(e.exp)))
    poly = expr.as_poly(*gens) if gens else None
    if poly is None:
        if not expr.free_symbols and expr.is_number:
            return [tuple()], [_real(expr, expr, where)]
        _raise_not_polynomial(expr, gens, where)
    exps, coefs = [], []
    for monom, coeff in poly.terms():
        if not coeff.is_number:
            _raise_not_polynomial(expr, gens, where)
        exps.append(monom)
        coefs.append(_real(coeff, sp.Mul(coeff, *[g**e for g, e in zip(gens, monom)]), where))
    return exps, coefs


def _integral_float_power(e) -> bool:
    return e.is_Pow and e.exp.is_Float and float(e.exp) >= 0 and float(e.exp).is_integer()


def _real(coeff, term, where: str) -> float:
    """``coeff`` as a finite float, or an error naming ``term``."""
    try:
        value = float(coeff)
    except (TypeError, ValueError):
        raise NotPolynomialError(
            f"{where}: term {term} has coefficient {coeff}, which is not a real number"
        ) from None
    if not math.isfinite(value):
        raise PolynomialError(f"{where}: the coefficient of term {term} is not finite")
    return value


def _raise_not_polynomial(expr, gens, where: str):
    names = {str(g) for g in gens}
    for term in sp.Add.make_args(sp.expand(expr)):
        extra = {str(s) for s in term.free_symbols} - names
        if extra:
            raise VariableError(
                f"{where}: term {term} uses {sorted(extra)}, which are not declared variables "
                f"{sorted(names)}; declare them or substitute numbers for them"
            )
        if term.as_poly(*gens) is None if gens else not term.is_number:
            raise NotPolynomialError(
                f"{where}: term {term} is not a polynomial in {sorted(names)}; lift or bound "
                "non-polynomial functions before building the program"
            )
    raise NotPolynomialError(f"{where}: {expr} is not a polynomial in {sorted(names)}")


def from_sympy(expr, variables: Sequence) -> PolynomialMatrix:
    """A :class:`Polynomial` (scalar expression) or :class:`PolynomialMatrix` (sympy Matrix).

    Every free symbol must be one of ``variables``; coefficients must be numbers.
    """
    gens = _symbols(variables)
    names = tuple(str(g) for g in gens)
    if len(set(names)) != len(names):
        raise VariableError(f"duplicate variable names in {names}")
    nv = len(gens)
    if isinstance(expr, (sp.MatrixBase, np.ndarray)) or (
        isinstance(expr, (list, tuple)) and expr and isinstance(expr[0], (list, tuple))
    ):
        grid = _grid(expr)
        rows, cols = len(grid), len(grid[0]) if grid else 0
        all_exps, all_coefs, idx = [], [], []
        for i in range(rows):
            for j in range(cols):
                e, c = _entry_terms(grid[i][j], gens, f"entry ({i}, {j})")
                all_exps.extend(e)
                all_coefs.extend(c)
                idx.extend([(i, j)] * len(e))
        t = len(all_exps)
        coefs = np.zeros((t, rows, cols))
        if t:
            ii, jj = np.array(idx).T
            coefs[np.arange(t), ii, jj] = all_coefs
        exps = np.array(all_exps, dtype=np.int64).reshape(t, nv) if t else np.zeros((0, nv))
        return PolynomialMatrix(names, exps, coefs)
    exps, coefs = _entry_terms(expr, gens, "expression")
    arr = np.array(exps, dtype=np.int64).reshape(len(exps), nv) if exps else np.zeros((0, nv))
    if exps and nv == 0:
        arr = np.zeros((len(exps), 0), dtype=np.int64)
    return Polynomial(names, arr, np.array(coefs, dtype=float))


def _grid(expr) -> list[list]:
    """Entries of a matrix-like ``expr`` as rows, without sympifying them (no strings parsed)."""
    if isinstance(expr, sp.MatrixBase):
        return [[expr[i, j] for j in range(expr.cols)] for i in range(expr.rows)]
    if isinstance(expr, np.ndarray):
        if expr.ndim == 1:
            expr = expr.reshape(-1, 1)
        if expr.ndim != 2:
            raise ShapeError(f"a polynomial matrix must be 2-D, got an array of shape {expr.shape}")
        return [list(row) for row in expr]
    if any(not isinstance(row, (list, tuple)) for row in expr) or len({len(r) for r in expr}) != 1:
        raise ShapeError("a nested list must be a list of rows of equal length")
    return [list(row) for row in expr]


def to_sympy(p: PolynomialMatrix, symbols: Sequence | None = None):
    """The sympy expression (or Matrix) of ``p``; ``symbols`` default to plain Symbols by name."""
    gens = _symbols(symbols) if symbols is not None else tuple(sp.Symbol(v) for v in p.variables)
    if len(gens) != len(p.variables):
        raise VariableError(f"need {len(p.variables)} symbols, got {len(gens)}")
    if len(set(gens)) != len(gens):
        raise VariableError(f"duplicate symbols in {gens}")
    monos = [sp.Mul(*[g**int(e) for g, e in zip(gens, row)]) for row in p.exponents]

    def entry(coefs: np.ndarray):
        return sp.Add(*[sp.Float(c) * m if c != int(c) else sp.Integer(int(c)) * m
                        for c, m in zip(coefs, monos) if c != 0])

    if p.is_scalar:
        return entry(p.coefficients)
    r, c = p.shape
    return sp.Matrix(r, c, lambda i, j: entry(p.coefficients[:, i, j]))
