"""Compiled kernels (numba) of :func:`bpcsp.io._png.decode_png`'s row filters and gray
(:func:`unfilter_gray`) or BGR order (:func:`unfilter_bgr`, the colour frame the default
method reads: numpy's strided running sum and reversed-channel copy took 1.6 ms of it).

After the inflate, a plain RGB frame read to gray took numpy's running sum along every
row (the Sub filter, 0.45 ms on 640 x 480: a cumsum along a strided middle axis), then
``cv2.cvtColor(RGB2GRAY)`` (0.08 ms) over a 920 kB intermediate.  :func:`unfilter_gray`
undoes the None / Sub / Up filters row by row into two row buffers and writes the gray
pixel at once (0.1 ms), no frame-sized intermediate.

Gray is OpenCV 4's fixed-point BT.601 luma for 8-bit input,
``(9798 R + 19235 G + 3735 B + 2^14) >> 15`` (equal to ``cv2.cvtColor(RGB2GRAY)`` on
all 2^24 colours with the installed OpenCV); tests/test_png_kernels.py compares it with
``cv2.cvtColor`` of the numpy unfilter, its oracle, on random colours, every filter kind
and the synth frames.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["unfilter_gray", "unfilter_bgr"]


@njit(cache=True, nogil=True, boundscheck=False)
def unfilter_gray(raw, h, w):
    """Gray (h, w) uint8 of the inflated RGB rows ``raw`` ((h, 1 + 3 w) uint8, each
    row's filter byte first: 0 None, 1 Sub, 2 Up); None when a row uses another filter
    (Average, Paeth: the caller's other path)."""
    for y in range(h):
        if raw[y, 0] > 2:
            return None
    out = np.empty((h, w), np.uint8)
    prev = np.zeros((w, 3), np.int64)          # the row above (zeros above the first)
    for y in range(h):
        kind = raw[y, 0]
        row = raw[y, 1:]
        r = g = b = np.int64(0)                 # Sub: the running sums, mod 256
        if kind == 1:
            for x in range(w):
                r = (r + row[3 * x]) & 255
                g = (g + row[3 * x + 1]) & 255
                b = (b + row[3 * x + 2]) & 255
                prev[x, 0], prev[x, 1], prev[x, 2] = r, g, b
                out[y, x] = np.uint8((r * 9798 + g * 19235 + b * 3735 + 16384) >> 15)
        else:
            for x in range(w):
                r, g, b = np.int64(row[3 * x]), np.int64(row[3 * x + 1]), \
                    np.int64(row[3 * x + 2])
                if kind == 2:                   # Up: plus the pixel above
                    r = (r + prev[x, 0]) & 255
                    g = (g + prev[x, 1]) & 255
                    b = (b + prev[x, 2]) & 255
                prev[x, 0], prev[x, 1], prev[x, 2] = r, g, b
                out[y, x] = np.uint8((r * 9798 + g * 19235 + b * 3735 + 16384) >> 15)
    return out


@njit(cache=True, nogil=True, boundscheck=False)
def unfilter_bgr(raw, h, w):
    """BGR (h, w, 3) uint8 of the inflated RGB rows ``raw`` (as :func:`unfilter_gray`
    takes them); None when a row uses another filter.  The colour frame without numpy's
    running sum along a strided axis and the reversed-channel copy (0.5 + 1.1 ms on a
    640 x 480 frame): one pass, each pixel written once in OpenCV's channel order."""
    for y in range(h):
        if raw[y, 0] > 2:
            return None
    out = np.empty((h, w, 3), np.uint8)
    for y in range(h):
        kind = raw[y, 0]
        row = raw[y, 1:]
        if kind == 1:                           # Sub: running sums mod 256 (uint8 wraps)
            r = g = b = np.uint8(0)
            for x in range(w):
                r = np.uint8(r + row[3 * x])
                g = np.uint8(g + row[3 * x + 1])
                b = np.uint8(b + row[3 * x + 2])
                out[y, x, 0], out[y, x, 1], out[y, x, 2] = b, g, r
        elif kind == 2 and y > 0:               # Up: plus the pixel above
            for x in range(w):
                out[y, x, 0] = np.uint8(row[3 * x + 2] + out[y - 1, x, 0])
                out[y, x, 1] = np.uint8(row[3 * x + 1] + out[y - 1, x, 1])
                out[y, x, 2] = np.uint8(row[3 * x] + out[y - 1, x, 2])
        else:                                   # None (or Up on the first row: zeros above)
            for x in range(w):
                out[y, x, 0], out[y, x, 1], out[y, x, 2] = \
                    row[3 * x + 2], row[3 * x + 1], row[3 * x]
    return out
