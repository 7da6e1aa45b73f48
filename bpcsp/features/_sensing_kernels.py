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

__all__ = ["profile_peaks"]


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
