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

__all__ = ["median", "median_rows", "order_statistics"]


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


def median_rows(a):
    """``np.median(a, axis=1)`` of a 2-D float32 / float64 array, the same values bit
    for bit: per row one single-kth partition at ``n//2`` and, for an even ``n``, the
    largest value below it, averaged as ``np.mean`` does (their sum over 2, in the
    array's dtype).  Rows are short where it is used (a slit's few dozen samples), and
    there ``np.median``'s cost is its calls, not the partition.  NaN anywhere, an empty
    axis, another dtype, or a zero median (which of -0.0 and 0.0 np.median keeps
    depends on its partition) go to ``np.median`` itself."""
    a = np.asarray(a)
    if a.ndim != 2 or a.shape[1] == 0 or a.dtype not in (np.float32, np.float64) \
            or np.isnan(a).any():
        return np.median(a, axis=1)
    n = a.shape[1]
    k = n // 2
    part = np.partition(a, k, axis=1)
    if n % 2:
        out = part[:, k].copy()
    else:
        out = (part[:, :k].max(1) + part[:, k]) / a.dtype.type(2)
    if not out.all():
        return np.median(a, axis=1)
    return out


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
