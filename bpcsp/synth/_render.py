"""Vectorised ray casting of a :class:`~._scene.Scene`, camera effects, ground truth.

One primary ray per pixel centre (pixel (u, v) is at integer coordinates, as OpenCV
projects), closest hit against convex polyhedra, spheres and the room box; Lambertian
shading from three point lights with a shadow ray per light and pixel, plus a little
ambient light. Pixels where the surface, material region or the set of lights reaching
the surface changes between neighbours are re-rendered with 3 x 3 sub-samples (adaptive
anti-aliasing), so edges carry sub-pixel information as in a real camera. Then a
Gaussian defocus blur, vignetting, gamma 2.2, Gaussian sensor noise per channel and a
JPEG round trip (cv2).
"""

from __future__ import annotations

import itertools
import warnings

import cv2
import numpy as np

from ..geometry import Pose
from ..model import ObjectModel
from . import _render_kernels as _rk
from ._scene import ALBEDO, LIGHT_COLOUR, Polyhedron, Scene, Sphere

__all__ = ["render_scene", "ground_truth", "render_linear"]

EPS = 1e-7
#: cast rays with the compiled kernels (:mod:`._render_kernels`); False: the numpy
#: path below, their reference (the same renders bit for bit)
USE_KERNELS = True
_TILE_PX = 16          # image tiles of the compiled primary rays' primitive lists
_LIGHT_GRID = 64       # cells per side of the compiled shadow rays' caster grid
SHADOW_OFFSET = 1e-4          # metres along the normal, against self-shadowing acne

# room faces: 0 floor, 1 ceiling, 2 back (x = x0), 3 front (x = x1), 4 y0 side, 5 y1 side
_ROOM_NORMALS = np.array([[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0],
                          [0, -1, 0]], float)


# --- intersection ------------------------------------------------------------------
# Hot paths keep rays and points as (3, M) arrays ("T" layout): per-component 1-D
# arithmetic is far faster than (M, 3) @ (3, K) products through BLAS.

def _ndot(n, XT):
    """n . X for one 3-vector n and points/directions XT (3, M) (or a 3-vector)."""
    if XT.ndim == 1:
        return float(n @ XT)
    out = None
    for a in range(3):
        if n[a] == 0.0:
            continue
        term = XT[a] if n[a] == 1.0 else (-XT[a] if n[a] == -1.0 else n[a] * XT[a])
        out = term if out is None else out + term
    return np.zeros(XT.shape[1]) if out is None else out


def _origin_offsets(prim: Polyhedron, O):
    """Each plane's offset less n . O from a common origin ``O (3,)``, as the numpy hit
    test computes it (per plane, numpy's dot: the kernels must add in its order)."""
    return np.array([prim.offsets[k] - _ndot(prim.normals[k], O)
                     for k in range(len(prim.offsets))])


