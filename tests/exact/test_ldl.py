"""Tests of :mod:`sos_sim.exact.ldl`: exact LDLᵀ decisions on known cases (both sides of every
boundary), agreement with a plain Fraction reference and with numpy's eigenvalues, determinant
identities, and the soundness of the congruence test.  Each test runs on every available
backend."""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sos_sim.exact import ldl as L
from sos_sim.exact import rational as R

BACKENDS = R.available_backends()


@pytest.fixture(params=BACKENDS)
def backend(request):
    return request.param


def frac(q):
    return Fraction(*R.numer_denom(q))


def fracs(values):
    return [frac(v) for v in values]


def reference_ldl(A):
    """Greedy symmetric LDLᵀ on Fractions, written plainly: (psd, definite, pivots, order)."""
    S = {(i, j): Fraction(A[i][j]) for i in range(len(A)) for j in range(len(A))}
    rem = list(range(len(A)))
    pivots, order = [], []
    while rem:
        p = max(rem, key=lambda i: S[i, i])  # first maximum: the lowest index on ties
        d = S[p, p]
        if d < 0:
            return False, False, pivots + [d], order + [p]
        if d == 0:
            if any(S[i, j] for i in rem for j in rem):
                return False, False, None, None
            return True, False, pivots + [Fraction(0)] * len(rem), order + rem
        rem.remove(p)
        for i in rem:
            for j in rem:
                S[i, j] -= S[i, p] * S[p, j] / d
        pivots.append(d)
        order.append(p)
    return True, True, pivots, order


def fraction_det(A):
    M = [[Fraction(x) for x in row] for row in A]
    n, det = len(M), Fraction(1)
    for k in range(n):
        p = next((i for i in range(k, n) if M[i][k] != 0), None)
        if p is None:
            return Fraction(0)
        if p != k:
            M[k], M[p] = M[p], M[k]
            det = -det
        det *= M[k][k]
        for i in range(k + 1, n):
            f = M[i][k] / M[k][k]
            M[i] = [a - f * b for a, b in zip(M[i], M[k])]
    return det


