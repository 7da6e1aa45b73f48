"""Compiled (numba) kernels of the wall detector's sensing, value for value.

The wall detector (:mod:`bpcsp.detectors.wall`) spent its time in many small numpy
calls, not in arithmetic: every line search built (N, K, 2) sample grids, remapped them,
took dot products, argmaxes and masks, one call at a time.  These kernels do each of
those loops in one compiled pass.  The numpy code stays beside each call in wall.py as
the reference (``_wall_view.USE_KERNELS = False``); tests/test_wall_kernels.py compares them.

Exact (the reference's values to the bit; they only reorder work):

* :func:`interleave_band` (and :func:`grad_band`, the whole band image compiled, kept
  as a reference of the Sobel) -- OpenCV's spatialGradient stored x16 into the
  interleaved int16 image, the intensity x64 and the 1/16 subsample of the gradient
  the noise level is taken from, in one pass instead of five strided numpy passes.
* :func:`grid_map` / :func:`points_map` + cv2.remap + :func:`across_from` /
  :func:`aligned_from` -- the line searches' gradient samples: the float32 map of the
  grid ``uv + offset * normal`` and the signed gradient across it, around one
  cv2.remap (~1.4x faster per sample than the scalar :func:`_remap1`, which
  reproduces cv2.remap bit for bit from cv2's own 32 x 32 weight table, :data:`_TAB`,
  and serves :func:`remap_grad` / :func:`across`; a kernel sampling the band itself
  inside the line search's pass was measured slower than map + cv2.remap + reduction,
  docs/performance.md).
* :func:`bottoms_core` -- the primed line search's per-sample peak, support test and
  longest supported run per line, both gradient signs (``_sense_bottoms``).
* :func:`ridge_core` -- the ridge-point peak selection and parabola (``_ridge_points``).
* :func:`top_votes` / :func:`top_votes_from` -- the baseboard-top height vote.

Equal to rounding (they recompute geometry or sums in another order: numpy's
(N, 3) @ (3, 3) goes through BLAS, whose sums may fuse multiply-adds; differences are
~1e-13 px, 1e-9 relative in the finite-difference sigmas):

* :func:`line_grid` -- ``_line_samples`` + ``_image_of``: projection of each line at
  coarse points, its longest visible run, arc-length resampling, the image normals.
* :func:`top_grid` -- ``_sense_top``'s grid of hypothesised top lines.
* :func:`irls_line` -- the refinement's soft-L1 TLS line fit (``_fit_bottom``).
* :func:`group_candidates` -- ``_candidates``' greedy grouping and TLS floor lines.

This module imports numba; :mod:`bpcsp.detectors.wall` imports it on first use (not
when bpcsp is imported).  The kernels are compiled with ``cache=True``: a fresh process
loads them from ``__pycache__`` (or compiles them once when no cache is there).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

f32 = np.float32
inv32 = f32(1.0 / 32.0)
one = f32(1.0)


@njit(cache=True, nogil=True, inline="always")
def _px(img, yy, xx, c):
    if 0 <= yy < img.shape[0] and 0 <= xx < img.shape[1]:
        return f32(img[yy, xx, c])
    return f32(0.0)


def _bilinear_table():
    """cv2.remap's INTER_LINEAR weight table (INTER_BITS 5): row (fy * 32 + fx) holds
    the float32 weights of the four neighbours at fraction (fx, fy) / 32, the products
    OpenCV's initInterTab2D forms ((1 - ty)(1 - tx), (1 - ty) tx, ty (1 - tx), ty tx)."""
    t = np.arange(32, dtype=np.float32) * inv32
    ty, tx = np.meshgrid(t, t, indexing="ij")
    tab = np.stack([(one - ty) * (one - tx), (one - ty) * tx, ty * (one - tx), ty * tx], -1)
    return np.ascontiguousarray(tab.reshape(1024, 4), dtype=np.float32)


#: (1024, 4) float32: cv2's bilinear weights, frozen into the kernels as a constant
_TAB = _bilinear_table()
#: 1.5 * 2^52: (t + _MAGIC) - _MAGIC is the double t rounded half to even (|t| < 2^51,
#: IEEE arithmetic in the default rounding mode; no branch, no libm call)
_MAGIC = 6755399441055744.0


