"""Monomial bases of Gram matrices: half-degree candidates, Newton polytope, diagonal consistency.

For a symmetric polynomial matrix ``M(x)`` the Gram basis is a set of pairs ``(block a, x^α)``
standing for the monomial ``v_a x^α`` of ``vᵀ M v``.  The Newton polytope of ``vᵀ M v`` in ``(x, v)``
reduces block by block to the Newton polytope of the diagonal entry ``M_aa`` (all of a convex
combination equal to ``2(α, e_a)`` must sit on monomials ``v_a²``), so ``α`` is kept iff
``2α ∈ conv(supp M_aa)``.  A scalar polynomial is the case of one block.

A support may hold terms whose coefficients are decision expressions; :func:`sos_support` drops
those that every SOS instance must have zero (free terms of odd degree above the highest even
degree the polynomial can have), so that they do not widen the Newton polytope.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linprog

from ..poly import monomials as mono


@dataclass(frozen=True)
class MonomialBasis:
    """Gram basis ``v_block[k] * x^exponents[k]`` and how it was chosen."""

    variables: tuple[str, ...]
    blocks: np.ndarray  # (K,) block (matrix row) index of each basis element
    exponents: np.ndarray  # (K, nv)
    n_blocks: int = 1
    choice: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        return int(self.blocks.size)

    def describe(self) -> str:
        c = self.choice
        return (
            f"{self.size} monomials ({c.get('rule', 'given')}: {c.get('candidates', self.size)} "
            f"half-degree candidates, {c.get('newton_removed', 0)} removed by the Newton polytope, "
            f"{c.get('diagonal_removed', 0)} by diagonal consistency)"
        )

    def labels(self) -> list[str]:
        out = []
        for b, e in zip(self.blocks, self.exponents):
            m = "*".join(v if k == 1 else f"{v}^{k}" for v, k in zip(self.variables, e) if k) or "1"
            out.append(m if self.n_blocks == 1 else f"v{b}*{m}")
        return out


def full_basis(variables, n_blocks: int, degree: int, min_degree: int = 0) -> MonomialBasis:
    """Every monomial of degree in ``[min_degree, degree]`` in every block (multipliers use this)."""
    mons = mono.monomials_up_to(len(variables), degree, min_degree)
    blocks = np.repeat(np.arange(n_blocks), mons.shape[0])
    exps = np.tile(mons, (n_blocks, 1))
    return MonomialBasis(tuple(variables), blocks, exps, n_blocks, {"rule": "full", "candidates": blocks.size})


def admissible_degree(degrees: np.ndarray, fixed: np.ndarray) -> int | None:
    """The highest degree an SOS instance of a polynomial can have; ``None`` if none can be SOS.

    ``degrees`` are the total degrees of the structural support and ``fixed`` marks the terms
    whose coefficient is a non-zero constant, which no choice of the decision variables cancels.
    An SOS polynomial is zero or has an even degree D attained by one of its terms, and D is at
    least the degree of every fixed term.  So D is an even support degree at or above the top
    fixed degree; ``-1`` means only the zero polynomial remains (every term free, none of even
    degree), ``None`` that no choice works (a fixed term of odd degree with no even degree above).
    """
    degrees = np.asarray(degrees, dtype=np.int64)
    floor = int(degrees[np.asarray(fixed, dtype=bool)].max(initial=-1))
    even = degrees[(degrees % 2 == 0) & (degrees >= floor)]
    if even.size:
        return int(even.max())
    return None if floor >= 0 else -1


def sos_support(exponents: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """Mask of the support terms an SOS instance can have non-zero (the rest must vanish).

    Terms above :func:`admissible_degree` are free (their coefficients have a decision part) and
    of odd degree; any point that makes the polynomial SOS makes them zero, so every SOS instance
    has its support, hence its Newton polytope, inside the kept terms and a Gram basis chosen from
    them loses nothing.  The Gram product cannot produce the dropped terms, so the coefficient
    equations of the identity force them to zero.  When no instance can be SOS everything is kept
    (the solver then reports the program infeasible).  Diagonal consistency alone would end at
    the same basis (an odd point is never a ``2α``); trimming makes the Newton step itself tight.
    """
    exponents = np.asarray(exponents, dtype=np.int64)
    degrees = exponents.sum(axis=1)
    top = admissible_degree(degrees, fixed)
    if top is None:
        return np.ones(degrees.size, dtype=bool)
    return degrees <= top


def in_hull(points: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """For each target row, whether it lies in the convex hull of ``points`` (exact LPs, HiGHS)."""
    pts = np.unique(points, axis=0)
    keys = {tuple(p) for p in pts.tolist()}
    inside = np.zeros(targets.shape[0], dtype=bool)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    a_eq = np.vstack([pts.T, np.ones((1, pts.shape[0]))]).astype(float)
    for i, q in enumerate(targets):
        if tuple(q.tolist()) in keys:
            inside[i] = True
        elif np.all(q >= lo) and np.all(q <= hi):
            res = linprog(
                np.zeros(pts.shape[0]),
                A_eq=a_eq,
                b_eq=np.r_[q.astype(float), 1.0],
                bounds=(0, None),
                method="highs",
            )
            inside[i] = res.status == 0
    return inside


def newton_basis(variables, diag_supports: list[np.ndarray]) -> MonomialBasis:
    """Gram basis for a matrix whose diagonal entry ``a`` has structural support ``diag_supports[a]``."""
    variables = tuple(variables)
    nv = len(variables)
    blocks, exps = [], []
    stats = {"rule": "newton+diagonal", "candidates": 0, "newton_removed": 0, "diagonal_removed": 0}
    cache: dict[bytes, tuple[np.ndarray, dict]] = {}
    for a, sup in enumerate(diag_supports):
        sup = np.asarray(sup, dtype=np.int64).reshape(-1, nv)
        if sup.shape[0] == 0:
            continue
        key = np.ascontiguousarray(np.unique(sup, axis=0)).tobytes()
        if key not in cache:
            local = {"candidates": 0, "newton_removed": 0, "diagonal_removed": 0}
            cache[key] = (_prune_one(sup, local), local)
        kept, local = cache[key]
        for name, count in local.items():
            stats[name] += count
        blocks.append(np.full(kept.shape[0], a))
        exps.append(kept)
    if blocks:
        b = np.concatenate(blocks)
        e = np.vstack(exps)
    else:
        b = np.zeros(0, dtype=np.int64)
        e = np.zeros((0, nv), dtype=np.int64)
    return MonomialBasis(variables, b, e, len(diag_supports), stats)


def _prune_one(sup: np.ndarray, stats: dict) -> np.ndarray:
    nv = sup.shape[1]
    degs = sup.sum(axis=1)
    lo_deg, hi_deg = int(np.ceil(degs.min() / 2)), int(degs.max() // 2)
    cand = mono.monomials_up_to(nv, hi_deg, lo_deg)
    if nv:
        per_lo = np.ceil(sup.min(axis=0) / 2)
        per_hi = np.floor(sup.max(axis=0) / 2)
        cand = cand[np.all((cand >= per_lo) & (cand <= per_hi), axis=1)]
    stats["candidates"] += cand.shape[0]
    keep = in_hull(sup, 2 * cand) if cand.shape[0] else np.zeros(0, dtype=bool)
    stats["newton_removed"] += int((~keep).sum())
    cand = cand[keep]
    cand, removed = diagonal_consistency(cand, sup)
    stats["diagonal_removed"] += removed
    return cand


def diagonal_consistency(cand: np.ndarray, support: np.ndarray) -> tuple[np.ndarray, int]:
    """Drop ``α`` whose square ``x^{2α}`` is absent from the support and is no product of two others.

    Such a Gram diagonal entry would be forced to zero, so its whole row must vanish.
    """
    removed = 0
    while cand.shape[0]:
        k = cand.shape[0]
        iu, ju = np.triu_indices(k, 1)
        rows = np.vstack([support, cand[iu] + cand[ju], 2 * cand])
        keys = mono.row_keys(rows)
        n_sup, n_off = support.shape[0], iu.size
        present = keys[n_sup + n_off :]
        ok = np.isin(present, keys[:n_sup]) | np.isin(present, keys[n_sup : n_sup + n_off])
        if np.all(ok):
            break
        removed += int((~ok).sum())
        cand = cand[ok]
    return cand, removed