def _poly_hit(prim: Polyhedron, OT, DT, seg=False):
    """Entry distance (inf on a miss) and entered face for rays O + t D, O (3,) or
    (3, M), D (3, M); with ``seg`` only hits with t < 1 count."""
    if USE_KERNELS:
        DT = np.ascontiguousarray(DT, dtype=float)
        if OT.ndim == 1:
            return _rk.poly_hits(prim.normals, prim.offsets, _origin_offsets(prim, OT),
                                 np.zeros((3, 0)), DT, EPS, seg)
        return _rk.poly_hits(prim.normals, prim.offsets, prim.offsets,
                             np.ascontiguousarray(OT, dtype=float), DT, EPS, seg)
    m = DT.shape[1]
    t_in = np.full(m, -np.inf)
    t_out = np.full(m, np.inf)
    face = np.zeros(m, np.int64)
    miss = np.zeros(m, bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(len(prim.offsets)):
            n = prim.normals[k]
            den = _ndot(n, DT)
            num = prim.offsets[k] - _ndot(n, OT)
            tk = num / den
            upd = (den < 0) & (tk > t_in)
            t_in = np.where(upd, tk, t_in)
            face[upd] = k
            np.minimum(t_out, np.where(den > 0, tk, np.inf), out=t_out)
            par = den == 0
            if np.any(par):
                miss |= par & (num < 0)
    hit = (t_in <= t_out) & ~miss & (t_in > EPS)
    if seg:
        hit &= t_in < 1.0
    return np.where(hit, t_in, np.inf), face


def _sphere_hit(s: Sphere, OT, DT, seg=False):
    ocT = OT - s.center if OT.ndim == 1 else OT - s.center[:, None]
    a = DT[0] * DT[0] + DT[1] * DT[1] + DT[2] * DT[2]
    if ocT.ndim == 1:
        b = _ndot(ocT, DT)
        c = float(ocT @ ocT) - s.radius ** 2
    else:
        b = ocT[0] * DT[0] + ocT[1] * DT[1] + ocT[2] * DT[2]
        c = ocT[0] ** 2 + ocT[1] ** 2 + ocT[2] ** 2 - s.radius ** 2
    disc = b * b - a * c
    t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    hit = (disc >= 0) & (t > EPS)
    if seg:
        hit &= t < 1.0
    return np.where(hit, t, np.inf), np.zeros(DT.shape[1], np.int64)


def _hit(prim, OT, DT, seg=False):
    return _sphere_hit(prim, OT, DT, seg) if isinstance(prim, Sphere) else \
        _poly_hit(prim, OT, DT, seg)


def _cone_cull(WT, dist, origin, c, r):
    """Of rays from ``origin`` along unit ``WT (3, M)`` reaching as far as ``dist``:
    those that may pass within ``r`` of ``c`` (one dot product per ray)."""
    oc = c - origin
    lc = float(np.linalg.norm(oc))
    if lc <= r:
        return np.ones(WT.shape[1], bool)
    cos_min = np.sqrt(1.0 - (r / lc) ** 2)
    ok = _ndot(oc / lc, WT) >= cos_min - 1e-9
    if dist is not None:
        ok &= dist >= lc - r
    return ok


def _plane_cull(prim, origin, PT=None, DT=None):
    """Rays that cannot hit ``prim`` because they start outside one of its planes and
    stay outside it: segments from ``PT`` to ``origin`` with both ends outside, or rays
    from ``origin`` along ``DT`` moving away from a plane ``origin`` is outside of."""
    side = prim.normals @ origin - prim.offsets
    miss = None
    for k in np.flatnonzero(side > 0):
        n, d = prim.normals[k], prim.offsets[k]
        m = (_ndot(n, PT) > d) if PT is not None else (_ndot(n, DT) >= 0)
        miss = m if miss is None else (miss | m)
    return miss


def _plane_culled(prim, origin, sub, **arrays):
    """``sub`` less the rays / segments a polyhedron's planes rule out (``arrays``: the
    PT= or DT= columns of :func:`_plane_cull`)."""
    if isinstance(prim, Polyhedron) and sub.size:
        miss = _plane_cull(prim, origin, **{k: v[:, sub] for k, v in arrays.items()})
        if miss is not None:
            sub = sub[~miss]
    return sub


def _mark_occluded(prim, L, PT, sub, occ) -> None:
    """Segments ``sub`` from the points ``PT`` to the light ``L`` that primitive ``prim``
    blocks: set in ``occ`` (a polyhedron first culls segments by its planes)."""
    sub = _plane_culled(prim, L, sub, PT=PT)
    if sub.size == 0:
        return
    P = PT[:, sub]
    tk, _ = _hit(prim, P, L[:, None] - P, seg=True)
    occ[sub[np.isfinite(tk)]] = True


def _closer_hits(prim, k, O, DT, sub, t, pid, face) -> None:
    """Rays ``sub`` of ``DT`` against primitive ``k``: keep (t, pid, face) of the hits
    closer than what they have (a polyhedron first culls rays by its planes)."""
    sub = _plane_culled(prim, O, sub, DT=DT)
    if sub.size == 0:
        return
    tk, fk = _hit(prim, O, DT[:, sub])
    better = tk < t[sub]
    s2 = sub[better]
    t[s2], pid[s2], face[s2] = tk[better], k, fk[better]


class _Geometry:
    """Primitives grouped under bounding spheres for culling."""

    def __init__(self, prims):
        self.prims = prims
        groups: dict = {}
        singles = []
        for k, p in enumerate(prims):
            if p.group is None:
                singles.append([k])
            else:
                groups.setdefault(p.group, []).append(k)
        self.groups = []
        for members in list(groups.values()) + singles:
            cs = np.array([prims[k].center for k in members])
            c = cs.mean(0)
            r = max(float(np.linalg.norm(prims[k].center - c)) + prims[k].radius
                    for k in members)
            lo = np.min([prims[k].lo for k in members], 0)
            hi = np.max([prims[k].hi for k in members], 0)
            self.groups.append((c, r, members, lo, hi))
        # shadow casters: big ones alone, small ones under one box (the wall-mounted
        # props and the floor card are all near the wall's foot)
        self.big_casters, self.small_casters = [], []
        for c, r, members, lo, hi in self.groups:
            members = [k for k in members if prims[k].shadow]
            if members:
                (self.big_casters if r > 1.0 else self.small_casters).append(
                    (c, r, members, lo, hi))
        if self.small_casters:
            self.small_lo = np.min([g[3] for g in self.small_casters], 0)
            self.small_hi = np.max([g[4] for g in self.small_casters], 0)

    @staticmethod
    def _box_cull_segments(PT, L, lo, hi):
        """Segments P -> L with both ends beyond one face of the box [lo, hi]."""
        miss = None
        for a in range(3):
            if L[a] > hi[a]:
                m = PT[a] > hi[a]
            elif L[a] < lo[a]:
                m = PT[a] < lo[a]
            else:
                continue
            miss = m if miss is None else (miss | m)
        return miss

    @staticmethod
    def _box_cull_rays(O, DT, lo, hi):
        miss = None
        for a in range(3):
            if O[a] > hi[a]:
                m = DT[a] >= 0
            elif O[a] < lo[a]:
                m = DT[a] <= 0
            else:
                continue
            miss = m if miss is None else (miss | m)
        return miss

    def closest(self, O, DT, t, pid, face, only=None):
        """Rays from the common origin ``O (3,)`` along unit ``DT (3, M)``: update
        (t, pid, face) in place with closer hits."""
        for c, r, members, lo, hi in self.groups:
            if only is not None:
                members = [k for k in members if k in only]
                if not members:
                    continue
            keep = _cone_cull(DT, None, O, c, r)
            miss = self._box_cull_rays(O, DT, lo, hi)
            idx = np.flatnonzero(keep if miss is None else keep & ~miss)
            for k in members:
                if idx.size == 0:
                    break
                prim = self.prims[k]
                sub = idx
                if len(members) > 1:
                    sub = idx[_cone_cull(DT[:, idx], None, O, prim.center, prim.radius)]
                _closer_hits(prim, k, O, DT, sub, t, pid, face)

    def occluded(self, PT, L, dist):
        """Segments from the points ``PT (3, M)`` (``dist`` from the light) to the light
        ``L (3,)`` blocked by a shadow-casting primitive."""
        m = PT.shape[1]
        occ = np.zeros(m, bool)
        for _, _, members, _, _ in self.big_casters:
            for k in members:     # big boxes: cull by their planes, no gathers
                prim = self.prims[k]
                miss = _plane_cull(prim, L, PT=PT) if isinstance(prim, Polyhedron) else None
                sub = np.flatnonzero(~occ if miss is None else ~(occ | miss))
                if sub.size == 0:
                    continue
                P = PT[:, sub]
                tk, _ = _hit(prim, P, L[:, None] - P, seg=True)
                occ[sub[np.isfinite(tk)]] = True
        if self.small_casters:
            miss = self._box_cull_segments(PT, L, self.small_lo, self.small_hi)
            base = np.flatnonzero(~occ if miss is None else ~(occ | miss))
            for group in self.small_casters:
                if base.size == 0:
                    break
                self._occlude_group(PT, L, dist, base, group, occ)
                base = base[~occ[base]]
        return occ

    def _occlude_group(self, PT, L, dist, idx, group, occ):
        c, r, members, lo, hi = group
        miss = self._box_cull_segments(PT[:, idx], L, lo, hi)
        idx = idx[~(occ[idx] | miss)] if miss is not None else idx[~occ[idx]]
        if idx.size == 0:
            return
        oc = c - L
        lc = float(np.linalg.norm(oc))
        if lc > r:  # cone test: (P - L) . (c - L) >= cos_min |P - L| |c - L|
            cos_min = np.sqrt(1.0 - (r / lc) ** 2)
            P = PT[:, idx]
            dd = dist[idx]
            proj = oc[0] * (P[0] - L[0]) + oc[1] * (P[1] - L[1]) + oc[2] * (P[2] - L[2])
            idx = idx[(proj >= (cos_min - 1e-9) * lc * dd) & (dd >= lc - r)]
        for k in members:
            if idx.size == 0:
                break
            prim = self.prims[k]
            sub = idx
            if len(members) > 1:
                P = PT[:, sub]
                ok = _cone_cull((P - L[:, None]) / dist[sub], dist[sub], L, prim.center,
                                prim.radius)
                sub = sub[ok]
            _mark_occluded(prim, L, PT, sub, occ)
            idx = idx[~occ[idx]]


class _RoomGeometry(_Geometry):
    """Room scenes: many shadow casters spread over the room. A shadow segment P -> L
    can only hit a caster if P's central projection from the light L falls inside the
    projection of the caster's bounding box and P is not above the box: points are
    sorted by one projected coordinate once per light, so each caster tests only the
    points in its slab (exact: the same hit test, on fewer points)."""

    def __init__(self, prims):
        super().__init__(prims)
        # one slab per primitive: a chair's thin legs each cover a narrow slab, the chair
        # as a whole a wide one
        self.casters = [(prims[k].lo, prims[k].hi, [k]) for _, _, members, _, _ in self.groups
                        for k in members if prims[k].shadow]

    @staticmethod
    def _corners(lo, hi):
        return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                         for z in (lo[2], hi[2])])

    def occluded(self, PT, L, dist):
        if len(self.casters) <= 3:          # a bare wall: the sort does not pay
            return super().occluded(PT, L, dist)
        m = PT.shape[1]
        occ = np.zeros(m, bool)
        V = PT - L[:, None]
        below = np.flatnonzero(V[2] < -1e-9)
        above = np.flatnonzero(V[2] >= -1e-9)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = V[0, below] / -V[2, below]
            w = V[1, below] / -V[2, below]
        order = np.argsort(u, kind="stable")
        us, ws, bs = u[order], w[order], below[order]
        zs = PT[2, bs]
        for lo, hi, members in self.casters:
            vc = self._corners(lo, hi) - L
            if above.size:                   # points above a lamp: tested one by one
                self._test(PT, L, above, members, occ)
            if np.any(vc[:, 2] >= -1e-9):
                cand = below                 # a caster reaching above a lamp
                cu = cw = cz = None
            else:
                uc, wc = vc[:, 0] / -vc[:, 2], vc[:, 1] / -vc[:, 2]
                a, b = np.searchsorted(us, uc.min()), np.searchsorted(us, uc.max(), "right")
                sel = slice(a, b)
                ok = (ws[sel] >= wc.min()) & (ws[sel] <= wc.max()) & (zs[sel] <= hi[2])
                cand, cu, cw, cz = bs[sel][ok], us[sel][ok], ws[sel][ok], zs[sel][ok]
                keep = ~occ[cand]
                cand, cu, cw, cz = cand[keep], cu[keep], cw[keep], cz[keep]
            for k in members:
                if cand.size == 0:
                    break
                prim = self.prims[k]
                sub = cand
                if len(members) > 1 and cu is not None:
                    vk = self._corners(prim.lo, prim.hi) - L
                    if np.all(vk[:, 2] < -1e-9):
                        ku, kw = vk[:, 0] / -vk[:, 2], vk[:, 1] / -vk[:, 2]
                        sub = cand[(cu >= ku.min()) & (cu <= ku.max()) & (cw >= kw.min())
                                   & (cw <= kw.max()) & (cz <= prim.hi[2])]
                sub = sub[~occ[sub]]
                _mark_occluded(prim, L, PT, sub, occ)
        return occ

    def _test(self, PT, L, idx, members, occ):
        for k in members:
            sub = idx[~occ[idx]]
            if sub.size == 0:
                return
            P = PT[:, sub]
            tk, _ = _hit(self.prims[k], P, L[:, None] - P, seg=True)
            occ[sub[np.isfinite(tk)]] = True

    @staticmethod
    def _pixel_box(camera, cam_w_inv, lo, hi, margin=2.0):
        """Pixel rectangle (u0, u1, v0, v1) holding the image of the box [lo, hi] (W),
        None when part of it is behind the camera. Edges are sampled (distortion)."""
        c = _RoomGeometry._corners(lo, hi)
        edges = [(i, j) for i in range(8) for j in range(i + 1, 8)
                 if bin(i ^ j).count("1") == 1]
        s = np.linspace(0.0, 1.0, 9)[:, None]
        pts = np.concatenate([c[i] * (1 - s) + c[j] * s for i, j in edges])
        q = cam_w_inv.apply(pts)
        if np.any(q[:, 2] <= 0.02):
            return None
        uv = camera.project_points(q)
        return (uv[:, 0].min() - margin, uv[:, 0].max() + margin,
                uv[:, 1].min() - margin, uv[:, 1].max() + margin)

    def closest(self, O, DT, t, pid, face, only=None, pix=None, camera=None, cam_w=None):
        """As :meth:`_Geometry.closest`; with the rays' pixel coordinates ``pix`` (M, 2)
        (or ``"grid"``: one ray per pixel, row-major) rays are culled by each box's
        rectangle in the image instead of by cones."""
        if pix is None or only is not None:
            return super().closest(O, DT, t, pid, face, only)
        inv = cam_w.inverse()
        w, h = camera.width, camera.height
        for c, r, members, lo, hi in self.groups:
            box = self._pixel_box(camera, inv, lo, hi)
            if box is None:
                super().closest(O, DT, t, pid, face, only=set(members))
                continue
            u0, u1, v0, v1 = box
            if isinstance(pix, str):
                cu0, cu1 = max(int(np.ceil(u0)), 0), min(int(np.floor(u1)), w - 1)
                cv0, cv1 = max(int(np.ceil(v0)), 0), min(int(np.floor(v1)), h - 1)
                if cu0 > cu1 or cv0 > cv1:
                    continue
                idx = (np.arange(cv0, cv1 + 1)[:, None] * w
                       + np.arange(cu0, cu1 + 1)[None, :]).ravel()
                pu, pv = (idx % w).astype(float), (idx // w).astype(float)
            else:
                idx = np.flatnonzero((pix[:, 0] >= u0) & (pix[:, 0] <= u1)
                                     & (pix[:, 1] >= v0) & (pix[:, 1] <= v1))
                pu, pv = pix[idx, 0], pix[idx, 1]
            for k in members:
                if idx.size == 0:
                    break
                prim = self.prims[k]
                sub = idx
                if len(members) > 1:
                    bk = self._pixel_box(camera, inv, prim.lo, prim.hi)
                    if bk is not None:
                        sub = idx[(pu >= bk[0]) & (pu <= bk[1]) & (pv >= bk[2])
                                  & (pv <= bk[3])]
                _closer_hits(prim, k, O, DT, sub, t, pid, face)


def _bounds(prim):
    """Axis-aligned bounds of a primitive: a polyhedron's ``lo``/``hi`` (its local
    box) widened to its vertices (a tape strip's planes reach past its box)."""
    lo, hi = np.array(prim.lo, float), np.array(prim.hi, float)
    if isinstance(prim, Sphere):
        return lo, hi
    n, d = prim.normals, prim.offsets
    tri = _TRIPLES.get(len(d))
    if tri is None:
        tri = _TRIPLES[len(d)] = np.array(list(itertools.combinations(range(len(d)), 3)))
    a = n[tri]
    ok = np.abs(np.linalg.det(a)) > 1e-12
    if np.any(ok):
        v = np.linalg.solve(a[ok], d[tri[ok]][..., None])[..., 0]
        v = v[np.all(v @ n.T <= d + 1e-9, axis=1)]
        if len(v):
            lo, hi = np.minimum(lo, v.min(0) - 1e-6), np.maximum(hi, v.max(0) + 1e-6)
    return lo, hi


_TRIPLES: dict = {}


class _Packed:
    """The primitives as flat arrays for :mod:`._render_kernels`, in the scene's
    order of the numpy path (groups, then single primitives)."""

    def __init__(self, geo: "_Geometry"):
        prims = geo.prims
        n = len(prims)
        self.order = np.array([k for _, _, members, _, _ in geo.groups for k in members],
                              np.int64)
        self.is_sphere = np.array([isinstance(p, Sphere) for p in prims], bool)
        self.pstart = np.zeros(n, np.int64)
        self.pend = np.zeros(n, np.int64)
        normals, offsets, q = [], [], 0
        self.lo = np.zeros((n, 3))
        self.hi = np.zeros((n, 3))
        self.cen = np.zeros((n, 3))
        self.r2 = np.zeros(n)
        for k, p in enumerate(prims):
            self.lo[k], self.hi[k] = _bounds(p)
            if isinstance(p, Sphere):
                self.cen[k] = p.center
                self.r2[k] = p.radius ** 2
            else:
                normals.append(p.normals)
                offsets.append(p.offsets)
                self.pstart[k], self.pend[k] = q, q + len(p.offsets)
                q += len(p.offsets)
        self.normals = np.ascontiguousarray(np.concatenate(normals)) if normals else \
            np.zeros((0, 3))
        self.offsets = np.concatenate(offsets) if offsets else np.zeros(0)
        self.casters = np.array([k for k in self.order if prims[k].shadow], np.int64)
        self.origin = None
        self.tiles = self.tiles_key = None

    def at_origin(self, prims, O):
        """Plane offsets less n . O and the spheres' oc, oc . oc - r^2 from the rays'
        common origin, as the numpy path computes them (per plane, numpy's dot)."""
        if self.origin is not None and np.array_equal(self.origin[0], O):
            return self.origin[1:]
        num0 = np.empty(len(self.offsets))
        oc = np.zeros((len(prims), 3))
        c0 = np.zeros(len(prims))
        for k, p in enumerate(prims):
            if isinstance(p, Sphere):
                ock = O - p.center
                oc[k] = ock
                c0[k] = float(ock @ ock) - p.radius ** 2
            else:
                num0[self.pstart[k]:self.pend[k]] = _origin_offsets(p, O)
        self.origin = (np.array(O, float), num0, oc, c0)
        return num0, oc, c0


def _packed(geo):
    if getattr(geo, "packed", None) is None:
        geo.packed = _Packed(geo)
    return geo.packed


def _compiled_closest(scene, geo, O, DT, t, pid, face, pix):
    """:meth:`_Geometry.closest` (and the room geometry's image-space variant) by
    :func:`._render_kernels.closest_hits`."""
    pk = _packed(geo)
    cam = scene.camera
    m = DT.shape[1]
    if pix is not None:
        ntx = -(-cam.width // _TILE_PX)
        nty = -(-cam.height // _TILE_PX)
        cw = scene.camera_in_wall
        key = (cam.width, cam.height, cam.K.tobytes(), cam.dist.tobytes(),
               cw.xyz.tobytes(), cw.quat_xyzw.tobytes())
        if pk.tiles is None or pk.tiles_key != key:
            pk.tiles_key = key
            inv = scene.camera_in_wall.inverse()
            boxes = np.full((len(pk.order), 4), np.nan)
            for j, k in enumerate(pk.order):
                b = _RoomGeometry._pixel_box(cam, inv, pk.lo[k], pk.hi[k])
                if b is not None:
                    boxes[j] = b
            pk.tiles = _rk.tile_lists(boxes, pk.order, ntx, nty, float(_TILE_PX))
        if isinstance(pix, str):
            i = np.arange(m)
            pu, pv = (i % cam.width).astype(float), (i // cam.width).astype(float)
        else:
            pu, pv = np.ascontiguousarray(pix[:, 0]), np.ascontiguousarray(pix[:, 1])
        tstart, titems = pk.tiles
    else:
        ntx = nty = 1
        pu = pv = np.zeros(m)
        tstart, titems = np.array([0, len(pk.order)], np.int64), pk.order
    num0, oc, c0 = pk.at_origin(geo.prims, O)
    _rk.closest_hits(np.asarray(O, float), np.ascontiguousarray(DT), pu, pv, t, pid, face,
                     tstart, titems, ntx, nty, float(_TILE_PX), pk.is_sphere, pk.pstart,
                     pk.pend, pk.normals, pk.offsets, num0, pk.lo, pk.hi, oc, c0, EPS)


def _compiled_occluded(geo, PT, L):
    """:meth:`_Geometry.occluded` by :func:`._render_kernels.occluded_points`."""
    pk = _packed(geo)
    PT = np.ascontiguousarray(PT)
    L = np.asarray(L, float)
    if PT.shape[1] == 0 or pk.casters.size == 0:
        return np.zeros(PT.shape[1], bool)
    cell, cstart, citems, every = _rk.light_grid(PT, L, pk.casters, pk.lo, pk.hi,
                                                  _LIGHT_GRID)
    return _rk.occluded_points(PT, L, cell, cstart, citems, every, pk.casters,
                               pk.is_sphere, pk.pstart, pk.pend, pk.normals, pk.offsets,
                               pk.lo, pk.hi, pk.cen, pk.r2, EPS)


def _geometry(scene):
    return _Geometry(scene.primitives) if scene.style is None else \
        _RoomGeometry(scene.primitives)


def _room_exit(room, O, DT):
    """Distance to the room's interior boundary and the face left through."""
    m = DT.shape[1]
    tmin = np.full(m, np.inf)
    face = np.zeros(m, np.int64)
    faces = ((2, 3), (4, 5), (0, 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        for a in range(3):
            d = DT[a]
            ta = np.where(d > 0, (room[a][1] - O[a]) / d,
                          np.where(d < 0, (room[a][0] - O[a]) / d, np.inf))
            better = ta < tmin
            tmin = np.where(better, ta, tmin)
            face = np.where(better, np.where(d < 0, faces[a][0], faces[a][1]), face)
    return tmin, face


# --- textures ------------------------------------------------------------------------
class _ValueNoise:
    """Smooth value noise on a periodic lattice (deterministic per generator)."""

    def __init__(self, rng, n=256):
        self.n = n
        self.grid = rng.random((n, n))

    def __call__(self, x, y):
        if USE_KERNELS and np.ndim(x) and np.result_type(x, y) == np.float64:
            x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
            return _rk.value_noise(self.grid, np.ascontiguousarray(x).ravel(),
                                   np.ascontiguousarray(y).ravel()).reshape(x.shape)
        xi = np.floor(x)
        yi = np.floor(y)
        fx, fy = x - xi, y - yi
        fx = fx * fx * (3 - 2 * fx)
        fy = fy * fy * (3 - 2 * fy)
        i0 = xi.astype(np.int64) % self.n
        j0 = yi.astype(np.int64) % self.n
        i1, j1 = (i0 + 1) % self.n, (j0 + 1) % self.n
        g = self.grid
        a = g[i0, j0] * (1 - fx) + g[i1, j0] * fx
        b = g[i0, j1] * (1 - fx) + g[i1, j1] * fx
        return a * (1 - fy) + b * fy   # in [0, 1]


class _Textures:
    def __init__(self, seed):
        rng = np.random.default_rng([int(seed), 7919])
        self.n = [_ValueNoise(rng) for _ in range(5)]
        ang = np.radians(20.0)
        self.rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])

    def floor(self, x, y):
        """Grey-beige floor: broad mottling and a faint wood-like grain, a few percent."""
        u, v = self.rot @ np.stack([x, y])
        m = (self.n[0](u / 0.35, v / 0.35) - 0.5) * 0.10
        g = (self.n[1](u / 0.25, v / 0.012) - 0.5) * 0.07
        f = (self.n[2](u / 0.006, v / 0.006) - 0.5) * 0.04
        return ALBEDO["floor"][None, :] * (1.0 + m + g + f)[:, None]

    def room(self, a, b, base):
        m = (self.n[3](a / 0.6, b / 0.6) - 0.5) * 0.06
        return base[None, :] * (1.0 + m)[:, None]


class _RoomTextures:
    """Room scenes: wood planks with seams, tiles with grout, mottled floors; textured
    paint. Deterministic per ``style["floor"]["texture_seed"]``."""

    def __init__(self, style):
        self.style = style
        fl = style["floor"]
        rng = np.random.default_rng([int(fl["texture_seed"]), 104729])
        self.n = [_ValueNoise(rng) for _ in range(5)]
        self.tone = rng.random(4096)
        ang = np.radians(fl["angle"])
        self.rot = np.array([[np.cos(ang), np.sin(ang)], [-np.sin(ang), np.cos(ang)]])

    def floor(self, x, y):
        """Albedo (M, 3) and a region code (M,) (seams: 1, so edges are anti-aliased)."""
        fl = self.style["floor"]
        base = np.asarray(fl["albedo"], float)
        u, v = self.rot @ np.stack([x, y])
        region = np.zeros(len(x), np.int64)
        if fl["kind"] == "wood":
            pw, pl, sw = fl["plank_width"], fl["plank_length"], fl["seam"]
            row = np.floor(v / pw)
            shift = self.tone[(row.astype(np.int64) * 7919) % 4096] * pl
            col = np.floor((u + shift) / pl)
            key = ((row.astype(np.int64) * 1009 + col.astype(np.int64) * 31) % 4096)
            tone = (self.tone[key] - 0.5) * 2 * fl["tone"]
            grain = (self.n[0](u / 0.35, v / 0.006) - 0.5) * 0.16 + \
                (self.n[1](u / 0.05, v / 0.05) - 0.5) * 0.05
            f = 1.0 + tone + grain
            dv = np.abs(v - (row + 0.5) * pw) > pw / 2 - sw / 2
            du = np.abs((u + shift) - (col + 0.5) * pl) > pl / 2 - sw / 2
            seam = dv | du
            f = np.where(seam, fl["seam_gain"], f)
            region[seam] = 1
        elif fl["kind"] == "tile":
            ts, sw = fl["tile"], 0.004
            iu, iv = np.floor(u / ts), np.floor(v / ts)
            key = ((iu.astype(np.int64) * 1009 + iv.astype(np.int64) * 31) % 4096)
            f = 1.0 + (self.tone[key] - 0.5) * 0.08 + (self.n[2](u / 0.08, v / 0.08) - 0.5) * 0.06
            grout = (np.abs(u - (iu + 0.5) * ts) > ts / 2 - sw / 2) | \
                (np.abs(v - (iv + 0.5) * ts) > ts / 2 - sw / 2)
            f = np.where(grout, fl["grout_gain"], f)
            region[grout] = 1
        else:
            m = (self.n[0](u / 0.35, v / 0.35) - 0.5) * 0.10
            g = (self.n[1](u / 0.25, v / 0.012) - 0.5) * 0.07
            fi = (self.n[2](u / 0.006, v / 0.006) - 0.5) * 0.04
            f = 1.0 + m + g + fi
        return np.clip(base[None, :] * f[:, None], 0.0, 0.95), region

    def paint(self, a, b, base):
        amp = self.style["paint_texture"]
        m = (self.n[3](a / 0.5, b / 0.5) - 0.5) * 0.5 * amp
        peel = (self.n[4](a / 0.004, b / 0.004) - 0.5) * amp
        return np.asarray(base, float)[None, :] * (1.0 + m + peel)[:, None]


def _styled_room(scene: Scene, tex, P, f, out, idx):
    """Room faces of a room scene (``scene.style``): floor, paint, ceiling."""
    rt = getattr(tex, "room_textures", None)
    if rt is None:
        rt = tex.room_textures = _RoomTextures(scene.style)
    out["normal"][idx] = _ROOM_NORMALS[f]
    alb = np.empty((len(idx), 3))
    fl = f == 0
    alb[fl], reg = rt.floor(P[fl, 0], P[fl, 1])
    out["region"][idx[fl]] = reg
    ce = f == 1
    alb[ce] = scene.style["ceiling"]
    wl = f >= 2
    a = np.where(f[wl] < 4, P[wl, 1], P[wl, 0])
    alb[wl] = rt.paint(a, P[wl, 2], scene.style["wall"])
    out["albedo"][idx] = alb


# --- materials -----------------------------------------------------------------------
def _in_opening(op, y, z):
    dy, dz = y - op["y"], z - op["z"]
    if op["shape"] == "duplex":  # a circle with flats top and bottom
        return (dy * dy + dz * dz <= (op["w"] / 2) ** 2) & (np.abs(dz) <= op["h"] / 2)
    return (np.abs(dy) <= op["w"] / 2) & (np.abs(dz) <= op["h"] / 2)


_IN = 0.0254


def _receptacle_holes(op, y, z):
    """Slots (two, the left one longer) and the D-shaped ground hole of a socket face."""
    dy, dz = y - op["y"], z - op["z"]
    w = 0.075 * _IN / 2
    left = (np.abs(dy + 0.25 * _IN) <= w) & (np.abs(dz - 0.12 * _IN) <= 0.155 * _IN)
    right = (np.abs(dy - 0.25 * _IN) <= w) & (np.abs(dz - 0.12 * _IN) <= 0.125 * _IN)
    gz = dz + 0.30 * _IN
    ground = (dy * dy + gz * gz <= (0.095 * _IN) ** 2) & (gz <= 0.05 * _IN)
    return left | right | ground


def _local(prim, P, D):
    r = prim.local.rotation.as_matrix()
    return (P - prim.local.xyz) @ r, D @ r, r


def _plate_surface(prim, P, D, face, out, sel):
    """Bevelled plate: flat face with recessed openings (sockets / toggle) and screws."""
    pr = prim.params
    Pl, Dl, r = _local(prim, P, D)
    m = len(P)
    alb = np.tile(prim.albedo, (m, 1))
    nl = prim.normals[face] @ r
    reg = np.zeros(m, np.int64)
    op_id = np.full(m, -1)
    front = face == 0
    for pi, pn in enumerate(pr.get("panels", ())):   # flat painted regions (a display)
        inside = front & (np.abs(Pl[:, 1] - pn["y"]) <= pn["w"] / 2) & \
            (np.abs(Pl[:, 2] - pn["z"]) <= pn["h"] / 2)
        alb[inside] = pn["albedo"]
        reg[inside] = 6 + pi
    for si, (ys, zs) in enumerate(pr["screws"]):
        dy, dz = Pl[:, 1] - ys, Pl[:, 2] - zs
        rad = 0.14 * _IN
        head = front & (dy * dy + dz * dz <= rad * rad)
        if np.any(head):
            dome = 2.5 * rad
            nn = np.stack([np.sqrt(np.maximum(dome ** 2 - dy ** 2 - dz ** 2, 0.0)), dy, dz], 1)
            nl[head] = nn[head] / np.linalg.norm(nn[head], axis=1, keepdims=True)
            alb[head] *= 0.92
            reg[head] = 4
            slot = head & (np.abs(dz) <= 0.022 * _IN) & (np.abs(dy) <= 0.11 * _IN)
            alb[slot] = ALBEDO["slot"] * 2
            reg[slot] = 5
    for oi, op in enumerate(pr["openings"]):
        inside = front & _in_opening(op, Pl[:, 1], Pl[:, 2])
        if not np.any(inside):
            continue
        ii = np.flatnonzero(inside)
        s = (-op["depth"] - Pl[ii, 0]) / Dl[ii, 0]
        q = Pl[ii] + s[:, None] * Dl[ii]
        on_face = _in_opening(op, q[:, 1], q[:, 2])
        op_id[ii] = oi
        Pl[ii] = q
        a = prim.albedo * op.get("gain", 0.85 if op["shape"] == "duplex" else 0.35)
        alb[ii] = a
        nl[ii] = [1.0, 0.0, 0.0]
        reg[ii] = 1
        if op["shape"] == "duplex":
            holes = on_face & _receptacle_holes(op, q[:, 1], q[:, 2])
            alb[ii[holes]] = ALBEDO["slot"]
            reg[ii[holes]] = 2
        wall_ = ii[~on_face]             # the opening's side wall, facing its axis
        if wall_.size:
            dy, dz = op["y"] - q[~on_face, 1], op["z"] - q[~on_face, 2]
            if op["shape"] == "rect":
                big = np.abs(dy) * op["h"] > np.abs(dz) * op["w"]
                dy, dz = np.where(big, dy, 0.0), np.where(big, 0.0, dz)
            nn = np.stack([np.zeros_like(dy), dy, dz], 1)
            nl[wall_] = nn / np.maximum(np.linalg.norm(nn, axis=1, keepdims=True), 1e-12)
            alb[wall_] = prim.albedo * 0.8
            reg[wall_] = 3
    out["albedo"][sel] = alb
    out["normal"][sel] = nl @ r.T
    out["P"][sel] = Pl @ r.T + prim.local.xyz
    out["region"][sel] = reg
    out["opening"][sel] = op_id


def _card_surface(prim, P, D, face, out, sel):
    """Index card; face 0 carries a print of the outlet (cover colour, printed bevel
    highlights and shadow, sockets, screw) at the model's size."""
    pr = prim.params
    Pl, _, r = _local(prim, P, D)
    m = len(P)
    alb = np.tile(prim.albedo, (m, 1))
    reg = np.zeros(m, np.int64)
    y, z = Pl[:, 1], Pl[:, 2]
    wh, hh, b = pr["half_width"], pr["half_height"], pr["bevel"]
    front = face == 0
    inside = front & (np.abs(y) <= wh) & (np.abs(z) <= hh)
    pa = pr["print_albedo"]
    alb[inside] = pa * 0.95
    reg[inside] = 1
    dist = np.stack([hh - z, hh + z, wh - y, wh + y], 1)
    side = dist.argmin(1)
    rim = inside & (dist.min(1) < b)
    for code, gain in ((0, 1.35), (1, 0.5), (2, 0.85), (3, 0.8)):
        mm = rim & (side == code)
        alb[mm] = np.minimum(pa * gain, 0.9)
        reg[mm] = 2 + code
    for op in pr["openings"]:
        sock = inside & ~rim & _in_opening(op, y, z)
        alb[sock] = pa * 0.62
        reg[sock] = 6
        holes = sock & _receptacle_holes(op, y, z)
        alb[holes] = ALBEDO["slot"] * 1.5
        reg[holes] = 7
    for ys, zs in pr["screws"]:
        scr = inside & ((y - ys) ** 2 + (z - zs) ** 2 <= (0.14 * _IN) ** 2)
        alb[scr] = pa * 0.8
        reg[scr] = 8
    out["albedo"][sel] = alb
    out["normal"][sel] = prim.normals[face]
    out["region"][sel] = reg


def _tent_surface(prim, P, D, face, out, sel):
    """Tape tenting over the cover: a smooth bump (soft-min of the ramps, smoothstep
    profile) shades it; the cut edges (faces >= 5) keep their plane normals."""
    pr = prim.params
    y, z = P[:, 1] - pr["y0"], P[:, 2] - pr["z0"]
    s, t, tau = pr["slope"], pr["thickness"], pr["tau"]
    hh, wh, L = pr["half_height"], pr["half_width"], pr["reach"]
    heights = np.stack([np.full_like(y, t + tau),
                        tau + s * (hh + L - z), tau + s * (hh + L + z),
                        tau + s * (wh + L - y), tau + s * (wh + L + y)], 1)
    grads = np.array([[0, 0], [0, -s], [0, s], [-s, 0], [s, 0]], float)
    k = 0.0012
    hmin = heights.min(1, keepdims=True)
    w = np.exp(-(heights - hmin) / k)
    w /= w.sum(1, keepdims=True)
    h = hmin[:, 0] - k * np.log(np.exp(-(heights - hmin) / k).sum(1))
    g = w @ grads
    q = np.clip((h - tau) / t, 0.0, 1.0)
    g *= (6 * q * (1 - q))[:, None]
    n = np.stack([np.ones_like(y), -g[:, 0], -g[:, 1]], 1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    cut = face >= 5
    n[cut] = prim.normals[face[cut]]
    alb = np.tile(prim.albedo, (len(P), 1))
    alb[cut] *= 0.92
    out["albedo"][sel] = alb
    out["normal"][sel] = n
    out["region"][sel] = np.where(cut, 1, 0)


def _surfaces(scene: Scene, tex: _Textures, P, D, pid, face):
    m = len(D)
    out = dict(P=np.array(P), albedo=np.empty((m, 3)), normal=np.empty((m, 3)),
               region=np.zeros(m, np.int64), opening=np.full(m, -1))
    room = np.flatnonzero(pid < 0)
    if room.size and scene.style is not None:
        _styled_room(scene, tex, P[room], face[room], out, room)
    elif room.size:
        f = face[room]
        out["normal"][room] = _ROOM_NORMALS[f]
        pr = P[room]
        alb = np.empty((room.size, 3))
        fl = f == 0
        alb[fl] = tex.floor(pr[fl, 0], pr[fl, 1])
        ce = f == 1
        alb[ce] = ALBEDO["ceiling"]
        wl = f >= 2
        a = np.where(f[wl] < 4, pr[wl, 1], pr[wl, 0])
        alb[wl] = tex.room(a, pr[wl, 2], ALBEDO["room_wall"])
        out["albedo"][room] = alb
    order = np.argsort(pid.astype(np.int16), kind="stable")   # radix sort
    ps = pid[order]
    bounds = np.searchsorted(ps, np.arange(len(scene.primitives) + 1))
    for k, prim in enumerate(scene.primitives):
        sel = order[bounds[k]:bounds[k + 1]]
        if sel.size == 0:
            continue
        Pk, Dk, fk = P[sel], D[sel], face[sel]
        if isinstance(prim, Sphere):
            out["albedo"][sel] = prim.albedo
            out["normal"][sel] = (Pk - prim.center) / prim.radius
        elif prim.kind == "plate":
            _plate_surface(prim, Pk, Dk, fk, out, sel)
        elif prim.kind == "card":
            _card_surface(prim, Pk, Dk, fk, out, sel)
        elif prim.kind == "tape_tent":
            _tent_surface(prim, Pk, Dk, fk, out, sel)
        else:
            out["albedo"][sel] = prim.albedo
            out["normal"][sel] = prim.normals[fk]
    return out


def _recess_shadow(scene: Scene, pid, opening, P, light, idx):
    """For points inside a plate's openings: the light must come in through the
    opening (cross the front plane inside it), else the plate shadows them."""
    shadowed = np.zeros(idx.size, bool)
    ops = opening[idx]
    has = ops >= 0
    if not np.any(has):
        return shadowed
    for k in np.unique(pid[idx][has]):
        prim = scene.primitives[k]
        mk = has & (pid[idx] == k)
        r = prim.local.rotation.as_matrix()
        pl = (P[idx[mk]] - prim.local.xyz) @ r
        ll = (light - prim.local.xyz) @ r
        s = -pl[:, 0] / np.maximum(ll[0] - pl[:, 0], 1e-12)
        cross = pl + s[:, None] * (ll - pl)
        ok = np.zeros(mk.sum(), bool)
        for oi, op in enumerate(prim.params["openings"]):
            here = ops[mk] == oi
            ok |= here & _in_opening(op, cross[:, 1], cross[:, 2])
        ok &= ll[0] > pl[:, 0]
        shadowed[np.flatnonzero(mk)] = ~ok
    return shadowed


def _radiance(scene: Scene, geo: _Geometry, tex: _Textures, O, DT, pix=None):
    """Linear RGB radiance (3, M) and a surface key per ray (for anti-aliasing);
    ``pix``: the rays' pixel coordinates, for the room scenes' image-space culling."""
    m = DT.shape[1]
    t, face = _room_exit(scene.room, O, DT)
    pid = np.full(m, -1)
    if USE_KERNELS:
        _compiled_closest(scene, geo, O, DT, t, pid, face, pix)
    elif pix is not None and isinstance(geo, _RoomGeometry):
        geo.closest(O, DT, t, pid, face, pix=pix, camera=scene.camera,
                    cam_w=scene.camera_in_wall)
    else:
        geo.closest(O, DT, t, pid, face)
    PT = O[:, None] + t * DT
    s = _surfaces(scene, tex, PT.T, DT.T, pid, face)
    P = s["P"]
    nT = np.ascontiguousarray(s["normal"].T)
    albT = np.ascontiguousarray(s["albedo"].T)
    PsT = np.ascontiguousarray(P.T) + SHADOW_OFFSET * nT
    rad = albT * scene.render["ambient"]
    bits = np.zeros(m, np.int64)
    light_colour = (LIGHT_COLOUR if "light_colour" not in scene.render
                    else np.asarray(scene.render["light_colour"], float))
    for j, L in enumerate(scene.lights):
        VT = L[:, None] - PsT
        d2 = VT[0] ** 2 + VT[1] ** 2 + VT[2] ** 2
        dist = np.sqrt(d2)
        ndl = (nT[0] * VT[0] + nT[1] * VT[1] + nT[2] * VT[2]) / dist
        idx = np.flatnonzero(ndl > 0)
        occ = _compiled_occluded(geo, PsT[:, idx], L) if USE_KERNELS else \
            geo.occluded(PsT[:, idx], L, dist[idx])
        occ |= _recess_shadow(scene, pid, s["opening"], PsT.T, L, idx)
        lit = np.zeros(m, bool)
        lit[idx[~occ]] = True
        e = np.where(lit, ndl / d2, 0.0) * scene.light_power
        rad += albT * (e * light_colour[:, None])
        bits |= lit.astype(np.int64) << j
    key = ((((pid + 1) * 16 + face) * 16 + s["region"]) * 16 + bits)
    return rad, key, pid


_RAY_CACHE: dict = {}


def _optical_rays(camera, pixels=None):
    """Unit rays (3, M) in camera_optical_frame for all pixel centres (cached) or for
    the given pixels (M, 2)."""
    if pixels is not None:
        return np.ascontiguousarray(camera.rays(pixels).T)
    key = (camera.K.tobytes(), camera.dist.tobytes(), camera.width, camera.height)
    if key not in _RAY_CACHE:
        vv, uu = np.mgrid[0:camera.height, 0:camera.width]
        pix = np.stack([uu.ravel(), vv.ravel()], 1).astype(float)
        rays = np.ascontiguousarray(camera.rays(pix).T)
        rays.setflags(write=False)
        if len(_RAY_CACHE) > 4:
            _RAY_CACHE.clear()
        _RAY_CACHE[key] = rays
    return _RAY_CACHE[key]


def _rays_w(scene: Scene, pixels=None):
    """Camera centre (3,) and unit rays (3, M) in the wall frame."""
    cam = scene.camera_in_wall
    r = cam.rotation.as_matrix()
    ro = _optical_rays(scene.camera, pixels)
    DT = np.stack([r[a, 0] * ro[0] + r[a, 1] * ro[1] + r[a, 2] * ro[2] for a in range(3)])
    return np.array(cam.xyz), DT


def render_linear(scene: Scene, *, supersample: int | None = None):
    """Linear RGB radiance image (H, W, 3) before camera effects, and the index of the
    primitive seen at each pixel centre (-1 = the room: floor, walls, ceiling)."""
    cam = scene.camera
    h, w = cam.height, cam.width
    geo = _geometry(scene)
    tex = _Textures(scene.floor_seed)
    O, DT = _rays_w(scene)
    rad, key, pid = _radiance(scene, geo, tex, O, DT, pix="grid")
    ss = scene.render.get("supersample", 3) if supersample is None else supersample
    if ss > 1:
        k = key.reshape(h, w)
        flag = np.zeros((h, w), bool)
        dx = k[:, 1:] != k[:, :-1]
        dy = k[1:, :] != k[:-1, :]
        flag[:, 1:] |= dx
        flag[:, :-1] |= dx
        flag[1:, :] |= dy
        flag[:-1, :] |= dy
        fi = np.flatnonzero(flag.ravel())
        if fi.size:
            offs = (np.arange(ss) + 0.5) / ss - 0.5
            oy, ox = np.meshgrid(offs, offs, indexing="ij")
            pix = np.stack([fi % w, fi // w], 1).astype(float)
            sub = (pix[:, None, :] + np.stack([ox.ravel(), oy.ravel()], 1)[None]).reshape(-1, 2)
            _, DTs = _rays_w(scene, sub)
            rs, _, _ = _radiance(scene, geo, tex, O, DTs, pix=sub)
            rad[:, fi] = rs.reshape(3, fi.size, ss * ss).mean(2)
    return np.ascontiguousarray(rad.T).reshape(h, w, 3), pid.reshape(h, w)


def exposure(scene: Scene, rad: np.ndarray) -> float:
    """Auto-exposure: 1 unless the brightest 0.5 % of the image would clip, then
    scaled down so they sit just below white (a camera's highlight protection)."""
    if "exposure" in scene.render:
        return float(scene.render["exposure"])
    lum = rad.reshape(-1, 3) @ np.array([0.2126, 0.7152, 0.0722])
    k = int(0.995 * (lum.size - 1))
    p = float(np.partition(lum, k)[k])
    if "exposure_scale" in scene.render:     # rooms: over- and under-exposed frames
        return float(min(1.0, 0.92 / max(p, 1e-6)) * scene.render["exposure_scale"])
    return float(min(1.0, 0.92 / max(p, 1e-6)))


def _motion_blur(img: np.ndarray, length_px: float, angle_deg: float) -> np.ndarray:
    """A straight motion blur of ``length_px`` pixels at ``angle_deg`` (image x to y)."""
    n = int(np.ceil(length_px)) | 1
    size = n + 2
    ker = np.zeros((size, size), np.float32)
    c = size // 2
    a = np.radians(angle_deg)
    for s in np.linspace(-length_px / 2, length_px / 2, 8 * n):
        x, y = c + s * np.cos(a), c + s * np.sin(a)
        x0, y0 = int(np.floor(x)), int(np.floor(y))
        fx, fy = x - x0, y - y0
        for dx, dy, w in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)),
                          (0, 1, (1 - fx) * fy), (1, 1, fx * fy)):
            if 0 <= x0 + dx < size and 0 <= y0 + dy < size:
                ker[y0 + dy, x0 + dx] += w
    ker /= ker.sum()
    return cv2.filter2D(img, -1, ker, borderType=cv2.BORDER_REFLECT)


def _camera_effects(scene: Scene, rad: np.ndarray) -> np.ndarray:
    r = scene.render
    rng = np.random.default_rng(r["noise_seed"])
    cam = scene.camera
    h, w = cam.height, cam.width
    vv, uu = np.mgrid[0:h, 0:w]
    rr = ((uu - cam.K[0, 2]) ** 2 + (vv - cam.K[1, 2]) ** 2) / (cam.K[0, 2] ** 2
                                                                 + cam.K[1, 2] ** 2)
    img = rad * (exposure(scene, rad) * (1.0 - r["vignetting"] * rr))[..., None]
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), r["blur_sigma"],
                           borderType=cv2.BORDER_REFLECT)
    if r.get("motion_blur_px", 0.0) > 0.0:
        img = _motion_blur(img, r["motion_blur_px"], r["motion_blur_deg"])
    enc = 255.0 * np.clip(img, 0.0, 1.0) ** (1.0 / r["gamma"])
    enc = enc + rng.normal(0.0, r["noise_sigma"], enc.shape)
    u8 = np.clip(np.rint(enc), 0, 255).astype(np.uint8)
    bgr = np.ascontiguousarray(u8[..., ::-1])
    ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(r["jpeg_quality"])])
    if not ok:  # pragma: no cover - cv2 always encodes uint8 BGR
        raise RuntimeError("JPEG encoding failed")
    return cv2.imdecode(buf, cv2.IMREAD_COLOR)


