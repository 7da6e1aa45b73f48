"""Order statistics by one single-kth ``np.partition`` (numpy's own median and
percentiles pay for more).

``np.median`` of a float array partitions at ``[n//2 - 1, n//2, -1]`` (the last to see
a NaN), and numpy's partition with several kth is about 10x slower than with one: on
the 24 576 gradient values a frame's noise estimate reads, 0.28 ms against 0.025 ms
(``FrameGradient.from_gray`` runs 3-4 times a frame).  :func:`median` takes one
partition at ``n//2`` and the largest value below it: the same value, bit for bit
(the mean of the same one or two values in the same dtype, as ``np.median``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["median", "order_statistics"]


def median(a):
    """``np.median(a)`` of a 1-D array (flattened), the same value and type; NaN in
    ``a`` or an empty ``a`` go to ``np.median`` itself."""
    a = np.asarray(a).ravel()
    n = a.size
    if n == 0 or (a.dtype.kind in "fc" and np.isnan(a).any()):
        return np.median(a)
    k = n // 2
    part = np.partition(a, k)
    if n % 2:
        return np.mean(part[k:k + 1])
    # the (k-1)-th order statistic: the largest of the values partitioned below k
    return np.mean(np.array([part[:k].max(), part[k]], dtype=a.dtype))


def order_statistics(a, idx) -> list:
    """The values ``np.sort(a)[i]`` for each ``i`` in ``idx`` (a 1-D array without NaN),
    one single-kth partition each (an index and the next share it)."""
    a = np.asarray(a).ravel()
    n = a.size
    out = {}
    for i in sorted({int(i) for i in idx}):
        if i in out:
            continue
        part = np.partition(a, i)
        out[i] = part[i]
        if i + 1 < n:
            out[i + 1] = part[i + 1:].min()
    return [out[int(i)] for i in idx]
