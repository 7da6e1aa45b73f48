"""The floor as the camera sees it, for the wall detector (step 1 of
:mod:`bpcsp.detectors.wall`): the camera view (:class:`_View`: pinhole, camera pose,
floor lines to image points), the image band the floor within range can occupy
(:class:`_Band`: its gradient and smoothed intensity, sampled by remap), and the
geometry of floor lines (points, grids of samples along and across them, the wall pose
a floor line implies)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..features import order_statistics, sample_image
from ..geometry import Camera, Pose
from ._wall_params import WallParams

#: Camera.pinhole's nearest depth (points nearer or behind project to NaN); _View.project
#: inlines that projection and tests/test_wall_fast.py compares the two
_MIN_DEPTH = 1e-3


# --- geometry helpers ------------------------------------------------------------------
class _View:
    """Camera + pose in base_link: projection of base_link points (through
    :meth:`Camera.project_points`, distortion included), floor back-projection."""

    def __init__(self, camera: Camera, camera_in_base: Pose):
        self.camera = camera
        self.R = camera_in_base.rotation.as_matrix()      # optical -> base
        self.C = np.array(camera_in_base.xyz, float)
        self.c2 = self.C[:2]
        k = camera.K
        self._pinhole = None if camera.has_distortion else tuple(
            float(v) for v in (k[0, 0], k[0, 1], k[0, 2], k[1, 1], k[1, 2]))

    def to_cam(self, pts_base: np.ndarray) -> np.ndarray:
        return (pts_base - self.C) @ self.R

    def project(self, pts_base: np.ndarray) -> np.ndarray:
        """(..., 3) base_link points -> (..., 2) pixels, NaN behind the camera."""
        return self.project_cam(self.to_cam(pts_base))

    def project_cam(self, q: np.ndarray) -> np.ndarray:
        """(..., 3) camera-frame points -> (..., 2) pixels, NaN behind the camera (as
        :meth:`Camera.project_points`)."""
        if self._pinhole is None:
            return self.camera.project_points(q)
        # Camera.pinhole's arithmetic inline (the same values), without its input
        # checks and temporaries: this runs ~25 times per frame
        fx, skew, cx, fy, cy = self._pinhole
        z = q[..., 2]
        behind = z <= _MIN_DEPTH
        has_behind = bool(behind.any())
        if has_behind:
            z = np.where(behind, 1.0, z)
        uv = np.empty(q.shape[:-1] + (2,))
        u = fx * q[..., 0] / z
        if skew:
            u += skew * q[..., 1] / z
        uv[..., 0] = u + cx
        uv[..., 1] = fy * q[..., 1] / z + cy
        if has_behind:
            uv[behind] = np.nan
        return uv

    def rays_base(self, pixels: np.ndarray) -> np.ndarray:
        return self.camera.rays(pixels) @ self.R.T

    def floor_points(self, pixels: np.ndarray, max_range: float):
        """(..., 2) floor points (x, y) of pixels, and a validity mask (on the floor,
        in front of the camera, within ``max_range`` horizontally)."""
        r = self.rays_base(pixels)
        rz = r[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(rz < -1e-9, -self.C[2] / rz, np.nan)
        xy = self.c2 + t[..., None] * r[..., :2]
        ok = np.isfinite(t) & (np.hypot(xy[..., 0] - self.c2[0], xy[..., 1] - self.c2[1])
                               <= max_range)
        return xy, ok


def _line_points(view: _View, phi, rho, s, h=0.0) -> np.ndarray:
    """Points (..., 3) in base_link of the horizontal line at height ``h`` on the vertical
    plane whose floor line has normal angle ``phi`` (toward the camera) and distance
    ``rho`` from the camera's foot; ``s`` runs along it (Y of the wall frame).  All
    arguments broadcast."""
    c, sn = np.cos(phi), np.sin(phi)
    x = view.c2[0] - rho * c - s * sn
    y = view.c2[1] - rho * sn + s * c
    # (np.broadcast's shape is np.broadcast_shapes' without its Python-level
    # temporaries: this runs ~50 times a frame)
    out = np.empty(np.broadcast(x, y, h).shape + (3,))
    out[..., 0], out[..., 1], out[..., 2] = x, y, h
    return out


#: Sense through the compiled kernels of :mod:`bpcsp.detectors._wall_kernels` (the same
#: values as the numpy code beside each call, which is their reference in the tests)
USE_KERNELS = True


def _kernels():
    """The compiled kernels (a module: numba is imported on the first frame, not with
    bpcsp), or None when the numpy reference is wanted."""
    if not USE_KERNELS:
        return None
    if not _KERNELS:
        # (imported once: an import statement costs ~1 us a call, and this runs
        # ~100 times a frame)
        from . import _wall_kernels
        _KERNELS.append(_wall_kernels)
    return _KERNELS[0]


_KERNELS: list = []


#: columns of a compiled remap map (cv2.remap's maps stay below SHRT_MAX columns)
_REMAP_COLS = 16384


class _Band:
    """The image rows where the floor within range (and a baseboard on it) can appear:
    the Sobel gradient of the smoothed intensity (gray levels per pixel) as one
    2-channel image (int16 fixed point for 8-bit input), so one remap samples both
    components, and the smoothed intensity beside it (only the step-edge test samples
    it)."""

    def __init__(self, gray: np.ndarray, y0: int, y1: int, sigma: float):
        self.y0, self.y1 = y0, y1
        self.gray = gray[y0:y1]
        self.smoothed = None
        g = self.gray
        if sigma > 0:
            # 8-bit blur (fixed point, 4x less memory traffic than float); the Sobel of
            # it in float keeps the sub-gray-level slopes the ridge fit needs
            g = cv2.GaussianBlur(g, (0, 0), sigma) if g.dtype == np.uint8 else \
                cv2.GaussianBlur(g.astype(np.float32), (0, 0), sigma)
        kern = _kernels() if g.dtype == np.uint8 and min(g.shape) >= 2 else None
        self.kern = kern
        if kern is not None:
            # the branch below: OpenCV's Sobel, then one compiled pass for the shifts,
            # the interleaving and the subsample (the same values)
            gx, gy = cv2.spatialGradient(g)
            # the smoothed band and its Sobel, for the floor evidence's gradient
            # (_wall_evidence.FloorGradient reads its rows away from the band's edges)
            self.smoothed = (g, gx, gy)
            self.img, self.inten, gx, gy = kern.interleave_band(g, gx, gy)
            self.scale = np.array([1 / 128, 1 / 128], np.float32)
            self.iscale = np.float32(1 / 64)
        elif g.dtype == np.uint8:
            # one int16 pass for both Sobel derivatives (8x gray levels per pixel): a
            # 2-channel int16 image, half the bytes of float32, sampled (bilinear) by one
            # remap
            gx, gy = cv2.spatialGradient(g)
            self.smoothed = (g, gx, gy)
            # stored x16 (and the intensity x64: both below 2^15) so that remap's
            # rounding of the interpolated value costs at most 1/256 gray level;
            # shifted straight into the interleaved image (no temporaries, no merge)
            self.img = np.empty(g.shape + (2,), np.int16)
            np.left_shift(gx, 4, out=self.img[..., 0])
            np.left_shift(gy, 4, out=self.img[..., 1])
            self.inten = np.left_shift(g, 6, dtype=np.int16)
            self.scale = np.array([1 / 128, 1 / 128], np.float32)
            self.iscale = np.float32(1 / 64)
            gx = gx[::4, ::4].astype(np.float32) * 0.125
            gy = gy[::4, ::4].astype(np.float32) * 0.125
        else:
            self.kern = None
            gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
            gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
            self.img = cv2.merge([gx, gy])
            self.inten = g
            self.scale = self.iscale = None
            gx, gy = gx[::4, ::4].copy(), gy[::4, ::4].copy()
        # robust noise level: median gradient magnitude on a 1/16 subsample
        mag = cv2.magnitude(gx, gy)
        # the sensor's own share: in plain regions (a wall) the magnitude of Gaussian
        # noise is Rayleigh, whose median is 2.5x its 10th percentile
        p10, p50 = _percentiles(mag, (10, 50))
        self.noise, self.sensor = p50, 2.5 * p10

    def _remap(self, img: np.ndarray, xy: np.ndarray) -> np.ndarray:
        n = int(np.prod(np.shape(xy)[:-1]))
        if not 0 < n < 32767:
            return sample_image(img, xy, offset=(0.0, float(self.y0)))
        # sample_image's remap with the map as one row, without its copies
        q = np.array(xy, np.float32).reshape(1, n, 2)
        q[..., 1] -= np.float32(self.y0)
        return cv2.remap(img, q, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=0).reshape(np.shape(xy)[:-1] + img.shape[2:])

    def sample(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) [gx, gy] at full-image pixels ``xy`` (..., 2); 0 outside."""
        if self.kern is not None:
            shape = np.shape(xy)
            flat = np.ascontiguousarray(np.reshape(xy, (-1, 2)), dtype=float)
            return self.kern.remap_grad(self.img, self.y0, self.scale[0],
                                        flat).reshape(shape)
        v = self._remap(self.img, xy)
        return v * self.scale if self.scale is not None else v

    def intensity(self, xy: np.ndarray) -> np.ndarray:
        """(...) smoothed intensity at full-image pixels ``xy`` (..., 2); 0 outside."""
        v = self._remap(self.inten, xy)
        return v * self.iscale if self.iscale is not None else v

    def aligned(self, xy: np.ndarray, nrm: np.ndarray):
        """Signed gradient along ``nrm`` (..., 2) at ``xy`` (..., 2) and |gradient|."""
        g = self.sample(xy)
        gx, gy = g[..., 0], g[..., 1]
        return gx * nrm[..., 0] + gy * nrm[..., 1], np.sqrt(gx * gx + gy * gy)

    def across_grid(self, uv: np.ndarray, nrm: np.ndarray, offs: np.ndarray):
        """:meth:`across` at the grid ``uv[:, None] + offs[None, :, None] * nrm[:, None]``
        (a line search's samples, offsets ``offs`` along each point's normal): a (N, K)
        and g (N, K, 2)."""
        if self.kern is not None:
            # compiled map, cv2.remap, compiled reduction (the same values)
            nrm = np.ascontiguousarray(nrm, dtype=float)
            m = self.kern.grid_map(np.ascontiguousarray(uv, dtype=float), nrm,
                                   np.ascontiguousarray(offs, dtype=float), self.y0,
                                   _REMAP_COLS)
            return self.kern.across_from(self._remap_int(m), nrm, len(offs), self.scale[0])
        pts = uv[:, None, :] + offs[None, :, None] * nrm[:, None, :]
        return self.across(pts, nrm[:, None, :])

    def _remap_int(self, m: np.ndarray) -> np.ndarray:
        """cv2.remap of the int16 gradient image at a compiled map (rows, cols, 2)."""
        return cv2.remap(self.img, m, None, cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def aligned_grid(self, uv: np.ndarray, nrm: np.ndarray):
        """:meth:`aligned` of samples uv (H, S, 2) with one normal per column nrm (S, 2)."""
        if self.kern is None:
            return self.aligned(uv, nrm)
        m = self.kern.points_map(np.ascontiguousarray(uv.reshape(-1, 2), dtype=float),
                                 self.y0, _REMAP_COLS)
        return self.kern.aligned_from(self._remap_int(m), np.ascontiguousarray(nrm, dtype=float),
                                      uv.shape[0], self.scale[0])

    def across(self, xy: np.ndarray, nrm: np.ndarray):
        """The signed gradient of :meth:`aligned` and the samples (..., 2) it came from,
        for callers that need the magnitude at a few of the points only
        (:func:`_magnitude_at`)."""
        g = self.sample(xy)
        return g[..., 0] * nrm[..., 0] + g[..., 1] * nrm[..., 1], g


def _percentiles(a: np.ndarray, qs) -> list:
    """``np.percentile(a, qs)`` (the linear method, the same values) from
    single-kth partitions (:func:`bpcsp.features.order_statistics`), without
    percentile's overhead."""
    a = a.ravel()
    n = a.size
    vs = [(n - 1) * (q / 100) for q in qs]
    # the order statistics by single-kth partitions (numpy's with several kth is ~10x
    # slower; the same values)
    need = sorted({int(v) for v in vs} | {min(int(v) + 1, n - 1) for v in vs})
    part = dict(zip(need, order_statistics(a, need)))
    out = []
    for v in vs:
        i = int(v)
        t = v - i
        lo, hi = part[i], part[min(i + 1, n - 1)]
        d = float(hi - lo)                    # in the input's precision, as numpy's lerp
        out.append(float(hi) - d * (1 - t) if t >= 0.5 else float(lo) + d * t)
    return out


#: A frame whose camera pose is within these of a cached cold frame's (and whose
#: camera and params are the same) reuses its band rows, which depend on nothing else
#: (bpcsp.search's POSE_REUSE_M / POSE_REUSE_QUAT; 0.1 mm moves the band's edges by
#: well under a pixel, and the band has a 20 px margin)
_POSE_REUSE_M = 1e-4
_POSE_REUSE_QUAT = 1e-5
#: entries (camera key, xyz, quat, params, rows), most recent first: a batch from a few
#: tripod positions (or a bench cycling over its frames) keeps every pose's rows
_ROWS_CACHE: list = []
_ROWS_CACHE_SIZE = 16


def _magnitude_at(g: np.ndarray, rows, cols) -> np.ndarray:
    """|gradient| of :meth:`_Band.aligned` at samples ``g[rows, cols]`` only."""
    gx, gy = g[rows, cols, 0], g[rows, cols, 1]
    return np.sqrt(gx * gx + gy * gy)


def _band_rows_cached(view: _View, camera_in_base: Pose, p: "WallParams"):
    """(:func:`_band_rows`, whether it came from the pose cache).  An entry keeps the
    pose it was computed for (a hit does not move it), so a slowly drifting pose cannot
    walk away from it; a different camera, params or pose recomputes (least recently
    used entry dropped past ``_ROWS_CACHE_SIZE``)."""
    cam = view.camera
    key = (cam.width, cam.height, cam.K.tobytes(), np.asarray(cam.dist, float).tobytes(),
           getattr(cam, "distortion_model", None))
    xyz = np.asarray(camera_in_base.xyz, float)
    q = np.asarray(camera_in_base.quat_xyzw, float)
    q = -q if q[3] < 0 else q
    pk = _rows_params(p)
    for i, (key0, xyz0, q0, p0, rows0) in enumerate(_ROWS_CACHE):
        if key0 == key and p0 == pk and \
                float(np.abs(xyz - xyz0).max()) <= _POSE_REUSE_M \
                and float(np.abs(q - q0).max()) <= _POSE_REUSE_QUAT:
            if i:
                _ROWS_CACHE.insert(0, _ROWS_CACHE.pop(i))
            return rows0, True
    rows = _band_rows(view, p)
    _ROWS_CACHE.insert(0, (key, xyz, q, pk, rows))
    del _ROWS_CACHE[_ROWS_CACHE_SIZE:]
    return rows, False


def _rows_params(p: "WallParams") -> tuple:
    """The parameters :func:`_band_rows` reads (the cache's key: a vote's
    ``near_relaxed`` must not evict the frame's entry)."""
    return (p.max_range, p.max_baseboard_height, p.search_px)


def _band_rows(view: _View, p: "WallParams"):
    """(y0, y1) image rows that can show the floor within ``max_range`` or a baseboard
    on it, or None when no floor is in view."""
    cam = view.camera
    step = 16.0
    gx, gy = np.meshgrid(np.arange(0.0, cam.width + step - 1, step).clip(0, cam.width - 1),
                         np.arange(0.0, cam.height + step - 1, step).clip(0, cam.height - 1))
    xy, ok = view.floor_points(np.stack([gx, gy], -1), p.max_range)
    if not ok.any():
        return None
    rows = gy[ok]
    # the top of a baseboard (plus headroom) above the floor points seen
    up = view.project(np.concatenate([xy[ok], np.full((int(ok.sum()), 1),
                                                      p.max_baseboard_height + 0.05)], 1))
    with np.errstate(invalid="ignore"):
        top = np.nanmin(np.r_[up[:, 1], rows.min()])
    margin = 4 * p.search_px + 8
    y0 = int(np.clip(np.floor(min(top, rows.min() - step) - margin), 0, cam.height - 1))
    y1 = int(np.clip(np.ceil(rows.max() + step + margin), y0 + 1, cam.height))
    return y0, y1


def _minor_axis(cov) -> np.ndarray:
    """Unit eigenvector of the smaller eigenvalue of a symmetric 2x2 matrix (closed
    form: the normal of a total-least-squares line)."""
    a, b, c = float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])
    th = 0.5 * np.arctan2(2.0 * b, a - c)            # the major axis
    return np.array([-np.sin(th), np.cos(th)])