# --- ground truth ---------------------------------------------------------------------
def _pose_dict(p: Pose) -> dict:
    return {"xyz": [float(v) for v in p.xyz], "quat_xyzw": [float(v) for v in p.quat_xyzw]}


def _edge_visibility(scene, geo, obj, samples=41):
    """Fraction of each model edge whose stretch of the real outline (the bevel, just
    inside the plate) is seen in the image and not hidden by something in front."""
    prim = obj["prim"]
    model = obj["model"]
    pr = prim.params
    t, b = pr["thickness"], pr["bevel"]
    pts = model.points
    cam_w = scene.camera_in_wall
    fr = []
    for i, j in model.edges:
        a = np.linspace(0.02, 0.98, samples)[:, None]
        q = pts[i] * (1 - a) + pts[j] * a
        inset = b / 2 + 2e-4
        q = q.copy()
        q[:, 0] = -t / 2
        q[:, 1] -= np.sign(q[:, 1]) * np.where(np.abs(q[:, 1]) >= pr["half_width"] - 1e-9,
                                               inset, 0.0)
        q[:, 2] -= np.sign(q[:, 2]) * np.where(np.abs(q[:, 2]) >= pr["half_height"] - 1e-9,
                                               inset, 0.0)
        qw = prim.local.apply(q)
        uv = scene.camera.project_points(cam_w.inverse().apply(qw))
        with np.errstate(invalid="ignore"):
            inside = np.all(np.isfinite(uv), 1) & (uv[:, 0] >= 0) & (uv[:, 1] >= 0) & \
                (uv[:, 0] <= scene.camera.width - 1) & (uv[:, 1] <= scene.camera.height - 1)
        O = np.array(cam_w.xyz)
        D = qw - O
        DT = np.ascontiguousarray((D / np.linalg.norm(D, axis=1, keepdims=True)).T)
        tt, ff = _room_exit(scene.room, O, DT)
        pid = np.full(len(D), -1)
        geo.closest(O, DT, tt, pid, ff)
        k = scene.primitives.index(prim)
        fr.append(float(np.mean(inside & (pid == k))))
    return fr


