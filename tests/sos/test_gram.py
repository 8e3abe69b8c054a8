"""GramMatrix values and the affine Gram map, on hand-written Gram matrices (no solver)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from sos_sim.poly import from_sympy
from sos_sim.sos import GramMatrix, full_basis
from sos_sim.sos.basis import MonomialBasis
from sos_sim.sos.gram import gram_expression, symmetric_from_upper, upper_index, upper_pairs

x, y = sp.symbols("x y")


def basis_of(variables, exponents, blocks=None, n_blocks=1) -> MonomialBasis:
    exps = np.asarray(exponents, dtype=np.int64)
    b = np.zeros(len(exps), dtype=np.int64) if blocks is None else np.asarray(blocks)
    return MonomialBasis(tuple(variables), b, exps, n_blocks)


def test_to_polynomial_of_a_hand_written_gram():
    # x⁴ + 2x² + 1 = [1 x x²] Q [1 x x²]ᵀ, with the (1, x²) entry traded against (x, x)
    basis = basis_of(["x"], [[0], [1], [2]])
    target = from_sympy(x**4 + 2 * x**2 + 1, ["x"])
    for a in (0.0, 0.5, 1.0):
        Q = np.array([[1.0, 0.0, a], [0.0, 2.0 - 2 * a, 0.0], [a, 0.0, 1.0]])
        p = GramMatrix(Q, basis).to_polynomial()
        assert p.shape == (1, 1)
        assert p[0, 0].allclose(target)
    assert GramMatrix(np.diag([1.0, 2.0, 1.0]), basis).min_eigenvalue == pytest.approx(1.0)
    # a = 1 gives (x² + 1)²: rank one, PSD; a = 2 is indefinite
    assert GramMatrix(np.array([[1, 0, 1], [0, 0, 0], [1, 0, 1.0]]), basis).min_eigenvalue == \
        pytest.approx(0.0, abs=1e-12)
    assert GramMatrix(np.array([[1, 0, 2], [0, -2, 0], [2, 0, 1.0]]), basis).min_eigenvalue < 0


def test_to_polynomial_matches_b_q_b_at_points():
    basis = full_basis(("x", "y"), 1, 2)
    rng = np.random.default_rng(3)
    F = rng.normal(size=(basis.size, basis.size))
    Q = F @ F.T
    p = GramMatrix(Q, basis).to_polynomial()
    pts = rng.normal(size=(50, 2))
    b = np.prod(pts[:, None, :] ** basis.exponents[None, :, :], axis=2)  # (N, K)
    expected = np.einsum("ni,ij,nj->n", b, Q, b)
    np.testing.assert_allclose(p.evaluate(pts)[:, 0, 0], expected, rtol=1e-10)


def test_matrix_gram_to_polynomial():
    # vᵀ M v = (x v0 + v1)² + v0² for M = [[x² + 1, x], [x, 1]]
    basis = basis_of(["x"], [[0], [1], [0]], blocks=[0, 0, 1], n_blocks=2)
    Q = np.array([[1.0, 0, 0], [0, 1, 1], [0, 1, 1]])
    M = GramMatrix(Q, basis).to_polynomial()
    assert M.allclose(from_sympy(sp.Matrix([[x**2 + 1, x], [x, 1]]), ["x"]))


def test_shape_mismatch_names_both_sizes():
    basis = basis_of(["x"], [[0], [1], [2]])
    with pytest.raises(ValueError, match="basis has 3 monomials but Q is 2×2"):
        GramMatrix(np.eye(2), basis)


def test_empty_gram():
    G = GramMatrix(np.zeros((0, 0)), basis_of(["x"], np.zeros((0, 1))))
    assert G.min_eigenvalue == float("inf")
    assert G.to_polynomial().n_terms == 0


def test_min_eigenvalue_uses_the_symmetric_part():
    basis = basis_of(["x"], [[0], [1]])
    skew = np.array([[1.0, 4.0], [-4.0, 1.0]])
    assert GramMatrix(skew, basis).min_eigenvalue == pytest.approx(1.0)


@pytest.mark.parametrize("k", [1, 2, 5])
def test_upper_triangle_layout(k):
    i, j = upper_pairs(k)
    np.testing.assert_array_equal(upper_index(i, j, k), np.arange(k * (k + 1) // 2))
    values = np.arange(1.0, k * (k + 1) // 2 + 1)
    S = symmetric_from_upper(values, k)
    np.testing.assert_array_equal(S, S.T)
    np.testing.assert_array_equal(S[i, j], values)


def test_gram_expression_columns():
    basis = basis_of(["x"], [[0], [1]])
    e = gram_expression(basis, offset=2, n_cols=6)
    assert e.shape == (1, 1) and e.n_cols == 6
    z = np.array([1.0, 9.0, 3.0, 0.5, 2.0, 9.0])  # G = [[3, 0.5], [0.5, 2]] at columns 2..4
    assert e.value(z)[0, 0].allclose(from_sympy(3 + x + 2 * x**2, ["x"]))
    assert e.constant_part().n_terms == 0  # column 0 (the constant) is not used
