"""Compiled (numba) kernels of the crossing-line evidence (:mod:`._wall_crossing`).

:func:`._wall_crossing.crossing_behind` spent ~5 ms a frame in numpy calls on ~40k
grid points: five projections of the crossing lines' sample grid, three direction
fields, their masks, the (N, 7, 2) map of the gradient reads and the tests on the
samples read.  These kernels do those loops in one pass each, around the one
``FloorGradient.sample`` (cv2.remap) the numpy path makes too:

* :func:`thin_lines` -- the crossing lines primed every 2 mm along the run, thinned to
  ``step_px`` apart in the image (``_thinned``), and the longest image of a crossing
  line over the band read (it sets the samples per line);
* :func:`crossing_grid` -- the grid's image points, the masks of the samples that are
  read (in view, off a vertical's and the candidate's own directions, off the
  candidate's image) and the float32 map of the gradient reads across each crossing
  line;
* :func:`thin_support` -- the thin-line test on the gradients read (a rise and a fall,
  each aligned with the crossing line's normal).

Equal to rounding: they recompute the geometry in another order (numpy's (N, 3) @
(3, 3) goes through BLAS, whose sums may fuse multiply-adds; differences ~1e-13 px).
The numpy code in :mod:`._wall_crossing` is their reference
(``_wall_crossing.USE_KERNELS = False``; tests/test_wall_crossing.py compares them).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._wall_kernels import _at_least, _project


@njit(cache=True, nogil=True)
def thin_lines(C, R, pin, min_depth, foot0, u, n, s, mid_m, near_m, far_m, step_px):
    """Indices of the crossing lines ``s`` (m along the candidate) kept, each at least
    ``step_px`` in the image from the last kept (measured ``mid_m`` behind the line;
    where either is not finite, kept), and the longest finite image of a kept line
    from ``near_m`` to ``far_m`` behind (NaN if none is finite)."""
    ns = s.shape[0]
    keep = np.empty(ns, np.int64)
    m = 0
    ax = ay = 0.0
    af = False
    for i in range(ns):
        x = foot0[0] + s[i] * u[0] - mid_m * n[0]
        y = foot0[1] + s[i] * u[1] - mid_m * n[1]
        bx, by = _project(x, y, 0.0, C, R, pin, min_depth)
        bf = np.isfinite(bx) and np.isfinite(by)
        if i == 0 or not (af and bf) or math.hypot(bx - ax, by - ay) >= step_px:
            keep[m] = i
            m += 1
            ax, ay, af = bx, by, bf
    longest = np.nan
    for j in range(m):
        si = s[keep[j]]
        x0 = foot0[0] + si * u[0] - near_m * n[0]
        y0 = foot0[1] + si * u[1] - near_m * n[1]
        x1 = foot0[0] + si * u[0] - far_m * n[0]
        y1 = foot0[1] + si * u[1] - far_m * n[1]
        p0x, p0y = _project(x0, y0, 0.0, C, R, pin, min_depth)
        p1x, p1y = _project(x1, y1, 0.0, C, R, pin, min_depth)
        d = math.hypot(p1x - p0x, p1y - p0y)
        if np.isfinite(d) and not (d <= longest):
            longest = d
    return keep[:m], longest


@njit(cache=True, nogil=True, inline="always")
def _unit2(dx, dy):
    h = math.hypot(dx, dy)
    return dx / h, dy / h


@njit(cache=True, nogil=True)
def crossing_grid(C, R, pin, min_depth, width, height, foot0, u, n, s, t, offs,
                  sin_vert, sin_along, min_sep_px):
    """The crossing lines' sample grid (S, T) of floor points ``foot0 + s u - t n``:
    image points ``uv`` (S, T, 2), the samples read ``ok`` (S, T), the image normals of
    the crossing lines at the samples read (N, 2) and the float32 points of the
    gradient reads ``uv + offs[k] * normal`` (N * K, 2), row-major over (sample, k)."""
    ns, nt, kk = s.shape[0], t.shape[0], offs.shape[0]
    uv = np.empty((ns, nt, 2))
    ok = np.zeros((ns, nt), np.bool_)
    nrm = np.empty((ns * nt, 2))
    m = 0
    cn0, cn1 = 1e-3 * n[0], 1e-3 * n[1]
    cu0, cu1 = 1e-3 * u[0], 1e-3 * u[1]
    sep_lo2 = (min_sep_px * (1.0 - 1e-9)) ** 2
    sep_hi2 = (min_sep_px * (1.0 + 1e-9)) ** 2
    for i in range(ns):
        bx = foot0[0] + s[i] * u[0]
        by = foot0[1] + s[i] * u[1]
        lu, lv = _project(bx, by, 0.0, C, R, pin, min_depth)
        for j in range(nt):
            px = bx - t[j] * n[0]
            py = by - t[j] * n[1]
            x, y = _project(px, py, 0.0, C, R, pin, min_depth)
            uv[i, j, 0] = x
            uv[i, j, 1] = y
            # (the cheap tests first: a sample outside the image needs no direction)
            if not (np.isfinite(x) and np.isfinite(y)):
                continue
            if not (x >= 2 and x <= width - 3 and y >= 2 and y <= height - 3):
                continue
            cx, cy = _project(px - cn0, py - cn1, 0.0, C, R, pin, min_depth)
            dcx, dcy = _unit2(cx - x, cy - y)
            if not (np.isfinite(dcx) and np.isfinite(dcy)):
                continue
            vx, vy = _project(px, py, 1e-3, C, R, pin, min_depth)
            dvx, dvy = _unit2(vx - x, vy - y)
            if not (abs(dcx * dvy - dcy * dvx) >= sin_vert):
                continue
            ax, ay = _project(px + cu0, py + cu1, 0.0, C, R, pin, min_depth)
            dax, day = _unit2(ax - x, ay - y)
            if not (abs(dcx * day - dcy * dax) >= sin_along):
                continue
            if not _at_least(x - lu, y - lv, min_sep_px, sep_lo2, sep_hi2):
                continue
            ok[i, j] = True
            nrm[m, 0] = -dcy
            nrm[m, 1] = dcx
            m += 1
    q = np.empty((m * kk, 2), np.float32)
    c = 0
    for i in range(ns):
        for j in range(nt):
            if ok[i, j]:
                x, y = uv[i, j, 0], uv[i, j, 1]
                nx, ny = nrm[c, 0], nrm[c, 1]
                for k in range(kk):
                    q[c * kk + k, 0] = np.float32(x + offs[k] * nx)
                    q[c * kk + k, 1] = np.float32(y + offs[k] * ny)
                c += 1
    return uv, ok, nrm[:m], q


@njit(cache=True, nogil=True)
def thin_support(g, nrm, thr, cos_al, thin_line):
    """Per sample read (N): its gradients ``g`` (N, K, 2) float32 across the crossing
    line (normal ``nrm`` (N, 2)) rise to ``thr`` and fall to ``-thr`` (``thin_line``;
    else either), each within the alignment ``cos_al`` of the normal."""
    n, kk = g.shape[0], g.shape[1]
    out = np.zeros(n, np.bool_)
    for i in range(n):
        nx, ny = nrm[i, 0], nrm[i, 1]
        rise = fall = False
        for k in range(kk):
            g0 = np.float64(g[i, k, 0])
            g1 = np.float64(g[i, k, 1])
            a = g0 * nx + g1 * ny
            # the alignment (a libm hypot) only where it can decide
            if (a >= thr and not rise) or (-a >= thr and not fall):
                if abs(a) >= cos_al * math.hypot(g0, g1):
                    if a >= thr:
                        rise = True
                    if -a >= thr:
                        fall = True
            if rise and fall:
                break
        out[i] = (rise and fall) if thin_line else (rise or fall)
    return out
