"""Gram bases: half-degree candidates, Newton polytope pruning and diagonal consistency."""

from __future__ import annotations

from math import comb

import numpy as np
import pytest
import sympy as sp

from sos_sim.sos import SOSProgram, full_basis, newton_basis
from sos_sim.sos.basis import MonomialBasis, diagonal_consistency, in_hull

x, y = sp.symbols("x y")
XY = ("x", "y")


def rows(basis: MonomialBasis) -> set[tuple[int, ...]]:
    return {tuple(int(v) for v in e) for e in basis.exponents}


# ---------------------------------------------------------------------- Newton polytope
def test_motzkin_newton_basis():
    # supp = {x⁴y², x²y⁴, x²y², 1}: conv is the triangle (0,0), (4,2), (2,4)
    support = np.array([[4, 2], [2, 4], [2, 2], [0, 0]])
    basis = newton_basis(XY, [support])
    assert rows(basis) == {(0, 0), (1, 1), (1, 2), (2, 1)}
    assert basis.size == 4 and basis.n_blocks == 1
    assert basis.choice["diagonal_removed"] == 0
    assert basis.choice["candidates"] - basis.choice["newton_removed"] == 4


def test_motzkin_basis_through_the_program():
    prog = SOSProgram([x, y])
    con = prog.add_sos(x**4 * y**2 + x**2 * y**4 - 3 * x**2 * y**2 + 1)
    assert con.basis.labels() == ["1", "x*y", "x*y^2", "x^2*y"]
    assert con.gram.k == 4


def test_newton_drops_the_cross_monomial():
    # x⁴ − 3x² + y² + 1: 2·(1, 1) = (2, 2) is outside conv{(0,0), (2,0), (4,0), (0,2)}
    prog = SOSProgram([x, y])
    con = prog.add_sos(x**4 - 3 * x**2 + y**2 + 1)
    assert rows(con.basis) == {(0, 0), (0, 1), (1, 0), (2, 0)}
    assert con.basis.choice["newton_removed"] == 1


def test_lowest_degree_bounds_the_basis():
    # x² + x⁴ has no constant term, so 1 is not in the basis
    basis = newton_basis(("x",), [np.array([[2], [4]])])
    assert rows(basis) == {(1,), (2,)}


def test_univariate_full_range():
    basis = newton_basis(("x",), [np.array([[0], [6]])])
    assert rows(basis) == {(0,), (1,), (2,), (3,)}  # every 2α lies on [0, 6]


def test_basis_is_empty_without_an_even_corner():
    basis = newton_basis(XY, [np.array([[1, 1]])])  # x*y alone: no α with 2α = (1, 1)
    assert basis.size == 0


# ---------------------------------------------------------------------- diagonal consistency
def test_diagonal_consistency_removes_an_isolated_square():
    # x⁴ + x²y⁴ + y²: Newton keeps x*y (2·(1,1) = (2,2) lies in the triangle), but x²y² is not in
    # the support and no two other candidates multiply to it, so its Gram row must vanish.
    support = np.array([[4, 0], [2, 4], [0, 2]])
    basis = newton_basis(XY, [support])
    assert rows(basis) == {(0, 1), (2, 0), (1, 2)}
    assert basis.choice["diagonal_removed"] == 1
    assert "1 by diagonal consistency" in basis.describe()


def test_diagonal_consistency_directly():
    cand = np.array([[0, 0], [1, 0], [2, 0]])
    kept, removed = diagonal_consistency(cand, np.array([[0, 0], [4, 0]]))
    assert removed == 0  # x² = 1·x² is a product of two other candidates
    np.testing.assert_array_equal(kept, cand)
    kept, removed = diagonal_consistency(np.array([[0, 0], [1, 0]]), np.array([[0, 0]]))
    assert removed == 1
    np.testing.assert_array_equal(kept, [[0, 0]])


def test_diagonal_consistency_iterates():
    # candidates 1, x, x²; support {1}: x⁴ is absent (x² goes), then x² is absent (x goes)
    kept, removed = diagonal_consistency(np.array([[0], [1], [2]]), np.array([[0]]))
    assert removed == 2
    np.testing.assert_array_equal(kept, [[0]])


# ---------------------------------------------------------------------- matrices
def test_matrix_basis_follows_each_diagonal_entry():
    prog = SOSProgram([x])
    con = prog.add_sos_matrix(sp.Matrix([[x**2 + 1, x], [x, 1]]))
    assert con.basis.labels() == ["v0*1", "v0*x", "v1*1"]
    assert con.basis.blocks.tolist() == [0, 0, 1]
    assert con.basis.n_blocks == 2


def test_matrix_basis_ignores_zero_entries():
    prog = SOSProgram([x])
    con = prog.add_sos_matrix(sp.Matrix([[x**2, x + 1], [x + 1, 1]]))
    assert con.basis.labels() == ["v0*x", "v1*1"]


def test_matrix_basis_skips_a_zero_diagonal():
    basis = newton_basis(("x",), [np.array([[0], [2]]), np.zeros((0, 1))])
    assert basis.blocks.tolist() == [0, 0] and basis.n_blocks == 2


def test_equal_diagonal_supports_share_the_result():
    sup = np.array([[0], [2]])
    basis = newton_basis(("x",), [sup, sup.copy()])
    assert basis.blocks.tolist() == [0, 0, 1, 1]
    assert basis.labels() == ["v0*1", "v0*x", "v1*1", "v1*x"]


# ---------------------------------------------------------------------- full basis
@pytest.mark.parametrize("nv, degree, min_degree, blocks", [
    (1, 0, 0, 1), (1, 3, 0, 1), (2, 2, 0, 1), (2, 2, 1, 1), (3, 2, 0, 2), (2, 3, 2, 3),
    (0, 2, 0, 1),
])
def test_full_basis_size(nv, degree, min_degree, blocks):
    names = tuple(f"v{i}" for i in range(nv))
    basis = full_basis(names, blocks, degree, min_degree)
    below = comb(nv + min_degree - 1, min_degree - 1) if min_degree else 0  # degrees < min_degree
    per_block = comb(nv + degree, degree) - below
    assert basis.size == blocks * per_block
    assert basis.choice == {"rule": "full", "candidates": basis.size}
    assert np.bincount(basis.blocks, minlength=blocks).tolist() == [per_block] * blocks
    degs = basis.exponents.sum(axis=1)
    assert np.all((degs >= min_degree) & (degs <= degree))
    assert len(set(map(tuple, basis.exponents[basis.blocks == 0].tolist()))) == per_block


def test_labels():
    basis = full_basis(XY, 1, 2)
    assert basis.labels() == ["1", "y", "x", "y^2", "x*y", "x^2"]
    assert full_basis(XY, 2, 0).labels() == ["v0*1", "v1*1"]


# ---------------------------------------------------------------------- hull test
def test_in_hull():
    square = np.array([[0, 0], [2, 0], [0, 2], [2, 2]])
    targets = np.array([[1, 1], [2, 2], [3, 0], [0, 1], [2, 3], [-1, 0]])
    assert in_hull(square, targets).tolist() == [True, True, False, True, False, False]
    triangle = np.array([[0, 0], [4, 2], [2, 4]])
    # (2, 0) is in the bounding box but not in the triangle
    assert in_hull(triangle, np.array([[2, 0], [2, 2], [3, 3]])).tolist() == [False, True, True]
