"""Wall detection from one image and the known floor (DESIGN.md §5, "Search").

The floor is base_link's z = 0 plane and the camera pose in base_link is known, so
every image point below the horizon back-projects to one floor point, and an image
line below the horizon maps to a line on the floor.  A wall standing on the floor
meets it in such a line; a baseboard along the wall's foot makes that line visible
and adds a second one, its top edge, which is a horizontal line at an unknown height
h on the same vertical plane.  The detector is prime/sense applied to lines:

1. **Candidates.**  Long oriented edges (:func:`~bpcsp.features.extract_oriented_edges`,
   Canny thresholds set from the image's own gradient noise) whose endpoints lie on the
   floor within ``max_range`` are grouped into collinear image lines; each group
   back-projects to a candidate floor line.  Its normal is oriented toward the camera
   (a wall faces the robot that sees it) and lines that pass within ``min_distance`` of
   the camera's foot (vertical edges back-project to such radial lines) are dropped.
2. **Primed line search (bottom).**  The candidate floor line is projected into the
   image at 2 px steps over all of its visible length and sensed in the image
   gradient: at each sample the strongest gradient across the line (within
   ``search_px``, one consistent sign) counts as support when it is above the noise
   threshold and aligned with the line's normal.  Supported samples separated by
   gaps of at most ``gap_px`` (balls, cable, shadows) form runs; the longest run is the
   seen extent of the wall's foot.  It must be a step edge (the intensity differs
   across it), not a thin seam or grout line.
3. **Verification (top edge).**  Over that extent, horizontal lines at every height h
   in [``min_baseboard_height``, ``max_baseboard_height``] on the candidate's vertical
   plane are primed (h in steps of at most 1 mm and 1 px) and sensed the same way; a
   sample votes for h where the gradient across that line is a ridge (not the flank
   of the bottom edge), and the best height must win at least ``min_top_fraction`` of
   the extent.  A line without a parallel edge at a baseboard's height above it on the
   same vertical plane (a floor seam, a shadow, a far room wall without trim) is
   rejected.  Of the verified candidates the one with most support wins.
4. **Refinement.**  Sub-pixel ridge points (parabolic peak of the aligned gradient
   along the line normal) are collected along the whole bottom line, taking at each
   sample the peak nearest the floor among those of one blurred edge structure (the
   floor–baseboard boundary, not the brighter chamfer that blurs into it when the
   baseboard is seen edge-on), and the wall's floor line (normal angle, distance) is
   fitted to them by robust (soft-L1, iteratively reweighted Gauss–Newton) least
   squares of the point-to-line distances on the undistorted image plane; the
   baseboard height is then fitted to the top edge's ridge points.  Two rounds.
   (``fit_top_edge=True`` fits both lines jointly: they share a vanishing point; see
   :class:`WallParams` for why it is off.)

Which edge is measured
    The floor–baseboard boundary, i.e. the bottom of the baseboard's *front face*.  The
    wall plane lies ``baseboard_depth`` behind it (default 15 mm; real baseboards
    protrude 10–20 mm, so the default costs at most ±5 mm of distance on an unknown
    one).  Set ``baseboard_depth=0`` for a wall without trim (then a parallel edge at a
    baseboard's height is still required unless ``require_top_edge=False``).

Wall frame (DESIGN.md §2)
    X is the wall normal pointing into the room (toward the camera), Z up, Y = Z × X;
    the origin lies on the wall's front plane at floor height.  Its position *along* the
    wall is a convention, not a measurement: it is the point of the floor–wall line
    below where the camera's optical axis meets the wall plane, clamped to the seen
    extent of the baseboard (the middle of the extent when the axis does not meet the
    plane in front of the camera).  Compare walls by their plane only (yaw and the
    distance of the plane from the camera), e.g. with :func:`wall_errors`.

``python -m bpcsp.wall --measure DIR`` runs the detector on a data set written by
:func:`bpcsp.synth.write_dataset` and prints the fraction of images (with a visible
baseboard) whose wall plane is within 2 cm and 1°.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError
from ..features import extract_oriented_edges, to_gray
from ..geometry import Camera, Pose
from ..io import wall_record

__all__ = ["WallParams", "WallResult", "detect_wall", "wall_errors", "measure", "main"]


@dataclass(frozen=True)
class WallParams:
    """Parameters of :func:`detect_wall`; SI units (metres, radians unless ``_deg``).

    Attributes
    ----------
    baseboard_depth : float
        How far the baseboard's front face stands in front of the wall plane (0.015 m;
        real baseboards 0.010–0.020 m).  The detector measures the floor line of the
        front face and moves the plane back by this much.
    min_baseboard_height, max_baseboard_height : float
        Range of the baseboard's top edge above the floor searched in verification
        (0.04–0.20 m; common trim is 2.5–7 in, 6–18 cm).
    require_top_edge : bool
        Reject floor lines without a verified top edge (default True).  Without it a
        floor seam or a shadow line passes as a wall.
    max_range : float
        Floor points farther than this from the camera (horizontally) are ignored (6 m):
        beyond it a pixel spans several centimetres of floor.
    min_distance : float
        A floor line must pass at least this far from the camera's foot (0.05 m);
        vertical 3-D edges back-project to lines through the foot.
    min_edge_px : float
        Shortest oriented edge that seeds a candidate (15 px).
    collinear_px, collinear_deg : float
        Edges within this distance (px) of a seed's image line and this angle are one
        candidate line (2 px, 3°).
    max_candidates : int
        Candidate lines sensed, longest first (16).
    max_verify : int
        Candidates with the best-supported bottom lines that get the top-edge
        verification (6).
    blur_sigma : float
        Gaussian pre-blur (px) before the Sobel gradient (1.0).
    min_gradient : float
        Absolute floor of the support threshold, gray levels per pixel (1.0).
    noise_factor : float
        The support threshold is this many times the image's median gradient magnitude,
        a robust noise level (5.0), but at least ``min_gradient``.
    canny_noise_factor : float
        Canny's high threshold for the candidate edges is this many times the median
        gradient magnitude (8.0; the low threshold a third of it), at least
        ``min_gradient``: thresholds follow the image's exposure and noise.
    alignment_deg : float
        A supporting gradient points within this angle of the line normal (30°).
    search_px : float
        Half-width of the across-line search in the primed line search (3 px); the
        first refinement round reaches twice as far to the floor side.
    gap_px : float
        Gaps in the support along a line up to this long are bridged (30 px: a
        tracking ball, a cable, a chair leg).
    min_run_px : float
        Shortest supported run of the bottom line (60 px).
    min_run_m : float
        Shortest supported run of the bottom line on the floor (0.25 m).
    min_bottom_fraction : float
        Fraction of the run's samples that must support it (0.6).
    min_step_ratio : float
        The bottom line must be a step edge: the mean intensity 3–5 px either side of it
        differs by at least this many times its peak gradient (1.0 px; a blurred step
        gives ~3.5, a thin seam or grout line ~0).
    min_top_fraction : float
        Fraction of the extent that must support the best top-edge height (0.5).
    min_separation_px : float
        A hypothesised top edge closer than this to the bottom line in the image cannot
        be told from it and gets no vote (2.5 px).
    floor_peak_ratio : float
        In refinement the bottom line takes, at each sample, the gradient peak nearest the
        floor among those at least this fraction of the strongest one in the search
        window (0.4): the floor–baseboard boundary, not the chamfer above it.
    floor_valley_ratio : float
        ... provided the profile between it and the strongest peak stays above this
        fraction of the strongest (0.25): one blurred edge structure, not a separate
        seam or shadow on the floor in front of the baseboard.
    height_step : float
        Height step of the top-edge vote (0.001 m).
    refine_search_px : float
        Half-width of the across-line ridge search in refinement (2 px).
    loss_scale_px : float
        Scale of the robust (soft-L1) loss of the line fit (0.5 px).
    refine_iterations : int
        Ridge-collection / fit rounds (2).
    fit_top_edge : bool
        Fit the plane to the bottom and top lines jointly (they share a vanishing
        point).  Off by default: the top edge is a composite of chamfer, cap and caulk
        lines whose mix changes along the wall, and on the synthesized protocol it
        biased the yaw (median 0.04° joint vs 0.01° bottom-only); the top edge still
        verifies the wall and gives the height.
    merge_px : float
        When the baseboard's face is narrower than this in the image (5 px) its bottom
        and top edges blur together; the result says so (``details["merged"]``) and
        ``distance_sigma`` includes half the bottom/top ambiguity.
    """

    baseboard_depth: float = 0.015
    min_baseboard_height: float = 0.04
    max_baseboard_height: float = 0.20
    require_top_edge: bool = True
    max_range: float = 6.0
    min_distance: float = 0.05
    min_edge_px: float = 15.0
    collinear_px: float = 2.0
    collinear_deg: float = 3.0
    max_candidates: int = 16
    max_verify: int = 6
    blur_sigma: float = 1.0
    min_gradient: float = 1.0
    noise_factor: float = 5.0
    canny_noise_factor: float = 8.0
    alignment_deg: float = 30.0
    search_px: float = 3.0
    gap_px: float = 30.0
    min_run_px: float = 60.0
    min_run_m: float = 0.25
    min_bottom_fraction: float = 0.6
    min_step_ratio: float = 1.0
    min_top_fraction: float = 0.5
    min_separation_px: float = 2.5
    floor_peak_ratio: float = 0.4
    floor_valley_ratio: float = 0.25
    height_step: float = 0.001
    refine_search_px: float = 2.0
    loss_scale_px: float = 0.5
    refine_iterations: int = 2
    fit_top_edge: bool = False
    merge_px: float = 5.0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("require_top_edge", "fit_top_edge"):
                if not isinstance(v, bool):
                    raise InputError(f"expected true or false, got {v!r}", field=f.name)
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                    or not np.isfinite(v):
                raise InputError(f"expected a number, got {v!r}", field=f.name)
            if v < 0 or (v == 0 and f.name not in ("baseboard_depth", "blur_sigma",
                                                   "min_gradient", "min_distance")):
                raise InputError(f"expected a positive number, got {v!r}", field=f.name)
        if self.min_baseboard_height >= self.max_baseboard_height:
            raise InputError("min_baseboard_height must be below max_baseboard_height",
                             field="min_baseboard_height")
        for name in ("min_bottom_fraction", "min_top_fraction"):
            if getattr(self, name) > 1:
                raise InputError(f"expected a fraction in [0, 1], got {getattr(self, name)!r}",
                                 field=name)


@dataclass(frozen=True, eq=False)
class WallResult:
    """Outcome of :func:`detect_wall`; falsy (``pose is None``) with a ``reason``.

    Attributes
    ----------
    pose : Pose or None
        The wall frame in base_link (X the normal toward the camera, Z up, origin on
        the wall plane at floor height, see the module notes for its place along Y).
    score : float
        Mean support of the bottom and top lines over the seen extent, in [0, 1].
    reason : str
        Why no wall was found (empty on success).
    distance : float
        Horizontal distance from the camera centre to the wall plane, metres.
    baseboard_height : float
        Estimated height of the baseboard's top edge above the floor, metres (assumes
        the edge lies on the front face's plane).
    bottom_line_px, top_line_px : (2, 2) ndarray
        Endpoints (pixels) of the measured floor–baseboard line and top edge over the
        seen extent.
    extent_base : (2, 3) ndarray
        The two ends of the seen part of the wall's floor line, in base_link.
    yaw_sigma, distance_sigma : float
        One-sigma uncertainties of yaw (rad) and distance (m) from the fit.
    rms_px : float
        RMS residual of the ridge points used by the fit (robust inliers).
    n_points : int
        Ridge points used (bottom + top).
    n_candidates : int
        Candidate lines that were sensed.
    timing_ms : float
    """

    pose: Pose | None
    score: float = 0.0
    reason: str = ""
    distance: float = float("nan")
    baseboard_height: float = float("nan")
    bottom_line_px: np.ndarray | None = None
    top_line_px: np.ndarray | None = None
    extent_base: np.ndarray | None = None
    yaw_sigma: float = float("nan")
    distance_sigma: float = float("nan")
    rms_px: float = float("nan")
    n_points: int = 0
    n_candidates: int = 0
    timing_ms: float = 0.0
    details: dict = field(default_factory=dict, repr=False)

    def __bool__(self) -> bool:
        return self.pose is not None

    @property
    def pose_base(self) -> Pose | None:
        """The wall pose in base_link (what :meth:`SceneGraph.bind` reads)."""
        return self.pose

    @property
    def yaw(self) -> float:
        """Yaw of the wall frame in base_link, radians (NaN when not found)."""
        return float(self.pose.euler[0]) if self.pose is not None else float("nan")

    @property
    def normal(self) -> np.ndarray:
        """Unit wall normal in base_link, pointing into the room (toward the camera)."""
        if self.pose is None:
            return np.full(3, np.nan)
        return self.pose.rotation.as_matrix()[:, 0]

    def bind(self, graph, entity: str = "wall") -> None:
        """Bind the detected wall into a :class:`~bpcsp.constraints.SceneGraph`."""
        if self.pose is None:
            raise InputError(f"no wall to bind: {self.reason}", field="WallResult")
        graph.bind(entity, self.pose)

    def to_dict(self) -> dict:
        """The detection record (:func:`bpcsp.io.wall_record`: entity ``wall``, its floor
        line in ``corners_px``) plus the fit's diagnostics; ``found: false`` and the
        ``reason`` when no wall was found."""
        if self.pose is None:
            return {"entity": "wall", "found": False, "reason": self.reason,
                    "timing_ms": self.timing_ms}
        return {**wall_record(self), "found": True,
                "baseboard_height_m": float(self.baseboard_height),
                "top_line_px": np.asarray(self.top_line_px).tolist(),
                "yaw_sigma_deg": float(np.degrees(self.yaw_sigma)),
                "distance_sigma_m": float(self.distance_sigma),
                "rms_px": float(self.rms_px), "merged_edges": bool(self.details.get("merged", False)),
                "timing_ms": float(self.timing_ms)}


# --- geometry helpers ------------------------------------------------------------------
class _View:
    """Camera + pose in base_link: projection of base_link points, floor back-projection."""

    def __init__(self, camera: Camera, camera_in_base: Pose):
        self.camera = camera
        self.R = camera_in_base.rotation.as_matrix()      # optical -> base
        self.C = np.array(camera_in_base.xyz, float)
        self.c2 = self.C[:2]

    def to_cam(self, pts_base: np.ndarray) -> np.ndarray:
        return (pts_base - self.C) @ self.R

    def project(self, pts_base: np.ndarray) -> np.ndarray:
        """(..., 3) base_link points -> (..., 2) pixels, NaN behind the camera."""
        q = self.to_cam(pts_base)
        if self.camera.has_distortion:
            return self.camera.project_points(q)
        K = self.camera.K
        z = q[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            zi = np.where(z > 1e-3, 1.0 / z, np.nan)
        x, y = q[..., 0] * zi, q[..., 1] * zi
        return np.stack([K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2]], -1)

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
        ok = np.isfinite(t) & (np.hypot(*(xy - self.c2).T.reshape(2, -1)).reshape(t.shape)
                               <= max_range)
        return xy, ok


def _line_points(view: _View, phi: float, rho: float, s, h=0.0) -> np.ndarray:
    """Points (..., 3) in base_link of the horizontal line at height ``h`` on the vertical
    plane whose floor line has normal angle ``phi`` (toward the camera) and distance
    ``rho`` from the camera's foot; ``s`` runs along it (Y of the wall frame)."""
    n = np.array([np.cos(phi), np.sin(phi)])
    u = np.array([-n[1], n[0]])
    s = np.asarray(s, float)
    h = np.asarray(h, float)
    base = view.c2 - rho * n
    xy = base + s[..., None] * u
    z = np.broadcast_to(h, np.broadcast_shapes(s.shape, h.shape))
    xy = np.broadcast_to(xy, z.shape + (2,))
    return np.concatenate([xy, z[..., None]], -1)