def _px_list(uv) -> list:
    """Pixel points as lists; a point behind the camera (NaN) as None (JSON has no NaN;
    room scenes have plates behind the camera)."""
    uv = np.asarray(uv, float)
    if np.all(np.isfinite(uv)):
        return uv.tolist()
    return [p.tolist() if np.all(np.isfinite(p)) else None for p in uv]


def _outline(scene, obj, optical_inv, pose, which):
    """Corners (top_left, top_right, bottom_right, bottom_left) of the plate's physical
    outline where it meets the wall (``outline``: full size, ``thickness`` behind the
    front face) or of its flat front face (``face``: inset by the bevel, x = 0)."""
    pr = obj["prim"].params
    wh, hh, t, b = pr["half_width"], pr["half_height"], pr["thickness"], pr["bevel"]
    if which == "outline":
        x, y, z = -t, wh, hh
    else:
        x, y, z = 0.0, wh - b, hh - b
    q = np.array([[x, -y, z], [x, y, z], [x, y, -z], [x, -y, -z]])
    return scene.camera.project(q, optical_inv.compose(pose)).tolist()


def ground_truth(scene: Scene, pid_image: np.ndarray | None = None) -> dict:
    """The exact ground truth of a scene (not measured from the image)."""
    cam = scene.camera
    optical_inv = scene.camera_pose.inverse()
    geo = _geometry(scene)
    gt = {
        "scenario": scene.scenario,
        "angle_deg": scene.angle_deg,
        "distance_m": scene.distance_m,
        "repeat": scene.repeat,
        "seed": scene.seed,
        "target": scene.target,
        "camera_pose": {"parent": "base_link", "child": "camera_optical_frame",
                        **_pose_dict(scene.camera_pose)},
        "joints": {k: float(v) for k, v in sorted(scene.joints.items())},
        "wall": {"frame": "base_link", **_pose_dict(scene.wall_pose)},
        "objects": [],
        "decoys": [],
    }
    if pid_image is None:
        _, pid_image = render_linear(scene, supersample=1)
    pid_flat = pid_image.ravel()
    O, DT = _rays_w(scene)
    for obj in scene.objects:
        pose = scene.wall_pose.compose(obj["pose_w"])
        corners = cam.project(obj["model"].points, optical_inv.compose(pose))
        k = scene.primitives.index(obj["prim"])
        m = DT.shape[1]
        alone = np.full(m, -1)
        geo.closest(O, DT, np.full(m, np.inf), alone, np.zeros(m, np.int64), only={k})
        n_alone = int(np.sum(alone == k))
        n_vis = int(np.sum(pid_flat == k))
        cam_xyz = scene.camera_in_wall.xyz
        gt["objects"].append({
            "entity": obj["entity"], "frame": "base_link", **_pose_dict(pose),
            "rpy": [float(v) for v in pose.rpy],
            "corners_px": _px_list(corners),
            "outline_corners_px": _px_list(_outline(scene, obj, optical_inv, pose, "outline")),
            "face_corners_px": _px_list(_outline(scene, obj, optical_inv, pose, "face")),
            "visible_fraction": n_vis / n_alone if n_alone else 0.0,
            "edges_visible_fraction": _edge_visibility(scene, geo, obj),
            "horizontal_distance_m": float(np.linalg.norm(cam_xyz[:2] - obj["pose_w"].xyz[:2])),
            "model": obj["model"].name,
        })
    # decoys are printed outlets unless they carry their own model (a scene may have
    # no outlet object at all: a bare wall)
    outlet_model = next((o["model"] for o in scene.objects if o["entity"] == "outlet"), None)
    for dc in scene.decoys:
        pose = scene.wall_pose.compose(dc["pose_w"])
        model = dc.get("model") or outlet_model or ObjectModel.load("outlet_cover")
        corners = cam.project(model.points, optical_inv.compose(pose))
        gt["decoys"].append({"kind": dc["kind"], "frame": "base_link", **_pose_dict(pose),
                             "corners_px": _px_list(corners)})
        if "entity" in dc:     # an extra object placed as a decoy (make_scene extra_objects)
            with warnings.catch_warnings():   # a plate lying flat (a power strip) is at
                warnings.simplefilter("ignore", UserWarning)   # pitch 90 deg: gimbal lock
                rpy = [float(v) for v in pose.rpy]
            gt["decoys"][-1].update(entity=dc["entity"], model=dc["model"].name, rpy=rpy)
    bb = next((i for i, p in enumerate(scene.primitives) if p.name == "baseboard"), None)
    gt["baseboard_visible"] = bool(bb is not None and np.sum(pid_flat == bb) >= 30)
    gt["render"] = {k: v for k, v in scene.render.items() if k != "noise_seed"}
    if scene.info is not None:
        _room_truth(scene, geo, gt)
    return gt


