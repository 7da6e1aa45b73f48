"""Compiled (numba) kernel of the colour retry's channels, value for value.

:func:`bpcsp.detectors._colour_boundary.chroma_channels` built the two channels
``Y ± gain c`` of the band rows with a dozen whole-band numpy passes (the float32
planes, the float64 projection c, the sum, rint, clip and cast, once per sign): ~4-8 ms
a frame on the frames where the retry runs.  :func:`chroma_pair` does it in one pass
over the band's pixels with the same arithmetic in the same order and precision:

* Y, R − Y and B − Y in float32 (``_planes``: Y the gray level OpenCV gives, R and B
  the channels as float32);
* c = gain × ((R − Y − centre₀) × axis₀ + (B − Y − centre₁) × axis₁), each float32
  term widened to float64 where numpy promotes it (the centre and axis are float64);
* each channel ``uint8(clip(rint(Y + s c), 0, 255))`` for s = +1, −1 (rint: half to
  even, as ``np.rint``).

numba does not contract the multiply-adds (no fastmath), so the values are numpy's to
the bit; tests/test_colour_kernels.py compares them with the numpy reference, which
stays in ``chroma_channels`` behind :data:`USE_KERNEL`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: chroma_channels builds its channels through :func:`chroma_pair` (False: the numpy
#: reference, for the tests)
USE_KERNEL = True


@njit(cache=True, nogil=True)
def chroma_pair(bgr, gray, c0, c1, a0, a1, gain, out_p, out_m):
    """The band's two channels ``Y + gain c`` (into ``out_p``) and ``Y - gain c``
    (``out_m``), (rows, cols) uint8 each, from its BGR pixels ``bgr`` (rows, cols, >= 3)
    uint8 and their gray ``gray`` (rows, cols) uint8."""
    nr, nc = gray.shape
    for i in range(nr):
        for j in range(nc):
            y = np.float32(gray[i, j])
            cr = np.float32(bgr[i, j, 2]) - y
            cb = np.float32(bgr[i, j, 0]) - y
            c = gain * ((np.float64(cr) - c0) * a0 + (np.float64(cb) - c1) * a1)
            yd = np.float64(y)
            for k in range(2):
                v = np.rint(yd + c) if k == 0 else np.rint(yd + -1.0 * c)
                if v < 0.0:
                    v = 0.0
                elif v > 255.0:
                    v = 255.0
                if k == 0:
                    out_p[i, j] = np.uint8(v)
                else:
                    out_m[i, j] = np.uint8(v)
