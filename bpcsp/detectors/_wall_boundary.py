"""The floor–wall boundary (steps 2, 3 and 5 of :mod:`bpcsp.detectors.wall`):
candidate floor lines from the band's long edges, the primed line search that senses
each candidate's foot (supported runs along the line, all candidates in one batch), and
the refinement (sub-pixel ridge points, a robust line fit on the undistorted image
plane, the baseboard height fitted to its top edge)."""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np

from ..features import extract_oriented_edges
from . import _foot_search as _foot
from ._wall_params import WallParams
from ._wall_view import (_Band, _REMAP_COLS, _View, _floor_line_of, _kernels, _line_grid,
                         _line_normalized, _line_points, _magnitude_at, _minor_axis,
                         _plane_floor_line, _wrap)

def _candidate_edges(band: _Band, p: "WallParams"):
    """Long straight edges of the downscaled band: (p1, p2, lengths) in full pixels."""
    sc = p.candidate_scale
    g = band.gray
    if sc < 1:
        k = int(round(1.0 / sc))
        h, w = g.shape[0] // k, g.shape[1] // k
        small = cv2.resize(g[:h * k, :w * k], (w, h), interpolation=cv2.INTER_AREA)
    else:
        k, small = 1, g
    # Canny thresholds relative to the band's own gradient noise (Canny sees the Sobel
    # magnitude unnormalised, 8x gray levels per pixel), so a dim or low-contrast image
    # still yields its long edges
    high = max(8.0 * p.canny_noise_factor * band.noise, 8.0 * p.min_gradient)
    edges = extract_oriented_edges(small, canny_high=high, canny_low=high / 3.0,
                                   refine=False, blur_sigma=0.7 if k > 1 else 1.0,
                                   min_length_px=p.min_edge_px / k)
    if len(edges) == 0:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)
    off = np.array([0.5 * (k - 1), 0.5 * (k - 1) + band.y0])
    p1, p2 = edges.p1 * k + off, edges.p2 * k + off
    return p1, p2, np.hypot(*(p2 - p1).T)


def _clip_to_range(view: _View, p1, p2, L, f12, ok12, p: "WallParams", n: int = 33):
    """Edges with one end on the floor within ``max_range`` and the other beyond it (or
    above the horizon) cut to their part within range, instead of dropped.

    A wall's foot seen along the wall (85°) runs from the frame's bottom to the corner
    near the horizon: its one long edge ends 6-7 m away, and dropping it for its far
    end left only the floor's seams as candidates.  The cut end is the farthest of
    ``n`` points along the image segment whose floor point is in range; the length is
    the cut segment's (so ``min_edge_px`` applies to what remains)."""
    part = ok12[0] ^ ok12[1]
    if not part.any():
        return p1, p2, L, f12, ok12
    idx = np.flatnonzero(part)
    near_end = np.where(ok12[0][idx, None], p1[idx], p2[idx])        # (k, 2) in range
    far_end = np.where(ok12[0][idx, None], p2[idx], p1[idx])
    t = np.linspace(0.0, 1.0, n)
    pts = near_end[None] + t[:, None, None] * (far_end - near_end)[None]   # (n, k, 2)
    _, okp = view.floor_points(pts, p.max_range)
    # the last in-range sample before the first out-of-range one
    last = np.argmin(okp, axis=0) - 1
    last = np.where(okp.all(0), n - 1, last)
    cut = pts[np.maximum(last, 0), np.arange(len(idx))]
    p1, p2, L = p1.copy(), p2.copy(), L.copy()
    first_ok = ok12[0][idx]
    p2[idx[first_ok]] = cut[first_ok]
    p1[idx[~first_ok]] = cut[~first_ok]
    L[idx] = np.hypot(*(p2[idx] - p1[idx]).T)
    f12, ok12 = view.floor_points(np.stack([p1, p2]), p.max_range)
    ok12 = ok12 & (L >= p.min_edge_px)[None]
    return p1, p2, L, f12, ok12


