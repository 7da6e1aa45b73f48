"""FrameGradient's compiled Sobel pair (bpcsp.features._gradient_kernels) against its
oracle, cv2.Sobel twice and cv2.merge: the same float32 bit patterns (signed zeros
included) on noise, on step edges, on tiny and odd shapes, and through from_gray with and
without a roi (the gradient image and the noise sigma)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bpcsp.features import FrameGradient
from bpcsp.features import _sensing as S
from bpcsp.features._gradient_kernels import sobel_pair


def _cv2_pair(b):
    return cv2.merge([cv2.Sobel(b, cv2.CV_32F, 1, 0, ksize=3, scale=0.125),
                      cv2.Sobel(b, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)])


def _bits(a):
    return np.ascontiguousarray(a).view(np.int32)


@pytest.mark.parametrize("shape", [(2, 2), (2, 9), (9, 2), (3, 3), (5, 7), (64, 37),
                                   (480, 640)])
@pytest.mark.parametrize("kind", ["noise", "edges", "blurred", "negative"])
def test_sobel_pair_is_cv2s_bits(shape, kind):
    rng = np.random.default_rng([*shape, len(kind)])
    if kind == "noise":
        b = (rng.random(shape) * 255).astype(np.float32)
    elif kind == "edges":
        b = np.where(rng.random(shape) < 0.5, 20.0, 230.0).astype(np.float32)
    elif kind == "negative":
        b = rng.normal(0, 1e-3, shape).astype(np.float32)
    else:
        b = cv2.GaussianBlur(rng.integers(0, 256, shape).astype(np.float32), (0, 0), 1.0)
    got = sobel_pair(b)
    ref = _cv2_pair(b)
    assert got.shape == ref.shape and got.dtype == np.float32
    assert np.array_equal(_bits(got), _bits(ref))


@pytest.mark.parametrize("roi", [None, (100, 80, 300, 200), (0, 0, 20, 15),
                                 (630, 470, 640, 480)])
def test_from_gray_same_with_and_without_kernel(roi):
    rng = np.random.default_rng(5)
    gray = np.full((480, 640), 110, np.uint8)
    gray[150:330, 200:420] = 200
    gray = np.clip(gray + rng.normal(0, 4, gray.shape), 0, 255).astype(np.uint8)
    old = S.USE_GRADIENT_KERNEL
    try:
        S.USE_GRADIENT_KERNEL = False
        ref = FrameGradient.from_gray(gray, roi=roi)
        S.USE_GRADIENT_KERNEL = True
        got = FrameGradient.from_gray(gray, roi=roi)
    finally:
        S.USE_GRADIENT_KERNEL = old
    assert np.array_equal(_bits(got.g), _bits(ref.g))
    assert got.sigma == ref.sigma and np.array_equal(got.origin, ref.origin)
    assert not got.g.flags.writeable
