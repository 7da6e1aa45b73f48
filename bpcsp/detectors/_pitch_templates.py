"""The socket-pitch test's templates, built once per model, parameters and pixel scale.

:func:`bpcsp.detectors._socket_pitch.socket_pitch` correlates the darkness on a plate's
centre line with every (scale, shift) placement of the model's openings (15 x 25
templates over ~200 taps), each smoothed to the pixel.  The templates depend only on the
model's openings, the test's parameters and the smoothing kernel's width in taps (a
small integer from the plate's distance) -- not on the frame -- yet were built again for
every fit (0.6-1.4 ms: a (15, 25, 2, 200) comparison, a row convolution, the centring).
:func:`centred_templates` keeps them keyed by exactly those inputs (their bytes), the
same arrays as built in place, read-only.
"""

from __future__ import annotations

import threading

import numpy as np

__all__ = ["centred_templates", "convolve_rows"]

_CACHE: dict = {}
_CACHE_SIZE = 64
_LOCK = threading.Lock()        # the cache is shared by a process's threads


def convolve_rows(t, kern):
    """Each row of ``t`` convolved with the odd, symmetric ``kern`` as
    ``np.convolve(row, kern, mode="same")`` does (zeros beyond the ends), in one
    OpenCV call (a correlation: the kernel is symmetric)."""
    import cv2

    return cv2.filter2D(np.ascontiguousarray(t, np.float64), cv2.CV_64F,
                        np.asarray(kern, np.float64)[None, :], anchor=(len(kern) // 2, 0),
                        borderType=cv2.BORDER_CONSTANT)


def _build(z, shifts, sc, cs, hs, kern, inner):
    t = (np.abs(z[None, None, None, :] - shifts[None, :, None, None]
                - sc[:, None, None, None] * cs[None, None, :, None])
         <= (sc[:, None, None] * hs[None, None, :])[..., None]).any(2)
    t = t.reshape(-1, len(z)).astype(float)
    t = convolve_rows(t, kern)
    a = t[:, inner] - t[:, inner].mean(1, keepdims=True)
    aa = np.einsum("ij,ij->i", a, a)
    a.setflags(write=False)
    aa.setflags(write=False)
    return a, aa


def centred_templates(z, shifts, sc, cs, hs, kern, inner):
    """(a, aa): every (scale, shift) template of the openings (centres ``cs``, half
    heights ``hs``, metres) on the taps ``z``, smoothed by ``kern`` (np.convolve "same"),
    restricted to ``inner`` and centred (rows scale-major), and each row's sum of
    squares -- from the cache when the same inputs built them before."""
    arrays = [np.ascontiguousarray(x) for x in (z, shifts, sc, cs, hs, kern, inner)]
    key = tuple((x.dtype.str, x.shape, x.tobytes()) for x in arrays)
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is None:
        hit = _build(*arrays)
        with _LOCK:
            while len(_CACHE) >= _CACHE_SIZE:
                _CACHE.pop(next(iter(_CACHE)))
            _CACHE[key] = hit
    return hit