def _candidates(p1, p2, L, view: _View, p: "WallParams"):
    """Candidate floor lines (phi, rho, image support px) from collinear edge groups.

    Greedy grouping, longest edge first: an unused edge seeds a group of the unused
    edges whose two endpoints lie within ``collinear_px`` of its image line and whose
    angle is within ``collinear_deg``; the group's floor points give a length-weighted
    TLS floor line.  The pairwise membership test is one (N, N) array op and the
    groups' TLS lines are computed only for the groups that can still be kept."""
    keep = L >= p.min_edge_px
    p1, p2, L = p1[keep], p2[keep], L[keep]
    if len(p1) == 0:
        return []
    f12, ok12 = view.floor_points(np.stack([p1, p2]), p.max_range)
    ok = ok12[0] & ok12[1]
    out = _grouped(p1[ok], p2[ok], L[ok], f12[0][ok], f12[1][ok], view, p, p.max_candidates)
    if not (p.clip_far_edges and p.max_clipped_candidates > 0) or \
            not (ok12[0] ^ ok12[1]).any():
        return out
    # the edges with one end out of range, cut to their part in range: with them the
    # frame (a wall seen along it) gets up to max_clipped_candidates more lines, after
    # the max_candidates of the edges wholly in range (which they do not displace): the
    # next best supported lines of all the edges, cut ones included (the lines past the
    # cap of the wholly in-range edges among them: measured, they found as many true
    # walls), near-duplicates of the first left out, and only the long ones
    # (min_clipped_px of support in range: the foot seen along a wall is the frame's
    # longest edge)
    q1, q2, Lq, g12, okq = _clip_to_range(view, p1, p2, L, f12, ok12, p)
    okq = okq[0] & okq[1]
    if not (okq & ~ok).any():
        return out
    more = _grouped(q1[okq], q2[okq], Lq[okq], g12[0][okq], g12[1][okq], view, p,
                    p.max_candidates + p.max_clipped_candidates)
    tol_dup = math.radians(1.0)
    extra = [c for c in more if c[2] >= p.min_clipped_px and
             not any(abs(_wrap(c[0] - o[0])) < tol_dup and abs(c[1] - o[1]) < 0.02
                     for o in out)]
    return out + extra[:p.max_clipped_candidates]


