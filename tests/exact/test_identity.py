"""Peyrl–Parrilo re-check of one SOS identity: hand-made Gram matrices with known answers."""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sos_sim.certificate import parse_expression
from sos_sim.exact.identity import IdentityError, check_identity
from sos_sim.exact.lifting import LiftedRing
from sos_sim.exact.matrix import ExactMatrix
from sos_sim.exact.polynomial import ExactPolynomial
from sos_sim.exact.rational import rational

RING = LiftedRing(["x", "y"], set())


def target(text):
    P = RING.polynomial(parse_expression(text, ["x", "y"]))
    return ExactMatrix([[P]])


def scalar_poly(coeffs: dict):
    """{(ex, ey): c} -> the record's POLY format over the program variables (x, y)."""
    return {"variables": ["x", "y"], "shape": [1, 1],
            "terms": [{"exponent": list(e), "coefficients": [[float(c)]]}
                      for e, c in coeffs.items()]}


def record(gram, exponents, matrix=None, **extra):
    return {"label": "test", "kind": "sos",
            "matrix": matrix or scalar_poly({(0, 0): 0.0}),
            "gram": {"basis": {"blocks": [0] * len(exponents), "exponents": exponents},
                     "matrix": np.asarray(gram, dtype=float).tolist()}, **extra}


def run(P, rec, box=None, constraints=()):
    return check_identity(P, rec, ["x", "y"], {}, RING, box or {}, constraints)


BASIS = [[0, 0], [1, 0], [2, 0]]  # 1, x, x^2


def test_hand_gram_of_x4_plus_2x2_plus_1_is_proved():
    res = run(target("x**4 + 2*x**2 + 1"), record(np.diag([1.0, 2.0, 1.0]), BASIS))
    assert res.proved, res.failure
    assert res.max_adjustment == 0 and res.gram_size == 3


def test_the_singular_gram_of_the_square_is_proved_too():
    # (1 + x^2)^2: G = [[1, 0, 1], [0, 0, 0], [1, 0, 1]] is PSD of rank 1
    G = [[1, 0, 1], [0, 0, 0], [1, 0, 1]]
    res = run(target("x**4 + 2*x**2 + 1"), record(G, BASIS))
    assert res.proved, res.failure


def test_a_rounded_solver_like_gram_is_projected_and_proved():
    rng = np.random.default_rng(1)
    G = np.diag([1.0, 2.0, 1.0]) + 1e-9 * rng.standard_normal((3, 3))
    res = run(target("x**4 + 2*x**2 + 1"), record((G + G.T) / 2, BASIS))
    assert res.proved, res.failure
    assert 0 < res.max_adjustment < 1e-8


def test_a_polynomial_that_is_not_sos_is_refused_at_the_psd_step():
    # x^4 - 3x^2 + 1 is negative at x = 1: no PSD Gram matrix exists
    res = run(target("x**4 - 3*x**2 + 1"), record(np.diag([1.0, 2.0, 1.0]), BASIS))
    assert not res.proved and "not PSD" in res.failure


def test_a_gram_nudged_far_from_the_identity_is_refused():
    G = np.diag([1.0, 2.0, 1.0])
    G[0, 2] = G[2, 0] = 5.0  # projected: G02 = 5/3, G11 = -4/3 (2 G02 + G11 must be 2)
    res = run(target("x**4 + 2*x**2 + 1"), record(G, BASIS))
    assert not res.proved and "not PSD" in res.failure


def test_a_monomial_outside_the_basis_span_is_refused():
    res = run(target("x**4 + 2*x**2 + 1 + y"), record(np.diag([1.0, 2.0, 1.0]), BASIS))
    assert not res.proved and "outside the span" in res.failure


def test_a_putinar_multiplier_on_the_box():
    # 1 + x = (1/2)(1 + x)^2 + (1/2)(1 - x^2) on x in [-1, 1]
    g = scalar_poly({(0, 0): 1.0, (2, 0): -1.0})
    ineq = {"g": g, "basis": {"blocks": [0], "exponents": [[0, 0]]}, "gram": [[0.5]]}
    rec = record([[0.5, 0.5], [0.5, 0.5]], [[0, 0], [1, 0]], inequalities=[ineq])
    res = run(target("1 + x"), rec, box={"x": (-1.0, 1.0), "y": (-1.0, 1.0)})
    assert res.proved, res.failure
    # the same multiplier is unsound on a larger box: g < 0 there
    res = run(target("1 + x"), rec, box={"x": (-2.0, 2.0)})
    assert not res.proved and "could not be shown" in res.failure


def test_a_multiplier_that_is_a_domain_constraint_needs_no_bound():
    g = scalar_poly({(0, 0): 1.0, (2, 0): -1.0})
    ineq = {"g": g, "basis": {"blocks": [0], "exponents": [[0, 0]]}, "gram": [[0.5]]}
    rec = record([[0.5, 0.5], [0.5, 0.5]], [[0, 0], [1, 0]], inequalities=[ineq])
    constraint = parse_expression("2 - 2*x**2", ["x", "y"])  # a positive multiple of g
    res = run(target("1 + x"), rec, constraints=[constraint])
    assert res.proved, res.failure


