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

import cv2
import numpy as np

from ..geometry import Pose
from ._scene import ALBEDO, Polyhedron, Scene, Sphere

__all__ = ["render_scene", "ground_truth", "render_linear"]

EPS = 1e-7
SHADOW_OFFSET = 1e-4          # metres along the normal, against self-shadowing acne

# room faces: 0 floor, 1 ceiling, 2 back (x = x0), 3 front (x = x1), 4 y0 side, 5 y1 side
_ROOM_NORMALS = np.array([[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0],
                          [0, -1, 0]], float)


# --- intersection ------------------------------------------------------------------
def _dot(a, b):
    return np.einsum("ij,ij->i", a, b) if a.ndim == 2 else b @ a


def _poly_hit(prim: Polyhedron, O, D, seg=False):
    """Entry distance (inf on a miss) and the entered face for rays O + t D."""
    den = D @ prim.normals.T
    num = prim.offsets - O @ prim.normals.T
    with np.errstate(divide="ignore", invalid="ignore"):
        tk = num / den
    t_in = np.where(den < 0, tk, -np.inf)
    face = t_in.argmax(1)
    t_in = np.take_along_axis(t_in, face[:, None], 1)[:, 0]
    t_out = np.where(den > 0, tk, np.inf).min(1)
    par_out = ((den == 0) & (np.broadcast_to(num, den.shape) < 0)).any(1)
    hit = (t_in <= t_out) & ~par_out & (t_in > EPS)
    if seg:
        hit &= t_in < 1.0
    return np.where(hit, t_in, np.inf), face


def _sphere_hit(s: Sphere, O, D, seg=False):
    oc = O - s.center
    a = np.einsum("ij,ij->i", D, D)
    b = _dot(oc, D) if oc.ndim == 2 else D @ oc
    c = (np.einsum("ij,ij->i", oc, oc) if oc.ndim == 2 else oc @ oc) - s.radius ** 2
    disc = b * b - a * c
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    hit = (disc >= 0) & (t > EPS)
    if seg:
        hit &= t < 1.0
    return np.where(hit, t, np.inf), np.zeros(len(D), int)


def _hit(prim, O, D, seg=False):
    return _sphere_hit(prim, O, D, seg) if isinstance(prim, Sphere) else \
        _poly_hit(prim, O, D, seg)


def _cone_cull(W, dist, origin, c, r):
    """Of rays from ``origin`` along unit ``W`` reaching as far as ``dist``: those that
    may pass within ``r`` of ``c`` (a cone test, one dot product per ray)."""
    oc = c - origin
    lc = float(np.linalg.norm(oc))
    if lc <= r:
        return np.ones(len(W), bool)
    cos_min = np.sqrt(1.0 - (r / lc) ** 2)
    ok = W @ (oc / lc) >= cos_min - 1e-9
    if dist is not None:
        ok &= dist >= lc - r
    return ok


def _plane_cull(prim, origin, points=None, D=None):
    """Rays that cannot hit ``prim`` because they start outside one of its planes and
    stay outside it: segments from ``points`` to ``origin`` with both ends outside, or
    rays from ``origin`` along ``D`` moving away from a plane ``origin`` is outside of."""
    side = prim.normals @ origin - prim.offsets
    miss = None
    for k in np.flatnonzero(side > 0):
        n, d = prim.normals[k], prim.offsets[k]
        m = (points @ n > d) if points is not None else (D @ n >= 0)
        miss = m if miss is None else (miss | m)
    return miss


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
            self.groups.append((c, r, members))

    def closest(self, O, D, t, pid, face, only=None):
        """Rays from the common origin ``O (3,)`` along unit ``D``: update (t, pid,
        face) in place with closer hits."""
        for c, r, members in self.groups:
            if only is not None:
                members = [k for k in members if k in only]
                if not members:
                    continue
            idx = np.flatnonzero(_cone_cull(D, None, O, c, r))
            for k in members:
                if idx.size == 0:
                    break
                prim = self.prims[k]
                sub = idx
                if len(members) > 1:
                    sub = idx[_cone_cull(D[idx], None, O, prim.center, prim.radius)]
                if isinstance(prim, Polyhedron) and sub.size:
                    miss = _plane_cull(prim, O, D=D[sub])
                    if miss is not None:
                        sub = sub[~miss]
                if sub.size == 0:
                    continue
                tk, fk = _hit(prim, O, D[sub])
                better = tk < t[sub]
                s2 = sub[better]
                t[s2], pid[s2], face[s2] = tk[better], k, fk[better]

    def occluded(self, P, L):
        """Segments from the points ``P (M, 3)`` to the light ``L (3,)`` blocked by a
        shadow-casting primitive."""
        occ = np.zeros(len(P), bool)
        V = P - L
        dist = np.sqrt(np.einsum("ij,ij->i", V, V))
        W = V / dist[:, None]
        for c, r, members in self.groups:
            members = [k for k in members if self.prims[k].shadow]
            if not members:
                continue
            idx = np.flatnonzero(~occ & _cone_cull(W, dist, L, c, r))
            for k in members:
                if idx.size == 0:
                    break
                prim = self.prims[k]
                sub = idx
                if len(members) > 1:
                    sub = idx[_cone_cull(W[idx], dist[idx], L, prim.center, prim.radius)]
                if isinstance(prim, Polyhedron) and sub.size:
                    miss = _plane_cull(prim, L, points=P[sub])
                    if miss is not None:
                        sub = sub[~miss]
                if sub.size == 0:
                    continue
                tk, _ = _hit(prim, P[sub], L - P[sub], seg=True)
                occ[sub[np.isfinite(tk)]] = True
                idx = idx[~occ[idx]]
        return occ