def _wrap(a: float) -> float:
    """Angle ``a`` wrapped to (-pi, pi] (Python floats: the scalar hot paths)."""
    return math.atan2(math.sin(a), math.cos(a))


def _line_samples(view: _View, phi, rho, h, max_range: float, step_px: float,
                  s_range=None, n_coarse: int = 240):
    """Samples ~``step_px`` image pixels apart along the longest visible stretch (inside
    the image, in front of the camera, within ``max_range``) of each line (phi[i],
    rho[i]) at height h, all lines at once: (s (N,), line id (N,)).

    Each line is projected at ``n_coarse`` points over ``s_range`` (default ±max_range);
    the longest run of visible ones is resampled uniformly in image arc length (one
    ``np.interp`` over all lines, their arcs offset apart)."""
    cam = view.camera
    phi = np.atleast_1d(np.asarray(phi, float))
    rho = np.atleast_1d(np.asarray(rho, float))
    C = len(phi)
    t = np.linspace(0.0, 1.0, n_coarse)
    if s_range is None:
        s = np.broadcast_to(-max_range + 2 * max_range * t, (C, n_coarse))
    else:
        lo, hi = (np.atleast_1d(np.asarray(v, float)) for v in s_range)
        s = lo[:, None] + (hi - lo)[:, None] * t[None, :]
    pts = _line_points(view, phi[:, None], rho[:, None], s, h)
    uv = view.project(pts)
    horiz = np.hypot(pts[..., 0] - view.c2[0], pts[..., 1] - view.c2[1])
    with np.errstate(invalid="ignore"):
        ok = (np.isfinite(uv[..., 0]) & (uv[..., 0] >= 1) & (uv[..., 0] <= cam.width - 2)
              & (uv[..., 1] >= 1) & (uv[..., 1] <= cam.height - 2)
              & (horiz <= max_range + 1e-9))
    if ok.all() and C == 1:
        # one line, every coarse point visible (the refinement's lines): the general
        # path below with its offsets all 0, without its bookkeeping (the same values)
        arc = np.zeros(n_coarse)
        np.cumsum(np.hypot(*np.diff(uv[0], axis=0).T), out=arc[1:])
        total = float(arc[-1])
        if total < 2 * step_px:
            return np.zeros(0), np.zeros(0, int)
        m = int(np.floor(total / step_px - 1e-9) + 1)
        return np.interp(np.arange(m) * step_px, arc, s[0]), np.zeros(m, int)
    if ok.all():
        inb = ok            # every coarse point visible: one run per line
    else:
        # the longest run of visible coarse points per line (the first of equal ones)
        starts = ok.copy()
        starts[:, 1:] &= ~ok[:, :-1]
        run_id = np.cumsum(starts, axis=1) * ok
        rows = np.repeat(np.arange(C), n_coarse)
        lengths = np.bincount(rows * (n_coarse + 1) + run_id.ravel(),
                              minlength=C * (n_coarse + 1)).reshape(C, n_coarse + 1)
        lengths[:, 0] = 0
        best = np.argmax(lengths, 1)
        inb = (run_id == best[:, None]) & ok & (lengths[np.arange(C), best] >= 2)[:, None]
    seg = np.hypot(*(np.diff(uv, axis=1).transpose(2, 0, 1)))
    seg = np.where(inb[:, 1:] & inb[:, :-1], seg, 0.0)
    arc = np.concatenate([np.zeros((C, 1)), np.cumsum(seg, 1)], 1)
    total = arc[:, -1]
    m = np.where(total >= 2 * step_px, np.floor(total / step_px - 1e-9) + 1, 0).astype(int)
    if m.sum() == 0:
        return np.zeros(0), np.zeros(0, int)
    big = float(total.max()) + 10.0 * step_px + 1.0
    off = np.arange(C) * big
    xp = (arc + off[:, None])[inb]
    fp = s[inb]
    ids = np.repeat(np.arange(C), m)
    k = np.arange(m.sum()) - np.repeat(np.cumsum(m) - m, m)
    # the arc at a stretch's first point is that stretch's start
    first_arc = np.where(inb, arc, np.inf).min(1)
    return np.interp(first_arc[ids] + k * step_px + off[ids], xp, fp), ids


