"""Sample points of the domain box: the corners, scrambled Sobol points and uniform points.

All three are seeded, so a verification is reproducible.  Points come in batches (arrays of
shape (N, k), one column per sampled name) so that memory stays bounded.  Order: the centre and
the corners first (for an M affine in a box variable the corners are where the worst case is,
which lets the verifier's screening start from a good bound), then Sobol, then random points.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Mapping, Sequence

import numpy as np
from scipy.stats import qmc

from .errors import VerificationError

MAX_ALL_CORNERS_DIM = 12  # all 2**k corners up to k = 12 (4096), a seeded subset above


def domain_bounds(names: Sequence[str], box: Mapping[str, tuple[float, float]],
                  default_bound: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Low and high bounds of ``names``: from the box, else [-default_bound, default_bound].

    A name the box does not bound is refused unless ``default_bound`` is given: sampling cannot
    cover all of R, and a silent choice would make the check look stronger than it is.
    """
    missing = [n for n in names if n not in box]
    if missing and default_bound is None:
        raise VerificationError(
            f"the domain box does not bound {', '.join(missing)}, on which M(x, w) depends; "
            "add them to problem.domain.box or pass a default bound (e.g. --default-bound 10)")
    if default_bound is not None and not (math.isfinite(default_bound) and default_bound >= 0):
        raise VerificationError(f"the default bound must be finite and >= 0, got {default_bound!r}")
    lo = np.array([box[n][0] if n in box else -default_bound for n in names], dtype=float)
    hi = np.array([box[n][1] if n in box else default_bound for n in names], dtype=float)
    return lo, hi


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


def sample_batches(lo: np.ndarray, hi: np.ndarray, *, samples: int, random_samples: int,
                   corners: bool, max_corners: int, seed: int,
                   batch_size: int) -> Iterator[np.ndarray]:
    """The centre, the corners, Sobol and random points, as arrays of at most ``batch_size`` rows."""
    rng = np.random.default_rng([seed, 1])
    head = [(lo + hi)[None, :] / 2]
    if corners:
        head.append(corner_points(lo, hi, max_corners, rng))
    sources = [iter([np.concatenate(head)])]
    if lo.size:
        sources.append(sobol_points(lo, hi, samples, seed, batch_size))
        sources.append(random_points(lo, hi, random_samples, rng, batch_size))
    for chunk in itertools.chain(*sources):
        for start in range(0, len(chunk), batch_size):
            yield chunk[start:start + batch_size]