def _grouped(p1, p2, L, f1, f2, view: _View, p: "WallParams", max_candidates: int):
    """:func:`_candidates`' grouping of the edges (p1, p2, L) whose floor points f1, f2
    are in range: at most ``max_candidates`` lines, best supported first."""
    n = len(p1)
    if n == 0:
        return []
    d = p2 - p1
    u = d / np.maximum(L, 1e-9)[:, None]
    ang = np.mod(np.arctan2(d[:, 1], d[:, 0]), np.pi)
    nrm = np.stack([-u[:, 1], u[:, 0]], -1)                         # seeds' image normals
    # member[i, j]: edge j lies on seed i's image line (both ends) at a similar angle
    d1, d2 = p1[None, :, :] - p1[:, None, :], p2[None, :, :] - p1[:, None, :]
    # (matmul, as the per-seed dot product it replaces: the same rounding at the
    # collinear_px limit, which edges on the downscaled pixel grid do hit exactly)
    e1 = np.matmul(d1, nrm[:, :, None])[..., 0]
    e2 = np.matmul(d2, nrm[:, :, None])[..., 0]
    da = np.abs(ang[None, :] - ang[:, None])
    da = np.minimum(da, np.pi - da)
    member = (np.abs(e1) <= p.collinear_px) & (np.abs(e2) <= p.collinear_px) & \
        (np.cos(da) >= np.cos(np.radians(p.collinear_deg)))
    kern = _kernels()
    if kern is not None:
        # the grouping and the groups' lines below compiled (the same arithmetic)
        rows = kern.group_candidates(member, np.argsort(-L), L, np.ascontiguousarray(f1),
                                     np.ascontiguousarray(f2), float(view.c2[0]),
                                     float(view.c2[1]), float(p.min_distance),
                                     int(max_candidates), math.radians(0.5))
        return [(float(a), float(r), float(sup)) for a, r, sup in rows]
    group = np.full(n, -1)
    seeds = []
    for i in np.argsort(-L).tolist():
        if group[i] >= 0:
            continue
        mem = member[i] & (group < 0)
        mem[i] = True
        group[mem] = len(seeds)
        seeds.append(i)
    # the groups by support (stable: seed order on ties), each one's floor line through
    # its members' floor points (length-weighted TLS, per group as before so that the
    # lines are the same to the bit) only until max_candidates are kept
    mems = [group == g for g in range(len(seeds))]
    support = [float(L[m].sum()) for m in mems]
    out = []
    tol_dup = math.radians(0.5)
    for g in sorted(range(len(seeds)), key=lambda g: -support[g]):
        mem = mems[g]
        fq = np.concatenate([f1[mem], f2[mem]])
        fw = np.concatenate([L[mem], L[mem]])
        fc = (fw[:, None] * fq).sum(0) / fw.sum()
        fcov = np.einsum("n,ni,nj->ij", fw, fq - fc, fq - fc)
        n2 = _minor_axis(fcov)
        rho = float(n2 @ (view.c2 - fc))
        if rho < 0:
            n2, rho = -n2, -rho
        if rho < p.min_distance:
            continue
        c = (float(np.arctan2(n2[1], n2[0])), rho, support[g])
        # drop near-duplicates (the two contours of one edge)
        if any(abs(_wrap(c[0] - o[0])) < tol_dup and abs(c[1] - o[1]) < 0.005 for o in out):
            continue
        out.append(c)
        if len(out) == max_candidates:
            break
    return out


def _group_runs(sup: np.ndarray, ids: np.ndarray, n_lines: int, gap: int):
    """Per line id, the run of ``sup`` with most True samples when gaps of up to ``gap``
    samples are bridged: arrays (first index, last index, count), count 0 if none."""
    first = np.zeros(n_lines, int)
    last = np.zeros(n_lines, int)
    count = np.zeros(n_lines, int)
    idx = np.flatnonzero(sup)
    if idx.size == 0:
        return first, last, count
    brk = (np.diff(idx) > gap + 1) | (ids[idx[1:]] != ids[idx[:-1]])
    grp = np.concatenate([[0], np.cumsum(brk)])
    cnt = np.bincount(grp)
    starts = np.flatnonzero(np.r_[True, brk])
    ends = np.r_[starts[1:] - 1, len(idx) - 1]
    gid = ids[idx[starts]]
    # the longest group of each line, the first of equal ones
    order = np.lexsort((np.arange(len(cnt)), -cnt, gid))
    firsts = order[np.r_[True, gid[order][1:] != gid[order][:-1]]]
    line = gid[firsts]
    first[line], last[line], count[line] = idx[starts[firsts]], idx[ends[firsts]], cnt[firsts]
    return first, last, count


def _run_holds(b, p: "WallParams") -> bool:
    """Whether a sensed bottom run (:func:`_sense_bottoms`' dict, or None) is a foot's:
    long enough in the image (``min_run_px``), supported along its line
    (``min_bottom_fraction``) and a step edge (``min_step_ratio``)."""
    return not (b is None or b["run_px"] < p.min_run_px or b["frac"] < p.min_bottom_fraction
                or b["step_ratio"] < p.min_step_ratio)