@njit(cache=True, nogil=True)
def _remap1(img, x, y):
    """cv2.remap's INTER_LINEAR value (as float32 of the int16 result) of both
    channels at band pixel (x, y) (float32), 0 outside, bit for bit: the fixed-point
    coordinate x * 32 rounded half to even as cvRound does (exact in double for
    |x| <= 1e6), the weights looked up in cv2's own table (:data:`_TAB`), the four
    neighbours summed in cv2's order, the sum rounded half to even and saturated
    (saturate_cast<short>)."""
    if not (abs(x) <= 1e6 and abs(y) <= 1e6):        # (also NaN and infinities)
        return f32(0.0), f32(0.0)
    sx = int((np.float64(x) * 32.0 + _MAGIC) - _MAGIC)
    sy = int((np.float64(y) * 32.0 + _MAGIC) - _MAGIC)
    x0, y0 = sx >> 5, sy >> 5
    j = ((sy & 31) << 5) | (sx & 31)
    w0, w1, w2, w3 = _TAB[j, 0], _TAB[j, 1], _TAB[j, 2], _TAB[j, 3]
    h, w = img.shape[0], img.shape[1]
    if 0 <= x0 < w - 1 and 0 <= y0 < h - 1:
        t0 = f32(img[y0, x0, 0]) * w0 + f32(img[y0, x0 + 1, 0]) * w1 + \
            f32(img[y0 + 1, x0, 0]) * w2 + f32(img[y0 + 1, x0 + 1, 0]) * w3
        t1 = f32(img[y0, x0, 1]) * w0 + f32(img[y0, x0 + 1, 1]) * w1 + \
            f32(img[y0 + 1, x0, 1]) * w2 + f32(img[y0 + 1, x0 + 1, 1]) * w3
    else:
        t0 = _px(img, y0, x0, 0) * w0 + _px(img, y0, x0 + 1, 0) * w1 + \
            _px(img, y0 + 1, x0, 0) * w2 + _px(img, y0 + 1, x0 + 1, 0) * w3
        t1 = _px(img, y0, x0, 1) * w0 + _px(img, y0, x0 + 1, 1) * w1 + \
            _px(img, y0 + 1, x0, 1) * w2 + _px(img, y0 + 1, x0 + 1, 1) * w3
    r0 = min(max(np.rint(t0), f32(-32768.0)), f32(32767.0))
    r1 = min(max(np.rint(t1), f32(-32768.0)), f32(32767.0))
    return r0, r1


@njit(cache=True, nogil=True)
def remap_grad(img, y0, scale, xy):
    """(M, 2) float32 gradient at full-image pixels xy (M, 2) float64: what
    ``_Band.sample`` returns (float32 map, minus float32 y0, remap, x scale)."""
    m = xy.shape[0]
    out = np.empty((m, 2), np.float32)
    fy0 = f32(y0)
    for i in range(m):
        r0, r1 = _remap1(img, f32(xy[i, 0]), f32(xy[i, 1]) - fy0)
        out[i, 0] = r0 * scale
        out[i, 1] = r1 * scale
    return out


@njit(cache=True, nogil=True)
def across(img, y0, scale, uv, nrm, offs):
    """The signed gradient across the line, a (N, K) float64, and the samples g
    (N, K, 2) float32, at uv[i] + offs[k] * nrm[i] (``_Band.across`` of the grid
    the line searches build)."""
    n, kk = uv.shape[0], offs.shape[0]
    a = np.empty((n, kk))
    g = np.empty((n, kk, 2), np.float32)
    fy0 = f32(y0)
    for i in range(n):
        ux, uy, nx, ny = uv[i, 0], uv[i, 1], nrm[i, 0], nrm[i, 1]
        for k in range(kk):
            o = offs[k]
            px = ux + o * nx
            py = uy + o * ny
            r0, r1 = _remap1(img, f32(px), f32(py) - fy0)
            g0 = r0 * scale
            g1 = r1 * scale
            g[i, k, 0] = g0
            g[i, k, 1] = g1
            a[i, k] = np.float64(g0) * nx + np.float64(g1) * ny
    return a, g


@njit(cache=True, nogil=True, inline="always")
def _mag(g0, g1):
    return np.sqrt(g0 * g0 + g1 * g1)


@njit(cache=True, nogil=True, inline="always")
def _keep_group(first, last, count, si, ln, g_start, g_end, g_cnt):
    """A finished group of supported samples (g_start..g_end, g_cnt samples) on line
    ``ln``: kept as that line's run when longer than the one it has (the first of equal
    runs stays)."""
    if g_cnt > count[si, ln]:
        first[si, ln] = g_start
        last[si, ln] = g_end
        count[si, ln] = g_cnt


@njit(cache=True, nogil=True)
def bottoms_core(a, g, ids, n_lines, thr, cos_al, gap):
    """Per sign (+1, -1): the peak offset k (N,), its value (N,), support (N,) and
    the longest supported run of each line with gaps up to ``gap`` samples bridged
    (first index, last index, count; the first of equal runs): ``_sense_bottoms``'s
    argmax, support test and ``_group_runs``."""
    n, kk = a.shape[0], a.shape[1]
    ks = np.empty((2, n), np.int64)
    vals = np.empty((2, n))
    sups = np.zeros((2, n), np.bool_)
    first = np.zeros((2, n_lines), np.int64)
    last = np.zeros((2, n_lines), np.int64)
    count = np.zeros((2, n_lines), np.int64)
    for si in range(2):
        sign = 1.0 if si == 0 else -1.0
        for i in range(n):
            best = sign * a[i, 0]
            kb = 0
            for k in range(1, kk):
                v = sign * a[i, k]
                if v > best:
                    best = v
                    kb = k
            ks[si, i] = kb
            vals[si, i] = best
            sups[si, i] = (best >= thr) and \
                (best >= cos_al * np.float64(_mag(g[i, kb, 0], g[i, kb, 1])))
        # runs of supported samples: a new group where the gap exceeds ``gap`` or
        # the line changes; a line keeps its first longest group
        g_start = 0
        g_end = 0
        g_cnt = 0
        prev = -1
        for i in range(n):
            if not sups[si, i]:
                continue
            if g_cnt > 0 and i - prev <= gap + 1 and ids[i] == ids[prev]:
                g_end = i
                g_cnt += 1
            else:
                if g_cnt > 0:
                    _keep_group(first, last, count, si, ids[g_start], g_start, g_end, g_cnt)
                g_start = i
                g_end = i
                g_cnt = 1
            prev = i
        if g_cnt > 0:
            _keep_group(first, last, count, si, ids[g_start], g_start, g_end, g_cnt)
    return ks, vals, sups, first, last, count


