"""Compiled kernel (numba) of :func:`bpcsp.features.sense_edges`'s profile peaks.

After the one ``cv2.remap`` of every tap of every sample, sense_edges projects the
gradient on each sample's normal, applies the polarity and finds the strongest tap of
each profile with its parabolic sub-pixel offset -- once per sign when the sign is
chosen.  In numpy that is ~40 array calls over (samples, taps) arrays, and at the
sizes of one line-sensing call (a few thousand samples) the calls are the cost; here
it is one loop.  The arithmetic is numpy's, in its dtypes (float32 projection and
response, float64 offset), so the results are the same bits; the numpy expressions
stay in :mod:`._sensing` as the oracle of tests/test_sensing_kernels.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["profile_peaks", "sample_grid", "tally", "peaks_and_tally"]


@njit(cache=True)
def profile_peaks(vals, nr32, sp0, valid, k, step, sigma, k_sigma, support_px, both):
    """Per sample (rows of ``vals`` (S, T, 2) float32 gradient taps, T = 2k + 1): the
    sub-pixel peak offset (float64, px), strength (float32, response / sigma), found
    and supported, for the polarity ``sp0`` (S,) float32 and, with ``both``, for its
    opposite; 8 arrays (the opposite's are empty without ``both``)."""
    s_n, t_n = vals.shape[0], vals.shape[1]
    m = s_n if both else 0
    off_p = np.empty(s_n, np.float64)
    str_p = np.empty(s_n, np.float32)
    fnd_p = np.empty(s_n, np.bool_)
    sup_p = np.empty(s_n, np.bool_)
    off_n = np.empty(m, np.float64)
    str_n = np.empty(m, np.float32)
    fnd_n = np.empty(m, np.bool_)
    sup_n = np.empty(m, np.bool_)
    resp = np.empty(t_n, np.float32)
    sig = np.float32(sigma)
    ks = np.float32(k_sigma)
    two = np.float32(2.0)
    half = np.float32(0.5)
    for i in range(s_n):
        n0, n1 = nr32[i, 0], nr32[i, 1]
        s = sp0[i]
        for t in range(t_n):
            pr = vals[i, t, 0] * n0 + vals[i, t, 1] * n1
            resp[t] = abs(pr) if s == 0 else pr * s
        for pas in range(2 if both else 1):
            if pas == 1 and s != 0:
                for t in range(t_n):
                    resp[t] = -resp[t]
            # np.argmax: the first maximum, the first NaN if any
            j = 0
            best = resp[0]
            if not math.isnan(best):
                for t in range(1, t_n):
                    v = resp[t]
                    if math.isnan(v):
                        j = t
                        best = v
                        break
                    if v > best:
                        j = t
                        best = v
            inner = (j > 0) and (j < 2 * k)
            jj = min(max(j, 1), 2 * k - 1)
            a, b, c = resp[jj - 1], resp[jj], resp[jj + 1]
            den = a - two * b + c
            frac = np.float32(0.0)
            if inner and den < 0:
                frac = half * (a - c) / den
            frac = min(max(frac, np.float32(-0.5)), np.float32(0.5))
            off = (j + np.float64(frac) - k) * step
            strength = best / sig
            found = valid[i] and inner and (strength >= ks)
            sup = found and (abs(off) <= support_px)
            if pas == 0:
                off_p[i], str_p[i], fnd_p[i], sup_p[i] = off, strength, found, sup
            else:
                off_n[i], str_n[i], fnd_n[i], sup_n[i] = off, strength, found, sup
    return off_p, str_p, fnd_p, sup_p, off_n, str_n, fnd_n, sup_n


@njit(cache=True)
def sample_grid(p1, p2, step_px, k, profile_step, ox, oy, gh, gw):
    """The samples of :func:`bpcsp.features.sense_edges` (numpy's expressions, its
    float64 arithmetic): per segment ``round(length / step_px)`` samples (at least
    one; none for a degenerate segment) at bin centres, each with the float32 map of
    its profile's 2k + 1 taps in roi coordinates and whether the whole profile lies
    inside the region (1 px margin).  Returns (seg, base, normal, tx, ty, valid,
    n_per)."""
    m = p1.shape[0]
    n_per = np.zeros(m, np.int64)
    ux = np.zeros(m)
    uy = np.zeros(m)
    for i in range(m):
        dx, dy = p2[i, 0] - p1[i, 0], p2[i, 1] - p1[i, 1]
        ln = np.hypot(dx, dy)
        if np.isfinite(ln) and ln > 1e-6:
            ux[i], uy[i] = dx / ln, dy / ln
            n_per[i] = max(1, np.int64(np.rint(ln / step_px)))
    s_total = 0
    for i in range(m):
        s_total += n_per[i]
    t_n = 2 * k + 1
    seg = np.empty(s_total, np.int64)
    base = np.empty((s_total, 2))
    nr = np.empty((s_total, 2))
    tx = np.empty((s_total, t_n), np.float32)
    ty = np.empty((s_total, t_n), np.float32)
    valid = np.empty(s_total, np.bool_)
    taps = np.empty(t_n)
    for j in range(t_n):
        taps[j] = np.float64(j - k) * profile_step
    r = 0
    for i in range(m):
        n = n_per[i]
        dx, dy = p2[i, 0] - p1[i, 0], p2[i, 1] - p1[i, 1]
        nx, ny = -uy[i], ux[i]
        for q in range(n):
            t = (np.float64(q) + 0.5) / np.float64(n)
            bx = p1[i, 0] + t * dx
            by = p1[i, 1] + t * dy
            seg[r] = i
            base[r, 0], base[r, 1] = bx, by
            nr[r, 0], nr[r, 1] = nx, ny
            lx, ly = bx - ox, by - oy
            for j in range(t_n):
                tx[r, j] = np.float32(lx + taps[j] * nx)
                ty[r, j] = np.float32(ly + taps[j] * ny)
            x0, x1 = tx[r, 0], tx[r, t_n - 1]
            y0, y1 = ty[r, 0], ty[r, t_n - 1]
            valid[r] = (min(x0, x1) >= 1) and (max(x0, x1) <= gw - 2) and \
                (min(y0, y1) >= 1) and (max(y0, y1) <= gh - 2)
            r += 1
    return seg, base, nr, tx, ty, valid, n_per


@njit(cache=True)
def tally(seg, owner, m, nb, base, nr, valid, off, strength, found, sup, off_n, str_n,
          found_n, sup_n, mode):
    """sense_edges' per-edge and per-owner counts (its bincounts, summed in sample
    order as np.bincount sums) after the sign choice ``mode`` (0 none, 1 per owner, 2
    per edge).  Returns (offset, strength, found, supported, points, n_valid, n_sup,
    support, edge_offset, outline_support, outline_valid, owner_sign)."""
    s_n = seg.shape[0]
    owner_sign = np.ones(nb, np.int8)
    flip = np.zeros(s_n, np.bool_)
    if mode == 1:
        a = np.zeros(nb)
        b = np.zeros(nb)
        for r in range(s_n):
            o = owner[seg[r]]
            a[o] += 1.0 if sup_n[r] else 0.0
            b[o] += 1.0 if sup[r] else 0.0
        for o in range(nb):
            if a[o] > b[o]:
                owner_sign[o] = -1
        for r in range(s_n):
            flip[r] = owner_sign[owner[seg[r]]] < 0
    elif mode == 2:
        a = np.zeros(m)
        b = np.zeros(m)
        for r in range(s_n):
            a[seg[r]] += 1.0 if sup_n[r] else 0.0
            b[seg[r]] += 1.0 if sup[r] else 0.0
        fo = np.zeros(nb)
        no = np.zeros(nb)
        for r in range(s_n):
            flip[r] = a[seg[r]] > b[seg[r]]
            o = owner[seg[r]]
            fo[o] += 1.0 if flip[r] else 0.0
            no[o] += 1.0
        for o in range(nb):
            if fo[o] > 0.5 * no[o]:
                owner_sign[o] = -1
    o_off = np.empty(s_n)
    o_str = np.empty(s_n, np.float32)
    o_fnd = np.empty(s_n, np.bool_)
    o_sup = np.empty(s_n, np.bool_)
    offset = np.empty(s_n)
    points = np.empty((s_n, 2))
    n_valid = np.zeros(m)
    n_sup = np.zeros(m)
    n_found = np.zeros(m)
    e_sum = np.zeros(m)
    for r in range(s_n):
        if flip[r]:
            o_off[r], o_str[r], o_fnd[r], o_sup[r] = off_n[r], str_n[r], found_n[r], sup_n[r]
        else:
            o_off[r], o_str[r], o_fnd[r], o_sup[r] = off[r], strength[r], found[r], sup[r]
        f = o_fnd[r]
        offset[r] = o_off[r] if f else np.nan
        if f:
            points[r, 0] = base[r, 0] + o_off[r] * nr[r, 0]
            points[r, 1] = base[r, 1] + o_off[r] * nr[r, 1]
        else:
            points[r, 0] = points[r, 1] = np.nan
        i = seg[r]
        n_valid[i] += 1.0 if valid[r] else 0.0
        n_sup[i] += 1.0 if o_sup[r] else 0.0
        n_found[i] += 1.0 if f else 0.0
        e_sum[i] += o_off[r] if f else 0.0
    support = np.empty(m)
    edge_offset = np.empty(m)
    ov = np.zeros(nb)
    osup = np.zeros(nb)
    for i in range(m):
        support[i] = n_sup[i] / max(n_valid[i], 1.0)
        edge_offset[i] = e_sum[i] / max(n_found[i], 1.0) if n_found[i] > 0 else np.nan
        ov[owner[i]] += n_valid[i]
        osup[owner[i]] += n_sup[i]
    outline = np.empty(nb)
    for o in range(nb):
        outline[o] = osup[o] / max(ov[o], 1.0)
    return (offset, o_str, o_fnd, o_sup, points, n_valid, n_sup, support, edge_offset,
            outline, ov, owner_sign)


@njit(cache=True)
def peaks_and_tally(vals, nr32, sp0, valid, k, step, sigma, k_sigma, support_px, both,
                    seg, owner, m, nb, base, nr, mode):
    """:func:`profile_peaks` then :func:`tally` (one compiled function to load per
    process instead of two)."""
    off, strength, found, sup, off_n, str_n, found_n, sup_n = profile_peaks(
        vals, nr32, sp0, valid, k, step, sigma, k_sigma, support_px, both)
    return tally(seg, owner, m, nb, base, nr, valid, off, strength, found, sup, off_n,
                 str_n, found_n, sup_n, mode)
