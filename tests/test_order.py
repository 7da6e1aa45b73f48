"""bpcsp.features._order against numpy's median and sort (the same values, bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.features._order import median, order_statistics


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.int64, np.int16])
def test_median_is_numpys(dtype):
    rng = np.random.default_rng(3)
    for trial in range(300):
        n = int(rng.integers(1, 3000))
        a = rng.normal(0, 3, n)
        if trial % 3 == 0:
            a = np.round(a)                     # ties
        a = np.abs(a).astype(dtype) if trial % 2 else a.astype(dtype)
        got, want = median(a), np.median(a)
        assert type(got) is type(want)
        assert got == want or (np.isnan(got) and np.isnan(want)), (n, got, want)


def test_median_with_nan_is_numpys():
    a = np.array([1.0, np.nan, 3.0, 2.0], np.float32)
    assert np.isnan(median(a)) and np.isnan(np.median(a))


def test_order_statistics_are_the_sorted_values():
    rng = np.random.default_rng(4)
    for _ in range(200):
        n = int(rng.integers(2, 2000))
        a = np.round(rng.normal(0, 5, n)).astype(np.float32)
        idx = rng.integers(0, n, 4)
        s = np.sort(a)
        assert order_statistics(a, list(idx)) == [s[i] for i in idx]
        assert order_statistics(a, [n - 1, 0]) == [s[-1], s[0]]