@njit(cache=True, nogil=True)
def ridge_core(a, g, offs, sign, thr, cos_al, floor_most, side, half, floor_half,
               valley_ratio, peak_ratio, outside):
    """``_ridge_points``'s peak per sample: (offset (N,), ok (N,)) -- the
    parabola-refined offset of the peak (with ``floor_most``: the significant local
    maximum nearest the floor joined to the strongest one) and whether it is kept."""
    n, kk = a.shape[0], a.shape[1]
    off = np.empty(n)
    okk = np.zeros(n, np.bool_)
    v = np.empty(kk)
    allowed = np.ones(kk, np.bool_)
    tf = np.empty(kk)
    if floor_most:
        for k in range(kk):
            tf[k] = side * offs[k]
            allowed[k] = (tf[k] <= floor_half + 1e-9) and (-tf[k] <= half + 1e-9)
    step = offs[1] - offs[0]
    for i in range(n):
        for k in range(kk):
            x = sign * a[i, k]
            v[k] = x if allowed[k] else outside
        kg = 0
        vmax = v[0]
        for k in range(1, kk):
            if v[k] > vmax:
                vmax = v[k]
                kg = k
        if floor_most:
            hv = valley_ratio * vmax
            low_left = -1
            for k in range(kg):
                if not v[k] >= hv:
                    low_left = k
            low_right = kk
            for k in range(kk - 1, kg, -1):
                if not v[k] >= hv:
                    low_right = k
            lim = max(thr, peak_ratio * vmax)
            kb = 1
            best = -np.inf
            interior = False
            for j in range(1, kk - 1):
                if v[j] >= v[j - 1] and v[j] > v[j + 1] and allowed[j - 1] and \
                        allowed[j + 1] and low_left < j < low_right and v[j] >= lim:
                    interior = True
                    if tf[j] > best:
                        best = tf[j]
                        kb = j
            k = kb
        else:
            k = kg
            interior = 0 < k < kk - 1
        kc = min(max(k, 1), kk - 2)
        va, vb, vc = v[kc - 1], v[kc], v[kc + 1]
        ok = interior and va > outside and vc > outside
        if not ok:
            va = vb = vc = 0.0
        den = va - 2 * vb + vc
        frac = 0.5 * (va - vc) / den if abs(den) > 1e-12 else 0.0
        off[i] = offs[kc] + min(max(frac, -0.5), 0.5) * step
        okk[i] = ok and vb >= thr and \
            vb >= cos_al * np.float64(_mag(g[i, kc, 0], g[i, kc, 1]))
    return off, okk


@njit(cache=True, nogil=True)
def _ridge_votes(a, strong, eligible, lo, hi):
    """Per sign (+1, -1) the fraction (H,) of samples with a ridge of the aligned
    gradient ``a`` (H, S) -- a ``strong`` sample of that sign no weaker than its
    neighbours in height -- within their tolerance band [lo, hi] of each height."""
    nh, ns = a.shape[0], a.shape[1]
    frac = np.zeros((2, nh))
    ridge = np.zeros((nh, ns), np.bool_)
    cnt = np.zeros((nh + 1, ns), np.int64)
    for si in range(2):
        sign = 1.0 if si == 0 else -1.0
        for j in range(nh):
            for s in range(ns):
                v = sign * a[j, s]
                rr = strong[j, s] and v > 0
                if rr and j > 0 and not v >= sign * a[j - 1, s]:
                    rr = False
                if rr and j < nh - 1 and not v >= sign * a[j + 1, s]:
                    rr = False
                ridge[j, s] = rr
        for s in range(ns):
            cnt[0, s] = 0
            for j in range(nh):
                cnt[j + 1, s] = cnt[j, s] + (1 if ridge[j, s] else 0)
        for j in range(nh):
            c = 0
            for s in range(ns):
                if eligible[j, s] and cnt[hi[j, s] + 1, s] - cnt[lo[j, s], s] > 0:
                    c += 1
            frac[si, j] = c / ns
    return frac


@njit(cache=True, nogil=True)
def top_votes(a, m, eligible, lo, hi, thr, cos_al):
    """``_sense_top``'s vote: per sign (+1, -1) the fraction (H,) of samples with a
    ridge of the gradient within their tolerance band of each height."""
    nh, ns = a.shape[0], a.shape[1]
    strong = np.zeros((nh, ns), np.bool_)
    for j in range(nh):
        for s in range(ns):
            ax = abs(a[j, s])
            strong[j, s] = ax >= thr and ax >= cos_al * np.float64(m[j, s]) and \
                eligible[j, s]
    return _ridge_votes(a, strong, eligible, lo, hi)


