"""bpcsp.features._order against numpy's median and sort (the same values, bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.features._order import median, median_rows, order_statistics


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


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_median_rows_is_numpys_bit_for_bit(dtype):
    """Per row np.median(a, axis=1): the same bytes and dtype, with ties, signed zeros
    (rounded negatives), NaN rows, odd and even widths, strided views."""
    rng = np.random.default_rng(5)
    for trial in range(600):
        r, c = int(rng.integers(1, 40)), int(rng.integers(1, 60))
        a = rng.normal(0, 1, (r, c)) * rng.choice([1.0, 1e-3, 1e5])
        if trial % 3 == 0:
            a = np.round(a, 1)                 # ties, and -0.0 beside 0.0
        if trial % 11 == 0:
            a = a[:, ::2]                      # a strided view
        a = a.astype(dtype)
        if trial % 13 == 0:
            a[0, 0] = np.nan
        got, want = median_rows(a), np.median(a, axis=1)
        assert got.dtype == want.dtype and got.shape == want.shape
        assert got.tobytes() == want.tobytes(), (trial, a.shape)


def test_median_rows_falls_back_to_numpy():
    a = np.arange(12, dtype=np.int64).reshape(3, 4)
    assert np.array_equal(median_rows(a), np.median(a, axis=1))
