"""The trade-off curve: the bound γ + δ + μ (or the user's objective) against η.

η is never left free under a minimisation of γ, δ, μ (the optimum would be degenerate), so the
curve is a set of certificates, one per fixed η: the answer to "how much bound does a cheaper
driving input cost?".  With no η values given, the range is found from the η that ``certify``
chooses itself (its first program: the objective plus 1/η), from ``span[0]`` times above it to
``span[1]`` times below.  Every point is a certified, independently verified result.

Points are solved from the largest η down, each in the coordinates (the congruence) of its
certified neighbour, and without Theorem 2's pre-check (done once) or the interior re-solve:
a curve point is verified by sampling; certify a chosen η again for an exact-checkable
certificate.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..systems import Domain, System
from .certify import certify
from .errors import SimilarityError
from .result import SimilarityResult

_log = logging.getLogger(__name__)
COLUMNS = ("eta", "status", "gamma", "delta", "mu", "objective", "seconds", "file")


@dataclass
class TradeOff:
    """The curve: one result per η (largest first), the objective, and where η came from."""

    results: list[SimilarityResult]
    etas: list[float]
    objective: str
    weights: dict[str, float]
    eta_found: float | None
    seconds: float
    files: dict[float, str] = field(default_factory=dict)

    @property
    def certified(self) -> list[SimilarityResult]:
        return [r for r in self.results if r.certified]

    def rows(self) -> list[dict[str, Any]]:
        """One dict per point: eta, status, the constants, the objective's value, seconds."""
        out = []
        for eta, r in zip(self.etas, self.results):
            row: dict[str, Any] = {"eta": eta, "status": r.status, "gamma": None,
                                   "delta": None, "mu": None, "objective": None,
                                   "seconds": r.timings.get("total"),
                                   "file": self.files.get(eta, "")}
            if r.certified:
                row.update({k: r.constants[k] for k in ("gamma", "delta", "mu")})
                row["objective"] = sum(w * r.constants[k] for k, w in self.weights.items())
            out.append(row)
        return out

    def write(self, directory: str | os.PathLike, plot: bool = True) -> dict[str, str]:
        """Write every certified point's certificate (through the pipeline's checks),
        ``tradeoff.csv``, ``tradeoff.json`` and, with matplotlib, ``tradeoff.png``."""
        from .pipeline import accept

        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        for eta, r in zip(self.etas, self.results):
            if r.certified:
                name = f"eta={eta:.6g}.json"
                if accept(r, out / name).accepted:
                    self.files[eta] = name
        rows = self.rows()
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=list(COLUMNS))
        writer.writeheader()
        writer.writerows(rows)
        (out / "tradeoff.csv").write_text(text.getvalue())
        payload = {"objective": self.objective, "eta_found": self.eta_found,
                   "seconds": self.seconds, "points": rows}
        (out / "tradeoff.json").write_text(json.dumps(payload, indent=1, allow_nan=False))
        paths = {"csv": str(out / "tradeoff.csv"), "json": str(out / "tradeoff.json")}
        if plot:
            try:
                self.plot(out / "tradeoff.png")
                paths["plot"] = str(out / "tradeoff.png")
            except ImportError:
                pass
        return paths

    def plot(self, path: str | os.PathLike) -> None:
        """Objective against η on log axes (certified points only); needs matplotlib."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        rows = [r for r in self.rows() if r["status"] == "certified"]
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot([r["eta"] for r in rows], [r["objective"] for r in rows], "o-")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("eta (weight of the driving input)")
        ax.set_ylabel(self.objective.replace("minimise ", ""))
        ax.set_title(f"{len(rows)} certified points of {len(self.results)}")
        ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)


ProgressFn = Callable[[int, int, float, SimilarityResult], None]


def trade_off(sigma1: System, sigma2: System, domain: Domain | None = None,
              etas: Sequence[float] | None = None, *, points: int = 10,
              span: tuple[float, float] = (10.0, 1e-3), minimize=None, fixed=None,
              progress: ProgressFn | None = None, **kwargs: Any) -> TradeOff:
    """Certify the pair at a range of fixed η, minimising ``minimize`` (default: the sum of
    γ, δ, μ that ``fixed`` leaves free) at each.

    ``etas`` : the η values; None: ``points`` log-spaced values from ``span[0]`` times to
        ``span[1]`` times the η that ``certify`` chooses (see :mod:`.objective`).
    ``progress(i, total, eta, result)`` is called after each point; ``kwargs`` go to
    :func:`certify` (degrees, method, margin, ...).
    """
    t0 = time.perf_counter()
    fixed = dict(fixed or {})
    if "eta" in fixed:
        raise SimilarityError("trade_off chooses eta itself; leave it out of fixed")
    if not isinstance(points, int) or points < 2:
        raise SimilarityError(f"points must be an integer >= 2, got {points!r}")
    kwargs.setdefault("interior", 0.0)
    conditioning = kwargs.pop("conditioning", "auto")
    weights = _weights_of(minimize, fixed)
    if not weights:
        raise SimilarityError("trade_off needs something to minimise: leave at least one of "
                              "gamma, delta, mu out of fixed, or give minimize=...")
    first = None
    eta_found = None
    if etas is None:
        _log.info("trade-off: finding the range of eta")
        first = certify(sigma1, sigma2, domain, minimize=minimize, fixed=fixed,
                        conditioning=conditioning, **kwargs)
        search = first.details.get("eta_search")
        if search is None or not first.certified:
            raise SimilarityError("trade_off: no eta range found: " + (
                first.diagnosis or first.status))
        eta_found = float(search["eta"])
        etas = list(np.geomspace(eta_found * span[0], eta_found * span[1], points))
    etas = sorted({float(e) for e in etas}, reverse=True)
    if not etas or not all(math.isfinite(e) and e > 0 for e in etas):
        raise SimilarityError(f"etas must be positive finite numbers, got {etas!r}")
    warm = first.congruence if first is not None else None
    results: list[SimilarityResult] = []
    for i, eta in enumerate(etas):
        options = dict(kwargs, precheck=kwargs.get("precheck", first is None and i == 0))
        result = certify(sigma1, sigma2, domain, minimize=minimize, fixed={**fixed, "eta": eta},
                         conditioning=warm if warm is not None else conditioning, **options)
        if not result.certified and warm is not None:
            result = certify(sigma1, sigma2, domain, minimize=minimize,
                             fixed={**fixed, "eta": eta}, conditioning=conditioning, **options)
        if result.certified and result.congruence is not None:
            warm = result.congruence
        results.append(result)
        _log.info("trade-off point %d/%d: eta = %.4g %s", i + 1, len(etas), eta, result.status)
        if progress is not None:
            progress(i + 1, len(etas), eta, result)
    objective = results[0].details.get("objective", "") if results else ""
    return TradeOff(results, etas, objective.split(" at eta")[0], weights, eta_found,
                    time.perf_counter() - t0)


def _weights_of(minimize, fixed) -> dict[str, float]:
    from .objective import objective_spec

    return dict(objective_spec({**fixed, "eta": 1.0}, minimize, None).weights)
