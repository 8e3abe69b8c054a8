"""Domain sampling: bounds, corners, Sobol in power-of-two chunks, seeded random points."""

import warnings

import numpy as np
import pytest

from sos_sim.verify import (VerificationError, corner_points, domain_bounds, sample_batches,
                            sample_space)


def _box(lo, hi):
    return sample_space([f"v{j}" for j in range(len(lo))],
                        {f"v{j}": (a, b) for j, (a, b) in enumerate(zip(lo, hi))}, None)


def test_bounds_from_box_or_default():
    lo, hi = domain_bounds(["a", "b"], {"a": (-1.0, 2.0)}, 5.0)
    assert lo.tolist() == [-1.0, -5.0] and hi.tolist() == [2.0, 5.0]
    with pytest.raises(VerificationError, match="does not bound b"):
        domain_bounds(["a", "b"], {"a": (-1.0, 2.0)}, None)
    with pytest.raises(VerificationError, match="finite and >= 0"):
        domain_bounds(["b"], {}, float("inf"))


def test_corners():
    rng = np.random.default_rng(0)
    lo, hi = np.array([-1.0, 0.0, 2.0]), np.array([1.0, 5.0, 3.0])
    c = corner_points(lo, hi, 4096, rng)
    assert len(c) == 8 and len({tuple(r) for r in c}) == 8
    assert set(np.unique(c[:, 1])) == {0.0, 5.0}
    big = corner_points(-np.ones(20), np.ones(20), 500, rng)  # 2**20 corners: a subset
    assert 0 < len(big) <= 500 and set(np.unique(big)) == {-1.0, 1.0}
    assert len(corner_points(np.zeros(0), np.zeros(0), 10, rng)) == 0


def test_batches_are_seeded_bounded_and_warning_free():
    lo, hi = np.array([-1.0, 0.0]), np.array([1.0, 3.0])
    kw = dict(samples=3000, random_samples=1000, corners=True, max_corners=4096, batch_size=700)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # scipy warns when Sobol prefixes are not powers of two
        a = list(sample_batches(_box(lo, hi), seed=1, **kw))
    b = list(sample_batches(_box(lo, hi), seed=1, **kw))
    c = list(sample_batches(_box(lo, hi), seed=2, **kw))
    pts = np.concatenate(a)
    assert all(len(x) <= 700 for x in a)
    assert len(pts) == 1 + 4 + 4096 + 1000  # centre, corners, Sobol (rounded up), random
    assert np.array_equal(pts, np.concatenate(b)) and not np.array_equal(pts, np.concatenate(c))
    assert (pts >= lo).all() and (pts <= hi).all()
    assert pts[0].tolist() == [0.0, 1.5]
    # Sobol covers the box evenly: every cell of a 8 x 8 grid gets points
    sob = pts[5:5 + 4096]
    cells = np.floor((sob - lo) / (hi - lo) * 8).astype(int)
    assert len({tuple(r) for r in cells}) == 64


def test_no_sampled_names_gives_one_point():
    out = list(sample_batches(_box([], []), samples=100, random_samples=10,
                              corners=True, max_corners=10, seed=0, batch_size=8))
    assert [x.shape for x in out] == [(1, 0)]


def test_corners_are_exactly_the_box_bounds():
    lo, hi = np.array([-1.0471975511965976, 0.1]), np.array([1.0471975511965976, 0.7])
    pts = np.concatenate(list(sample_batches(_box(lo, hi), samples=8, random_samples=0,
                                             corners=True, max_corners=16, seed=0,
                                             batch_size=64)))
    assert {tuple(p) for p in pts[1:5]} == {(a, b) for a in (lo[0], hi[0]) for b in (lo[1], hi[1])}


def test_unbounded_names_follow_the_normal_law():
    space = sample_space(["a", "b"], {"a": (0.0, 1.0)}, None, scale=2.0)
    assert space.normal.tolist() == [False, True]
    pts = np.concatenate(list(sample_batches(space, samples=4096, random_samples=4096,
                                             corners=True, max_corners=16, seed=3,
                                             batch_size=1000)))
    assert (pts[:, 0] >= 0).all() and (pts[:, 0] <= 1).all() and np.isfinite(pts).all()
    assert pts[0].tolist() == [0.5, 0.0]
    assert sorted({round(float(v), 9) for v in pts[1:5, 1]}) == [-6.0, 6.0]  # ±3 s
    tail = pts[5:, 1]
    assert abs(tail.mean()) < 0.1 and abs(tail.std() - 2.0) < 0.1
    assert space.ranges() == {0: (0.0, 1.0), 1: (-6.0, 6.0)}


def test_a_default_bound_replaces_the_law_by_a_uniform_range():
    space = sample_space(["a", "b"], {"a": (0.0, 1.0)}, 5.0)
    assert not space.normal.any() and space.lo.tolist() == [0.0, -5.0]
    with pytest.raises(VerificationError, match="scale"):
        sample_space(["b"], {}, None, scale=0.0)