@njit(cache=True, nogil=True)
def _sobel_row(g, img, inten, y, ym, yp):
    """One row of :func:`grad_band`: interior columns in a branch-free loop, the two
    border columns (reflect-101) after it."""
    w = g.shape[1]
    r0, r1, r2 = g[ym], g[y], g[yp]
    for x in range(1, w - 1):
        a00, a02 = np.int32(r0[x - 1]), np.int32(r0[x + 1])
        a20, a22 = np.int32(r2[x - 1]), np.int32(r2[x + 1])
        gx = (a02 - a00) + 2 * (np.int32(r1[x + 1]) - np.int32(r1[x - 1])) + (a22 - a20)
        gy = (a20 - a00) + 2 * (np.int32(r2[x]) - np.int32(r0[x])) + (a22 - a02)
        img[y, x, 0] = gx << 4
        img[y, x, 1] = gy << 4
        inten[y, x] = np.int32(r1[x]) << 6
    for x in (0, w - 1):
        xm = x - 1 if x > 0 else 1
        xp = x + 1 if x < w - 1 else w - 2
        a00, a02 = np.int32(r0[xm]), np.int32(r0[xp])
        a20, a22 = np.int32(r2[xm]), np.int32(r2[xp])
        gx = (a02 - a00) + 2 * (np.int32(r1[xp]) - np.int32(r1[xm])) + (a22 - a20)
        gy = (a20 - a00) + 2 * (np.int32(r2[x]) - np.int32(r0[x])) + (a22 - a02)
        img[y, x, 0] = gx << 4
        img[y, x, 1] = gy << 4
        inten[y, x] = np.int32(r1[x]) << 6


@njit(cache=True, nogil=True)
def grad_band(g):
    """The x16 interleaved Sobel image (H, W, 2) int16, the intensity x64 (H, W)
    int16 and the gradient's 1/16 subsample gx, gy (float32, x0.125) of the blurred
    uint8 band ``g`` (H, W >= 2), with spatialGradient's reflect-101 border."""
    h, w = g.shape
    img = np.empty((h, w, 2), np.int16)
    inten = np.empty((h, w), np.int16)
    for y in range(h):
        _sobel_row(g, img, inten, y, y - 1 if y > 0 else 1, y + 1 if y < h - 1 else h - 2)
    hs, ws = (h + 3) // 4, (w + 3) // 4
    sx = np.empty((hs, ws), np.float32)
    sy = np.empty((hs, ws), np.float32)
    for i in range(hs):
        for j in range(ws):
            # (the stored x16 value is exact: x0.125 / 16)
            sx[i, j] = f32(img[4 * i, 4 * j, 0]) * f32(0.0078125)
            sy[i, j] = f32(img[4 * i, 4 * j, 1]) * f32(0.0078125)
    return img, inten, sx, sy


# --- geometry: the line searches' sample grids ---------------------------------------
# (the same formulas as wall.py's numpy; values agree to rounding, not bit for bit:
# numpy's (N, 3) @ (3, 3) goes through BLAS, whose sums may fuse multiply-adds)
@njit(cache=True, nogil=True, inline="always")
def _project_cam(q0, q1, q2, pin, min_depth):
    """Pixel (u, v) of camera-frame point (q0, q1, q2) through the pinhole ``pin``
    (fx, skew, cx, fy, cy); NaN behind the camera."""
    if q2 <= min_depth:
        return np.nan, np.nan
    u = pin[0] * q0 / q2
    if pin[1] != 0.0:
        u += pin[1] * q1 / q2
    return u + pin[2], pin[3] * q1 / q2 + pin[4]


@njit(cache=True, nogil=True, inline="always")
def _project(x, y, z, C, R, pin, min_depth):
    """Pixel (u, v) of base_link point (x, y, z) through the pinhole ``pin`` (fx, skew,
    cx, fy, cy); NaN behind the camera (``_View.project``)."""
    dx, dy, dz = x - C[0], y - C[1], z - C[2]
    q0 = dx * R[0, 0] + dy * R[1, 0] + dz * R[2, 0]
    q1 = dx * R[0, 1] + dy * R[1, 1] + dz * R[2, 1]
    q2 = dx * R[0, 2] + dy * R[1, 2] + dz * R[2, 2]
    return _project_cam(q0, q1, q2, pin, min_depth)


@njit(cache=True, nogil=True, inline="always")
def _at_least(dx, dy, lim, lo2, hi2):
    """``math.hypot(dx, dy) >= lim`` (the same answer; False for NaN), libm's hypot
    only where the plain squared length is within 1e-9 of ``lim`` (``lo2``, ``hi2``:
    the squares of lim (1 -+ 1e-9)): hypot is accurate to an ulp, the square to a few."""
    d2 = dx * dx + dy * dy
    if d2 >= hi2:
        return True
    if d2 <= lo2:
        return False
    return math.hypot(dx, dy) >= lim


@njit(cache=True, nogil=True, inline="always")
def _within(dx, dy, mr, lo2, hi2):
    """``np.hypot(dx, dy) <= mr`` (the same answer), the libm hypot only where the
    plain squared distance is within 1e-9 of ``mr`` (hypot is accurate to an ulp,
    the square to a few: farther from the limit they cannot disagree)."""
    d2 = dx * dx + dy * dy
    if d2 <= lo2:
        return True
    if d2 >= hi2:
        return False
    return np.hypot(dx, dy) <= mr


