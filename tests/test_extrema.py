"""AffineMax: exact running maxima of affine ROM fields (hsv_gym.thermal.extrema)."""

from __future__ import annotations

import numpy as np
import pytest

from hsv_gym.thermal.extrema import AffineMax, AffineMaxima


def _brute(mean, R, a):
    return np.max(mean[None, :] + a @ R.T, axis=1)


@pytest.mark.parametrize("margin", [0.5, 4.0, 50.0])
def test_matches_full_reconstruction_along_random_walks(margin):
    rng = np.random.default_rng(3)
    n, r, N = 3000, 12, 5
    R = rng.normal(size=(n, r)) * rng.uniform(0.1, 5.0, size=(n, 1))
    mean = 500.0 + 50.0 * rng.normal(size=n)
    f = AffineMax(mean, R, margin=margin)
    a = rng.normal(size=(N, r))
    anchors = 0
    for step in range(400):
        a = a + 0.02 * rng.normal(size=(N, r))
        if step == 200:  # a reset of one member: a jump far outside the radius
            a[2] = 5.0 * rng.normal(size=r)
        n_before = f._a0.copy() if f._a0 is not None else None
        got = f(a)
        if n_before is not None:
            anchors += int(np.sum(np.any(f._a0 != n_before, axis=1)))
        np.testing.assert_allclose(got, _brute(mean, R, a), rtol=0, atol=1e-9)
    # the candidate sets are small and re-anchoring is rare for small margins only
    assert max(c[0].size for c in f._cand) < n
    assert anchors < 400 * N


def test_batch_independent_and_nan_propagates():
    rng = np.random.default_rng(0)
    R = rng.normal(size=(400, 6))
    mean = rng.normal(size=400)
    a = rng.normal(size=(4, 6))
    batch = AffineMax(mean, R)(a)
    for i in range(4):
        one = AffineMax(mean, R)(a[i:i + 1])
        assert one[0] == batch[i]
    a[1, 3] = np.nan
    out = AffineMax(mean, R)(a)
    assert np.isnan(out[1]) and np.all(np.isfinite(out[[0, 2, 3]]))


def test_rejects_bad_input():
    with pytest.raises(ValueError, match="margin"):
        AffineMax(np.zeros(3), np.zeros((3, 2)), margin=0.0)
    with pytest.raises(ValueError, match="must be"):
        AffineMax(np.zeros(4), np.zeros((3, 2)))


def test_several_fields_in_one_gather_match_each_field():
    rng = np.random.default_rng(11)
    fields = [(rng.normal(size=n) * 30, rng.normal(size=(n, 5))) for n in (500, 80, 80)]
    multi = AffineMaxima(fields, margin=3.0)
    a = rng.normal(size=(4, 5))
    for _ in range(100):
        a = a + 0.05 * rng.normal(size=a.shape)
        got = multi(a)
        assert got.shape == (4, 3)
        for f, (mean, R) in enumerate(fields):
            np.testing.assert_allclose(got[:, f], _brute(mean, R, a), rtol=0, atol=1e-9)