def _corner_radius(camera) -> float:
    """Largest normalised radius (tan of the angle off the axis) in the image."""
    c = np.array([[0, 0], [camera.width - 1, 0], [0, camera.height - 1],
                  [camera.width - 1, camera.height - 1]], float)
    d = camera.rays(c)
    return float(np.max(np.hypot(d[:, 0], d[:, 1]) / d[:, 2]))


def _reaches(scene, geo, pts_w, tol=0.005):
    """Of points (K, 3) in W: inside the image, and seen (nothing in front of them)."""
    cam_w = scene.camera_in_wall
    q = cam_w.inverse().apply(pts_w)
    uv = scene.camera.project_points(q)
    w, h = scene.camera.width, scene.camera.height
    with np.errstate(invalid="ignore", divide="ignore"):
        inside = np.all(np.isfinite(uv), 1) & (uv[:, 0] >= 0) & (uv[:, 1] >= 0) & \
            (uv[:, 0] <= w - 1) & (uv[:, 1] <= h - 1)
        # a distortion polynomial folds points far outside the view back into it:
        # keep only directions within the image corners' field of view
        r = np.hypot(q[:, 0], q[:, 1]) / q[:, 2]
    inside &= (q[:, 2] > 0) & (r <= _corner_radius(scene.camera) * 1.02)
    O = np.array(cam_w.xyz)
    D = pts_w - O
    dist = np.linalg.norm(D, axis=1)
    DT = np.ascontiguousarray((D / dist[:, None]).T)
    t, f = _room_exit(scene.room, O, DT)
    pid = np.full(len(D), -1)
    geo.closest(O, DT, t, pid, f)
    return uv, inside, inside & (t >= dist - tol), pid