def _room_exit(room, O, D):
    lo = np.array([r[0] for r in room])
    hi = np.array([r[1] for r in room])
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(D > 0, (hi - O) / D, np.where(D < 0, (lo - O) / D, np.inf))
    axis = t.argmin(1)
    tmin = np.take_along_axis(t, axis[:, None], 1)[:, 0]
    neg = np.take_along_axis(D, axis[:, None], 1)[:, 0] < 0
    face = np.choose(axis, [np.where(neg, 2, 3), np.where(neg, 4, 5), np.where(neg, 0, 1)])
    return tmin, face


# --- textures ------------------------------------------------------------------------
class _ValueNoise:
    """Smooth value noise on a periodic lattice (deterministic per generator)."""

    def __init__(self, rng, n=256):
        self.n = n
        self.grid = rng.random((n, n))

    def __call__(self, x, y):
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
        a = prim.albedo * (0.85 if op["shape"] == "duplex" else 0.35)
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


def _surfaces(scene: Scene, tex: _Textures, O, D, t, pid, face):
    m = len(D)
    P = O + t[:, None] * D
    out = dict(P=P.copy(), albedo=np.empty((m, 3)), normal=np.empty((m, 3)),
               region=np.zeros(m, np.int64), opening=np.full(m, -1))
    room = np.flatnonzero(pid < 0)
    if room.size:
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
    order = np.argsort(pid, kind="stable")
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


def _radiance(scene: Scene, geo: _Geometry, tex: _Textures, O, D):
    """Linear RGB radiance and a surface key per ray (for the anti-aliasing test)."""
    m = len(D)
    t, face = _room_exit(scene.room, O, D)
    pid = np.full(m, -1)
    geo.closest(O, D, t, pid, face)
    s = _surfaces(scene, tex, O, D, t, pid, face)
    P, n, alb = s["P"], s["normal"], s["albedo"]
    amb = scene.render["ambient"]
    rad = alb * amb
    bits = np.zeros(m, np.int64)
    Ps = P + SHADOW_OFFSET * n
    for j, L in enumerate(scene.lights):
        V = L - Ps
        d2 = np.einsum("ij,ij->i", V, V)
        ndl = np.einsum("ij,ij->i", n, V) / np.sqrt(d2)
        idx = np.flatnonzero(ndl > 0)
        occ = geo.occluded(Ps[idx], L)
        occ |= _recess_shadow(scene, pid, s["opening"], Ps, L, idx)
        lit = idx[~occ]
        e = scene.light_power * ndl[lit] / d2[lit]
        rad[lit] += alb[lit] * e[:, None] * scene_light_colour(scene)[None, :]
        bits[lit] |= 1 << j
    key = ((((pid + 1) * 16 + face) * 16 + s["region"]) * 16 + bits)
    return rad, key, pid, t


def scene_light_colour(scene: Scene) -> np.ndarray:
    from ._scene import LIGHT_COLOUR
    return LIGHT_COLOUR


def _rays_w(scene: Scene, pixels):
    cam = scene.camera_in_wall
    d = scene.camera.rays(pixels) @ cam.rotation.as_matrix().T
    return np.array(cam.xyz), d


