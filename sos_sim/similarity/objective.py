"""Which constants are fixed, which are free, and what is optimised.

What the caller gives decides the question asked (nothing is silently set to 1):

    all four fixed              feasibility at those constants
    γ, δ, μ fixed, η not        maximise η (smallest ρ = 1/η)
    some of γ, δ, μ not given   minimise the sum of those not given, at an η chosen first
    (or minimize=...)           (``choose_eta``: see below), or at the fixed η when given
    maximize="eta"              largest η at fixed γ, δ, μ (missing ones default to 1, noted)

Choosing η: with η free, minimising γ + δ + μ is degenerate (γ + δ + μ → 0 as η → 0, docs/
theory.md), so η is never left free in the final program.  Instead a first program minimises
Σ w_c c + ρ (the objective plus 1/η: bounded below, so not an artefact of a cap); its η is
rounded DOWN to one significant digit (smaller η is always easier, so that point stays
feasible), and the final program minimises Σ w_c c at that fixed, readable η.  If the first
program is infeasible no constants at all work in the searched class.

M increases (in the Loewner order) with each of γ, δ, μ and ρ, so rounding a found constant up
keeps a certificate valid; free constants are kept >= 0 and reported at least FLOOR.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from numbers import Real

from .errors import BAD_CONSTANT, ETA_FREE, UNKNOWN_CONSTANT, ObjectiveError

NAMES = ("gamma", "delta", "mu", "eta")
DEFAULTS = {"gamma": 1.0, "delta": 1.0, "mu": 1.0, "eta": 1.0}
FLOOR = 1e-12


@dataclass
class ObjectiveSpec:
    """The constants' roles: ``fixed`` values, ``weights`` of the minimised ones, and η's role
    (``maximize_eta``; ``rho_weight`` > 0: ρ = 1/η is free with that weight in the objective;
    ``choose_eta``: η is to be chosen by :meth:`eta_search` before the final program)."""

    fixed: dict[str, float]
    weights: dict[str, float]  # free constants among gamma, delta, mu -> objective weight
    maximize_eta: bool
    notes: list[str] = field(default_factory=list)
    rho_weight: float = 0.0
    choose_eta: bool = False
    eta_reason: str = ""

    @property
    def free(self) -> list[str]:
        eta = self.maximize_eta or self.rho_weight > 0
        return list(self.weights) + (["eta"] if eta else [])

    @property
    def eta_free(self) -> bool:
        return self.maximize_eta or self.rho_weight > 0

    def describe(self) -> str:
        if self.weights:
            text = "minimise " + " + ".join(
                (f"{w:g}*{k}" if w != 1 else k) for k, w in self.weights.items())
            if self.rho_weight > 0:
                return text + " + " + (f"{self.rho_weight:g}/eta" if self.rho_weight != 1
                                       else "1/eta")
            if "eta" in self.fixed:
                return text + f" at eta = {self.fixed['eta']:g}" + (
                    f" ({self.eta_reason})" if self.eta_reason else "")
            return text
        if self.maximize_eta:
            return "maximise eta at " + ", ".join(f"{k} = {self.fixed[k]:g}"
                                                  for k in ("gamma", "delta", "mu"))
        return "feasibility at " + ", ".join(f"{k} = {v:g}" for k, v in self.fixed.items())

    def eta_search(self) -> ObjectiveSpec:
        """The first program of ``choose_eta``: the objective plus ρ = 1/η, η free."""
        fixed = {k: v for k, v in self.fixed.items() if k != "eta"}
        return ObjectiveSpec(fixed, dict(self.weights), False, list(self.notes), rho_weight=1.0)

    def at_eta(self, eta: float, reason: str) -> ObjectiveSpec:
        """The final program of ``choose_eta``: the objective at the chosen, fixed η."""
        return ObjectiveSpec({**self.fixed, "eta": float(eta)}, dict(self.weights), False,
                             list(self.notes), eta_reason=reason)


def readable_eta(eta: float) -> float:
    """``eta`` rounded down to one significant digit (0.0347 -> 0.03): smaller η is easier."""
    if not (math.isfinite(eta) and eta > 0):
        raise ObjectiveError(f"cannot choose eta from {eta!r}")
    k = math.floor(math.log10(eta))
    digit = math.floor(eta / 10.0 ** k * (1 + 1e-12))
    return max(digit, 1) * 10.0 ** k


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(float(value)) \
            or float(value) <= 0:
        raise ObjectiveError(BAD_CONSTANT.format(name=name, value=value))
    return float(value)


def _weights(minimize) -> dict[str, float]:
    if minimize is None:
        return {}
    if isinstance(minimize, str):
        key = minimize.replace(" ", "")
        parts = ["gamma", "delta", "mu"] if key == "sum" else key.split("+")
        out = {k: 1.0 for k in parts}
    elif isinstance(minimize, Mapping):
        out = {str(k): v for k, v in minimize.items()}
    else:
        raise ObjectiveError(f"minimize must be None, a name ('gamma'), 'gamma+delta+mu', 'sum' "
                             f"or a dict of weights, got {minimize!r}")
    for k, w in out.items():
        if k == "eta":
            raise ObjectiveError(ETA_FREE.format(what="eta") + "; η enters only through "
                                 "ρ = 1/η, and smaller η is always easier")
        if k not in NAMES:
            raise ObjectiveError(UNKNOWN_CONSTANT.format(name=k))
        out[k] = _positive(f"weight of {k}", w)
    return out


def objective_spec(fixed: Mapping | None, minimize, maximize) -> ObjectiveSpec:
    """Validate ``fixed``, ``minimize`` and ``maximize`` and fill defaults (recorded in notes)."""
    given = {}
    for k, v in (fixed or {}).items():
        if k not in NAMES:
            raise ObjectiveError(UNKNOWN_CONSTANT.format(name=k))
        given[k] = _positive(k, v)
    weights = _weights(minimize)
    both = sorted(set(weights) & set(given))
    if both:
        raise ObjectiveError(f"{both} are both fixed and minimised; leave them out of fixed")
    if maximize not in (None, "eta"):
        raise ObjectiveError(f"maximize may only be 'eta' (the others are minimised), got "
                             f"{maximize!r}")
    maximize_eta = maximize == "eta"
    if maximize_eta and weights:
        raise ObjectiveError("give one objective: minimize=... or maximize='eta', not both")
    if maximize_eta and "eta" in given:
        raise ObjectiveError("maximize='eta' with eta fixed; drop one of them")
    notes: list[str] = []
    missing = [k for k in ("gamma", "delta", "mu") if k not in given and k not in weights]
    if maximize_eta or weights:
        for k in missing:
            given[k] = DEFAULTS[k]
            notes.append(f"{k} was not given; fixed at its default {DEFAULTS[k]:g}")
    elif missing:
        weights = {k: 1.0 for k in missing}
        notes.append("not given, so minimised: " + " + ".join(missing))
    elif "eta" not in given:
        maximize_eta = True
        notes.append("eta was not given: maximised at the given gamma, delta, mu")
    choose = bool(weights) and "eta" not in given
    return ObjectiveSpec(given, weights, maximize_eta, notes, choose_eta=choose)
