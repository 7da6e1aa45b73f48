"""Compiled (numba) kernel of the wall evidence's floor profiles
(:func:`bpcsp.detectors._wall_evidence._profile`), equal to rounding.

``_profile`` built its (A, D, S) grid of floor points in numpy -- the points, their
projection, the in-view and range masks, the separation from the line's own image, the
float32 map -- about ten array passes of 10-13 000 points each, three calls per
candidate (0.4 ms of its 0.65 ms per call on the bench's frames).  :func:`profile_map`
does those in one pass per point and returns what cv2.remap and the numpy reduction
after it read: the float32 map (-10 where masked) and the mask.

Equal to rounding, not to the bit: numpy's ``(pts - C) @ R`` goes through BLAS, whose
sums may fuse multiply-adds, the loop here does not (differences ~1e-13 px; the float32
map is the same except where a coordinate lies within that of a float32 rounding
boundary).  The numpy code stays in ``_profile`` as the reference (pinhole cameras only
here; a camera with distortion takes the numpy path); tests/test_evidence_kernels.py
compares them.  Compiled with ``cache=True`` like :mod:`._wall_kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._wall_kernels import _at_least

__all__ = ["profile_map"]


@njit(cache=True, nogil=True)
def profile_map(foot0, u, r, s, d, C, R, fx, skew, cx, fy, cy, width, height,
                max_range, min_sep, min_depth):
    """The floor points ``foot0 + s u + d r`` (directions r (A, 2), depths d (D,), steps
    s (S,)) projected through the pinhole (fx, skew, cx, fy, cy) of a camera at ``C``
    with optical->base rotation ``R``: (q (A*D, S, 2) float32 map with -10 where not
    ``ok``, ok (A, D, S) bool).  ``ok``: in view 2 px inside the border, within
    ``max_range`` of the camera's foot, and ``min_sep`` px or more from the image of
    the line point ``foot0 + s u``."""
    na, nd, ns = r.shape[0], d.shape[0], s.shape[0]
    q = np.empty((na * nd, ns, 2), np.float32)
    ok = np.zeros((na, nd, ns), np.bool_)
    c0, c1, c2 = C[0], C[1], C[2]
    rr = max_range * max_range
    sep_lo2, sep_hi2 = (min_sep * (1.0 - 1e-9)) ** 2, (min_sep * (1.0 + 1e-9)) ** 2
    wmax = width - 1 - 2.0
    hmax = height - 1 - 2.0
    # the line's own image per step (NaN behind the camera)
    lu = np.empty(ns)
    lv = np.empty(ns)
    for k in range(ns):
        x = foot0[0] + s[k] * u[0]
        y = foot0[1] + s[k] * u[1]
        a0, a1, a2 = x - c0, y - c1, 0.0 - c2
        qx = a0 * R[0, 0] + a1 * R[1, 0] + a2 * R[2, 0]
        qy = a0 * R[0, 1] + a1 * R[1, 1] + a2 * R[2, 1]
        qz = a0 * R[0, 2] + a1 * R[1, 2] + a2 * R[2, 2]
        if qz <= min_depth:
            lu[k] = np.nan
            lv[k] = np.nan
        else:
            uu = fx * qx / qz
            if skew != 0.0:
                uu += skew * qy / qz
            lu[k] = uu + cx
            lv[k] = fy * qy / qz + cy
    for a in range(na):
        for j in range(nd):
            row = a * nd + j
            for k in range(ns):
                x = (foot0[0] + s[k] * u[0]) + d[j] * r[a, 0]
                y = (foot0[1] + s[k] * u[1]) + d[j] * r[a, 1]
                a0, a1, a2 = x - c0, y - c1, 0.0 - c2
                qx = a0 * R[0, 0] + a1 * R[1, 0] + a2 * R[2, 0]
                qy = a0 * R[0, 1] + a1 * R[1, 1] + a2 * R[2, 1]
                qz = a0 * R[0, 2] + a1 * R[1, 2] + a2 * R[2, 2]
                good = False
                if qz > min_depth:
                    uu = fx * qx / qz
                    if skew != 0.0:
                        uu += skew * qy / qz
                    uu += cx
                    vv = fy * qy / qz + cy
                    dx, dy = x - c0, y - c1
                    if uu >= 2.0 and uu <= wmax and vv >= 2.0 and vv <= hmax and \
                            dx * dx + dy * dy <= rr:
                        eu, ev = uu - lu[k], vv - lv[k]
                        # NaN (the line behind the camera) compares False, as numpy's;
                        # libm's hypot only near the limit (_at_least: the same answer)
                        good = _at_least(eu, ev, min_sep, sep_lo2, sep_hi2)
                if good:
                    ok[a, j, k] = True
                    q[row, k, 0] = np.float32(uu)
                    q[row, k, 1] = np.float32(vv)
                else:
                    q[row, k, 0] = np.float32(-10.0)
                    q[row, k, 1] = np.float32(-10.0)
    return q, ok


@njit(cache=True, nogil=True, inline="always")
def _pin(x, y, z, C, R, fx, skew, cx, fy, cy, min_depth):
    """Pinhole pixel (u, v) of the base_link point (x, y, z); NaN behind the camera."""
    a0, a1, a2 = x - C[0], y - C[1], z - C[2]
    qx = a0 * R[0, 0] + a1 * R[1, 0] + a2 * R[2, 0]
    qy = a0 * R[0, 1] + a1 * R[1, 1] + a2 * R[2, 1]
    qz = a0 * R[0, 2] + a1 * R[1, 2] + a2 * R[2, 2]
    if qz <= min_depth:
        return np.nan, np.nan
    uu = fx * qx / qz
    if skew != 0.0:
        uu += skew * qy / qz
    return uu + cx, fy * qy / qz + cy


@njit(cache=True, nogil=True)
def anisotropy_dirs(fxy, n, C, R, fx, skew, cx, fy, cy, width, height, apart, min_depth):
    """:func:`._wall_evidence.anisotropy`'s geometry for the floor points ``fxy``
    (N, 2): their pixels uv (N, 2), the unit image direction dn (N, 2) of the floor line
    along ``n`` through each, and ok (N,): in view 2 px inside the border, the images of
    a vertical and of a floor line along ``u`` (n turned +90 degrees) at least
    ``apart`` (the sine of the angle) from dn's."""
    m = fxy.shape[0]
    uv = np.empty((m, 2))
    dn = np.empty((m, 2))
    ok = np.zeros(m, np.bool_)
    ux, uy = -n[1], n[0]
    en0, en1 = 1e-3 * n[0], 1e-3 * n[1]
    eu0, eu1 = 1e-3 * ux, 1e-3 * uy
    wmax = width - 1 - 2.0
    hmax = height - 1 - 2.0
    for i in range(m):
        x, y = fxy[i, 0], fxy[i, 1]
        u0, v0 = _pin(x, y, 0.0, C, R, fx, skew, cx, fy, cy, min_depth)
        u1, v1 = _pin(x + en0, y + en1, 0.0, C, R, fx, skew, cx, fy, cy, min_depth)
        u2, v2 = _pin(x, y, 1e-3, C, R, fx, skew, cx, fy, cy, min_depth)
        u3, v3 = _pin(x + eu0, y + eu1, 0.0, C, R, fx, skew, cx, fy, cy, min_depth)
        uv[i, 0], uv[i, 1] = u0, v0
        a0, a1 = u1 - u0, v1 - v0
        h = max(math.hypot(a0, a1), 1e-12)
        a0, a1 = a0 / h, a1 / h
        dn[i, 0], dn[i, 1] = a0, a1
        b0, b1 = u2 - u0, v2 - v0
        h = max(math.hypot(b0, b1), 1e-12)
        b0, b1 = b0 / h, b1 / h
        c0, c1 = u3 - u0, v3 - v0
        h = max(math.hypot(c0, c1), 1e-12)
        c0, c1 = c0 / h, c1 / h
        if not (u0 >= 2.0 and u0 <= wmax and v0 >= 2.0 and v0 <= hmax):
            continue                                   # NaN compares False
        if not (np.isfinite(a0) and np.isfinite(a1) and np.isfinite(b0)
                and np.isfinite(b1) and np.isfinite(c0) and np.isfinite(c1)):
            continue
        if abs(a0 * b1 - a1 * b0) >= apart and abs(a0 * c1 - a1 * c0) >= apart:
            ok[i] = True
    return uv, dn, ok
