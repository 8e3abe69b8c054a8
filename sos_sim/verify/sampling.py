"""Sample points of the domain: the corners, scrambled Sobol points and uniform points.

All three are seeded, so a verification is reproducible.  Points come in batches (arrays of
shape (N, k), one column per sampled name) so that memory stays bounded.  Order: the centre and
the corners first (for an M affine in a box variable the corners are where the worst case is,
which lets the verifier's screening start from a good bound), then Sobol, then random points.

Names the box leaves unbounded are drawn from the certificate's recorded law (N(0, s²)): every
point is made in the unit cube and mapped column by column, box columns affinely and normal
columns through the normal quantile function; their "corners" are ±3 s.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import norm, qmc

from .errors import VerificationError

MAX_ALL_CORNERS_DIM = 12  # all 2**k corners up to k = 12 (4096), a seeded subset above
CORNER_SIGMAS = 3.0
TAIL = 1e-9  # unit-cube coordinates are clipped to [TAIL, 1 - TAIL]: normal samples stay finite


@dataclass(frozen=True)
class SampleSpace:
    """Where each sampled name lives: a box [lo, hi], or N(0, scale²) where ``normal``."""

    lo: np.ndarray
    hi: np.ndarray
    normal: np.ndarray   # bool per column
    scale: float = 1.0

    @property
    def dim(self) -> int:
        return self.lo.size

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Map unit-cube points (N, k) into the space."""
        out = np.clip(self.lo + u * (self.hi - self.lo), self.lo, self.hi)  # corners exact
        if self.normal.any():
            tail = norm.ppf(np.clip(u[:, self.normal], TAIL, 1.0 - TAIL)) * self.scale
            out[:, self.normal] = tail
        return out

    def ranges(self) -> dict[int, tuple[float, float]]:
        """A finite range per column (normal columns: ±3 scale), for checks that need one."""
        s = CORNER_SIGMAS * self.scale
        return {j: ((-s, s) if self.normal[j] else (float(self.lo[j]), float(self.hi[j])))
                for j in range(self.dim)}


def sample_space(names: Sequence[str], box: Mapping[str, tuple[float, float]],
                 default_bound: float | None, scale: float = 1.0) -> SampleSpace:
    """The sample space of ``names``: the box; names it leaves unbounded are N(0, scale²),
    or uniform on [-default_bound, default_bound] when a default bound is given."""
    if default_bound is not None and not (math.isfinite(default_bound) and default_bound >= 0):
        raise VerificationError(f"the default bound must be finite and >= 0, got {default_bound!r}")
    if not (math.isfinite(scale) and scale > 0):
        raise VerificationError(f"the sampling scale of unbounded names must be > 0, got {scale!r}")
    bound = 0.0 if default_bound is None else default_bound
    lo = np.array([box[n][0] if n in box else -bound for n in names], dtype=float)
    hi = np.array([box[n][1] if n in box else bound for n in names], dtype=float)
    normal = np.array([n not in box and default_bound is None for n in names], dtype=bool)
    return SampleSpace(lo, hi, normal, float(scale))


def domain_bounds(names: Sequence[str], box: Mapping[str, tuple[float, float]],
                  default_bound: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Low and high bounds of ``names``: from the box, else [-default_bound, default_bound].

    Refuses a name the box does not bound when no default bound is given (for callers that
    need a box; the verifier itself uses :func:`sample_space`).
    """
    missing = [n for n in names if n not in box]
    if missing and default_bound is None:
        raise VerificationError(
            f"the domain box does not bound {', '.join(missing)}; add them to "
            "problem.domain.box or pass a default bound (e.g. --default-bound 10)")
    space = sample_space(names, box, default_bound if missing else 0.0)
    return space.lo, space.hi


def corner_points(lo: np.ndarray, hi: np.ndarray, max_corners: int,
                  rng: np.random.Generator) -> np.ndarray:
    """All 2**k corners when k <= 12 (and 2**k <= max_corners), else a seeded random subset."""
    k = lo.size
    if k == 0 or max_corners <= 0:
        return np.empty((0, k))
    if k <= MAX_ALL_CORNERS_DIM and 2 ** k <= max_corners:
        bits = np.array(list(itertools.product((0, 1), repeat=k)), dtype=bool)
    else:
        bits = np.unique(rng.random((max_corners, k)) < 0.5, axis=0)
    return np.where(bits, hi, lo)


def sobol_points(lo: np.ndarray, hi: np.ndarray, count: int, seed: int,
                 chunk: int) -> Iterator[np.ndarray]:
    """About ``count`` scrambled Sobol points (rounded up to a power of two), in chunks.

    Chunk sizes double (c, c, 2c, 4c, ...) so that every prefix has a power-of-two length, as
    the balance properties of Sobol sequences require (scipy warns otherwise).
    """
    k = lo.size
    if k == 0 or count <= 0:
        return
    total = 1 << max(0, math.ceil(math.log2(count)))
    try:  # scipy >= 1.15 names the generator ``rng``; older versions ``seed``
        sampler = qmc.Sobol(d=k, scramble=True, rng=np.random.default_rng(seed))
    except TypeError:
        sampler = qmc.Sobol(d=k, scramble=True, seed=np.random.default_rng(seed))
    first = 1 << max(0, min(math.ceil(math.log2(max(chunk, 1))), int(math.log2(total))))
    done = 0
    while done < total:
        n = first if done == 0 else done
        yield lo + sampler.random(n) * (hi - lo)
        done += n


def random_points(lo: np.ndarray, hi: np.ndarray, count: int, rng: np.random.Generator,
                  chunk: int) -> Iterator[np.ndarray]:
    """``count`` uniform points in the box, in chunks of ``chunk``."""
    done = 0
    while done < count:
        n = min(chunk, count - done)
        yield lo + rng.random((n, lo.size)) * (hi - lo)
        done += n


def sample_batches(space: SampleSpace, *, samples: int, random_samples: int,
                   corners: bool, max_corners: int, seed: int,
                   batch_size: int) -> Iterator[np.ndarray]:
    """The centre, the corners, Sobol and random points, as arrays of at most ``batch_size`` rows."""
    rng = np.random.default_rng([seed, 1])
    k = space.dim
    zero, one = np.zeros(k), np.ones(k)
    head = [np.full((1, k), 0.5)]
    if corners:
        c = corner_points(zero, one, max_corners, rng)
        edge = norm.cdf(CORNER_SIGMAS)
        c[:, space.normal] = np.where(c[:, space.normal] > 0.5, edge, 1.0 - edge)
        head.append(c)
    sources = [iter([np.concatenate(head)])]
    if k:
        sources.append(sobol_points(zero, one, samples, seed, batch_size))
        sources.append(random_points(zero, one, random_samples, rng, batch_size))
    for chunk in itertools.chain(*sources):
        for start in range(0, len(chunk), batch_size):
            yield space.from_unit(chunk[start:start + batch_size])