def _room_truth(scene: Scene, geo, gt) -> None:
    """Ground truth of the room scenarios: every wall (pose, floor line and whether it is
    seen), what hides each object, which walls are in view; no ``wall`` without one."""
    info = scene.info
    # which room faces (or the prop wall) a coarse grid of pixels sees
    cam = scene.camera
    vv, uu = np.mgrid[2:cam.height:8, 2:cam.width:8]
    pix = np.stack([uu.ravel(), vv.ravel()], 1).astype(float)
    O, DT = _rays_w(scene, pix)
    t, face = _room_exit(scene.room, O, DT)
    pid = np.full(DT.shape[1], -1)
    geo.closest(O, DT, t, pid, face)
    seen_faces = set(np.unique(face[pid < 0]).tolist())
    prop = {i for i, p in enumerate(scene.primitives) if p.name == "wall"}
    face_of = {"main": 2, "back": 3, "left": 4, "right": 5}
    walls = []
    for w in info["walls"]:
        pose = scene.wall_pose.compose(w["pose_w"])
        lo, hi = w["extent"]
        s = np.linspace(lo, hi, 600)
        off = w["boundary_offset"] + 0.003
        pts = w["pose_w"].apply(np.c_[np.full(s.size, off), s, np.full(s.size, 0.002)])
        uv, inside, vis, _ = _reaches(scene, geo, pts)
        ends = w["pose_w"].apply(np.array([[0.0, lo, 0.0], [0.0, hi, 0.0]]))
        ends_b = scene.wall_pose.apply(ends)
        in_view = (face_of[w["name"]] in seen_faces and scene.style is not None) or \
            (w["name"] == "main" and bool(prop & set(np.unique(pid).tolist())))
        k = np.flatnonzero(vis)
        walls.append({
            "name": w["name"], "frame": "base_link", **_pose_dict(pose),
            "in_view": bool(in_view),
            "floor_line": {
                "points": [[float(v) for v in p] for p in ends_b],
                "boundary_offset_m": float(w["boundary_offset"]),
                "baseboard_height_m": float(w["baseboard_height"]),
                "in_image": bool(inside.any()),
                "visible": bool(vis.sum() >= 3),
                "visible_fraction": float(vis.sum() / inside.sum()) if inside.any() else 0.0,
                "image_px": [uv[k[0]].tolist(), uv[k[-1]].tolist()] if k.size >= 2 else None,
            }})
    gt["walls"] = walls
    main = next((w for w in walls if w["name"] == "main"), None)
    gt["wall_in_view"] = bool(main is not None and main["in_view"])
    gt["floor_line_visible"] = bool(main is not None and main["floor_line"]["visible"])
    if main is None:
        gt.pop("wall", None)        # a floor in a large room: no wall to report
    # what stands in front of each object (rays to a grid on its face)
    for obj, rec in zip(scene.objects, gt["objects"]):
        prim = obj["prim"]
        pr = prim.params
        yy, zz = np.meshgrid(np.linspace(-0.9, 0.9, 7) * (pr["half_width"] - pr["bevel"]),
                             np.linspace(-0.9, 0.9, 7) * (pr["half_height"] - pr["bevel"]))
        q = prim.local.apply(np.stack([np.full(yy.size, 1e-4), yy.ravel(), zz.ravel()], 1))
        _, inside, _, hit = _reaches(scene, geo, q)
        names = sorted({scene.primitives[i].group or scene.primitives[i].name
                        for i in np.unique(hit[inside & (hit >= 0)])} - {prim.group})
        rec["occluded_by"] = names
    gt["room"] = {k: v for k, v in info.items() if k not in ("walls",)}