def _sample(img: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bilinear samples of a float32 image at pixels ``xy`` (..., 2); 0 outside.

    ``cv2.remap`` (1/32 px interpolation grid) on a padded (rows, 1024) map, since
    remap takes maps of fewer than 32767 columns."""
    shape = xy.shape[:-1]
    flat = np.asarray(xy, np.float32).reshape(-1, 2)
    n = len(flat)
    cols = 1024
    rows = max(1, -(-n // cols))
    m = np.full((rows * cols, 2), -10.0, np.float32)
    m[:n] = flat
    out = cv2.remap(img, m.reshape(rows, cols, 2), None, cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return out.reshape(-1)[:n].reshape(shape)


class _Gradient:
    """Sobel gradient (gray levels per pixel) and the smoothed intensity, one image."""

    def __init__(self, gray: np.ndarray, sigma: float):
        f = gray.astype(np.float32)
        if sigma > 0:
            f = cv2.GaussianBlur(f, (0, 0), sigma)
        # scale=1/8 inside Sobel (a power of two: the same values as dividing after)
        gx = cv2.Sobel(f, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
        gy = cv2.Sobel(f, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
        self.gx, self.gy, self.f = gx, gy, f
        # robust noise level: median gradient magnitude on a 1/16 subsample
        self.noise = float(np.median(np.hypot(gx[::4, ::4], gy[::4, ::4])))

    def aligned(self, xy: np.ndarray, nrm: np.ndarray):
        """Signed gradient along ``nrm`` (..., 2) at ``xy`` (..., 2), and |gradient|."""
        gx, gy = _sample(self.gx, xy), _sample(self.gy, xy)
        return gx * nrm[..., 0] + gy * nrm[..., 1], np.hypot(gx, gy)

    def intensity(self, xy: np.ndarray) -> np.ndarray:
        return _sample(self.f, xy)


def _visible_samples(view: _View, phi: float, rho: float, h: float, max_range: float,
                     step_px: float = 1.0, s_range=None, n_coarse: int = 1500):
    """Sample the line (phi, rho, h) at ~``step_px`` image steps over its longest visible
    stretch (inside the image, in front of the camera, within ``max_range`` of it).

    Returns (s (S,), pixels (S, 2), unit image normals (S, 2)) or None."""
    cam = view.camera
    if s_range is None:
        s_range = (-max_range, max_range)
    s = np.linspace(s_range[0], s_range[1], n_coarse)
    pts = _line_points(view, phi, rho, s, h)
    uv = view.project(pts)
    horiz = np.hypot(*(pts[:, :2] - view.c2).T)
    with np.errstate(invalid="ignore"):
        ok = (np.isfinite(uv[:, 0]) & np.isfinite(uv[:, 1]) & (uv[:, 0] >= 1)
              & (uv[:, 0] <= cam.width - 2) & (uv[:, 1] >= 1) & (uv[:, 1] <= cam.height - 2)
              & (horiz <= max_range))
    if ok.sum() < 2:
        return None
    # longest run of valid coarse samples (the first of equal ones)
    idx = np.flatnonzero(ok)
    bounds = np.r_[0, np.flatnonzero(np.diff(idx) > 1) + 1, len(idx)]
    longest = int(np.argmax(np.diff(bounds)))
    run = idx[bounds[longest]:bounds[longest + 1]]
    s_run, uv_run = s[run], uv[run]
    seg = np.hypot(*np.diff(uv_run, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    if arc[-1] < 2 * step_px:
        return None
    a = np.arange(0.0, arc[-1], step_px)
    s_new = np.interp(a, arc, s_run)
    pts = _line_points(view, phi, rho, s_new, h)
    uv = view.project(pts)
    d = np.gradient(uv, axis=0)
    d /= np.maximum(np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]), 1e-12)[:, None]
    nrm = np.stack([-d[:, 1], d[:, 0]], 1)
    good = np.isfinite(uv[:, 0]) & np.isfinite(uv[:, 1])
    return s_new[good], uv[good], nrm[good]


def _longest_run(sup: np.ndarray, gap: int):
    """(start, end) indices (inclusive) of the run of ``sup`` with most True samples when
    gaps of up to ``gap`` samples are bridged; None if nothing is supported."""
    idx = np.flatnonzero(sup)
    if idx.size == 0:
        return None
    splits = np.flatnonzero(np.diff(idx) > gap + 1) + 1
    groups = np.split(idx, splits)
    best = max(groups, key=len)
    return int(best[0]), int(best[-1])


def _across_peaks(grad: _Gradient, uv: np.ndarray, nrm: np.ndarray, half: float,
                  step: float = 0.25):
    """Aligned gradient across a line: for each sample the signed profile along its normal
    within ±``half`` px.  Returns (offsets (K,), aligned (S, K), magnitude (S, K))."""
    offs = np.arange(-half, half + 1e-9, step)
    pts = uv[:, None, :] + offs[None, :, None] * nrm[:, None, :]
    a, m = grad.aligned(pts, np.broadcast_to(nrm[:, None, :], pts.shape))
    return offs, a, m


# --- the detector ----------------------------------------------------------------------
def _fail(reason: str, t0: float, n_candidates: int = 0, **details) -> WallResult:
    return WallResult(None, reason=reason, n_candidates=n_candidates,
                      timing_ms=(time.perf_counter() - t0) * 1e3, details=details)


def _candidates(edges, view: _View, p: WallParams):
    """Candidate floor lines (phi, rho, image support px) from collinear edge groups."""
    if len(edges) == 0:
        return []
    L = edges.lengths_px
    keep = L >= p.min_edge_px
    p1, p2, L = edges.p1[keep], edges.p2[keep], L[keep]
    if len(p1) == 0:
        return []
    f1, ok1 = view.floor_points(p1, p.max_range)
    f2, ok2 = view.floor_points(p2, p.max_range)
    ok = ok1 & ok2
    p1, p2, L, f1, f2 = p1[ok], p2[ok], L[ok], f1[ok], f2[ok]
    if len(p1) == 0:
        return []
    d = p2 - p1
    u = d / np.maximum(L, 1e-9)[:, None]
    ang = np.mod(np.arctan2(d[:, 1], d[:, 0]), np.pi)
    order = np.argsort(-L)
    used = np.zeros(len(p1), bool)
    cos_tol = np.cos(np.radians(p.collinear_deg))
    cands = []
    for i in order:
        if used[i]:
            continue
        # members: both endpoints near the seed's image line, similar angle
        nrm = np.array([-u[i, 1], u[i, 0]])
        ref = p1[i]
        for _ in range(2):
            e1 = (p1 - ref) @ nrm
            e2 = (p2 - ref) @ nrm
            da = np.abs(ang - ang[i])
            da = np.minimum(da, np.pi - da)
            mem = (np.abs(e1) <= p.collinear_px) & (np.abs(e2) <= p.collinear_px) & \
                (np.cos(da) >= cos_tol) & ~used
            mem[i] = True
            # refit the image line through the members' endpoints (length-weighted TLS)
            q = np.concatenate([p1[mem], p2[mem]])
            w = np.concatenate([L[mem], L[mem]])
            c = (w[:, None] * q).sum(0) / w.sum()
            cov = np.einsum("n,ni,nj->ij", w, q - c, q - c)
            nrm = np.linalg.eigh(cov)[1][:, 0]
            ref = c
        used |= mem
        support = float(L[mem].sum())
        # floor line through the members' floor points (TLS)
        fq = np.concatenate([f1[mem], f2[mem]])
        fw = np.concatenate([L[mem], L[mem]])
        fc = (fw[:, None] * fq).sum(0) / fw.sum()
        fcov = np.einsum("n,ni,nj->ij", fw, fq - fc, fq - fc)
        _, fvec = np.linalg.eigh(fcov)
        n2 = fvec[:, 0]
        rho = float(n2 @ (view.c2 - fc))
        if rho < 0:
            n2, rho = -n2, -rho
        if rho < p.min_distance:
            continue
        cands.append((float(np.arctan2(n2[1], n2[0])), rho, support))
    cands.sort(key=lambda c: -c[2])
    out = []
    for c in cands:      # drop near-duplicates (the two contours of one edge)
        if any(abs(np.angle(np.exp(1j * (c[0] - o[0])))) < np.radians(0.5)
               and abs(c[1] - o[1]) < 0.005 for o in out):
            continue
        out.append(c)
        if len(out) == p.max_candidates:
            break
    return out


def _sense_bottom(view, grad, thr, phi, rho, p: WallParams):
    """Primed line search of one floor line over its whole visible length.

    Returns a dict (gradient ``sign``, supported run ``s0``..``s1`` along the line,
    ``n_sup`` supported length in px, ``frac`` of the run, ``step_ratio``) or None."""
    step = 2.0                                            # px between samples
    smp = _visible_samples(view, phi, rho, 0.0, p.max_range, step_px=step, n_coarse=800)
    if smp is None:
        return None
    s, uv, nrm = smp
    offs, a, m = _across_peaks(grad, uv, nrm, p.search_px, step=1.0)
    cos_al = np.cos(np.radians(p.alignment_deg))
    rows = np.arange(len(a))
    best = None
    for sign in (1.0, -1.0):
        v = sign * a
        k = np.argmax(v, axis=1)
        val = v[rows, k]
        sup = (val >= thr) & (val >= cos_al * m[rows, k])
        run = _longest_run(sup, int(round(p.gap_px / step)))
        if run is None:
            continue
        i0, i1 = run
        n_sup = float(step * sup[i0:i1 + 1].sum())            # supported length, px
        if best is None or n_sup > best["n_sup"]:
            best = dict(sign=sign, i0=i0, i1=i1, n_sup=n_sup, k=k, val=val, sup=sup,
                        frac=n_sup / (step * (i1 - i0 + 1)), s0=float(s[i0]),
                        s1=float(s[i1]), run_px=float(step * (i1 - i0 + 1)))
    if best is None:
        return None
    # a step edge (floor | baseboard) and not a thin line (a seam, a grout line, a
    # cable): the mean intensity differs across it by several times its gradient
    i0, i1, k, sup = best["i0"], best["i1"], best["k"], best["sup"]
    idx = np.flatnonzero(sup[i0:i1 + 1]) + i0
    centre = uv[idx] + offs[k[idx], None] * nrm[idx]
    band = np.array([3.0, 4.0, 5.0])
    side = centre[:, None, :] + band[None, :, None] * nrm[idx, None, :]
    other = centre[:, None, :] - band[None, :, None] * nrm[idx, None, :]
    step = grad.intensity(side).mean(1) - grad.intensity(other).mean(1)
    best["step_ratio"] = float(abs(np.median(step)) / max(np.median(best["val"][idx]), 1e-9))
    for key in ("k", "val", "sup"):
        del best[key]
    return best


def _sense_top(view, grad, thr, phi, rho, s0, s1, p: WallParams):
    """Vote over baseboard heights on the extent [s0, s1] of the floor line (phi, rho).

    Each of up to 60 samples along the extent votes for the heights h at which the
    image has a ridge of the gradient across the hypothesised top line (within 1 px, one
    sign): a local maximum along h, not the flank of the bottom edge or of another
    blurred edge.  Heights whose line lies closer than ``min_separation_px`` to the
    bottom line in the image cannot be told from it and get no vote.  The height with
    the largest fraction of votes wins; ``ok`` when it reaches ``min_top_fraction``.
    Returns a dict (``h, ok, frac, sign, eligible``) or None if the line cannot be
    primed."""
    n_s = int(np.clip(abs(s1 - s0) / 0.01, 30, 60))
    s = np.linspace(s0, s1, n_s)
    h_hi = p.max_baseboard_height
    # step in h so that the line moves <= 1 px per step where it moves fastest
    probe = view.project(_line_points(view, phi, rho, s, np.array([[0.5 * h_hi],
                                                                    [0.5 * h_hi + 1e-3]])))
    d = np.gradient(probe[0], axis=0)
    d /= np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    nrm_mid = np.stack([-d[:, 1], d[:, 0]], -1)
    rate = np.abs(np.sum((probe[1] - probe[0]) * nrm_mid, -1)) / 1e-3        # px per metre
    if not np.all(np.isfinite(rate)) or rate.max() <= 0:
        return None
    dh = float(np.clip(1.0 / rate.max(), 5e-4, p.height_step))
    hs = np.arange(0.0, h_hi + 0.5 * dh, dh)
    uv = view.project(_line_points(view, phi, rho, s[None, :], hs[:, None]))   # (H, S, 2)
    finite = np.all(np.isfinite(uv), -1)
    uv = np.where(finite[..., None], uv, -10.0)
    d = np.gradient(uv, axis=1)
    d /= np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    nrm = np.stack([-d[..., 1], d[..., 0]], -1)
    a, m = grad.aligned(uv, nrm)
    w, hgt = view.camera.width, view.camera.height
    inside = finite & (uv[..., 0] >= 1) & (uv[..., 0] <= w - 2) & (uv[..., 1] >= 1) \
        & (uv[..., 1] <= hgt - 2)
    sep = np.abs(np.sum((uv - uv[:1]) * nrm, -1))
    eligible = inside & (sep >= p.min_separation_px)
    cos_al = np.cos(np.radians(p.alignment_deg))
    k = np.maximum(np.floor(1.0 / np.maximum(rate * dh, 1e-9)), 1).astype(int)   # (S,)
    j = np.arange(len(hs))[:, None]
    lo = np.clip(j - k[None, :], 0, len(hs) - 1)
    hi = np.clip(j + k[None, :], 0, len(hs) - 1)
    cols = np.arange(n_s)[None, :]
    sel = hs >= p.min_baseboard_height - 1e-12
    best = None
    for sign in (1.0, -1.0):
        v = sign * a
        # a ridge across the line (a local maximum along h), not the flank of the
        # bottom edge or of any other blurred edge
        ridge = np.ones_like(eligible)
        ridge[1:] &= v[1:] >= v[:-1]
        ridge[:-1] &= v[:-1] >= v[1:]
        sup = (v >= thr) & (v >= cos_al * m) & eligible & ridge
        c = np.concatenate([np.zeros((1, n_s)), np.cumsum(sup, 0)], 0)
        tol = ((c[hi + 1, cols] - c[lo, cols]) > 0) & eligible
        frac = tol.mean(1)
        jj = int(np.flatnonzero(sel)[np.argmax(frac[sel])])
        cand = dict(h=float(hs[jj]), frac=float(frac[jj]), sign=sign,
                    ok=bool(frac[jj] >= p.min_top_fraction),
                    eligible=float(eligible[jj].mean()))
        if best is None or cand["frac"] > best["frac"]:
            best = cand
    return best


_OUTSIDE = -1e30      # gradient value of search offsets outside the allowed window


def _ridge_points(view, grad, thr, phi, rho, h, s0, s1, sign, p: WallParams,
                  half: float, floor_most: bool = False, floor_half: float | None = None):
    """Sub-pixel ridge points (pixels) along the line (phi, rho, h) over [s0, s1].

    At each ~1 px sample the signed gradient across the line is searched within
    ±``half`` px; the peak is refined by a parabola.  With ``floor_most`` the window
    reaches ``floor_half`` px to the floor side and the peak taken is the significant
    local maximum nearest the floor (the floor–baseboard boundary, not the brighter
    chamfer above it when both are in the window)."""
    smp = _visible_samples(view, phi, rho, h, p.max_range, step_px=1.0, s_range=(s0, s1),
                           n_coarse=400)
    if smp is None:
        return np.zeros((0, 2))
    s, uv, nrm = smp
    floor_half = half if floor_half is None else max(half, floor_half)
    reach = floor_half if floor_most else half
    offs, a, m = _across_peaks(grad, uv, nrm, reach, step=0.25)
    v = sign * a
    rows = np.arange(len(v))
    if floor_most:
        uvf = view.project(_line_points(view, phi, rho - 0.01, s, h))
        fs = np.sign(np.sum((uvf - uv) * nrm, 1))                       # floor side: +1/-1
        toward_floor = fs[:, None] * offs[None, :]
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
    ok &= (vb >= thr) & (vb >= cos_al * m[rows, kk])
    return (uv + off[:, None] * nrm)[ok]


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


def _irls(fun, x0, free, c, bounds=None, iterations=15, steps=1e-6):
    """Minimise a soft-L1 robust cost of ``fun(x)`` (residuals, px) over the components
    ``free`` of x by iteratively reweighted Gauss–Newton with a forward-difference
    Jacobian.  Returns (x, sigmas of the free components, rms of inliers, n inliers)."""
    x = np.array(x0, float)
    free = list(free)

    def jac(x, r):
        J = np.empty((len(r), len(free)))
        for col, i in enumerate(free):
            xe = x.copy()
            xe[i] += steps
            J[:, col] = (fun(xe) - r) / steps
        return J

    for _ in range(iterations):
        r = fun(x)
        J = jac(x, r)
        w = 1.0 / np.sqrt(1.0 + (r / c) ** 2)
        A = J.T @ (w[:, None] * J)
        g = J.T @ (w * r)
        try:
            dx = -np.linalg.solve(A + 1e-12 * np.trace(A) * np.eye(len(free)), g)
        except np.linalg.LinAlgError:
            break
        x[free] += dx
        if bounds is not None:
            x = np.clip(x, bounds[0], bounds[1])
        if np.all(np.abs(dx) < 1e-8):
            break
    r = fun(x)
    inl = np.abs(r) <= 3 * c
    sig = np.full(len(free), np.nan)
    rms = float("nan")
    if inl.sum() > len(free):
        Ji = jac(x, r)[inl]
        s2 = float(np.sum(r[inl] ** 2) / (inl.sum() - len(free)))
        try:
            sig = np.sqrt(np.maximum(np.diag(np.linalg.inv(Ji.T @ Ji)) * s2, 0))
        except np.linalg.LinAlgError:
            pass
        rms = float(np.sqrt(np.mean(r[inl] ** 2)))
    return x, sig, rms, int(inl.sum())


def _fit(view, x0, s0, s1, bottom_n, top_n, f, p: WallParams):
    """Robust fit of x = (phi, rho, h) to bottom and top ridge points (normalised coords).

    With ``fit_top_edge`` the three are fitted jointly (the lines share a vanishing
    point); otherwise (phi, rho) come from the bottom line alone and h from the top
    points with the plane held.  Returns (x, sigmas (3,), rms px, n inliers)."""
    use_top = len(top_n) >= 5
    bx, tx = np.c_[bottom_n, np.ones(len(bottom_n))], np.c_[top_n, np.ones(len(top_n))]

    def fun_bottom(x):
        return f * (bx @ _line_normalized(view, x[0], x[1], 0.0, s0, s1))

    def fun_top(x):
        return f * (tx @ _line_normalized(view, x[0], x[1], x[2], s0, s1))

    lo = np.array([-np.inf, 0.0, p.min_baseboard_height])
    hi = np.array([np.inf, np.inf, p.max_baseboard_height])
    c = p.loss_scale_px
    sig = np.full(3, np.nan)
    if use_top and p.fit_top_edge:
        x, sg, rms, n_in = _irls(lambda x: np.concatenate([fun_bottom(x), fun_top(x)]), x0,
                                 (0, 1, 2), c, (lo, hi))
        sig[:] = sg
        return x, sig, rms, n_in
    x, sg, rms, n_in = _irls(fun_bottom, x0, (0, 1), c, (lo, hi))
    sig[:2] = sg
    if use_top:
        x, sg, _, _ = _irls(fun_top, x, (2,), c, (lo, hi))
        sig[2] = sg[0]
    return x, sig, rms, n_in


def detect_wall(image, camera: Camera, camera_in_base: Pose, *,
                params: WallParams | None = None) -> WallResult:
    """Detect the wall whose baseboard is seen in ``image``.

    Parameters
    ----------
    image : ndarray
        Gray or BGR image (8/16-bit or float in [0, 1]) of ``camera``'s size.
    camera : Camera
        Intrinsics (distortion is handled: lines are fitted on the undistorted plane).
    camera_in_base : Pose
        Pose of camera_optical_frame in base_link; the floor is base_link's z = 0.
    params : WallParams, optional

    Returns
    -------
    WallResult
        Truthy with the wall frame's pose in base_link; falsy with a ``reason`` when the
        floor is not in view, no floor line below the horizon qualifies, or no candidate
        has a baseboard top edge above it.  Never raises for an image without a wall;
        raises :class:`~bpcsp.errors.InputError` for malformed input.
    """
    t0 = time.perf_counter()
    p = params or WallParams()
    if not isinstance(p, WallParams):
        raise InputError(f"expected WallParams, got {type(p).__name__}", field="params")
    if not isinstance(camera, Camera):
        raise InputError(f"expected a Camera, got {type(camera).__name__}", field="camera")
    if not isinstance(camera_in_base, Pose):
        raise InputError(f"expected a Pose, got {type(camera_in_base).__name__}",
                         field="camera_in_base")
    gray = to_gray(image)
    if gray.shape != (camera.height, camera.width):
        raise InputError(f"image is {gray.shape[1]}x{gray.shape[0]} but the camera is "
                         f"{camera.width}x{camera.height}", field="image")
    view = _View(camera, camera_in_base)
    if view.C[2] <= 0:
        return _fail(f"the camera is not above the floor (z = {view.C[2]:.3f} m)", t0)
    # is any floor within range in view?  (a coarse grid of pixels)
    gx, gy = np.meshgrid(np.linspace(0, camera.width - 1, 17),
                         np.linspace(0, camera.height - 1, 13))
    _, on_floor = view.floor_points(np.stack([gx, gy], -1), p.max_range)
    if not on_floor.any():
        return _fail("the floor is not in view (the image lies above the horizon or "
                     "beyond max_range)", t0)

    grad = _Gradient(gray, p.blur_sigma)
    thr = max(p.min_gradient, p.noise_factor * grad.noise)
    # Canny thresholds relative to the image's own gradient noise (Canny sees the Sobel
    # magnitude unnormalised, 8x gray levels per pixel), so a dim or low-contrast image
    # still yields its long edges
    high = max(8.0 * p.canny_noise_factor * grad.noise, 8.0 * p.min_gradient)
    edges = extract_oriented_edges(gray, canny_high=high, canny_low=high / 3.0)
    cands = _candidates(edges, view, p)
    if not cands:
        return _fail("no floor–wall boundary below the horizon (no long edge on the floor)",
                     t0)

    # 2. primed line search of every candidate's bottom line
    bottoms = []
    for phi, rho, _support in cands:
        b = _sense_bottom(view, grad, thr, phi, rho, p)
        if b is None or b["run_px"] < p.min_run_px or b["frac"] < p.min_bottom_fraction \
                or abs(b["s1"] - b["s0"]) < p.min_run_m or b["step_ratio"] < p.min_step_ratio:
            continue
        bottoms.append((phi, rho, b))
    if not bottoms:
        return _fail("no floor–wall boundary below the horizon (no candidate line is "
                     "supported along its length)", t0, len(cands))
    bottoms.sort(key=lambda x: -x[2]["n_sup"])

    # 3. verification by the baseboard's top edge, strongest bottoms first
    verified: dict = {}

    def verify(i):
        if i not in verified:
            phi, rho, b = bottoms[i]
            t = _sense_top(view, grad, thr, phi, rho, b["s0"], b["s1"], p)
            ok_top = t is not None and t["ok"]
            if p.require_top_edge and not ok_top:
                verified[i] = None
            else:
                top_frac = t["frac"] if ok_top else 0.0
                verified[i] = dict(index=i, phi=phi, rho=rho, bottom=b,
                                   top=t if ok_top else None,
                                   evidence=b["n_sup"] * (1.0 + top_frac),
                                   score=0.5 * (b["frac"] + top_frac))
        return verified[i]

    for i in range(min(p.max_verify, len(bottoms))):
        done = [c for c in verified.values() if c is not None]
        if done and 2 * bottoms[i][2]["n_sup"] <= max(c["evidence"] for c in done):
            break           # cannot beat the best even with a perfect top edge
        verify(i)
    scored = [c for c in verified.values() if c is not None]
    if not scored:
        return _fail("no baseboard top edge above any floor–wall boundary candidate", t0,
                     len(cands))
    best = max(scored, key=lambda c: c["evidence"])

    # 4. refinement: sub-pixel ridge points, robust line fits
    phi, rho = best["phi"], best["rho"]
    b, t = best["bottom"], best["top"]
    s0, s1 = sorted((b["s0"], b["s1"]))
    h = t["h"] if t is not None else 0.5 * (p.min_baseboard_height + p.max_baseboard_height)
    f = 0.5 * (camera.fx + camera.fy)
    half, floor_half = p.search_px, 2 * p.search_px
    sig = np.full(3, np.nan)
    rms, n_in = float("nan"), 0
    bot_px = top_px = np.zeros((0, 2))
    for _ in range(max(1, p.refine_iterations)):
        bot_px = _ridge_points(view, grad, thr, phi, rho, 0.0, s0, s1, b["sign"], p, half,
                               floor_most=True, floor_half=floor_half)
        top_px = (_ridge_points(view, grad, thr, phi, rho, h, s0, s1, t["sign"], p,
                                p.refine_search_px) if t is not None else np.zeros((0, 2)))
        if len(bot_px) < 10:
            break
        bn = _undistort(camera, bot_px)
        tn = _undistort(camera, top_px) if len(top_px) else np.zeros((0, 2))
        x, sig, rms, n_in = _fit(view, np.array([phi, rho, h]), s0, s1, bn, tn, f, p)
        if not np.all(np.isfinite(x)) or x[1] <= 0:
            return _fail("the line fit did not converge", t0, len(cands))
        phi, rho = float(x[0]), float(x[1])
        if t is not None and len(tn) >= 5:
            h = float(x[2])
        half = floor_half = p.refine_search_px
    if len(bot_px) < 10:
        return _fail("too few ridge points on the floor–wall boundary", t0, len(cands))

    n = np.array([np.cos(phi), np.sin(phi)])
    u = np.array([-n[1], n[0]])
    dist = rho + p.baseboard_depth
    # origin along the wall: below where the optical axis meets the wall plane,
    # clamped to the seen extent
    axis = view.R[:, 2]
    denom = float(n @ axis[:2])
    if denom < -1e-9:
        hit = view.c2 + (dist / -denom) * axis[:2]
        s_org = float(np.clip((hit - (view.c2 - dist * n)) @ u, s0, s1))
    else:
        s_org = 0.5 * (s0 + s1)
    origin = np.append(view.c2 - dist * n + s_org * u, 0.0)
    pose = Pose.from_euler(origin, yaw=float(np.arctan2(n[1], n[0])))
    ends = _line_points(view, phi, rho, np.array([s0, s1]), 0.0)
    ends_wall = ends - np.append(p.baseboard_depth * n, 0.0)
    top_line = view.project(_line_points(view, phi, rho, np.array([s0, s1]), h)) \
        if t is not None else None
    # resolution limit: where the baseboard's face is only a few pixels wide in the
    # image (a high camera looking along the wall) the floor-side edge blurs into the
    # top edge and the line found may sit anywhere between them; mistaking one for
    # the other moves the floor line by rho * h / (H - h).  Report it in the sigma.
    face_px = float("nan")
    merged = False
    dist_sigma = float(sig[1])
    if t is not None:
        ss = np.linspace(s0, s1, 16)
        ub = view.project(_line_points(view, phi, rho, ss, 0.0))
        ut = view.project(_line_points(view, phi, rho, ss, h))
        d = np.gradient(ub, axis=0)
        nb = np.stack([-d[:, 1], d[:, 0]], 1) / np.maximum(
            np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        face_px = float(np.nanmedian(np.abs(np.sum((ut - ub) * nb, 1))))
        if face_px < p.merge_px:
            merged = True
            ambiguity = rho * h / max(view.C[2] - h, 1e-6)
            dist_sigma = float(np.hypot(dist_sigma, 0.5 * ambiguity))
    return WallResult(
        pose=pose, score=float(best["score"]), reason="", distance=float(dist),
        baseboard_height=float(h) if t is not None else float("nan"),
        bottom_line_px=view.project(ends), top_line_px=top_line, extent_base=ends_wall,
        yaw_sigma=float(sig[0]), distance_sigma=dist_sigma, rms_px=rms,
        n_points=int(len(bot_px) + len(top_px)), n_candidates=len(cands),
        timing_ms=(time.perf_counter() - t0) * 1e3,
        details=dict(n_verified=len(scored), threshold=thr, n_inliers=n_in,
                     bottom_fraction=b["frac"], top_fraction=t["frac"] if t else 0.0,
                     top_eligible=t["eligible"] if t else 0.0, face_px=face_px,
                     merged=merged))


def _undistort(camera: Camera, px: np.ndarray) -> np.ndarray:
    r = camera.rays(px)
    return r[:, :2] / r[:, 2:3]


# --- evaluation ------------------------------------------------------------------------
def wall_errors(estimate: Pose, truth: Pose, camera_in_base: Pose) -> tuple[float, float]:
    """(yaw error in radians, distance error in metres) between two wall planes.

    The yaw error is the angle between the two horizontal normals; the distance error is
    the difference of the horizontal distances from the camera centre to the planes.
    The origins' positions along the wall do not enter.
    """
    c = np.array(camera_in_base.xyz[:2])
    out = []
    for w in (estimate, truth):
        nx = w.rotation.as_matrix()[:2, 0]
        nx = nx / np.linalg.norm(nx)
        out.append((nx, float(nx @ (c - np.array(w.xyz[:2])))))
    (n1, d1), (n2, d2) = out
    ang = float(np.arccos(np.clip(n1 @ n2, -1.0, 1.0)))
    return ang, abs(d1 - d2)


def measure(manifest_path, *, params: WallParams | None = None, yaw_tol_deg: float = 1.0,
            dist_tol_m: float = 0.02, out=None, verbose: bool = False) -> dict:
    """Run :func:`detect_wall` over a synthesized data set and print the accuracy.

    Parameters
    ----------
    manifest_path : path
        ``manifest.jsonl`` written by :func:`bpcsp.synth.write_dataset`, or its folder.
    params : WallParams, optional
    yaw_tol_deg, dist_tol_m : float
        A wall is correct when its yaw and plane distance are within these.
    out : file, optional
        Where to print (stdout).  ``verbose`` prints one line per image.

    Returns
    -------
    dict
        ``n, n_found, n_ok, fraction`` overall, ``per_angle`` {angle: same},
        ``median_yaw_deg, median_dist_m`` (over detections) and ``rows`` per image.
    """
    from ..io import read_camera_info, read_image

    out = out or sys.stdout
    path = Path(manifest_path)
    if path.is_dir():
        path = path / "manifest.jsonl"
    if not path.is_file():
        raise InputError("no such manifest", source=str(path))
    root = path.parent
    cams: dict = {}
    rows = []
    for line in path.read_text().splitlines():
        if not line.strip():
            continue
        m = json.loads(line)
        gt = json.loads((root / m["ground_truth"]).read_text())
        if not gt.get("baseboard_visible", True) or "wall" not in gt:
            continue
        ci = m.get("camera_info", gt.get("camera_info"))
        if ci not in cams:
            cams[ci] = read_camera_info(root / ci)
        cam = cams[ci]
        cp = gt["camera_pose"]
        cam_pose = Pose(cp["xyz"], cp["quat_xyzw"])
        truth = Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"])
        res = detect_wall(read_image(root / m["image"]), cam, cam_pose, params=params)
        row = dict(image=m["image"], scenario=m.get("scenario"), angle=m.get("angle_deg"),
                   distance=m.get("distance_m"), found=bool(res), reason=res.reason,
                   ms=res.timing_ms)
        if res:
            ang, dd = wall_errors(res.pose, truth, cam_pose)
            row.update(yaw_deg=float(np.degrees(ang)), dist_m=dd,
                       ok=bool(np.degrees(ang) <= yaw_tol_deg and dd <= dist_tol_m),
                       height=res.baseboard_height)
        else:
            row.update(yaw_deg=float("nan"), dist_m=float("nan"), ok=False)
        rows.append(row)
        if verbose:
            print(f"{row['image']:45s} {'ok ' if row['ok'] else 'BAD'} "
                  f"yaw {row['yaw_deg']:6.3f}° dist {100 * row['dist_m']:6.2f} cm "
                  f"{row['ms']:5.1f} ms {row['reason']}", file=out)

    def summary(sel):
        n = len(sel)
        found = [r for r in sel if r["found"]]
        ok = sum(r["ok"] for r in sel)
        return dict(n=n, n_found=len(found), n_ok=int(ok), fraction=ok / n if n else float("nan"),
                    median_yaw_deg=float(np.median([r["yaw_deg"] for r in found])) if found
                    else float("nan"),
                    median_dist_m=float(np.median([r["dist_m"] for r in found])) if found
                    else float("nan"))

    result = summary(rows)
    result["per_angle"] = {a: summary([r for r in rows if r["angle"] == a])
                           for a in sorted({r["angle"] for r in rows})}
    result["per_scenario"] = {s: summary([r for r in rows if r["scenario"] == s])
                              for s in sorted({str(r["scenario"]) for r in rows})}
    result["median_ms"] = float(np.median([r["ms"] for r in rows])) if rows else float("nan")
    result["rows"] = rows

    def fmt(name, s):
        return (f"{name:>14s}: {s['n_ok']:3d}/{s['n']:3d} within {dist_tol_m * 100:g} cm and "
                f"{yaw_tol_deg:g}° ({100 * s['fraction']:5.1f} %), found {s['n_found']:3d}, "
                f"median |yaw| {s['median_yaw_deg']:.3f}°, median |dist| "
                f"{100 * s['median_dist_m']:.2f} cm")

    print(fmt("all", result), file=out)
    for a, s in result["per_angle"].items():
        print(fmt(f"angle {a:g}°", s), file=out)
    for sc, s in result["per_scenario"].items():
        print(fmt(sc, s), file=out)
    print(f"{'median time':>14s}: {result['median_ms']:.1f} ms per image", file=out)
    failed = [r for r in rows if not r["ok"]]
    for r in failed:
        print(f"  miss {r['image']}: " + (r["reason"] if not r["found"] else
              f"yaw {r['yaw_deg']:.3f}°, dist {100 * r['dist_m']:.2f} cm"), file=out)
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bpcsp.wall",
                                 description="Wall detection from the floor–baseboard line.")
    ap.add_argument("--measure", metavar="DIR", required=True,
                    help="data set folder (or manifest.jsonl) from bpcsp.synth.write_dataset")
    ap.add_argument("--verbose", "-v", action="store_true", help="one line per image")
    ap.add_argument("--baseboard-depth", type=float, default=None,
                    help="baseboard protrusion in metres (default 0.015)")
    args = ap.parse_args(argv)
    params = WallParams() if args.baseboard_depth is None else \
        replace(WallParams(), baseboard_depth=args.baseboard_depth)
    try:
        measure(args.measure, params=params, verbose=args.verbose)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