@njit(cache=True, nogil=True)
def line_grid(C, R, pin, min_depth, width, height, cphi, sphi, rho, h, lo, hi, n_coarse,
              max_range, step_px, ds):
    """``_line_samples`` + ``_image_of`` of lines (cphi, sphi, rho) at height h, the
    visible finite samples only: (s (M,), line id (M,), uv (M, 2), normals (M, 2)).

    Each line is projected at ``n_coarse`` points over [lo, hi]; its longest run of
    visible points (in the image's 1-px margin, in front, within ``max_range``; the
    first of equal runs, at least 2 points) is resampled every ``step_px`` of image
    arc length; the normal is the left normal of the image direction of +s."""
    nl = cphi.shape[0]
    cx, cy = C[0], C[1]
    mr = max_range + 1e-9
    mr_lo2, mr_hi2 = (mr * (1.0 - 1e-9)) ** 2, (mr * (1.0 + 1e-9)) ** 2
    ss = np.empty((nl, n_coarse))
    arcs = np.zeros((nl, n_coarse))
    r0s = np.zeros(nl, np.int64)
    r1s = np.full(nl, -1, np.int64)
    ms = np.zeros(nl, np.int64)
    us = np.empty(n_coarse)
    vs = np.empty(n_coarse)
    ok = np.zeros(n_coarse, np.bool_)
    tstep = 1.0 / (n_coarse - 1)
    for c in range(nl):
        bx, by = cx - rho[c] * cphi[c], cy - rho[c] * sphi[c]
        for i in range(n_coarse):
            t = i * tstep if i < n_coarse - 1 else 1.0
            s = lo[c] + (hi[c] - lo[c]) * t
            ss[c, i] = s
            x = bx - s * sphi[c]
            y = by + s * cphi[c]
            u, v = _project(x, y, h, C, R, pin, min_depth)
            us[i], vs[i] = u, v
            ok[i] = np.isfinite(u) and u >= 1 and u <= width - 2 and v >= 1 and \
                v <= height - 2 and _within(x - cx, y - cy, mr, mr_lo2, mr_hi2)
        # the longest run of visible points (the first of equal ones)
        best_len, best0, cur0 = 0, 0, -1
        for i in range(n_coarse + 1):
            if i < n_coarse and ok[i]:
                if cur0 < 0:
                    cur0 = i
            elif cur0 >= 0:
                if i - cur0 > best_len:
                    best_len, best0 = i - cur0, cur0
                cur0 = -1
        if best_len < 2:
            continue
        r0, r1 = best0, best0 + best_len - 1
        arcs[c, r0] = 0.0
        for i in range(r0 + 1, r1 + 1):
            arcs[c, i] = arcs[c, i - 1] + np.hypot(us[i] - us[i - 1], vs[i] - vs[i - 1])
        total = arcs[c, r1]
        r0s[c], r1s[c] = r0, r1
        if total >= 2 * step_px:
            ms[c] = int(np.floor(total / step_px - 1e-9) + 1)
    m_all = ms.sum()
    s_out = np.empty(m_all)
    id_out = np.empty(m_all, np.int64)
    uv = np.empty((m_all, 2))
    nrm = np.empty((m_all, 2))
    n = 0
    for c in range(nl):
        if ms[c] == 0:
            continue
        r0, r1 = r0s[c], r1s[c]
        xs = np.empty(ms[c])
        for k in range(ms[c]):
            xs[k] = k * step_px
        sv = np.interp(xs, arcs[c, r0:r1 + 1], ss[c, r0:r1 + 1])
        bx, by = cx - rho[c] * cphi[c], cy - rho[c] * sphi[c]
        for k in range(ms[c]):
            s = sv[k]
            u0, v0 = _project(bx - s * sphi[c], by + s * cphi[c], h, C, R, pin, min_depth)
            s2 = s + ds
            u1, v1 = _project(bx - s2 * sphi[c], by + s2 * cphi[c], h, C, R, pin,
                              min_depth)
            if not (np.isfinite(u0) and np.isfinite(v0)):
                continue
            du, dv = u1 - u0, v1 - v0
            nn = max(np.hypot(du, dv), 1e-12)
            s_out[n] = s
            id_out[n] = c
            uv[n, 0], uv[n, 1] = u0, v0
            nrm[n, 0], nrm[n, 1] = -(dv / nn), du / nn
            n += 1
    return s_out[:n], id_out[:n], uv[:n], nrm[:n]


@njit(cache=True, nogil=True)
def aligned_grid(img, y0, scale, uv, nrm):
    """``_Band.aligned`` of samples uv (H, S, 2) with one normal per column nrm (S, 2):
    the signed gradient along the normal (H, S) float64 and |gradient| (H, S) float32."""
    nh, ns = uv.shape[0], uv.shape[1]
    a = np.empty((nh, ns))
    m = np.empty((nh, ns), np.float32)
    fy0 = f32(y0)
    for j in range(nh):
        for s in range(ns):
            r0, r1 = _remap1(img, f32(uv[j, s, 0]), f32(uv[j, s, 1]) - fy0)
            g0 = r0 * scale
            g1 = r1 * scale
            a[j, s] = np.float64(g0) * nrm[s, 0] + np.float64(g1) * nrm[s, 1]
            m[j, s] = np.sqrt(g0 * g0 + g1 * g1)
    return a, m


