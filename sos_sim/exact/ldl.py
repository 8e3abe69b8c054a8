"""Exact decision of positive (semi)definiteness of rational symmetric matrices.

Two tools, for two jobs:

* :func:`ldl_psd` -- the decision.  LDLᵀ over the rationals with symmetric diagonal pivoting
  (largest remaining diagonal first, compared exactly).  It decides PSD, definite or neither
  for any symmetric rational matrix, returns the exact pivots, and names the row that fails.
  Its cost grows like n³ big-integer operations whose size grows like n: a dense 211 x 211
  matrix of doubles of mixed magnitudes takes about 13 s with python-flint and 85 s without
  (5 s / 29 s once rounded to a 40-bit grid; scripts/bench_exact_ldl.py, 2-core VM).
* :func:`definite_by_congruence` -- a fast *sufficient* test of positive definiteness.  A float
  Cholesky factor gives a dyadic unit-lower-triangular K with K A Kᵀ nearly diagonal; the
  product is formed exactly and checked for strict (scaled) diagonal dominance, which by
  Gershgorin and Sylvester's law of inertia proves A positive definite.  Products of small
  integers only: 0.2-0.5 s for 211 x 211 with flint, about 1 s without.  It can only say
  "proved" or "not proved" (semidefinite, indefinite, or too ill-conditioned for the float
  factorisation).

Use the congruence test first when a matrix is expected to be comfortably definite (a
certificate with a margin) and only its definiteness matters; fall back to :func:`ldl_psd` when
it says "not proved", or when the pivots, a semidefinite verdict or the failing row are wanted.

Both work on the integer matrix Z = den * A (den the common denominator), so the inner loops
never reduce fractions.  :func:`ldl_psd` runs Bareiss's fraction-free elimination on Z (made
smaller first by a congruence with powers of two): after k steps the entries are k+1 by k+1
minors, the Schur complement is those entries divided by the last pivot minor, and every
division is exact.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg import solve_triangular

from . import rational as _rat
from .rational import BACKEND, describe, make_rational

try:
    import flint as _flint
except ImportError:  # python-flint is optional
    _flint = None

DEFAULT_GRID_BITS = 50  # fractional bits of the dyadic congruence factor
DEFAULT_ROUNDS = 2      # float re-factorisations of the congruent matrix before giving up


@dataclass
class LDLResult:
    """Outcome of :func:`ldl_psd`.

    ``pivots`` are the D entries of P A Pᵀ = L D Lᵀ in elimination order and ``order`` the
    original row eliminated at each step: all n rows when the matrix is PSD (the rows of a
    zero remainder last, with zero pivots), else up to and including the failing step.
    ``failed_value`` is the failing pivot, or the nonzero off-diagonal entry of the Schur
    complement when every remaining pivot is zero.
    """

    psd: bool
    definite: bool
    pivots: list[Any] = field(default_factory=list)
    order: list[int] = field(default_factory=list)
    failed_row: int | None = None
    failed_value: Any | None = None
    reason: str = ""

    @property
    def min_pivot(self) -> Any | None:
        """The smallest pivot (None for a 0 x 0 matrix)."""
        return min(self.pivots) if self.pivots else None


@dataclass
class CongruenceResult:
    """Outcome of :func:`definite_by_congruence`.  ``proved`` True means A is positive definite
    (an exact proof); False only means this test could not show it.  ``margin`` is the float
    value of min over rows of 1 - (scaled off-diagonal sum) / diagonal in the last round, and
    ``weakest_row`` the row attaining it."""

    proved: bool
    reason: str
    rounds: int = 0
    margin: float | None = None
    weakest_row: int | None = None


# --------------------------------------------------------------------------- integer form

def _row_name(i: int, labels: Sequence[str] | None) -> str:
    return f"row {i} ({labels[i]})" if labels is not None else f"row {i}"


def _ratio_rows(A: Any) -> list[list[tuple[int, int]]]:
    """(numerator, denominator) of every entry, exactly; checks the matrix is square."""
    if isinstance(A, np.ndarray):
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise ValueError(f"expected a square matrix, got an array of shape {A.shape}")
        if A.dtype.kind == "f" and not np.all(np.isfinite(A)):
            i, j = (int(v) for v in np.argwhere(~np.isfinite(A))[0])
            raise ValueError(f"matrix entry ({i}, {j}) is {float(A[i, j])!r}, not a finite number")
        if A.dtype.kind == "f":
            return [[x.as_integer_ratio() for x in row] for row in A.tolist()]
        rows: Sequence[Any] = A.tolist() if A.dtype.kind in "iu" else list(A)
    else:
        rows = list(A)
    n = len(rows)
    out = []
    for i, row in enumerate(rows):
        if isinstance(row, (str, bytes)) or not isinstance(row, (Sequence, np.ndarray)):
            raise ValueError(f"expected a square matrix, but row {i} is {type(row).__name__}")
        if len(row) != n:
            raise ValueError(f"expected a square matrix: row {i} has {len(row)} entries, "
                             f"there are {n} rows")
        try:
            out.append([_rat._ratio(x) for x in row])
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"matrix row {i}: {exc}") from None
    return out


def _integer_form(A: Any, labels: Sequence[str] | None) -> tuple[list[list[int]], int]:
    """(Z, den) with Z = den * A integer and den > 0 the least common denominator; refuses a
    matrix that is not square or not exactly symmetric (naming the first asymmetric pair)."""
    R = _ratio_rows(A)
    n = len(R)
    if labels is not None and len(labels) != n:
        raise ValueError(f"{len(labels)} labels given for a {n} x {n} matrix")
    den = math.lcm(*{q for row in R for _, q in row}) if n else 1
    Z = [[p * (den // q) for p, q in row] for row in R]
    for i in range(n):
        Zi = Z[i]
        for j in range(i + 1, n):
            if Zi[j] != Z[j][i]:
                a, b = make_rational(*R[i][j]), make_rational(*R[j][i])
                raise ValueError(
                    f"matrix is not symmetric: entry ({i}, {j}) is {describe(a, 17)} but "
                    f"({j}, {i}) is {describe(b, 17)}"
                    + (f" ({labels[i]} / {labels[j]})" if labels is not None else ""))
    return Z, den


def _two_power_scaling(Z: list[list[int]]) -> list[int]:
    """Exponents e with every Z_ij * 2**(e_i + e_j) an integer and sum(e) small.

    Entries that are doubles of mixed magnitudes share one large denominator; scaling row and
    column i by 2**e_i (a congruence, which keeps the inertia) removes the trailing zero bits
    each row does not need, so the elimination works on shorter integers.
    """
    n = len(Z)
    if n == 0:
        return []
    NONE = -(1 << 40)
    need = np.full((n, n), NONE, dtype=np.int64)  # need[i, j] = -v2(Z_ij): e_i + e_j >= need
    for i, row in enumerate(Z):
        for j, x in enumerate(row):
            if x:
                need[i, j] = 1 - (x & -x).bit_length()
    if np.all(need == NONE):
        return [0] * n
    diag_need = -((-np.diagonal(need)) // 2)  # ceil(need_ii / 2)
    e = -((-need.max(axis=1)) // 2)            # feasible start: e_i + e_j >= max(need_i, need_j)
    for _ in range(6):                         # coordinate descent: lower each e_i while feasible
        changed = False
        for i in range(n):
            row = need[i].copy()
            row[i] = NONE
            lo = max(int(diag_need[i]), int((row - e).max()))
            if lo < e[i]:
                e[i] = lo
                changed = True
        if not changed:
            break
    e[need.max(axis=1) == NONE] = 0  # zero rows: no constraint, leave them alone
    return [int(v) for v in e]


def _scale(Z: list[list[int]], e: list[int]) -> list[list[int]]:
    out = []
    for i, row in enumerate(Z):
        ei = e[i]
        out.append([(x << (ei + ej)) if ei + ej >= 0 else (x >> -(ei + ej))
                    for x, ej in zip(row, e)])
    return out


# --------------------------------------------------------------------------- exact LDL^T

def ldl_psd(A: Any, *, labels: Sequence[str] | None = None,
            backend: str | None = None) -> LDLResult:
    """Decide exactly whether the symmetric matrix A is positive semidefinite / definite.

    A is a square matrix of exact rationals (nested lists; any value :func:`rational`
    accepts) or a numpy float array (its exact binary values).  A matrix that is not square or
    not exactly symmetric is refused with ValueError.  Pivoting: at each step the remaining row
    with the largest Schur-complement diagonal (ties: the lowest row index); a negative one
    means not PSD; a zero one means PSD and singular if the remaining Schur complement is
    exactly zero, not PSD otherwise.  ``labels`` name the rows in ``reason``.  ``backend``
    ("flint" / "fractions") overrides the active one, for tests.
    """
    kind = _rat._check_backend(backend) if backend else BACKEND
    Z, den = _integer_form(A, labels)
    n = len(Z)
    if n == 0:
        return LDLResult(True, True, [], [], None, None, "empty matrix (0 x 0): trivially PD")
    e = _two_power_scaling(Z)
    Zs = _scale(Z, e)
    one: Any = 1
    if kind == "flint":
        Zs = [[_flint.fmpz(x) for x in row] for row in Zs]
        one = _flint.fmpz(1)
    emax = max(e)
    shifts = [2 * (emax - ei) for ei in e]

    def value(x: Any, prev: Any, i: int, j: int) -> Any:
        """Exact Schur-complement entry of A from the Bareiss entry x (row i, column j)."""
        t = e[i] + e[j]
        num, dnm = int(x), int(prev) * den
        return make_rational(num, dnm << t, kind) if t >= 0 else \
            make_rational(num << -t, dnm, kind)

    rem = list(range(n))
    rows = [Zs[i][i:] for i in range(n)]  # rows[a][t] = entry (rem[a], rem[a + t])
    prev = one
    pivots: list[Any] = []
    order: list[int] = []
    while rows:
        m = len(rows)
        q = max(range(m), key=lambda a: rows[a][0] << shifts[rem[a]])
        piv = rows[q][0]
        if piv <= 0:
            break
        pivots.append(value(piv, prev, rem[q], rem[q]))
        order.append(rem[q])
        col = [rows[a][q - a] for a in range(q)] + rows[q][1:]  # entries (a, q), a != q
        new_rows = []
        for a in range(m - 1):
            r = rows[a] if a < q else rows[a + 1]
            if a < q:
                r = r[:q - a] + r[q - a + 1:]
            ct = col[a:]
            ca = ct[0]
            new_rows.append([(piv * x - ca * c) // prev for x, c in zip(r, ct)])
        rows = new_rows
        del rem[q]
        prev = piv
    else:
        smallest = min(pivots)
        return LDLResult(True, True, pivots, order, None, None,
                         f"positive definite: all {n} pivots > 0 (smallest "
                         f"{describe(smallest)})")

    piv = rows[q][0]
    if piv < 0:
        v = value(piv, prev, rem[q], rem[q])
        return LDLResult(False, False, pivots + [v], order + [rem[q]], rem[q], v,
                         f"pivot of {_row_name(rem[q], labels)} is {describe(v)} < 0")
    # every remaining diagonal is <= 0 and the largest is 0
    for a, r in enumerate(rows):
        if r[0] < 0:
            v = value(r[0], prev, rem[a], rem[a])
            return LDLResult(False, False, pivots + [v], order + [rem[a]], rem[a], v,
                             f"pivot of {_row_name(rem[a], labels)} is {describe(v)} < 0")
    for a, r in enumerate(rows):
        for t in range(1, len(r)):
            if r[t]:
                i, j = rem[a], rem[a + t]
                v = value(r[t], prev, i, j)
                return LDLResult(
                    False, False, pivots + [make_rational(0, 1, kind)], order + [i], i, v,
                    f"{_row_name(i, labels)} has zero pivot but off-diagonal entry "
                    f"{describe(v)} with {_row_name(j, labels)}")
    zero = make_rational(0, 1, kind)
    return LDLResult(True, False, pivots + [zero] * len(rem), order + rem, None, None,
                     f"positive semidefinite, singular: rank {len(pivots)} of {n} "
                     f"({len(rem)} zero pivot{'s' if len(rem) > 1 else ''})")


# --------------------------------------------------------------------------- congruence test

def _scaled_float(x: int, t: int) -> float:
    """About x * 2**t as a float, for integers beyond the double range too."""
    b = abs(x).bit_length()
    if b > 1000:
        cut = b - 64
        x = (x >> cut) if x > 0 else -((-x) >> cut)
        t += cut
    return math.ldexp(float(x), t)


def _exact_congruence(G: list[list[int]], Z: list[list[int]], kind: str) -> list[list[int]]:
    """G Z Gᵀ exactly, for G lower triangular and Z symmetric (integers)."""
    n = len(Z)
    if kind == "flint":
        Gm = _flint.fmpz_mat(G)
        B = Gm * _flint.fmpz_mat(Z) * Gm.transpose()
        return [[int(x) for x in row] for row in B.tolist()]
    from operator import mul
    # (G Z)_ij = sum_{l <= i} G_il Z_lj; Z symmetric, so column j of Z is row j
    GZ = [[sum(map(mul, G[i][:i + 1], Z[j][:i + 1])) for j in range(n)] for i in range(n)]
    B = [[0] * n for _ in range(n)]
    for i in range(n):
        GZi = GZ[i]
        for j in range(i, n):
            B[i][j] = B[j][i] = sum(map(mul, GZi[:j + 1], G[j][:j + 1]))
    return B


def _dominance(B: list[list[int]]) -> tuple[bool, float, int]:
    """Whether W B W is strictly diagonally dominant with positive diagonal for W =
    diag(2**-h_i), h_i = half the bit length of B_ii (exact); and the worst row's margin."""
    n = len(B)
    if any(B[i][i] <= 0 for i in range(n)):
        i = next(i for i in range(n) if B[i][i] <= 0)
        return False, -math.inf, i
    h = [B[i][i].bit_length() // 2 for i in range(n)]
    H = max(h)
    ok, worst, worst_row = True, math.inf, 0
    for i, row in enumerate(B):
        off = sum(abs(x) << (H - hj) for j, (x, hj) in enumerate(zip(row, h)) if j != i)
        dia = row[i] << (H - h[i])
        if off >= dia:
            ok = False
        margin = 1.0 - (off / dia if off.bit_length() - dia.bit_length() < 1000 else math.inf)
        if margin < worst:
            worst, worst_row = margin, i
    return ok, worst, worst_row


def definite_by_congruence(A_exact: Any, A_float: np.ndarray | None = None, *,
                           labels: Sequence[str] | None = None,
                           grid_bits: int = DEFAULT_GRID_BITS, rounds: int = DEFAULT_ROUNDS,
                           backend: str | None = None) -> CongruenceResult:
    """Try to prove the symmetric rational matrix A positive definite, fast; never wrongly.

    A float Cholesky factor R of the (power-of-two Jacobi-scaled) matrix gives K ~ diag(R)
    R^-1; K is rounded to multiples of 2**-grid_bits with an exact unit diagonal, B = K A Kᵀ is
    formed exactly and shown strictly diagonally dominant (after a power-of-two diagonal
    scaling) with a positive diagonal.  K is nonsingular, so B and A have the same inertia and
    B positive definite proves A is.  If B is not dominant, B itself is re-factorised (up to
    ``rounds`` factorisations), which absorbs the first float factor's error.  ``A_float``,
    if given, is used for the first float factorisation instead of converting A (it affects
    only the speed and the chance of success, never the soundness).  Answers "not proved" for
    semidefinite, indefinite or too ill-conditioned matrices: then use :func:`ldl_psd`.
    """
    kind = _rat._check_backend(backend) if backend else BACKEND
    if not (isinstance(grid_bits, int) and grid_bits >= 0):
        raise ValueError(f"grid_bits must be an integer >= 0, got {grid_bits!r}")
    if not (isinstance(rounds, int) and rounds >= 1):
        raise ValueError(f"rounds must be an integer >= 1, got {rounds!r}")
    Z, _den = _integer_form(A_exact, labels)
    n = len(Z)
    if n == 0:
        return CongruenceResult(True, "empty matrix (0 x 0): trivially PD", 0, None, None)
    for i in range(n):
        if Z[i][i] <= 0:
            return CongruenceResult(False, f"not proved: diagonal entry of "
                                    f"{_row_name(i, labels)} is <= 0, so A is not definite",
                                    0, None, i)
    B = Z
    margin, weakest = None, None
    for r in range(1, rounds + 1):
        # p_i with B_ii * 4**p_i near 1: a float matrix with a unit-sized diagonal
        p = [-(B[i][i].bit_length() // 2) for i in range(n)]
        if r == 1 and A_float is not None:
            Af = np.asarray(A_float, dtype=float)
            if Af.shape != (n, n):
                raise ValueError(f"A_float has shape {Af.shape}, A is {n} x {n}")
            d = np.diagonal(Af)
            if not (np.all(np.isfinite(Af)) and np.all(d > 0)):
                return CongruenceResult(False, "not proved: A_float is not finite or has a "
                                        "diagonal entry <= 0", r - 1, margin, weakest)
            p = [-int(math.floor(math.log2(v) / 2)) for v in d]
            pe = np.array(p, dtype=np.int64)
            F = np.ldexp(Af, pe[:, None] + pe[None, :])
        else:
            F = np.array([[_scaled_float(x, p[i] + p[j]) for j, x in enumerate(row)]
                          for i, row in enumerate(B)])
        try:
            R = np.linalg.cholesky(F)
        except np.linalg.LinAlgError:
            return CongruenceResult(False, f"not proved: the float Cholesky factorisation of "
                                    f"round {r} failed (not numerically positive definite)",
                                    r - 1, margin, weakest)
        K = solve_triangular(R, np.eye(n), lower=True) * np.diagonal(R)[:, None]
        scaled = np.rint(np.ldexp(np.tril(K, -1), grid_bits))
        if not np.all(np.isfinite(scaled)):
            return CongruenceResult(False, f"not proved: the float congruence factor of round "
                                    f"{r} overflowed", r - 1, margin, weakest)
        # G = K_int * diag(2**(p_j - pmin)): K P up to the positive factor 2**(grid_bits - pmin)
        pmin = min(p)
        sh = [pj - pmin for pj in p]
        G = [[(int(x) << sh[j]) for j, x in enumerate(row[:i])] + [1 << (grid_bits + sh[i])]
             + [0] * (n - i - 1) for i, row in enumerate(scaled.tolist())]
        B = _exact_congruence(G, B, kind)
        ok, margin, weakest = _dominance(B)
        if ok:
            return CongruenceResult(True, f"positive definite: K A Kᵀ is strictly diagonally "
                                    f"dominant (round {r}, smallest relative margin "
                                    f"{margin:.3g} at {_row_name(weakest, labels)})",
                                    r, margin, weakest)
    return CongruenceResult(False, f"not proved: K A Kᵀ is not diagonally dominant after {r} "
                            f"round(s) (worst margin {margin:.3g} at "
                            f"{_row_name(weakest, labels)})", r, margin, weakest)


@dataclass
class PSDVerdict:
    """What :func:`prove_psd` established: ``how`` is "congruence" or "ldl"; ``detail`` is a
    sentence for a report (the smallest pivot, or the dominance margin)."""

    psd: bool
    definite: bool
    how: str
    detail: str
    ldl: LDLResult | None = None


def prove_psd(A: Any, *, labels: Sequence[str] | None = None) -> PSDVerdict:
    """Decide A ⪰ 0 exactly, the fast way first: :func:`definite_by_congruence` proves most
    comfortably definite matrices in a fraction of the time of an exact LDLᵀ (0.3 s against
    13 s at 211 × 211); only when it cannot does :func:`ldl_psd` decide (and say why not)."""
    quick = definite_by_congruence(A, labels=labels)
    if quick.proved:
        mass = 1.0 - quick.margin if quick.margin is not None else float("nan")
        return PSDVerdict(True, True, "congruence",
                          f"positive definite by exact congruence and diagonal dominance "
                          f"(off-diagonal mass at most {mass:.1e} of the diagonal)")
    res = ldl_psd(A, labels=labels)
    if res.psd:
        kind = "positive definite" if res.definite else "positive semidefinite"
        low = f" (min pivot {describe(res.min_pivot)})" if res.pivots else ""
        return PSDVerdict(True, res.definite, "ldl", f"{kind} by exact LDL^T{low}", res)
    return PSDVerdict(False, False, "ldl", res.reason, res)