def _sense_bottoms(view, band, thr, cands, p: "WallParams", step: float = 3.0,
                   step_ratio: bool = True):
    """Primed line search of every candidate floor line over its whole visible length,
    all candidates in one remap, samples ``step`` px apart (3).

    Returns one dict per candidate (gradient ``sign``, supported run ``s0``..``s1``
    along the line, ``n_sup`` supported length in px, ``frac`` of the run, ``run_px``,
    ``visible_px``, ``step_ratio``) or None.  Without ``step_ratio`` (the family test's
    primed lines, which do not read it) the step-edge probes are not made and
    ``step_ratio`` is NaN."""
    phi = np.array([c[0] for c in cands])
    rho = np.array([c[1] for c in cands])
    s, ids, uv, nrm = _line_grid(view, phi, rho, 0.0, p.max_range, step, 240)
    if s.size == 0:
        return [None] * len(cands)
    reach = int(np.ceil(p.search_px))
    offs = np.arange(-reach, reach + 1, 1.0)
    cos_al = np.cos(np.radians(p.alignment_deg))
    gap = int(round(p.gap_px / step))
    kern = _kernels()
    per_sign = []
    if not step_ratio and kern is not None and band.kern is not None:
        # only the runs are read: the samples reduced to them in the remap's
        # compiled pass (_wall_kernels.runs_from, the same values)
        nrm = np.ascontiguousarray(nrm, dtype=float)
        m = band.kern.grid_map(np.ascontiguousarray(uv, dtype=float), nrm,
                               np.ascontiguousarray(offs, dtype=float), band.y0, _REMAP_COLS)
        i0s, i1s, cnts = kern.runs_from(band._remap_int(m), nrm, len(offs), band.scale[0],
                                        ids, len(cands), float(thr), float(cos_al), gap)
        per_sign = [(sign, None, None, None, i0s[j], i1s[j], cnts[j])
                    for j, sign in enumerate((1.0, -1.0))]
    else:
        a_w, g_w = band.across_grid(uv, nrm, offs)
        if kern is not None:
            # the loop below in one compiled pass (the same values)
            ks, vals, sups, i0s, i1s, cnts = kern.bottoms_core(
                a_w, g_w, ids, len(cands), float(thr), float(cos_al), gap)
            per_sign = [(sign, ks[j], vals[j], sups[j], i0s[j], i1s[j], cnts[j])
                        for j, sign in enumerate((1.0, -1.0))]
    for sign in (1.0, -1.0) if kern is None else ():
        rows = np.arange(len(a_w))
        v = sign * a_w
        k = np.argmax(v, axis=1)
        val = v[rows, k]
        sup = (val >= thr) & (val >= cos_al * _magnitude_at(g_w, rows, k))
        i0, i1, cnt = _group_runs(sup, ids, len(cands), gap)
        per_sign.append((sign, k, val, sup, i0, i1, cnt))
    counts = np.bincount(ids, minlength=len(cands))
    cnt_both = np.stack([per_sign[0][6], per_sign[1][6]])
    which = np.argmax(cnt_both, 0)                          # the first sign on ties
    out = [None] * len(cands)
    if not step_ratio:
        # the loop below without its probes, over arrays (the family test primes a
        # hundred lines or more; the same values)
        cs = np.flatnonzero(cnt_both.max(0) > 0)
        w = which[cs]
        pick = [np.where(w == 0, per_sign[0][j][cs], per_sign[1][j][cs]) for j in (4, 5, 6)]
        i0, i1, cnt = (x.astype(np.int64) for x in pick)
        n_sup = step * cnt
        run_px = step * (i1 - i0 + 1)
        cols = zip(cs.tolist(), np.where(w == 0, 1.0, -1.0).tolist(), n_sup.tolist(),
                   (n_sup / run_px).tolist(), s[i0].tolist(), s[i1].tolist(),
                   run_px.tolist(), (step * counts[cs]).tolist())
        for c, sign, ns, fr, a, b_, rp, vis in cols:
            out[c] = dict(sign=sign, n_sup=ns, frac=fr, s0=a, s1=b_, run_px=rp,
                          visible_px=vis, step_ratio=float("nan"))
        return out
    probes, owners = [], []
    for c in np.flatnonzero(cnt_both.max(0) > 0):
        sign, k, val, sup, i0, i1, cnt = per_sign[which[c]]
        i0, i1 = int(i0[c]), int(i1[c])
        n_sup = float(step * cnt[c])
        run_px = float(step * (i1 - i0 + 1))
        b = dict(sign=sign, n_sup=n_sup, frac=n_sup / run_px, s0=float(s[i0]),
                 s1=float(s[i1]), run_px=run_px, visible_px=float(step * counts[c]))
        out[c] = b
        if run_px < p.min_run_px or b["frac"] < p.min_bottom_fraction \
                or abs(b["s1"] - b["s0"]) < p.min_run_m:
            b["step_ratio"] = 0.0
            continue
        idx = np.flatnonzero(sup[i0:i1 + 1]) + i0
        idx = idx[np.linspace(0, len(idx) - 1, min(len(idx), 40)).astype(int)]
        probes.append((idx, uv[idx] + offs[k[idx], None] * nrm[idx], val[idx]))
        owners.append(c)
    if probes:
        # a step edge (floor | baseboard) and not a thin line (a seam, a grout line, a
        # cable): the mean intensity 3–5 px either side of the peak differs by several
        # times its gradient; one remap for all candidates that got this far
        band_off = np.array([3.0, 4.0, 5.0, -3.0, -4.0, -5.0])
        centre = np.concatenate([pr[1] for pr in probes])
        nn = np.concatenate([nrm[pr[0]] for pr in probes])
        inten = band.intensity(centre[:, None, :] + band_off[None, :, None] * nn[:, None, :])
        step_i = inten[:, :3].mean(1) - inten[:, 3:].mean(1)
        sizes = [len(pr[0]) for pr in probes]
        med_step = _segment_medians(step_i, sizes)
        med_val = _segment_medians(np.concatenate([pr[2] for pr in probes]), sizes)
        for c, ms, mv in zip(owners, med_step, med_val):
            out[c]["step_ratio"] = float(abs(ms) / max(mv, 1e-9))
    return out


