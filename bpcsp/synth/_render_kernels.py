"""Compiled (numba) ray casting of the synthesizer (:mod:`._render`).

A room frame casts ~0.5 M primary rays (one per pixel, four per pixel at edges) and a
shadow segment per lit point and light against ~100 primitives. The numpy path
(:class:`._render._Geometry`, :class:`._render._RoomGeometry`) culls rays by cones,
planes, image rectangles and sorted light projections, then runs the exact hit test
on the survivors: thousands of numpy calls per frame, ~2 s of a room's 2.5 s render.
These kernels loop per ray instead:

* :func:`closest_hits` -- each primary ray against the primitives listed for its
  16-px image tile (a primitive is listed in every tile its image rectangle -- the
  room geometry's ``_pixel_box``: box edges sampled under the lens's distortion, 2 px
  margin -- touches, everywhere when part of it is behind the camera), an
  axis-aligned box test first, then the exact hit; the closest hit wins, ties to the
  first in the scene's order;
* :func:`occluded_points` -- each shadow segment (a point to a light) against the
  shadow casters listed for the cell of a grid over the points' central projections
  from the light (casters reaching above the light, and points above it, are tested
  against every caster), stopping at the first hit.

Equal to the numpy path bit for bit wherever the numpy path's own culls are right:
the exact tests are the same floating-point operations in the same order (``_ndot``'s
rule of skipped zero and unit components, the origin's plane offsets precomputed by the
same numpy dot), and every cull is a superset of the rays that can hit (the boxes are
the polyhedra's vertices' bounds, widened by 1 µm). The numpy path culls by the
primitives' declared boxes and bounding spheres, which a tape strip's planes reach past
by 3 mm: there the kernels find hits it could miss (none in the 120 scenes compared).
The numpy path is their reference (``_render.USE_KERNELS = False``;
tests/test_render_kernels.py compares linear radiance, primitive images and ground
truth).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: box slack (m) of the conservative box tests, beyond the primitives' own 1 µm
_SLACK = 1e-6


@njit(cache=True, nogil=True, inline="always")
def _ndot3(n0, n1, n2, x0, x1, x2):
    """``_render._ndot``: n . x skipping zero components, +-1 components as +-x."""
    out = 0.0
    first = True
    if n0 != 0.0:
        out = x0 if n0 == 1.0 else (-x0 if n0 == -1.0 else n0 * x0)
        first = False
    if n1 != 0.0:
        term = x1 if n1 == 1.0 else (-x1 if n1 == -1.0 else n1 * x1)
        out = term if first else out + term
        first = False
    if n2 != 0.0:
        term = x2 if n2 == 1.0 else (-x2 if n2 == -1.0 else n2 * x2)
        out = term if first else out + term
    return out


@njit(cache=True, nogil=True, inline="always")
def _box_overlap(o0, o1, o2, d0, d1, d2, lo, hi, k, tlimit):
    """Whether the ray o + t d may meet the box k (lo/hi (P, 3), widened by _SLACK) at
    some t in [0, tlimit] (conservative)."""
    tn = -np.inf
    tf = np.inf
    for a in range(3):
        o = o0 if a == 0 else (o1 if a == 1 else o2)
        d = d0 if a == 0 else (d1 if a == 1 else d2)
        bl = lo[k, a] - _SLACK
        bh = hi[k, a] + _SLACK
        if d == 0.0:
            if o < bl or o > bh:
                return False
        else:
            t1 = (bl - o) / d
            t2 = (bh - o) / d
            if t1 > t2:
                t1, t2 = t2, t1
            if t1 > tn:
                tn = t1
            if t2 < tf:
                tf = t2
    return tn <= tf and tf >= 0.0 and tn <= tlimit


@njit(cache=True, nogil=True, inline="always")
def _poly(ps, pe, normals, offsets, num0, per_point, o0, o1, o2, d0, d1, d2, eps, seg):
    """``_render._poly_hit`` for one ray: (entry t or inf, entered face)."""
    t_in = -np.inf
    t_out = np.inf
    f = 0
    miss = False
    for q in range(ps, pe):
        n0 = normals[q, 0]
        n1 = normals[q, 1]
        n2 = normals[q, 2]
        den = _ndot3(n0, n1, n2, d0, d1, d2)
        if per_point:
            num = offsets[q] - _ndot3(n0, n1, n2, o0, o1, o2)
        else:
            num = num0[q]
        if den == 0.0:        # parallel to the face: numpy's +-inf / NaN change nothing
            if num < 0.0:
                miss = True
            continue
        tk = num / den
        if den < 0.0 and tk > t_in:
            t_in = tk
            f = q - ps
        if den > 0.0 and tk < t_out:
            t_out = tk
    if t_in <= t_out and not miss and t_in > eps and (not seg or t_in < 1.0):
        return t_in, f
    return np.inf, f


@njit(cache=True, nogil=True, inline="always")
def _sphere_common(oc, c0, d0, d1, d2, eps, seg):
    """``_render._sphere_hit`` from the common origin: oc = O - centre (3,), c0 the
    origin's ``oc . oc - r^2`` (numpy's dot)."""
    a = d0 * d0 + d1 * d1 + d2 * d2
    b = _ndot3(oc[0], oc[1], oc[2], d0, d1, d2)
    disc = b * b - a * c0
    t = (-b - np.sqrt(max(disc, 0.0))) / a
    if disc >= 0.0 and t > eps and (not seg or t < 1.0):
        return t
    return np.inf


@njit(cache=True, nogil=True, inline="always")
def _sphere_point(cen, k, r2, p0, p1, p2, d0, d1, d2, eps, seg):
    """``_render._sphere_hit`` from a point p of its own (the (3, M) branch)."""
    oc0 = p0 - cen[k, 0]
    oc1 = p1 - cen[k, 1]
    oc2 = p2 - cen[k, 2]
    a = d0 * d0 + d1 * d1 + d2 * d2
    b = oc0 * d0 + oc1 * d1 + oc2 * d2
    c = oc0 * oc0 + oc1 * oc1 + oc2 * oc2 - r2[k]
    disc = b * b - a * c
    t = (-b - np.sqrt(max(disc, 0.0))) / a
    if disc >= 0.0 and t > eps and (not seg or t < 1.0):
        return True
    return False


@njit(cache=True, nogil=True)
def tile_lists(boxes, order, ntx, nty, tile_px):
    """CSR lists (start (T + 1,), items) of the primitives per image tile: primitive
    ``order[j]`` in every tile its pixel rectangle ``boxes[j]`` (u0, u1, v0, v1; NaN:
    everywhere) touches, in ``order``."""
    nt = ntx * nty
    count = np.zeros(nt + 1, np.int64)
    rng = np.empty((len(order), 4), np.int64)
    for j in range(len(order)):
        if np.isnan(boxes[j, 0]):
            tx0, tx1, ty0, ty1 = 0, ntx - 1, 0, nty - 1
        else:
            tx0 = min(max(int(np.floor(boxes[j, 0] / tile_px)), 0), ntx - 1)
            tx1 = min(max(int(np.floor(boxes[j, 1] / tile_px)), 0), ntx - 1)
            ty0 = min(max(int(np.floor(boxes[j, 2] / tile_px)), 0), nty - 1)
            ty1 = min(max(int(np.floor(boxes[j, 3] / tile_px)), 0), nty - 1)
        rng[j, 0], rng[j, 1], rng[j, 2], rng[j, 3] = tx0, tx1, ty0, ty1
        for ty in range(ty0, ty1 + 1):
            for tx in range(tx0, tx1 + 1):
                count[ty * ntx + tx + 1] += 1
    for i in range(nt):
        count[i + 1] += count[i]
    items = np.empty(count[nt], np.int64)
    fill = count[:nt].copy()
    for j in range(len(order)):
        for ty in range(rng[j, 2], rng[j, 3] + 1):
            for tx in range(rng[j, 0], rng[j, 1] + 1):
                t = ty * ntx + tx
                items[fill[t]] = order[j]
                fill[t] += 1
    return count, items


@njit(cache=True, nogil=True)
def closest_hits(O, DT, pu, pv, t, pid, face, tstart, titems, ntx, nty, tile_px,
                 is_sphere, pstart, pend, normals, offsets, num0, lo, hi, oc, c0, eps):
    """Update (t, pid, face) in place with each ray's closest primitive hit. Rays from
    ``O (3,)`` along ``DT (3, M)`` at pixel (pu, pv) (the tile lists: :func:`tile_lists`);
    ``num0`` (planes): offsets - n . O; oc, c0 (spheres): O - centre, oc . oc - r^2."""
    o0, o1, o2 = O[0], O[1], O[2]
    for i in range(DT.shape[1]):
        d0, d1, d2 = DT[0, i], DT[1, i], DT[2, i]
        tx = min(max(int(np.floor(pu[i] / tile_px)), 0), ntx - 1)
        ty = min(max(int(np.floor(pv[i] / tile_px)), 0), nty - 1)
        tile = ty * ntx + tx
        best = t[i]
        for j in range(tstart[tile], tstart[tile + 1]):
            k = titems[j]
            if not _box_overlap(o0, o1, o2, d0, d1, d2, lo, hi, k, best):
                continue
            if is_sphere[k]:
                tk = _sphere_common(oc[k], c0[k], d0, d1, d2, eps, False)
                fk = 0
            else:
                tk, fk = _poly(pstart[k], pend[k], normals, offsets, num0, False,
                               o0, o1, o2, d0, d1, d2, eps, False)
            if tk < best:
                best = tk
                pid[i] = k
                face[i] = fk
        t[i] = best


@njit(cache=True, nogil=True)
def light_grid(PT, L, casters, lo, hi, g):
    """The shadow casters per cell of a g x g grid over the central projections from
    the light ``L`` of the casters below it: (the cell of each point ``PT (3, M)``, -1
    above the light, -2 outside the grid; CSR start, items; the casters reaching above
    the light, tested for every point)."""
    m = PT.shape[1]
    nc = len(casters)
    rect = np.empty((nc, 4))
    glob = np.zeros(nc, np.bool_)
    umin = wmin = np.inf
    umax = wmax = -np.inf
    for j in range(nc):
        k = casters[j]
        a0 = b0 = np.inf
        a1 = b1 = -np.inf
        above = False
        for c in range(8):
            x = (lo[k, 0] - _SLACK if c & 4 == 0 else hi[k, 0] + _SLACK) - L[0]
            y = (lo[k, 1] - _SLACK if c & 2 == 0 else hi[k, 1] + _SLACK) - L[1]
            z = (lo[k, 2] - _SLACK if c & 1 == 0 else hi[k, 2] + _SLACK) - L[2]
            if z >= -1e-9:
                above = True
                break
            a0 = min(a0, x / -z)
            a1 = max(a1, x / -z)
            b0 = min(b0, y / -z)
            b1 = max(b1, y / -z)
        if above:
            glob[j] = True
            continue
        rect[j, 0] = a0 - 1e-9 * (1.0 + abs(a0))
        rect[j, 1] = a1 + 1e-9 * (1.0 + abs(a1))
        rect[j, 2] = b0 - 1e-9 * (1.0 + abs(b0))
        rect[j, 3] = b1 + 1e-9 * (1.0 + abs(b1))
        umin = min(umin, rect[j, 0])
        umax = max(umax, rect[j, 1])
        wmin = min(wmin, rect[j, 2])
        wmax = max(wmax, rect[j, 3])
    # the grid spans the casters' rectangles; a point projected outside them all (or
    # above the light: cell -1) meets none of the listed casters
    du = max((umax - umin) / g, 1e-12)
    dw = max((wmax - wmin) / g, 1e-12)
    cell = np.full(m, -1, np.int64)
    for i in range(m):
        v2 = PT[2, i] - L[2]
        if v2 < -1e-9:
            u = (PT[0, i] - L[0]) / -v2
            w = (PT[1, i] - L[1]) / -v2
            if u < umin or u > umax or w < wmin or w > wmax:
                cell[i] = -2
            else:
                cu = min(max(int((u - umin) / du), 0), g - 1)
                cw = min(max(int((w - wmin) / dw), 0), g - 1)
                cell[i] = cw * g + cu
    rng = np.full((nc, 4), -1, np.int64)
    count = np.zeros(g * g + 1, np.int64)
    for j in range(nc):
        if glob[j]:
            continue
        a0, a1, b0, b1 = rect[j, 0], rect[j, 1], rect[j, 2], rect[j, 3]
        rng[j, 0] = min(max(int((a0 - umin) / du), 0), g - 1)
        rng[j, 1] = min(max(int((a1 - umin) / du), 0), g - 1)
        rng[j, 2] = min(max(int((b0 - wmin) / dw), 0), g - 1)
        rng[j, 3] = min(max(int((b1 - wmin) / dw), 0), g - 1)
        for cw in range(rng[j, 2], rng[j, 3] + 1):
            for cu in range(rng[j, 0], rng[j, 1] + 1):
                count[cw * g + cu + 1] += 1
    for i in range(g * g):
        count[i + 1] += count[i]
    items = np.empty(count[g * g], np.int64)
    fill = count[:g * g].copy()
    for j in range(nc):
        if rng[j, 0] < 0:
            continue
        for cw in range(rng[j, 2], rng[j, 3] + 1):
            for cu in range(rng[j, 0], rng[j, 1] + 1):
                c = cw * g + cu
                items[fill[c]] = casters[j]
                fill[c] += 1
    return cell, count, items, casters[glob]


@njit(cache=True, nogil=True)
def occluded_points(PT, L, cell, cstart, citems, every, casters, is_sphere, pstart,
                    pend, normals, offsets, lo, hi, cen, r2, eps):
    """Whether each segment from the points ``PT (3, M)`` to the light ``L`` meets a
    shadow caster (t in (eps, 1)), by the lists of :func:`light_grid`."""
    m = PT.shape[1]
    occ = np.zeros(m, np.bool_)
    dummy = np.empty(0)
    for i in range(m):
        p0, p1, p2 = PT[0, i], PT[1, i], PT[2, i]
        d0, d1, d2 = L[0] - p0, L[1] - p1, L[2] - p2
        c = cell[i]
        if c == -1:                       # above the light: every caster
            lst = casters
            a, b = 0, len(casters)
        elif c == -2:                     # outside every listed caster's rectangle
            lst = citems
            a, b = 0, 0
        else:
            lst = citems
            a, b = cstart[c], cstart[c + 1]
        hit = False
        for rnd in range(2):
            if rnd == 1:
                if c == -1:
                    break
                lst = every
                a, b = 0, len(every)
            for j in range(a, b):
                k = lst[j]
                if not _box_overlap(p0, p1, p2, d0, d1, d2, lo, hi, k, 1.0):
                    continue
                if is_sphere[k]:
                    h = _sphere_point(cen, k, r2, p0, p1, p2, d0, d1, d2, eps, True)
                else:
                    tk, _ = _poly(pstart[k], pend[k], normals, offsets, dummy, True,
                                  p0, p1, p2, d0, d1, d2, eps, True)
                    h = tk < np.inf
                if h:
                    hit = True
                    break
            if hit:
                break
        occ[i] = hit
    return occ


@njit(cache=True, nogil=True)
def value_noise(grid, x, y):
    """``_render._ValueNoise`` at the points (x, y) (1-D): the smoothstep-weighted
    bilinear blend of the periodic lattice ``grid`` (n, n), the same operations."""
    n = grid.shape[0]
    out = np.empty(len(x))
    for i in range(len(x)):
        xi = np.floor(x[i])
        yi = np.floor(y[i])
        fx = x[i] - xi
        fy = y[i] - yi
        fx = fx * fx * (3 - 2 * fx)
        fy = fy * fy * (3 - 2 * fy)
        i0 = np.int64(xi) % n
        j0 = np.int64(yi) % n
        i1 = (i0 + 1) % n
        j1 = (j0 + 1) % n
        a = grid[i0, j0] * (1 - fx) + grid[i1, j0] * fx
        b = grid[i0, j1] * (1 - fx) + grid[i1, j1] * fx
        out[i] = a * (1 - fy) + b * fy
    return out


@njit(cache=True, nogil=True)
def poly_hits(normals, offsets, num0, OT, DT, eps, seg):
    """``_render._poly_hit`` of one polyhedron for all rays: (t (M,), face (M,)).
    ``OT`` (3, M) per-ray origins, or (3, 0) with ``num0`` (offsets - n . O of the
    common origin, numpy's dot)."""
    m = DT.shape[1]
    t = np.empty(m)
    face = np.empty(m, np.int64)
    per_point = OT.shape[1] > 0
    nf = len(offsets)
    for i in range(m):
        if per_point:
            o0, o1, o2 = OT[0, i], OT[1, i], OT[2, i]
        else:
            o0 = o1 = o2 = 0.0
        t[i], face[i] = _poly(0, nf, normals, offsets, num0, per_point, o0, o1, o2,
                              DT[0, i], DT[1, i], DT[2, i], eps, seg)
    return t, face
