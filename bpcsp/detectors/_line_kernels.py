"""Compiled kernel (numba) of the line sensor's visible outline
(:func:`bpcsp.detectors._line_sensing._visible_segments`).

Per pose and model edge the outer of the banded edge at the wall and the front face's
edge: ~25 numpy calls on (N, E, 2) arrays of a 4-edge plate, whose cost is the calls.
Here one loop over the same float64 expressions (the two signs are of 2-term dot
products, the selected corners copied): the same segments; the numpy expressions stay
in _line_sensing as the oracle of tests/test_line_kernels.py.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["visible_segments"]


@njit(cache=True)
def visible_segments(uv, n_p, e, centre):
    """(q1, q2, owner, medge) of the finite visible segments: ``uv`` (N, 2P, 2) pixels
    of the outline at the wall (first P) and of the front face, ``e`` (E, 2) the model
    edges, ``centre`` (N, 2) the nan-mean of each pose's wall outline."""
    n, ne = uv.shape[0], e.shape[0]
    q1 = np.empty((n * ne, 2))
    q2 = np.empty((n * ne, 2))
    owner = np.empty(n * ne, np.int64)
    medge = np.empty(n * ne, np.int64)
    m = 0
    for i in range(n):
        cx, cy = centre[i, 0], centre[i, 1]
        for j in range(ne):
            a, b = e[j, 0], e[j, 1]
            ba0, ba1 = uv[i, a, 0], uv[i, a, 1]
            bb0, bb1 = uv[i, b, 0], uv[i, b, 1]
            fa0, fa1 = uv[i, n_p + a, 0], uv[i, n_p + a, 1]
            fb0, fb1 = uv[i, n_p + b, 0], uv[i, n_p + b, 1]
            mb0, mb1 = 0.5 * (ba0 + bb0), 0.5 * (ba1 + bb1)
            mf0, mf1 = 0.5 * (fa0 + fb0), 0.5 * (fa1 + fb1)
            d0, d1 = bb0 - ba0, bb1 - ba1
            n0, n1 = -d1, d0
            s = np.sign((mb0 - cx) * n0 + (mb1 - cy) * n1)
            o0, o1 = s * n0, s * n1
            front = ((mf0 - mb0) * o0 + (mf1 - mb1) * o1) > 0
            if front:
                x1, y1, x2, y2 = fa0, fa1, fb0, fb1
            else:
                x1, y1, x2, y2 = ba0, ba1, bb0, bb1
            if np.isfinite(x1) and np.isfinite(y1) and np.isfinite(x2) and np.isfinite(y2):
                q1[m, 0], q1[m, 1], q2[m, 0], q2[m, 1] = x1, y1, x2, y2
                owner[m], medge[m] = i, j
                m += 1
    return q1[:m].copy(), q2[:m].copy(), owner[:m].copy(), medge[:m].copy()
