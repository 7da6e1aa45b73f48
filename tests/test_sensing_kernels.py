"""sense_edges' compiled profile peaks (features/_sensing_kernels.py) against the numpy
expressions they replace: the same bits on every field of the result, for every sign
mode, on noisy frames with real edges and on pure noise (ties, border peaks)."""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.features import _sensing as S
from bpcsp.features import FrameGradient, SensingParams, sense_edges


def _both(fn):
    old = S._REFERENCE
    try:
        S._REFERENCE = True
        ref = fn()
        S._REFERENCE = False
        return ref, fn()
    finally:
        S._REFERENCE = old


def _frame(seed, noise):
    rng = np.random.default_rng(seed)
    img = np.full((240, 320), 120.0)
    sides = []
    for _ in range(6):
        x0, y0 = rng.integers(10, 250), rng.integers(10, 180)
        w, h = rng.integers(20, 60), rng.integers(20, 60)
        img[y0:y0 + h, x0:x0 + w] = rng.choice([20.0, 230.0])
        c = [(x0 - 0.5, y0 - 0.5), (x0 + w - 0.5, y0 - 0.5), (x0 + w - 0.5, y0 + h - 0.5),
             (x0 - 0.5, y0 + h - 0.5)]
        sides += [(c[i], c[(i + 1) % 4]) for i in range(4)]
    img += rng.normal(0, noise, img.shape)
    sides = np.array(sides) + rng.normal(0, 1.0, (len(sides), 2, 2))
    return np.clip(img, 0, 255).astype(np.uint8), rng, sides


_FIELDS = ("sample_edge", "base", "normal", "valid", "strength", "found", "offset",
           "supported", "points", "support", "edge_offset", "n_samples", "n_valid", "owner",
           "outline_support", "outline_valid", "owner_sign")


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("choose_sign", [False, "owner", "edge"])
def test_profile_peaks_equal_numpy(seed, choose_sign):
    gray, rng, sides = _frame(seed, noise=[0.5, 4.0, 20.0][seed % 3])
    params = SensingParams()
    grad = FrameGradient.from_gray(gray, roi=(20, 20, 300, 220) if seed % 2 else None,
                                   params=params)
    m = 60
    p1 = np.r_[sides[:, 0], rng.uniform(-10, 330, (m, 2))]
    p2 = np.r_[sides[:, 1], p1[len(sides):] + rng.normal(0, 30, (m, 2))]
    m = len(p1)
    owner = rng.integers(0, 7, m)
    pol = rng.integers(-1, 2, m)
    ref, fast = _both(lambda: sense_edges(grad, p1, p2, owner=owner, polarity=pol,
                                          choose_sign=choose_sign, params=params))
    assert fast.found.any() and (~fast.found).any()
    for name in _FIELDS:
        a, b = getattr(ref, name), getattr(fast, name)
        assert a.dtype == b.dtype, name
        np.testing.assert_array_equal(a, b, err_msg=name)


def test_degenerate_segments_and_half_lengths():
    """Zero-length and NaN segments get no samples; lengths at k + 0.5 steps round
    half to even (np.round) in both paths; an empty call works."""
    gray, rng, _ = _frame(3, 2.0)
    grad = FrameGradient.from_gray(gray)
    p1 = np.array([[10.0, 10.0], [50.0, 50.0], [np.nan, 3.0], [100.0, 100.0], [5.0, 200.0]])
    p2 = p1 + [[0.0, 0.0], [3.0, 0.0], [1.0, 1.0], [0.0, 5.0], [1.0, 0.0]]
    for kw in ({}, {"choose_sign": "owner", "owner": [0, 1, 1, 2, 2]}):
        ref, fast = _both(lambda: sense_edges(grad, p1, p2, **kw))
        for name in _FIELDS:
            np.testing.assert_array_equal(getattr(ref, name), getattr(fast, name), name)
        assert list(fast.n_samples) == [0, 2, 0, 2, 1]      # 1.5 -> 2, 2.5 -> 2, 0.5 -> 1
    ref, fast = _both(lambda: sense_edges(grad, np.zeros((0, 2)), np.zeros((0, 2))))
    assert len(fast.found) == len(ref.found) == 0


def test_profile_peaks_flat_profile_takes_first_tap():
    """A constant gradient: every tap ties, np.argmax takes the first (a border peak,
    not found) -- the kernel must too."""
    gray = np.tile(np.arange(200, dtype=np.uint8), (100, 1))
    grad = FrameGradient.from_gray(gray, params=SensingParams(blur_sigma=0.0))
    p1 = np.array([[50.0, 20.0], [80.0, 70.0]])
    p2 = p1 + [[0.0, 30.0], [0.0, 20.0]]
    ref, fast = _both(lambda: sense_edges(grad, p1, p2, choose_sign="owner"))
    np.testing.assert_array_equal(ref.offset, fast.offset)
    np.testing.assert_array_equal(ref.found, fast.found)
    assert not fast.found.any()
