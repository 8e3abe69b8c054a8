"""Monomial bases of Gram matrices: half-degree candidates, Newton polytope, diagonal consistency.

For a symmetric polynomial matrix ``M(x)`` the Gram basis is a set of pairs ``(block a, x^α)``
standing for the monomial ``v_a x^α`` of ``vᵀ M v``.  The Newton polytope of ``vᵀ M v`` in ``(x, v)``
reduces block by block to the Newton polytope of the diagonal entry ``M_aa`` (all of a convex
combination equal to ``2(α, e_a)`` must sit on monomials ``v_a²``), so ``α`` is kept iff
``2α ∈ conv(supp M_aa)``.  A scalar polynomial is the case of one block.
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