def _segment_medians(x: np.ndarray, sizes) -> list:
    """``[np.median(seg) for seg in np.split(x, cumsum(sizes))]`` (the same values, in
    x's precision) from one sort of the segments padded to one array."""
    sizes = np.asarray(sizes, int)
    if not np.isfinite(x).all():
        return [np.median(seg) for seg in np.split(x, np.cumsum(sizes)[:-1])]
    n_max = int(sizes.max())
    rows = np.repeat(np.arange(len(sizes)), sizes)
    cols = np.arange(len(x)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    pad = np.full((len(sizes), n_max), np.inf, x.dtype)
    pad[rows, cols] = x
    pad.sort(1)
    r = np.arange(len(sizes))
    hi = pad[r, sizes // 2]
    lo = pad[r, (sizes - 1) // 2]
    # np.median: the mean of the middle one or two (in x's precision)
    med = np.where(sizes % 2 == 1, hi, (lo + hi) / x.dtype.type(2))
    return list(med)


_OUTSIDE = -1e30      # gradient value of search offsets outside the allowed window


def _ridge_points(view, band, thr, phi, rho, h, s0, s1, sign, p: "WallParams",
                  half: float, floor_most: bool = False, floor_half: float | None = None,
                  spacing: float = 1.0, step: float = 0.25, with_normals: bool = False):
    """Sub-pixel ridge points (pixels) along the line (phi, rho, h) over [s0, s1].

    At samples ``spacing`` px apart the signed gradient across the line is searched
    (at ``step`` px) within
    ±``half`` px; the peak is refined by a parabola.  With ``floor_most`` the window
    reaches ``floor_half`` px to the floor side and the peak taken is the significant
    local maximum nearest the floor (the floor–baseboard boundary, not the brighter
    chamfer above it when both are in the window).  ``sign`` a tuple of signs: a list
    of each one's points, from one grid and one remap.  ``with_normals`` (one sign):
    (points, their line's image normals)."""
    signs = sign if isinstance(sign, tuple) else None
    s, _, uv, nrm = _line_grid(view, phi, rho, h, p.max_range, spacing, 64, s_range=(s0, s1))
    if s.size == 0:
        return [np.zeros((0, 2)) for _ in signs] if signs else \
            (np.zeros((0, 2)), np.zeros((0, 2))) if with_normals else np.zeros((0, 2))
    floor_half = half if floor_half is None else max(half, floor_half)
    reach = floor_half if floor_most else half
    if floor_most:
        # which side of the line the floor is on (one side for the whole line: the
        # floor lies toward the camera)
        pick = np.linspace(0, len(s) - 1, 5).astype(int)
        uvf = view.project(_line_points(view, phi, rho - 0.01, s[pick], h))
        fs = np.sign(np.sum((uvf - uv[pick]) * nrm[pick], 1))
        mid = np.median(fs) if np.isnan(fs).any() else sorted(fs.tolist())[len(fs) // 2]
        side = float(np.sign(mid)) or 1.0              # (the median of 5: the middle one)
        lo, hi = (-half, floor_half) if side > 0 else (-floor_half, half)
        offs = np.arange(lo - step, hi + step + 1e-9, step)
    else:
        offs = np.arange(-reach, reach + 1e-9, step)
    a, g = band.across_grid(uv, nrm, offs)
    if signs:
        return [_ridge_select(a, g, uv, nrm, offs, sg, thr, p, half, floor_half, floor_most,
                              side if floor_most else 1.0) for sg in signs]
    return _ridge_select(a, g, uv, nrm, offs, sign, thr, p, half, floor_half, floor_most,
                         side if floor_most else 1.0, with_normals)


def _ridge_select(a, g, uv, nrm, offs, sign, thr, p: "WallParams", half, floor_half,
                  floor_most, side, with_normals: bool = False):
    """:func:`_ridge_points`' peak selection of one sign on its grid's samples (and the
    selected samples' normals, ``with_normals``)."""
    kern = _kernels()
    if kern is not None:
        # the peak selection below in one compiled pass (the same values)
        off, ok = kern.ridge_core(a, g, offs, float(sign), float(thr),
                                  float(np.cos(np.radians(p.alignment_deg))), floor_most,
                                  side if floor_most else 1.0, float(half), float(floor_half),
                                  float(p.floor_valley_ratio), float(p.floor_peak_ratio),
                                  _OUTSIDE)
        return ((uv + off[:, None] * nrm)[ok], nrm[ok]) if with_normals else \
            (uv + off[:, None] * nrm)[ok]
    v = sign * a
    rows = np.arange(len(v))
    if floor_most:
        toward_floor = np.broadcast_to(side * offs[None, :], v.shape)
        allowed = (toward_floor <= floor_half + 1e-9) & (-toward_floor <= half + 1e-9)
        v = np.where(allowed, v, _OUTSIDE)
        vmax = v.max(1)
        # only peaks joined to the strongest one without a valley below
        # floor_valley_ratio of it: one edge structure (face and chamfer blurred
        # together), not a separate floor feature (a seam, a shadow) in front of it
        kg = np.argmax(v, 1)
        high = v >= (p.floor_valley_ratio * vmax)[:, None]
        pos = np.arange(len(offs))[None, :]
        low_left = np.where(~high & (pos < kg[:, None]), pos, -1).max(1)
        low_right = np.where(~high & (pos > kg[:, None]), pos, len(offs)).min(1)
        joined = (pos > low_left[:, None]) & (pos < low_right[:, None])
        inner = v[:, 1:-1]
        lm = (inner >= v[:, :-2]) & (inner > v[:, 2:]) & allowed[:, :-2] & allowed[:, 2:] & \
            joined[:, 1:-1] & (inner >= np.maximum(thr, p.floor_peak_ratio * vmax)[:, None])
        key = np.where(lm, toward_floor[:, 1:-1], -np.inf)
        k = np.argmax(key, 1) + 1
        interior = lm.any(1)
    else:
        k = np.argmax(v, axis=1)
        interior = (k > 0) & (k < len(offs) - 1)
    kk = np.clip(k, 1, len(offs) - 2)
    va, vb, vc = v[rows, kk - 1], v[rows, kk], v[rows, kk + 1]
    ok = interior & (va > _OUTSIDE) & (vc > _OUTSIDE)
    va, vc = np.where(ok, va, 0.0), np.where(ok, vc, 0.0)
    vb = np.where(ok, vb, 0.0)
    den = va - 2 * vb + vc
    frac = np.where(np.abs(den) > 1e-12, 0.5 * (va - vc) / np.where(den == 0, 1.0, den), 0.0)
    off = offs[kk] + np.clip(frac, -0.5, 0.5) * (offs[1] - offs[0])
    cos_al = np.cos(np.radians(p.alignment_deg))
    ok &= (vb >= thr) & (vb >= cos_al * _magnitude_at(g, rows, kk))
    return ((uv + off[:, None] * nrm)[ok], nrm[ok]) if with_normals else \
        (uv + off[:, None] * nrm)[ok]


def _fit_bottom(view, pts_n, f, c, phi0, rho0, s0, s1, iterations: int = 8,
                sigmas: bool = True):
    """Robust (soft-L1) total-least-squares line through undistorted normalised points
    (the residual is f times the point-to-line distance), mapped to the floor line
    (phi, rho).  Returns (phi, rho, sigmas (2,), rms px of inliers, n inliers); without
    ``sigmas`` only (phi, rho) are computed (the rest NaN, 0)."""
    kern = _kernels()
    w = np.ones(len(pts_n))
    line = None
    if kern is not None:
        # the loop below compiled (the same arithmetic, summed in order)
        line = kern.irls_line(np.ascontiguousarray(pts_n, dtype=float), float(f), float(c),
                              int(iterations))
    for _ in range(iterations if kern is None else 0):
        mu = (w @ pts_n) / w.sum()
        d = pts_n - mu
        cov = (d * w[:, None]).T @ d
        nv = _minor_axis(cov)
        r = f * (d @ nv)
        w_new = 1.0 / np.sqrt(1.0 + (r / c) ** 2)
        line = np.array([nv[0], nv[1], -nv @ mu])
        if np.max(np.abs(w_new - w)) < 1e-6:
            break
        w = w_new
    fl = _floor_line_of(view, line)
    if fl is None:
        return float("nan"), float("nan"), np.full(2, np.nan), float("nan"), 0
    phi, rho = fl
    # the line's own sign convention: keep phi close to the candidate's
    if abs(np.angle(np.exp(1j * (phi - phi0)))) > np.pi / 2:
        phi = phi + np.pi if phi < 0 else phi - np.pi
    if not sigmas:
        return phi, rho, np.full(2, np.nan), float("nan"), 0
    bx = np.c_[pts_n, np.ones(len(pts_n))]

    def res(x):
        return f * (bx @ _line_normalized(view, x[0], x[1], 0.0, s0, s1))

    x = np.array([phi, rho])
    r = res(x)
    inl = np.abs(r) <= 3 * c
    sig = np.full(2, np.nan)
    rms = float("nan")
    if inl.sum() > 2:
        J = np.empty((len(r), 2))
        for col in range(2):
            xe = x.copy()
            xe[col] += 1e-6
            J[:, col] = (res(xe) - r) / 1e-6
        Ji = J[inl]
        s2 = float(np.sum(r[inl] ** 2) / (inl.sum() - 2))
        try:
            sig = np.sqrt(np.maximum(np.diag(np.linalg.inv(Ji.T @ Ji)) * s2, 0))
        except np.linalg.LinAlgError:
            pass
        rms = float(np.sqrt(np.mean(r[inl] ** 2)))
    return phi, rho, sig, rms, int(inl.sum())


def _fit_height(view, top_px, phi, rho, h0, c, p: "WallParams"):
    """Robust height of the top edge from its ridge points: each point's ray meets the
    wall plane at one height; a soft-L1 weighted mean of those heights, the weights
    from the residual in pixels (height error times the local px per metre)."""
    r = view.rays_base(top_px)
    n = np.array([np.cos(phi), np.sin(phi)])
    den = -(r[:, :2] @ n)                       # the ray's approach speed to the plane
    ok = den > 1e-9
    if ok.sum() < 5:
        return h0, float("nan")
    t = rho / den[ok]                          # ray length to the plane
    hh = view.C[2] + t * r[ok, 2]
    k = view.camera.fx / np.maximum(t * np.abs(r[ok] @ view.R[:, 2]), 1e-9)   # px per metre
    h = float(np.median(hh))
    for _ in range(8):
        w = 1.0 / np.sqrt(1.0 + (((hh - h) * k) / c) ** 2) * k * k
        h = float(np.sum(w * hh) / np.sum(w))
    h = float(np.clip(h, p.min_baseboard_height, p.max_baseboard_height))
    inl = np.abs((hh - h) * k) <= 3 * c
    sig = float(np.std(hh[inl]) / np.sqrt(max(inl.sum(), 1))) if inl.sum() > 1 else float("nan")
    return h, sig


def _near_candidates(view: _View, near, p: "WallParams"):
    """Candidate floor lines (phi, rho, 0) on a grid around the vertical plane ``near``
    (a pose whose X axis is the plane's horizontal normal, e.g. a plate's): the primed
    wall search of :func:`detect_wall` ``(near=...)``, ``±near_rho_m`` in 1 cm steps and
    ``±near_yaw_deg`` in 1° steps."""
    line = _plane_floor_line(view, near)
    if line is None:
        return []                      # not a vertical plane: no floor line under it
    phi0, rho0, _ = line
    rhos = rho0 + np.arange(-p.near_rho_m, p.near_rho_m + 1e-9, 0.01)
    phis = phi0 + np.radians(np.arange(-p.near_yaw_deg, p.near_yaw_deg + 1e-9, 1.0))
    return [(float(a), float(r), 0.0) for r in rhos if r >= p.min_distance for a in phis]


def _sweep_points(view: _View, phi: float, rhos, max_range: float) -> np.ndarray:
    """Pixels (len(rhos), 61, 2) of the floor lines (phi, rho) at 61 points 0.2 m apart
    along them (NaN where not in the image or beyond ``max_range``): where in the frame
    each swept line is seen, and how far apart neighbouring ones are."""
    rhos = np.asarray(rhos, float)
    s = np.linspace(-max_range, max_range, 61)
    pts = _line_points(view, phi, rhos[:, None], s[None, :], 0.0)
    uv = view.project(pts)
    cam = view.camera
    with np.errstate(invalid="ignore"):
        bad = ~((uv[..., 0] >= 0) & (uv[..., 0] <= cam.width - 1) & (uv[..., 1] >= 0)
                & (uv[..., 1] <= cam.height - 1)
                & (np.hypot(pts[..., 0] - view.c2[0], pts[..., 1] - view.c2[1]) <= max_range))
    uv[bad] = np.nan
    return uv


def _foot_candidates(view, band, thr, cands, p: "WallParams", with_peaks: bool = False):
    """The top-down foot search's new candidate lines (:mod:`._foot_search`), sensed
    with the detector's primed line search (runs only, ``foot.gap_px`` bridged); with
    ``with_peaks`` also every peak of the sweep (new or not)."""
    pf = replace(p, gap_px=p.foot.gap_px)
    new, peaks = _foot.foot_lines(
        cands, lambda lines: _sense_bottoms(view, band, thr, lines, pf,
                                            step=p.foot.step_px, step_ratio=False),
        lambda phi, rs: _sweep_points(view, phi, rs, p.max_range), p.max_range, p.foot)
    return (new, peaks) if with_peaks else new
