"""Which constants are fixed, which are free, and what is optimised.

    feasibility (default)      γ, δ, μ, η all fixed (missing ones default to 1.0, recorded)
    minimize="gamma" | {...}   Σ w_c c over free c ⊆ {γ, δ, μ}; the others and η fixed
    maximize="eta"             largest η (smallest ρ = 1/η) at fixed γ, δ, μ

η is never left free under a minimisation of γ, δ, μ: that optimum is degenerate (theory.md).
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
    fixed: dict[str, float]
    weights: dict[str, float]  # free constants among gamma, delta, mu -> objective weight
    maximize_eta: bool
    notes: list[str] = field(default_factory=list)

    @property
    def free(self) -> list[str]:
        return list(self.weights) + (["eta"] if self.maximize_eta else [])

    def describe(self) -> str:
        if self.weights:
            return "minimise " + " + ".join(
                (f"{w:g}*{k}" if w != 1 else k) for k, w in self.weights.items())
        if self.maximize_eta:
            return "maximise eta"
        return "feasibility at fixed constants"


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
    notes = []
    for k in NAMES:
        if k in given or k in weights or (k == "eta" and maximize_eta):
            continue
        given[k] = DEFAULTS[k]
        why = (" (η is never left free while γ, δ, μ are minimised: that optimum is degenerate)"
               if k == "eta" and weights else "")
        notes.append(f"{k} was not given; fixed at its default {DEFAULTS[k]:g}{why}")
    return ObjectiveSpec(given, weights, maximize_eta, notes)