def _line_grid(view: _View, phi, rho, h, max_range: float, step_px: float, n_coarse: int,
               s_range=None):
    """:func:`_line_samples` of the lines and :func:`_image_of` of their samples, the
    finite ones only: (s, line ids, pixels (N, 2), image normals (N, 2)); one compiled
    pass for a pinhole camera (the same values to rounding)."""
    kern = _kernels()
    phi = np.atleast_1d(np.asarray(phi, float))
    rho = np.atleast_1d(np.asarray(rho, float))
    if kern is not None and view._pinhole is not None:
        if s_range is None:
            lo, hi = np.full(len(phi), -max_range), np.full(len(phi), float(max_range))
        else:
            lo, hi = (np.ascontiguousarray(np.broadcast_to(np.asarray(v, float), phi.shape))
                      for v in s_range)
        cam = view.camera
        return kern.line_grid(view.C, np.ascontiguousarray(view.R), np.array(view._pinhole),
                              _MIN_DEPTH, float(cam.width), float(cam.height), np.cos(phi),
                              np.sin(phi), rho, float(h), lo, hi, int(n_coarse),
                              float(max_range), float(step_px), 1e-3)
    s, ids = _line_samples(view, phi, rho, h, max_range, step_px, n_coarse=n_coarse,
                           s_range=s_range)
    if s.size == 0:
        return s, ids, np.zeros((0, 2)), np.zeros((0, 2))
    uv, nrm = _image_of(view, phi[ids], rho[ids], s, h)
    good = np.isfinite(uv).all(1)
    return s[good], ids[good], uv[good], nrm[good]


