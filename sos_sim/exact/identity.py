"""The exact re-check of one stored SOS identity (Peyrl–Parrilo rounding and projection).

    P(x) = b(x)ᵀ G b(x) + Σ_i g_i(x) σ_i(x) + Σ_j h_j(x) Λ_j(x)          (matrix version: b = [v_a x^α])

1. every g_i is non-negative on the domain (outward-rounded intervals, or it is one of the
   domain's own constraints) and every h_j vanishes there (it reduces to 0 modulo sin² + cos² = 1);
2. the multipliers' Gram matrices and Λ_j are rounded to rationals; the σ_i must be PSD exactly;
3. basis monomials whose Gram diagonal is (numerically) zero are dropped (facial reduction),
   G is rounded, then projected orthogonally onto the affine space of Gram matrices that make
   the identity hold exactly: each coefficient (entry a, c, monomial γ) of
   R = P − Σ g_i σ_i − Σ h_j Λ_j is matched by spreading its residual evenly over the Gram entries
   (I, J) with blocks (a, c) and α_I + α_J = γ (these sets are disjoint, so the projection is
   explicit); a coefficient no Gram entry reaches must already be exactly 0;
4. the identity is recomputed from the projected G and must hold exactly; G must be PSD exactly
   (LDLᵀ over the rationals).

``P`` comes from the checker's own rebuild of Theorem 1 (:mod:`.theorem1`), never from the
stored ``matrix`` (which is only compared, as a diagnostic).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..certificate import Add, Call, Mul, Node, Num, Pow, Var
from .intervals import IntervalError, lower_bound
from .ldl import prove_psd
from .lifting import LiftedRing
from .matrix import ExactMatrix
from .polynomial import ExactPolynomial
from .rational import as_float, rational, round_to_grid

DEFAULT_BITS = 40


class IdentityError(ValueError):
    """The stored identity data is malformed or does not match the checker's variables."""


@dataclass
class IdentityResult:
    """How one SOS identity fared; ``failure`` names the first step that failed."""

    label: str
    proved: bool
    failure: str = ""
    gram_size: int = 0
    psd_detail: str = ""
    max_adjustment: float = 0.0
    residual_before: float = 0.0
    stored_difference: float | None = None
    multiplier_clipping: float = 0.0
    notes: list[str] = field(default_factory=list)


def _grid_bits(values: Sequence[Sequence[float]], bits: int) -> int:
    top = max((abs(v) for row in values for v in row), default=0.0)
    if top == 0:
        return bits
    return bits - math.frexp(top)[1]


def _psd_rounded(values, bits: int):
    """A multiplier's Gram matrix made PSD before rounding: its eigenvalues are raised to
    τ = (k + 1)·2**-bits·max|G|, more than the rounding can take away, so the rounded matrix is
    PSD.  Any PSD multiplier is as good as the solver's (the projection of σ0 absorbs the
    change), so this loses nothing; returns (rounded, how much the eigenvalues moved)."""
    G = np.asarray(values, dtype=float)
    if G.size == 0:
        return [], 0.0
    G = 0.5 * (G + G.T)
    top = float(np.abs(G).max())
    if top == 0:
        return _round(G.tolist(), bits), 0.0
    tau = (G.shape[0] + 1) * 2.0 ** -bits * top
    w, V = np.linalg.eigh(G)
    moved = float(np.max(np.maximum(tau - w, 0.0)))
    if moved > 0:
        G = (V * np.maximum(w, tau)) @ V.T
        G = 0.5 * (G + G.T)
    return _round(G.tolist(), bits), moved


FACE_TOLERANCE = 1e-10


def _face(values) -> list[int]:
    """Indices of the Gram basis to keep: those whose diagonal exceeds FACE_TOLERANCE · max.

    A PSD Gram matrix with a zero diagonal entry has that whole row zero: its monomial cannot
    appear in the SOS, and the solver leaves it at about 1e-13 when the program's structure
    forces it to zero (an unbounded state whose square no other entry can balance).  Rounding
    then cannot make such a matrix PSD, so the monomial is dropped (facial reduction).  Any PSD
    Gram matrix over fewer monomials is still a proof; if the identity needs a dropped monomial
    the span test below fails, so the step is sound either way.
    """
    diag = [float(values[i][i]) for i in range(len(values))]
    top = max((abs(d) for d in diag), default=0.0)
    return [i for i, d in enumerate(diag) if d > FACE_TOLERANCE * top] if top > 0 else \
        list(range(len(values)))


def _round(values, bits: int):
    b = _grid_bits(values, bits)
    return [[round_to_grid(float(v), b) for v in row] for row in values]


