"""The SOS identity behind a certified sos / vertex result, as plain JSON data.

Why: the solve is in floating point, so "certified" rests on the solver and on a sampled
re-check.  An exact checker re-checks the identity the solve produced instead, and for that it
needs the identity's data: the Gram bases and matrices, the multipliers, the congruence, and
what every indeterminate and vertex parameter stands for.  The certificate carries them in the
optional top-level field ``"sos_identity"`` (format v1 readers ignore fields they do not know).

A record of kind "sos" is one SOS constraint of the program, on an r × r polynomial matrix::

    matrix(x) = Σ_{I,J} G[I][J] · x^(e_I + e_J) · E_{b_I, b_J}
              + Σ_i g_i(x) · σ_i(x)  +  Σ_j h_j(x) · Λ_j(x)

    b_k = gram.basis.blocks[k], e_k = gram.basis.exponents[k]: element k of the basis is
          v_{b_k} · x^(e_k); G = gram.matrix (⪰ 0); the sum runs over all ordered pairs (I, J)
    σ_i   built the same way from inequalities[i].basis and inequalities[i].gram (⪰ 0)
    g_i   = inequalities[i].g (≥ 0 on the set), h_j = equalities[j].h (= 0 on the set)
    Λ_j   = equalities[j].multiplier, a free symmetric r × r polynomial matrix
    E_ab  the r × r matrix with a single 1 at (a, b)

so that matrix(x) ⪰ 0 wherever every g_i ≥ 0 and every h_j = 0.  The identity holds up to the
solver's residual, and the Gram matrices are PSD up to its accuracy (an interior-point point may
have eigenvalues a little below 0): an exact checker has to repair or bound both itself.

"matrix" is the constrained expression as solved, over "variables" (the program's
indeterminates): for an entry of "lmis", ``K M Kᵀ`` Schur-complemented over "schur_rows", minus
margin·I, where M is the full Theorem 1 matrix (rows x, p, qd, w; size "full_size") of the
certificate's W, Y and constants with the entry's "vertex" values substituted ("vertex" maps an
indeterminate, or an interval parameter of "abstractions", to the number put in for it; for a
variable that enters only as v², an end point of the range of |v|), and
``K = diag(T⁻¹, I_p, s·I_qd, I_nw)`` for "congruence" ``{T, s}`` (K = I when it is null): the
program's unknowns are W̃ = T⁻¹ W T⁻ᵀ and Ỹ = s Y T⁻ᵀ, i.e. W = T W̃ Tᵀ and Y = Ỹ Tᵀ / s.
M is built from the lifted, abstracted data: it is Theorem 1's matrix wherever each indeterminate
and parameter takes the value its "meaning" gives (sin(th) for s_th, abs(x1) for p0), and a
parameter ranging over its "interval" covers every value of what it abstracts.  The Schur rows
are rows of the Q block, where K is the identity, so the complement commutes with the
congruence.  The "metric" entry "W >= margin I" is W̃ − margin·T⁻¹T⁻ᵀ = T⁻¹(W − margin·I)T⁻ᵀ.
Kind "psd" is a constant LMI (no indeterminate left after the vertex values): nothing but its
label and vertex is stored; it is re-checked from W, Y and the constants.

POLY = {"variables": [...], "shape": [r, c], "terms": [{"exponent": [...], "coefficients":
[[...]]}, ...]}, terms with all coefficients zero dropped, scalars of shape [1, 1].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..poly import PolynomialMatrix
from ..poly import monomials as mono
from ..sos import SOSResult
from ..sos.basis import MonomialBasis
from ..sos.constraints import SOSConstraint
from ..systems.parse import expr_to_str

if TYPE_CHECKING:
    from .build import Built
    from .lmi import Congruence
    from .problem import PolynomialData

VERSION = 1
MAX_NUMBERS = 800_000  # beyond this the field is left out (a note says so); ~20 bytes a
#                         number keeps a certificate under read_certificate's 20 MB limit


class IdentityTooLarge(ValueError):
    """The identity would hold more than :data:`MAX_NUMBERS` numbers."""


@dataclass(eq=False)
class Imposed:
    """One matrix inequality as the program imposes it: its label, the vertex values substituted
    (indeterminate name -> number) and its SOS constraint (None: a constant PSD block)."""

    label: str
    vertex: dict[str, float]
    constraint: SOSConstraint | None = None


@dataclass(eq=False)
class IdentitySource:
    """What :func:`build_symbolic` records for :func:`identity_record`: the LMIs and metric
    bounds in build order, the rows the Schur complement eliminated, the full Theorem 1 size,
    the certificate text of every indeterminate and parameter, and the interval abstractions."""

    lmis: list[Imposed]
    metric: list[Imposed]
    eliminated: tuple[int, ...]
    full_size: int
    meaning: dict[str, str]
    abstractions: list[dict[str, Any]] = field(default_factory=list)


def name_meanings(pd: PolynomialData, symbols) -> dict[str, str]:
    """Certificate-grammar text of each symbol: a state / input name, ``sin(th)`` / ``cos(th)``,
    or the expression an interval parameter abstracts (written in the original names)."""
    lift_back = pd.lift.substitution_back
    abstracted = pd.abstraction.substitution_back
    out = {}
    for v in dict.fromkeys(symbols):
        if v in lift_back:
            out[v.name] = expr_to_str(lift_back[v])
        elif v in abstracted:
            out[v.name] = expr_to_str(abstracted[v].xreplace(lift_back))
        else:
            out[v.name] = v.name
    return out


def abstraction_records(pd: PolynomialData, parameters) -> list[dict[str, Any]]:
    """``{"name", "expression", "interval"}`` of each interval parameter in ``parameters``."""
    meaning = name_meanings(pd, parameters)
    bounds = pd.abstraction.bounds
    return [{"name": p.name, "expression": meaning[p.name],
             "interval": [float(bounds[p][0]), float(bounds[p][1])]} for p in parameters]


class _Budget:
    """Counts the numbers written, so that a huge identity is refused before it is built."""

    def __init__(self, limit: int):
        self.limit, self.used = limit, 0

    def take(self, count: int) -> None:
        self.used += int(count)
        if self.used > self.limit:
            raise IdentityTooLarge(
                f"sos_identity omitted from the certificate: the SOS identity has more than "
                f"{self.limit} numbers (an exact re-check would need it; store_identity=False "
                "skips it silently)")


def _over(P: PolynomialMatrix, variables: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(exponents over ``variables``, coefficients (T, r, c)) with equal monomials merged."""
    coef = np.asarray(P.coefficients, dtype=float)
    coef = coef.reshape(coef.shape[0], 1, 1) if coef.ndim == 1 else coef
    exps = np.asarray(P.exponents)
    foreign = [j for j, v in enumerate(P.variables) if v not in variables]
    if any(exps[:, j].any() for j in foreign):
        raise ValueError(f"a polynomial of the identity uses {[P.variables[j] for j in foreign]},"
                         f" which are not indeterminates of the program {list(variables)}")
    own = [j for j, v in enumerate(P.variables) if v in variables]
    exps = mono.remap_columns(exps[:, own], tuple(P.variables[j] for j in own), variables)
    if exps.shape[0]:
        distinct, inverse = mono.unique_rows(exps)
        merged = np.zeros((distinct.shape[0],) + coef.shape[1:])
        np.add.at(merged, inverse, coef)
        exps, coef = distinct, merged
    keep = np.any(coef != 0, axis=(1, 2))
    return exps[keep], coef[keep]


