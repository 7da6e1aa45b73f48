"""Compiled kernel (numba) of the pose space's walk along a bound wall's line.

:meth:`PoseSpace._sample_line` keeps a new sample once the image moved ``step_px``
or the range changed by the ratio; the walk visits every dense point (2000) up to the
next sample, ~2000 Python steps per camera pose.  Here it is one loop over the same
float64 values (comparisons only: the same samples); the Python walk stays beside the
call as the oracle of tests/test_walk_kernel.py.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["walk_line"]


@njit(cache=True)
def walk_line(k_arcs, log_r, log_q):
    """Indices of the kept dense points: from each kept one j, the first i in
    (j, k_arcs[j]) whose |log_r[i] - log_r[j]| >= log_q, else k_arcs[j]; stops when that
    leaves the line; the last point is always kept."""
    n = log_r.shape[0]
    keep = np.empty(n + 1, np.int64)
    keep[0] = 0
    m = 1
    while True:
        j = keep[m - 1]
        k_arc = k_arcs[j]
        r_j = log_r[j]
        k = k_arc
        for i in range(j + 1, min(k_arc, n)):
            if abs(log_r[i] - r_j) >= log_q:
                k = i
                break
        if k >= n:
            break
        keep[m] = k
        m += 1
    if keep[m - 1] != n - 1:
        keep[m] = n - 1
        m += 1
    return keep[:m].copy()
