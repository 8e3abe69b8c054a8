"""Exponent-matrix utilities shared by every polynomial type.

A set of monomials in ``nv`` variables is an integer array of shape ``(T, nv)``; row ``t`` holds
the exponents of monomial ``t``.  Everything here is vectorised over rows.
"""

from __future__ import annotations

from itertools import combinations_with_replacement

import numpy as np
import scipy.sparse as sps

from .errors import PolynomialError

EXPONENT_DTYPE = np.int64


def as_exponents(exponents: np.ndarray | list, nvars: int) -> np.ndarray:
    """Return ``exponents`` as a C-contiguous ``(T, nvars)`` int64 array, checking signs and shape."""
    raw = np.asarray(exponents)
    if raw.dtype.kind == "f" and raw.size and not np.all(np.isfinite(raw) & (raw == np.round(raw))):
        raise PolynomialError("exponents must be non-negative integers")
    arr = raw.astype(EXPONENT_DTYPE) if raw.size else np.asarray(exponents, dtype=EXPONENT_DTYPE)
    if arr.ndim == 1 and arr.size == 0:  # ``[]``: no monomials
        arr = arr.reshape(0, nvars)
    if arr.ndim != 2 or arr.shape[1] != nvars:
        raise PolynomialError(f"exponents must have shape (T, {nvars}), got {arr.shape}")
    if arr.size and arr.min() < 0:
        raise PolynomialError("exponents must be non-negative integers")
    return np.ascontiguousarray(arr)


def row_keys(exponents: np.ndarray) -> np.ndarray:
    """One integer key per row, equal exactly when rows are equal (within this array's range)."""
    t, nv = exponents.shape
    if nv == 0:
        return np.zeros(t, dtype=np.int64)
    base = int(exponents.max(initial=0)) + 1
    if base ** nv < 2**62:
        weights = base ** np.arange(nv, dtype=np.int64)
        return exponents @ weights
    _, inverse = np.unique(exponents, axis=0, return_inverse=True)
    return inverse.reshape(-1).astype(np.int64)


def unique_rows(exponents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct rows (in graded order) and, for every input row, the index of its distinct row."""
    if exponents.shape[0] == 0:
        return exponents.copy(), np.zeros(0, dtype=np.int64)
    keys = row_keys(exponents)
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    distinct = exponents[first]
    order = graded_order(distinct)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return distinct[order], rank[inverse.reshape(-1)]


def graded_order(exponents: np.ndarray) -> np.ndarray:
    """Permutation sorting rows by total degree, then lexicographically (first variable first)."""
    if exponents.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    keys = [exponents[:, j] for j in range(exponents.shape[1] - 1, -1, -1)]
    keys.append(exponents.sum(axis=1))
    return np.lexsort(keys)


def aggregation_matrix(inverse: np.ndarray, n_unique: int) -> sps.csr_matrix:
    """Sparse 0/1 matrix summing input rows into their distinct rows (``n_unique × T``)."""
    t = inverse.size
    return sps.csr_matrix(
        (np.ones(t), (inverse, np.arange(t))), shape=(n_unique, t)
    )


def pairwise_sums(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exponents of all products ``a[i] * b[j]``, row ``i * len(b) + j``."""
    return (a[:, None, :] + b[None, :, :]).reshape(a.shape[0] * b.shape[0], a.shape[1])


def monomials_up_to(nvars: int, degree: int, min_degree: int = 0) -> np.ndarray:
    """All exponent rows of total degree in ``[min_degree, degree]``, graded order."""
    if degree < 0 or degree < min_degree:
        return np.zeros((0, nvars), dtype=EXPONENT_DTYPE)
    rows = []
    for d in range(max(min_degree, 0), degree + 1):
        for combo in combinations_with_replacement(range(nvars), d):
            row = np.zeros(nvars, dtype=EXPONENT_DTYPE)
            np.add.at(row, list(combo), 1)
            rows.append(row)
    if not rows:
        return np.zeros((0, nvars), dtype=EXPONENT_DTYPE)
    out = np.array(rows, dtype=EXPONENT_DTYPE).reshape(len(rows), nvars)
    return out[graded_order(out)]


def remap_columns(exponents: np.ndarray, source: tuple[str, ...], target: tuple[str, ...]) -> np.ndarray:
    """Express exponents over ``source`` variables as exponents over ``target`` (a superset)."""
    if source == target:
        return exponents
    position = {name: i for i, name in enumerate(target)}
    out = np.zeros((exponents.shape[0], len(target)), dtype=EXPONENT_DTYPE)
    for j, name in enumerate(source):
        out[:, position[name]] = exponents[:, j]
    return out


def merge_variables(a: tuple[str, ...], b: tuple[str, ...]) -> tuple[str, ...]:
    """``a`` followed by the names of ``b`` that are not in ``a``."""
    if a == b:
        return a
    seen = set(a)
    return a + tuple(name for name in b if name not in seen)