def test_a_negative_multiplier_is_clipped_and_the_identity_then_refused():
    g = scalar_poly({(0, 0): 1.0, (2, 0): -1.0})
    ineq = {"g": g, "basis": {"blocks": [0], "exponents": [[0, 0]]}, "gram": [[-0.5]]}
    rec = record([[0.5, 0.5], [0.5, 0.5]], [[0, 0], [1, 0]], inequalities=[ineq])
    res = run(target("1 + x"), rec, box={"x": (-1.0, 1.0)})
    # sigma1 is raised to ~0 (any PSD multiplier will do), which sigma0 cannot absorb here
    assert not res.proved and "not PSD" in res.failure
    assert res.multiplier_clipping == pytest.approx(0.5, abs=1e-9)


def test_a_slightly_negative_multiplier_is_clipped_and_proved():
    g = scalar_poly({(0, 0): 1.0, (2, 0): -1.0})
    ineq = {"g": g, "basis": {"blocks": [0], "exponents": [[0, 0]]}, "gram": [[-1e-9]]}
    rec = record([[1.0, 0.5], [0.5, 0.5]], [[0, 0], [1, 0]], inequalities=[ineq])
    res = run(target("1 + x + 0.5*x**2"), rec, box={"x": (-1.0, 1.0)})
    assert res.proved, res.failure
    assert 0 < res.multiplier_clipping < 1e-8


def test_matrix_sos_with_two_blocks():
    # [[1 + x^2, x], [x, 1]] = b^T G b with b = (v0, v0 x, v1)
    P = ExactMatrix([[RING.polynomial(parse_expression("1 + x**2", ["x", "y"])),
                      RING.polynomial(parse_expression("x", ["x", "y"]))],
                     [RING.polynomial(parse_expression("x", ["x", "y"])),
                      RING.polynomial(parse_expression("1", ["x", "y"]))]])
    rec = {"label": "m", "kind": "sos",
           "matrix": {"variables": ["x", "y"], "shape": [2, 2],
                      "terms": [{"exponent": [0, 0], "coefficients": [[1.0, 0.0], [0.0, 1.0]]}]},
           "gram": {"basis": {"blocks": [0, 0, 1], "exponents": [[0, 0], [1, 0], [0, 0]]},
                    "matrix": [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 1.0, 1.0]]}}
    res = run(P, rec)
    assert res.proved, res.failure


def test_an_unknown_variable_meaning_is_an_error():
    with pytest.raises(IdentityError, match="does not have"):
        check_identity(target("1"), record([[1.0]], [[0, 0]]), ["x", "z"], {}, RING, {})


# --- property: a random SOS polynomial with a perturbed Gram matrix is proved --------------
BASIS2 = [[0, 0], [1, 0], [0, 1], [1, 1], [2, 0]]  # 1, x, y, xy, x^2


def exact_gram_polynomial(G):
    """b^T G b for BASIS2 with G an exact rational matrix."""
    terms = {}
    for i, ei in enumerate(BASIS2):
        for j, ej in enumerate(BASIS2):
            key = (ei[0] + ej[0], ei[1] + ej[1])
            terms[key] = terms.get(key, 0) + G[i][j]
    return ExactPolynomial(("x", "y"), {k: v for k, v in terms.items() if v != 0})


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), noise=st.sampled_from([0.0, 1e-12, 1e-9]))
def test_random_sos_with_a_perturbed_gram_is_proved(seed, noise):
    rng = np.random.default_rng(seed)
    K = len(BASIS2)
    L = rng.integers(-3, 4, size=(K, K))
    G = L @ L.T + np.eye(K, dtype=int)          # integer, positive definite
    exact = [[rational(int(v)) for v in row] for row in G]
    P = ExactMatrix([[exact_gram_polynomial(exact)]])
    stored = G + noise * rng.standard_normal((K, K))
    res = check_identity(P, record((stored + stored.T) / 2, BASIS2), ["x", "y"], {}, RING, {})
    assert res.proved, res.failure
    assert res.max_adjustment <= 10 * noise + 1e-30


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_a_polynomial_negative_at_a_point_is_never_proved(seed):
    rng = np.random.default_rng(seed)
    K = len(BASIS2)
    L = rng.integers(-3, 4, size=(K, K))
    G = L @ L.T
    exact = [[rational(int(v)) for v in row] for row in G]
    p = exact_gram_polynomial(exact)
    # subtract more than its value at a random rational point: negative there, so not SOS
    x, y = (rational(Fraction(int(rng.integers(-3, 4)), 2)) for _ in range(2))
    value = sum(c * x ** e[0] * y ** e[1] for e, c in p.terms.items())
    P = ExactMatrix([[p - rational(value + 1)]])
    res = check_identity(P, record(G.astype(float), BASIS2), ["x", "y"], {}, RING, {})
    assert not res.proved
