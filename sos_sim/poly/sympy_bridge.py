"""Conversion between sympy expressions and :mod:`sos_sim.poly` polynomials (the layer's edge)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import sympy as sp

from .errors import NotPolynomialError, VariableError
from .polynomial import Polynomial, PolynomialMatrix


def _symbols(variables: Sequence) -> tuple[sp.Symbol, ...]:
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
    if isinstance(expr, (int, float, np.integer, np.floating)) and not isinstance(expr, bool):
        expr = sp.Float(float(expr)) if float(expr) != int(expr) else sp.Integer(int(expr))
    elif not isinstance(expr, sp.Basic):
        raise NotPolynomialError(
            f"{where}: expected a sympy expression or a number, got {type(expr).__name__}; "
            "parse text with sos_sim's whitelist parser first"
        )
    if expr == 0:
        return [], []
    poly = expr.as_poly(*gens) if gens else None
    if poly is None:
        if not expr.free_symbols and expr.is_number:
            return [tuple()], [float(expr)]
        _raise_not_polynomial(expr, gens, where)
    exps, coefs = [], []
    for monom, coeff in poly.terms():
        if not coeff.is_number:
            _raise_not_polynomial(expr, gens, where)
        exps.append(monom)
        coefs.append(float(coeff))
    return exps, coefs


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
    nv = len(gens)
    if isinstance(expr, (sp.MatrixBase, np.ndarray)) or (
        isinstance(expr, (list, tuple)) and expr and isinstance(expr[0], (list, tuple))
    ):
        mat = sp.Matrix(expr)
        rows, cols = mat.shape
        all_exps, all_coefs, idx = [], [], []
        for i in range(rows):
            for j in range(cols):
                e, c = _entry_terms(mat[i, j], gens, f"entry ({i}, {j})")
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


def to_sympy(p: PolynomialMatrix, symbols: Sequence | None = None):
    """The sympy expression (or Matrix) of ``p``; ``symbols`` default to plain Symbols by name."""
    gens = _symbols(symbols) if symbols is not None else tuple(sp.Symbol(v) for v in p.variables)
    if len(gens) != len(p.variables):
        raise VariableError(f"need {len(p.variables)} symbols, got {len(gens)}")
    monos = [sp.Mul(*[g**int(e) for g, e in zip(gens, row)]) for row in p.exponents]

    def entry(coefs: np.ndarray):
        return sp.Add(*[sp.Float(c) * m if c != int(c) else sp.Integer(int(c)) * m
                        for c, m in zip(coefs, monos) if c != 0])

    if p.is_scalar:
        return entry(p.coefficients)
    r, c = p.shape
    return sp.Matrix(r, c, lambda i, j: entry(p.coefficients[:, i, j]))