def _image_of(view: _View, phi, rho, s, h):
    """Pixels (N, 2) of the line points and unit image normals (N, 2) (left of the
    direction of increasing s); points behind the camera give NaN."""
    ds = 1e-3
    both = _line_points(view, phi, rho, np.array([s, s + ds]), h)     # (np.stack's array)
    uv2 = view.project(both)
    uv, d = uv2[0], uv2[1] - uv2[0]
    d = d / np.maximum(np.hypot(d[..., 0], d[..., 1]), 1e-12)[..., None]
    nrm = np.empty(d.shape, d.dtype)            # (np.stack's values, written in place)
    nrm[..., 0], nrm[..., 1] = -d[..., 1], d[..., 0]
    return uv, nrm


def _line_normalized(view, phi, rho, h, s0, s1) -> np.ndarray:
    """Unit-normal homogeneous line (3,) on the normalised image plane of the line
    (phi, rho, h), through the images of its points at s0 and s1."""
    n0, n1 = np.cos(phi), np.sin(phi)
    bx, by = view.c2[0] - rho * n0, view.c2[1] - rho * n1
    pts = np.array([[bx - s0 * n1, by + s0 * n0, h], [bx - s1 * n1, by + s1 * n0, h]])
    q = (pts - view.C) @ view.R
    a0, a1 = q[0, 0] / q[0, 2], q[0, 1] / q[0, 2]
    b0, b1 = q[1, 0] / q[1, 2], q[1, 1] / q[1, 2]
    line = np.array([a1 - b1, b0 - a0, a0 * b1 - a1 * b0])
    return line / max(np.hypot(line[0], line[1]), 1e-15)