def render_scene(scene: Scene) -> tuple[np.ndarray, dict]:
    """Render ``scene``: a 640 x 480 (camera size) BGR uint8 image after the JPEG round
    trip, and its exact ground truth (from the scene, not the image).

    Ground truth keys: ``scenario, angle_deg, distance_m, repeat, seed, target,
    camera_pose`` (``{parent: base_link, child: camera_optical_frame, xyz,
    quat_xyzw}``), ``joints``, ``wall`` (pose of the wall frame in base_link: origin on
    the wall's front plane at floor height below the outlet, X into the room, Z up),
    ``objects`` (per plate: ``entity, frame, xyz, quat_xyzw, rpy`` of the model frame,
    ``corners_px`` = the model's points projected, in model order; ``outline_corners_px``
    / ``face_corners_px`` of the physical outline on the wall and of the flat front
    face; ``visible_fraction`` of its pixels not hidden; ``edges_visible_fraction``
    per model edge; ``horizontal_distance_m`` from the camera; the outlet, the switch
    and any ``extra_objects`` of :func:`make_scene`), ``decoys`` (``kind`` card_wall /
    card_floor: pose of the printed outlet, its ``corners_px``; ``kind`` object: an
    extra object placed as a decoy, with ``entity``, ``model``, ``rpy`` and its model's
    ``corners_px``),
    ``baseboard_visible`` and ``render`` (blur, noise, exposure ...).
    :func:`write_dataset` adds ``image`` and ``camera_info`` paths.

    Room, wall-variant, no-wall and ``switch-high`` scenes add: ``walls`` (per room wall
    ``main`` / ``left`` / ``right`` / ``back``: ``name``, its wall frame's ``xyz,
    quat_xyzw`` in base_link, ``in_view``, ``floor_line`` = {``points``: the wall's
    foot (z = 0) at both ends of the wall, base_link; ``boundary_offset_m``: where the
    visible floor boundary lies in front of the wall plane (the baseboard's depth, or 0);
    ``baseboard_height_m`` (0: none); ``in_image``, ``visible`` (not hidden by
    furniture), ``visible_fraction``, ``image_px``: first and last visible pixel}),
    ``wall_in_view``, ``floor_line_visible`` (of the main wall, the one ``wall`` is),
    per object ``occluded_by`` (names of what stands in front of it), decoys of kind
    ``plate`` / ``power_strip`` / ``board_floor`` (with ``entity`` and ``model``) and
    ``room`` (``cover``, ``floor``, ``baseboard``, ``features``, ``occluders``). The
    no-wall scenes have no ``wall`` key, ``walls: []`` and no objects. Points behind the
    camera are ``null`` in the ``*_px`` lists."""
    rad, pid = render_linear(scene)
    image = _camera_effects(scene, rad)
    gt = ground_truth(scene, pid)
    gt["render"]["exposure"] = exposure(scene, rad)
    return image, gt