# --- cv2.remap between two compiled passes ---------------------------------------------
# (cv2.remap interpolates ~1.4x faster than the scalar :func:`_remap1`; these kernels
# build its float32 map and reduce its int16 samples without numpy's temporaries)
@njit(cache=True, nogil=True)
def grid_map(uv, nrm, offs, y0, cols):
    """The remap map (rows, cols, 2) float32 of the grid uv[i] + offs[k] * nrm[i] in
    band coordinates (y minus y0), row-major over (i, k), padded with -1e4 (outside).
    ``cols`` is the most columns a row may have; the rows are as short as that allows
    (cv2.remap samples every map entry, a pad as dearly as a point: a map of a few
    thousand points padded to 16384 cost three times its points)."""
    n, kk = uv.shape[0], offs.shape[0]
    m = n * kk
    rows = max(1, -(-m // cols))
    cols = max(1, -(-m // rows))         # the fewest columns: remap pads at most rows - 1
    out = np.full((rows * cols, 2), f32(-1e4))
    fy0 = f32(y0)
    for i in range(n):
        ux, uy, nx, ny = uv[i, 0], uv[i, 1], nrm[i, 0], nrm[i, 1]
        for k in range(kk):
            o = offs[k]
            out[i * kk + k, 0] = f32(ux + o * nx)
            out[i * kk + k, 1] = f32(uy + o * ny) - fy0
    return out.reshape(rows, cols, 2)


@njit(cache=True, nogil=True)
def points_map(xy, y0, cols):
    """The remap map (rows, cols, 2) float32 of points xy (M, 2) float64 in band
    coordinates, padded with -1e4."""
    m = xy.shape[0]
    rows = max(1, -(-m // cols))
    cols = max(1, -(-m // rows))         # the fewest columns: remap pads at most rows - 1
    out = np.full((rows * cols, 2), f32(-1e4))
    fy0 = f32(y0)
    for i in range(m):
        out[i, 0] = f32(xy[i, 0])
        out[i, 1] = f32(xy[i, 1]) - fy0
    return out.reshape(rows, cols, 2)


@njit(cache=True, nogil=True)
def across_from(r, nrm, kk, scale):
    """a (N, K) float64 and g (N, K, 2) float32 from the remapped int16 samples r
    (rows, cols, 2) of :func:`grid_map` (``_Band.across``)."""
    n = nrm.shape[0]
    flat = r.reshape(-1, 2)
    a = np.empty((n, kk))
    g = np.empty((n, kk, 2), np.float32)
    for i in range(n):
        nx, ny = nrm[i, 0], nrm[i, 1]
        for k in range(kk):
            g0 = f32(flat[i * kk + k, 0]) * scale
            g1 = f32(flat[i * kk + k, 1]) * scale
            g[i, k, 0] = g0
            g[i, k, 1] = g1
            a[i, k] = np.float64(g0) * nx + np.float64(g1) * ny
    return a, g


@njit(cache=True, nogil=True)
def runs_from(r, nrm, kk, scale, ids, n_lines, thr, cos_al, gap):
    """:func:`across_from` then :func:`bottoms_core`'s runs (first, last, count) in one
    pass, without the (N, K) samples, peaks and support arrays (the family test's
    hundred primed lines read only the runs; the same values)."""
    n = nrm.shape[0]
    flat = r.reshape(-1, 2)
    first = np.zeros((2, n_lines), np.int64)
    last = np.zeros((2, n_lines), np.int64)
    count = np.zeros((2, n_lines), np.int64)
    g_start = np.zeros(2, np.int64)
    g_end = np.zeros(2, np.int64)
    g_cnt = np.zeros(2, np.int64)
    prev = np.full(2, -1, np.int64)
    a = np.empty(kk)
    ga = np.empty(kk, np.float32)
    gb = np.empty(kk, np.float32)
    for i in range(n):
        nx, ny = nrm[i, 0], nrm[i, 1]
        for k in range(kk):
            g0 = f32(flat[i * kk + k, 0]) * scale
            g1 = f32(flat[i * kk + k, 1]) * scale
            ga[k], gb[k] = g0, g1
            a[k] = np.float64(g0) * nx + np.float64(g1) * ny
        for si in range(2):
            sign = 1.0 if si == 0 else -1.0
            best = sign * a[0]
            kb = 0
            for k in range(1, kk):
                v = sign * a[k]
                if v > best:
                    best = v
                    kb = k
            # (the magnitude, a square root, only at the peak and only where the
            # threshold leaves the alignment to decide: the same test)
            sup = (best >= thr) and (best >= cos_al * np.float64(_mag(ga[kb], gb[kb])))
            if not sup:
                continue
            if g_cnt[si] > 0 and i - prev[si] <= gap + 1 and ids[i] == ids[prev[si]]:
                g_end[si] = i
                g_cnt[si] += 1
            else:
                if g_cnt[si] > 0:
                    _keep_group(first, last, count, si, ids[g_start[si]], g_start[si],
                                g_end[si], g_cnt[si])
                g_start[si] = i
                g_end[si] = i
                g_cnt[si] = 1
            prev[si] = i
    for si in range(2):
        if g_cnt[si] > 0:
            _keep_group(first, last, count, si, ids[g_start[si]], g_start[si], g_end[si],
                        g_cnt[si])
    return first, last, count


@njit(cache=True, nogil=True)
def aligned_from(r, nrm, nh, scale):
    """``_Band.aligned`` (a (H, S) float64, |g| (H, S) float32) from the remapped
    samples r of :func:`points_map` of a (H, S) grid with one normal per column."""
    ns = nrm.shape[0]
    flat = r.reshape(-1, 2)
    a = np.empty((nh, ns))
    m = np.empty((nh, ns), np.float32)
    for j in range(nh):
        for s in range(ns):
            g0 = f32(flat[j * ns + s, 0]) * scale
            g1 = f32(flat[j * ns + s, 1]) * scale
            a[j, s] = np.float64(g0) * nrm[s, 0] + np.float64(g1) * nrm[s, 1]
            m[j, s] = np.sqrt(g0 * g0 + g1 * g1)
    return a, m


@njit(cache=True, nogil=True)
def top_grid(C, R, pin, min_depth, width, height, cphi, sphi, rho, s, h_hi, height_step,
             min_sep, y0, cols):
    """``_sense_top``'s grid of hypothesised top lines: heights hs (H,), the remap map
    of their pixels (H, S) (non-finite ones moved outside), the normals (S, 2), the
    eligible samples (H, S) and each sample's tolerance band lo, hi (H, S) along h.
    hs is empty when the line cannot be primed."""
    ns = s.shape[0]
    bx, by = C[0] - rho * cphi, C[1] - rho * sphi
    q = np.empty((ns, 3))
    nrm = np.zeros((ns, 2))
    n_ok = np.zeros(ns, np.bool_)
    rate = np.empty(ns)
    ez0, ez1, ez2 = R[2, 0], R[2, 1], R[2, 2]
    rmax = -np.inf
    finite_rate = True
    for i in range(ns):
        for t in range(2):
            si = s[i] + (1e-3 if t else 0.0)
            dx, dy, dz = bx - si * sphi - C[0], by + si * cphi - C[1], 0.0 - C[2]
            q0 = dx * R[0, 0] + dy * R[1, 0] + dz * R[2, 0]
            q1 = dx * R[0, 1] + dy * R[1, 1] + dz * R[2, 1]
            q2 = dx * R[0, 2] + dy * R[1, 2] + dz * R[2, 2]
            if t == 0:
                q[i, 0], q[i, 1], q[i, 2] = q0, q1, q2
                ua, va = _project_cam(q0, q1, q2, pin, min_depth)
            else:
                ub, vb = _project_cam(q0, q1, q2, pin, min_depth)
        du, dv = ub - ua, vb - va
        nn = max(np.hypot(du, dv), 1e-12)
        nx, ny = -(dv / nn), du / nn
        hh = 0.5 * h_hi
        pa = _project_cam(q[i, 0] + hh * ez0, q[i, 1] + hh * ez1, q[i, 2] + hh * ez2, pin,
                          min_depth)
        hh = 0.5 * h_hi + 1e-3
        pb = _project_cam(q[i, 0] + hh * ez0, q[i, 1] + hh * ez1, q[i, 2] + hh * ez2, pin,
                          min_depth)
        rate[i] = abs((pb[0] - pa[0]) * nx + (pb[1] - pa[1]) * ny) / 1e-3
        if not np.isfinite(rate[i]):
            finite_rate = False
        elif rate[i] > rmax:
            rmax = rate[i]
        n_ok[i] = np.isfinite(nx) and np.isfinite(ny)
        if n_ok[i]:
            nrm[i, 0], nrm[i, 1] = nx, ny
    if not finite_rate or rmax <= 0:
        e = np.zeros((0, ns), np.bool_)
        ei = np.zeros((0, ns), np.int64)
        return (np.zeros(0), np.zeros((1, cols, 2), np.float32), nrm, e, ei, ei)
    dh = min(max(1.0 / rmax, 5e-4), height_step)
    nh = int(np.ceil((h_hi + 0.5 * dh) / dh))
    hs = np.empty(nh)
    for j in range(nh):
        hs[j] = j * dh
    m = nh * ns
    rows = max(1, -(-m // cols))
    cols = max(1, -(-m // rows))         # the fewest columns: remap pads at most rows - 1
    mp = np.full((rows * cols, 2), f32(-1e4))
    eligible = np.zeros((nh, ns), np.bool_)
    lo = np.empty((nh, ns), np.int64)
    hi = np.empty((nh, ns), np.int64)
    fy0 = f32(y0)
    for i in range(ns):
        k = max(np.floor(1.0 / max(rate[i] * dh, 1e-9)), 1.0)
        kk = int(k)
        u0 = v0 = 0.0
        for j in range(nh):
            h = hs[j]
            u, v = _project_cam(q[i, 0] + h * ez0, q[i, 1] + h * ez1, q[i, 2] + h * ez2,
                                pin, min_depth)
            fin = np.isfinite(u) and np.isfinite(v) and n_ok[i]
            if not fin:
                u = v = -10.0
            if j == 0:
                u0, v0 = u, v
            inside = fin and u >= 1 and u <= width - 2 and v >= 1 and v <= height - 2
            sep = abs((u - u0) * nrm[i, 0] + (v - v0) * nrm[i, 1])
            eligible[j, i] = inside and sep >= min_sep
            mp[j * ns + i, 0] = f32(u)
            mp[j * ns + i, 1] = f32(v) - fy0
            lo[j, i] = min(max(j - kk, 0), nh - 1)
            hi[j, i] = min(max(j + kk, 0), nh - 1)
    return hs, mp.reshape(rows, cols, 2), nrm, eligible, lo, hi


@njit(cache=True, nogil=True)
def top_votes_from(r, nrm, nh, scale, eligible, lo, hi, thr, cos_al):
    """:func:`aligned_from` then :func:`top_votes` (the vote fractions (2, H)), the
    magnitude (a square root) taken only where the threshold and eligibility leave the
    alignment to decide, and that strength test made once for both signs (the same
    values)."""
    ns = nrm.shape[0]
    flat = r.reshape(-1, 2)
    a = np.empty((nh, ns))
    strong = np.zeros((nh, ns), np.bool_)
    for j in range(nh):
        for s in range(ns):
            g0 = f32(flat[j * ns + s, 0]) * scale
            g1 = f32(flat[j * ns + s, 1]) * scale
            x = np.float64(g0) * nrm[s, 0] + np.float64(g1) * nrm[s, 1]
            a[j, s] = x
            ax = abs(x)
            strong[j, s] = ax >= thr and eligible[j, s] and \
                ax >= cos_al * np.float64(_mag(g0, g1))
    return _ridge_votes(a, strong, eligible, lo, hi)


# --- the refinement's robust line fit ----------------------------------------------------
@njit(cache=True, nogil=True)
def irls_line(pts, f, c, iterations):
    """``_fit_bottom``'s soft-L1 total-least-squares line (3,) through points (N, 2):
    weighted mean and covariance, the minor axis in closed form, weights
    1 / sqrt(1 + (f r / c)^2), until they change by less than 1e-6."""
    n = pts.shape[0]
    w = np.ones(n)
    line = np.zeros(3)
    for _ in range(iterations):
        sw = 0.0
        mx = 0.0
        my = 0.0
        for i in range(n):
            sw += w[i]
            mx += w[i] * pts[i, 0]
            my += w[i] * pts[i, 1]
        mx /= sw
        my /= sw
        a = b = cc = 0.0
        for i in range(n):
            dx, dy = pts[i, 0] - mx, pts[i, 1] - my
            a += w[i] * dx * dx
            b += w[i] * dx * dy
            cc += w[i] * dy * dy
        th = 0.5 * np.arctan2(2.0 * b, a - cc)
        nx, ny = -np.sin(th), np.cos(th)
        line[0], line[1], line[2] = nx, ny, -(nx * mx + ny * my)
        change = 0.0
        for i in range(n):
            r = f * ((pts[i, 0] - mx) * nx + (pts[i, 1] - my) * ny)
            wn = 1.0 / np.sqrt(1.0 + (r / c) ** 2)
            change = max(change, abs(wn - w[i]))
            w[i] = wn
        if change < 1e-6:
            break
    return line


# --- candidate floor lines from collinear edge groups ----------------------------------
@njit(cache=True, nogil=True)
def group_candidates(member, order, L, f1, f2, c2x, c2y, min_distance, max_candidates,
                     tol_dup):
    """``_candidates``' greedy grouping (seeds in ``order``, longest first) and each
    group's length-weighted TLS floor line, groups by support (stable), near-duplicates
    dropped, at most ``max_candidates``: rows (phi, rho, support)."""
    n = L.shape[0]
    group = np.full(n, -1, np.int64)
    ng = 0
    for i in order:
        if group[i] >= 0:
            continue
        for j in range(n):
            if group[j] < 0 and (member[i, j] or j == i):
                group[j] = ng
        ng += 1
    support = np.zeros(ng)
    for j in range(n):
        support[group[j]] += L[j]
    # stable sort of the groups by support, largest first
    gorder = np.arange(ng)
    for a in range(1, ng):
        g = gorder[a]
        b = a - 1
        while b >= 0 and support[gorder[b]] < support[g]:
            gorder[b + 1] = gorder[b]
            b -= 1
        gorder[b + 1] = g
    out = np.empty((min(ng, max_candidates), 3))
    k = 0
    for g in gorder:
        sw = sx = sy = 0.0
        for j in range(n):
            if group[j] == g:
                sw += 2 * L[j]
                sx += L[j] * f1[j, 0] + L[j] * f2[j, 0]
                sy += L[j] * f1[j, 1] + L[j] * f2[j, 1]
        cx, cy = sx / sw, sy / sw
        a = b = c = 0.0
        for j in range(n):
            if group[j] == g:
                for f in (f1, f2):
                    dx, dy = f[j, 0] - cx, f[j, 1] - cy
                    a += L[j] * dx * dx
                    b += L[j] * dx * dy
                    c += L[j] * dy * dy
        th = 0.5 * np.arctan2(2.0 * b, a - c)
        nx, ny = -np.sin(th), np.cos(th)
        rho = nx * (c2x - cx) + ny * (c2y - cy)
        if rho < 0:
            nx, ny, rho = -nx, -ny, -rho
        if rho < min_distance:
            continue
        phi = np.arctan2(ny, nx)
        dup = False
        for o in range(k):
            d = phi - out[o, 0]
            if abs(np.arctan2(np.sin(d), np.cos(d))) < tol_dup and abs(rho - out[o, 1]) < 0.005:
                dup = True
                break
        if dup:
            continue
        out[k, 0], out[k, 1], out[k, 2] = phi, rho, support[g]
        k += 1
        if k == max_candidates:
            break
    return out[:k]


@njit(cache=True, nogil=True)
def interleave_band(g, gx, gy):
    """:func:`grad_band` from OpenCV's spatialGradient (gx, gy) of ``g``: the x16
    interleaved image, the x64 intensity and the 1/16 subsample, in one pass."""
    h, w = g.shape
    img = np.empty((h, w, 2), np.int16)
    inten = np.empty((h, w), np.int16)
    for y in range(h):
        for x in range(w):
            img[y, x, 0] = gx[y, x] << 4
            img[y, x, 1] = gy[y, x] << 4
            inten[y, x] = np.int16(g[y, x]) << 6
    hs, ws = (h + 3) // 4, (w + 3) // 4
    sx = np.empty((hs, ws), np.float32)
    sy = np.empty((hs, ws), np.float32)
    for i in range(hs):
        for j in range(ws):
            sx[i, j] = f32(gx[4 * i, 4 * j]) * f32(0.125)
            sy[i, j] = f32(gy[4 * i, 4 * j]) * f32(0.125)
    return img, inten, sx, sy