def render_linear(scene: Scene, *, supersample: int | None = None):
    """Linear radiance image (H, W, 3) RGB before camera effects, and the per-pixel
    primitive index of the pixel centre (-1 = room)."""
    cam = scene.camera
    h, w = cam.height, cam.width
    vv, uu = np.mgrid[0:h, 0:w]
    pix = np.stack([uu.ravel(), vv.ravel()], 1).astype(float)
    geo = _Geometry(scene.primitives)
    tex = _Textures(scene.floor_seed)
    O, D = _rays_w(scene, pix)
    rad, key, pid, _ = _radiance(scene, geo, tex, O, D)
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
            sub = (pix[fi][:, None, :] + np.stack([ox.ravel(), oy.ravel()], 1)[None]).reshape(-1, 2)
            _, Ds = _rays_w(scene, sub)
            rs, _, _, _ = _radiance(scene, geo, tex, O, Ds)
            rad[fi] = rs.reshape(fi.size, ss * ss, 3).mean(1)
    return rad.reshape(h, w, 3), pid.reshape(h, w)


def _camera_effects(scene: Scene, rad: np.ndarray) -> np.ndarray:
    r = scene.render
    rng = np.random.default_rng(r["noise_seed"])
    cam = scene.camera
    h, w = cam.height, cam.width
    vv, uu = np.mgrid[0:h, 0:w]
    rr = ((uu - cam.K[0, 2]) ** 2 + (vv - cam.K[1, 2]) ** 2) / (cam.K[0, 2] ** 2
                                                                 + cam.K[1, 2] ** 2)
    img = rad * (scene.render.get("exposure", 1.0) * (1.0 - r["vignetting"] * rr))[..., None]
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), r["blur_sigma"],
                           borderType=cv2.BORDER_REFLECT)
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
        D /= np.linalg.norm(D, axis=1, keepdims=True)
        tt, ff = _room_exit(scene.room, O, D)
        pid = np.full(len(D), -1)
        geo.closest(O, D, tt, pid, ff)
        k = scene.primitives.index(prim)
        fr.append(float(np.mean(inside & (pid == k))))
    return fr


def ground_truth(scene: Scene, pid_image: np.ndarray | None = None) -> dict:
    """The exact ground truth of a scene (not measured from the image)."""
    cam = scene.camera
    optical_inv = scene.camera_pose.inverse()
    geo = _Geometry(scene.primitives)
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
    h, w = cam.height, cam.width
    vv, uu = np.mgrid[0:h, 0:w]
    pix = np.stack([uu.ravel(), vv.ravel()], 1).astype(float)
    O, D = _rays_w(scene, pix)
    for obj in scene.objects:
        pose = scene.wall_pose.compose(obj["pose_w"])
        corners = cam.project(obj["model"].points, optical_inv.compose(pose))
        k = scene.primitives.index(obj["prim"])
        tt, ff = _room_exit(scene.room, O, D)
        alone = np.full(len(D), -1)
        geo.closest(O, D, tt, alone, ff, only={k})
        n_alone = int(np.sum(alone == k))
        n_vis = int(np.sum(pid_flat == k))
        cam_xyz = scene.camera_in_wall.xyz
        gt["objects"].append({
            "entity": obj["entity"], "frame": "base_link", **_pose_dict(pose),
            "rpy": [float(v) for v in pose.rpy],
            "corners_px": corners.tolist(),
            "visible_fraction": n_vis / n_alone if n_alone else 0.0,
            "edges_visible_fraction": _edge_visibility(scene, geo, obj),
            "horizontal_distance_m": float(np.linalg.norm(cam_xyz[:2] - obj["pose_w"].xyz[:2])),
            "model": obj["model"].name,
        })
    outlet_model = next(o["model"] for o in scene.objects if o["entity"] == "outlet")
    for dc in scene.decoys:
        pose = scene.wall_pose.compose(dc["pose_w"])
        corners = cam.project(outlet_model.points, optical_inv.compose(pose))
        gt["decoys"].append({"kind": dc["kind"], "frame": "base_link", **_pose_dict(pose),
                             "corners_px": corners.tolist()})
    bb = next(i for i, p in enumerate(scene.primitives) if p.name == "baseboard")
    gt["baseboard_visible"] = bool(np.sum(pid_flat == bb) >= 30)
    gt["render"] = {k: v for k, v in scene.render.items() if k != "noise_seed"}
    return gt


def render_scene(scene: Scene) -> tuple[np.ndarray, dict]:
    """Render ``scene``: a 640 x 480 (camera size) BGR uint8 image after the JPEG round
    trip, and its ground-truth dict (paths are filled in by :func:`write_dataset`)."""
    rad, pid = render_linear(scene)
    image = _camera_effects(scene, rad)
    return image, ground_truth(scene, pid)
