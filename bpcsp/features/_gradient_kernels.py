"""Compiled kernel (numba) of :meth:`bpcsp.features.FrameGradient.from_gray`'s Sobel pair.

``from_gray`` blurs the frame in float32, then needs both 3x3 Sobel derivatives (scale
1/8) interleaved as one (H, W, 2) image: two ``cv2.Sobel`` calls and a ``cv2.merge``,
three passes over 1.2-2.5 MB arrays (0.5 ms on a 640 x 480 frame).  :func:`sobel_pair`
does it in one pass with a three-row ring buffer (0.18 ms).

The arithmetic is OpenCV's: Sobel(dx=1, scale=1/8) is the row filter [-1, 0, 1] and the
column filter [1, 2, 1] / 8 (OpenCV scales the smoothing half); every product is by a
power of two, so exact, and the only roundings are the sums, taken in OpenCV's order
(the two outer taps first).  The border is BORDER_REFLECT_101, Sobel's default.  The
result is cv2's, bit for bit (tests/test_gradient_kernels.py compares the float32 bit
patterns, signed zeros included); ``cv2.Sobel`` stays the path behind
``bpcsp.features._sensing.USE_GRADIENT_KERNEL = False`` and is the test's oracle.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["sobel_pair"]

_f32 = np.float32


@njit(cache=True, nogil=True, inline="always")
def _row_pass(b, yy, d, sm, w, eighth, quarter):
    """Row ``yy`` of ``b``: its x difference (the [-1, 0, 1] row filter) into ``d`` and
    its x smoothing ([1, 2, 1] / 8, outer taps summed first) into ``sm``; w >= 2."""
    d[0] = b[yy, 1] - b[yy, 1]
    sm[0] = b[yy, 0] * quarter + (b[yy, 1] + b[yy, 1]) * eighth
    for x in range(1, w - 1):
        left = b[yy, x - 1]
        right = b[yy, x + 1]
        d[x] = right - left
        sm[x] = b[yy, x] * quarter + (left + right) * eighth
    d[w - 1] = b[yy, w - 2] - b[yy, w - 2]
    sm[w - 1] = b[yy, w - 1] * quarter + (b[yy, w - 2] + b[yy, w - 2]) * eighth


@njit(cache=True, nogil=True)
def sobel_pair(b):
    """(H, W, 2) float32 [gx, gy] of the float32 image ``b`` (H, W >= 2): what
    ``cv2.merge([cv2.Sobel(b, CV_32F, 1, 0, ksize=3, scale=0.125),
    cv2.Sobel(b, CV_32F, 0, 1, ksize=3, scale=0.125)])`` returns."""
    h, w = b.shape
    g = np.empty((h, w, 2), np.float32)
    eighth = _f32(0.125)
    quarter = _f32(0.25)
    dx = np.empty((3, w), np.float32)          # x differences of three rows (ring)
    sx = np.empty((3, w), np.float32)          # x smoothings of the same rows
    held = np.full(3, -1, np.int64)            # the row each ring slot holds
    for y in range(h):
        ym = y - 1 if y > 0 else 1             # BORDER_REFLECT_101
        yp = y + 1 if y < h - 1 else h - 2
        for yy in (ym, y, yp):
            s = yy % 3
            if held[s] != yy:
                _row_pass(b, yy, dx[s], sx[s], w, eighth, quarter)
                held[s] = yy
        a, c, m = ym % 3, yp % 3, y % 3
        for x in range(w):
            g[y, x, 0] = dx[m, x] * quarter + (dx[a, x] + dx[c, x]) * eighth
            g[y, x, 1] = sx[c, x] - sx[a, x]
    return g