def mixed_pd(n, seed, lo=1.0, hi=10.0):
    """A random well-conditioned PD matrix scaled by about 1e-3 .. 1e3 (doubles)."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    S = (Q * rng.uniform(lo, hi, n)) @ Q.T
    d = 10 ** rng.uniform(-1.5, 1.5, n)
    A = d[:, None] * S * d[None, :]
    return (A + A.T) / 2


# --------------------------------------------------------------------------- known answers

def test_pd_by_hand(backend):
    r = L.ldl_psd([[2, 1, 0], [1, 3, 1], [0, 1, 2]], backend=backend)
    assert r.psd and r.definite and r.failed_row is None
    assert r.order == [1, 0, 2]  # largest diagonal first; then a tie (5/3, 5/3) -> lowest row
    assert fracs(r.pivots) == [3, Fraction(5, 3), Fraction(8, 5)]
    assert frac(r.min_pivot) == Fraction(8, 5)
    assert "positive definite" in r.reason


def test_pivots_are_of_the_backend_type(backend):
    r = L.ldl_psd([[4, 2], [2, 3]], backend=backend)
    kind = R._flint.fmpq if backend == "flint" else Fraction
    assert all(isinstance(p, kind) for p in r.pivots)
    assert fracs(r.pivots) == [4, 2] and r.order == [0, 1]


def test_psd_singular_rank_one(backend):
    v = [1, 2, 3]
    r = L.ldl_psd([[a * b for b in v] for a in v], backend=backend)
    assert r.psd and not r.definite
    assert r.order == [2, 0, 1] and fracs(r.pivots) == [9, 0, 0]
    assert frac(r.min_pivot) == 0 and "rank 1 of 3" in r.reason


def test_psd_singular_rank_two_from_floats(backend):
    rng = np.random.default_rng(0)
    B = rng.integers(-4, 5, (6, 2)).astype(float) * 0.125
    r = L.ldl_psd(B @ B.T, backend=backend)  # exact: eighths squared are exact doubles
    assert r.psd and not r.definite
    assert sum(1 for p in r.pivots if p == 0) == 4


def test_indefinite_by_a_tiny_exact_margin(backend):
    eps = Fraction(1, 2 ** 40)
    r = L.ldl_psd([[1, 1], [1, 1 - eps]], backend=backend)
    assert not r.psd and not r.definite
    assert r.order == [0, 1] and r.failed_row == 1
    assert frac(r.failed_value) == -eps and fracs(r.pivots) == [1, -eps]
    assert r.reason == "pivot of row 1 is -9.09e-13 < 0"
    # the same matrix a hair on the other side of the boundary is PSD (singular) / PD
    assert L.ldl_psd([[1, 1], [1, 1]], backend=backend).psd
    assert L.ldl_psd([[1, 1], [1, 1 + eps]], backend=backend).definite


def test_negative_pivot_late_relative_eigenvalue_1e_12(backend):
    rng = np.random.default_rng(7)
    n = 12
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    A = (Q * np.r_[-1e-12, rng.uniform(1.0, 2.0, n - 1)]) @ Q.T
    A = (A + A.T) / 2
    assert np.linalg.eigvalsh(A)[0] < 0
    r = L.ldl_psd(A, backend=backend)
    assert not r.psd
    assert len(r.order) == n and r.failed_row == r.order[-1]  # only the last pivot fails
    assert all(p > 0 for p in r.pivots[:-1]) and r.pivots[-1] < 0
    assert -1e-11 < R.as_float(r.failed_value) < 0
    ref = reference_ldl(R.rational_matrix(A, "fractions"))
    assert ref[0] is False and fracs(r.pivots) == ref[2] and r.order == ref[3]


def test_zero_pivot_with_a_nonzero_off_diagonal(backend):
    t = 1e-12
    A = [[1, 0, 0], [0, 0, t], [0, t, 0]]
    r = L.ldl_psd(A, backend=backend, labels=["x", "y", "z"])
    assert not r.psd and not r.definite
    assert r.failed_row == 1 and frac(r.failed_value) == Fraction(t)
    assert r.order == [0, 1] and fracs(r.pivots) == [1, 0]
    assert r.reason == "row 1 (y) has zero pivot but off-diagonal entry 1e-12 with row 2 (z)"


def test_zero_largest_pivot_with_a_negative_one(backend):
    r = L.ldl_psd([[0, 0], [0, -1]], backend=backend)
    assert not r.psd and r.failed_row == 1 and fracs(r.pivots) == [-1]
    assert r.reason == "pivot of row 1 is -1 < 0"
    r = L.ldl_psd([[-2, 0], [0, -1]], backend=backend, labels=["a", "b"])
    assert r.failed_row == 1 and r.reason == "pivot of row 1 (b) is -1 < 0"


def test_zero_matrix_is_psd_not_definite(backend):
    r = L.ldl_psd([[0, 0], [0, 0]], backend=backend)
    assert r.psd and not r.definite and r.order == [0, 1] and fracs(r.pivots) == [0, 0]


@pytest.mark.parametrize("A, psd, definite", [([[2]], True, True), ([["1/3"]], True, True),
                                              ([[0]], True, False), ([[-1e-300]], False, False)])
def test_one_by_one(backend, A, psd, definite):
    r = L.ldl_psd(A, backend=backend)
    assert (r.psd, r.definite) == (psd, definite)
    assert fracs(r.pivots) == [R.rational(A[0][0], "fractions")]


def test_empty_matrix(backend):
    for A in ([], np.zeros((0, 0))):
        r = L.ldl_psd(A, backend=backend)
        assert r.psd and r.definite and r.pivots == [] and r.order == [] and r.min_pivot is None


def test_asymmetric_matrix_is_refused_naming_the_pair(backend):
    a = 0.1
    b = np.nextafter(a, 1.0)
    with pytest.raises(ValueError, match=r"not symmetric: entry \(0, 2\)"):
        L.ldl_psd([[1, 0, a], [0, 1, 0], [b, 0, 1]], backend=backend)
    with pytest.raises(ValueError, match=r"\(1, 2\).*\(u / v\)"):
        L.ldl_psd([[1, 0, 0], [0, 1, 1], [0, 2, 1]], labels=["t", "u", "v"], backend=backend)


def test_bad_shapes_and_entries_are_refused():
    with pytest.raises(ValueError, match="square"):
        L.ldl_psd([[1, 2]])
    with pytest.raises(ValueError, match="square"):
        L.ldl_psd(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="labels"):
        L.ldl_psd([[1]], labels=["a", "b"])
    with pytest.raises(ValueError, match="nan"):
        L.ldl_psd(np.array([[1.0, np.nan], [np.nan, 1.0]]))
    with pytest.raises(ValueError, match="row 1"):
        L.ldl_psd([[1, 0], [0, "one"]])


def test_float_array_and_exact_lists_agree(backend):
    A = mixed_pd(9, 4)
    r1 = L.ldl_psd(A, backend=backend)
    r2 = L.ldl_psd(R.rational_matrix(A, backend), backend=backend)
    assert r1.definite and r1.order == r2.order and fracs(r1.pivots) == fracs(r2.pivots)


def test_mixed_magnitudes_match_the_reference(backend):
    for seed in range(3):
        A = mixed_pd(8, seed)
        A[0, 0] *= 1e-9  # a tiny diagonal: the power-of-two scaling must stay exact
        ok, definite, pivots, order = reference_ldl(R.rational_matrix(A, "fractions"))
        r = L.ldl_psd(A, backend=backend)
        assert (r.psd, r.definite) == (ok, definite)
        assert r.order == order and fracs(r.pivots) == pivots


def test_two_power_scaling_keeps_entries_integer_and_shrinks_them():
    Z = [[12, 8, 0], [8, 64, 32], [0, 32, 1 << 20]]
    e = L._two_power_scaling(Z)
    for i in range(3):
        for j in range(3):
            s = e[i] + e[j]
            assert s >= 0 or Z[i][j] % (1 << -s) == 0
    assert sum(e) < 0
    assert L._two_power_scaling([[0, 0], [0, 0]]) == [0, 0]


# --------------------------------------------------------------------------- properties

small_symmetric = st.integers(min_value=1, max_value=6).flatmap(
    lambda n: st.lists(st.integers(-5, 5), min_size=n * (n + 1) // 2,
                       max_size=n * (n + 1) // 2).map(lambda v, n=n: _symmetric(n, v)))


def _symmetric(n, values):
    A = [[0] * n for _ in range(n)]
    it = iter(values)
    for i in range(n):
        for j in range(i, n):
            A[i][j] = A[j][i] = next(it)
    return A


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_symmetric, st.booleans())
def test_agrees_with_eigenvalue_signs_and_the_reference(A, shift):
    if shift:  # push about half the cases towards definiteness
        A = [[a + (4 * len(A) if i == j else 0) for j, a in enumerate(row)]
             for i, row in enumerate(A)]
    lam = np.linalg.eigvalsh(np.array(A, dtype=float))[0]
    ref = reference_ldl(A)
    results = [L.ldl_psd(A, backend=b) for b in BACKENDS]
    for r in results:
        assert (r.psd, r.definite) == ref[:2]
        if ref[2] is not None:
            assert fracs(r.pivots) == ref[2] and r.order == ref[3]
    if lam > 1e-9:
        assert results[0].definite
    elif lam < -1e-9:
        assert not results[0].psd
        assert results[0].failed_row is not None and results[0].failed_value is not None


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 7), st.integers(1, 6), st.integers(0, 2 ** 32 - 1))
def test_gram_matrices_of_low_rank_are_psd_with_the_right_rank(n, r, seed):
    r = min(r, n)
    B = np.random.default_rng(seed).integers(-3, 4, (n, r))
    rank = np.linalg.matrix_rank(B)
    A = (B @ B.T).tolist()
    for b in BACKENDS:
        res = L.ldl_psd(A, backend=b)
        assert res.psd and res.definite == (rank == n)
        assert sum(1 for p in res.pivots if p != 0) == rank


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 7), st.integers(0, 2 ** 32 - 1))
def test_pivot_product_is_the_determinant(n, seed):
    rng = np.random.default_rng(seed)
    B = rng.integers(-9, 10, (n, n))
    A = (B.T @ B + np.eye(n, dtype=np.int64)).tolist()
    d = [1 + i % 3 for i in range(n)]  # a diagonal congruence keeps A definite
    A = [[Fraction(int(x), d[i] * d[j]) for j, x in enumerate(row)] for i, row in enumerate(A)]
    det = fraction_det(A)
    for b in BACKENDS:
        res = L.ldl_psd(A, backend=b)
        assert res.definite
        prod = Fraction(1)
        for p in res.pivots:
            prod *= frac(p)
        assert prod == det
    if R.FLINT_AVAILABLE:
        exact = [[R.rational(x, "flint") for x in row] for row in A]
        assert frac(R._flint.fmpq_mat(exact).det()) == det


def test_backends_agree_on_a_42_by_42_certificate_sized_matrix():
    A = mixed_pd(42, 11)
    results = [L.ldl_psd(A, backend=b) for b in BACKENDS]
    assert all(r.definite for r in results)
    assert all(r.order == results[0].order and fracs(r.pivots) == fracs(results[0].pivots)
               for r in results)


# --------------------------------------------------------------------------- congruence test

def test_congruence_proves_a_mixed_magnitude_pd_matrix(backend):
    A = mixed_pd(42, 5)
    for A_float in (None, A):
        c = L.definite_by_congruence(A, A_float, backend=backend)
        assert c.proved and c.rounds == 1 and 0 < c.margin <= 1
        assert "strictly diagonally dominant" in c.reason


def coupled_pd(n=10, coupling=1):
    """D (I + coupling·J) D with J all ones and D a rational diagonal of mixed magnitudes, as
    exact Fractions: comfortably definite (eigenvalues of I + cJ: 1 and 1 + c·n), far from
    diagonally dominant (each row's off-diagonal mass is about c(n - 1) against a diagonal of
    about 1 + c after any near-Jacobi scaling)."""
    d = [Fraction(2 * k + 1, 3 ** (k % 4)) * (1000 if k % 3 == 0 else 1) for k in range(n)]
    return [[d[i] * d[j] * (coupling + (1 if i == j else 0)) for j in range(n)]
            for i in range(n)]


def test_congruence_second_round_rescues_an_inaccurate_first_factor(backend):
    """Round 2 re-factorises the exact B = K A Kᵀ of round 1, so a first float factor that is
    wrong (here: deliberately blind to every off-diagonal entry) is absorbed.

    The bad first factor is made deterministic through ``A_float`` (used only for round 1): a
    diagonal matrix, whose float Cholesky factor is diagonal on every LAPACK, so K₁ = I exactly
    and round 1 checks A itself, which is exactly not diagonally dominant.  Round 2 factorises
    the exact B, a well-conditioned matrix (condition ~ 1 + n after the diagonal scaling),
    which any float Cholesky handles accurately."""
    A = coupled_pd()
    n = len(A)
    assert L.ldl_psd(A, backend=backend).definite  # the truth, decided exactly
    blind = np.diag([float(A[i][i]) for i in range(n)])

    first = L.definite_by_congruence(A, blind, rounds=1, backend=backend)
    assert not first.proved and first.rounds == 1
    assert first.margin is not None and first.margin < 0 and "after 1 round" in first.reason

    c = L.definite_by_congruence(A, blind, rounds=2, backend=backend)
    assert c.proved and c.rounds == 2 and 0 < c.margin <= 1
    assert "round 2" in c.reason
    # the default (DEFAULT_ROUNDS = 2) gets the same rescue, and a good first factor needs
    # no second round at all
    assert L.DEFAULT_ROUNDS >= 2 and L.definite_by_congruence(A, blind, backend=backend).proved
    assert L.definite_by_congruence(A, backend=backend).rounds == 1


def test_congruence_proves_hilbert_matrices(backend):
    # up to n = 10 (condition ~ 6e12 after Jacobi scaling, a thousand times below 1/eps):
    # from n = 12 (~ 6e15) the float Cholesky is at the edge of breaking down, and whether
    # it does depends on the LAPACK build, not on the congruence test
    for n in (6, 10):
        H = [[Fraction(1, i + j + 1) for j in range(n)] for i in range(n)]
        assert L.definite_by_congruence(H, backend=backend).proved


def test_congruence_declines_semidefinite_and_non_definite_cases(backend):
    v = [1, 2, 3]
    cases = [[[a * b for b in v] for a in v],  # singular PSD
             [[1, 0], [0, 0]], [[1, 2], [2, 1]], [[0, 1], [1, 0]], [[-1]]]
    for A in cases:
        c = L.definite_by_congruence(A, backend=backend, labels=[f"r{i}" for i in range(len(A))])
        assert not c.proved and c.reason.startswith("not proved")
    assert L.definite_by_congruence([], backend=backend).proved
    with pytest.raises(ValueError, match="not symmetric"):
        L.definite_by_congruence([[1, 2], [3, 1]], backend=backend)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(2, 10), st.integers(0, 2 ** 32 - 1),
       st.sampled_from([-1e-3, -1e-9, -1e-13, -1e-15, -1e-17, 0.0, 1e-15, 1e-9]),
       st.sampled_from([4, 20, 50]))
def test_congruence_never_proves_a_matrix_that_is_not_definite(n, seed, lam, grid_bits):
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    A = (Q * np.r_[lam, rng.uniform(0.5, 2.0, n - 1)]) @ Q.T
    A = (A + A.T) / 2
    truth = L.ldl_psd(A, backend="fractions")
    for b in BACKENDS:
        c = L.definite_by_congruence(A, A, grid_bits=grid_bits, backend=b)
        assert not c.proved or truth.definite


def test_exact_congruence_products_agree_between_backends():
    rng = np.random.default_rng(2)
    n = 7
    G = np.tril(rng.integers(-2 ** 40, 2 ** 40, (n, n))).tolist()
    Z = rng.integers(-2 ** 60, 2 ** 60, (n, n))
    Z = (Z + Z.T).tolist()
    G = [[int(x) for x in row] for row in G]
    Z = [[int(x) for x in row] for row in Z]
    expect = [[sum(G[i][k] * Z[k][l] * G[j][l] for k in range(n) for l in range(n))
               for j in range(n)] for i in range(n)]
    for b in BACKENDS:
        assert L._exact_congruence(G, Z, b) == expect