class _Translator:
    """Polynomials of the record (program variables) as checker polynomials and as trees."""

    def __init__(self, record_vars: Sequence[str], meaning: Mapping[str, str], ring: LiftedRing):
        self.ring = ring
        self.names = []
        for v in record_vars:
            text = meaning.get(v, v)
            if text not in ring.variables:
                raise IdentityError(f"the identity's variable {v!r} means {text!r}, which the "
                                    "certificate's problem does not have")
            self.names.append(text)
        self.index = [ring.variables.index(t) for t in self.names]

    def exponent(self, exps: Sequence[int]) -> tuple[int, ...]:
        if len(exps) != len(self.index):
            raise IdentityError(f"an exponent has {len(exps)} entries, the identity has "
                                f"{len(self.index)} variables")
        full = [0] * len(self.ring.variables)
        for j, e in zip(self.index, exps):
            if int(e) != e or e < 0:
                raise IdentityError(f"exponent {e!r} is not a non-negative integer")
            full[j] += int(e)
        return tuple(full)

    def matrix(self, poly: Mapping, what: str, symmetric: bool = False,
               bits: int | None = None) -> ExactMatrix:
        """The record's polynomial matrix, exact (``bits`` None) or rounded to a grid of
        2**-bits relative to its largest coefficient."""
        shape = tuple(poly["shape"])
        terms = poly["terms"]
        grid = None
        if bits is not None:
            grid = _grid_bits([[c for row in t["coefficients"] for c in row] for t in terms],
                              bits)
        out = []
        for t in terms:
            coef = t["coefficients"]
            if len(coef) != shape[0] or any(len(row) != shape[1] for row in coef):
                raise IdentityError(f"{what}: a term's coefficients are not {shape}")
            if symmetric:
                coef = [[coef[min(i, j)][max(i, j)] for j in range(shape[1])]
                        for i in range(shape[0])]
            conv = (lambda c: round_to_grid(_double(c, what), grid)) if grid is not None \
                else (lambda c: rational(_double(c, what)))
            out.append((self.exponent(t["exponent"]), [[conv(c) for c in row] for row in coef]))
        return ExactMatrix.from_terms(self.ring.variables, shape, out)

    def node(self, poly: Mapping) -> Node:
        """A scalar polynomial as a tree with its float coefficients (exact), for intervals."""
        terms = []
        for t in poly["terms"]:
            factors: list[Node] = [Num(_double(t["coefficients"][0][0], "g"))]
            for name, e in zip(self.names, t["exponent"]):
                if e:
                    factors.append(Pow(_name_node(name), int(e)))
            terms.append(Mul(tuple(factors)))
        return Add(tuple(terms)) if terms else Num(0.0)


def _double(c, what: str) -> float:
    """A coefficient that is a JSON number whose value is exactly a double, as that double.

    The interval bound of g and the identity must be about the same polynomial: a text
    coefficient, or an integer no double holds exactly (2**60 + 1), would let the two differ."""
    if isinstance(c, bool) or not isinstance(c, (int, float)):
        raise IdentityError(f"{what}: coefficient {c!r} is not a JSON number")
    f = float(c)
    if rational(f) != rational(c):
        raise IdentityError(f"{what}: coefficient {c!r} is not exactly a double")
    return f


def _name_node(text: str) -> Node:
    for f in ("sin", "cos"):
        if text.startswith(f + "(") and text.endswith(")"):
            return Call(f, Var(text[len(f) + 1:-1]))
    return Var(text)


def _gram_polynomial(blocks, exps, G, r: int, ring: LiftedRing) -> ExactMatrix:
    """Σ_{I,J} G[I][J] x^{e_I + e_J} E_{b_I, b_J} as an r × r polynomial matrix."""
    nv = len(ring.variables)
    acc: list[list[dict]] = [[{} for _ in range(r)] for _ in range(r)]
    K = len(blocks)
    for I in range(K):
        rowI = G[I]
        eI, bI = exps[I], blocks[I]
        for J in range(K):
            g = rowI[J]
            if g == 0:
                continue
            key = tuple(eI[v] + exps[J][v] for v in range(nv))
            cell = acc[bI][blocks[J]]
            cell[key] = cell.get(key, 0) + g
    return ExactMatrix([[ExactPolynomial(ring.variables, {k: v for k, v in cell.items() if v != 0})
                         for cell in row] for row in acc])


def _basis(tr: _Translator, basis: Mapping) -> tuple[list[int], list[tuple[int, ...]]]:
    blocks = [int(b) for b in basis["blocks"]]
    exps = [tr.exponent(e) for e in basis["exponents"]]
    if len(blocks) != len(exps):
        raise IdentityError("a basis has different numbers of blocks and exponents")
    return blocks, exps


def _sound_inequality(g_node: Node, g_poly: ExactPolynomial, box, constraints: Sequence,
                      ring: LiftedRing) -> str:
    """Why g >= 0 holds on the domain ('' when that cannot be shown)."""
    for k, c in enumerate(constraints):
        try:
            cp = ring.polynomial(c)
        except ValueError:
            continue
        top = next(iter(cp.terms.items()), None)
        if top is None:
            continue
        exps, coef = top
        other = g_poly.coefficient(exps)
        if other != 0 and (other / coef) > 0 and g_poly * coef == cp * other:
            return f"domain constraint {k}"
    try:
        lo = lower_bound(g_node, box, pieces=4)
    except IntervalError:
        return ""
    return "interval bound" if lo >= 0 else ""


