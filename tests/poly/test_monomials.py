"""Tests of the exponent-matrix utilities in ``sos_sim.poly.monomials``."""

from __future__ import annotations

from collections import defaultdict
from math import comb

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sos_sim.poly import PolynomialError, monomials_up_to
from sos_sim.poly import monomials as mono

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def graded_key(row) -> tuple:
    """The documented graded order: total degree, then lexicographic (first variable first)."""
    row = tuple(int(e) for e in row)
    return (sum(row), row)


@st.composite
def exponent_arrays(draw, max_rows: int = 12, max_exp: int = 4, min_vars: int = 0):
    nv = draw(st.integers(min_vars, 3))
    t = draw(st.integers(0, max_rows))
    # a narrow range some of the time, so that duplicate rows are common
    hi = draw(st.sampled_from([1, max_exp]))
    return draw(arrays(np.int64, (t, nv), elements=st.integers(0, hi)))


# --------------------------------------------------------------------------- monomials_up_to
@pytest.mark.parametrize("nvars", [0, 1, 2, 3, 4])
@pytest.mark.parametrize("degree", [0, 1, 2, 3, 5])
def test_monomials_up_to_count_is_binomial(nvars, degree):
    rows = monomials_up_to(nvars, degree)
    assert rows.shape == (comb(nvars + degree, degree), nvars)
    assert rows.dtype == np.int64


@pytest.mark.parametrize("nvars", [1, 2, 3])
@pytest.mark.parametrize("degree,min_degree", [(3, 1), (4, 2), (2, 2), (3, 0)])
def test_monomials_up_to_min_degree_count(nvars, degree, min_degree):
    rows = monomials_up_to(nvars, degree, min_degree)
    below = comb(nvars + min_degree - 1, min_degree - 1) if min_degree > 0 else 0
    assert rows.shape[0] == comb(nvars + degree, degree) - below
    deg = rows.sum(axis=1)
    assert deg.min() == min_degree and deg.max() == degree


@given(nvars=st.integers(0, 4), degree=st.integers(-2, 5), min_degree=st.integers(-1, 5))
@SETTINGS
def test_monomials_up_to_is_all_distinct_rows_in_graded_order(nvars, degree, min_degree):
    rows = monomials_up_to(nvars, degree, min_degree)
    assert rows.ndim == 2 and rows.shape[1] == nvars
    keys = [graded_key(r) for r in rows]
    assert keys == sorted(keys)
    assert len(set(keys)) == len(keys)
    # exactly the exponent vectors with degree in range
    expected = {
        k
        for k in np.ndindex(*([max(degree, 0) + 1] * nvars))
        if max(min_degree, 0) <= sum(k) <= degree
    } if degree >= 0 else set()
    assert {tuple(int(e) for e in r) for r in rows} == expected


def test_monomials_up_to_known_order():
    assert monomials_up_to(2, 2).tolist() == [[0, 0], [0, 1], [1, 0], [0, 2], [1, 1], [2, 0]]
    assert monomials_up_to(1, 3, 2).tolist() == [[2], [3]]
    assert monomials_up_to(2, -1).shape == (0, 2)
    assert monomials_up_to(2, 1, 2).shape == (0, 2)
    assert monomials_up_to(0, 3).shape == (1, 0)  # just the constant monomial


# --------------------------------------------------------------------------- graded_order
@given(exps=exponent_arrays())
@SETTINGS
def test_graded_order_sorts_by_degree_then_lex(exps):
    order = mono.graded_order(exps)
    assert sorted(order.tolist()) == list(range(exps.shape[0]))
    keys = [graded_key(exps[i]) for i in order]
    assert keys == sorted(keys)


# --------------------------------------------------------------------------- row_keys / unique_rows
@given(exps=exponent_arrays())
@SETTINGS
def test_row_keys_equal_exactly_when_rows_equal(exps):
    keys = mono.row_keys(exps)
    assert keys.shape == (exps.shape[0],)
    for i in range(exps.shape[0]):
        for j in range(exps.shape[0]):
            assert (keys[i] == keys[j]) == bool(np.array_equal(exps[i], exps[j]))


def test_row_keys_large_exponents_fall_back_to_unique(monkeypatch):
    big = 2**40
    exps = np.array(
        [[big, 0, 1], [0, big, 1], [big, 0, 1], [1, 0, big], [0, big, 1], [big, big, big]],
        dtype=np.int64,
    )
    calls = []
    real_unique = np.unique

    def spy(*args, **kwargs):
        calls.append(kwargs)
        return real_unique(*args, **kwargs)

    monkeypatch.setattr(mono.np, "unique", spy)
    keys = mono.row_keys(exps)
    monkeypatch.undo()
    assert calls and calls[0].get("axis") == 0  # the base ** nv >= 2**62 branch was taken
    for i in range(len(exps)):
        for j in range(len(exps)):
            assert (keys[i] == keys[j]) == bool(np.array_equal(exps[i], exps[j]))
    distinct, inverse = mono.unique_rows(exps)
    assert distinct.shape == (4, 3)
    np.testing.assert_array_equal(distinct[inverse], exps)
    keys_sorted = [graded_key(r) for r in distinct]
    assert keys_sorted == sorted(keys_sorted)


