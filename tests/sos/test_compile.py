"""Lowering to cvxpy: the scaled problem's point maps back to the program's own coordinates."""

import numpy as np
import pytest
import sympy as sp

from sos_sim.sos import SOSProgram
from sos_sim.sos.compile import _congruence_factor, _free_map, compile_program, make_scaling
from sos_sim.sos.gram import symmetric_from_upper, upper_pairs
from sos_sim.sos.result import SOSResult

x = sp.Symbol("x")


def small_program():
    prog = SOSProgram([x])
    W = prog.new_symmetric("W", 2)
    t = prog.new_scalar("t")
    prog.add_psd(W - np.eye(2), name="W_lower")
    prog.add_sos_matrix(W * (x**2 + 1) - 0.1 * np.eye(2), name="m")
    prog.add_psd(t * np.eye(2) - W, name="W_upper")
    prog.minimize(t)
    return prog, W, t


def canned_point(prog, rng):
    """A random decision vector whose PSD blocks are positive definite."""
    z = np.r_[1.0, rng.standard_normal(prog.n_cols - 1)]
    for block in prog.psd_blocks:
        A = rng.standard_normal((block.k, block.k))
        G = A @ A.T + block.k * np.eye(block.k)
        i, j = upper_pairs(block.k)
        z[block.columns] = G[i, j]
    return z


def set_cvxpy_values(compiled, z_target):
    """Write into the cvxpy variables the scaled point that represents ``z_target``."""
    sc = compiled.scaling
    if compiled.free_var is not None:
        target = z_target[compiled.free_columns]
        value = target if sc.free_map is None else np.linalg.solve(sc.free_map.toarray(), target)
        compiled.free_var.save_value(value)
    for block, var in zip(compiled.blocks, compiled.gram_vars):
        G = symmetric_from_upper(z_target[block.columns], block.k)
        T = sc.congruence.get(id(block))
        if T is not None:
            Ti = np.linalg.inv(T)
            G = Ti @ G @ Ti.T
        var.save_value(0.5 * (G + G.T))  # bypasses the PSD check: the point is arbitrary


@pytest.mark.parametrize("with_preconditioner", [False, True])
def test_recover_inverts_the_change_of_coordinates(with_preconditioner):
    rng = np.random.default_rng(1)
    prog, _, _ = small_program()
    previous = None
    if with_preconditioner:
        previous = SOSResult("optimal", "CLARABEL", "Solved", "", None, canned_point(prog, rng), prog)
    sc = make_scaling(prog, "auto", previous)
    assert bool(sc.congruence) == with_preconditioner
    compiled = compile_program(prog, sc)
    z = canned_point(prog, rng)
    set_cvxpy_values(compiled, z)
    np.testing.assert_allclose(compiled.recover(), z, rtol=1e-9, atol=1e-9)


def test_scaled_constraints_hold_exactly_at_the_mapped_point():
    """A point satisfying the program's equalities satisfies the lowered (scaled) ones too."""
    rng = np.random.default_rng(2)
    prog, _, _ = small_program()
    A = prog.equality_system().toarray()
    # a point in the affine set A [1; z] = 0: least-squares projection of a random point
    z = canned_point(prog, rng)
    resid = A @ z
    dz = np.linalg.lstsq(A[:, 1:], -resid, rcond=None)[0]
    z[1:] += dz
    assert np.max(np.abs(A @ z)) < 1e-9
    previous = SOSResult("optimal", "CLARABEL", "Solved", "", None, canned_point(prog, rng), prog)
    compiled = compile_program(prog, make_scaling(prog, "auto", previous))
    set_cvxpy_values(compiled, z)
    eq = compiled.problem.constraints[0]
    assert np.max(np.abs(eq.residual)) < 1e-7


def test_free_map_of_a_symmetric_block_is_the_congruence_by_the_square_root():
    prog, W, _ = small_program()
    block = prog.free_blocks[0]
    assert block.symmetric_size == 2
    z = np.zeros(prog.n_cols)
    W_prev = np.array([[4.0, 1.0], [1.0, 9.0]])
    z[block.start : block.start + 3] = [4.0, 1.0, 9.0]
    K = _free_map(block, z).toarray()
    # the previous W is the image of the identity: W_prev = T I Tᵀ
    np.testing.assert_allclose(K @ np.array([1.0, 0.0, 1.0]), [4.0, 1.0, 9.0], rtol=1e-9)
    # and any symmetric W' maps to T W' Tᵀ
    T = _congruence_factor(W_prev, 2)
    Wp = np.array([[2.0, -0.5], [-0.5, 3.0]])
    expected = T @ Wp @ T.T
    np.testing.assert_allclose(K @ np.array([2.0, -0.5, 3.0]), expected[[0, 0, 1], [0, 1, 1]], rtol=1e-9)


def test_congruence_factor_reproduces_the_previous_gram():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5))
    G = A @ A.T + np.eye(5)
    T = _congruence_factor(G, 5)
    np.testing.assert_allclose(T @ T.T, G, rtol=1e-9)


def test_preconditioner_of_another_size_is_ignored_with_a_note():
    prog, _, _ = small_program()
    other = SOSResult("optimal", "CLARABEL", "Solved", "", None, np.ones(3), prog)
    sc = make_scaling(prog, "auto", other)
    assert not sc.congruence and "ignored" in sc.notes[0]


def test_scaling_none_turns_row_equilibration_off():
    prog, _, _ = small_program()
    assert make_scaling(prog, "none").row_equilibration is False
    assert make_scaling(prog, "auto").row_equilibration is True
