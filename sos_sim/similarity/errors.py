"""Exceptions of the similarity layer; all subclass ``ValueError`` (bad input, not a bug).

Message templates are constants so that tests can match them.
"""

from __future__ import annotations


class SimilarityError(ValueError):
    """Base class of every error raised by :mod:`sos_sim.similarity`."""


class KillingError(SimilarityError):
    """The metric W may not depend on a state that a constant column of Ed moves."""


class ObjectiveError(SimilarityError):
    """An objective that is ill-posed (e.g. leaves η free) or names unknown constants."""


class MethodError(SimilarityError):
    """A method (sos, vertex, grid) cannot be applied to this problem as posed."""


KILLING_MOVED = (
    "W may not depend on {state!r}: column {column} of Ed moves it (Ed[{row}, {column}] = "
    "{value}), so W would not be invariant along that column and Ẇ would depend on ud "
    "(the Killing condition of theory.md). States W may depend on: {allowed}"
)
ETA_FREE = (
    "minimising {what} with η free is degenerate: γ + δ + μ can be pushed towards 0 by letting "
    "η → 0 (1/η → ∞), and the 'minimum' is whatever bound 1/η had (theory.md, pitfalls). "
    "Fix η in fixed={{'eta': ...}} (it defaults to 1.0), or maximise η at fixed γ, δ, μ with "
    "maximize='eta'"
)
UNKNOWN_CONSTANT = "unknown constant {name!r}; the constants are gamma, delta, mu, eta"
BAD_CONSTANT = "constant {name!r} must be a finite number > 0, got {value!r}"
NOT_A_STATE = "{role}: {name!r} is not a state of the composite system; states are {states}"
GRID_NEEDS_BOX = (
    "grid: {name!r} enters the Theorem 1 matrix but has no box bound; a grid needs a bounded "
    "box for every variable it samples (add {name!r} to Domain(box=...)) or use method='sos'"
)