def check_identity(target: ExactMatrix, record: Mapping, variables: Sequence[str],
                   meaning: Mapping[str, str], ring: LiftedRing, box: Mapping,
                   constraints: Sequence = (), bits: int = DEFAULT_BITS) -> IdentityResult:
    """Steps 1–4 of the module docstring for the record of one SOS constraint."""
    label = str(record.get("label", "?"))
    out = IdentityResult(label, False)
    tr = _Translator(variables, meaning, ring)
    r = target.shape[0]
    if tuple(record["matrix"]["shape"]) != (r, r):
        out.failure = (f"the stored matrix is {record['matrix']['shape']}, the rebuilt one is "
                       f"{r} x {r}: the identity is for another matrix")
        return out
    stored = tr.matrix(record["matrix"], "matrix")
    out.stored_difference = as_float((stored - target).max_abs_coefficient())
    R = target
    for i, ineq in enumerate(record.get("inequalities", [])):
        g_poly = tr.matrix(ineq["g"], f"g{i}")[0, 0]
        why = _sound_inequality(tr.node(ineq["g"]), g_poly, box, constraints, ring)
        if not why:
            out.failure = (f"inequality {i} (g = {g_poly}) could not be shown to hold on the "
                           "domain")
            return out
        blocks, exps = _basis(tr, ineq["basis"])
        Gi, clipped = _psd_rounded(ineq["gram"], bits)
        out.multiplier_clipping = max(out.multiplier_clipping, clipped)
        verdict = prove_psd(Gi)
        if not verdict.psd:
            out.failure = f"the Gram matrix of multiplier sigma{i + 1} is not PSD after rounding: " \
                          f"{verdict.detail}"
            return out
        sigma = _gram_polynomial(blocks, exps, Gi, r, ring)
        R = R - sigma.map(lambda e, g=g_poly: e * g)
    for j, eq in enumerate(record.get("equalities", [])):
        h_poly = tr.matrix(eq["h"], f"h{j}")[0, 0]
        if not ring.reduce(h_poly).is_zero:
            out.failure = f"equality {j} (h = {h_poly}) is not a consequence of sin² + cos² = 1"
            return out
        lam = tr.matrix(eq["multiplier"], f"lambda{j}", symmetric=True, bits=bits)
        R = R - lam.map(lambda e, h=h_poly: e * h)
    blocks, exps = _basis(tr, record["gram"]["basis"])
    K = len(blocks)
    raw = record["gram"]["matrix"]
    if len(raw) != K or any(len(row) != K for row in raw):
        raise IdentityError(f"{label}: the Gram matrix is not {K} x {K}")
    keep = _face(raw)
    if len(keep) < K:
        out.notes.append(f"{K - len(keep)} basis monomial(s) with a zero diagonal dropped "
                         "(facial reduction)")
        blocks, exps = [blocks[i] for i in keep], [exps[i] for i in keep]
        raw = [[raw[i][j] for j in keep] for i in keep]
        K = len(keep)
    out.gram_size = K
    G = _round(raw, bits)
    for I in range(K):  # exact symmetry, from the upper triangle
        for J in range(I):
            G[I][J] = G[J][I]
    nv = len(ring.variables)
    classes: dict[tuple, list[tuple[int, int]]] = {}
    for I in range(K):
        for J in range(K):
            key = (blocks[I], blocks[J], tuple(exps[I][v] + exps[J][v] for v in range(nv)))
            classes.setdefault(key, []).append((I, J))
    worst_unreached = 0
    for a in range(r):
        for c in range(r):
            for e, coef in R[a, c].terms.items():
                if (a, c, e) not in classes and abs(coef) > worst_unreached:
                    worst_unreached = abs(coef)
    if worst_unreached:
        out.failure = (f"a coefficient of size {as_float(worst_unreached):.3g} is outside the "
                       "span of the Gram basis: the identity cannot hold exactly")
        return out
    worst_resid, worst_adj = 0, 0
    for (a, c, e), pairs in classes.items():
        current = sum((G[I][J] for I, J in pairs), rational(0))
        resid = R[a, c].coefficient(e) - current
        if resid == 0:
            continue
        shift = resid / len(pairs)
        worst_resid = max(worst_resid, abs(resid))
        worst_adj = max(worst_adj, abs(shift))
        for I, J in pairs:
            G[I][J] = G[I][J] + shift
    out.residual_before = as_float(worst_resid)
    out.max_adjustment = as_float(worst_adj)
    sigma0 = _gram_polynomial(blocks, exps, G, r, ring)
    if not (R - sigma0).max_abs_coefficient() == 0:
        out.failure = "the projected identity does not hold exactly (internal error)"
        return out
    verdict = prove_psd(G)
    out.psd_detail = verdict.detail
    if not verdict.psd:
        out.failure = f"the projected Gram matrix is not PSD: {verdict.detail}"
        return out
    out.proved = True
    return out