def _floor_line_of(view, line) -> tuple[float, float] | None:
    """(phi, rho) of the floor line seen as the normalised image line ``line`` (3,): the
    plane through the camera centre and the line meets the floor in it."""
    N = view.R @ np.asarray(line, float)            # plane normal in base_link
    nxy = float(np.hypot(N[0], N[1]))
    if nxy < 1e-12:
        return None
    n2 = N[:2] / nxy
    rho = -N[2] * view.C[2] / nxy
    if rho < 0:
        n2, rho = -n2, -rho
    return float(np.arctan2(n2[1], n2[0])), float(rho)


def _undistort(camera: Camera, px: np.ndarray) -> np.ndarray:
    r = camera.rays(px)
    return r[:, :2] / r[:, 2:3]


def _wall_pose(view, phi, rho, depth, s0, s1):
    """(pose, distance) of the wall whose floor line is (phi, rho), moved back by
    ``depth``; the origin below where the optical axis meets the plane, clamped."""
    n = np.array([np.cos(phi), np.sin(phi)])
    u = np.array([-n[1], n[0]])
    dist = rho + depth
    axis = view.R[:, 2]
    denom = float(n @ axis[:2])
    if denom < -1e-9:
        hit = view.c2 + (dist / -denom) * axis[:2]
        s_org = float(np.clip((hit - (view.c2 - dist * n)) @ u, s0, s1))
    else:
        s_org = 0.5 * (s0 + s1)
    origin = np.append(view.c2 - dist * n + s_org * u, 0.0)
    # Pose.from_euler(origin, yaw=yaw)'s quaternion, built directly (the same values;
    # scipy's Euler conversion costs ~0.3 ms and this runs once per hypothesis)
    half = 0.5 * math.atan2(n[1], n[0])
    return Pose(origin, [0.0, 0.0, math.sin(half), math.cos(half)]), float(dist)


def _plane_floor_line(view: _View, plane: Pose):
    """(phi, rho, n) of the floor line under the vertical plane through ``plane`` whose
    normal is its X axis (normal angle toward the camera, distance from the camera's
    foot, the unit normal in the floor), or None when that axis is not horizontal."""
    R = plane.rotation.as_matrix()
    if np.linalg.norm(R[:2, 0]) < 1e-6 or not np.all(np.isfinite(plane.xyz)):
        return None
    n = R[:2, 0] / np.linalg.norm(R[:2, 0])
    rho = float(n @ (view.c2 - np.asarray(plane.xyz[:2], float)))
    if rho < 0:
        n, rho = -n, -rho
    return float(np.arctan2(n[1], n[0])), rho, n


def _image_offsets(view, c, rs):
    """Image positions (px along the line's image normal) of the floor lines parallel to
    candidate c at distances ``rs``, at the middle of c's seen extent."""
    b = c["bottom"]
    sm = 0.5 * (b["s0"] + b["s1"])
    uv = view.project(_line_points(view, c["phi"], np.asarray(rs, float), sm, 0.0))
    _, nrm = _image_of(view, c["phi"], c["rho"], np.array([sm]), 0.0)
    return uv @ nrm[0]