def poly_json(P: PolynomialMatrix, variables, budget: _Budget | None = None) -> dict[str, Any]:
    """POLY: a polynomial (matrix) over all of ``variables``, zero terms dropped."""
    variables = tuple(variables)
    exps, coef = _over(P, variables)
    if budget is not None:
        budget.take(exps.shape[0] * (len(variables) + coef.shape[1] * coef.shape[2]))
    return {"variables": list(variables), "shape": [int(coef.shape[1]), int(coef.shape[2])],
            "terms": [{"exponent": [int(k) for k in e], "coefficients": c.tolist()}
                      for e, c in zip(exps, coef)]}


def basis_json(basis: MonomialBasis, variables, budget: _Budget | None = None) -> dict[str, Any]:
    """``{"blocks", "exponents"}`` of a Gram basis, exponents over all of ``variables``."""
    exps = mono.remap_columns(np.asarray(basis.exponents), tuple(basis.variables),
                              tuple(variables))
    if budget is not None:
        budget.take(exps.shape[0] * (1 + exps.shape[1]))
    return {"blocks": [int(b) for b in basis.blocks],
            "exponents": [[int(k) for k in row] for row in exps]}


def _matrix_json(Q: np.ndarray, budget: _Budget) -> list[list[float]]:
    budget.take(Q.size)
    return np.asarray(Q, dtype=float).tolist()


def _imposed(item: Imposed, res: SOSResult, variables, budget: _Budget) -> dict[str, Any]:
    out: dict[str, Any] = {"label": item.label, "vertex": dict(item.vertex),
                           "kind": "psd" if item.constraint is None else "sos"}
    con = item.constraint
    if con is None:
        return out
    out["matrix"] = poly_json(res.polynomial(con.expr), variables, budget)
    gram = res.gram(con)
    out["gram"] = {"basis": basis_json(gram.basis, variables, budget),
                   "matrix": _matrix_json(gram.Q, budget)}
    out["inequalities"] = []
    for i, (g, _) in enumerate(con.multipliers):
        sigma = res.gram(con, i + 1)
        out["inequalities"].append({"g": poly_json(g, variables, budget),
                                    "basis": basis_json(sigma.basis, variables, budget),
                                    "gram": _matrix_json(sigma.Q, budget)})
    out["equalities"] = [{"h": poly_json(h, variables, budget),
                          "multiplier": poly_json(res.polynomial(lam), variables, budget)}
                         for h, lam in con.equality_multipliers]
    return out


def identity_record(built: Built, res: SOSResult, cong: Congruence | None,
                    margin: float) -> dict[str, Any]:
    """The ``"sos_identity"`` field of a solved sos / vertex program (see the module docstring).

    Raises :class:`IdentityTooLarge` beyond :data:`MAX_NUMBERS` numbers, ValueError for a
    program without an identity source (a grid)."""
    src = built.identity
    if src is None:
        raise ValueError("this program has no SOS identity to record (a grid program)")
    variables = tuple(built.program.variables)
    budget = _Budget(MAX_NUMBERS)
    congruence = None
    if cong is not None:
        congruence = {"T": _matrix_json(cong.T, budget), "s": float(cong.s)}
    return {"version": VERSION, "variables": list(variables), "meaning": dict(src.meaning),
            "abstractions": [dict(a, interval=list(a["interval"])) for a in src.abstractions],
            "congruence": congruence, "schur_rows": [int(k) for k in src.eliminated],
            "full_size": int(src.full_size), "margin": float(margin),
            "route": built.details.get("route", "theorem1"),
            "lmis": [_imposed(item, res, variables, budget) for item in src.lmis],
            "metric": [_imposed(item, res, variables, budget) for item in src.metric]}