def test_row_keys_many_variables_fall_back():
    # base 5, 30 variables: 5**30 > 2**62, so the weighted-sum key would overflow
    rng = np.random.default_rng(0)
    exps = rng.integers(0, 5, size=(40, 30))
    exps = np.vstack([exps, exps[:10]])
    keys = mono.row_keys(exps)
    assert np.unique(keys).size == np.unique(exps, axis=0).shape[0]
    np.testing.assert_array_equal(keys[40:], keys[:10])


def test_row_keys_no_variables():
    np.testing.assert_array_equal(mono.row_keys(np.zeros((3, 0), dtype=np.int64)), [0, 0, 0])


@given(exps=exponent_arrays())
@SETTINGS
def test_unique_rows(exps):
    distinct, inverse = mono.unique_rows(exps)
    assert distinct.shape[1] == exps.shape[1]
    assert inverse.shape == (exps.shape[0],)
    expected = sorted({tuple(int(e) for e in r) for r in exps}, key=graded_key)
    assert [tuple(int(e) for e in r) for r in distinct] == expected
    if exps.shape[0]:
        np.testing.assert_array_equal(distinct[inverse], exps)


@given(exps=exponent_arrays(), data=st.data())
@SETTINGS
def test_aggregation_matrix_sums_duplicate_rows(exps, data):
    coefs = data.draw(
        arrays(np.float64, (exps.shape[0],), elements=st.integers(-5, 5).map(float))
    )
    distinct, inverse = mono.unique_rows(exps)
    agg = mono.aggregation_matrix(inverse, distinct.shape[0])
    assert agg.shape == (distinct.shape[0], exps.shape[0])
    summed = agg @ coefs
    expected = defaultdict(float)
    for row, c in zip(exps, coefs):
        expected[tuple(int(e) for e in row)] += c
    got = {tuple(int(e) for e in r): v for r, v in zip(distinct, summed)}
    assert got == dict(expected)


# --------------------------------------------------------------------------- small helpers
@given(data=st.data())
@SETTINGS
def test_pairwise_sums(data):
    nv = data.draw(st.integers(0, 3))
    a = data.draw(arrays(np.int64, (data.draw(st.integers(0, 4)), nv), elements=st.integers(0, 4)))
    b = data.draw(arrays(np.int64, (data.draw(st.integers(0, 4)), nv), elements=st.integers(0, 4)))
    out = mono.pairwise_sums(a, b)
    assert out.shape == (a.shape[0] * b.shape[0], nv)
    for i in range(a.shape[0]):
        for j in range(b.shape[0]):
            np.testing.assert_array_equal(out[i * b.shape[0] + j], a[i] + b[j])


def test_remap_and_merge_variables():
    exps = np.array([[1, 2], [3, 0]])
    out = mono.remap_columns(exps, ("x", "y"), ("z", "y", "x"))
    np.testing.assert_array_equal(out, [[0, 2, 1], [0, 0, 3]])
    assert mono.remap_columns(exps, ("x", "y"), ("x", "y")) is exps
    assert mono.merge_variables(("x", "y"), ("z", "x")) == ("x", "y", "z")
    assert mono.merge_variables(("x",), ("x",)) == ("x",)
    assert mono.merge_variables((), ("a", "b")) == ("a", "b")


def test_as_exponents_validation():
    assert mono.as_exponents([[1, 2]], 2).dtype == np.int64
    assert mono.as_exponents([], 0).shape == (0, 0)
    assert mono.as_exponents([], 2).shape == (0, 2)
    assert mono.as_exponents(np.array([[2.0, 1.0]]), 2).tolist() == [[2, 1]]
    with pytest.raises(PolynomialError, match="shape"):
        mono.as_exponents([[1, 2, 3]], 2)
    with pytest.raises(PolynomialError, match="non-negative"):
        mono.as_exponents([[1, -1]], 2)
    with pytest.raises(PolynomialError, match="integers"):
        mono.as_exponents([[1.5, 0]], 2)  # not silently truncated to 1
    with pytest.raises(ValueError):  # the layer's errors are ValueErrors
        mono.as_exponents([[1]], 2)
