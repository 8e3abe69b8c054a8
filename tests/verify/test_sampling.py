"""Domain sampling: bounds, corners, Sobol in power-of-two chunks, seeded random points."""

import warnings

import numpy as np
import pytest

from sos_sim.verify import VerificationError, corner_points, domain_bounds, sample_batches


def test_bounds_from_box_or_default():
    lo, hi = domain_bounds(["a", "b"], {"a": (-1.0, 2.0)}, 5.0)
    assert lo.tolist() == [-1.0, -5.0] and hi.tolist() == [2.0, 5.0]
    with pytest.raises(VerificationError, match="does not bound b, on which M"):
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
        a = list(sample_batches(lo, hi, seed=1, **kw))
    b = list(sample_batches(lo, hi, seed=1, **kw))
    c = list(sample_batches(lo, hi, seed=2, **kw))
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
    out = list(sample_batches(np.zeros(0), np.zeros(0), samples=100, random_samples=10,
                              corners=True, max_corners=10, seed=0, batch_size=8))
    assert [x.shape for x in out] == [(1, 0)]
